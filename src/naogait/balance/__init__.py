"""Balance feedback (thesis chapter 5): attitude estimator, angular-momentum and step timing.

Modules:

- :mod:`~naogait.balance.attitude` — :class:`AttitudeEstimator` (5.2): per-plane Kalman
  filter on the support sole's tilt relative to the ground from gyro, accelerometer, FSRs and
  the caller's forward kinematics.
- :mod:`~naogait.balance.ground` — :func:`estimated_poses_in_ground`: feet, torso and CoM in
  the ground frame from the estimated tilt and FK.
- :mod:`~naogait.balance.angular_momentum` — :class:`AngularMomentumController` (5.3): shifts
  the CoM MPC's state by ``P theta T`` per plane, inside phase-space bounds.
- :mod:`~naogait.balance.step_timing` — :class:`StepTimingController` (5.4): delays the
  support exchange by one cycle when the orbital energy says the CoM is late.
- :mod:`~naogait.balance.lipm` — pendulum formulas shared by the above (5.11-5.19).
- :mod:`~naogait.balance.gyro_damping` — :class:`GyroDamping` (beyond the thesis): ankle
  offsets from the torso's rate that damp the soft servos' lean mode while the engine stands
  and calibrates.
- :mod:`~naogait.balance.supervisor` — :class:`BalanceSupervisor`: loop mode (calibrating,
  closed loop, open-loop fallback on repeated dropouts), fall detection and the safe crouch.
- :mod:`~naogait.balance.heading` — :class:`HeadingHold` (beyond the thesis): the gyro's
  heading against the plan's, fed back as a turn correction of the footsteps.
- :mod:`~naogait.balance.joint_tracking` — :class:`JointTrackingIntegrator`: a PID on each leg
  joint's tracking error from the encoders.
- :mod:`~naogait.balance.com_feedback` — :class:`CoMFeedback`: the encoders' CoM error,
  integrated into the IK's CoM target.

Conventions: SI units; support-sole frame x forward, y left, z up; tilt angles right-handed
about the sole's axes (positive pitch = toe down, positive roll = left edge up).

How the engine calls them, once per control cycle of period T
----------------------------------------------------------------
Construction (once): ``attitude = AttitudeEstimator(T, AttitudeConfig())``,
``am = AngularMomentumController(model, T, AngularMomentumConfig(), com_height=<the MPC's CoM
height>)``, ``timing = StepTimingController(model, T, StepTimingConfig(), step_duration=<the
walk's step duration>, com_height=<the MPC's CoM height>)``. ``engine.reset()`` calls
``reset()`` on all three.

Each cycle, in this order, before the MPC step:

1. **Kinematics.** ``fk = model.forward_kinematics(q, support)`` with ``q`` the measured joint
   angles of the frame (the last command where a reading is NaN); ``support`` is the side
   that carries the robot this cycle.
2. **Attitude.** ``est = attitude.step(frame, fk.torso, support, standing=S)`` where
   ``frame`` is the cycle's :class:`~naogait.signals.SensorFrame` (``None`` if none came)
   and ``S`` is true while the engine commands the static stand posture (it feeds the gyro
   offset calibration: ``calibration_duration`` = 1 s of still standing). Walking should
   start only once ``est.calibrated``. If ``est.sensors_lost`` (repeated dropouts) or not
   ``est.valid``, skip steps 3 and 4 this cycle (open loop) and report it. The engine leaves
   these decisions, and fall detection, to :class:`BalanceSupervisor` (``update(time, est,
   R_sole_torso)`` gives the :class:`LoopMode`; steps 3-4 run only in ``CLOSED_LOOP``).
3. **Angular momentum** (if enabled). ``out = am.step(est.roll, est.pitch, mpc_x.state,
   mpc_y.state, engine.support_pose(), support)``; the support pose is the support sole's
   ``(x, y, yaw)`` in the MPC's (world) frame (a ``GroundPose`` works as is). Then
   ``mpc_x.set_state(out.com_x)`` and ``mpc_y.set_state(out.com_y)`` (thesis Fig. 5.7),
   before the MPC steps from that state. Only positions change.
4. **Step timing** (if enabled, while a step runs). Express the (shifted) MPC state in the
   support-sole frame: lateral position ``y_s`` and velocity ``vy_s``; take the current
   step's landing ankle (the next support's sole origin) lateral position in the same frame
   ``y_next``, and the time from this cycle to the cycle of the scheduled support exchange
   ``t_x`` (delays already granted included; 0 when it is this cycle).
   ``d = timing.step(y_s, vy_s, support, y_next, t_x)``; if ``d.delay``, move the scheduled
   exchange and every later footstep ``d.delay_time`` (one period) later
   (``engine.delay_exchange()``), so the ZMP reference keeps the current support one more
   cycle. Steps are never shortened.
5. **MPC, swing foot, IK** as in the open-loop engine, from the updated state and schedule.
   When the (possibly delayed) exchange is reached, the support side swaps; the next cycle
   passes the new ``support`` to steps 1-4 (the estimator carries its tilt over and the
   timing controller starts a new step).

Outputs the engine keeps for telemetry: ``est`` (tilt, rates, contact, dropouts), ``am.last``
(requested and applied shifts, bounded flags), ``timing.last`` (predicted and scheduled
exchange time, energies, delay reason).
"""

from naogait.balance.angular_momentum import (
    AngularMomentumConfig,
    AngularMomentumController,
    AngularMomentumOutput,
    angular_momentum_shift,
    bounded_shift,
)
from naogait.balance.attitude import (
    AttitudeConfig,
    AttitudeEstimate,
    AttitudeEstimator,
    Calibration,
)
from naogait.balance.ground import GroundPoses, estimated_poses_in_ground, ground_from_support
from naogait.balance.gyro_damping import GyroDamping, GyroDampingConfig
from naogait.balance.lipm import nominal_target_energy, orbital_energy, pendulum_rate
from naogait.balance.step_timing import (
    DelayReason,
    ExchangePrediction,
    OrbitStatus,
    StepTimingConfig,
    StepTimingController,
    StepTimingDecision,
    predict_exchange,
)
from naogait.balance.supervisor import (
    BalanceSupervisor,
    LoopMode,
    SafetyConfig,
    SupervisorEvent,
    torso_tilt,
)

__all__ = [
    "AngularMomentumConfig",
    "AngularMomentumController",
    "AngularMomentumOutput",
    "AttitudeConfig",
    "AttitudeEstimate",
    "AttitudeEstimator",
    "BalanceSupervisor",
    "Calibration",
    "DelayReason",
    "ExchangePrediction",
    "GroundPoses",
    "GyroDamping",
    "GyroDampingConfig",
    "LoopMode",
    "OrbitStatus",
    "SafetyConfig",
    "StepTimingConfig",
    "StepTimingController",
    "StepTimingDecision",
    "SupervisorEvent",
    "angular_momentum_shift",
    "bounded_shift",
    "estimated_poses_in_ground",
    "ground_from_support",
    "nominal_target_energy",
    "orbital_energy",
    "pendulum_rate",
    "predict_exchange",
    "torso_tilt",
]
