"""Configuration of the walk engine: one frozen config per stage.

Override any field with :func:`dataclasses.replace`; nothing is read from globals.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from naogait.model.ik import IKConfig
from naogait.walk.com_mpc import MpcConfig
from naogait.walk.command import CommandLimits
from naogait.walk.footsteps import FootstepConfig
from naogait.walk.swing import SwingConfig


@dataclass(frozen=True)
class PostureConfig:
    """Body posture of the gait.

    Attributes:
        com_height: CoM height above the support sole [m]; 260 mm (thesis Table 4.1). The
            MPC's cart-table height and the IK's CoM target.
        torso_roll: Torso roll in the support-sole frame [rad]; 0, upright (thesis 4.2).
        torso_pitch: Torso pitch in the support-sole frame [rad]; 0, upright (thesis 4.2).
    """

    com_height: float = 0.26
    torso_roll: float = 0.0
    torso_pitch: float = 0.0


@dataclass(frozen=True)
class StiffnessConfig:
    """Joint stiffness while walking, 0..1 (NAOqi's fraction of the maximum torque).

    Attributes:
        legs: Leg joints; 0.7 (thesis 3.4.2: accurate tracking under load).
        upper_body: Head and arm joints; 0.3 (thesis 3.4.2: they carry no weight and are the
            most exposed in a fall).
    """

    legs: float = 0.7
    upper_body: float = 0.3


@dataclass(frozen=True)
class WalkConfig:
    """Everything the engine can tune, one frozen config per stage.

    Override with :func:`dataclasses.replace`, e.g.
    ``replace(cfg, swing=replace(cfg.swing, step_height=0.015))``.

    Attributes:
        period: Control cycle [s]; 10 ms on the NAO V5 (thesis Table 4.1), 12 ms on the
            V6 (LoLA, see :meth:`nao_v6`). The MPC period follows it, and the preview,
            queue and step durations are converted to cycles of it.
        command: Command clipping ellipsoid.
        footsteps: Footstep planner.
        swing: Swing-foot trajectory.
        mpc: CoM MPC.
        posture: CoM height and torso orientation.
        stiffness: Joint stiffness.
        ik: Leg inverse kinematics.
    """

    period: float = 0.01
    command: CommandLimits = field(default_factory=CommandLimits)
    footsteps: FootstepConfig = field(default_factory=FootstepConfig)
    swing: SwingConfig = field(default_factory=SwingConfig)
    mpc: MpcConfig = field(default_factory=MpcConfig)
    posture: PostureConfig = field(default_factory=PostureConfig)
    stiffness: StiffnessConfig = field(default_factory=StiffnessConfig)
    ik: IKConfig = field(default_factory=IKConfig)

    @classmethod
    def nao_v6(cls) -> WalkConfig:
        """The NAO V6 cycle: its LoLA interface exchanges one packet every 12 ms."""
        return cls(period=0.012)
