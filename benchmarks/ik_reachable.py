"""The standalone leg IK on targets that are reachable by construction.

Sampling, as a user checking the IK would do it: each of the 11 independent leg joints is
drawn uniformly within its joint limits (one HipYawPitch angle for both legs: one motor
drives LHipYawPitch and RHipYawPitch), the head and arms at 0 (passed to the IK as
``upper_body``), the support foot left or right with equal odds. The configuration is kept
when its CoM is 0.20-0.28 m above the support sole (the walking range around the gait's
0.26 m); the others are redrawn and counted. Its forward kinematics
(:func:`naogait.model.kinematics.forward_kinematics`) gives the targets in the support-sole
frame: the CoM, the swing-sole pose and the torso roll and pitch. Each target is then
solved by :func:`naogait.model.ik.inverse_kinematics` from its default start.

A target counts as solved when the status is OK and the CoM of the returned angles, by the
same generic forward kinematics, is within 0.1 mm of the target. Nothing is excluded from
that rate. Two classes of samples that a real NAO standing on its support foot cannot take
are counted and reported apart (they remain valid kinematic targets): the swing foot in the
floor (a corner of its box, sole to ankle, more than 1 mm below the support sole's plane)
and the feet intersecting (the two foot boxes overlap).

Reported: the count of each status, the success rate, the CoM residual percentiles of the
solved targets (and the largest swing-sole and torso residuals), the solve time
percentiles for the targets the three stages reached and for the others (the full-chain
fallback ran, or the target was missed), and the rate on the subsets.

Usage::

    python benchmarks/ik_reachable.py [--samples 10000] [--seed 0] [--three-stages-only]
        [--json]

About 30 s for 10,000 samples on one core.
"""

from __future__ import annotations

import argparse
import collections
import json
import math
import time
from dataclasses import replace

import numpy as np

from naogait.model import JOINT_INDEX, LEG_JOINTS, NaoModel
from naogait.model.ik import IKConfig, IKStatus, inverse_kinematics
from naogait.model.kinematics import forward_kinematics
from naogait.model.postures import UPPER_BODY_JOINTS

#: Kept CoM heights above the support sole [m].
COM_HEIGHT_RANGE = (0.20, 0.28)
#: A solved target's CoM, by the generic FK, is within this of the target [m].
COM_RESIDUAL = 1e-4
#: The swing foot is "in the floor" below this height in the support-sole frame [m].
FLOOR_MARGIN = -1e-3
#: The head and arms at 0 (hands closed).
UPPER_BODY = {name: 0.0 for name in UPPER_BODY_JOINTS}


def sample_targets(model: NaoModel, n: int, seed: int) -> tuple[list[tuple], int]:
    """``n`` reachable targets ``(q, support, com, swing_sole, (roll, pitch))`` and the draws.

    Returns:
        The targets and the number of configurations drawn (kept or not).
    """
    rng = np.random.default_rng(seed)
    lower, upper = model.joint_limits()
    independent = [JOINT_INDEX[name] for name in LEG_JOINTS["left"] + LEG_JOINTS["right"][1:]]
    lo, hi = lower[independent], upper[independent]
    out, drawn = [], 0
    while len(out) < n:
        drawn += 1
        q = np.zeros(lower.size)
        q[independent] = rng.uniform(lo, hi)
        q[JOINT_INDEX["RHipYawPitch"]] = q[JOINT_INDEX["LHipYawPitch"]]
        support = "left" if rng.random() < 0.5 else "right"
        fk = forward_kinematics(model, q, support)
        if not COM_HEIGHT_RANGE[0] <= fk.com[2] <= COM_HEIGHT_RANGE[1]:
            continue
        roll, pitch, _ = fk.torso_rpy()
        out.append((q, support, fk.com, fk.sole[fk.swing], (float(roll), float(pitch))))
    return out, drawn


def foot_box(model: NaoModel, side: str) -> tuple[np.ndarray, np.ndarray]:
    """Centre and half sizes of ``side``'s foot box in its sole frame (sole to ankle) [m]."""
    foot = model.foot
    inner, outer = foot.inner_y, foot.outer_y
    y_lo, y_hi = (inner, outer) if side == "left" else (-outer, -inner)
    lo = np.array([foot.heel_x, y_lo, 0.0])
    hi = np.array([foot.toe_x, y_hi, foot.foot_height])
    return 0.5 * (lo + hi), 0.5 * (hi - lo)


def boxes_overlap(pose_a: np.ndarray, box_a: tuple, pose_b: np.ndarray, box_b: tuple) -> bool:
    """Separating-axis test of two oriented boxes (poses 4x4, boxes (centre, half sizes))."""
    ra, rb = pose_a[:3, :3], pose_b[:3, :3]
    ca = pose_a[:3, :3] @ box_a[0] + pose_a[:3, 3]
    cb = pose_b[:3, :3] @ box_b[0] + pose_b[:3, 3]
    axes = [ra[:, i] for i in range(3)] + [rb[:, i] for i in range(3)]
    axes += [np.cross(ra[:, i], rb[:, j]) for i in range(3) for j in range(3)]
    d = cb - ca
    for axis in axes:
        norm = np.linalg.norm(axis)
        if norm < 1e-9:
            continue
        u = axis / norm
        reach_a = np.sum(box_a[1] * np.abs(ra.T @ u))
        reach_b = np.sum(box_b[1] * np.abs(rb.T @ u))
        if abs(d @ u) > reach_a + reach_b:
            return False
    return True


def physical_classes(model: NaoModel, support: str, swing_sole: np.ndarray) -> tuple[bool, bool]:
    """``(swing foot in the floor, feet intersecting)`` for a target in the support frame."""
    swing = "right" if support == "left" else "left"
    centre, half = foot_box(model, swing)
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    points = (centre + corners * half) @ swing_sole[:3, :3].T + swing_sole[:3, 3]
    in_floor = bool(points[:, 2].min() < FLOOR_MARGIN)
    overlap = boxes_overlap(np.eye(4), foot_box(model, support), swing_sole,
                            (centre, half))  # fmt: skip
    return in_floor, overlap


def run(samples: int, seed: int, three_stages_only: bool) -> dict:
    """Solve the sampled targets; the summary as a dict."""
    model = NaoModel.default()
    config = IKConfig()
    if three_stages_only:
        config = replace(config, chain_fallback=False)
    targets, drawn = sample_targets(model, samples, seed)
    statuses: collections.Counter[str] = collections.Counter()
    solved = np.zeros(len(targets), dtype=bool)
    com_res = np.empty(len(targets))
    worst = np.zeros(3)  # swing position [m], swing rotation [rad], torso tilt [rad]
    times: dict[str, list[float]] = {"reached by the three stages": [],
                                     "fallback or missed": []}
    classes = np.zeros((len(targets), 2), dtype=bool)
    failures = []
    for i, (q, support, com, sole, rp) in enumerate(targets):
        t0 = time.perf_counter()
        result = inverse_kinematics(model, support, com, sole, rp, upper_body=UPPER_BODY,
                                    config=config)  # fmt: skip
        elapsed = time.perf_counter() - t0
        statuses[result.status.value] += 1
        reached = result.ok and result.detail == ""
        times["reached by the three stages" if reached else "fallback or missed"].append(elapsed)
        fk = forward_kinematics(model, result.q, support)
        com_res[i] = float(np.linalg.norm(fk.com - com))
        solved[i] = result.status is IKStatus.OK and com_res[i] < COM_RESIDUAL
        if solved[i]:
            got = fk.sole[fk.swing]
            roll, pitch, _ = fk.torso_rpy()
            cos_rot = (np.trace(got[:3, :3].T @ sole[:3, :3]) - 1.0) / 2.0
            worst = np.maximum(worst, (
                float(np.linalg.norm(got[:3, 3] - sole[:3, 3])),
                math.acos(max(-1.0, min(1.0, cos_rot))),
                max(abs(roll - rp[0]), abs(pitch - rp[1]))))  # fmt: skip
        else:
            failures.append({"index": i, "support": support, "status": result.status.value,
                             "com_residual_m": com_res[i], "detail": result.detail,
                             "leg_angles": [float(q[JOINT_INDEX[n]]) for n in
                                            LEG_JOINTS["left"] + LEG_JOINTS["right"][1:]]})
        classes[i] = physical_classes(model, support, sole)
    pct = (50, 90, 99, 99.9, 100)
    ok_res = com_res[solved]
    subsets = {"swing foot in the floor": classes[:, 0], "feet intersecting": classes[:, 1],
               "neither": ~classes[:, 0] & ~classes[:, 1]}  # fmt: skip
    return {
        "samples": len(targets), "seed": seed, "drawn": drawn,
        "three_stages_only": three_stages_only,
        "status_counts": dict(statuses),
        "solved": int(solved.sum()), "success_rate": float(solved.mean()),
        "com_residual_m_percentiles": {str(p): float(v) for p, v in zip(
            pct, np.percentile(ok_res, pct) if ok_res.size else [math.nan] * len(pct),
            strict=True)},
        "max_swing_position_error_m": float(worst[0]),
        "max_swing_orientation_error_rad": float(worst[1]),
        "max_torso_tilt_error_rad": float(worst[2]),
        "solve_time_us_percentiles": {
            path: ({str(p): float(v) * 1e6 for p, v in zip(pct, np.percentile(t, pct),
                                                             strict=True)}
                   | {"count": len(t)}) if t else {"count": 0}
            for path, t in times.items()},
        "subsets": {name: {"count": int(mask.sum()),
                           "solved": int(solved[mask].sum())} for name, mask in subsets.items()},
        "failures": failures,
    }  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=10_000, help="targets [-]")
    parser.add_argument("--seed", type=int, default=0, help="sampling seed")
    parser.add_argument("--three-stages-only", action="store_true",
                        help="no full-chain fallback (the three stages' pose and status)")
    parser.add_argument("--json", action="store_true", help="one JSON object on stdout")
    args = parser.parse_args(argv)
    if args.samples < 1:
        parser.error("--samples must be >= 1")
    out = run(args.samples, args.seed, args.three_stages_only)
    if args.json:
        print(json.dumps(out))
        return 0
    n = out["samples"]
    print(f"{n} reachable targets (seed {args.seed}; {out['drawn']} configurations drawn, "
          f"{out['drawn'] - n} outside CoM height {COM_HEIGHT_RANGE[0]:.2f}-"
          f"{COM_HEIGHT_RANGE[1]:.2f} m)" + (", three stages only" if args.three_stages_only
                                             else ""))  # fmt: skip
    print(f"solved (OK, CoM residual < {COM_RESIDUAL * 1e3:.1f} mm): {out['solved']} "
          f"= {100.0 * out['success_rate']:.2f} %")
    for status in IKStatus:
        count = out["status_counts"].get(status.value, 0)
        print(f"  {status.value:14s} {count:6d}  {100.0 * count / n:6.2f} %")
    print("CoM residual of the solved targets [mm]: " + ", ".join(
        f"p{p} {v * 1e3:.1e}" for p, v in out["com_residual_m_percentiles"].items()))
    print(f"largest swing-sole error {out['max_swing_position_error_m'] * 1e3:.1e} mm / "
          f"{math.degrees(out['max_swing_orientation_error_rad']):.1e} deg, torso roll/pitch "
          f"{math.degrees(out['max_torso_tilt_error_rad']):.1e} deg")
    for path, table in out["solve_time_us_percentiles"].items():
        if table["count"]:
            print(f"solve time [us], {path} ({table['count']}): " + ", ".join(
                f"p{p} {v:.0f}" for p, v in table.items() if p != "count"))
    for name, sub in out["subsets"].items():
        rate = 100.0 * sub["solved"] / sub["count"] if sub["count"] else math.nan
        print(f"subset {name}: {sub['count']} targets, {sub['solved']} solved ({rate:.2f} %)")
    for f in out["failures"][:20]:
        print(f"  failed #{f['index']} ({f['support']}): {f['status']}, CoM residual "
              f"{f['com_residual_m'] * 1e3:.3f} mm: {f['detail']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
