/* naogait._kernels: the footstep planner's landing and footstep region (naogait.walk).
 * Part of the one translation unit src/naogait/_kernels.c includes, in its order. */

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

/* ------------------------------------------------------------------ zmp_samples */

PyDoc_STRVAR(zmp_samples_doc,
"zmp_samples(segments, first_tick, horizon)\n--\n\n"
"naogait.walk.zmp_reference.zmp_reference without out, compiled: the piecewise-constant\n"
"reference of the timeline segments (tuples (start_tick, x, y), sorted) sampled at ticks\n"
"first_tick .. first_tick + horizon - 1. Returns bytes of the (2, horizon) samples, row\n"
"by row, or None where the segments do not cover the horizon from its first sample, a\n"
"segment is not a tuple of an int and two floats, or horizon is not positive (the Python\n"
"function then samples).");

static PyObject *
zmp_samples(PyObject *module, PyObject *const *args, Py_ssize_t nargs)
{
    (void)module;
    if (nargs != 3) {
        PyErr_SetString(PyExc_TypeError, "zmp_samples takes three arguments");
        return NULL;
    }
    const long long first = PyLong_AsLongLong(args[1]);
    const Py_ssize_t horizon = PyLong_AsSsize_t(args[2]);
    if ((first == -1 || horizon == -1) && PyErr_Occurred()) {
        PyErr_Clear();
        Py_RETURN_NONE;
    }
    PyObject *segments = args[0];
    if (horizon <= 0 || !PyList_CheckExact(segments)) {
        Py_RETURN_NONE;
    }
    const Py_ssize_t n = PyList_GET_SIZE(segments);
    PyObject *out = PyBytes_FromStringAndSize(NULL, 2 * horizon * (Py_ssize_t)sizeof(double));
    if (out == NULL) {
        return NULL;
    }
    double *xs = (double *)PyBytes_AS_STRING(out), *ys = xs + horizon;
    Py_ssize_t filled = 0;   /* samples 0 .. filled - 1 are set, in order */
    long long start = 0, next_start = 0;
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *seg = PyList_GET_ITEM(segments, i);
        PyObject *nxt = i + 1 < n ? PyList_GET_ITEM(segments, i + 1) : NULL;
        if (!PyTuple_Check(seg) || PyTuple_GET_SIZE(seg) != 3
            || !PyFloat_CheckExact(PyTuple_GET_ITEM(seg, 1))
            || !PyFloat_CheckExact(PyTuple_GET_ITEM(seg, 2))
            || (nxt != NULL && (!PyTuple_Check(nxt) || PyTuple_GET_SIZE(nxt) != 3))) {
            Py_DECREF(out);
            Py_RETURN_NONE;
        }
        start = i == 0 ? PyLong_AsLongLong(PyTuple_GET_ITEM(seg, 0)) : next_start;
        next_start = nxt != NULL ? PyLong_AsLongLong(PyTuple_GET_ITEM(nxt, 0)) : 0;
        if (PyErr_Occurred()) {
            PyErr_Clear();
            Py_DECREF(out);
            Py_RETURN_NONE;
        }
        /* the Python loop's span [a, b), clamped to the horizon */
        long long a = start - first;
        long long b = nxt != NULL ? next_start - first : (long long)horizon;
        if (a >= horizon) {
            break;
        }
        a = a < 0 ? 0 : a;
        b = b > horizon ? (long long)horizon : b;
        if (b <= a) {
            continue;
        }
        if (a != filled) {   /* a gap or an overlap: not a covering timeline */
            Py_DECREF(out);
            Py_RETURN_NONE;
        }
        const double x = PyFloat_AS_DOUBLE(PyTuple_GET_ITEM(seg, 1)),
                     y = PyFloat_AS_DOUBLE(PyTuple_GET_ITEM(seg, 2));
        for (long long k = a; k < b; k++) {
            xs[k] = x;
            ys[k] = y;
        }
        filled = (Py_ssize_t)b;
    }
    if (filled != horizon) {
        Py_DECREF(out);
        Py_RETURN_NONE;
    }
    return out;
}
