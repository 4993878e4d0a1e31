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
 *   zmp_samples      naogait.walk.zmp_reference.zmp_reference, the timeline sampled;
 *   compliance_compensate  naogait.walk.compliance.ComplianceCompensator.compensate (the
 *                    servos' deflection under the legs' load, fed forward);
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
 *   tilt_frame       naogait.balance.attitude_filters.tilt_frame (the estimate's trig and
 *                    the vertical in the torso frame);
 *   finite_square_sum  whether q . q is finite (the IK stage's last guard on its angles);
 *   new_record       a frozen slotted dataclass from its field values (record_layout: the
 *                    slots' offsets, checked once), in place of its __init__;
 *   swing_sole_tilt  the arithmetic of naogait.engine.stages.joints.SwingLevellingStage
 *                    ._swing_tilt (the swing leg's chain, then the sole's roll and pitch);
 *   carry_over_tilt  that of naogait.balance.attitude.AttitudeEstimator._carry_over (the
 *                    tilt re-expressed in the new support sole at an exchange);
 *   relative_sole    that of naogait.walk.odometry._relative (the encoders' step);
 *   mpc_advance      naogait.walk.com_mpc.CoMMpc.advance (thesis 4.11, 4.5), and both axes
 *                    at once (mpc_advance_pair, naogait.walk.com_mpc.advance_pair).
 *
 * The last four replace numpy's products: 3x3 and 4x4 matrices and the MPC's dot product.
 * numpy hands those to its BLAS. On x86-64 with FMA, OpenBLAS's dgemm kernels round each
 * entry as fused multiply-adds accumulated from +0.0 in the order of the sum, and its ddot
 * accumulates blocks of 16 in 16 lanes of fused multiply-adds summed pairwise; these kernels
 * call fma() in those orders (blas_entry, blas_dot), so they give numpy's floats there.
 * Where a BLAS rounds otherwise (a CPU without FMA, another BLAS), numpy's products
 * themselves differ in the last bit, and the kernels keep the fused rounding.
 * tests/test_fused_kernels.py and tests/walk/test_mpc_kernel.py check them against exact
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
#include <structmember.h>

#define DECLINE_UNLESS_FINITE(v) do { if (!isfinite(v)) { Py_RETURN_NONE; } } while (0)

/* The kernels, by domain: one translation unit, so every helper stays static. A part may
 * use what the parts before it define. */
#include "_kernels_c/common.h"
#include "_kernels_c/model.c"
#include "_kernels_c/sim.c"
#include "_kernels_c/attitude.c"
#include "_kernels_c/walk.c"
#include "_kernels_c/products.c"
#include "_kernels_c/balance.c"
#include "_kernels_c/stages.c"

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
    {"zmp_samples", (PyCFunction)(void (*)(void))zmp_samples, METH_FASTCALL, zmp_samples_doc},
    {"compliance_compensate", (PyCFunction)(void (*)(void))compliance_compensate, METH_FASTCALL,
     compliance_compensate_doc},
    {"mpc_advance", (PyCFunction)(void (*)(void))mpc_advance, METH_FASTCALL, mpc_advance_doc},
    {"mpc_advance_pair", (PyCFunction)(void (*)(void))mpc_advance_pair, METH_FASTCALL,
     mpc_advance_pair_doc},
    {"tilt_frame", (PyCFunction)(void (*)(void))tilt_frame, METH_FASTCALL, tilt_frame_doc},
    {"finite_square_sum", (PyCFunction)finite_square_sum, METH_O, finite_square_sum_doc},
    {"record_layout", (PyCFunction)(void (*)(void))record_layout, METH_FASTCALL,
     record_layout_doc},
    {"new_record", (PyCFunction)(void (*)(void))new_record, METH_FASTCALL, new_record_doc},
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
