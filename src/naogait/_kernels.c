/* naogait._kernels: the engine's two hottest float kernels, compiled.
 *
 * Each function is a line-for-line transcription of a pure-Python function of naogait, with
 * the same floating-point operations in the same order, and returns bit for bit what that
 * function returns:
 *
 *   nao_leg_chain    naogait.model.kinematics._nao_leg_chain (forward kinematics of one
 *                    leg, thesis 3.4 and 3.6);
 *   solve_legs_fast  the usual case of naogait.model.ik_geometry.solve_legs (the closed
 *                    form of the IK's stage 3, thesis 3.16-3.49): every angle inside its
 *                    limits and both knees' acos arguments in [-1, 1]. Any other case
 *                    returns None and the Python function solves it.
 *
 * Bit-identity rests on three facts: the build turns off floating-point contraction
 * (-ffp-contract=off: no fused multiply-add, which Python's floats never do) and the
 * builtins that could merge sin and cos into sincos (-fno-builtin); x86-64 and aarch64
 * compute doubles in IEEE double precision; sin, cos, atan2, acos and sqrt are the C
 * library's, the same functions Python's math module calls. The tests compare both paths
 * on random and edge inputs.
 *
 * The Python functions stay the reference and the fallback: naogait runs without this
 * module (it is an optional extension; NAOGAIT_PURE_PYTHON=1 turns it off).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>

/* ------------------------------------------------------------------ helpers */

/* The floats of a tuple of exactly n Python floats into out; 0 on success. */
static int
read_floats(PyObject *tuple, double *out, Py_ssize_t n, const char *what)
{
    if (!PyTuple_CheckExact(tuple) || PyTuple_GET_SIZE(tuple) != n) {
        PyErr_Format(PyExc_TypeError, "%s must be a tuple of %zd floats", what, n);
        return -1;
    }
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *item = PyTuple_GET_ITEM(tuple, i);
        if (PyFloat_CheckExact(item)) {
            out[i] = PyFloat_AS_DOUBLE(item);
        } else {
            out[i] = PyFloat_AsDouble(item);
            if (out[i] == -1.0 && PyErr_Occurred()) {
                return -1;
            }
        }
    }
    return 0;
}

static double
arg_float(PyObject *obj, int *failed)
{
    if (PyFloat_CheckExact(obj)) {
        return PyFloat_AS_DOUBLE(obj);
    }
    double v = PyFloat_AsDouble(obj);
    if (v == -1.0 && PyErr_Occurred()) {
        *failed = 1;
    }
    return v;
}

/* A new tuple of n floats, or NULL. */
static PyObject *
float_tuple(const double *v, Py_ssize_t n)
{
    PyObject *t = PyTuple_New(n);
    if (t == NULL) {
        return NULL;
    }
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *f = PyFloat_FromDouble(v[i]);
        if (f == NULL) {
            Py_DECREF(t);
            return NULL;
        }
        PyTuple_SET_ITEM(t, i, f);
    }
    return t;
}

/* ------------------------------------------------------------------ nao_leg_chain */

#define NAO_CHAIN_PARAMS 32

PyDoc_STRVAR(nao_leg_chain_doc,
"nao_leg_chain(params, q1, q2, q3, q4, q5, q6)\n--\n\n"
"naogait.model.kinematics._nao_leg_chain, compiled: ((moment 3), (R_sole 9), (p_sole 3)).");

static PyObject *
nao_leg_chain(PyObject *module, PyObject *const *args, Py_ssize_t nargs)
{
    (void)module;
    if (nargs != 7) {
        PyErr_SetString(PyExc_TypeError, "nao_leg_chain takes params and six angles");
        return NULL;
    }
    double p[NAO_CHAIN_PARAMS];
    if (read_floats(args[0], p, NAO_CHAIN_PARAMS, "params") < 0) {
        return NULL;
    }
    int failed = 0;
    const double q1 = arg_float(args[1], &failed), q2 = arg_float(args[2], &failed),
                 q3 = arg_float(args[3], &failed), q4 = arg_float(args[4], &failed),
                 q5 = arg_float(args[5], &failed), q6 = arg_float(args[6], &failed);
    if (failed) {
        return NULL;
    }
    /* Python's math.cos and math.sin refuse an infinite argument (a NaN goes through). */
    if (isinf(q1) || isinf(q2) || isinf(q3) || isinf(q6) || isinf(q3 + q4)
        || isinf(q3 + q4 + q5)) {
        PyErr_SetString(PyExc_ValueError, "math domain error");
        return NULL;
    }
    const double px = p[0], py = p[1], pz = p[2], ay = p[3], az = p[4], nay = p[5],
                 naz = p[6], ayy = p[7], ayz = p[8], azz = p[9], l4 = p[10], l5 = p[11],
                 mpx = p[12], mpy = p[13], mpz = p[14], k1x = p[15], k1y = p[16],
                 k1z = p[17], k2x = p[18], ky = p[19], k2z = p[20], k3x = p[21],
                 k3z = p[22], m4 = p[23], k4x = p[24], k4z = p[25], m56 = p[26],
                 k56x = p[27], k5z = p[28], k6y = p[29], k6z = p[30], fh = p[31];
    /* A1: rotation about (0, ay, az) (Rodrigues' formula). */
    double c = cos(q1), s = sin(q1);
    double v = 1.0 - c;
    const double a00 = c, a01 = naz * s, a02 = ay * s;
    const double a10 = az * s, a11 = c + ayy * v, a12 = ayz * v;
    const double a20 = nay * s, a22 = c + azz * v;
    /* A2 = A1 Rx(q2). */
    const double c2 = cos(q2), s2 = sin(q2);
    const double b01 = c2 * a01 + s2 * a02, b02 = c2 * a02 - s2 * a01;
    const double b11 = c2 * a11 + s2 * a12, b12 = c2 * a12 - s2 * a11;
    const double b21 = c2 * a12 + s2 * a22, b22 = c2 * a22 - s2 * a12;
    /* The pitch plane. */
    const double c3 = cos(q3), s3 = sin(q3);
    double t = q3 + q4;
    const double c4 = cos(t), s4 = sin(t);
    t += q5;
    const double c5 = cos(t), s5 = sin(t);
    const double c6 = cos(q6), s6 = sin(q6);
    const double kx = l4 * s3, kz = l4 * c3;
    const double ax = kx + l5 * s4, az_ = kz + l5 * c4;
    const double wy = ky + c6 * k6y - s6 * k6z;
    const double wz = k5z + s6 * k6y + c6 * k6z;
    const double sx = k2x + c3 * k3x + s3 * k3z + c4 * k4x + s4 * k4z + c5 * k56x + s5 * wz
                      + m4 * kx + m56 * ax;
    const double sz = k2z - s3 * k3x + c3 * k3z - s4 * k4x + c4 * k4z - s5 * k56x + c5 * wz
                      + m4 * kz + m56 * az_;
    const double ux = k1x + sx, uy = k1y + c2 * wy - s2 * sz, uz = k1z + s2 * wy + c2 * sz;
    const double m01 = s5 * s6, m02 = s5 * c6, m21 = c5 * s6, m22 = c5 * c6;
    const double r02 = a00 * m02 - b01 * s6 + b02 * m22;
    const double r12 = a10 * m02 - b11 * s6 + b12 * m22;
    const double r22 = a20 * m02 - b21 * s6 + b22 * m22;
    const double moment[3] = {
        mpx + a00 * ux + a01 * uy + a02 * uz,
        mpy + a10 * ux + a11 * uy + a12 * uz,
        mpz + a20 * ux + a12 * uy + a22 * uz,
    };
    const double rotation[9] = {
        a00 * c5 - b02 * s5, a00 * m01 + b01 * c6 + b02 * m21, r02,
        a10 * c5 - b12 * s5, a10 * m01 + b11 * c6 + b12 * m21, r12,
        a20 * c5 - b22 * s5, a20 * m01 + b21 * c6 + b22 * m21, r22,
    };
    const double position[3] = {
        px + a00 * ax + b02 * az_ - fh * r02,
        py + a10 * ax + b12 * az_ - fh * r12,
        pz + a20 * ax + b22 * az_ - fh * r22,
    };
    PyObject *m = float_tuple(moment, 3);
    PyObject *r = float_tuple(rotation, 9);
    PyObject *pos = float_tuple(position, 3);
    if (m == NULL || r == NULL || pos == NULL) {
        Py_XDECREF(m);
        Py_XDECREF(r);
        Py_XDECREF(pos);
        return NULL;
    }
    PyObject *out = PyTuple_New(3);
    if (out == NULL) {
        Py_DECREF(m);
        Py_DECREF(r);
        Py_DECREF(pos);
        return NULL;
    }
    PyTuple_SET_ITEM(out, 0, m);
    PyTuple_SET_ITEM(out, 1, r);
    PyTuple_SET_ITEM(out, 2, pos);
    return out;
}

/* ------------------------------------------------------------------ solve_legs_fast */

/* The per-side constants, in this order (naogait.model.ik_geometry._fast_constants):
 * lo_s[6], hi_s[6], lo_w[6], hi_w[6], phi, cos phi, sin phi, sigma, (ox, oy, oz),
 * cos phi_w, sin phi_w, thigh, tibia, foot height. */
#define SOLVE_CONSTANTS 36

PyDoc_STRVAR(solve_legs_fast_doc,
"solve_legs_fast(constants, hip, torso, swing_ankle, swing_normal)\n--\n\n"
"The usual case of naogait.model.ik_geometry.solve_legs, compiled: (q_support, q_swing),\n"
"or None when a joint limit or a knee's reach is involved (the Python function decides).");

#define DECLINE_IF(cond) do { if (cond) { Py_RETURN_NONE; } } while (0)

static PyObject *
solve_legs_fast(PyObject *module, PyObject *const *args, Py_ssize_t nargs)
{
    (void)module;
    if (nargs != 5) {
        PyErr_SetString(PyExc_TypeError,
                        "solve_legs_fast takes constants, hip, torso, swing_ankle, swing_normal");
        return NULL;
    }
    double k[SOLVE_CONSTANTS], hip[3], torso[9], ankle[3], normal[3];
    if (read_floats(args[0], k, SOLVE_CONSTANTS, "constants") < 0) {
        return NULL;
    }
    /* Targets that are not tuples of floats go to the Python function, which reports them. */
    if (read_floats(args[1], hip, 3, "hip") < 0
        || read_floats(args[2], torso, 9, "torso") < 0
        || read_floats(args[3], ankle, 3, "swing_ankle") < 0
        || read_floats(args[4], normal, 3, "swing_normal") < 0) {
        PyErr_Clear();
        Py_RETURN_NONE;
    }
    const double *lo_s = k, *hi_s = k + 6, *lo_w = k + 12, *hi_w = k + 18;
    const double phi = k[24], cp = k[25], sp = k[26], sigma = k[27];
    const double ox = k[28], oy = k[29], oz = k[30], cw = k[31], sw = k[32];
    const double thl = k[33], tbl = k[34], fh = k[35];
    const double thl2 = thl * thl, tbl2 = tbl * tbl, two_thl_tbl = 2.0 * thl * tbl;

    /* 1. support ankle and knee (3.17-3.25). */
    const double dx = hip[0], dy = hip[1], dz = hip[2] - fh;
    double length_sq = dx * dx + dy * dy + dz * dz;
    double cos_knee = (length_sq - thl2 - tbl2) / two_thl_tbl;
    DECLINE_IF(!(-1.0 <= cos_knee && cos_knee <= 1.0));
    const double knee = acos(cos_knee);
    DECLINE_IF(knee < lo_s[3] || knee > hi_s[3]);
    const double vx = -thl * sin(knee), vz = tbl + thl * cos(knee);
    const double ankle_roll = atan2(dy, dz);
    DECLINE_IF(ankle_roll < lo_s[5] || ankle_roll > hi_s[5]);
    const double ankle_pitch = atan2(vx, vz) - atan2(dx, sqrt(dy * dy + dz * dz));
    DECLINE_IF(ankle_pitch < lo_s[4] || ankle_pitch > hi_s[4]);

    /* 2. support hip (3.26-3.32). */
    const double t00 = torso[0], t01 = torso[1], t02 = torso[2], t10 = torso[3],
                 t11 = torso[4], t12 = torso[5], t20 = torso[6], t21 = torso[7],
                 t22 = torso[8];
    const double ca = cos(-ankle_roll), sa = sin(-ankle_roll);
    const double beta = -(knee + ankle_pitch);
    const double cb = cos(beta), sb = sin(beta);
    const double x00 = cb, x02 = sb;
    const double x10 = sa * sb, x11 = ca, x12 = -sa * cb;
    const double x20 = -ca * sb, x21 = sa, x22 = ca * cb;
    const double m01 = t10 * x11 + t20 * x21;
    const double m11 = t11 * x11 + t21 * x21;
    const double m21 = t12 * x11 + t22 * x21;
    const double m10 = t01 * x00 + t11 * x10 + t21 * x20;
    const double m12 = t01 * x02 + t11 * x12 + t21 * x22;
    const double m20 = t02 * x00 + t12 * x10 + t22 * x20;
    const double m22 = t02 * x02 + t12 * x12 + t22 * x22;
    const double n01 = m01;
    const double n21 = -sp * m11 + cp * m21;
    const double n10 = cp * m10 + sp * m20;
    const double n11 = cp * m11 + sp * m21;
    const double n12 = cp * m12 + sp * m22;
    const double b = sigma * atan2(sqrt(n10 * n10 + n12 * n12), n11);
    const double hyp = atan2(sigma * n01, sigma * n21);
    const double hip_roll = b + phi, hip_pitch = atan2(sigma * n10, -sigma * n12);
    DECLINE_IF(hyp < lo_s[0] || hyp > hi_s[0]);
    DECLINE_IF(hip_roll < lo_s[1] || hip_roll > hi_s[1]);
    DECLINE_IF(hip_pitch < lo_s[2] || hip_pitch > hi_s[2]);

    /* 3. swing hip roll (3.33-3.39). */
    const double ax = ankle[0] - hip[0], ay = ankle[1] - hip[1], az = ankle[2] - hip[2];
    double ex = t00 * ax + t10 * ay + t20 * az - ox;
    double ey = t01 * ax + t11 * ay + t21 * az - oy;
    double ez = t02 * ax + t12 * ay + t22 * az - oz;
    double nx = normal[0], ny = normal[1], nz = normal[2];
    {
        const double tx = t00 * nx + t10 * ny + t20 * nz, ty = t01 * nx + t11 * ny + t21 * nz,
                     tz = t02 * nx + t12 * ny + t22 * nz;
        nx = tx;
        ny = ty;
        nz = tz;
    }
    const double cq = cos(hyp), sq = sin(hyp);
    double u, w;
    /* Rx(-phi_w) */
    u = cw * ey + sw * ez; w = -sw * ey + cw * ez; ey = u; ez = w;
    u = cw * ny + sw * nz; w = -sw * ny + cw * nz; ny = u; nz = w;
    /* Ry(-q1) */
    u = cq * ex - sq * ez; w = sq * ex + cq * ez; ex = u; ez = w;
    u = cq * nx - sq * nz; w = sq * nx + cq * nz; nx = u; nz = w;
    /* Rx(phi_w) */
    u = cw * ey - sw * ez; w = sw * ey + cw * ez; ey = u; ez = w;
    u = cw * ny - sw * nz; w = sw * ny + cw * nz; ny = u; nz = w;
    const double hip_roll_w = atan2(ey, -ez);
    DECLINE_IF(hip_roll_w < lo_w[1] || hip_roll_w > hi_w[1]);

    /* 4. swing hip pitch and knee (3.40-3.45). */
    length_sq = ex * ex + ey * ey + ez * ez;
    cos_knee = (length_sq - thl2 - tbl2) / two_thl_tbl;
    DECLINE_IF(!(-1.0 <= cos_knee && cos_knee <= 1.0));
    const double knee_w = acos(cos_knee);
    DECLINE_IF(knee_w < lo_w[3] || knee_w > hi_w[3]);
    const double hip_pitch_w = atan2(-ex, sqrt(ey * ey + ez * ez))
                               - atan2(tbl * sin(knee_w), thl + tbl * cos(knee_w));
    DECLINE_IF(hip_pitch_w < lo_w[2] || hip_pitch_w > hi_w[2]);

    /* 5. swing ankle pitch and roll (3.46-3.49). */
    const double cr = cos(hip_roll_w), sr = sin(hip_roll_w);
    const double ck = cos(hip_pitch_w + knee_w), sk = sin(hip_pitch_w + knee_w);
    const double my = cr * ny + sr * nz;
    double mz = -sr * ny + cr * nz;
    const double mx = ck * nx - sk * mz;
    mz = sk * nx + ck * mz;
    const double ankle_pitch_w = atan2(mx, mz);
    DECLINE_IF(ankle_pitch_w < lo_w[4] || ankle_pitch_w > hi_w[4]);
    const double ankle_roll_w = atan2(-my, sqrt(mx * mx + mz * mz));
    DECLINE_IF(ankle_roll_w < lo_w[5] || ankle_roll_w > hi_w[5]);

    const double q_support[6] = {hyp, hip_roll, hip_pitch, knee, ankle_pitch, ankle_roll};
    const double q_swing[6] = {hyp, hip_roll_w, hip_pitch_w, knee_w, ankle_pitch_w,
                               ankle_roll_w};
    for (int i = 0; i < 6; i++) {
        /* a NaN passed every limit check above: the Python function reports it */
        DECLINE_IF(!isfinite(q_support[i]) || !isfinite(q_swing[i]));
    }
    PyObject *a = float_tuple(q_support, 6);
    PyObject *bt = float_tuple(q_swing, 6);
    if (a == NULL || bt == NULL) {
        Py_XDECREF(a);
        Py_XDECREF(bt);
        return NULL;
    }
    PyObject *out = PyTuple_New(2);
    if (out == NULL) {
        Py_DECREF(a);
        Py_DECREF(bt);
        return NULL;
    }
    PyTuple_SET_ITEM(out, 0, a);
    PyTuple_SET_ITEM(out, 1, bt);
    return out;
}

/* ------------------------------------------------------------------ module */

static PyMethodDef kernel_methods[] = {
    {"nao_leg_chain", (PyCFunction)(void (*)(void))nao_leg_chain, METH_FASTCALL,
     nao_leg_chain_doc},
    {"solve_legs_fast", (PyCFunction)(void (*)(void))solve_legs_fast, METH_FASTCALL,
     solve_legs_fast_doc},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef kernel_module = {
    PyModuleDef_HEAD_INIT,
    "naogait._kernels",
    "Compiled transcriptions of naogait's hottest float kernels (bit-identical).",
    -1,
    kernel_methods,
    NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC
PyInit__kernels(void)
{
    return PyModule_Create(&kernel_module);
}
