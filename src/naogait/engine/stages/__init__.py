"""The stages of the control cycle, grouped by concern (see :mod:`naogait.engine.wiring`).

- :mod:`~naogait.engine.stages.sensing`: the sensor input, the support leg's kinematics, the
  attitude estimate, the loop mode, the calibration hold, the torso's yaw rate and the
  encoder odometry (thesis 5.2).
- :mod:`~naogait.engine.stages.pattern`: the open-loop pattern of chapter 4: phase
  scheduler (two stages: the schedule, then its preview), ZMP reference, swing foot, CoM MPC
  and leg IK.
- :mod:`~naogait.engine.stages.controllers`: the feedback controllers that act on the plan:
  angular momentum (5.3), step timing (5.4), heading hold.
- :mod:`~naogait.engine.stages.joints`: what turns the planned angles into the joint command:
  the compliance feed-forward, gyro damping and the fall's crouch.
- :mod:`naogait.engine.telemetry`: the telemetry stage and its record.

Each stage wraps a component of :mod:`naogait.walk`, :mod:`naogait.balance` or
:mod:`naogait.model` (which know nothing of the record) and declares the fields it requires,
uses and provides (:mod:`naogait.engine.stage`).
"""
