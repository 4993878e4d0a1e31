"""Fixed postures and per-joint constants used while walking.

The gait moves only the legs (thesis 3.5: the head and arms are not used by the gait); the
head and arms hold :data:`WALKING_UPPER_BODY`. The standing walking pose itself depends on
the leg inverse kinematics: :func:`naogait.model.ik.walking_stance`.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType

from naogait.model.joints import JOINT_NAMES, LEG_JOINTS

#: Head and arm angles held while walking [rad] (hands: opening fraction 0..1).
#:
#: - Head straight (HeadYaw = HeadPitch = 0): the head is 0.6 kg on top of the torso; any
#:   offset moves the CoM the MPC has to carry, and a straight head keeps the model simple.
#: - Arms hanging slightly in front of the body (ShoulderPitch 1.45 rad, 83 deg; +pi/2 is
#:   straight down) and away from it (ShoulderRoll +-0.20 rad, 11 deg): the hands clear the
#:   thighs when the hip flexes and rolls during the step, and the arms' CoM sits a little
#:   forward, over the feet rather than behind the ankles.
#: - Elbows bent (ElbowRoll -+0.55 rad, 32 deg), with ElbowYaw -+1.40 rad turning the
#:   elbow's bending plane close to the sagittal plane: the forearms point forward and down,
#:   so the hands stay in front of the hips and outside the thighs.
#: - Wrists neutral and hands closed (WristYaw 0, Hand 0): nothing for the gait to move.
#: - Left and right mirror each other, so the posture adds no lateral CoM offset.
WALKING_UPPER_BODY: Mapping[str, float] = MappingProxyType({
    "HeadYaw": 0.0,
    "HeadPitch": 0.0,
    "LShoulderPitch": 1.45,
    "LShoulderRoll": 0.20,
    "LElbowYaw": -1.40,
    "LElbowRoll": -0.55,
    "LWristYaw": 0.0,
    "LHand": 0.0,
    "RShoulderPitch": 1.45,
    "RShoulderRoll": -0.20,
    "RElbowYaw": 1.40,
    "RElbowRoll": 0.55,
    "RWristYaw": 0.0,
    "RHand": 0.0,
})

#: Upper-body joint names (every NAOqi joint that is not a leg joint), NAOqi order.
UPPER_BODY_JOINTS: tuple[str, ...] = tuple(
    n for n in JOINT_NAMES if n not in LEG_JOINTS["left"] and n not in LEG_JOINTS["right"])

#: Leg stiffness while walking [0..1]: the value the thesis found best on the NAO (thesis
#: 3.4.2): stiff enough legs to track the gait under load.
LEG_STIFFNESS = 0.7

#: Head and arm stiffness while walking [0..1] (thesis 3.4.2): they carry no weight and are
#: the most exposed in a fall.
UPPER_BODY_STIFFNESS = 0.3

#: Stiffness while walking per joint [0..1]: :data:`LEG_STIFFNESS` on the legs,
#: :data:`UPPER_BODY_STIFFNESS` on the head and arms.
WALKING_STIFFNESS: Mapping[str, float] = MappingProxyType({
    n: (LEG_STIFFNESS if n in LEG_JOINTS["left"] or n in LEG_JOINTS["right"]
        else UPPER_BODY_STIFFNESS)
    for n in JOINT_NAMES
})

#: The safe crouch commanded after a detected fall, and the pose a robot is crouched in when
#: it stops [rad] (legs; the arms keep :data:`WALKING_UPPER_BODY`). Knees folded close to
#: their 2.11 rad limit, hips and ankles bent so that the torso stays about upright above the
#: feet (HipPitch + KneePitch + AnklePitch = 0.05 rad): the CoM drops from 0.26 m to about
#: 0.17 m, the posture of NAOqi's "Crouch" (the rest posture the robot is carried and switched
#: off in), which keeps the knees and the hips, not the hands or the head, as the first points
#: to touch the ground. Each value lies 0.03-0.06 rad inside the joint limits
#: (``nao_h25_v5.json``).
CROUCH_POSTURE: Mapping[str, float] = MappingProxyType({
    "LHipYawPitch": 0.0, "LHipRoll": 0.0, "LHipPitch": -0.85, "LKneePitch": 2.05,
    "LAnklePitch": -1.15, "LAnkleRoll": 0.0,
    "RHipYawPitch": 0.0, "RHipRoll": 0.0, "RHipPitch": -0.85, "RKneePitch": 2.05,
    "RAnklePitch": -1.15, "RAnkleRoll": 0.0,
})  # fmt: skip

#: CoM height of the gait above the support sole [m] (thesis Table 4.1: 260 mm).
WALKING_COM_HEIGHT = 0.26

