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

Conventions: SI units; support-sole frame x forward, y left, z up; tilt angles right-handed
about the sole's axes (positive pitch = toe down, positive roll = left edge up).

How a control cycle uses them
-----------------------------
The engine's stages (:mod:`naogait.engine.stages`) call them once per cycle of period T, in
this order, before the CoM MPC steps; each result is a field of the cycle's record that the
stage owning what it changes applies:

1. **Attitude.** ``est = attitude.step(frame, R_sole_torso, support, standing=S)``, with
   ``R_sole_torso`` by forward kinematics of the support leg and ``S`` true while the robot
   stands (those cycles feed the gyro calibration). Walking waits for ``est.calibrated``.
2. **Supervisor.** ``supervisor.update(time, est, R_sole_torso)`` gives the
   :class:`LoopMode`; the controllers below run only in ``CLOSED_LOOP``.
3. **Angular momentum.** ``out = am.step(est.roll, est.pitch, state_x, state_y,
   support_pose, support)`` with the MPC's states at the start of the cycle: the MPC steps
   from ``out.com_x``, ``out.com_y`` (thesis Fig. 5.7). Only positions change.
4. **Step timing** (while a step runs). ``d = timing.step(y_s, vy_s, support, y_next,
   t_x)`` with the shifted lateral state and the landing ankle in the support-sole frame and
   ``t_x`` the time to the scheduled exchange (delays granted included); if ``d.delay`` the
   scheduler moves the exchange and every later footstep one period later before this
   cycle's ZMP preview. Steps are never shortened.
5. **Heading hold.** ``heading.update(rate, planned_yaw, walking)`` every cycle and
   ``heading.refresh()`` at each support exchange: the turn correction of the footsteps.

While the engine stands and calibrates the gyro, :class:`GyroDamping` adds to the joint
command.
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
from naogait.balance.heading import HeadingConfig, HeadingHold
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
    "HeadingConfig",
    "HeadingHold",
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
