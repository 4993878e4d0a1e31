/* naogait._kernels: the simulator's foot contacts and sensor readings, the command policy's gate.
 * Part of the one translation unit src/naogait/_kernels.c includes, in its order. */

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
