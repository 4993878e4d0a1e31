"""The pattern generator's float fast paths against their GroundPose / numpy references.

:func:`naogait.walk.landing.landing` (the planner's step geometry),
:meth:`PhaseScheduler.progress` and :meth:`PhaseScheduler.next_start` (the scheduler's
per-cycle queries) and :meth:`CoMMpc.advance` give what the formulas they replace give,
bit for bit.
"""

from __future__ import annotations

import math
import struct

import numpy as np

from naogait.walk import FootstepPlanner, PhaseScheduler, WalkCommand
from naogait.walk.com_mpc import CoMMpc
from naogait.walk.ground import GroundPose
from naogait.walk.landing import landing
from naogait.walk.reach import (
    _nearest_in_disk_halfplane,
    collision_apex,
    is_feasible,
    nearest_feasible,
    swing_hip,
)
from naogait.walk.swing import BezierPath, SwingTrajectory, pose_matrix


def _bits(values) -> list[bytes]:
    """Each float's bytes (tells 0.0 from -0.0)."""
    return [struct.pack("<d", float(v)) for v in values]


def _landing_reference(odometry, support, move_x, move_y, move_yaw, sign, limits):
    """The planner's geometry by GroundPose compositions (as plan_step had it)."""
    w = limits.hip_half_width
    target = odometry @ GroundPose(move_x, move_y, move_yaw) @ GroundPose(0.0, sign * w, 0.0)
    rel = support.relative(target)
    x, y, clipped = nearest_feasible(limits, sign, rel.x, rel.y, rel.yaw)
    if clipped:
        target = support @ GroundPose(x, y, rel.yaw)
    return target, target @ GroundPose(0.0, -sign * w, 0.0), clipped


def test_landing_matches_the_ground_pose_compositions(limits) -> None:
    rng = np.random.default_rng(3)
    clipped_seen = 0
    for i in range(3000):
        sign = 1.0 if i % 2 else -1.0
        odometry = GroundPose(*rng.normal(0.0, 1.0, 2).tolist(), float(rng.uniform(-4.0, 4.0)))
        # the support foot near its place beside O, or anywhere
        dx, dy = rng.normal(0.0, 0.02, 2).tolist()
        near = odometry @ GroundPose(dx, dy - sign * 0.05, float(rng.normal(0.0, 0.2)))
        support = near if i % 3 else GroundPose(*rng.normal(0.0, 1.0, 3).tolist())
        move = (float(rng.normal(0.0, 0.05)), float(rng.normal(0.0, 0.05)),
                float(rng.normal(0.0, 0.3)))
        if i % 7 == 0:
            move = (0.0, 0.0, -0.0 if i % 2 else 0.0)
        got = landing(odometry, support, *move, sign, limits)
        want = _landing_reference(odometry, support, *move, sign, limits)
        assert type(got[0]) is GroundPose and type(got[1]) is GroundPose
        assert _bits(got[0]) == _bits(want[0]) and _bits(got[1]) == _bits(want[1])
        assert got[2] == want[2]
        clipped_seen += got[2]
    assert 100 < clipped_seen < 2900  # both branches exercised


def _nearest_reference(limits, sign, x, y, yaw):
    """nearest_feasible as written with is_feasible first."""
    if is_feasible(limits, sign, x, y, yaw, tolerance=0.0):
        return x, y, False
    hx, hy = swing_hip(limits, sign, yaw)
    ax, ay, n1x, n1y, n2x, n2y = collision_apex(limits, sign, yaw)
    best = None
    for nx, ny in ((n1x, n1y), (n2x, n2y)):
        q = _nearest_in_disk_halfplane(x, y, hx, hy, limits.reach_radius, ax, ay, nx, ny)
        if q is not None and (best is None or math.hypot(q[0] - x, q[1] - y)
                              < math.hypot(best[0] - x, best[1] - y)):  # fmt: skip
            best = q
    if best is None:
        return hx, hy, True
    return best[0], best[1], True


def test_nearest_feasible_matches_its_reference(limits) -> None:
    rng = np.random.default_rng(9)
    for i in range(5000):
        sign = 1.0 if i % 2 else -1.0
        x, y = rng.normal(0.0, 0.08), sign * 0.1 + rng.normal(0.0, 0.08)
        yaw = float(rng.normal(0.0, 0.4)) if i % 5 else 0.0
        got = nearest_feasible(limits, sign, x, y, yaw)
        want = _nearest_reference(limits, sign, x, y, yaw)
        assert _bits(got[:2]) == _bits(want[:2]) and got[2] == want[2]
    assert nearest_feasible(limits, 1.0, math.nan, 0.1, 0.0)[2] == \
        _nearest_reference(limits, 1.0, math.nan, 0.1, 0.0)[2]


def test_progress_and_next_start_match_their_formulas(limits, footstep_config) -> None:
    planner = FootstepPlanner(limits, footstep_config, 0.01)
    sched = PhaseScheduler(planner, 50)
    planner.set_turn_correction(0.05)
    commands = [WalkCommand(0.1, 0.02, 0.4), WalkCommand(-0.05, -0.03, -0.5), None]
    rng = np.random.default_rng(5)
    for tick in range(400):
        planner.set_command(commands[(tick // 120) % 3])
        sched.advance(tick)
        if tick % 37 == 0:
            sched.delay_exchange()
        if sched.current is not None and tick % 53 == 0:
            t = sched.current.target
            sched.adjust_current(GroundPose(t.x + float(rng.normal(0.0, 0.01)),
                                            t.y + float(rng.normal(0.0, 0.01)), t.yaw))
        phase, odometry, turn = sched.progress(tick)
        assert phase == sched.phase(tick)
        assert _bits(odometry) == _bits(sched.odometry(tick))
        assert _bits([turn]) == _bits([sched.turn_added(tick)])
        end = sched.current_end if sched.current is not None else sched.first_start
        assert sched.next_start() == end + sum(s.duration_ticks for s in sched.pending)


def test_mpc_advance_matches_the_matrix_form() -> None:
    mpc = CoMMpc(period=0.012, horizon=60)
    gain_ref, gain_state = mpc.gains
    t = mpc.period
    a_mat = np.array([[1.0, t, t * t / 2.0], [0.0, 1.0, t], [0.0, 0.0, 1.0]])
    b_vec = np.array([t**3 / 6.0, t * t / 2.0, t])
    rng = np.random.default_rng(11)
    for _ in range(200):
        x = rng.normal(0.0, 0.1, 3)
        ref = rng.normal(0.0, 0.1, 60)
        u = gain_ref.dot(ref) - gain_state.dot(x)
        want = a_mat @ x + b_vec * u
        got = mpc.advance(*x.tolist(), ref)
        assert np.allclose(got, want, rtol=0.0, atol=1e-12)
        assert math.isclose(mpc.jerk, u, rel_tol=1e-12, abs_tol=1e-12)
        # the float form as it was written before: the same bits
        c, v, a = x.tolist()
        uf = float(gain_ref.dot(ref)) - (gain_state[0] * c + gain_state[1] * v
                                         + gain_state[2] * a)
        b0, b1, b2 = b_vec.tolist()
        old = (c + t * v + 0.5 * t * t * a + b0 * uf, v + t * a + b1 * uf, a + b2 * uf)
        assert _bits(got) == _bits(old)


def _pose_matrix_reference(x, y, z, roll, pitch, yaw):
    """[[Rz(yaw) Ry(pitch) Rx(roll), p], [0, 1]] with all six trigonometric calls."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr, x,
            sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr, y,
            -sp, cp * sr, cp * cr, z, 0.0, 0.0, 0.0, 1.0]


def test_pose_matrix_skips_the_trigonometry_of_zero_angles_bit_for_bit() -> None:
    rng = np.random.default_rng(13)
    for i in range(400):
        x, y, z, yaw = rng.normal(0.0, 0.1, 4).tolist()
        yaw = yaw if i % 4 else (-0.0 if i % 8 else 0.0)
        roll = (0.0, -0.0, float(rng.normal(0.0, 0.1)))[i % 3]
        pitch = (-0.0, 0.0, float(rng.normal(0.0, 0.1)))[(i // 3) % 3]
        got = pose_matrix(x, y, z, roll, pitch, yaw).ravel().tolist()
        assert _bits(got) == _bits(_pose_matrix_reference(x, y, z, roll, pitch, yaw))


def test_position_values_search_from_the_last_piece_matches_a_fresh_search() -> None:
    swing = SwingTrajectory([0.0, 0.1, 0.0, 0.0, 0.0, 0.0], [0.06, 0.12, 0.0, 0.0, 0.0, 0.2],
                            0.25)
    path = swing.path
    rng = np.random.default_rng(17)
    times = [-0.01, 0.0, 0.1125, 0.225, 0.25, 0.3, *rng.uniform(-0.02, 0.27, 300).tolist()]
    for t in times:
        fresh = BezierPath.from_lists(path._times_list, path._knots, path._rates)
        assert _bits(path.position_values(t)) == _bits(fresh.position_values(t))
        j, s = fresh._piece(t)
        want = (list(fresh._knots[j + 1]) if s >= 1.0 else
                [c0 + s * (c1 + s * (c2 + s * c3)) for c0, c1, c2, c3 in fresh._coefficients(j)])
        assert _bits(path.position_values(t)) == _bits(want)


def test_local_point_is_local_vector_of_the_difference_bit_for_bit() -> None:
    rng = np.random.default_rng(19)
    for i in range(500):
        frame = GroundPose(*rng.normal(0.0, 1.0, 2).tolist(),
                           float(rng.uniform(-4.0, 4.0)) if i % 5 else 0.0)
        x, y = rng.normal(0.0, 1.0, 2).tolist()
        if i % 7 == 0:
            x, y = frame.x, frame.y
        got = frame.local_point(x, y)
        assert _bits(got) == _bits(frame.local_vector(x - frame.x, y - frame.y))


def test_commit_skips_only_the_cycles_before_a_step_is_due(limits, footstep_config) -> None:
    planner = FootstepPlanner(limits, footstep_config, 0.01)
    sched = PhaseScheduler(planner, 50)
    reference = PhaseScheduler(FootstepPlanner(limits, footstep_config, 0.01), 50)
    for tick in range(500):
        command = WalkCommand(0.08, 0.0, 0.1) if tick < 300 else None
        for s in (sched, reference):
            s.planner.set_command(command)
            if tick % 41 == 0:
                s.delay_exchange()
            s.planner.hold(150 <= tick < 170)
        sched.advance(tick)
        reference._due_key = -1  # no kept due tick: the loop's test every cycle
        reference.advance(tick)
        assert [s.__dict__ for s in sched.pending] == [s.__dict__ for s in reference.pending]
        assert (sched.current_end, sched.first_start) == (reference.current_end,
                                                          reference.first_start)
        assert sched.next_start() == reference.next_start()


def _python(monkeypatch):
    """The Python paths of the landing and the footstep region (no compiled kernels)."""
    import naogait.walk.landing as landing_module
    import naogait.walk.reach as reach_module

    monkeypatch.setattr(landing_module, "_kernels", None)
    monkeypatch.setattr(reach_module, "_kernels", None)


def _outcome(fn, *args):
    """What ``fn(*args)`` gives: its floats' bytes and flags, or the exception's type."""
    try:
        out = fn(*args)
    except (ValueError, ZeroDivisionError) as error:
        return type(error)
    flat = []
    for item in out:
        flat.extend(_bits(item) if isinstance(item, tuple) else
                    [item] if isinstance(item, bool) else _bits([item]))
    return flat


def test_compiled_landing_and_region_equal_the_python_code(limits, monkeypatch) -> None:
    """naogait._kernels.landing and .nearest_feasible against the Python functions, bit for
    bit: random steps clipped and not, region queries around both feet, special values."""
    import naogait.walk.landing as landing_module
    import naogait.walk.reach as reach_module

    if reach_module._kernels is None:
        import pytest

        pytest.skip("naogait._kernels is not built")
    rng = np.random.default_rng(21)
    specials = [0.0, -0.0, math.nan, math.inf, -math.inf, 1e300]
    cases = []
    for i in range(4000):
        sign = 1.0 if i % 2 else -1.0
        odometry = GroundPose(*rng.normal(0.0, 1.0, 2).tolist(), float(rng.uniform(-4.0, 4.0)))
        support = odometry @ GroundPose(*rng.normal(0.0, 0.03, 2).tolist(),
                                        float(rng.normal(0.0, 0.3)))
        move = [float(v) for v in rng.normal(0.0, [0.06, 0.06, 0.4])]
        region = [float(rng.normal(0.0, 0.1)), sign * 0.1 + float(rng.normal(0.0, 0.1)),
                  float(rng.normal(0.0, 0.6))]
        if i % 9 == 0:  # a special value somewhere
            move[rng.integers(3)] = float(rng.choice(specials))
            region[rng.integers(3)] = float(rng.choice(specials))
        cases.append((odometry, support, move, sign, region))
    compiled = [(_outcome(landing_module.landing, o, s, *m, sign, limits),
                 _outcome(reach_module.nearest_feasible, limits, sign, *r))
                for o, s, m, sign, r in cases]
    _python(monkeypatch)
    python = [(_outcome(landing_module.landing, o, s, *m, sign, limits),
               _outcome(reach_module.nearest_feasible, limits, sign, *r))
              for o, s, m, sign, r in cases]
    assert compiled == python
    clipped = sum(1 for (step, _) in python if isinstance(step, list) and step[-1] is True)
    errors = sum(1 for (step, region) in python if not isinstance(step, list)
                 or not isinstance(region, list))  # fmt: skip
    assert clipped > 200 and errors > 10  # both branches, and the math errors, exercised
