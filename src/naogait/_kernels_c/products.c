/* naogait._kernels: numpy's small matrix products with their FMA rounding (the swing sole's tilt, the carry-over, the encoders' step).
 * Part of the one translation unit src/naogait/_kernels.c includes, in its order. */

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

/* ------------------------------------------------------------------ mpc_advance */

/* x . y of n doubles as numpy's a.dot(b) rounds it on x86-64 with FMA: OpenBLAS's ddot
 * (its Haswell kernel, the one the Zen and later targets take) accumulates each complete
 * block of 16 in 16 lanes, lane l of register k holding the fused multiply-adds of entries
 * 16 j + 4 k + l from +0.0; it adds each register's upper half to its lower, registers 0 and
 * 1 and registers 2 and 3, those two, then the two lanes, and adds the rest entry by entry
 * (multiply, then add: the C loop is not contracted). numpy adds the result to +0.0. */
static double
blas_dot(const double *x, const double *y, Py_ssize_t n)
{
    const Py_ssize_t blocked = n & ~(Py_ssize_t)15;
    double dot = 0.0;
    if (blocked) {
        double lane[4][4] = {{0.0}};
        for (Py_ssize_t j = 0; j < blocked; j += 16) {
            for (int k = 0; k < 4; k++) {
                for (int l = 0; l < 4; l++) {
                    const Py_ssize_t i = j + 4 * k + l;
                    lane[k][l] = fma(x[i], y[i], lane[k][l]);
                }
            }
        }
        double half[4][2];
        for (int k = 0; k < 4; k++) {
            half[k][0] = lane[k][0] + lane[k][2];
            half[k][1] = lane[k][1] + lane[k][3];
        }
        const double low0 = half[0][0] + half[1][0], low1 = half[0][1] + half[1][1];
        const double high0 = half[2][0] + half[3][0], high1 = half[2][1] + half[3][1];
        dot = (low0 + high0) + (low1 + high1);
    }
    for (Py_ssize_t i = blocked; i < n; i++) {
        dot += y[i] * x[i];
    }
    return 0.0 + dot;
}

/* A C-contiguous 1-D float64 buffer of obj into view: 0 on success, -1 (no exception set,
 * view released) for anything else. */
static int
contiguous_doubles(PyObject *obj, Py_buffer *view)
{
    if (PyObject_GetBuffer(obj, view, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0) {
        PyErr_Clear();
        return -1;
    }
    if (view->ndim != 1 || view->itemsize != 8 || view->format == NULL
        || strcmp(view->format, "d") != 0) {
        PyBuffer_Release(view);
        return -1;
    }
    return 0;
}

/* One axis of CoMMpc.advance: k its eight constants (K Px, T, T^2 / 2, B), gain and ref n
 * doubles each, (c, v, a) its state; out (c', v', a', u). 1, or 0 where an input or the jerk
 * is not finite (the caller declines). */
static int
mpc_axis(const double *k, const double *gain, const double *ref, Py_ssize_t n, double c,
         double v, double a, double *out)
{
    const double dot = blas_dot(gain, ref, n);
    if (!(isfinite(dot) && isfinite(c) && isfinite(v) && isfinite(a))) {
        return 0;
    }
    const double u = dot - (k[0] * c + k[1] * v + k[2] * a);
    if (!isfinite(u)) {
        return 0;
    }
    const double t = k[3], half_t2 = k[4];
    out[0] = c + t * v + half_t2 * a + k[5] * u;
    out[1] = v + t * a + k[6] * u;
    out[2] = a + k[7] * u;
    out[3] = u;
    return 1;
}

/* The eight constants of an axis from a bytes object; 0 on success. */
static int
read_mpc_constants(PyObject *obj, double *k)
{
    if (!PyBytes_CheckExact(obj) || PyBytes_GET_SIZE(obj) != 8 * sizeof(double)) {
        PyErr_SetString(PyExc_TypeError, "the constants must be bytes of 8 doubles");
        return -1;
    }
    memcpy(k, PyBytes_AS_STRING(obj), 8 * sizeof(double));
    return 0;
}

PyDoc_STRVAR(mpc_advance_doc,
"mpc_advance(constants, gain_ref, zmp_ref, c, v, a)\n--\n\n"
"naogait.walk.com_mpc.CoMMpc.advance's arithmetic, compiled (thesis 4.11, 4.5):\n"
"u = K . Z_ref - (K Px) x, x' = A x + B u. constants: bytes of the doubles (K Px, T,\n"
"T^2 / 2, B), eight; gain_ref and zmp_ref C-contiguous float64 vectors of one length.\n"
"Returns (c', v', a', u), or None for buffers of another kind or a non-finite input or\n"
"jerk (the Python method then runs). K . Z_ref is rounded as numpy's dot rounds it with\n"
"OpenBLAS on x86-64 with FMA (blas_dot).");

static PyObject *
mpc_advance(PyObject *module, PyObject *const *args, Py_ssize_t nargs)
{
    (void)module;
    if (nargs != 6) {
        PyErr_SetString(PyExc_TypeError, "mpc_advance takes six arguments");
        return NULL;
    }
    double k[8];
    if (read_mpc_constants(args[0], k) < 0) {
        return NULL;
    }
    int failed = 0;
    const double c = arg_float(args[3], &failed), v = arg_float(args[4], &failed),
                 a = arg_float(args[5], &failed);
    if (failed) {
        return NULL;
    }
    Py_buffer gain, ref;
    if (contiguous_doubles(args[1], &gain) < 0) {
        Py_RETURN_NONE;
    }
    if (contiguous_doubles(args[2], &ref) < 0) {
        PyBuffer_Release(&gain);
        Py_RETURN_NONE;
    }
    double out[4];
    const int done = ref.shape[0] == gain.shape[0]
                     && mpc_axis(k, gain.buf, ref.buf, gain.shape[0], c, v, a, out);
    PyBuffer_Release(&gain);
    PyBuffer_Release(&ref);
    if (!done) {
        Py_RETURN_NONE;
    }
    return float_tuple(out, 4);
}

PyDoc_STRVAR(mpc_advance_pair_doc,
"mpc_advance_pair(constants_x, gain_x, constants_y, gain_y, zmp_rows, x, y)\n--\n\n"
"naogait.walk.com_mpc.advance_pair, compiled: mpc_advance for the x axis on the first row\n"
"of zmp_rows and for the y axis on the second. zmp_rows: a float64 array (2, n) whose rows\n"
"are contiguous; x and y: the axes' states, tuples of three floats. Returns ((c', v', a')\n"
"of x, the same of y, u_x, u_y), or None where mpc_advance would decline for either axis\n"
"(the Python function then runs both).");

static PyObject *
mpc_advance_pair(PyObject *module, PyObject *const *args, Py_ssize_t nargs)
{
    (void)module;
    if (nargs != 7) {
        PyErr_SetString(PyExc_TypeError, "mpc_advance_pair takes seven arguments");
        return NULL;
    }
    double kx[8], ky[8], sx[3], sy[3];
    if (read_mpc_constants(args[0], kx) < 0 || read_mpc_constants(args[2], ky) < 0
        || read_floats(args[5], sx, 3, "x") < 0 || read_floats(args[6], sy, 3, "y") < 0) {
        return NULL;
    }
    Py_buffer gx, gy, rows;
    if (contiguous_doubles(args[1], &gx) < 0) {
        Py_RETURN_NONE;
    }
    if (contiguous_doubles(args[3], &gy) < 0) {
        PyBuffer_Release(&gx);
        Py_RETURN_NONE;
    }
    int done = 0;
    double ox[4], oy[4];
    if (PyObject_GetBuffer(args[4], &rows, PyBUF_STRIDES | PyBUF_FORMAT) < 0) {
        PyErr_Clear();
    } else {
        const Py_ssize_t n = gx.shape[0];
        if (rows.ndim == 2 && rows.shape[0] == 2 && rows.shape[1] == n && gy.shape[0] == n
            && rows.itemsize == 8 && rows.format != NULL && strcmp(rows.format, "d") == 0
            && (rows.strides[1] == 8 || n <= 1)) {
            const char *base = rows.buf;
            done = mpc_axis(kx, gx.buf, (const double *)base, n, sx[0], sx[1], sx[2], ox)
                   && mpc_axis(ky, gy.buf, (const double *)(base + rows.strides[0]), n,
                               sy[0], sy[1], sy[2], oy);
        }
        PyBuffer_Release(&rows);
    }
    PyBuffer_Release(&gx);
    PyBuffer_Release(&gy);
    if (!done) {
        Py_RETURN_NONE;
    }
    PyObject *items[4] = {float_tuple(ox, 3), float_tuple(oy, 3), PyFloat_FromDouble(ox[3]),
                          PyFloat_FromDouble(oy[3])};
    return steal_tuple(items, 4);
}
