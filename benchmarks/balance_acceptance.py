"""Acceptance of the balance feedback (thesis chapter 5) in simulation, and its tuning runs.

Runs the walk engine in the MuJoCo simulation (``thesis`` reality gap by default) with every
balance controller on and with the engine open loop, and reports:

1. walks of ``--duration`` seconds (30 s) at forward 0.15 m/s, sideways 0.05 m/s, turning
   0.5 rad/s, an arc (0.10 m/s, 0.3 rad/s) and on the spot, seeds 0-4: falls and the fraction of
   the commanded displacement achieved (accepted: no fall and at least 80 %);
2. the fastest forward and sideways speed at which no seed falls;
3. the pendulum ball of thesis 6.3.2.2 (1.89 J in the back while walking on the spot), ten
   seeds: robots that stay up;
4. the attitude estimator's RMS error against the simulator's true support-sole tilt while
   walking (closed loop, before any fall).

Displacement: forward and sideways runs measure the torso's displacement along the initial
heading (left axis) against ``v * duration``; turning measures the torso's yaw change against
``vtheta * duration``; the arc measures the torso path length (sampled every 0.25 s, one step)
against ``vx * duration``. Walking on the spot only has to stay up (its drift is reported).

Usage::

    python benchmarks/balance_acceptance.py out.json            # everything, both configs
    python benchmarks/balance_acceptance.py out.json --quick    # 2 seeds, 10 s, for a check
    python benchmarks/balance_acceptance.py out.json --configs closed_loop am_only \\
        --parts walks --seeds 0 1 2

Named configurations (``--configs``) are in :data:`CONFIGS`; tuning variants are added there,
never by changing the simulator's reality gap. Runs go through ``ProcessPoolExecutor(2)``.

Servo compliance (``naogait.walk.compliance``): ``<mode>_comp`` / ``<mode>_nocomp`` switch the
feed-forward explicitly for ``open_loop``, ``am_only`` and ``closed_loop`` (AM + timing);
``*_kp_<f>`` give the engine a servo model ``f`` times the identified 21.1 N m/rad;
``ff_commanded_tilt*`` add the thesis' tilt assumption; ``closed_loop_tracking_*`` and
``closed_loop_com_*`` the encoder feedbacks. Balance variants: ``closed_loop_gd_*`` (gyro
damping: when it acts, and its gains while walking), ``flat_contact_*`` (roll-reset rule),
``timing_*`` (step-timing limits), ``am_frontal_*`` (frontal AM gain), ``measured_tilt*``,
``no_heading``, ``heading_gain_*`` and ``heading_max_*`` (heading hold).
``--walks`` restricts the walks part to some of the walks. The results and what they decided
are in ``docs/balance-acceptance.md``. The comparison of the compliance report::

    python benchmarks/balance_acceptance.py out.json --parts walks ball --configs \
        open_loop_comp open_loop_nocomp am_only_comp am_only_nocomp closed_loop_comp \
        closed_loop_nocomp ff_commanded_tilt ff_commanded_tilt_nocomp
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from functools import partial
from pathlib import Path

import numpy as np

PERIOD = 0.01  # [s] NAO V5 cycle


def _config(name: str, preset: str = "thesis"):
    from naogait.engine import WalkConfig
    from naogait.sim import walk_config_for

    base = walk_config_for(preset, WalkConfig())
    if name not in CONFIGS:
        raise SystemExit(f"unknown configuration {name!r}; known: {sorted(CONFIGS)}")
    return CONFIGS[name](base, WalkConfig)


def _variant(base, cls, *, mode: str = "closed_loop", compliance: bool = True,
             quasi_static: bool = True, kp: float | None = None, tilt: str | None = None,
             am_gain: float | None = None, tracking: dict | None = None,
             com: dict | None = None):
    """A compliance configuration: feed-forward switch and model, feedbacks, loop mode."""
    model = replace(base.compliance_model, quasi_static=quasi_static)
    if kp is not None:
        model = replace(model, kp=kp)
    cfg = replace(base, compliance=compliance, compliance_model=model,
                  joint_tracking=tracking is not None, com_feedback=com is not None)
    if tracking is not None:
        cfg = replace(cfg, joint_tracking_control=replace(cfg.joint_tracking_control,
                                                          **tracking))
    if com is not None:
        cfg = replace(cfg, com_feedback_control=replace(cfg.com_feedback_control, **com))
    if tilt is not None:
        cfg = replace(cfg, tilt_kinematics=tilt)
    if am_gain is not None:
        am = replace(cfg.angular_momentum_control, gain_sagittal=am_gain, gain_frontal=am_gain)
        cfg = replace(cfg, angular_momentum_control=am)
    if mode == "open_loop":
        return cls.from_flags(open_loop=True, base=cfg)
    if mode == "am_only":
        return cls.from_flags(no_timing=True, base=cfg)
    return cfg


def _nested(base, cls, *, field: str, **values):
    """``base`` with ``values`` replaced in its sub-configuration ``field``."""
    return replace(base, **{field: replace(getattr(base, field), **values)})


def _flat_contact(base, cls, *, force: float):
    return replace(base, attitude=replace(base.attitude, flat_contact_edge_force=force))


def _gyro_damping(base, cls, *, pitch: float, roll: float):
    gains = replace(base.gyro_damping_control, ankle_pitch=pitch, ankle_roll=roll,
                    active="always")
    return replace(base, gyro_damping=True, gyro_damping_control=gains)


#: Engine configurations by name: (base WalkConfig, WalkConfig class) -> WalkConfig.
CONFIGS = {
    "closed_loop": lambda base, cls: base,
    "open_loop": lambda base, cls: cls.from_flags(open_loop=True, base=base),
    "am_only": lambda base, cls: cls.from_flags(no_timing=True, base=base),
    "timing_only": lambda base, cls: cls.from_flags(no_am=True, base=base),
    # tuning variants (the engine's choices only; the simulator stays as it is)
    "am_gain_1": lambda base, cls: _am_gain(base, 1.0),
    "am_gain_6": lambda base, cls: _am_gain(base, 6.0),
    "commanded_tilt": lambda base, cls: replace(base, tilt_kinematics="commanded"),
    "com_height_0.27": lambda base, cls: _com_height(base, 0.27),
    "open_loop_com_0.27": lambda base, cls: cls.from_flags(open_loop=True,
                                                           base=_com_height(base, 0.27)),
    "legs_stiffness_1": lambda base, cls: replace(base, stiffness=replace(base.stiffness,
                                                                          legs=1.0)),
    "deadband_2deg": lambda base, cls: _deadband(base, math.radians(2.0)),
    "com_0.27_deadband_2deg": lambda base, cls: _deadband(_com_height(base, 0.27),
                                                          math.radians(2.0)),
    "com_0.27_am_gain_1": lambda base, cls: _am_gain(_com_height(base, 0.27), 1.0),
    "com_0.27_timing_only": lambda base, cls: cls.from_flags(no_am=True,
                                                             base=_com_height(base, 0.27)),
    # servo compliance (naogait.walk.compliance): the feed-forward on (_comp) and off (_nocomp)
    # explicitly, whatever the default; its static instead of quasi-static load; the engine's
    # servo model off the robot's by -30 % / +30 %; the two encoder feedbacks; and the
    # thesis' tilt assumption (tilt_kinematics="commanded") with and without the feed-forward
    **{f"{mode}_{tag}": partial(_variant, mode=mode, compliance=on)
       for mode in ("open_loop", "am_only", "closed_loop")
       for tag, on in (("comp", True), ("nocomp", False))},
    "closed_loop_static": partial(_variant, quasi_static=False),
    "open_loop_static": partial(_variant, mode="open_loop", quasi_static=False),
    **{f"{mode}_kp_{f}": partial(_variant, mode=mode, kp=f * 21.1)
       for mode in ("open_loop", "closed_loop") for f in (0.7, 1.3)},
    **{f"ff_commanded_tilt_kp_{f}": partial(_variant, tilt="commanded", kp=f * 21.1)
       for f in (0.55, 0.65, 0.7, 0.75, 0.8, 0.85, 0.95, 1.0, 1.3)},
    "ff_commanded_tilt": partial(_variant, tilt="commanded"),
    "measured_tilt": partial(_variant, tilt="measured"),
    **{f"measured_tilt_kp_{f}": partial(_variant, tilt="measured", kp=f * 21.1)
       for f in (0.85, 1.0)},
    "ff_commanded_tilt_nocomp": partial(_variant, tilt="commanded", compliance=False),
    **{f"ff_commanded_tilt_am{g}": partial(_variant, tilt="commanded", am_gain=g)
       for g in (1.0, 1.5, 4.0, 6.0)},
    "closed_loop_tracking_i1": partial(_variant, tracking={"gain": 1.0}),
    "closed_loop_tracking_i2": partial(_variant, tracking={"gain": 2.0}),
    "closed_loop_tracking_d04": partial(_variant, tracking={"gain": 0.0, "derivative": 0.04}),
    "closed_loop_tracking_d06": partial(_variant, tracking={"gain": 0.0, "derivative": 0.06}),
    "closed_loop_tracking_p03": partial(_variant, tracking={"gain": 0.0, "proportional": 0.3}),
    **{f"closed_loop_com_{g}": partial(_variant, com={"gain": g}) for g in (0.5, 2.0, 5.0)},
    "nocomp_tracking_i4": partial(_variant, compliance=False, tracking={"gain": 4.0}),
    # gyro damping of the lean (naogait.balance.gyro_damping): on and off explicitly, and its
    # gains (pitch, roll) scanned around the default
    "closed_loop_gd": lambda base, cls: replace(base, gyro_damping=True),
    **{f"closed_loop_gd_{when}": partial(_nested, field="gyro_damping_control", active=when)
       for when in ("standing", "always")},
    "closed_loop_nogd": lambda base, cls: replace(base, gyro_damping=False),
    **{f"timing_max_delay_{d}": partial(_nested, field="step_timing_control",
                                         max_delay_per_step=d) for d in (0.05, 0.1, 0.15)},
    **{f"timing_min_progress_{f}": partial(_nested, field="step_timing_control",
                                           min_progress=f) for f in (0.0, 0.3, 0.55, 0.6, 0.7)},
    **{f"am_frontal_{g}": partial(_nested, field="angular_momentum_control", gain_frontal=g)
       for g in (1.0, 1.5, 2.0, 4.0)},
    **{f"flat_contact_{f}": partial(_flat_contact, force=f) for f in (0.5, 1.0, 1.5, 2.0, 3.0)},
    # heading hold (naogait.balance.heading): off, and its gain
    "no_heading": lambda base, cls: replace(base, heading=False),
    **{f"heading_gain_{g}": partial(_nested, field="heading_control", gain=g)
       for g in (0.5, 2.0)},
    **{f"heading_max_{m}": partial(_nested, field="heading_control", max_correction=m)
       for m in (0.05, 0.2)},
    **{f"closed_loop_gd_{p}_{r}": partial(_gyro_damping, pitch=p, roll=r)
       for p in (0.0, 0.01, 0.02, 0.03, 0.05) for r in (0.0, 0.01, 0.02, 0.03, 0.05)},
}


def _deadband(base, deadband: float):
    am = replace(base.angular_momentum_control, tilt_deadband=deadband)
    return replace(base, angular_momentum_control=am)


def _am_gain(base, gain: float):
    am = replace(base.angular_momentum_control, gain_sagittal=gain, gain_frontal=gain)
    return replace(base, angular_momentum_control=am)


def _com_height(base, height: float):
    return replace(base, posture=replace(base.posture, com_height=height))

#: The walks of the acceptance: name -> (vx [m/s], vy [m/s], vtheta [rad/s]).
WALKS = {
    "forward": (0.15, 0.0, 0.0),
    "sideways": (0.0, 0.05, 0.0),
    "turning": (0.0, 0.0, 0.5),
    "arc": (0.10, 0.0, 0.3),
    "on_the_spot": (0.0, 0.0, 0.0),
}

FORWARD_SPEEDS = (0.05, 0.10, 0.15, 0.20)  # [m/s]
SIDEWAYS_SPEEDS = (0.02, 0.04, 0.06, 0.08, 0.10)  # [m/s]
BALL_RELEASE = 6.0  # [s] after the start: calibrated and walking on the spot by then
BALL_DURATION = 12.0  # [s]
MIN_FRACTION = 0.8  # accepted fraction of the commanded displacement


def _probe(engine):
    """Per-cycle estimator error against the true support-sole tilt (closed loop, walking)."""
    from naogait.sim.sensors import roll_pitch

    errors: list[tuple[float, float, float]] = []
    counts = {"delays": 0}

    def on_cycle(sim, frame, cmd) -> None:
        t = engine.telemetry
        if t is None or not t.closed_loop or t.state != "walking":
            return
        counts["delays"] += int(t.exchange_delayed)
        _, rot = sim.truth.sole_pose(sim.mj_data, t.support)
        roll, pitch = roll_pitch(rot)
        errors.append((sim.time, roll - float(t.sole_tilt[0]), pitch - float(t.sole_tilt[1])))

    return on_cycle, errors, counts


def run_one(job: dict) -> dict:
    """One simulation; returns a JSON-ready record."""
    from naogait.engine import WalkEngine
    from naogait.model import NaoModel
    from naogait.sim import PendulumBall, Simulation

    model = NaoModel.default()
    config = _config(job["config"], job["preset"])
    engine = WalkEngine(model, config)
    sim = Simulation(model, preset=job["preset"], seed=job["seed"], period=engine.period)
    disturbances = [PendulumBall(time=BALL_RELEASE)] if job["kind"] == "ball" else []
    on_cycle, errors, counts = _probe(engine)
    t0 = time.perf_counter()
    result = sim.run(engine, job["duration"], command=tuple(job["command"]),
                     disturbances=disturbances, on_cycle=on_cycle)  # fmt: skip
    wall = time.perf_counter() - t0
    log = result.log
    vx, vy, vtheta = job["command"]
    duration = job["duration"]
    yaw = np.unwrap(log["torso_rpy"][:, 2])
    heading0 = float(yaw[0])
    disp = result.displacement
    lateral = float(disp @ [-math.sin(heading0), math.cos(heading0)])
    step = max(1, round(0.25 / PERIOD))
    path = float(np.sum(np.hypot(*np.diff(log["torso_pos"][::step, :2], axis=0).T)))
    turned = float(yaw[-1] - yaw[0])
    if vtheta != 0.0 and vx == 0.0 and vy == 0.0:
        achieved, commanded = turned, vtheta * duration
    elif vtheta != 0.0:
        achieved, commanded = path, math.hypot(vx, vy) * duration
    elif vx != 0.0:
        achieved, commanded = result.forward_distance, vx * duration
    elif vy != 0.0:
        achieved, commanded = lateral, vy * duration
    else:
        achieved, commanded = result.distance, 0.0
    fraction = achieved / commanded if commanded else None
    err = np.array([e[1:] for e in errors
                    if result.fall_time is None or e[0] < result.fall_time - 0.5])  # fmt: skip
    rms = np.sqrt(np.mean(err**2, axis=0)) if len(err) else np.full(2, np.nan)
    events = [(round(e.time, 3), e.kind) for e in engine.events]
    return {
        **job, "fell": bool(result.fell),
        "fall_time": None if result.fall_time is None else round(float(result.fall_time), 3),
        "achieved": achieved, "commanded": commanded, "fraction": fraction,
        "turned": turned, "path": path, "lateral": lateral,
        "forward": float(result.forward_distance), "drift": float(result.distance),
        "estimator_rms_roll_deg": None if not np.isfinite(rms[0]) else math.degrees(rms[0]),
        "estimator_rms_pitch_deg": None if not np.isfinite(rms[1]) else math.degrees(rms[1]),
        "estimator_cycles": len(err), "engine_events": events,
        "timing_delays": counts["delays"],
        "wall_time": wall,
        "accepted": bool(not result.fell and (fraction is None or fraction >= MIN_FRACTION)),
    }  # fmt: skip


def _jobs(args: argparse.Namespace) -> list[dict]:
    jobs = []
    for config in args.configs:
        base = {"config": config, "preset": args.preset}
        if "walks" in args.parts:
            for name, command in WALKS.items():
                if args.walks and name not in args.walks:
                    continue
                for seed in args.seeds:
                    jobs.append({**base, "kind": "walk", "name": name, "command": command,
                                 "seed": seed, "duration": args.duration})  # fmt: skip
        if "speeds" in args.parts:
            for axis, speeds in (("forward", FORWARD_SPEEDS), ("sideways", SIDEWAYS_SPEEDS)):
                for v in speeds:
                    command = (v, 0.0, 0.0) if axis == "forward" else (0.0, v, 0.0)
                    for seed in args.speed_seeds:
                        jobs.append({**base, "kind": "speed", "name": f"{axis}_{v:.2f}",
                                     "axis": axis, "speed": v, "command": command,
                                     "seed": seed, "duration": args.speed_duration})
        if "ball" in args.parts:
            for seed in args.ball_seeds:
                jobs.append({**base, "kind": "ball", "name": "pendulum_ball",
                             "command": (0.0, 0.0, 0.0), "seed": seed,
                             "duration": BALL_DURATION})  # fmt: skip
    return jobs


def _summary(records: list[dict], args: argparse.Namespace) -> dict:
    out: dict = {"walks": {}, "max_speed": {}, "ball": {}, "estimator": {}}
    for config in args.configs:
        mine = [r for r in records if r["config"] == config]
        walks = {}
        for name in WALKS:
            runs = [r for r in mine if r["kind"] == "walk" and r["name"] == name]
            if runs:
                walks[name] = {"falls": sum(r["fell"] for r in runs), "runs": len(runs),
                               "accepted": all(r["accepted"] for r in runs),
                               "fractions": [r["fraction"] for r in runs],
                               "fall_times": [r["fall_time"] for r in runs]}  # fmt: skip
        out["walks"][config] = walks
        speeds = {}
        for axis, values in (("forward", FORWARD_SPEEDS), ("sideways", SIDEWAYS_SPEEDS)):
            best = None
            for v in values:
                runs = [r for r in mine if r["kind"] == "speed" and r["axis"] == axis
                        and r["speed"] == v]  # fmt: skip
                if runs and not any(r["fell"] for r in runs):
                    best = v
                elif runs:
                    break
            speeds[axis] = best
        out["max_speed"][config] = speeds
        balls = [r for r in mine if r["kind"] == "ball"]
        if balls:
            out["ball"][config] = {"stayed_up": sum(not r["fell"] for r in balls),
                                   "runs": len(balls)}  # fmt: skip
        est = [r for r in mine if r["estimator_cycles"]]
        if est:
            cycles = np.array([r["estimator_cycles"] for r in est], dtype=float)
            roll = np.array([r["estimator_rms_roll_deg"] for r in est], dtype=float)
            pitch = np.array([r["estimator_rms_pitch_deg"] for r in est], dtype=float)
            out["estimator"][config] = {
                "rms_roll_deg": float(np.sqrt(np.sum(cycles * roll**2) / np.sum(cycles))),
                "rms_pitch_deg": float(np.sqrt(np.sum(cycles * pitch**2) / np.sum(cycles))),
                "cycles": int(cycles.sum())}  # fmt: skip
    return out


def _print(records: list[dict], summary: dict) -> None:
    print(f"{'config':12} {'walk':14} {'seed':>4} {'fell':>5} {'t_fall':>7} {'achieved':>9} "
          f"{'command':>8} {'frac':>6} {'est roll/pitch rms [deg]':>25}")
    for r in records:
        if r["kind"] != "walk":
            continue
        frac = "" if r["fraction"] is None else f"{r['fraction']:.2f}"
        tf = "" if r["fall_time"] is None else f"{r['fall_time']:.2f}"
        er = r["estimator_rms_roll_deg"]
        ep = r["estimator_rms_pitch_deg"]
        est = "" if er is None else f"{er:.2f} / {ep:.2f}"
        print(f"{r['config']:12} {r['name']:14} {r['seed']:>4} {r['fell']!s:>5} {tf:>7} "
              f"{r['achieved']:9.3f} {r['commanded']:8.3f} {frac:>6} {est:>25}")
    for config, walks in summary["walks"].items():
        for name, s in walks.items():
            print(f"  {config:12} {name:14} falls {s['falls']}/{s['runs']}  "
                  f"accepted {s['accepted']}")
    for config, s in summary["max_speed"].items():
        print(f"  {config:12} fastest without a fall: forward {s['forward']} m/s, "
              f"sideways {s['sideways']} m/s")
    for config, s in summary["ball"].items():
        print(f"  {config:12} pendulum ball 1.89 J: {s['stayed_up']}/{s['runs']} stayed up")
    for config, s in summary["estimator"].items():
        print(f"  {config:12} estimator RMS error: roll {s['rms_roll_deg']:.2f} deg, pitch "
              f"{s['rms_pitch_deg']:.2f} deg over {s['cycles']} cycles")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path, help="JSON file to write")
    parser.add_argument("--configs", nargs="+", default=["closed_loop", "open_loop"])
    parser.add_argument("--parts", nargs="+", default=["walks", "speeds", "ball"],
                        choices=["walks", "speeds", "ball"])  # fmt: skip
    parser.add_argument("--preset", default="thesis")
    parser.add_argument("--walks", nargs="+", choices=sorted(WALKS), default=None,
                        help="only these walks of the walks part (default: all)")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    parser.add_argument("--speed-seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--ball-seeds", type=int, nargs="+", default=list(range(10)))
    parser.add_argument("--duration", type=float, default=30.0, help="walk duration [s]")
    parser.add_argument("--speed-duration", type=float, default=20.0,
                        help="duration of each speed trial [s]")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--quick", action="store_true", help="2 seeds, 10 s, for a check")
    args = parser.parse_args(argv)
    if args.quick:
        args.seeds, args.speed_seeds, args.ball_seeds = [0, 1], [0], [0, 1]
        args.duration = args.speed_duration = 10.0
    for name in args.configs:
        _config(name)
    jobs = _jobs(args)
    t0 = time.perf_counter()
    with ProcessPoolExecutor(args.workers) as pool:
        records = list(pool.map(run_one, jobs))
    summary = _summary(records, args)
    _print(records, summary)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"args": {k: (str(v) if isinstance(v, Path) else v)
                                             for k, v in vars(args).items()},
                                    "summary": summary, "runs": records}, indent=1))
    print(f"{len(jobs)} runs in {time.perf_counter() - t0:.0f} s; wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
