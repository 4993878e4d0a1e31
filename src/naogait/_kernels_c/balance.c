/* naogait._kernels: the balance controllers' usual cycles: angular momentum, step timing, the capture point, the step adjustment.
 * Part of the one translation unit src/naogait/_kernels.c includes, in its order. */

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
        /* max(0, ex - front) if ex > 0 else min(0, ex + back), and the same laterally */
        const double rx = ex > 0.0 ? py_max(0.0, ex - front) : py_min(0.0, ex + back);
        const double ry = ey > 0.0 ? py_max(0.0, ey - left) : py_min(0.0, ey + right);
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
