/* naogait._kernels: the attitude estimator's cycle (naogait.balance.attitude).
 * Part of the one translation unit src/naogait/_kernels.c includes, in its order. */

/* ------------------------------------------------------------------ attitude_update */

/* The slots of naogait.balance.attitude_filters._PlaneFilter this kernel reads and writes,
 * interned at import. */
enum { F_ANGLE, F_RATE, F_P00, F_P01, F_P11, F_Q00, F_Q01, F_Q11, F_T, F_COUNT };
static const char *const FILTER_SLOTS[F_COUNT] = {"angle", "rate", "p00", "p01", "p11",
                                                  "q00", "q01", "q11", "t"};
static PyObject *filter_names[F_COUNT];

/* The slots' offsets in the filter's class, found on the first filter read (its member
 * descriptors: what getattr and setattr would use); a filter of another class goes through
 * getattr and setattr. */
static PyTypeObject *filter_type = NULL;
static Py_ssize_t filter_offsets[F_COUNT];

/* 1 if filter's class has the nine object slots (their offsets then known), else 0. */
static int
filter_slots(PyObject *filter)
{
    PyTypeObject *type = Py_TYPE(filter);
    if (type == filter_type) {
        return 1;
    }
    if (filter_type != NULL) {
        return 0;
    }
    Py_ssize_t offsets[F_COUNT];
    for (int i = 0; i < F_COUNT; i++) {
        /* the class's attribute: a slot's member descriptor (a descriptor read from its class
         * is the descriptor itself) */
        PyObject *d = PyObject_GetAttr((PyObject *)type, filter_names[i]);
        if (d == NULL) {
            PyErr_Clear();
            return 0;
        }
        offsets[i] = object_slot_offset(d, type);
        Py_DECREF(d);
        if (offsets[i] < 0) {
            return 0;
        }
    }
    memcpy(filter_offsets, offsets, sizeof offsets);
    Py_INCREF(type);
    filter_type = type;
    return 1;
}

/* A plane filter's nine floats; 0 on success. */
static int
read_filter(PyObject *filter, double *f)
{
    const int slots = filter_slots(filter);
    for (int i = 0; i < F_COUNT; i++) {
        PyObject *v = slots ? *(PyObject **)((char *)filter + filter_offsets[i]) : NULL;
        if (v != NULL && PyFloat_CheckExact(v)) {
            f[i] = PyFloat_AS_DOUBLE(v);
            continue;
        }
        /* another class, an unset slot (getattr raises) or a number of another type */
        v = PyObject_GetAttr(filter, filter_names[i]);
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
    const int slots = filter_slots(filter);
    for (int i = F_ANGLE; i <= F_P11; i++) {
        PyObject *v = PyFloat_FromDouble(f[i]);
        if (v == NULL) {
            return -1;
        }
        if (slots) {   /* as the slot's descriptor sets it */
            PyObject **slot = (PyObject **)((char *)filter + filter_offsets[i]);
            PyObject *old = *slot;
            *slot = v;
            Py_XDECREF(old);
            continue;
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
