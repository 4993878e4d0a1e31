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

/* ------------------------------------------------------------------ compliance_compensate */

/* naogait.walk.compliance.ComplianceCompensator's constants, in the order its
 * _kernel_setup packs them: per leg (left, right) the HipYawPitch axis, the six joint
 * origins, the five other joints' kinds (0: about x, 1: about y), the six link masses and
 * mass moments, the masses distal to each joint, the foot height and the chain's six joint
 * indices; then gravity, the total mass, the upper body's mass moment, 1 / kp, the largest
 * offset, the two HipYawPitch indices, the twelve leg joints' indices and the joint limits. */
typedef struct {
    double axis0[3];
    double origins[6][3];
    double kinds[5];
    double masses[6];
    double moments[6][3];
    double distal_masses[6];
    double foot_height;
    double index[6];
} ComplianceLeg;

typedef struct {
    ComplianceLeg legs[2];
    double gravity, total_mass, upper_moment[3], inv_kp, bound, hyp, rhyp;
    double leg_index[12];
    double lower[26], upper[26];
} ComplianceSetup;

/* _LegState: the chain's points, axes, distal moments and sole for the angles q. */
typedef struct {
    double points[6][3], axes[6][3], distal_moment[6][3], sole_rotation[9], sole[3];
} LegState;

static void
leg_state(const ComplianceLeg *c, const double *q, LegState *s)
{
    /* _rotation(axis0, q0): Rodrigues */
    const double x = c->axis0[0], y = c->axis0[1], z = c->axis0[2];
    const double cq = cos(q[0]), sq = sin(q[0]), v = 1.0 - cq;
    double a00 = cq + x * x * v, a01 = x * y * v - z * sq, a02 = x * z * v + y * sq,
           a10 = y * x * v + z * sq, a11 = cq + y * y * v, a12 = y * z * v - x * sq,
           a20 = z * x * v - y * sq, a21 = z * y * v + x * sq, a22 = cq + z * z * v;
    double px = c->origins[0][0], py = c->origins[0][1], pz = c->origins[0][2];
    double moments[6][3];
    s->points[0][0] = px; s->points[0][1] = py; s->points[0][2] = pz;
    s->axes[0][0] = x; s->axes[0][1] = y; s->axes[0][2] = z;
    double m = c->masses[0], kx = c->moments[0][0], ky = c->moments[0][1],
           kz = c->moments[0][2];
    moments[0][0] = m * px + a00 * kx + a01 * ky + a02 * kz;
    moments[0][1] = m * py + a10 * kx + a11 * ky + a12 * kz;
    moments[0][2] = m * pz + a20 * kx + a21 * ky + a22 * kz;
    for (int k = 1; k < 6; k++) {
        const double ox = c->origins[k][0], oy = c->origins[k][1], oz = c->origins[k][2];
        px += a00 * ox + a01 * oy + a02 * oz;
        py += a10 * ox + a11 * oy + a12 * oz;
        pz += a20 * ox + a21 * oy + a22 * oz;
        s->points[k][0] = px; s->points[k][1] = py; s->points[k][2] = pz;
        const double ck = cos(q[k]), sk = sin(q[k]);
        if (c->kinds[k - 1] == 0.0) {   /* roll about x: columns 1 and 2 mix */
            s->axes[k][0] = a00; s->axes[k][1] = a10; s->axes[k][2] = a20;
            const double b01 = ck * a01 + sk * a02, b02 = ck * a02 - sk * a01;
            const double b11 = ck * a11 + sk * a12, b12 = ck * a12 - sk * a11;
            const double b21 = ck * a21 + sk * a22, b22 = ck * a22 - sk * a21;
            a01 = b01; a02 = b02; a11 = b11; a12 = b12; a21 = b21; a22 = b22;
        } else {   /* pitch about y: columns 0 and 2 mix */
            s->axes[k][0] = a01; s->axes[k][1] = a11; s->axes[k][2] = a21;
            const double b00 = ck * a00 - sk * a02, b02 = sk * a00 + ck * a02;
            const double b10 = ck * a10 - sk * a12, b12 = sk * a10 + ck * a12;
            const double b20 = ck * a20 - sk * a22, b22 = sk * a20 + ck * a22;
            a00 = b00; a02 = b02; a10 = b10; a12 = b12; a20 = b20; a22 = b22;
        }
        m = c->masses[k];
        kx = c->moments[k][0]; ky = c->moments[k][1]; kz = c->moments[k][2];
        moments[k][0] = m * px + a00 * kx + a01 * ky + a02 * kz;
        moments[k][1] = m * py + a10 * kx + a11 * ky + a12 * kz;
        moments[k][2] = m * pz + a20 * kx + a21 * ky + a22 * kz;
    }
    double dx = 0.0, dy = 0.0, dz = 0.0;
    for (int k = 5; k >= 0; k--) {
        dx = dx + moments[k][0];
        dy = dy + moments[k][1];
        dz = dz + moments[k][2];
        s->distal_moment[k][0] = dx; s->distal_moment[k][1] = dy; s->distal_moment[k][2] = dz;
    }
    const double r[9] = {a00, a01, a02, a10, a11, a12, a20, a21, a22};
    memcpy(s->sole_rotation, r, sizeof r);
    const double fh = c->foot_height;
    s->sole[0] = px - fh * a02;
    s->sole[1] = py - fh * a12;
    s->sole[2] = pz - fh * a22;
}

/* _LegState.torques: eq. (2) for the six joints, torso frame. */
static void
leg_torques(const LegState *s, const double *distal_mass, const double *g, const double *f,
            const double *at, double *out)
{
    for (int k = 0; k < 6; k++) {
        const double px = s->points[k][0], py = s->points[k][1], pz = s->points[k][2];
        const double m = distal_mass[k];
        const double ux = s->distal_moment[k][0] - m * px, uy = s->distal_moment[k][1] - m * py,
                     uz = s->distal_moment[k][2] - m * pz;
        const double rx = at[0] - px, ry = at[1] - py, rz = at[2] - pz;
        const double mx = uy * g[2] - uz * g[1] + ry * f[2] - rz * f[1];
        const double my = uz * g[0] - ux * g[2] + rz * f[0] - rx * f[2];
        const double mz = ux * g[1] - uy * g[0] + rx * f[1] - ry * f[0];
        out[k] = -(s->axes[k][0] * mx + s->axes[k][1] * my + s->axes[k][2] * mz);
    }
}

PyDoc_STRVAR(compliance_compensate_doc,
"compliance_compensate(setup, q, support_left, both_feet, zmp, acceleration)\n--\n\n"
"naogait.walk.compliance.ComplianceCompensator.compensate, compiled (eq. (1)-(2) of its\n"
"module): setup the compensator's constants (its _kernel_setup), q the 26 angles (a\n"
"float64 vector or a tuple of floats), zmp None or two floats, acceleration two floats. Returns (the command as\n"
"a bytearray of 26 doubles, the torques (26 floats), the offsets (26 floats), the left\n"
"foot's share), or None for arrays of another kind or a non-finite leg angle, ZMP or\n"
"acceleration (the Python method then runs).");

static PyObject *
compliance_compensate(PyObject *module, PyObject *const *args, Py_ssize_t nargs)
{
    (void)module;
    if (nargs != 6) {
        PyErr_SetString(PyExc_TypeError, "compliance_compensate takes six arguments");
        return NULL;
    }
    if (!PyBytes_CheckExact(args[0])
        || PyBytes_GET_SIZE(args[0]) != (Py_ssize_t)sizeof(ComplianceSetup)) {
        PyErr_SetString(PyExc_TypeError, "the setup must be the compensator's packed doubles");
        return NULL;
    }
    ComplianceSetup st;
    memcpy(&st, PyBytes_AS_STRING(args[0]), sizeof st);
    const int support_left = PyObject_IsTrue(args[2]), both_feet = PyObject_IsTrue(args[3]);
    if (support_left < 0 || both_feet < 0) {
        return NULL;
    }
    double zmp[2] = {0.0, 0.0}, acc[2];
    const int has_zmp = args[4] != Py_None;
    if ((has_zmp && read_floats(args[4], zmp, 2, "zmp") < 0)
        || read_floats(args[5], acc, 2, "acceleration") < 0) {
        return NULL;
    }
    double q[26];
    if (read_vector(args[1], q, 26) < 0) {
        Py_RETURN_NONE;
    }
    double legq[2][6];
    for (int side = 0; side < 2; side++) {
        for (int k = 0; k < 6; k++) {
            legq[side][k] = q[(int)st.legs[side].index[k]];
            DECLINE_UNLESS_FINITE(legq[side][k]);
        }
    }
    for (int i = 0; i < 2; i++) {
        DECLINE_UNLESS_FINITE(zmp[i]);
        DECLINE_UNLESS_FINITE(acc[i]);
    }
    LegState legs[2];
    leg_state(&st.legs[0], legq[0], &legs[0]);
    leg_state(&st.legs[1], legq[1], &legs[1]);
    const LegState *sup = support_left ? &legs[0] : &legs[1];
    const double *rs = sup->sole_rotation;
    const double g = st.gravity;
    const double gravity[3] = {-g * rs[2], -g * rs[5], -g * rs[8]};
    const double mass = st.total_mass;
    double cx = st.upper_moment[0], cy = st.upper_moment[1], cz = st.upper_moment[2];
    for (int side = 0; side < 2; side++) {
        cx = cx + legs[side].distal_moment[0][0];
        cy = cy + legs[side].distal_moment[0][1];
        cz = cz + legs[side].distal_moment[0][2];
    }
    const double com[3] = {cx / mass, cy / mass, cz / mass};
    double point[3];
    if (!has_zmp) {
        const double h = (com[0] - sup->sole[0]) * rs[2] + (com[1] - sup->sole[1]) * rs[5]
                         + (com[2] - sup->sole[2]) * rs[8];
        point[0] = com[0] - h * rs[2];
        point[1] = com[1] - h * rs[5];
        point[2] = com[2] - h * rs[8];
    } else {
        const double zx = zmp[0], zy = zmp[1];
        const double local[3] = {rs[0] * zx + rs[1] * zy + rs[2] * 0.0,
                                 rs[3] * zx + rs[4] * zy + rs[5] * 0.0,
                                 rs[6] * zx + rs[7] * zy + rs[8] * 0.0};
        point[0] = sup->sole[0] + local[0];
        point[1] = sup->sole[1] + local[1];
        point[2] = sup->sole[2] + local[2];
    }
    const double fx = mass * acc[0], fy = mass * acc[1], fz = mass * g;
    const double f_local[3] = {rs[0] * fx + rs[1] * fy + rs[2] * fz,
                               rs[3] * fx + rs[4] * fy + rs[5] * fz,
                               rs[6] * fx + rs[7] * fy + rs[8] * fz};
    double shares[2], offset[3] = {0.0, 0.0, 0.0};
    if (both_feet) {
        const double *ls = legs[0].sole, *rso = legs[1].sole;
        const double ex = ls[0] - rso[0], ey = ls[1] - rso[1], ez = ls[2] - rso[2];
        const double span2 = ex * ex + ey * ey + ez * ez;
        double share = span2 <= 0.0 ? 0.5
                       : ((point[0] - rso[0]) * ex + (point[1] - rso[1]) * ey
                          + (point[2] - rso[2]) * ez) / span2;
        share = share > 0.0 ? share : 0.0;   /* max(0.0, share) */
        share = share < 1.0 ? share : 1.0;   /* min(1.0, ...) */
        shares[0] = share;
        shares[1] = 1.0 - share;
        for (int i = 0; i < 3; i++) {
            const double mid = share * ls[i] + (1.0 - share) * rso[i];
            offset[i] = point[i] - mid;
        }
    } else if (support_left) {
        shares[0] = 1.0;
        shares[1] = 0.0;
    } else {
        shares[0] = 0.0;
        shares[1] = 1.0;
    }
    double tau[26] = {0.0};
    const int hyp = (int)st.hyp;
    for (int side = 0; side < 2; side++) {
        const LegState *leg = &legs[side];
        double at[3];
        if (both_feet) {
            for (int i = 0; i < 3; i++) {
                at[i] = leg->sole[i] + offset[i];
            }
        } else {
            memcpy(at, point, sizeof at);
        }
        const double w = shares[side];
        const double force[3] = {w * f_local[0], w * f_local[1], w * f_local[2]};
        double t[6];
        leg_torques(leg, st.legs[side].distal_masses, gravity, force, at, t);
        for (int k = 1; k < 6; k++) {
            tau[(int)st.legs[side].index[k]] = t[k];
        }
        tau[hyp] += t[0];
    }
    tau[(int)st.rhyp] = tau[hyp];
    /* compensate: q plus clip(tau / kp, +-bound), within the limits, on the leg joints */
    double offsets[26] = {0.0};
    const double lo_bound = -st.bound, hi_bound = st.bound;
    for (int j = 0; j < 12; j++) {
        const int i = (int)st.leg_index[j];
        double d = tau[i] * st.inv_kp;
        if (!isfinite(d)) {
            continue;
        }
        d = d > lo_bound ? d : lo_bound;
        d = d < hi_bound ? d : hi_bound;
        offsets[i] = d;
        double v = q[i] + d;
        v = v > st.lower[i] ? v : st.lower[i];
        q[i] = v < st.upper[i] ? v : st.upper[i];
    }
    PyObject *items[4] = {PyByteArray_FromStringAndSize((const char *)q, sizeof q),
                          float_tuple(tau, 26), float_tuple(offsets, 26),
                          PyFloat_FromDouble(shares[0])};
    return steal_tuple(items, 4);
}
