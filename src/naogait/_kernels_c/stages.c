/* naogait._kernels: the engine stages' per-cycle arithmetic: the swing curve and pose, the joint command, the torso kinematics.
 * Part of the one translation unit src/naogait/_kernels.c includes, in its order. */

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

/* ------------------------------------------------------------------ tilt_frame */

PyDoc_STRVAR(tilt_frame_doc,
"tilt_frame(roll, pitch, rows)\n--\n\n"
"naogait.balance.attitude_filters.tilt_frame, compiled: (cos roll, sin roll, cos pitch,\n"
"sin pitch) of the estimated sole tilt and the world vertical in the torso frame,\n"
"R_sole_torso^T (-sin pitch, cos pitch sin roll, cos pitch cos roll), rows being\n"
"R_sole_torso's three rows. Returns (trig, vertical), or None for a non-finite input or\n"
"rows of another shape (the Python function then runs).");

static PyObject *
tilt_frame(PyObject *module, PyObject *const *args, Py_ssize_t nargs)
{
    (void)module;
    if (nargs != 3) {
        PyErr_SetString(PyExc_TypeError, "tilt_frame takes three arguments");
        return NULL;
    }
    int failed = 0;
    const double roll = arg_float(args[0], &failed), pitch = arg_float(args[1], &failed);
    if (failed) {
        return NULL;
    }
    double r[9];
    const int shape = read_rows(args[2], r);
    if (shape < 0) {
        return NULL;
    }
    if (shape > 0) {
        Py_RETURN_NONE;
    }
    DECLINE_UNLESS_FINITE(roll);
    DECLINE_UNLESS_FINITE(pitch);
    for (int i = 0; i < 9; i++) {
        DECLINE_UNLESS_FINITE(r[i]);
    }
    const double trig[4] = {cos(roll), sin(roll), cos(pitch), sin(pitch)};
    const double cr = trig[0], sr = trig[1], cp = trig[2], sp = trig[3];
    const double u0 = -sp, u1 = cp * sr, u2 = cp * cr;
    const double vertical[3] = {r[0] * u0 + r[3] * u1 + r[6] * u2,
                                r[1] * u0 + r[4] * u1 + r[7] * u2,
                                r[2] * u0 + r[5] * u1 + r[8] * u2};
    PyObject *items[2] = {float_tuple(trig, 4), float_tuple(vertical, 3)};
    return steal_tuple(items, 2);
}

/* ------------------------------------------------------------------ finite_square_sum */

PyDoc_STRVAR(finite_square_sum_doc,
"finite_square_sum(vector)\n--\n\n"
"Whether the sum of the squares of a 1-D float64 buffer's entries, added in order, is\n"
"finite (True or False): every entry finite and none too large to square.\n"
"None for a buffer of another kind (the caller then asks numpy).");

static PyObject *
finite_square_sum(PyObject *module, PyObject *arg)
{
    (void)module;
    Py_buffer view;
    if (PyObject_GetBuffer(arg, &view, PyBUF_STRIDES | PyBUF_FORMAT) < 0) {
        PyErr_Clear();
        Py_RETURN_NONE;
    }
    if (view.ndim != 1 || view.itemsize != 8 || view.format == NULL
        || strcmp(view.format, "d") != 0) {
        PyBuffer_Release(&view);
        Py_RETURN_NONE;
    }
    double sum = 0.0;
    for (Py_ssize_t i = 0; i < view.shape[0]; i++) {
        const double v = *(const double *)((const char *)view.buf + i * view.strides[0]);
        sum += v * v;
    }
    PyBuffer_Release(&view);
    return PyBool_FromLong(isfinite(sum));
}

/* ------------------------------------------------------------------ records */

/* A frozen, slotted dataclass's instance from its field values, without its __init__ (which
 * sets each field through object.__setattr__). record_layout checks the fields once; the
 * layout is the class's address, then each field's slot offset. */

PyDoc_STRVAR(record_layout_doc,
"record_layout(cls, descriptors)\n--\n\n"
"The layout new_record reads for the slotted class cls: bytes of cls's address and the\n"
"offset of each of its fields' slots (descriptors: the classes' member descriptors, in\n"
"field order). Raises TypeError when a descriptor is not an object slot of cls.");

static PyObject *
record_layout(PyObject *module, PyObject *const *args, Py_ssize_t nargs)
{
    (void)module;
    if (nargs != 2 || !PyType_Check(args[0]) || !PyTuple_Check(args[1])) {
        PyErr_SetString(PyExc_TypeError, "record_layout takes a class and a tuple");
        return NULL;
    }
    PyTypeObject *cls = (PyTypeObject *)args[0];
    const Py_ssize_t n = PyTuple_GET_SIZE(args[1]);
    PyObject *out = PyBytes_FromStringAndSize(NULL, (n + 1) * (Py_ssize_t)sizeof(Py_ssize_t));
    if (out == NULL) {
        return NULL;
    }
    Py_ssize_t *layout = (Py_ssize_t *)PyBytes_AS_STRING(out);
    layout[0] = (Py_ssize_t)cls;
    for (Py_ssize_t i = 0; i < n; i++) {
        layout[i + 1] = object_slot_offset(PyTuple_GET_ITEM(args[1], i), cls);
        if (layout[i + 1] < 0) {
            Py_DECREF(out);
            PyErr_SetString(PyExc_TypeError, "each descriptor must be an object slot of cls");
            return NULL;
        }
    }
    return out;
}

PyDoc_STRVAR(new_record_doc,
"new_record(cls, layout, *values)\n--\n\n"
"A new instance of the slotted class cls with its fields' slots set to values, in field\n"
"order, as cls(*values) sets them (no __post_init__ runs). layout: record_layout(cls, ...)\n"
"of as many fields as values. Raises TypeError for a layout of another class or length.");

static PyObject *
new_record(PyObject *module, PyObject *const *args, Py_ssize_t nargs)
{
    (void)module;
    if (nargs < 2 || !PyBytes_CheckExact(args[1])) {
        PyErr_SetString(PyExc_TypeError, "new_record takes a class, a layout and the values");
        return NULL;
    }
    const Py_ssize_t n = nargs - 2;
    const Py_ssize_t *layout = (const Py_ssize_t *)PyBytes_AS_STRING(args[1]);
    if (PyBytes_GET_SIZE(args[1]) != (n + 1) * (Py_ssize_t)sizeof(Py_ssize_t)
        || layout[0] != (Py_ssize_t)args[0]) {
        PyErr_SetString(PyExc_TypeError, "the layout is not that of this class and values");
        return NULL;
    }
    PyTypeObject *cls = (PyTypeObject *)args[0];
    PyObject *obj = cls->tp_alloc(cls, 0);
    if (obj == NULL) {
        return NULL;
    }
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *value = args[2 + i];
        Py_INCREF(value);
        *(PyObject **)((char *)obj + layout[i + 1]) = value;
    }
    return obj;
}
