"""Test doubles and measurement helpers for the simulation tests."""

from __future__ import annotations

import math

import numpy as np

from naogait.model import NaoModel
from naogait.model.joints import JOINT_INDEX
from naogait.signals import JointCommand
from naogait.sim import HoldPose

MODEL = NaoModel.default()


class SineJoint(HoldPose):
    """Holds the walking stance and drives one joint with a sinusoid (thesis 3.4.1)."""

    def __init__(self, joint: str, amplitude: float = 0.1, frequency: float = 2.0,
                 **kwargs) -> None:
        super().__init__(**kwargs)
        self.index = JOINT_INDEX[joint]
        self.amplitude = amplitude
        self.frequency = frequency
        self.base = self.positions.copy()
        self.t = 0.0

    def tick(self, frame) -> JointCommand:
        pos = self.base.copy()
        pos[self.index] += self.amplitude * math.sin(2.0 * math.pi * self.frequency * self.t)
        self.t += self.period
        return JointCommand(pos, self.stiffness, "standing")


def xcorr_peak_lag(command: np.ndarray, reading: np.ndarray, period: float,
                   max_lag: int = 20) -> tuple[int, float]:
    """Lag of the cross-correlation maximum between two sampled signals.

    Returns the integer lag in samples and the parabola-refined lag in seconds.
    """
    c = command - command.mean()
    r = reading - reading.mean()
    n = len(c)
    xc = np.array([np.dot(c[: n - k], r[k:]) / (n - k) for k in range(max_lag + 1)])
    k = int(np.argmax(xc))
    offset = 0.0
    if 0 < k < max_lag:
        y0, y1, y2 = xc[k - 1], xc[k], xc[k + 1]
        offset = 0.5 * (y0 - y2) / (y0 - 2.0 * y1 + y2)
    return k, (k + offset) * period


def torso_pitch_in_sole(q: np.ndarray, side: str = "left") -> float:
    """Torso pitch in ``side``'s sole frame from joint angles, by the controller's FK [rad]."""
    return float(MODEL.forward_kinematics(q, side).torso_rpy()[1])


def torso_roll_in_sole(q: np.ndarray, side: str = "left") -> float:
    """Torso roll in ``side``'s sole frame from joint angles [rad]."""
    return float(MODEL.forward_kinematics(q, side).torso_rpy()[0])
