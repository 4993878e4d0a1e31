"""A synthetic robot with known answers, standing in for the simulator in pipeline tests.

Each trial kind returns the same keys as ``naogait.experiments.trials`` but from closed-form
laws: the robot falls above a known threshold per controller, its gyro grows linearly with
the step size, its tilt rate is a damped oscillation of known decay, and its weight stays on
the foot scheduled to swing for a known time after a push.
"""

from __future__ import annotations

import math

import numpy as np

from naogait.experiments.metrics import (
    rebound_reduction,
    resynchronisation_time,
    tilt_settling_time,
)

#: Largest stable step [m] per (direction, controller).
STEP_LIMIT = {("forward", "open_loop"): 0.02, ("forward", "am"): 0.05,
              ("forward", "am_timing"): 0.05, ("sideways", "open_loop"): 0.0,
              ("sideways", "am"): 0.04, ("sideways", "am_timing"): 0.04}  # fmt: skip
#: Largest survived tilt [rad] per controller.
TILT_LIMIT = {"open_loop": math.radians(10.0), "am": math.radians(20.0),
              "am_timing": math.radians(20.0)}  # fmt: skip
#: Tilt-rate decay [1/s] and frequency [rad/s] per controller.
TILT_DECAY = {"open_loop": (0.4, 6.0), "am": (4.0, 6.0), "am_timing": (4.0, 6.0)}
#: Largest survived push [N s] per controller (any direction, any mode).
PUSH_LIMIT = {"open_loop": 0.9, "am": 1.6, "am_timing": 2.3, "am_timing_step": 2.6,
              "defaults": 2.9}
#: Time the weight stays on the scheduled swing foot after a push [s] per controller.
DESYNC_TIME = {"open_loop": 1.5, "am": 1.0, "am_timing": 0.3}
#: Fastest speed per (axis, controller).
SPEED_LIMIT = {"forward": 0.12, "sideways": 0.05, "turn": 0.3}


def tiny_mp4(seconds: float, fps: int = 30) -> bytes:
    """A real MP4 whose frame k is a uniform grey of level k mod 256 (64 x 48 pixels)."""
    import tempfile
    from pathlib import Path

    import imageio.v3 as iio

    frames = np.zeros((int(seconds * fps), 48, 64, 3), dtype=np.uint8)
    for k in range(frames.shape[0]):
        frames[k] = (7 * k) % 256
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "v.mp4"
        iio.imwrite(path, frames, fps=fps, codec="libx264", macro_block_size=16)
        return path.read_bytes()


#: Fraction of cycles the synthetic balance loop was closed, per controller: AM + timing is
#: made to fall short, so the report must flag it.
CLOSED_LOOP = {"open_loop": 0.0, "am": 1.0, "am_timing": 0.2, "am_timing_step": 1.0,
               "defaults": 1.0}


def trial(spec):
    out = _trial(spec)
    out["controller"] = {"angular_momentum": spec.controller != "open_loop",
                         "step_timing": spec.controller in ("am_timing", "am_timing_step",
                                                            "defaults")}
    out["closed_loop_fraction"] = CLOSED_LOOP[spec.controller]
    if spec.param("video", False) and spec.kind != "walk":
        out["video_mp4"] = tiny_mp4(spec.param("duration"))
    return out


def _trial(spec):
    kind = spec.kind
    c = spec.controller
    if kind == "walk":
        direction = spec.param("direction")
        if direction in ("turn",) or spec.experiment == "speeds":
            value = max(spec.param("vx"), spec.param("vy"), spec.param("vtheta"))
            if direction == "on_spot":
                return {"fell": False, "progress": 1.0, "gyro_std": [0.1, 0.1, 0.1]}
            limit = SPEED_LIMIT[direction] * (2.0 if c != "open_loop" else 1.0)
            return {"fell": value > limit, "progress": 1.0, "gyro_std": [0.1, 0.1, 0.1]}
        step = spec.param("step")
        fell = step > STEP_LIMIT[(direction, c)] + 1e-9
        std = 0.05 + step * (1.0 if c == "open_loop" else 0.5) + 0.001 * spec.seed
        out = {"fell": fell, "fall_time": 10.0 if fell else None, "progress": 1.0,
               "gyro_std": [std, std, 0.01]}  # fmt: skip
        if spec.param("video", False):
            out["video_mp4"] = b"not really an mp4"
        return out
    if kind == "tilt":
        angle = spec.param("angle")
        fell = angle > TILT_LIMIT[c] + 1e-9
        sigma, omega = TILT_DECAY[c]
        t = np.arange(0.0, spec.param("duration"), 0.01)
        rate = -angle * omega * np.exp(-sigma * t) * np.sin(omega * t)
        tilt = angle * np.exp(-sigma * t) * np.cos(omega * t)
        out = {"fell": fell,
               "rebound_reduction": rebound_reduction(t, rate, 0.0).reduction_percent,
               "settling_time": tilt_settling_time(t, tilt, rate, 0.0)}  # fmt: skip
        if spec.param("record", False):
            out["series"] = {"t": t, "rate": rate, "tilt": tilt}
        return out
    if kind == "push":
        impulse = spec.param("impulse")
        fell = impulse > PUSH_LIMIT[c] + 1e-9
        out = {"fell": fell}
        if spec.experiment == "6.3.2.1":
            t = np.arange(0.0, spec.param("duration"), 0.01)
            t0 = spec.param("push_time")
            loss = DESYNC_TIME[c]
            # 0.25 s steps on alternating feet; for `loss` seconds after the push the foot
            # the schedule swings carries half the weight
            support = (np.floor(t / 0.25) % 2).astype(int)
            share = np.where((t >= t0) & (t < t0 + loss), 0.5, 0.0)
            swing = share * 50.0
            stance = 50.0 - swing
            force = np.where(support[:, None] == 0, np.c_[stance, swing], np.c_[swing, stance])
            plan = 0.02 * np.sin(2 * np.pi * 2.0 * t)
            real = 0.02 * np.sin(2 * np.pi * 2.0 * t - 0.3)
            out["resync_time"] = resynchronisation_time(t, support, force, t0)
            if spec.param("record", False):
                out["series"] = {"t": t, "com_plan_y": plan, "com_real_y": real}
        return out
    if kind == "ball":
        fell = c == "open_loop"
        t = np.arange(0.0, spec.param("duration"), 0.02)
        pitch = np.where(t > spec.param("release_time"), -0.1 * np.exp(-(t - 5.0) ** 2), 0.0)
        return {"fell": fell, "fall_time": 6.0 if fell else None,
                "series": {"t": t, "pitch": pitch}}  # fmt: skip
    raise ValueError(kind)
