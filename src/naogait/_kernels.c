/* naogait._kernels: the engine's hottest float kernels, compiled.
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
 *                    returns None and the Python function solves it;
 *   ik_step          naogait.model.ik.LegIK.step's usual cycle: the parsing of its targets,
 *                    its iterations (LegIK._iterate: stages 1-3 and the new solution's leg
 *                    kinematics, thesis 3.14-3.49) where stage 3 is that usual case, and the
 *                    residuals of its result (math.dist called for its own rounding); any
 *                    other cycle returns None and the Python method runs it;
 *   attitude_update  the initialised cycle of naogait.balance.attitude.AttitudeEstimator
 *                    .step_rows after its checks (thesis 5.1-5.2: the sole's angular
 *                    velocity, the gravity direction, the double-support test and the two
 *                    plane filters of naogait.balance.attitude_filters.filter_tilt);
 *   landing          naogait.walk.landing.landing, where a planned step lands (thesis 4.3),
 *   nearest_feasible and naogait.walk.reach.nearest_feasible, the footstep region;
 *   command_gate     naogait.command_safety.CommandSafety._passes, the command policy's
 *                    quick check (the simulator's and the LoLA client's);
 *   foot_contacts    naogait.sim.sensors.TrueSensors.contacts' arithmetic (simulator);
 *   sensor_readings  the usual case of naogait.sim.sensor_path.SensorPath.read: encoders,
 *                    IMU and FSR errors (naogait.sim.readings.measure_flat) and the inertial
 *                    board's filter (naogait.sim.imu_board) (simulator);
 *   am_shift         naogait.balance.angular_momentum.AngularMomentumController.step_values
 *                    without a deadband, for a finite tilt (thesis 5.10);
 *   timing_step      naogait.balance.step_timing.StepTimingController.step on the orbit
 *                    (thesis 5.11-5.19), every other case left to the Python method;
 *   torso_in_support naogait.engine.stages.sensing.MeasuredTorsoKinematics' cycle (the legs'
 *                    angles as read and the support leg's chain, thesis 5.2);
 *   adjust_step      naogait.balance.step_adjustment.StepAdjustment.step for a finite input
 *                    (with the footstep region of naogait.walk.reach);
 *   capture_point_cycle  the arithmetic of naogait.balance.capture_point
 *                    .CapturePointEstimator.update_from_legs (the measured capture point);
 *   horner, pose_matrix_into  the swing curve's evaluation and naogait.walk.swing.pose_matrix
 *                    (thesis 4.4, 3.8-3.10);
 *   clip_joints      naogait.engine.stages.joints._clipped, the command within the limits;
 *   offsets_into     the ankle offsets of naogait.balance.swing_levelling.SwingLevelling.step;
 *   swing_sole_tilt  the arithmetic of naogait.engine.stages.joints.SwingLevellingStage
 *                    ._swing_tilt (the swing leg's chain, then the sole's roll and pitch);
 *   carry_over_tilt  that of naogait.balance.attitude.AttitudeEstimator._carry_over (the
 *                    tilt re-expressed in the new support sole at an exchange);
 *   relative_sole    that of naogait.walk.odometry._relative (the encoders' step).
 *
 * The last three replace numpy's 3x3 and 4x4 matrix products. numpy hands those to its BLAS,
 * and OpenBLAS's dgemm kernels on x86-64 with FMA round each entry as fused multiply-adds
 * accumulated from +0.0 in the order of the sum; these kernels call fma() in that order
 * (blas_entry), so they give numpy's floats there. Where a BLAS rounds otherwise (a CPU
 * without FMA, another BLAS), numpy's products themselves differ in the last bit, and the
 * kernels keep the fused rounding. tests/test_fused_kernels.py checks them against exact
 * rational arithmetic rounded once per term, and against numpy where numpy rounds so.
 *
 * Bit-identity rests on three facts: the build turns off floating-point contraction
 * (-ffp-contract=off: no fused multiply-add, which Python's floats never do, except the
 * explicit fma() calls that stand in for numpy's BLAS above) and the
 * builtins that could merge sin and cos into sincos (-fno-builtin); x86-64 and aarch64
 * compute doubles in IEEE double precision; sin, cos, atan2, asin, acos, fmod and sqrt are
 * the C library's, the same functions Python's math module and float remainder call (the
 * distances and norms are Python's own math.dist and math.hypot, called; math.atan2's own
 * special cases, a NaN argument giving the positive NaN, are written out, and where Python
 * raises, for a division by zero or the sine of an infinity, so does the kernel). The tests
 * compare both paths on random and edge inputs, the sign of a zero and of a NaN included.
 *
 * The Python functions stay the reference and the fallback: naogait runs without this
 * module (it is an optional extension; NAOGAIT_PURE_PYTHON=1 turns it off).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <string.h>

#define DECLINE_UNLESS_FINITE(v) do { if (!isfinite(v)) { Py_RETURN_NONE; } } while (0)

/* ------------------------------------------------------------------ helpers */

/* The floats of a tuple of exactly n Python numbers (a tuple subclass, say a NamedTuple,
 * included) into out; 0 on success. */
static int
read_floats(PyObject *tuple, double *out, Py_ssize_t n, const char *what)
{
    if (!PyTuple_Check(tuple) || PyTuple_GET_SIZE(tuple) != n) {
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

/* A tuple of tuples of floats: the lengths in sizes (count of them), the floats in v. */
static PyObject *
nested_tuple(const double *v, const Py_ssize_t *sizes, Py_ssize_t count)
{
    PyObject *t = PyTuple_New(count);
    if (t == NULL) {
        return NULL;
    }
    for (Py_ssize_t i = 0; i < count; i++) {
        PyObject *item = float_tuple(v, sizes[i]);
        if (item == NULL) {
            Py_DECREF(t);
            return NULL;
        }
        PyTuple_SET_ITEM(t, i, item);
        v += sizes[i];
    }
    return t;
}

/* A tuple of the n new references in items (stolen), or NULL with all of them released
 * when any is NULL (a failed allocation) or the tuple cannot be made. */
static PyObject *
steal_tuple(PyObject **items, Py_ssize_t n)
{
    PyObject *t = NULL;
    int complete = 1;
    for (Py_ssize_t i = 0; i < n; i++) {
        complete = complete && items[i] != NULL;
    }
    if (complete) {
        t = PyTuple_New(n);
    }
    for (Py_ssize_t i = 0; i < n; i++) {
        if (t != NULL) {
            PyTuple_SET_ITEM(t, i, items[i]);
        } else {
            Py_XDECREF(items[i]);
        }
    }
    return t;
}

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
    const double px = ps[0], py = ps[1], pz = ps[2];
    double x = com_t[0] - px, y = com_t[1] - py, z = com_t[2] - pz;
    view[0] = s00 * x + s10 * y + s20 * z;
    view[1] = s01 * x + s11 * y + s21 * z;
    view[2] = s02 * x + s12 * y + s22 * z;
    x = hip_t[0] - px; y = hip_t[1] - py; z = hip_t[2] - pz;
    view[3] = s00 * x + s10 * y + s20 * z;
    view[4] = s01 * x + s11 * y + s21 * z;
    view[5] = s02 * x + s12 * y + s22 * z;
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
    x = pw[0] - px; y = pw[1] - py; z = pw[2] - pz;
    view[24] = s00 * x + s10 * y + s20 * z;
    view[25] = s01 * x + s11 * y + s21 * z;
    view[26] = s02 * x + s12 * y + s22 * z;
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
static const Py_ssize_t VIEW_SIZES[5] = {3, 3, 9, 9, 3};

/* The constants of one support side and of both chains, all doubles (no padding), in this
 * order: naogait.model.ik_geometry.kernel_setup packs them, one bytes object per side. */
typedef struct {
    double constants[SOLVE_CONSTANTS];
    double hip_t[3];
    double com_gain;
    double support_left;   /* 1.0 or 0.0 */
    double left_params[NAO_CHAIN_PARAMS];
    double right_params[NAO_CHAIN_PARAMS];
    double um[3];
    double inv_m;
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
"swing_orientation_error, swing_yaw_error, torso_roll_error, torso_pitch_error), reached),\n"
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
    if (failed || (iterations == -1 && PyErr_Occurred()) || read_setup(args[0], &st) < 0
        || read_nested(args[1], fk, FK_SIZES, 5, "fk") < 0) {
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
    PyObject *view_t = nested_tuple(view, VIEW_SIZES, 5);
    if (view_t == NULL) {
        return NULL;
    }
    /* judged_result's per-cycle residuals: the distances of the CoM, the swing-sole position
     * and its rotation from their targets as given, by math.dist */
    PyObject *reached_parts[3] = {PyTuple_GET_ITEM(view_t, 0), PyTuple_GET_ITEM(view_t, 4),
                                  PyTuple_GET_ITEM(view_t, 3)};
    PyObject *targets[3] = {float_tuple(c, 3), float_tuple(raw_pos, 3),
                            float_tuple(rotation, 9)};
    double dists[3] = {-1.0, -1.0, -1.0};
    int error = 0;
    for (int i = 0; i < 3; i++) {
        if (!error) {
            error = targets[i] == NULL
                    || ((dists[i] = py_dist(reached_parts[i], targets[i])) == -1.0
                        && PyErr_Occurred());
        }
        Py_XDECREF(targets[i]);
    }
    if (error) {
        Py_DECREF(view_t);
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
    double reached[15];
    for (int i = 0; i < 3; i++) {
        reached[i] = view[i];             /* CoM */
        reached[12 + i] = view[24 + i];   /* swing-sole position */
    }
    for (int i = 0; i < 9; i++) {
        reached[3 + i] = view[15 + i];    /* swing-sole rotation */
    }
    PyObject *items[6] = {float_tuple(q, 6), float_tuple(q + 6, 6),
                          nested_tuple(fk_new, FK_SIZES, 5), view_t, float_tuple(errors, 7),
                          float_tuple(reached, 15)};
    return steal_tuple(items, 6);
}

/* ------------------------------------------------------------------ foot_contacts */

/* A C-contiguous float64 buffer of at least n doubles (writable if asked); 0 on success,
 * -1 (no exception) for anything else, the view then released. */
static int
get_doubles(PyObject *obj, Py_buffer *view, Py_ssize_t n, int writable)
{
    if (PyObject_GetBuffer(obj, view, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT
                           | (writable ? PyBUF_WRITABLE : 0)) < 0) {
        PyErr_Clear();
        return -1;
    }
    if (view->itemsize != 8 || view->format == NULL || strcmp(view->format, "d") != 0
        || view->len < n * 8) {
        PyBuffer_Release(view);
        return -1;
    }
    return 0;
}

/* get_doubles of args[which[i]] (at least sizes[i] doubles; the first writable if
 * first_writable) into views[i], i < n, stopping at the first that does not fit. Returns how
 * many were taken: n when all fit; release_doubles releases that many either way. */
static int
get_all_doubles(PyObject *const *args, const int *which, const Py_ssize_t *sizes, int n,
                int first_writable, Py_buffer *views)
{
    int got = 0;
    while (got < n && get_doubles(args[which[got]], &views[got], sizes[got],
                                  got == 0 && first_writable) == 0) {
        got++;
    }
    return got;
}

static void
release_doubles(Py_buffer *views, int got)
{
    for (int i = 0; i < got; i++) {
        PyBuffer_Release(&views[i]);
    }
}

/* The n ints of a tuple of exactly n Python ints into out; 0 on success. */
static int
read_indices(PyObject *tuple, Py_ssize_t *out, Py_ssize_t n, const char *what)
{
    if (!PyTuple_CheckExact(tuple) || PyTuple_GET_SIZE(tuple) != n) {
        PyErr_Format(PyExc_TypeError, "%s must be a tuple of %zd ints", what, n);
        return -1;
    }
    for (Py_ssize_t i = 0; i < n; i++) {
        out[i] = PyLong_AsSsize_t(PyTuple_GET_ITEM(tuple, i));
        if (out[i] == -1 && PyErr_Occurred()) {
            return -1;
        }
    }
    return 0;
}

PyDoc_STRVAR(foot_contacts_doc,
"foot_contacts(out, sensordata, site_xpos, site_xmat, layout, pinv)\n--\n\n"
"naogait.sim.sensors.TrueSensors.contacts' arithmetic, compiled: the 23 floats of the\n"
"foot contact (force 2, cop_world 6, cop_in_sole 4, fsr 8, zmp_world 3) written into\n"
"out, a float64 buffer of 23. layout: the left and right soles' netforce sensor\n"
"addresses, their sole sites and the robot-floor and ball contact sensor addresses (six\n"
"ints); pinv: the two feet's FSR pseudo-inverse rows, 24 floats. Returns\n"
"(other_contact, ball_contact), or None where a buffer or an address does not fit (the\n"
"Python method decides).");

static PyObject *
foot_contacts(PyObject *module, PyObject *const *args, Py_ssize_t nargs)
{
    (void)module;
    if (nargs != 6) {
        PyErr_SetString(PyExc_TypeError, "foot_contacts takes six arguments");
        return NULL;
    }
    Py_ssize_t ix[6];
    if (read_indices(args[4], ix, 6, "layout") < 0) {
        return NULL;
    }
    double pinv[24];
    if (read_floats(args[5], pinv, 24, "pinv") < 0) {
        return NULL;
    }
    Py_buffer views[4];   /* out, sensordata, site_xpos, site_xmat */
    static const int which[4] = {0, 1, 2, 3};
    static const Py_ssize_t sizes[4] = {23, 0, 0, 0};
    const int got = get_all_doubles(args, which, sizes, 4, 1, views);
    if (got < 4) {
        release_doubles(views, got);
        Py_RETURN_NONE;
    }
    const Py_ssize_t n_sd = views[1].len / 8, n_sites = views[2].len / 24;
    int fits = views[3].len / 72 >= n_sites;
    for (int k = 0; k < 2; k++) {
        fits = fits && ix[k] >= 0 && ix[k] + 7 <= n_sd && ix[2 + k] >= 0 && ix[2 + k] < n_sites;
    }
    fits = fits && ix[4] >= 0 && ix[4] < n_sd && ix[5] >= 0 && ix[5] < n_sd;
    PyObject *result = NULL;
    if (!fits) {
        result = Py_None;
        Py_INCREF(result);
    } else {
        const double *sd = (const double *)views[1].buf,
                     *site_xpos = (const double *)views[2].buf,
                     *site_xmat = (const double *)views[3].buf;
        double *out = (double *)views[0].buf;
        const double nan = NAN;
        const double init[23] = {0.0, 0.0, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan,
                                 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, nan, nan, nan};
        memcpy(out, init, sizeof init);
        for (int k = 0; k < 2; k++) {
            const double *c = sd + ix[k];
            const double found = c[0], fz = fabs(c[3]), cx = c[4], cy = c[5], cz = c[6];
            if (found <= 0.0 || fz <= 1e-6) {
                continue;
            }
            out[k] = fz;
            out[2 + 3 * k] = cx;
            out[3 + 3 * k] = cy;
            out[4 + 3 * k] = cz;
            const double *p = site_xpos + 3 * ix[2 + k], *r = site_xmat + 9 * ix[2 + k];
            const double dx = cx - p[0], dy = cy - p[1], dz = cz - p[2];
            const double lx = r[0] * dx + r[3] * dy + r[6] * dz;
            const double ly = r[1] * dx + r[4] * dy + r[7] * dz;
            out[8 + 2 * k] = lx;
            out[9 + 2 * k] = ly;
            const double *a = pinv + 12 * k;
            double s[4];
            for (int j = 0; j < 4; j++) {
                const double v = fz * (a[3 * j] + a[3 * j + 1] * lx + a[3 * j + 2] * ly);
                s[j] = v > 0.0 ? v : 0.0;
            }
            const double total = s[0] + s[1] + s[2] + s[3];
            const double scale = total > 0.0 ? fz / total : 0.0;
            for (int j = 0; j < 4; j++) {
                out[12 + 4 * k + j] = s[j] * scale;
            }
        }
        const double total = out[0] + out[1];
        if (total > 1e-6) {
            const double wl = out[0] / total, wr = out[1] / total;
            if (wl != 0.0 && wr != 0.0) {
                out[20] = out[2] * wl + out[5] * wr;
                out[21] = out[3] * wl + out[6] * wr;
                out[22] = out[4] * wl + out[7] * wr;
            } else if (wl != 0.0) {
                out[20] = out[2] * wl + 0.0;
                out[21] = out[3] * wl + 0.0;
                out[22] = out[4] * wl + 0.0;
            } else {
                out[20] = 0.0 + out[5] * wr;
                out[21] = 0.0 + out[6] * wr;
                out[22] = 0.0 + out[7] * wr;
            }
        }
        const double n_soles = sd[ix[0]] + sd[ix[1]];
        result = Py_BuildValue("(OO)", sd[ix[4]] > n_soles ? Py_True : Py_False,
                               sd[ix[5]] > 0.0 ? Py_True : Py_False);
    }
    release_doubles(views, got);
    return result;
}

/* ------------------------------------------------------------------ sensor_readings */

static PyObject *math_hypot = NULL;  /* math.hypot: Python's own rounding of a norm */

/* math.hypot(x, y) as a double; -1.0 with an exception set on failure. */
static double
py_hypot(double x, double y)
{
    PyObject *px = PyFloat_FromDouble(x), *py = PyFloat_FromDouble(y);
    double v = -1.0;
    if (px != NULL && py != NULL) {
        PyObject *pair[2] = {px, py};
        PyObject *r = PyObject_Vectorcall(math_hypot, pair, 2, NULL);
        if (r != NULL) {
            v = PyFloat_AsDouble(r);
            Py_DECREF(r);
        }
    }
    Py_XDECREF(px);
    Py_XDECREF(py);
    return v;
}

/* Python's math.atan2 (CPython's m_atan2): a NaN argument gives the positive quiet NaN and
 * the infinities and zeros are decided before the C library's atan2 is called, so that the
 * special cases and the sign of a NaN are Python's. */
static double
py_atan2(double y, double x)
{
    if (isnan(x) || isnan(y)) {
        return NAN;
    }
    if (isinf(y)) {
        if (isinf(x)) {
            return copysign(copysign(1.0, x) == 1.0 ? 0.25 * PI : 0.75 * PI, y);
        }
        return copysign(0.5 * PI, y);
    }
    if (isinf(x) || y == 0.0) {
        return copysign(copysign(1.0, x) == 1.0 ? 0.0 : PI, y);
    }
    return atan2(y, x);
}

/* Python's math.sin and math.cos of x: ValueError for an infinite x; 0 on success. */
static int
py_sin_cos(double x, double *s, double *c)
{
    if (isinf(x)) {
        PyErr_SetString(PyExc_ValueError, "math domain error");
        return -1;
    }
    *c = cos(x);
    *s = sin(x);
    return 0;
}

/* v clipped as measure_flat clips: r if r <= v, then q if q >= v (a NaN stays NaN). */
static double
clip_reading(double v, double r, double q)
{
    v = r <= v ? r : v;
    return q >= v ? q : v;
}

PyDoc_STRVAR(sensor_readings_doc,
"sensor_readings(out, qpos, span, starts, encoder_step, sensordata, gyro_adr,\n"
"                accel_adr, fsr, constants, normals, board, angles)\n--\n\n"
"naogait.sim.sensor_path.SensorPath.read's arithmetic in the usual case, compiled: into\n"
"out (float64, 42) the joint output angles (TrueSensors.joint_positions by its reduceat\n"
"groups of one or two hinges of qpos[start:stop], span = (start, stop), starts the 26\n"
"group starts in it, then\n"
"quantised by encoder_step as naogait.sim.gap.quantize does), the gyro, accelerometer\n"
"and FSR readings of naogait.sim.readings.measure_flat (constants: its 30 IMU, 3 shared\n"
"and 16 FSR constants flattened, 49 floats; normals: the cycle's 14 normal draws; fsr:\n"
"the true FSR loads, 8) and the inertial board's roll and pitch of\n"
"naogait.sim.imu_board.ImuBoardFilter.update_floats (board: (time constant, period);\n"
"angles: its last (roll, pitch) or None). Returns the board's new (roll, pitch), or None\n"
"where a buffer, an address or a group does not fit (the Python method decides).");

static PyObject *
sensor_readings(PyObject *module, PyObject *const *args, Py_ssize_t nargs)
{
    (void)module;
    if (nargs != 13) {
        PyErr_SetString(PyExc_TypeError, "sensor_readings takes thirteen arguments");
        return NULL;
    }
    Py_ssize_t starts[26];
    if (read_indices(args[3], starts, 26, "starts") < 0) {
        return NULL;
    }
    PyObject *span = args[2];
    if (!PyTuple_CheckExact(span) || PyTuple_GET_SIZE(span) != 2) {
        PyErr_SetString(PyExc_TypeError, "span must be a tuple of two ints");
        return NULL;
    }
    const Py_ssize_t span_start = PyLong_AsSsize_t(PyTuple_GET_ITEM(span, 0)),
                     span_stop = PyLong_AsSsize_t(PyTuple_GET_ITEM(span, 1)),
                     gyro_adr = PyLong_AsSsize_t(args[6]), accel_adr = PyLong_AsSsize_t(args[7]);
    if (PyErr_Occurred()) {
        return NULL;
    }
    int failed = 0;
    const double encoder_step = arg_float(args[4], &failed);
    double constants[49], board[2], angles[2];
    if (failed || read_floats(args[9], constants, 49, "constants") < 0
        || read_floats(args[11], board, 2, "board") < 0) {
        return NULL;
    }
    const int started = args[12] != Py_None;
    if (started && read_floats(args[12], angles, 2, "angles") < 0) {
        return NULL;
    }
    Py_buffer views[5];   /* out, qpos, sensordata, fsr, normals */
    static const int which[5] = {0, 1, 5, 8, 10};
    static const Py_ssize_t sizes[5] = {42, 0, 0, 8, 14};
    const int got = get_all_doubles(args, which, sizes, 5, 1, views);
    PyObject *result = NULL;
    int fits = got == 5;
    const Py_ssize_t n_q = fits ? views[1].len / 8 : 0, n_sd = fits ? views[2].len / 8 : 0;
    fits = fits && span_start >= 0 && span_stop <= n_q && gyro_adr >= 0
           && gyro_adr + 3 <= n_sd && accel_adr >= 0 && accel_adr + 3 <= n_sd;
    Py_ssize_t ends[26];
    for (int i = 0; fits && i < 26; i++) {
        ends[i] = i < 25 ? starts[i + 1] : span_stop - span_start;
        fits = starts[i] >= 0 && (ends[i] - starts[i] == 1 || ends[i] - starts[i] == 2)
               && span_start + ends[i] <= span_stop;
    }
    if (!fits) {
        result = Py_None;
        Py_INCREF(result);
    } else {
        double *out = (double *)views[0].buf;
        const double *q = (const double *)views[1].buf + span_start,
                     *sd = (const double *)views[2].buf, *fsr_true = (const double *)views[3].buf,
                     *n = (const double *)views[4].buf;
        /* the joints: motor (+ play), then step * rint(v / step) */
        for (int i = 0; i < 26; i++) {
            double v = q[starts[i]];
            if (ends[i] - starts[i] == 2) {
                v = v + q[starts[i] + 1];
            }
            out[i] = v;
        }
        if (!(encoder_step <= 0.0)) {  /* quantize: a no-op for step <= 0 */
            for (int i = 0; i < 26; i++) {
                out[i] = nearbyint(out[i] / encoder_step) * encoder_step;
            }
        }
        /* measure_flat: the IMU axes k x + o + s n clipped, the accelerometer quantised */
        const double x[6] = {sd[gyro_adr], sd[gyro_adr + 1], sd[gyro_adr + 2], sd[accel_adr],
                             sd[accel_adr + 1], sd[accel_adr + 2]};
        const double step = constants[30], std = constants[31], top = constants[32];
        double meas[14];
        for (int i = 0; i < 6; i++) {
            const double *c = constants + 5 * i;   /* k, o, s, r, -r */
            double v = clip_reading(c[0] * x[i] + c[1] + c[2] * n[i], c[3], c[4]);
            if (i >= 3) {
                v = v / step;
                v = step * (isfinite(v) ? copysign(nearbyint(v), v) : v);
            }
            meas[i] = v;
        }
        for (int i = 0; i < 8; i++) {
            const double k = constants[33 + 2 * i], b = constants[34 + 2 * i];
            double v = fsr_true[i] - b;
            v = k * (v <= 0.0 ? 0.0 : v) + std * n[6 + i];
            v = v <= 0.0 ? 0.0 : v;
            meas[6 + i] = top <= v ? top : v;
        }
        /* the inertial board's complementary filter */
        const double gx = meas[0], gy = meas[1], gz = meas[2], ax = meas[3], ay = meas[4],
                     az = meas[5];
        const double acc_roll = py_atan2(ay, az);
        const double norm = py_hypot(ay, az);
        if (norm == -1.0 && PyErr_Occurred()) {
            goto done;
        }
        const double acc_pitch = py_atan2(-ax, norm);
        double roll = acc_roll, pitch = acc_pitch;
        if (started) {
            const double tau = board[0], dt = board[1];
            roll = angles[0];
            pitch = angles[1];
            double sp, cp, sr, cr;
            if (py_sin_cos(pitch, &sp, &cp) < 0 || py_sin_cos(roll, &sr, &cr) < 0) {
                goto done;  /* math.cos of an infinite angle: ValueError, as in Python */
            }
            cp = 1e-3 > cp ? 1e-3 : cp;
            const double roll_rate = gx + (sr * gy + cr * gz) * sp / cp;
            const double pitch_rate = cr * gy - sr * gz;
            const double alpha = dt / (tau + dt);
            roll = (1.0 - alpha) * (roll + dt * roll_rate) + alpha * acc_roll;
            pitch = (1.0 - alpha) * (pitch + dt * pitch_rate) + alpha * acc_pitch;
        }
        memcpy(out + 26, meas, sizeof meas);
        out[40] = roll;
        out[41] = pitch;
        const double new_angles[2] = {roll, pitch};
        result = float_tuple(new_angles, 2);
    }
done:
    release_doubles(views, got);
    return result;
}

/* ------------------------------------------------------------------ command_gate */

/* numpy's clip(v, lo, hi) = minimum(maximum(v, lo), hi), a NaN propagated by both. */
static double
np_clip(double v, double lo, double hi)
{
    double c = (isnan(v) || isnan(lo)) ? NAN : (v > lo ? v : lo);
    return (isnan(c) || isnan(hi)) ? NAN : (c < hi ? c : hi);
}

PyDoc_STRVAR(command_gate_doc,
"command_gate(q, kp, last_q, gate_low, gate_high)\n--\n\n"
"naogait.command_safety.CommandSafety._passes, compiled: True if v = [q, q - last_q, kp]\n"
"equals numpy's clip(v, gate_low, gate_high) in every entry (the positions q, the last\n"
"positions last_q and the stiffness kp float64 vectors of n, the bounds of 3 n). Returns\n"
"None where a buffer does not fit (the Python method decides).");

static PyObject *
command_gate(PyObject *module, PyObject *const *args, Py_ssize_t nargs)
{
    (void)module;
    if (nargs != 5) {
        PyErr_SetString(PyExc_TypeError, "command_gate takes five arguments");
        return NULL;
    }
    Py_buffer views[5];   /* q, kp, last_q, gate_low, gate_high */
    static const int which[5] = {0, 1, 2, 3, 4};
    static const Py_ssize_t sizes[5] = {0, 0, 0, 0, 0};
    const int got = get_all_doubles(args, which, sizes, 5, 0, views);
    PyObject *result = Py_None;
    if (got == 5) {
        const Py_ssize_t n = views[0].len / 8;
        if (n > 0 && views[0].len == n * 8 && views[1].len == n * 8 && views[2].len == n * 8
            && views[3].len == 3 * n * 8 && views[4].len == 3 * n * 8) {
            const double *q = views[0].buf, *kp = views[1].buf, *last = views[2].buf,
                         *lo = views[3].buf, *hi = views[4].buf;
            int passes = 1;
            for (Py_ssize_t i = 0; passes && i < n; i++) {
                const double step = q[i] - last[i];
                passes = np_clip(q[i], lo[i], hi[i]) == q[i]
                         && np_clip(step, lo[n + i], hi[n + i]) == step
                         && np_clip(kp[i], lo[2 * n + i], hi[2 * n + i]) == kp[i];
            }
            result = passes ? Py_True : Py_False;
        }
    }
    release_doubles(views, got);
    Py_INCREF(result);
    return result;
}

/* ------------------------------------------------------------------ attitude_update */

/* The slots of naogait.balance.attitude_filters._PlaneFilter this kernel reads and writes,
 * interned at import. */
enum { F_ANGLE, F_RATE, F_P00, F_P01, F_P11, F_Q00, F_Q01, F_Q11, F_T, F_COUNT };
static const char *const FILTER_SLOTS[F_COUNT] = {"angle", "rate", "p00", "p01", "p11",
                                                  "q00", "q01", "q11", "t"};
static PyObject *filter_names[F_COUNT];

/* A plane filter's nine floats; 0 on success. */
static int
read_filter(PyObject *filter, double *f)
{
    for (int i = 0; i < F_COUNT; i++) {
        PyObject *v = PyObject_GetAttr(filter, filter_names[i]);
        if (v == NULL) {
            return -1;
        }
        f[i] = PyFloat_AsDouble(v);
        Py_DECREF(v);
        if (f[i] == -1.0 && PyErr_Occurred()) {
            return -1;
        }
    }
    return 0;
}

/* The filter's state (angle, rate, p00, p01, p11) written back; 0 on success. */
static int
write_filter(PyObject *filter, const double *f)
{
    for (int i = F_ANGLE; i <= F_P11; i++) {
        PyObject *v = PyFloat_FromDouble(f[i]);
        if (v == NULL) {
            return -1;
        }
        const int failed = PyObject_SetAttr(filter, filter_names[i], v);
        Py_DECREF(v);
        if (failed) {
            return -1;
        }
    }
    return 0;
}

/* _PlaneFilter.predict: the angle by the rate, then predict_covariance. */
static void
filter_predict(double *f)
{
    const double t = f[F_T], p00 = f[F_P00], p01 = f[F_P01], p11 = f[F_P11];
    f[F_ANGLE] += t * f[F_RATE];
    f[F_P00] = p00 + 2.0 * t * p01 + t * t * p11 + f[F_Q00];
    f[F_P01] = p01 + t * p11 + f[F_Q01];
    f[F_P11] = p11 + f[F_Q11];
}

/* Python's float division: ZeroDivisionError for a zero divisor; 0 on success. */
static int
py_divide(double a, double b, double *out)
{
    if (b == 0.0) {
        PyErr_SetString(PyExc_ZeroDivisionError, "float division by zero");
        return -1;
    }
    *out = a / b;
    return 0;
}

/* _PlaneFilter.update: the angle measurement (none if has_angle is 0), then the rate's;
 * 0 on success, -1 with ZeroDivisionError as Python raises it. */
static int
filter_update(double *f, int has_angle, double angle, double angle_var, double rate,
              double rate_var)
{
    double a = f[F_ANGLE], r = f[F_RATE], p00 = f[F_P00], p01 = f[F_P01], p11 = f[F_P11];
    double k0, k1;
    if (has_angle) {
        const double s = p00 + angle_var;
        if (py_divide(p00, s, &k0) < 0 || py_divide(p01, s, &k1) < 0) {
            return -1;
        }
        const double innov = angle - a;
        a += k0 * innov;
        r += k1 * innov;
        const double n00 = p00 - k0 * p00, n01 = p01 - k0 * p01, n11 = p11 - k1 * p01;
        p00 = n00;
        p01 = n01;
        p11 = n11;
    }
    const double s = p11 + rate_var;
    if (py_divide(p01, s, &k0) < 0 || py_divide(p11, s, &k1) < 0) {
        return -1;
    }
    const double innov = rate - r;
    f[F_ANGLE] = a + k0 * innov;
    f[F_RATE] = r + k1 * innov;
    f[F_P00] = p00 - k0 * p01;
    f[F_P01] = p01 - k0 * p11;
    f[F_P11] = p11 - k1 * p11;
    return 0;
}

PyDoc_STRVAR(attitude_update_doc,
"attitude_update(rows, prev, gyro, accel, fsr, sag, front, constants)\n--\n\n"
"The initialised estimator's cycle of naogait.balance.attitude.AttitudeEstimator.step_rows\n"
"after its checks, compiled: the sole's angular velocity from the calibrated gyro (3\n"
"floats) and R_sole_torso (rows, three tuples of three floats) less the torso's rate\n"
"relative to the sole from the last cycle's rows (prev, or None), the gravity direction\n"
"from the calibrated accelerometer (3 floats), the double-support test on the FSR loads\n"
"(fsr, a float64 vector of 8) and naogait.balance.attitude_filters.filter_tilt on the two\n"
"plane filters sag and front, whose state it updates. constants: (half rate, gravity,\n"
"accel magnitude gate, contact force threshold, var sag, var front, var double, var rate,\n"
"largest Euler pitch). Returns the double-support flag, or None where rows or prev are\n"
"not tuples of tuples of floats or fsr does not fit (the Python method decides; nothing\n"
"was changed).");

static PyObject *
attitude_update(PyObject *module, PyObject *const *args, Py_ssize_t nargs)
{
    (void)module;
    if (nargs != 8) {
        PyErr_SetString(PyExc_TypeError, "attitude_update takes eight arguments");
        return NULL;
    }
    static const Py_ssize_t ROWS[3] = {3, 3, 3};
    double r[9], p[9], g[3], a[3], c[9], fs[F_COUNT], ff[F_COUNT];
    const int has_prev = args[1] != Py_None;
    if (read_floats(args[2], g, 3, "gyro") < 0 || read_floats(args[3], a, 3, "accel") < 0
        || read_floats(args[7], c, 9, "constants") < 0) {
        return NULL;
    }
    if (read_nested(args[0], r, ROWS, 3, "rows") < 0
        || (has_prev && read_nested(args[1], p, ROWS, 3, "prev") < 0)) {
        PyErr_Clear();  /* rows of lists, say: the Python method decides */
        Py_RETURN_NONE;
    }
    Py_buffer fsr_v;
    if (get_doubles(args[4], &fsr_v, 8, 0) < 0) {
        Py_RETURN_NONE;
    }
    double fsr[8];
    memcpy(fsr, fsr_v.buf, sizeof fsr);
    PyBuffer_Release(&fsr_v);
    if (read_filter(args[5], fs) < 0 || read_filter(args[6], ff) < 0) {
        return NULL;
    }
    const double half_rate = c[0], gravity = c[1], gate = c[2], threshold = c[3],
                 var_sag = c[4], var_front = c[5], var_double = c[6], var_rate = c[7],
                 max_pitch = c[8];
    const double r00 = r[0], r01 = r[1], r02 = r[2], r10 = r[3], r11 = r[4], r12 = r[5],
                 r20 = r[6], r21 = r[7], r22 = r[8];
    const double gx = g[0], gy = g[1], gz = g[2], fx = a[0], fy = a[1], fz = a[2];
    /* the sole's angular velocity in the sole frame: R w_gyro - w_rel */
    double wx = r00 * gx + r01 * gy + r02 * gz;
    double wy = r10 * gx + r11 * gy + r12 * gz;
    double wz = r20 * gx + r21 * gy + r22 * gz;
    if (has_prev) {
        const double p00 = p[0], p01 = p[1], p02 = p[2], p10 = p[3], p11 = p[4], p12 = p[5],
                     p20 = p[6], p21 = p[7], p22 = p[8];
        wx -= ((r20 * p10 + r21 * p11 + r22 * p12) - (r10 * p20 + r11 * p21 + r12 * p22))
              * half_rate;
        wy -= ((r00 * p20 + r01 * p21 + r02 * p22) - (r20 * p00 + r21 * p01 + r22 * p02))
              * half_rate;
        wz -= ((r10 * p00 + r11 * p01 + r12 * p02) - (r00 * p10 + r01 * p11 + r02 * p12))
              * half_rate;
    }
    /* the gravity direction in the sole frame */
    const double ux = r00 * fx + r01 * fy + r02 * fz;
    const double uy = r10 * fx + r11 * fy + r12 * fz;
    const double uz = r20 * fx + r21 * fy + r22 * fz;
    const double norm = sqrt(ux * ux + uy * uy + uz * uz);
    const int accel_ok = fabs(norm - gravity) <= gate;
    double pitch_acc = 0.0;
    if (accel_ok) {
        const double h = py_hypot(uy, uz);
        if (h == -1.0 && PyErr_Occurred()) {
            return NULL;
        }
        pitch_acc = py_atan2(-ux, h);
    }
    const int dbl = (fsr[0] + fsr[1] + fsr[2] + fsr[3] > threshold)
                    && (fsr[4] + fsr[5] + fsr[6] + fsr[7] > threshold);
    int has_roll = 1;
    double roll_acc = 0.0, roll_var = var_double;
    if (!dbl) {
        has_roll = accel_ok;
        roll_acc = accel_ok ? py_atan2(uy, uz) : 0.0;
        roll_var = var_front;
    }
    /* filter_tilt: predict both, the rates at the predicted angles, the two updates */
    filter_predict(fs);
    filter_predict(ff);
    double sr, cr;
    if (py_sin_cos(ff[F_ANGLE], &sr, &cr) < 0) {
        return NULL;
    }
    double clipped = fs[F_ANGLE] < max_pitch ? fs[F_ANGLE] : max_pitch;  /* min(MAX, pitch) */
    clipped = clipped > -max_pitch ? clipped : -max_pitch;               /* max(-MAX, .) */
    const double tp = tan(clipped);
    if (filter_update(fs, accel_ok, pitch_acc, var_sag, cr * wy - sr * wz, var_rate) < 0
        || filter_update(ff, has_roll, roll_acc, roll_var, wx + tp * (sr * wy + cr * wz),
                         var_rate) < 0
        || write_filter(args[5], fs) < 0 || write_filter(args[6], ff) < 0) {
        return NULL;
    }
    return PyBool_FromLong(dbl);
}

/* ------------------------------------------------------------------ landing */

/* Python's math.hypot of two floats into *out; 0 on success. */
static int
hypot_of(double x, double y, double *out)
{
    *out = py_hypot(x, y);
    return (*out == -1.0 && PyErr_Occurred()) ? -1 : 0;
}

/* naogait.walk.reach._nearest_in_disk_halfplane: the nearest point to p in the disk of
 * centre h and radius r cut by n . (q - a) <= 0. Returns 1 with q, 0 for an empty set, -1
 * with an exception. */
static int
nearest_in_disk_halfplane(double px, double py, double hx, double hy, double r, double ax,
                          double ay, double nx, double ny, double *q)
{
    const double dist = nx * (px - ax) + ny * (py - ay);
    double qx = px, qy = py, d;
    if (dist > 0.0) {
        qx = px - dist * nx;
        qy = py - dist * ny;
    }
    if (hypot_of(qx - hx, qy - hy, &d) < 0) {
        return -1;
    }
    if (d <= r) {
        q[0] = qx;
        q[1] = qy;
        return 1;
    }
    double dh;
    if (hypot_of(px - hx, py - hy, &dh) < 0) {
        return -1;
    }
    if (dh > r) {
        qx = hx + (px - hx) * r / dh;
        qy = hy + (py - hy) * r / dh;
        if (nx * (qx - ax) + ny * (qy - ay) <= 0.0) {
            q[0] = qx;
            q[1] = qy;
            return 1;
        }
    }
    const double e = nx * (hx - ax) + ny * (hy - ay);
    if (fabs(e) > r) {
        if (e > 0.0) {
            return 0;
        }
        q[0] = hx;
        q[1] = hy;
        return 1;
    }
    const double half = sqrt(r * r - e * e);
    const double fx = hx - e * nx, fy = hy - e * ny;
    const double tx = -ny, ty = nx;
    const double c0x = fx + half * tx, c0y = fy + half * ty;
    const double c1x = fx - half * tx, c1y = fy - half * ty;
    double d0, d1;
    if (hypot_of(c0x - px, c0y - py, &d0) < 0 || hypot_of(c1x - px, c1y - py, &d1) < 0) {
        return -1;
    }
    const int second = d1 < d0;   /* min(): the first of equal keys */
    q[0] = second ? c1x : c0x;
    q[1] = second ? c1y : c0y;
    return 1;
}

/* The limits of a footstep region, in naogait.walk.reach.FootstepLimits' field order. */
enum { L_HIP, L_TOE, L_HEEL, L_INNER, L_REACH, L_COUNT };

/* naogait.walk.reach.nearest_feasible: out = (x, y), the return 1 if clipped, 0 if not, -1
 * with an exception. */
static int
nearest_feasible_compute(const double *lim, double sign, double x, double y, double yaw,
                         double *out)
{
    const double d = 2.0 * lim[L_HIP] * sign;
    double sh, ch, sy, cy;
    if (py_sin_cos(0.5 * yaw, &sh, &ch) < 0) {
        return -1;
    }
    const double hx = -d * sh, hy = d * ch;
    const double cx = sign * yaw >= 0.0 ? lim[L_HEEL] : lim[L_TOE];
    const double w = lim[L_INNER];
    if (py_sin_cos(yaw, &sy, &cy) < 0) {
        return -1;
    }
    const double ax = cx - (cy * cx + sy * sign * w);
    const double ay = sign * w - (sy * cx - cy * sign * w);
    const double n[4] = {0.0, -sign, sign * sy, -sign * cy};
    const double r = lim[L_REACH];
    double dist;
    if (hypot_of(x - hx, y - hy, &dist) < 0) {
        return -1;
    }
    if (!(dist > r + 0.0)) {
        const double dx = x - ax, dy = y - ay;
        if (!(n[0] * dx + n[1] * dy > 0.0 && n[2] * dx + n[3] * dy > 0.0)) {
            out[0] = x;
            out[1] = y;
            return 0;
        }
    }
    int have = 0;
    double best[2] = {0.0, 0.0}, best_d = 0.0;
    for (int k = 0; k < 2; k++) {
        double q[2];
        const int found = nearest_in_disk_halfplane(x, y, hx, hy, r, ax, ay, n[2 * k],
                                                    n[2 * k + 1], q);
        if (found < 0) {
            return -1;
        }
        if (!found) {
            continue;
        }
        double dq;
        if (hypot_of(q[0] - x, q[1] - y, &dq) < 0) {
            return -1;
        }
        if (have) {  /* hypot(best - p), as Python evaluates it again */
            if (hypot_of(best[0] - x, best[1] - y, &best_d) < 0) {
                return -1;
            }
        }
        if (!have || dq < best_d) {
            best[0] = q[0];
            best[1] = q[1];
            have = 1;
        }
    }
    if (!have) {
        out[0] = hx;
        out[1] = hy;
    } else {
        out[0] = best[0];
        out[1] = best[1];
    }
    return 1;
}

PyDoc_STRVAR(nearest_feasible_doc,
"nearest_feasible(limits, side_sign, x, y, yaw)\n--\n\n"
"naogait.walk.reach.nearest_feasible, compiled: limits the five floats of a\n"
"FootstepLimits in its field order. Returns (x, y, clipped).");

static PyObject *
nearest_feasible(PyObject *module, PyObject *const *args, Py_ssize_t nargs)
{
    (void)module;
    if (nargs != 5) {
        PyErr_SetString(PyExc_TypeError, "nearest_feasible takes five arguments");
        return NULL;
    }
    double lim[L_COUNT], out[2];
    int failed = 0;
    if (read_floats(args[0], lim, L_COUNT, "limits") < 0) {
        return NULL;
    }
    const double sign = arg_float(args[1], &failed), x = arg_float(args[2], &failed),
                 y = arg_float(args[3], &failed), yaw = arg_float(args[4], &failed);
    if (failed) {
        return NULL;
    }
    const int clipped = nearest_feasible_compute(lim, sign, x, y, yaw, out);
    if (clipped < 0) {
        return NULL;
    }
    return Py_BuildValue("(ddO)", out[0], out[1], clipped ? Py_True : Py_False);
}

PyDoc_STRVAR(landing_doc,
"landing(odometry, support, move_x, move_y, move_yaw, sign, limits)\n--\n\n"
"naogait.walk.landing.landing, compiled: odometry and support (x, y, yaw) tuples, limits\n"
"the five floats of a FootstepLimits in its field order. Returns the landing pose's\n"
"(x, y, yaw), then the robot's pose after the step (x, y, yaw), then whether the target\n"
"was moved into the footstep region: a tuple of six floats and a bool.");

static PyObject *
landing(PyObject *module, PyObject *const *args, Py_ssize_t nargs)
{
    (void)module;
    if (nargs != 7) {
        PyErr_SetString(PyExc_TypeError, "landing takes seven arguments");
        return NULL;
    }
    double o[3], sp[3], lim[L_COUNT];
    int failed = 0;
    if (read_floats(args[0], o, 3, "odometry") < 0
        || read_floats(args[1], sp, 3, "support") < 0
        || read_floats(args[6], lim, L_COUNT, "limits") < 0) {
        return NULL;
    }
    const double move_x = arg_float(args[2], &failed), move_y = arg_float(args[3], &failed),
                 move_yaw = arg_float(args[4], &failed), sign = arg_float(args[5], &failed);
    if (failed) {
        return NULL;
    }
    const double w = lim[L_HIP], side_y = sign * w;
    double s, c;
    /* m = O (+) move */
    if (py_sin_cos(o[2], &s, &c) < 0) {
        return NULL;
    }
    const double mx = o[0] + c * move_x - s * move_y;
    const double my = o[1] + s * move_x + c * move_y;
    const double myaw = o[2] + move_yaw;
    /* target = m (+) (0, s w, 0) */
    if (py_sin_cos(myaw, &s, &c) < 0) {
        return NULL;
    }
    double tx = mx + c * 0.0 - s * side_y, ty = my + s * 0.0 + c * side_y, tyaw = myaw + 0.0;
    /* rel = support^-1 (+) target, moved into the footstep region */
    if (py_sin_cos(sp[2], &s, &c) < 0) {
        return NULL;
    }
    const double px = tx - sp[0], py = ty - sp[1];
    const double rel_yaw = py_remainder(tyaw - sp[2] + PI, 2.0 * PI) - PI;
    double xy[2];
    const int clipped = nearest_feasible_compute(lim, sign, c * px + s * py, -s * px + c * py,
                                                 rel_yaw, xy);
    if (clipped < 0) {
        return NULL;
    }
    if (clipped) {  /* target = support (+) (x, y, rel.yaw) */
        tx = sp[0] + c * xy[0] - s * xy[1];
        ty = sp[1] + s * xy[0] + c * xy[1];
        tyaw = sp[2] + rel_yaw;
    }
    /* odometry_after = target (+) (0, -s w, 0) */
    const double back_y = -sign * w;
    if (py_sin_cos(tyaw, &s, &c) < 0) {
        return NULL;
    }
    const double poses[6] = {tx, ty, tyaw, tx + c * 0.0 - s * back_y, ty + s * 0.0 + c * back_y,
                             tyaw + 0.0};
    PyObject *items[7];
    for (int i = 0; i < 6; i++) {
        items[i] = PyFloat_FromDouble(poses[i]);
    }
    items[6] = PyBool_FromLong(clipped);
    return steal_tuple(items, 7);
}

/* ------------------------------------------------------------------ swing_sole_tilt */

/* Entry (i, j) of a 3x3 product as numpy's BLAS rounds it on x86-64 with FMA (OpenBLAS's
 * dgemm kernels): accumulated from +0.0 with one fused multiply-add per term, in k order. */
static double
blas_entry(double a0, double a1, double a2, double b0, double b1, double b2)
{
    double s = 0.0;
    s = fma(a0, b0, s);
    s = fma(a1, b1, s);
    return fma(a2, b2, s);
}

/* The nine floats of a rotation given as three rows (a tuple of three tuples of three
 * numbers) into out, row-major: 0 on success, 1 when rows is not of that shape (the caller
 * declines), -1 with an exception set when an entry is not a number. */
static int
read_rows(PyObject *rows, double *out)
{
    if (!PyTuple_Check(rows) || PyTuple_GET_SIZE(rows) != 3) {
        return 1;
    }
    for (int i = 0; i < 3; i++) {
        PyObject *row = PyTuple_GET_ITEM(rows, i);
        if (!PyTuple_Check(row) || PyTuple_GET_SIZE(row) != 3) {
            return 1;
        }
        if (read_floats(row, out + 3 * i, 3, "a row") < 0) {
            return -1;
        }
    }
    return 0;
}

/* roll_pitch (naogait.model.transforms) of a rotation's last row (t0, t1, t2): atan2(t1,
 * t2) and asin(max(-1, min(1, -t0))), with Python's min and max (a NaN gives 1). */
static PyObject *
roll_pitch_of_row(const double *t)
{
    const double minus_r20 = -t[0];
    const double upper = minus_r20 < 1.0 ? minus_r20 : 1.0;
    const double clamped = upper > -1.0 ? upper : -1.0;
    return Py_BuildValue("(dd)", py_atan2(t[1], t[2]), asin(clamped));
}

PyDoc_STRVAR(swing_sole_tilt_doc,
"swing_sole_tilt(joints, indices, params, roll, pitch, support_torso_rows)\n--\n\n"
"naogait.engine.stages.joints.SwingLevellingStage._swing_tilt's arithmetic, compiled: the\n"
"swing leg's six readings (joints a float64 array, indices the leg's six joints), its\n"
"compiled NAO chain (params, as nao_leg_chain) giving R_torso_swing, then the roll and\n"
"pitch of sole_in_ground(roll, pitch) @ R_support_torso @ R_torso_swing (eq. (1) of\n"
"naogait.balance.swing_levelling), R_support_torso as three row tuples. Returns (roll,\n"
"pitch); False when a reading is not finite (the sole is not measured); None for a\n"
"non-finite tilt or rotation or inputs of another kind (the Python path then runs). The two\n"
"3x3 products are rounded as numpy's BLAS rounds them with FMA.");

static PyObject *
swing_sole_tilt(PyObject *module, PyObject *const *args, Py_ssize_t nargs)
{
    (void)module;
    if (nargs != 6) {
        PyErr_SetString(PyExc_TypeError, "swing_sole_tilt takes six arguments");
        return NULL;
    }
    Py_ssize_t index[6];
    double params[NAO_CHAIN_PARAMS], rot[9];
    int failed = 0;
    if (read_indices(args[1], index, 6, "indices") < 0
        || read_floats(args[2], params, NAO_CHAIN_PARAMS, "params") < 0) {
        return NULL;
    }
    const double roll = arg_float(args[3], &failed), pitch = arg_float(args[4], &failed);
    if (failed) {
        return NULL;
    }
    const int shape = read_rows(args[5], rot);
    if (shape != 0) {
        if (shape > 0) {
            Py_RETURN_NONE;
        }
        return NULL;
    }
    Py_buffer view;
    if (get_doubles(args[0], &view, 26, 0) < 0) {
        Py_RETURN_NONE;
    }
    const Py_ssize_t n = view.len / 8;
    double q[6];
    int in_range = 1, finite = 1;
    for (int i = 0; i < 6; i++) {
        in_range = in_range && index[i] >= 0 && index[i] < n;
        q[i] = in_range ? ((const double *)view.buf)[index[i]] : 0.0;
        finite = finite && isfinite(q[i]);
    }
    PyBuffer_Release(&view);
    if (!in_range) {
        Py_RETURN_NONE;
    }
    if (!finite) {
        Py_RETURN_FALSE;
    }
    DECLINE_UNLESS_FINITE(roll);
    DECLINE_UNLESS_FINITE(pitch);
    for (int i = 0; i < 9; i++) {
        DECLINE_UNLESS_FINITE(rot[i]);
    }
    double leg[15];
    chain_compute(params, q[0], q[1], q[2], q[3], q[4], q[5], leg);
    const double *sole = leg + 3;  /* R_torso_swing, row-major */
    /* the last row of Ry(pitch) Rx(roll): (-sin p, cos p sin r, cos p cos r) */
    const double cr = cos(roll), sr = sin(roll), cp = cos(pitch), sp = sin(pitch);
    const double g0 = -sp, g1 = cp * sr, g2 = cp * cr;
    /* the last row of ground @ rot, then of (ground @ rot) @ sole */
    double m[3], t[3];
    for (int j = 0; j < 3; j++) {
        m[j] = blas_entry(g0, g1, g2, rot[j], rot[3 + j], rot[6 + j]);
    }
    for (int j = 0; j < 3; j++) {
        t[j] = blas_entry(m[0], m[1], m[2], sole[j], sole[3 + j], sole[6 + j]);
    }
    return roll_pitch_of_row(t);
}

PyDoc_STRVAR(carry_over_tilt_doc,
"carry_over_tilt(roll, pitch, old_rows, new_rows)\n--\n\n"
"naogait.balance.attitude.AttitudeEstimator._carry_over's arithmetic, compiled: the roll\n"
"and pitch of rot_y(pitch) @ rot_x(roll) @ R_old_torso @ R_new_torso.T, each rotation as\n"
"three row tuples. Returns (roll, pitch), or None for a non-finite input or rows of another\n"
"shape (the Python path then runs). The 3x3 products are rounded as numpy's BLAS rounds\n"
"them with FMA, the zero entries of rot_y and rot_x included.");

static PyObject *
carry_over_tilt(PyObject *module, PyObject *const *args, Py_ssize_t nargs)
{
    (void)module;
    if (nargs != 4) {
        PyErr_SetString(PyExc_TypeError, "carry_over_tilt takes four arguments");
        return NULL;
    }
    int failed = 0;
    const double roll = arg_float(args[0], &failed), pitch = arg_float(args[1], &failed);
    if (failed) {
        return NULL;
    }
    double old[9], new[9];
    const int shape = read_rows(args[2], old);
    const int new_shape = shape == 0 ? read_rows(args[3], new) : 0;
    if (shape < 0 || new_shape < 0) {
        return NULL;
    }
    if (shape > 0 || new_shape > 0) {
        Py_RETURN_NONE;
    }
    DECLINE_UNLESS_FINITE(roll);
    DECLINE_UNLESS_FINITE(pitch);
    for (int i = 0; i < 9; i++) {
        DECLINE_UNLESS_FINITE(old[i]);
        DECLINE_UNLESS_FINITE(new[i]);
    }
    /* rot_y's last row (-s_p, 0, c_p) times rot_x's columns (1, 0, 0), (0, c_r, s_r) and
     * (0, -s_r, c_r) */
    const double cp = cos(pitch), sp = sin(pitch), cr = cos(roll), sr = sin(roll);
    const double e[3] = {blas_entry(-sp, 0.0, cp, 1.0, 0.0, 0.0),
                         blas_entry(-sp, 0.0, cp, 0.0, cr, sr),
                         blas_entry(-sp, 0.0, cp, 0.0, -sr, cr)};
    double m[3], t[3];
    for (int j = 0; j < 3; j++) {  /* the last row of (Ry Rx) @ R_old_torso */
        m[j] = blas_entry(e[0], e[1], e[2], old[j], old[3 + j], old[6 + j]);
    }
    for (int j = 0; j < 3; j++) {  /* ... @ R_new_torso.T: column j of the transpose is row j */
        t[j] = blas_entry(m[0], m[1], m[2], new[3 * j], new[3 * j + 1], new[3 * j + 2]);
    }
    return roll_pitch_of_row(t);
}

/* ------------------------------------------------------------------ relative_sole */

/* A 4x4 product's entry as numpy's BLAS rounds it with FMA (see blas_entry). */
static double
blas_entry4(const double *a, const double *b)
{
    double s = 0.0;
    for (int k = 0; k < 4; k++) {
        s = fma(a[k], b[k], s);
    }
    return s;
}

/* The rotation (9 floats) and position (3 floats) of a leg's (moment, R_torso_sole,
 * p_torso_sole) tuple: 0 on success, 1 for another shape, -1 with an exception set. */
static int
read_leg(PyObject *leg, double *rot, double *pos)
{
    if (!PyTuple_Check(leg) || PyTuple_GET_SIZE(leg) != 3) {
        return 1;
    }
    PyObject *r = PyTuple_GET_ITEM(leg, 1), *p = PyTuple_GET_ITEM(leg, 2);
    if (!PyTuple_Check(r) || PyTuple_GET_SIZE(r) != 9 || !PyTuple_Check(p)
        || PyTuple_GET_SIZE(p) != 3) {
        return 1;
    }
    return read_floats(r, rot, 9, "R_torso_sole") < 0 || read_floats(p, pos, 3, "p_torso_sole") < 0
               ? -1 : 0;
}

PyDoc_STRVAR(relative_sole_doc,
"relative_sole(old_leg, new_leg)\n--\n\n"
"naogait.walk.odometry._relative's arithmetic, compiled: the ground pose (x, y, yaw) of the\n"
"new sole in the old one, from inv(T_torso_old) @ T_torso_new, each leg its (moment,\n"
"R_torso_sole, p_torso_sole) tuple of the leg kinematics. Returns None for a non-finite\n"
"input or legs of another shape (the Python path then runs). The 4x4 product is rounded as\n"
"numpy's BLAS rounds it with FMA.");

static PyObject *
relative_sole(PyObject *module, PyObject *const *args, Py_ssize_t nargs)
{
    (void)module;
    if (nargs != 2) {
        PyErr_SetString(PyExc_TypeError, "relative_sole takes two arguments");
        return NULL;
    }
    double r[9], p[3], n[9], q[3];
    const int old_shape = read_leg(args[0], r, p);
    const int new_shape = old_shape == 0 ? read_leg(args[1], n, q) : 0;
    if (old_shape < 0 || new_shape < 0) {
        return NULL;
    }
    if (old_shape > 0 || new_shape > 0) {
        Py_RETURN_NONE;
    }
    for (int i = 0; i < 9; i++) {
        DECLINE_UNLESS_FINITE(r[i]);
        DECLINE_UNLESS_FINITE(n[i]);
    }
    for (int i = 0; i < 3; i++) {
        DECLINE_UNLESS_FINITE(p[i]);
        DECLINE_UNLESS_FINITE(q[i]);
    }
    /* the first two rows of inv(T_torso_old) = [[R^T, -R^T p], [0, 1]], as invert_pose */
    const double row0[4] = {r[0], r[3], r[6], -r[0] * p[0] + -r[3] * p[1] + -r[6] * p[2]};
    const double row1[4] = {r[1], r[4], r[7], -r[1] * p[0] + -r[4] * p[1] + -r[7] * p[2]};
    /* columns 0 and 3 of T_torso_new */
    const double col0[4] = {n[0], n[3], n[6], 0.0}, col3[4] = {q[0], q[1], q[2], 1.0};
    const double a00 = blas_entry4(row0, col0), a03 = blas_entry4(row0, col3);
    const double a10 = blas_entry4(row1, col0), a13 = blas_entry4(row1, col3);
    return Py_BuildValue("(ddd)", a03, a13, py_atan2(a10, a00));
}

/* ------------------------------------------------------------------ am_shift */

/* Python's two-argument min and max: the first argument unless the second is smaller
 * (larger); a NaN second argument is never taken. */
static double
py_min(double a, double b)
{
    return b < a ? b : a;
}

static double
py_max(double a, double b)
{
    return b > a ? b : a;
}

/* One plane of AngularMomentumController.step_values' bounded shift: the shift req of the
 * position pos (velocity vel) stops at the bound min/max(bound, bound - vel / k) toward its
 * side, never beyond the position itself. 0 on success, -1 with ZeroDivisionError. */
static int
bounded_plane(double pos, double vel, double req, double lo, double hi, double k, double *app)
{
    double ratio = 0.0;
    if (req > 0.0) {
        if (py_divide(vel, k, &ratio) < 0) {
            return -1;
        }
        *app = py_min(pos + req, py_max(py_min(hi, hi - ratio), pos)) - pos;
    } else if (req < 0.0) {
        if (py_divide(vel, k, &ratio) < 0) {
            return -1;
        }
        *app = py_max(pos + req, py_min(py_max(lo, lo - ratio), pos)) - pos;
    } else {
        *app = 0.0;
    }
    return 0;
}

PyDoc_STRVAR(am_shift_doc,
"am_shift(roll, pitch, com_x, com_y, support_pose, left, constants)\n--\n\n"
"naogait.balance.angular_momentum.AngularMomentumController.step_values without a\n"
"deadband, for a finite tilt (thesis 5.10 and the phase-space bounds of Fig. 5.6),\n"
"compiled: com_x and com_y the MPC's (c, c_d, c_dd) tuples, support_pose (x, y, yaw),\n"
"left whether the left foot supports, constants (gain_sagittal, gain_frontal, period, k,\n"
"sagittal lower, upper, frontal lower, upper). Returns the fields of AngularMomentumOutput:\n"
"((x state), (y state), (requested), (applied), (bounded x, bounded y)).");

static PyObject *
am_shift(PyObject *module, PyObject *const *args, Py_ssize_t nargs)
{
    (void)module;
    if (nargs != 7) {
        PyErr_SetString(PyExc_TypeError, "am_shift takes seven arguments");
        return NULL;
    }
    int failed = 0;
    const double roll = arg_float(args[0], &failed), pitch = arg_float(args[1], &failed);
    double cx[3], cyv[3], pose[3], k8[8];
    if (failed || read_floats(args[2], cx, 3, "com_x") < 0
        || read_floats(args[3], cyv, 3, "com_y") < 0
        || read_floats(args[4], pose, 3, "support_pose") < 0
        || read_floats(args[6], k8, 8, "constants") < 0) {
        return NULL;
    }
    const int left = PyObject_IsTrue(args[5]);
    if (left < 0) {
        return NULL;
    }
    const double gain_s = k8[0], gain_f = k8[1], t = k8[2], k = k8[3];
    const double req_x = gain_s * pitch * t, req_y = -gain_f * roll * t;
    double s, c;
    if (py_sin_cos(pose[2], &s, &c) < 0) {
        return NULL;
    }
    /* the state in the support-sole frame: R(-yaw) (c - p), R(-yaw) c_d */
    const double dx = cx[0] - pose[0], dy = cyv[0] - pose[1];
    const double pos_sx = c * dx + s * dy, pos_sy = -s * dx + c * dy;
    const double vel_sx = c * cx[1] + s * cyv[1], vel_sy = -s * cx[1] + c * cyv[1];
    double app_x, app_o;
    if (bounded_plane(pos_sx, vel_sx, req_x, k8[4], k8[5], k, &app_x) < 0) {
        return NULL;
    }
    /* frontal: in the outward coordinate o = s y (s = +1 left, -1 right) */
    const double pos_o = left ? pos_sy : -pos_sy, vel_o = left ? vel_sy : -vel_sy,
                 req_o = left ? req_y : -req_y;
    if (bounded_plane(pos_o, vel_o, req_o, k8[6], k8[7], k, &app_o) < 0) {
        return NULL;
    }
    const double app_y = left ? app_o : -app_o;
    return Py_BuildValue("((ddd)(ddd)(dd)(dd)(OO))",
                         cx[0] + (c * app_x - s * app_y), cx[1], cx[2],
                         cyv[0] + (s * app_x + c * app_y), cyv[1], cyv[2], req_x, req_y,
                         app_x, app_y, fabs(app_x - req_x) > 1e-15 ? Py_True : Py_False,
                         fabs(app_y - req_y) > 1e-15 ? Py_True : Py_False);
}

/* ------------------------------------------------------------------ timing_step */

/* Indices of the decision's reason (naogait.balance.step_timing.DelayReason, in the order
 * of its _KERNEL_REASONS) and status (OrbitStatus, in the order of _KERNEL_STATUSES). */
enum { R_NONE, R_LATE_PREDICTION, R_INSUFFICIENT_PROGRESS, R_LIMIT_REACHED };
enum { S_ON_ORBIT, S_TARGET_BELOW_ORBIT };
/* The constants of one support side, in the order of StepTimingController._kernel_constants */
enum { T_EDGE, T_MIN_ANKLE, T_K, T_HORIZON, T_LAG, T_PERIOD, T_MIN_PROGRESS, T_MAX_DELAY,
       T_DUE, T_COUNT };

PyDoc_STRVAR(timing_step_doc,
"timing_step(com_y, com_vy, left, next_ankle_y, time_to_exchange, target_energy, memo,\n"
"            step_delay, constants)\n--\n\n"
"naogait.balance.step_timing.StepTimingController.step after its side checks, on the\n"
"orbit (thesis 5.11-5.19: predict_exchange's first branch and the delay rule), compiled:\n"
"target_energy a float or None (then the memo (ankle distance, E_t) is used if the distance\n"
"is the same), constants the support side's nine floats. Returns (delay, delay_time,\n"
"reason index, remaining, status index, energy, energy_next, target_energy, progress,\n"
"step_delay), or None for any other case (the Python method then decides).");

static PyObject *
timing_step(PyObject *module, PyObject *const *args, Py_ssize_t nargs)
{
    (void)module;
    if (nargs != 9) {
        PyErr_SetString(PyExc_TypeError, "timing_step takes nine arguments");
        return NULL;
    }
    int failed = 0;
    const double com_y = arg_float(args[0], &failed), com_vy = arg_float(args[1], &failed),
                 next_ankle_y = arg_float(args[3], &failed),
                 time_to_exchange = arg_float(args[4], &failed),
                 step_delay = arg_float(args[7], &failed);
    double t[T_COUNT];
    if (failed || read_floats(args[8], t, T_COUNT, "constants") < 0) {
        return NULL;
    }
    const int left = PyObject_IsTrue(args[2]);
    if (left < 0) {
        return NULL;
    }
    const double inward = left ? -1.0 : 1.0, edge = t[T_EDGE];
    const double next_edge = next_ankle_y - edge;
    const double position = inward * (com_y - edge), velocity = inward * com_vy;
    const double step_length = inward * (next_edge - edge);
    const double ankle_distance = inward * next_ankle_y;
    if (!(isfinite(com_y) && isfinite(com_vy) && isfinite(next_ankle_y)
          && isfinite(time_to_exchange) && ankle_distance >= t[T_MIN_ANKLE])) {
        Py_RETURN_NONE;  /* geometry not ok */
    }
    double target_energy;
    if (args[5] != Py_None) {
        target_energy = arg_float(args[5], &failed);
        if (failed) {
            return NULL;
        }
    } else {  /* the memo's E_t, for the same ankle distance only */
        double memo[2];
        if (read_floats(args[6], memo, 2, "memo") < 0) {
            return NULL;
        }
        if (ankle_distance != memo[0]) {
            Py_RETURN_NONE;
        }
        target_energy = memo[1];
    }
    if (!isfinite(target_energy)) {
        Py_RETURN_NONE;
    }
    /* predict_exchange, the branch on the orbit */
    const double k = t[T_K], horizon = t[T_HORIZON];
    const double kk = k * k, vv = velocity * velocity;
    const double energy = 0.5 * (vv - kk * position * position);
    const double d = position - step_length;
    const double energy_next = 0.5 * (vv - kk * d * d);
    if (!(position > 0.0) || k * position == 0.0) {
        Py_RETURN_NONE;
    }
    const double ratio = velocity / (k * position);
    if (!(fabs(ratio) < 1.0) || k == 0.0) {
        Py_RETURN_NONE;
    }
    const double t_n = atanh(ratio) / k;
    const double cosh_kt = cosh(k * t_n);
    if (!isfinite(cosh_kt)) {
        Py_RETURN_NONE;  /* Python raises OverflowError there */
    }
    const double apex = position / cosh_kt;
    const double denominator = 2.0 * apex * k * k * step_length;
    if (denominator == 0.0 || step_length == 0.0) {
        Py_RETURN_NONE;
    }
    const double arg = (2.0 * target_energy + kk * (step_length * step_length + apex * apex))
                       / denominator;
    double remaining;
    int status;
    if (!(arg >= 1.0)) {
        remaining = 0.0;
        status = S_TARGET_BELOW_ORBIT;
    } else {
        remaining = acosh(arg) / k - t_n;
        if (remaining > horizon) {
            remaining = horizon;
        } else if (remaining < -horizon) {
            remaining = -horizon;
        }
        status = S_ON_ORBIT;
    }
    /* the delay rule */
    const double progress = position / step_length, period = t[T_PERIOD];
    int reason = R_NONE;
    if (remaining - time_to_exchange > t[T_LAG]) {
        reason = R_LATE_PREDICTION;
    } else if (time_to_exchange < t[T_DUE] * period && progress < t[T_MIN_PROGRESS]) {
        reason = R_INSUFFICIENT_PROGRESS;
    }
    int delay = reason != R_NONE;
    if (delay && step_delay + period > t[T_MAX_DELAY] + 1e-12) {
        delay = 0;
        reason = R_LIMIT_REACHED;
    }
    const double new_delay = delay ? step_delay + period : step_delay;
    return Py_BuildValue("(Odididdddd)", delay ? Py_True : Py_False, delay ? period : 0.0,
                         reason, remaining, status, energy, energy_next, target_energy,
                         progress, new_delay);
}

/* ------------------------------------------------------------------ capture_point_cycle */

PyDoc_STRVAR(capture_point_cycle_doc,
"capture_point_cycle(legs, chains, left, trig, support_pose, last, velocity, same_support,\n"
"                    phase, constants)\n--\n\n"
"naogait.balance.capture_point.CapturePointEstimator.update_from_legs' arithmetic,\n"
"compiled: the legs' chains (legs the left and the right leg's six angles, chains their\n"
"compiled NAO chain parameters, the upper body's mass moment and the total mass, as\n"
"FastLegKinematics.com_and_soles), (1) the measured CoM turned to the ground by the tilt's\n"
"(cos roll, sin roll, cos pitch, sin pitch), its filtered velocity (last the previous (x,\n"
"y) or None; same_support whether the support is the previous cycle's), the capture point\n"
"in the support-sole frame and the phase bin (phase None: standing), constants (alpha,\n"
"period, omega, bins). Returns (x, y, vx, vy, mx, my, index), or None for an infinite\n"
"angle or a non-finite phase (the Python method then runs).");

/* Six floats of a sequence (a list or a tuple) into out; 0 on success. */
static int
read_six(PyObject *obj, double *out)
{
    PyObject *seq = PySequence_Fast(obj, "a leg's angles must be a sequence");
    if (seq == NULL) {
        return -1;
    }
    int status = 0;
    if (PySequence_Fast_GET_SIZE(seq) != 6) {
        PyErr_SetString(PyExc_TypeError, "a leg has six angles");
        status = -1;
    }
    for (Py_ssize_t i = 0; status == 0 && i < 6; i++) {
        out[i] = PyFloat_AsDouble(PySequence_Fast_GET_ITEM(seq, i));
        status = out[i] == -1.0 && PyErr_Occurred() ? -1 : 0;
    }
    Py_DECREF(seq);
    return status;
}

static PyObject *
capture_point_cycle(PyObject *module, PyObject *const *args, Py_ssize_t nargs)
{
    (void)module;
    if (nargs != 10) {
        PyErr_SetString(PyExc_TypeError, "capture_point_cycle takes ten arguments");
        return NULL;
    }
    PyObject *legs = args[0], *chains = args[1];
    if (!PyTuple_Check(legs) || PyTuple_GET_SIZE(legs) != 2 || !PyTuple_Check(chains)
        || PyTuple_GET_SIZE(chains) != 4) {
        PyErr_SetString(PyExc_TypeError, "legs must be (q_left, q_right) and chains (params "
                        "left, params right, upper-body moment, total mass)");
        return NULL;
    }
    const int left = PyObject_IsTrue(args[2]), same_support = PyObject_IsTrue(args[7]);
    if (left < 0 || same_support < 0) {
        return NULL;
    }
    double ql[6], qr[6], params_l[NAO_CHAIN_PARAMS], params_r[NAO_CHAIN_PARAMS], um[3];
    double trig[4], pose[3], velocity[2], last[2], k4[4];
    int failed = 0;
    if (read_six(PyTuple_GET_ITEM(legs, 0), ql) < 0 || read_six(PyTuple_GET_ITEM(legs, 1), qr) < 0
        || read_floats(PyTuple_GET_ITEM(chains, 0), params_l, NAO_CHAIN_PARAMS, "params") < 0
        || read_floats(PyTuple_GET_ITEM(chains, 1), params_r, NAO_CHAIN_PARAMS, "params") < 0
        || read_floats(PyTuple_GET_ITEM(chains, 2), um, 3, "upper-body moment") < 0
        || read_floats(args[3], trig, 4, "trig") < 0
        || read_floats(args[4], pose, 3, "support_pose") < 0
        || read_floats(args[6], velocity, 2, "velocity") < 0
        || read_floats(args[9], k4, 4, "constants") < 0) {
        return NULL;
    }
    const double total_mass = arg_float(PyTuple_GET_ITEM(chains, 3), &failed);
    const int has_last = args[5] != Py_None;
    if (failed || (has_last && read_floats(args[5], last, 2, "last") < 0)) {
        return NULL;
    }
    const int standing = args[8] == Py_None;
    const double phase = standing ? 0.0 : arg_float(args[8], &failed);
    if (failed) {
        return NULL;
    }
    if (chain_domain_error(ql) || chain_domain_error(qr) || total_mass == 0.0) {
        Py_RETURN_NONE;  /* Python raises there */
    }
    /* FastLegKinematics.com_and_soles: both chains, the whole-body CoM in the torso frame */
    double leg_l[15], leg_r[15];
    chain_compute(params_l, ql[0], ql[1], ql[2], ql[3], ql[4], ql[5], leg_l);
    chain_compute(params_r, qr[0], qr[1], qr[2], qr[3], qr[4], qr[5], leg_r);
    const double inv_m = 1.0 / total_mass;
    const double com[3] = {(um[0] + leg_l[0] + leg_r[0]) * inv_m,
                           (um[1] + leg_l[1] + leg_r[1]) * inv_m,
                           (um[2] + leg_l[2] + leg_r[2]) * inv_m};
    const double *r = left ? leg_l + 3 : leg_r + 3, *p = left ? leg_l + 12 : leg_r + 12;
    const double alpha = k4[0], period = k4[1], omega = k4[2], bins = k4[3];
    if (!standing && !isfinite(phase * bins)) {
        Py_RETURN_NONE;  /* int() of it raises in Python */
    }
    double s, c;
    if (py_sin_cos(pose[2], &s, &c) < 0) {
        return NULL;
    }
    const double cr = trig[0], sr = trig[1], cp = trig[2], sp = trig[3];
    /* (1): the CoM in the support sole (R_sole_torso = R_torso_sole^T), turned to the ground
     * by the first two rows of Ry(pitch) Rx(roll): (cp, sp sr, sp cr), (0, cr, -sr) */
    const double d0 = com[0] - p[0], d1 = com[1] - p[1], d2 = com[2] - p[2];
    const double sx = r[0] * d0 + r[3] * d1 + r[6] * d2;
    const double sy = r[1] * d0 + r[4] * d1 + r[7] * d2;
    const double sz = r[2] * d0 + r[5] * d1 + r[8] * d2;
    const double g00 = cp, g01 = sp * sr, g02 = sp * cr, g10 = 0.0, g11 = cr, g12 = -sr;
    const double gx = g00 * sx + g01 * sy + g02 * sz;
    const double gy = g10 * sx + g11 * sy + g12 * sz;
    const double x = pose[0] + c * gx - s * gy, y = pose[1] + s * gx + c * gy;
    /* the filtered velocity */
    double vx = 0.0, vy = 0.0;
    if (has_last) {
        if (!same_support) {  /* another leg's chain and pose: no difference */
            vx = velocity[0];
            vy = velocity[1];
        } else {
            double rx = 0.0, ry = 0.0;
            if (py_divide(x - last[0], period, &rx) < 0
                || py_divide(y - last[1], period, &ry) < 0) {
                return NULL;
            }
            vx = velocity[0] + alpha * (rx - velocity[0]);
            vy = velocity[1] + alpha * (ry - velocity[1]);
        }
    }
    double ox = 0.0, oy = 0.0;
    if (py_divide(vx, omega, &ox) < 0 || py_divide(vy, omega, &oy) < 0) {
        return NULL;
    }
    const double dx = x + ox - pose[0], dy = y + oy - pose[1];
    const double mx = c * dx + s * dy, my = -s * dx + c * dy;
    long index;
    if (standing) {
        index = (long)bins;
    } else {  /* min(bins - 1, max(0, int(phase * bins))), clamped before the conversion */
        const double f = phase * bins;
        index = f < 0.0 ? 0 : (f >= bins ? (long)bins - 1 : (long)f);
    }
    return Py_BuildValue("(ddddddl)", x, y, vx, vy, mx, my, index);
}

/* ------------------------------------------------------------------ swing curves */

PyDoc_STRVAR(horner_doc,
"horner(piece, s)\n--\n\n"
"naogait.walk.swing.CubicPath.position_values' evaluation, compiled: per axis of piece (a\n"
"sequence of (c0, c1, c2, c3) tuples), c0 + s (c1 + s (c2 + s c3)). Returns a new list.");

static PyObject *
horner(PyObject *module, PyObject *const *args, Py_ssize_t nargs)
{
    (void)module;
    if (nargs != 2) {
        PyErr_SetString(PyExc_TypeError, "horner takes two arguments");
        return NULL;
    }
    int failed = 0;
    const double s = arg_float(args[1], &failed);
    if (failed) {
        return NULL;
    }
    PyObject *piece = PySequence_Fast(args[0], "piece must be a sequence");
    if (piece == NULL) {
        return NULL;
    }
    const Py_ssize_t n = PySequence_Fast_GET_SIZE(piece);
    PyObject *out = PyList_New(n);
    if (out == NULL) {
        Py_DECREF(piece);
        return NULL;
    }
    for (Py_ssize_t i = 0; i < n; i++) {
        double c[4];
        PyObject *value;
        if (read_floats(PySequence_Fast_GET_ITEM(piece, i), c, 4, "a piece's axis") < 0
            || (value = PyFloat_FromDouble(c[0] + s * (c[1] + s * (c[2] + s * c[3])))) == NULL) {
            Py_DECREF(out);
            Py_DECREF(piece);
            return NULL;
        }
        PyList_SET_ITEM(out, i, value);
    }
    Py_DECREF(piece);
    return out;
}

PyDoc_STRVAR(pose_matrix_into_doc,
"pose_matrix_into(out, x, y, z, roll, pitch, yaw)\n--\n\n"
"naogait.walk.swing.pose_matrix, compiled: the 4x4 pose [[Rz(yaw) Ry(pitch) Rx(roll), p],\n"
"[0, 1]] written into out, a writable C-contiguous float64 array of 16 entries. Returns\n"
"None.");

static PyObject *
pose_matrix_into(PyObject *module, PyObject *const *args, Py_ssize_t nargs)
{
    (void)module;
    if (nargs != 7) {
        PyErr_SetString(PyExc_TypeError, "pose_matrix_into takes seven arguments");
        return NULL;
    }
    int failed = 0;
    double v[6];
    for (int i = 0; i < 6; i++) {
        v[i] = arg_float(args[1 + i], &failed);
    }
    if (failed) {
        return NULL;
    }
    double cr, sr, cp, sp, cy, sy;
    if (py_sin_cos(v[3], &sr, &cr) < 0 || py_sin_cos(v[4], &sp, &cp) < 0
        || py_sin_cos(v[5], &sy, &cy) < 0) {
        return NULL;
    }
    Py_buffer view;
    if (get_doubles(args[0], &view, 16, 1) < 0) {
        PyErr_SetString(PyExc_TypeError, "out must be a writable float64 array of 16 entries");
        return NULL;
    }
    double *m = (double *)view.buf;
    const double entries[16] = {
        cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr, v[0],
        sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr, v[1],
        -sp, cp * sr, cp * cr, v[2],
        0.0, 0.0, 0.0, 1.0,
    };
    memcpy(m, entries, sizeof(entries));
    PyBuffer_Release(&view);
    Py_RETURN_NONE;
}

/* ------------------------------------------------------------------ clip_joints */

PyDoc_STRVAR(clip_joints_doc,
"clip_joints(positions, lower, upper)\n--\n\n"
"naogait.engine.stages.joints._clipped, compiled: numpy's minimum(maximum(positions,\n"
"lower), upper) of three C-contiguous float64 arrays of one length (a NaN position stays\n"
"NaN; of two equal numbers the limit is taken, as numpy takes its second argument). Returns\n"
"the doubles as bytes (np.frombuffer makes the read-only array), or None for arrays of\n"
"another kind (the numpy path then runs).");

static PyObject *
clip_joints(PyObject *module, PyObject *const *args, Py_ssize_t nargs)
{
    (void)module;
    if (nargs != 3) {
        PyErr_SetString(PyExc_TypeError, "clip_joints takes three arguments");
        return NULL;
    }
    Py_buffer views[3];
    static const int which[3] = {0, 1, 2};
    static const Py_ssize_t sizes[3] = {0, 0, 0};
    const int got = get_all_doubles(args, which, sizes, 3, 0, views);
    if (got != 3) {
        release_doubles(views, got);
        Py_RETURN_NONE;
    }
    PyObject *out = NULL;
    const Py_ssize_t n = views[0].len / 8;
    if (views[1].len == views[0].len && views[2].len == views[0].len) {
        out = PyBytes_FromStringAndSize(NULL, views[0].len);
        if (out != NULL) {
            const double *p = views[0].buf, *lo = views[1].buf, *hi = views[2].buf;
            double *q = (double *)PyBytes_AS_STRING(out);
            for (Py_ssize_t i = 0; i < n; i++) {
                const double m = isnan(p[i]) ? p[i] : (p[i] > lo[i] ? p[i] : lo[i]);
                q[i] = isnan(m) ? m : (m < hi[i] ? m : hi[i]);
            }
        }
    } else {
        out = Py_None;
        Py_INCREF(out);
    }
    release_doubles(views, 3);
    return out;
}

/* ------------------------------------------------------------------ offsets_into */

PyDoc_STRVAR(offsets_into_doc,
"offsets_into(out, positions, adds)\n--\n\n"
"The offsets of naogait.balance.swing_levelling.SwingLevelling.step, compiled: positions\n"
"copied into out (C-contiguous float64 arrays of one length, out writable), then for each\n"
"(index, value) pair of the flat tuple adds, in order, out[index] += value. Returns True,\n"
"or False for arrays of another kind or an index out of range (nothing written).");

static PyObject *
offsets_into(PyObject *module, PyObject *const *args, Py_ssize_t nargs)
{
    (void)module;
    if (nargs != 3) {
        PyErr_SetString(PyExc_TypeError, "offsets_into takes three arguments");
        return NULL;
    }
    PyObject *adds = args[2];
    if (!PyTuple_Check(adds) || PyTuple_GET_SIZE(adds) % 2 != 0 || PyTuple_GET_SIZE(adds) > 16) {
        PyErr_SetString(PyExc_TypeError, "adds must be a flat tuple of (index, value) pairs");
        return NULL;
    }
    const Py_ssize_t pairs = PyTuple_GET_SIZE(adds) / 2;
    Py_ssize_t index[8];
    double value[8];
    for (Py_ssize_t k = 0; k < pairs; k++) {
        int failed = 0;
        index[k] = PyLong_AsSsize_t(PyTuple_GET_ITEM(adds, 2 * k));
        if (index[k] == -1 && PyErr_Occurred()) {
            return NULL;
        }
        value[k] = arg_float(PyTuple_GET_ITEM(adds, 2 * k + 1), &failed);
        if (failed) {
            return NULL;
        }
    }
    Py_buffer views[2];
    static const int which[2] = {0, 1};
    static const Py_ssize_t sizes[2] = {0, 0};
    const int got = get_all_doubles(args, which, sizes, 2, 1, views);
    int ok = got == 2 && views[0].len == views[1].len;
    const Py_ssize_t n = ok ? views[0].len / 8 : 0;
    for (Py_ssize_t k = 0; ok && k < pairs; k++) {
        ok = index[k] >= 0 && index[k] < n;
    }
    if (ok) {
        double *out = views[0].buf;
        memmove(out, views[1].buf, (size_t)views[0].len);
        for (Py_ssize_t k = 0; k < pairs; k++) {
            out[index[k]] += value[k];
        }
    }
    release_doubles(views, got);
    return PyBool_FromLong(ok);
}

/* ------------------------------------------------------------------ adjust_step */

/* The constants of StepAdjustment._kernel_constants, in order. */
enum { A_OMEGA, A_RETARGET_END, A_GAIN, A_MIN_CHANGE, A_SLOWDOWN_DISTANCE, A_SLOWDOWN_FACTOR,
       A_RECOVERY, A_COUNT };

PyDoc_STRVAR(adjust_step_doc,
"adjust_step(nominal, previous, yaw, ex, ey, remaining, phase, margins, limits, sign, scale,\n"
"            constants)\n--\n\n"
"naogait.balance.step_adjustment.StepAdjustment.step for a finite input, compiled (beyond\n"
"the thesis: the error beyond the ankle's margins grown to the touchdown by e^{omega t_r},\n"
"the footstep region's nearest allowed point, the slowdown): nominal and previous the step's\n"
"nominal and current target (x, y), margins (front, back, left, right) of the support,\n"
"limits the footstep region's five floats, sign +1 for a left swing. Returns (moved, x, y,\n"
"offset x, offset y, predicted error x, y, shortfall, scale), or None where the Python method\n"
"must decide (a non-finite input, an overflowing growth).");

static PyObject *
adjust_step(PyObject *module, PyObject *const *args, Py_ssize_t nargs)
{
    (void)module;
    if (nargs != 12) {
        PyErr_SetString(PyExc_TypeError, "adjust_step takes twelve arguments");
        return NULL;
    }
    double nominal[2], previous[2], margins[4], lim[L_COUNT], k[A_COUNT];
    int failed = 0;
    if (read_floats(args[0], nominal, 2, "nominal") < 0
        || read_floats(args[1], previous, 2, "previous") < 0
        || read_floats(args[7], margins, 4, "margins") < 0
        || read_floats(args[8], lim, L_COUNT, "limits") < 0
        || read_floats(args[11], k, A_COUNT, "constants") < 0) {
        return NULL;
    }
    const double yaw = arg_float(args[2], &failed), ex = arg_float(args[3], &failed),
                 ey = arg_float(args[4], &failed), remaining = arg_float(args[5], &failed),
                 phase = arg_float(args[6], &failed), sign = arg_float(args[9], &failed);
    double scale = arg_float(args[10], &failed);
    if (failed) {
        return NULL;
    }
    if (!(isfinite(ex) && isfinite(ey) && isfinite(remaining) && isfinite(phase)
          && isfinite(yaw))) {
        Py_RETURN_NONE;
    }
    const double growth = exp(k[A_OMEGA] * (remaining > 0.0 ? remaining : 0.0));
    if (!isfinite(growth)) {
        Py_RETURN_NONE;  /* math.exp raises OverflowError */
    }
    double x = previous[0], y = previous[1], shortfall = 0.0;
    int moved = 0;
    if (phase <= k[A_RETARGET_END]) {
        const double front = margins[0], back = margins[1], left = margins[2],
                     right = margins[3];
        double rx, ry;
        if (ex > 0.0) {
            rx = ex - front > 0.0 ? ex - front : 0.0;
        } else {
            rx = ex + back < 0.0 ? ex + back : 0.0;
        }
        if (ey > 0.0) {
            ry = ey - left > 0.0 ? ey - left : 0.0;
        } else {
            ry = ey + right < 0.0 ? ey + right : 0.0;
        }
        const double keep = k[A_GAIN] * growth;
        const double want_x = nominal[0] + keep * rx, want_y = nominal[1] + keep * ry;
        double xy[2];
        const int clipped = nearest_feasible_compute(lim, sign, want_x, want_y, yaw, xy);
        if (clipped < 0) {
            return NULL;
        }
        if (clipped) {
            shortfall = py_hypot(want_x - xy[0], want_y - xy[1]);
            if (shortfall == -1.0 && PyErr_Occurred()) {
                return NULL;
            }
        }
        if (fabs(xy[0] - previous[0]) > k[A_MIN_CHANGE]
            || fabs(xy[1] - previous[1]) > k[A_MIN_CHANGE]) {
            x = xy[0];
            y = xy[1];
            moved = 1;
        }
    }
    const double off_x = x - nominal[0], off_y = y - nominal[1];
    const double distance = py_hypot(off_x, off_y);
    if (distance == -1.0 && PyErr_Occurred()) {
        return NULL;
    }
    if (distance > k[A_SLOWDOWN_DISTANCE]) {
        scale = py_min(scale, k[A_SLOWDOWN_FACTOR]);
    } else {
        scale = py_min(1.0, scale + k[A_RECOVERY]);
    }
    return Py_BuildValue("(Odddddddd)", moved ? Py_True : Py_False, x, y, off_x, off_y,
                         ex * growth, ey * growth, shortfall, scale);
}

/* ------------------------------------------------------------------ torso_in_support */

PyDoc_STRVAR(torso_in_support_doc,
"torso_in_support(joints, planned, left_indices, right_indices, params, left)\n--\n\n"
"naogait.engine.stages.sensing.MeasuredTorsoKinematics' cycle, compiled: both legs' six\n"
"angles as read (joints a float64 array of 26, or None), the planned angle (planned, the\n"
"same) where a reading is not finite (naogait.model.joints.both_leg_angles), then the\n"
"support leg's compiled NAO chain (params) and R_sole_torso, its rotation transposed.\n"
"Returns ((q_left), (q_right), (three rows)), or None for arrays of another kind or an\n"
"infinite planned angle (the Python code then runs).");

static PyObject *
torso_in_support(PyObject *module, PyObject *const *args, Py_ssize_t nargs)
{
    (void)module;
    if (nargs != 6) {
        PyErr_SetString(PyExc_TypeError, "torso_in_support takes six arguments");
        return NULL;
    }
    Py_ssize_t idx[12];
    double params[NAO_CHAIN_PARAMS];
    if (read_indices(args[2], idx, 6, "left_indices") < 0
        || read_indices(args[3], idx + 6, 6, "right_indices") < 0
        || read_floats(args[4], params, NAO_CHAIN_PARAMS, "params") < 0) {
        return NULL;
    }
    const int left = PyObject_IsTrue(args[5]);
    if (left < 0) {
        return NULL;
    }
    for (int i = 0; i < 12; i++) {
        if (idx[i] < 0 || idx[i] >= 26) {
            Py_RETURN_NONE;
        }
    }
    const int measured = args[0] != Py_None;
    Py_buffer views[2];
    PyObject *arrays[2] = {measured ? args[0] : args[1], args[1]};
    static const int which[2] = {0, 1};
    static const Py_ssize_t sizes[2] = {26, 26};
    const int got = get_all_doubles(arrays, which, sizes, 2, 0, views);
    double q[12];
    if (got == 2) {
        const double *m = views[0].buf, *f = views[1].buf;
        for (int i = 0; i < 12; i++) {
            const double v = m[idx[i]];
            q[i] = isfinite(v) ? v : f[idx[i]];
        }
    }
    release_doubles(views, got);
    if (got != 2) {
        Py_RETURN_NONE;
    }
    const double *qs = left ? q : q + 6;
    if (chain_domain_error(qs)) {
        Py_RETURN_NONE;  /* math.cos raises ValueError */
    }
    double leg[15];
    chain_compute(params, qs[0], qs[1], qs[2], qs[3], qs[4], qs[5], leg);
    const double *r = leg + 3;  /* R_torso_sole row-major; R_sole_torso is its transpose */
    const double rows[9] = {r[0], r[3], r[6], r[1], r[4], r[7], r[2], r[5], r[8]};
    static const Py_ssize_t ROW_SIZES[3] = {3, 3, 3};
    PyObject *items[3] = {float_tuple(q, 6), float_tuple(q + 6, 6),
                          nested_tuple(rows, ROW_SIZES, 3)};
    return steal_tuple(items, 3);
}

/* ------------------------------------------------------------------ module */

static PyMethodDef kernel_methods[] = {
    {"nao_leg_chain", (PyCFunction)(void (*)(void))nao_leg_chain, METH_FASTCALL,
     nao_leg_chain_doc},
    {"solve_legs_fast", (PyCFunction)(void (*)(void))solve_legs_fast, METH_FASTCALL,
     solve_legs_fast_doc},
    {"ik_step", (PyCFunction)(void (*)(void))ik_step, METH_FASTCALL, ik_step_doc},
    {"foot_contacts", (PyCFunction)(void (*)(void))foot_contacts, METH_FASTCALL,
     foot_contacts_doc},
    {"sensor_readings", (PyCFunction)(void (*)(void))sensor_readings, METH_FASTCALL,
     sensor_readings_doc},
    {"command_gate", (PyCFunction)(void (*)(void))command_gate, METH_FASTCALL,
     command_gate_doc},
    {"attitude_update", (PyCFunction)(void (*)(void))attitude_update, METH_FASTCALL,
     attitude_update_doc},
    {"nearest_feasible", (PyCFunction)(void (*)(void))nearest_feasible, METH_FASTCALL,
     nearest_feasible_doc},
    {"landing", (PyCFunction)(void (*)(void))landing, METH_FASTCALL, landing_doc},
    {"swing_sole_tilt", (PyCFunction)(void (*)(void))swing_sole_tilt, METH_FASTCALL,
     swing_sole_tilt_doc},
    {"carry_over_tilt", (PyCFunction)(void (*)(void))carry_over_tilt, METH_FASTCALL,
     carry_over_tilt_doc},
    {"relative_sole", (PyCFunction)(void (*)(void))relative_sole, METH_FASTCALL,
     relative_sole_doc},
    {"am_shift", (PyCFunction)(void (*)(void))am_shift, METH_FASTCALL, am_shift_doc},
    {"timing_step", (PyCFunction)(void (*)(void))timing_step, METH_FASTCALL, timing_step_doc},
    {"capture_point_cycle", (PyCFunction)(void (*)(void))capture_point_cycle, METH_FASTCALL,
     capture_point_cycle_doc},
    {"horner", (PyCFunction)(void (*)(void))horner, METH_FASTCALL, horner_doc},
    {"clip_joints", (PyCFunction)(void (*)(void))clip_joints, METH_FASTCALL, clip_joints_doc},
    {"adjust_step", (PyCFunction)(void (*)(void))adjust_step, METH_FASTCALL, adjust_step_doc},
    {"torso_in_support", (PyCFunction)(void (*)(void))torso_in_support, METH_FASTCALL,
     torso_in_support_doc},
    {"offsets_into", (PyCFunction)(void (*)(void))offsets_into, METH_FASTCALL,
     offsets_into_doc},
    {"pose_matrix_into", (PyCFunction)(void (*)(void))pose_matrix_into, METH_FASTCALL,
     pose_matrix_into_doc},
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
    PyObject *math = PyImport_ImportModule("math");
    if (math == NULL) {
        return NULL;
    }
    math_dist = PyObject_GetAttrString(math, "dist");
    math_hypot = PyObject_GetAttrString(math, "hypot");
    Py_DECREF(math);
    for (int i = 0; i < F_COUNT; i++) {
        filter_names[i] = PyUnicode_InternFromString(FILTER_SLOTS[i]);
        if (filter_names[i] == NULL) {
            return NULL;
        }
    }
    if (math_dist == NULL || math_hypot == NULL) {
        return NULL;
    }
    return PyModule_Create(&kernel_module);
}
