"""The smallest engine: :class:`HoldPose` holds one pose at fixed stiffness."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from naogait.model.joints import JOINT_NAMES
from naogait.model.kinematics import joint_vector
from naogait.model.nao import NaoModel
from naogait.signals import JointCommand, SensorFrame, Velocity
from naogait.sim.servos import DEFAULT_STIFFNESS


class HoldPose:
    """The smallest controller: holds one pose at fixed stiffness.

    It implements :class:`naogait.signals.Engine` and stands in for the walking engine in
    standing tests and gap measurements. It has no stance of its own (the simulation starts
    the robot in the walking stance and the servos then move it to ``pose``), no telemetry
    and no holding model.

    Args:
        pose: Joint angles [rad]: a mapping of NAOqi names (missing joints 0) or a (26,) array;
            ``None`` uses ``naogait.model.ik.walking_stance(model)``.
        model: NAO model for the default pose.
        stiffness: Stiffness per joint (26,) or one value; default
            :data:`~naogait.sim.servos.DEFAULT_STIFFNESS`.
        period: Control period [s].
    """

    stance = None
    telemetry = None
    holding_command = None

    def __init__(self, pose: Mapping[str, float] | np.ndarray | None = None,
                 model: NaoModel | None = None, stiffness: float | np.ndarray | None = None,
                 period: float = 0.01) -> None:
        if pose is None:
            from naogait.model.ik import walking_stance

            pose = walking_stance(model or NaoModel.default())
        self.positions = joint_vector(pose)
        stiff = DEFAULT_STIFFNESS if stiffness is None else np.broadcast_to(
            np.asarray(stiffness, dtype=float), (len(JOINT_NAMES),))
        self.stiffness = np.array(stiff, dtype=float)
        self.period = float(period)

    def reset(self) -> None:
        """Nothing to forget."""

    def command(self, vx: float = 0.0, vy: float = 0.0, vtheta: float = 0.0) -> Velocity:
        """Walking is not possible: every command is clipped to zero."""
        from naogait.walk.command import WalkCommand

        return WalkCommand(0.0, 0.0, 0.0)

    def stand(self) -> None:
        """Already standing."""

    def tick(self, frame: SensorFrame | None) -> JointCommand:
        """The held pose."""
        return JointCommand(self.positions, self.stiffness, "standing")
