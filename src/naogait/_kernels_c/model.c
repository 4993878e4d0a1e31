/* naogait._kernels: the leg forward kinematics and the IK (naogait.model).
 * Part of the one translation unit src/naogait/_kernels.c includes, in its order. */

/* ------------------------------------------------------------------ nao_leg_chain */

#define NAO_CHAIN_PARAMS 32

/* _nao_leg_chain of the 32 parameters p and the angles q1..q6 into out[15]. */
static void
chain_compute(const double *p, double q1, double q2, double q3, double q4, double q5,
              double q6, double *out)
{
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
    /* the mass moment (3), the sole rotation (9, row-major), the sole position (3) */
    out[0] = mpx + a00 * ux + a01 * uy + a02 * uz;
    out[1] = mpy + a10 * ux + a11 * uy + a12 * uz;
    out[2] = mpz + a20 * ux + a12 * uy + a22 * uz;
    out[3] = a00 * c5 - b02 * s5;
    out[4] = a00 * m01 + b01 * c6 + b02 * m21;
    out[5] = r02;
    out[6] = a10 * c5 - b12 * s5;
    out[7] = a10 * m01 + b11 * c6 + b12 * m21;
    out[8] = r12;
    out[9] = a20 * c5 - b22 * s5;
    out[10] = a20 * m01 + b21 * c6 + b22 * m21;
    out[11] = r22;
    out[12] = px + a00 * ax + b02 * az_ - fh * r02;
    out[13] = py + a10 * ax + b12 * az_ - fh * r12;
    out[14] = pz + a20 * ax + b22 * az_ - fh * r22;
}

/* Python's math.cos and math.sin refuse an infinite argument (a NaN goes through). */
static int
chain_domain_error(const double *q)
{
    return isinf(q[0]) || isinf(q[1]) || isinf(q[2]) || isinf(q[5]) || isinf(q[2] + q[3])
           || isinf(q[2] + q[3] + q[4]);
}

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
    const double q[6] = {q1, q2, q3, q4, q5, q6};
    if (chain_domain_error(q)) {
        PyErr_SetString(PyExc_ValueError, "math domain error");
        return NULL;
    }
    double leg[15];   /* the mass moment (3), the sole rotation (9), the sole position (3) */
    chain_compute(p, q1, q2, q3, q4, q5, q6, leg);
    static const Py_ssize_t LEG_SIZES[3] = {3, 9, 3};
    return nested_tuple(leg, LEG_SIZES, 3);
}

/* ------------------------------------------------------------------ solve_legs_fast */

/* The per-side constants, in this order (ik_geometry._SideConstants.kernel_constants):
 * lo_s[6], hi_s[6], lo_w[6], hi_w[6], phi, cos phi, sin phi, sigma, (ox, oy, oz),
 * cos phi_w, sin phi_w, thigh, tibia, foot height. */
#define SOLVE_CONSTANTS 36

#define DECLINE0_IF(cond) do { if (cond) { return 0; } } while (0)

/* The usual case of solve_legs for the constants k, the support hip, the torso rotation
 * (row-major), the swing ankle and the swing sole's normal: 1 with the angles in q_support
 * and q_swing, or 0 where the Python function must decide. */
static int
solve_compute(const double *k, const double *hip, const double *torso,
              const double *ankle, const double *normal, double *q_support, double *q_swing)
{
    const double *lo_s = k, *hi_s = k + 6, *lo_w = k + 12, *hi_w = k + 18;
    const double phi = k[24], cp = k[25], sp = k[26], sigma = k[27];
    const double ox = k[28], oy = k[29], oz = k[30], cw = k[31], sw = k[32];
    const double thl = k[33], tbl = k[34], fh = k[35];
    const double thl2 = thl * thl, tbl2 = tbl * tbl, two_thl_tbl = 2.0 * thl * tbl;

    /* 1. support ankle and knee (3.17-3.25). */
    const double dx = hip[0], dy = hip[1], dz = hip[2] - fh;
    double length_sq = dx * dx + dy * dy + dz * dz;
    double cos_knee = (length_sq - thl2 - tbl2) / two_thl_tbl;
    DECLINE0_IF(!(-1.0 <= cos_knee && cos_knee <= 1.0));
    const double knee = acos(cos_knee);
    DECLINE0_IF(knee < lo_s[3] || knee > hi_s[3]);
    const double vx = -thl * sin(knee), vz = tbl + thl * cos(knee);
    const double ankle_roll = atan2(dy, dz);
    DECLINE0_IF(ankle_roll < lo_s[5] || ankle_roll > hi_s[5]);
    const double ankle_pitch = atan2(vx, vz) - atan2(dx, sqrt(dy * dy + dz * dz));
    DECLINE0_IF(ankle_pitch < lo_s[4] || ankle_pitch > hi_s[4]);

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
    DECLINE0_IF(hyp < lo_s[0] || hyp > hi_s[0]);
    DECLINE0_IF(hip_roll < lo_s[1] || hip_roll > hi_s[1]);
    DECLINE0_IF(hip_pitch < lo_s[2] || hip_pitch > hi_s[2]);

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
    DECLINE0_IF(hip_roll_w < lo_w[1] || hip_roll_w > hi_w[1]);

    /* 4. swing hip pitch and knee (3.40-3.45). */
    length_sq = ex * ex + ey * ey + ez * ez;
    cos_knee = (length_sq - thl2 - tbl2) / two_thl_tbl;
    DECLINE0_IF(!(-1.0 <= cos_knee && cos_knee <= 1.0));
    const double knee_w = acos(cos_knee);
    DECLINE0_IF(knee_w < lo_w[3] || knee_w > hi_w[3]);
    const double hip_pitch_w = atan2(-ex, sqrt(ey * ey + ez * ez))
                               - atan2(tbl * sin(knee_w), thl + tbl * cos(knee_w));
    DECLINE0_IF(hip_pitch_w < lo_w[2] || hip_pitch_w > hi_w[2]);

    /* 5. swing ankle pitch and roll (3.46-3.49). */
    const double cr = cos(hip_roll_w), sr = sin(hip_roll_w);
    const double ck = cos(hip_pitch_w + knee_w), sk = sin(hip_pitch_w + knee_w);
    const double my = cr * ny + sr * nz;
    double mz = -sr * ny + cr * nz;
    const double mx = ck * nx - sk * mz;
    mz = sk * nx + ck * mz;
    const double ankle_pitch_w = atan2(mx, mz);
    DECLINE0_IF(ankle_pitch_w < lo_w[4] || ankle_pitch_w > hi_w[4]);
    const double ankle_roll_w = atan2(-my, sqrt(mx * mx + mz * mz));
    DECLINE0_IF(ankle_roll_w < lo_w[5] || ankle_roll_w > hi_w[5]);

    q_support[0] = hyp;
    q_support[1] = hip_roll;
    q_support[2] = hip_pitch;
    q_support[3] = knee;
    q_support[4] = ankle_pitch;
    q_support[5] = ankle_roll;
    q_swing[0] = hyp;
    q_swing[1] = hip_roll_w;
    q_swing[2] = hip_pitch_w;
    q_swing[3] = knee_w;
    q_swing[4] = ankle_pitch_w;
    q_swing[5] = ankle_roll_w;
    for (int i = 0; i < 6; i++) {
        /* a NaN passed every limit check above: the Python function reports it */
        DECLINE0_IF(!isfinite(q_support[i]) || !isfinite(q_swing[i]));
    }
    return 1;
}

PyDoc_STRVAR(solve_legs_fast_doc,
"solve_legs_fast(constants, hip, torso, swing_ankle, swing_normal)\n--\n\n"
"The usual case of naogait.model.ik_geometry.solve_legs, compiled: (q_support, q_swing),\n"
"or None when a joint limit or a knee's reach is involved (the Python function decides).");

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
    double q[12];   /* support then swing */
    if (!solve_compute(k, hip, torso, ankle, normal, q, q + 6)) {
        Py_RETURN_NONE;
    }
    static const Py_ssize_t LEGS_SIZES[2] = {6, 6};
    return nested_tuple(q, LEGS_SIZES, 2);
}

/* ------------------------------------------------------------------ the IK's iteration */

static const double PI = 3.14159265358979323846;   /* math.pi */

/* Python's float remainder vx % wx for wx != 0 (CPython's float_rem). */
static double
py_remainder(double vx, double wx)
{
    double mod = fmod(vx, wx);
    if (mod != 0.0) {
        if ((wx < 0) != (mod < 0)) {
            mod += wx;
        }
    } else {
        mod = copysign(0.0, wx);
    }
    return mod;
}

/* Rs^T (v - p) of the row-major rotation rs and the point p: v in that frame, into out. */
static void
in_sole_frame(const double *rs, const double *p, const double *v, double *out)
{
    const double x = v[0] - p[0], y = v[1] - p[1], z = v[2] - p[2];
    out[0] = rs[0] * x + rs[3] * y + rs[6] * z;
    out[1] = rs[1] * x + rs[4] * y + rs[7] * z;
    out[2] = rs[2] * x + rs[5] * y + rs[8] * z;
}

/* LegIK._support_view: the leg kinematics fk = (com 3, R_left 9, p_left 3, R_right 9,
 * p_right 3) in the support sole's frame, into view = (com 3, hip 3, torso rotation 9,
 * swing rotation 9, swing position 3). */
static void
support_view(const double *fk, int support_left, const double *hip_t, double *view)
{
    const double *com_t = fk, *rs, *ps, *rw, *pw;
    if (support_left) {
        rs = fk + 3; ps = fk + 12; rw = fk + 15; pw = fk + 24;
    } else {
        rs = fk + 15; ps = fk + 24; rw = fk + 3; pw = fk + 12;
    }
    const double s00 = rs[0], s01 = rs[1], s02 = rs[2], s10 = rs[3], s11 = rs[4],
                 s12 = rs[5], s20 = rs[6], s21 = rs[7], s22 = rs[8];
    /* v in the support frame, Rs^T (v - ps): the CoM, the support hip, the swing sole */
    in_sole_frame(rs, ps, com_t, view);
    in_sole_frame(rs, ps, hip_t, view + 3);
    in_sole_frame(rs, ps, pw, view + 24);
    view[6] = s00; view[7] = s10; view[8] = s20;
    view[9] = s01; view[10] = s11; view[11] = s21;
    view[12] = s02; view[13] = s12; view[14] = s22;
    const double w00 = rw[0], w01 = rw[1], w02 = rw[2], w10 = rw[3], w11 = rw[4],
                 w12 = rw[5], w20 = rw[6], w21 = rw[7], w22 = rw[8];
    view[15] = s00 * w00 + s10 * w10 + s20 * w20;
    view[16] = s00 * w01 + s10 * w11 + s20 * w21;
    view[17] = s00 * w02 + s10 * w12 + s20 * w22;
    view[18] = s01 * w00 + s11 * w10 + s21 * w20;
    view[19] = s01 * w01 + s11 * w11 + s21 * w21;
    view[20] = s01 * w02 + s11 * w12 + s21 * w22;
    view[21] = s02 * w00 + s12 * w10 + s22 * w20;
    view[22] = s02 * w01 + s12 * w11 + s22 * w21;
    view[23] = s02 * w02 + s12 * w12 + s22 * w22;
}

/* Reads the nested tuple of floats obj of the given shape into out; 0 on success. */
static int
read_nested(PyObject *obj, double *out, const Py_ssize_t *sizes, Py_ssize_t count,
            const char *what)
{
    if (!PyTuple_CheckExact(obj) || PyTuple_GET_SIZE(obj) != count) {
        PyErr_Format(PyExc_TypeError, "%s must be a tuple of %zd tuples", what, count);
        return -1;
    }
    for (Py_ssize_t i = 0; i < count; i++) {
        if (read_floats(PyTuple_GET_ITEM(obj, i), out, sizes[i], what) < 0) {
            return -1;
        }
        out += sizes[i];
    }
    return 0;
}

static const Py_ssize_t FK_SIZES[5] = {3, 9, 3, 9, 3};

/* The constants of one support side and of both chains, all doubles (no padding), in this
 * order: naogait.model.ik_geometry.kernel_setup packs them, one bytes object per side. The
 * last are the solver's 26 angles in NAOqi order with the fixed upper body's in place; the
 * legs' (IK_LEFT_LEG, then the right leg's six) are filled in each cycle. */
#define IK_JOINTS 26
#define IK_LEFT_LEG 8
typedef struct {
    double constants[SOLVE_CONSTANTS];
    double hip_t[3];
    double com_gain;
    double support_left;   /* 1.0 or 0.0 */
    double left_params[NAO_CHAIN_PARAMS];
    double right_params[NAO_CHAIN_PARAMS];
    double um[3];
    double inv_m;
    double joints[IK_JOINTS];   /* the 26 angles in NAOqi order, the upper body's in place */
} IterationSetup;

/* The setup packed in the bytes object obj; 0 on success. */
static int
read_setup(PyObject *obj, IterationSetup *setup)
{
    if (!PyBytes_CheckExact(obj) || PyBytes_GET_SIZE(obj) != (Py_ssize_t)sizeof *setup) {
        PyErr_Format(PyExc_TypeError, "the setup must be bytes of %zu doubles",
                     sizeof *setup / sizeof(double));
        return -1;
    }
    memcpy(setup, PyBytes_AS_STRING(obj), sizeof *setup);
    return 0;
}

/* One LegIK._iterate from the leg kinematics fk (27 floats) to the new angles q (support
 * then swing, 12), their kinematics fk_new and its view (27 each): 1, or 0 where stage 3
 * declines. */
static int
iterate_compute(const IterationSetup *st, const double *fk, const double *com, double yaw,
                double roll, double pitch, const double *ankle, const double *normal,
                double gain, double *q, double *fk_new, double *view_new)
{
    const int support_left = st->support_left != 0.0;
    double view[27];
    support_view(fk, support_left, st->hip_t, view);
    const double *com_s = view, *hip_s = view + 3, *torso_rot = view + 6,
                 *swing_rot = view + 15;
    /* Stage 1 (thesis 3.14): the torso yaw tracks the swing-foot yaw. */
    double torso_yaw = atan2(torso_rot[3], torso_rot[0]);
    const double two_pi = 2.0 * PI;
    const double yaw_error = py_remainder(yaw - atan2(swing_rot[3], swing_rot[0]) + PI, two_pi)
                             - PI;
    torso_yaw = torso_yaw + gain * yaw_error;
    /* Stage 2 (thesis 3.15): the support hip moves by (M / M^b) (CoM_ref - CoM_FK). */
    const double g = st->com_gain;
    const double hip[3] = {hip_s[0] + g * (com[0] - com_s[0]),
                           hip_s[1] + g * (com[1] - com_s[1]),
                           hip_s[2] + g * (com[2] - com_s[2])};
    /* _rpy_rows(roll, pitch, torso_yaw) */
    const double cr = cos(roll), sr = sin(roll), cp = cos(pitch), sp = sin(pitch),
                 cy = cos(torso_yaw), sy = sin(torso_yaw);
    const double rows[9] = {cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr,
                            sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr,
                            -sp, cp * sr, cp * cr};
    /* Stage 3 (thesis 3.16-3.49). */
    if (!solve_compute(st->constants, hip, rows, ankle, normal, q, q + 6)) {
        return 0;
    }
    const double *q_left = support_left ? q : q + 6, *q_right = support_left ? q + 6 : q;
    /* FastLegKinematics.fresh_com_and_soles */
    double ml[15], mr[15];
    chain_compute(st->left_params, q_left[0], q_left[1], q_left[2], q_left[3], q_left[4],
                  q_left[5], ml);
    chain_compute(st->right_params, q_right[0], q_right[1], q_right[2], q_right[3],
                  q_right[4], q_right[5], mr);
    const double *um = st->um, inv_m = st->inv_m;
    fk_new[0] = (um[0] + ml[0] + mr[0]) * inv_m;
    fk_new[1] = (um[1] + ml[1] + mr[1]) * inv_m;
    fk_new[2] = (um[2] + ml[2] + mr[2]) * inv_m;
    for (int i = 0; i < 12; i++) {
        fk_new[3 + i] = ml[3 + i];
        fk_new[15 + i] = mr[3 + i];
    }
    support_view(fk_new, support_left, st->hip_t, view_new);
    return 1;
}

/* ------------------------------------------------------------------ ik_step */

static PyObject *math_dist = NULL;   /* math.dist: Python's own rounding of a distance */

/* math.dist(a, b) as a double; -1.0 with an exception set on failure. */
static double
py_dist(PyObject *a, PyObject *b)
{
    PyObject *pair[2] = {a, b};
    PyObject *r = PyObject_Vectorcall(math_dist, pair, 2, NULL);
    if (r == NULL) {
        return -1.0;
    }
    double v = PyFloat_AsDouble(r);
    Py_DECREF(r);
    return v;
}

/* The first three rows of a C-readable 4x4 float64 buffer into rows (12); 0 on success. */
static int
read_pose_rows(PyObject *obj, double *rows)
{
    Py_buffer view;
    if (PyObject_GetBuffer(obj, &view, PyBUF_RECORDS_RO) < 0) {
        PyErr_Clear();
        return -1;
    }
    int ok = view.ndim == 2 && view.shape[0] == 4 && view.shape[1] == 4
             && view.itemsize == 8 && view.format != NULL && strcmp(view.format, "d") == 0;
    if (ok) {
        for (int i = 0; i < 3; i++) {
            for (int j = 0; j < 4; j++) {
                rows[4 * i + j] = *(const double *)((const char *)view.buf
                                                    + i * view.strides[0]
                                                    + j * view.strides[1]);
            }
        }
    }
    PyBuffer_Release(&view);
    return ok ? 0 : -1;
}

/* n floats from a tuple of floats or a 1-D float64 buffer of n (a numpy vector); 0 on
 * success, -1 (no exception) for anything else. */
static int
read_vector(PyObject *obj, double *out, Py_ssize_t n)
{
    if (PyTuple_CheckExact(obj)) {
        if (read_floats(obj, out, n, "vector") < 0) {
            PyErr_Clear();
            return -1;
        }
        return 0;
    }
    Py_buffer view;
    if (PyObject_GetBuffer(obj, &view, PyBUF_RECORDS_RO) < 0) {
        PyErr_Clear();
        return -1;
    }
    int ok = view.ndim == 1 && view.shape[0] == n && view.itemsize == 8
             && view.format != NULL && strcmp(view.format, "d") == 0;
    if (ok) {
        for (Py_ssize_t i = 0; i < n; i++) {
            out[i] = *(const double *)((const char *)view.buf + i * view.strides[0]);
        }
    }
    PyBuffer_Release(&view);
    return ok ? 0 : -1;
}

PyDoc_STRVAR(ik_step_doc,
"ik_step(setup, fk, com, swing_sole, torso_rp, foot_height, clip, yaw_gain, iterations)\n--\n\n"
"naogait.model.ik.LegIK.step's usual cycle, compiled: the targets parsed as\n"
"naogait.model.ik_targets.parse_targets parses a CoM and a torso roll and pitch (tuples of\n"
"floats or float64 vectors) and a 4x4 float64 swing-sole pose; max(1, iterations)\n"
"iterations of LegIK._iterate; the residuals of naogait.model.ik_result.judged_result\n"
"(math.dist's own rounding). setup: the support side's constants packed by\n"
"naogait.model.ik_geometry.kernel_setup; fk: the leg kinematics of the current solution.\n"
"Returns (q_support, q_swing, fk, view, (torso_yaw, com_error, swing_position_error,\n"
"swing_orientation_error, swing_yaw_error, torso_roll_error, torso_pitch_error), reached,\n"
"joints): fk and view as bytes of their 27 doubles (fk may be given so), joints the 26\n"
"angles packed as doubles in NAOqi order (LegIK._q_vector's bytes),\n"
"or None where the targets are of another type or not finite, or stage 3 declines (the\n"
"Python method decides).");

static PyObject *
ik_step(PyObject *module, PyObject *const *args, Py_ssize_t nargs)
{
    (void)module;
    if (nargs != 9) {
        PyErr_SetString(PyExc_TypeError, "ik_step takes nine arguments");
        return NULL;
    }
    IterationSetup st;
    double fk[27];
    int failed = 0;
    const double fh = arg_float(args[5], &failed), clip = arg_float(args[6], &failed),
                 gain = arg_float(args[7], &failed);
    const long iterations = PyLong_AsLong(args[8]);
    if (failed || (iterations == -1 && PyErr_Occurred()) || read_setup(args[0], &st) < 0) {
        return NULL;
    }
    /* fk: the kernel's own packed doubles of the last cycle, or the Python path's tuples */
    if (PyBytes_CheckExact(args[1])) {
        if (PyBytes_GET_SIZE(args[1]) != (Py_ssize_t)sizeof fk) {
            PyErr_SetString(PyExc_TypeError, "fk must be bytes of 27 doubles");
            return NULL;
        }
        memcpy(fk, PyBytes_AS_STRING(args[1]), sizeof fk);
    } else if (read_nested(args[1], fk, FK_SIZES, 5, "fk") < 0) {
        return NULL;
    }
    /* parse_targets: the CoM and roll-pitch (tuples or float64 vectors), a float64 4x4 pose,
     * all finite */
    double c[3], rp[2], t[12];
    if (read_vector(args[2], c, 3) < 0 || read_vector(args[4], rp, 2) < 0) {
        Py_RETURN_NONE;
    }
    if (read_pose_rows(args[3], t) < 0) {
        Py_RETURN_NONE;
    }
    for (int i = 0; i < 3; i++) {
        DECLINE_UNLESS_FINITE(c[i]);
    }
    for (int i = 0; i < 2; i++) {
        DECLINE_UNLESS_FINITE(rp[i]);
    }
    for (int i = 0; i < 12; i++) {
        DECLINE_UNLESS_FINITE(t[i]);
    }
    /* targets_from_floats */
    double nx = t[2], ny = t[6], nz = t[10];
    const double norm = sqrt(nx * nx + ny * ny + nz * nz);
    if (norm > 1e-9 && norm < INFINITY) {
        nx = nx / norm;
        ny = ny / norm;
        nz = nz / norm;
    } else {
        nx = 0.0;
        ny = 0.0;
        nz = 1.0;
    }
    const double lo = -clip;
    double com[3], pos[3];
    const double raw_pos[3] = {t[3], t[7], t[11]};
    for (int i = 0; i < 3; i++) {
        com[i] = c[i] < lo ? lo : (c[i] > clip ? clip : c[i]);
        pos[i] = raw_pos[i] < lo ? lo : (raw_pos[i] > clip ? clip : raw_pos[i]);
    }
    const double rotation[9] = {t[0], t[1], t[2], t[4], t[5], t[6], t[8], t[9], t[10]};
    const double ankle[3] = {pos[0] + fh * nx, pos[1] + fh * ny, pos[2] + fh * nz};
    const double normal[3] = {nx, ny, nz};
    const double yaw = atan2(t[4], t[0]);
    const double roll = rp[0], pitch = rp[1];
    /* the iterations */
    double q[12], fk_new[27], view[27];
    const long n = iterations < 1 ? 1 : iterations;
    for (long k = 0; k < n; k++) {
        if (!iterate_compute(&st, fk, com, yaw, roll, pitch, ankle, normal, gain, q, fk_new,
                             view)) {
            Py_RETURN_NONE;
        }
        memcpy(fk, fk_new, sizeof fk);
    }
    /* judged_result's per-cycle residuals: the distances of the CoM, the swing-sole position
     * and its rotation from their targets as given, by math.dist; the reached parts are also
     * the result's reached (CoM, swing-sole rotation, then position: the same floats) */
    PyObject *reached_parts[3] = {float_tuple(view, 3), float_tuple(view + 24, 3),
                                  float_tuple(view + 15, 9)};
    PyObject *targets[3] = {float_tuple(c, 3), float_tuple(raw_pos, 3),
                            float_tuple(rotation, 9)};
    double dists[3] = {-1.0, -1.0, -1.0};
    int error = 0;
    for (int i = 0; i < 3; i++) {
        if (!error) {
            error = reached_parts[i] == NULL || targets[i] == NULL
                    || ((dists[i] = py_dist(reached_parts[i], targets[i])) == -1.0
                        && PyErr_Occurred());
        }
        Py_XDECREF(targets[i]);
    }
    PyObject *reached = error ? NULL : PyTuple_New(15);
    if (reached != NULL) {
        static const int order[3] = {0, 2, 1};   /* CoM, rotation, position */
        Py_ssize_t k = 0;
        for (int j = 0; j < 3; j++) {
            PyObject *part = reached_parts[order[j]];
            for (Py_ssize_t i = 0; i < PyTuple_GET_SIZE(part); i++) {
                PyObject *v = PyTuple_GET_ITEM(part, i);
                Py_INCREF(v);
                PyTuple_SET_ITEM(reached, k++, v);
            }
        }
    }
    for (int i = 0; i < 3; i++) {
        Py_XDECREF(reached_parts[i]);
    }
    if (reached == NULL) {
        return NULL;
    }
    const double com_err = dists[0], pos_err = dists[1], dist_rot = dists[2];
    const double *torso_rot = view + 6, *swing_rot = view + 15;
    double x = dist_rot / sqrt(8.0);
    const double rot_err = 2.0 * asin(x < 1.0 ? x : 1.0);
    const double two_pi = 2.0 * PI;
    const double yaw_err = py_remainder(yaw - atan2(swing_rot[3], swing_rot[0]) + PI, two_pi)
                           - PI;
    x = -torso_rot[6];
    x = x < 1.0 ? x : 1.0;
    const double torso_pitch = asin(x > -1.0 ? x : -1.0);
    const double torso_roll = atan2(torso_rot[7], torso_rot[8]);
    const double roll_err = fabs(py_remainder(torso_roll - roll + PI, two_pi) - PI);
    const double pitch_err = fabs(torso_pitch - pitch);
    const double errors[7] = {atan2(torso_rot[3], torso_rot[0]), com_err, pos_err, rot_err,
                              yaw_err, roll_err, pitch_err};
    /* LegIK._q_vector's packed doubles: the upper body, the left leg, then the right */
    double *joints = st.joints;
    const int support_left = st.support_left != 0.0;
    memcpy(joints + IK_LEFT_LEG, support_left ? q : q + 6, 6 * sizeof(double));
    memcpy(joints + IK_LEFT_LEG + 6, support_left ? q + 6 : q, 6 * sizeof(double));
    /* the kinematics and the view as packed doubles (naogait.model.ik_geometry
     * .nested_floats reads them as tuples where the Python path needs them) */
    PyObject *items[7] = {float_tuple(q, 6), float_tuple(q + 6, 6),
                          PyBytes_FromStringAndSize((const char *)fk_new, sizeof fk_new),
                          PyBytes_FromStringAndSize((const char *)view, sizeof view),
                          float_tuple(errors, 7), reached,
                          PyBytes_FromStringAndSize((const char *)joints, sizeof st.joints)};
    return steal_tuple(items, 7);
}
