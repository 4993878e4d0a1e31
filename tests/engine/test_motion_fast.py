"""The motion stage's measured pose, kept while the encoder odometry's array is the same."""

from __future__ import annotations

import numpy as np

from naogait.engine.stages.motion import MotionStage
from naogait.walk.ground import GroundPose


def _stage() -> MotionStage:
    stage = MotionStage.__new__(MotionStage)  # no path controller needed for the pose
    stage._measured = (None, None)
    return stage


def test_measured_pose_equals_the_array_and_is_kept_for_a_read_only_array() -> None:
    stage = _stage()
    pose = np.array([0.1, -0.2, 0.3])
    pose.setflags(write=False)
    first = stage._measured_pose(pose)
    assert type(first) is GroundPose and first == GroundPose(0.1, -0.2, 0.3)
    assert stage._measured_pose(pose) is first
    other = np.array([0.1, -0.2, 0.3])
    other.setflags(write=False)
    assert stage._measured_pose(other) is not first  # a new array: a new pose


def test_a_writeable_array_is_read_every_time() -> None:
    stage = _stage()
    pose = np.array([0.1, -0.2, 0.3])
    assert stage._measured_pose(pose) == GroundPose(0.1, -0.2, 0.3)
    pose[0] = 0.5
    assert stage._measured_pose(pose) == GroundPose(0.5, -0.2, 0.3)
