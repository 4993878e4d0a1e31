"""Three-stage leg inverse kinematics (thesis 3.6) checked against forward kinematics.

Every check goes through :func:`naogait.model.kinematics.forward_kinematics`, the generic
tree FK that is itself checked against the URDF (test_forward_kinematics.py), never through
the IK's own fast FK.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from naogait.errors import InvalidInput, InvalidTarget
from naogait.model import JOINT_INDEX, JOINT_NAMES, NaoModel
from naogait.model.ik import IKConfig, IKResult, IKStatus, LegIK, inverse_kinematics
from naogait.model.ik_geometry import LegGeometry, solve_legs
from naogait.model.joints import LEG_JOINTS
from naogait.model.kinematics import forward_kinematics
from naogait.model.postures import WALKING_UPPER_BODY
from naogait.model.transforms import matrix_from_rpy, pose_from_xyz_rpy, rotation_angle

SIDES = ("left", "right")
N_ROUND_TRIP = 1000          # per support foot
COM_TOL = 1e-3               # m
SWING_POS_TOL = 5e-4         # m
SWING_ROT_TOL = math.radians(0.5)
TORSO_TOL = math.radians(0.2)
LIMIT_SLACK = 1e-12          # rad, rounding at a clamped limit


def _other(side: str) -> str:
    return "right" if side == "left" else "left"


def _leg_q(q: np.ndarray, side: str) -> np.ndarray:
    return np.array([q[JOINT_INDEX[n]] for n in LEG_JOINTS[side]])


def _fk_targets(model: NaoModel, q: np.ndarray, support: str) -> tuple:
    """CoM, swing sole and torso (roll, pitch) of ``q`` in ``support``'s sole frame."""
    fk = forward_kinematics(model, q, support=support)
    roll, pitch, _ = fk.torso_rpy()
    return fk.com, fk.sole[_other(support)], (roll, pitch)


def _assert_within_limits(model: NaoModel, q_vector: np.ndarray) -> None:
    lower, upper = model.joint_limits()
    assert np.all(np.isfinite(q_vector))
    assert np.all(q_vector >= lower - LIMIT_SLACK), dict(zip(JOINT_NAMES, q_vector, strict=True))
    assert np.all(q_vector <= upper + LIMIT_SLACK)
    assert q_vector[JOINT_INDEX["RHipYawPitch"]] == q_vector[JOINT_INDEX["LHipYawPitch"]]


# ---------------------------------------------------------------------- stage 3 alone
def test_closed_form_inverts_fk_on_its_branch(model: NaoModel) -> None:
    """Stage 3 returns the configuration that produced its inputs (thesis 3.16-3.49).

    The closed form picks one branch of each acos/atan2: knee bent forward (>= 0), support
    hip above its ankle, swing ankle below its hip. Configurations on that branch, uniform
    in a wide box inside the joint limits, must come back to 1e-9 rad.
    """
    geo = LegGeometry.from_model(model)
    rng = np.random.default_rng(7)
    box = {"HipYawPitch": (-1.0, 0.6), "HipRoll": (-0.35, 0.35), "HipPitch": (-1.3, 0.45),
           "KneePitch": (0.0, 2.1), "AnklePitch": (-1.1, 0.9), "AnkleRoll": (-0.38, 0.38)}
    checked = 0
    while checked < 400:
        q = np.zeros(len(JOINT_NAMES))
        for side in SIDES:
            for name in LEG_JOINTS[side]:
                q[JOINT_INDEX[name]] = rng.uniform(*box[name[1:]])
        q[JOINT_INDEX["RHipYawPitch"]] = q[JOINT_INDEX["LHipYawPitch"]]
        support = SIDES[checked % 2]
        swing = _other(support)
        fk = forward_kinematics(model, q, support=support)
        hip = fk.torso[:3, :3] @ np.array(geo.hip_in_torso[support]) + fk.torso[:3, 3]
        sole = fk.sole[swing]
        ankle = sole[:3, 3] + sole[:3, 2] * geo.foot_height
        pelvis = fk.links[("L" if swing == "left" else "R") + "Pelvis"]
        ankle_in_pelvis = pelvis[:3, :3].T @ (ankle - pelvis[:3, 3])
        if hip[2] - geo.foot_height <= 0.02 or ankle_in_pelvis[2] >= 0:
            continue  # off the branch
        sol = solve_legs(geo, support, tuple(hip), tuple(fk.torso[:3, :3].ravel()),
                         tuple(ankle), tuple(sole[:3, 2]))
        assert sol.limited_joints == () and sol.unreachable == ()
        np.testing.assert_allclose(sol.q_support, _leg_q(q, support), atol=1e-9)
        np.testing.assert_allclose(sol.q_swing, _leg_q(q, swing), atol=1e-9)
        checked += 1


# ---------------------------------------------------------------------- round trip
def _walking_workspace_targets(model: NaoModel, support: str, n: int, seed: int) -> list:
    """FK targets of ``n`` joint configurations in the walking workspace.

    Each configuration is built from a sampled support-hip position, torso orientation
    (roll and pitch within +-10 deg, yaw within +-17 deg) and swing-sole pose (up to +-8 cm
    forward, +-5 cm sideways of its nominal place beside the support foot, 0-4 cm high,
    tilted up to +-5 deg), turned into joint angles by the closed form (checked above). It
    is kept only when no joint needs clamping and its FK lies in the workspace: CoM height
    0.20-0.30 m, swing-foot yaw within +-30 deg, swing offsets in the box above. The targets
    given to the IK are that FK's CoM, swing sole and torso roll/pitch: reachable by
    construction, so every one of them must be solved.
    """
    geo = LegGeometry.from_model(model)
    rng = np.random.default_rng(seed)
    s = 1.0 if support == "left" else -1.0
    nominal_y = -s * 2.0 * geo.hip_in_torso["left"][1]
    upper = np.array([model.joints[n].lower for n in JOINT_NAMES]), \
        np.array([model.joints[n].upper for n in JOINT_NAMES])
    out = []
    while len(out) < n:
        roll, pitch = rng.uniform(-math.radians(10), math.radians(10), 2)
        yaw = rng.uniform(-0.3, 0.3)
        torso = matrix_from_rpy(roll, pitch, yaw)
        hip = np.array([rng.uniform(-0.06, 0.06), rng.uniform(-0.06, 0.06) - s * 0.01,
                        rng.uniform(0.16, 0.27)])
        offset = np.array([rng.uniform(-0.08, 0.08), rng.uniform(-0.05, 0.05),
                           rng.uniform(0.0, 0.04)])
        tilt = matrix_from_rpy(*rng.uniform(-math.radians(5), math.radians(5), 2), 0.0)
        position = offset + np.array([0.0, nominal_y, 0.0])
        normal = tilt[:, 2]
        sol = solve_legs(geo, support, tuple(hip), tuple(torso.ravel()),
                         tuple(position + normal * geo.foot_height), tuple(normal))
        if sol.limited_joints or sol.unreachable:
            continue
        q = np.zeros(len(JOINT_NAMES))
        for side, values in ((support, sol.q_support), (_other(support), sol.q_swing)):
            for name, v in zip(LEG_JOINTS[side], values, strict=True):
                q[JOINT_INDEX[name]] = v
        for name, v in WALKING_UPPER_BODY.items():
            q[JOINT_INDEX[name]] = v
        if np.any(q < upper[0]) or np.any(q > upper[1]):
            continue
        com, sole, rp = _fk_targets(model, q, support)
        sole_yaw = math.atan2(sole[1, 0], sole[0, 0])
        off = sole[:3, 3] - (0.0, nominal_y, 0.0)
        if not (0.20 <= com[2] <= 0.30 and abs(sole_yaw) <= math.radians(30)
                and abs(off[0]) <= 0.08 and abs(off[1]) <= 0.05 and -1e-9 <= off[2] <= 0.04):
            continue
        out.append((q, com, sole, rp))
    return out


def _errors(model: NaoModel, result: IKResult, support: str, com: np.ndarray,
            sole: np.ndarray, rp: tuple[float, float]) -> tuple[float, float, float, float]:
    fk = forward_kinematics(model, result.q, support=support)
    roll, pitch, _ = fk.torso_rpy()
    got = fk.sole[_other(support)]
    return (float(np.linalg.norm(fk.com - com)), float(np.linalg.norm(got[:3, 3] - sole[:3, 3])),
            rotation_angle(got[:3, :3].T @ sole[:3, :3]),
            max(abs(roll - rp[0]), abs(pitch - rp[1])))


@pytest.mark.parametrize("support", SIDES)
def test_round_trip_walking_workspace(model: NaoModel, support: str) -> None:
    seed = SIDES.index(support) + 1
    samples = _walking_workspace_targets(model, support, N_ROUND_TRIP, seed=seed)
    errors = np.empty((len(samples), 4))
    iterations = np.empty(len(samples))
    for i, (_, com, sole, rp) in enumerate(samples):
        result = inverse_kinematics(model, support, com, sole, rp)
        assert result.status is IKStatus.OK, result.detail
        _assert_within_limits(model, result.q_vector)
        errors[i] = _errors(model, result, support, com, sole, rp)
        iterations[i] = result.iterations
        # The IK's own residuals agree with the independent FK.
        assert result.com_error == pytest.approx(errors[i, 0], abs=1e-12)
    pct = (50, 90, 99, 100)
    table = np.percentile(errors, pct, axis=0)
    print(f"\nIK round trip, support {support}, {len(samples)} targets "
          f"(iterations: median {np.median(iterations):.0f}, max {iterations.max():.0f})")
    print("  pct   CoM [mm]  swing pos [mm]  swing rot [deg]  torso r/p [deg]")
    for p, row in zip(pct, table, strict=True):
        print(f"  p{p:<3d} {row[0] * 1e3:9.2e} {row[1] * 1e3:14.2e} {math.degrees(row[2]):15.2e} "
              f"{math.degrees(row[3]):16.2e}")
    assert errors[:, 0].max() < COM_TOL
    assert errors[:, 1].max() < SWING_POS_TOL
    assert errors[:, 2].max() < SWING_ROT_TOL
    assert errors[:, 3].max() < TORSO_TOL


def test_model_method_forwards_to_the_standalone_solver(model: NaoModel) -> None:
    sole = pose_from_xyz_rpy([0.03, -0.11, 0.02], [0.0, 0.0, 0.2])
    a = model.inverse_kinematics("left", [0.01, -0.05, 0.25], sole, (0.05, -0.02))
    b = inverse_kinematics(model, "left", [0.01, -0.05, 0.25], sole, (0.05, -0.02))
    np.testing.assert_array_equal(a.q_vector, b.q_vector)
    assert set(a.q) == set(JOINT_NAMES)
    np.testing.assert_array_equal([a.q[n] for n in JOINT_NAMES], a.q_vector)
    with pytest.raises(ValueError, match="read-only"):
        a.q_vector[0] = 1.0
    for name, value in WALKING_UPPER_BODY.items():
        assert a.q[name] == value
    np.testing.assert_allclose(a.com, forward_kinematics(model, a.q, "left").com, atol=1e-12)
    np.testing.assert_allclose(a.swing_sole, forward_kinematics(model, a.q, "left").sole["right"],
                               atol=1e-12)


def test_upper_body_posture_is_used(model: NaoModel) -> None:
    sole = pose_from_xyz_rpy([0.0, -0.1, 0.0], [0.0, 0.0, 0.0])
    arms_forward = {"LShoulderPitch": 0.0, "RShoulderPitch": 0.0}
    r = inverse_kinematics(model, "left", [0.0, -0.05, 0.25], sole, upper_body=arms_forward)
    assert r.ok
    assert r.q["LShoulderPitch"] == 0.0 and r.q["LElbowRoll"] == WALKING_UPPER_BODY["LElbowRoll"]
    fk = forward_kinematics(model, r.q, "left")
    np.testing.assert_allclose(fk.com, [0.0, -0.05, 0.25], atol=1e-6)


# ---------------------------------------------------------------------- out of reach
UNREACHABLE_CASES = {
    # name: (support, com, swing xyz, swing rpy, torso rp, expected status, expected joint)
    "com above the straight leg": ("left", (0.0, -0.05, 0.40), (0.0, -0.1, 0.0), (0, 0, 0),
                                   (0, 0), IKStatus.UNREACHABLE, None),
    "swing foot 30 cm ahead": ("right", (0.0, 0.05, 0.26), (0.30, 0.1, 0.0), (0, 0, 0),
                               (0, 0), IKStatus.UNREACHABLE, None),
    "swing yaw past HipYawPitch": ("left", (0.0, -0.05, 0.26), (0.0, -0.1, 0.0), (0, 0, 1.5),
                                   (0, 0), IKStatus.JOINT_LIMIT, "LHipYawPitch"),
    "swing sole tilted 70 deg": ("left", (0.0, -0.05, 0.26), (0.0, -0.1, 0.03), (0, 1.2, 0),
                                 (0, 0), IKStatus.JOINT_LIMIT, "RAnklePitch"),
    "com crouched to 10 cm": ("left", (0.0, -0.05, 0.10), (0.0, -0.1, 0.0), (0, 0, 0),
                              (0, 0), IKStatus.JOINT_LIMIT, "LKneePitch"),
    "torso pitched 70 deg": ("left", (0.0, -0.05, 0.26), (0.0, -0.1, 0.0), (0, 0, 0),
                             (0, 1.2), IKStatus.UNREACHABLE, None),
}


@pytest.mark.parametrize("case", list(UNREACHABLE_CASES))
def test_unreachable_targets_give_a_feasible_pose(model: NaoModel, case: str) -> None:
    support, com, xyz, rpy, rp, status, joint = UNREACHABLE_CASES[case]
    sole = pose_from_xyz_rpy(xyz, rpy)
    result = inverse_kinematics(model, support, com, sole, rp)
    assert result.status is status, result.detail
    _assert_within_limits(model, result.q_vector)
    if joint is not None:
        assert joint in result.limited_joints
        assert joint in result.detail
        i = JOINT_INDEX[joint]
        lower, upper = model.joint_limits()
        assert min(abs(result.q_vector[i] - lower[i]), abs(result.q_vector[i] - upper[i])) < 1e-12
    else:
        assert "beyond reach" in result.detail
    # The residuals reported are the true ones (independent FK) and are not all zero.
    errors = _errors(model, result, support, np.array(com), sole, rp)
    assert result.com_error == pytest.approx(errors[0], abs=1e-9)
    assert result.swing_position_error == pytest.approx(errors[1], abs=1e-9)
    assert result.swing_orientation_error == pytest.approx(errors[2], abs=1e-9)
    assert max(errors) > 1e-3
    assert "residual" in result.detail
    # The per-cycle solver never raises on the same finite target and stays in limits.
    ik = LegIK(model)
    for _ in range(5):
        step = ik.step(support, com, sole, rp)
        assert step.status in (IKStatus.UNREACHABLE, IKStatus.JOINT_LIMIT)
        _assert_within_limits(model, step.q_vector)


def test_straight_leg_points_at_an_unreachable_com(model: NaoModel) -> None:
    sole = pose_from_xyz_rpy([0.0, -0.1, 0.0], [0.0, 0.0, 0.0])
    result = inverse_kinematics(model, "left", [0.0, -0.05, 0.5], sole)
    assert result.q["LKneePitch"] == pytest.approx(0.0, abs=1e-9)
    fk = forward_kinematics(model, result.q, "left")
    # Straight legs put the CoM about 0.28 m high (0.248 m legs + 0.037 m hip to CoM).
    assert 0.27 < fk.com[2] < 0.29
    assert result.com_error == pytest.approx(float(np.linalg.norm(fk.com - (0.0, -0.05, 0.5))))
    np.testing.assert_allclose(fk.torso_rpy()[:2], [0.0, 0.0], atol=1e-9)


def test_huge_finite_targets_are_clipped_not_nan(model: NaoModel) -> None:
    sole = np.eye(4)
    sole[:3, 3] = (1e300, -1e300, 1e200)
    ik = LegIK(model)
    for com in ((1e6, -1e6, 1e300), (0.0, 0.0, -1e308)):
        result = ik.step("left", com, sole, (0.0, 0.0))
        assert result.status is IKStatus.UNREACHABLE
        _assert_within_limits(model, result.q_vector)
        assert result.com_error > 1e5 and not math.isnan(result.com_error)
    standalone = inverse_kinematics(model, "left", (1e6, 0.0, 1e300), sole)
    _assert_within_limits(model, standalone.q_vector)


# ---------------------------------------------------------------------- bad input
def test_standalone_refuses_malformed_targets(model: NaoModel) -> None:
    sole = pose_from_xyz_rpy([0.0, -0.1, 0.0], [0.0, 0.0, 0.0])
    com = [0.0, -0.05, 0.26]
    with pytest.raises(InvalidTarget, match=r"com must be finite \[m\]"):
        inverse_kinematics(model, "left", [0.0, math.nan, 0.26], sole)
    with pytest.raises(InvalidTarget, match=r"com must have shape \(3,\)"):
        inverse_kinematics(model, "left", [0.0, 0.26], sole)
    with pytest.raises(InvalidTarget, match="com must be numbers"):
        inverse_kinematics(model, "left", ["a", "b", "c"], sole)
    bad = sole.copy()
    bad[0, 3] = math.inf
    with pytest.raises(InvalidTarget, match="swing_sole must be finite"):
        inverse_kinematics(model, "left", com, bad)
    with pytest.raises(InvalidTarget, match=r"swing_sole must have shape \(4, 4\)"):
        inverse_kinematics(model, "left", com, sole[:3])
    skew = sole.copy()
    skew[0, 1] = 0.3
    with pytest.raises(InvalidTarget, match="swing_sole must be a rigid 4x4 pose"):
        inverse_kinematics(model, "left", com, skew)
    mirrored = sole.copy()
    mirrored[2, 2] = -1.0
    with pytest.raises(InvalidTarget, match="swing_sole must be a rigid 4x4 pose"):
        inverse_kinematics(model, "left", com, mirrored)
    with pytest.raises(InvalidTarget, match="torso_rp must be finite"):
        inverse_kinematics(model, "left", com, sole, (math.nan, 0.0))
    with pytest.raises(InvalidTarget, match=r"torso_rp must have shape \(2,\)"):
        inverse_kinematics(model, "left", com, sole, (0.0, 0.0, 0.0))
    with pytest.raises(InvalidInput, match="support must be 'left' or 'right'"):
        inverse_kinematics(model, "middle", com, sole)
    with pytest.raises(InvalidInput, match="max_iterations must be an int >= 1"):
        inverse_kinematics(model, "left", com, sole, max_iterations=0)
    with pytest.raises(InvalidInput, match="tolerance must be a finite number > 0"):
        inverse_kinematics(model, "left", com, sole, tolerance=-1.0)
    with pytest.raises(InvalidInput, match="'LKneePitch' is not an upper-body joint"):
        inverse_kinematics(model, "left", com, sole, upper_body={"LKneePitch": 0.3})
    with pytest.raises(InvalidInput, match=r"upper_body\['HeadYaw'\] must be finite"):
        LegIK(model, upper_body={"HeadYaw": math.inf})
    with pytest.raises(InvalidInput, match=r"upper_body\['HeadYaw'\] must be a number"):
        LegIK(model, upper_body={"HeadYaw": "left"})
    with pytest.raises(InvalidInput, match="upper_body must be a mapping"):
        LegIK(model, upper_body=[0.0] * 14)  # type: ignore[arg-type]
    with pytest.raises(InvalidInput, match="unknown joint name"):
        inverse_kinematics(model, "left", com, sole, initial_q={"Tail": 0.0})


@pytest.mark.parametrize(("field", "value", "message"), [
    ("yaw_gain", math.nan, "yaw_gain must be a finite number"),
    ("com_gain", -1.0, "com_gain must be None or > 0"),
    ("cycle_iterations", 0, "cycle_iterations must be an int >= 1"),
    ("max_iterations", 2.5, "max_iterations must be an int >= 1"),
    ("tolerance", math.inf, "tolerance must be a finite number"),
    ("seed_leg_angles", (0.0, 0.0), "seed_leg_angles must be 6 finite angles"),
])
def test_config_is_validated(field: str, value: object, message: str) -> None:
    with pytest.raises(InvalidInput, match=message):
        IKConfig(**{field: value})


def test_step_holds_previous_solution_on_malformed_targets(model: NaoModel) -> None:
    ik = LegIK(model)
    sole = pose_from_xyz_rpy([0.02, -0.1, 0.01], [0.0, 0.0, 0.1])
    good = ik.step("left", [0.0, -0.05, 0.26], sole, (0.0, 0.0))
    assert good.status is IKStatus.OK
    bad_sole = sole.copy()
    bad_sole[1, 1] = math.nan
    for args in (("left", [0.0, math.nan, 0.26], sole, (0.0, 0.0)),
                 ("left", [0.0, -0.05, 0.26], bad_sole, (0.0, 0.0)),
                 ("left", [0.0, -0.05, 0.26], sole, (math.inf, 0.0)),
                 ("left", [0.0, 0.26], sole, (0.0, 0.0)),
                 ("left", [0.0, -0.05, 0.26], sole[:3], (0.0, 0.0)),
                 ("left", "CoM", sole, (0.0, 0.0)),
                 ("both", [0.0, -0.05, 0.26], sole, (0.0, 0.0))):
        held = ik.step(*args)
        assert held.status is IKStatus.HELD_PREVIOUS
        assert "previous solution held" in held.detail
        np.testing.assert_array_equal(held.q_vector, good.q_vector)
        assert math.isinf(held.com_error)
        assert np.all(np.isfinite(held.com))
    # Before any solution the seed pose is held; it is a valid pose within limits.
    fresh = LegIK(model).step("left", [math.nan] * 3, sole, (0.0, 0.0))
    assert fresh.status is IKStatus.HELD_PREVIOUS
    _assert_within_limits(model, fresh.q_vector)


# ---------------------------------------------------------------------- per cycle
def test_steps_on_a_fixed_target_converge_to_the_standalone_solution(model: NaoModel) -> None:
    targets = [(support, *sample[1:]) for support in SIDES
               for sample in _walking_workspace_targets(model, support, 3, seed=40)]
    for support, com, sole, rp in targets:
        reference = inverse_kinematics(model, support, com, sole, rp, tolerance=1e-10)
        assert reference.ok
        ik = LegIK(model)
        com_errors = []
        for _ in range(30):
            result = ik.step(support, com, sole, rp)
            com_errors.append(result.com_error)
        np.testing.assert_allclose(result.q_vector, reference.q_vector, atol=1e-7)
        # One iteration per cycle: the error falls geometrically, without limit cycling.
        assert com_errors[-1] < 1e-8 and com_errors[10] < 1e-2 * com_errors[0]


def _walk(model: NaoModel, step_length: float, cycles: int, period: float = 0.01) -> list:
    """Targets of a consistent straight walk with lateral CoM sway, in the support frames.

    World frame: footstep k at (k L, +-HipWidth/2), support alternates every 0.25 s; the
    swing sole moves from footstep k-1 to k+1 on a cosine profile and lifts 2 cm; the CoM
    moves forward at L / 0.25 s and sways 3 cm towards the support foot at 0.26 m height.
    """
    duration, lift, sway, height = 0.25, 0.02, 0.03, 0.26
    half_width = 0.05
    out = []
    for k in range(cycles):
        t = k * period
        n = int(t / duration + 1e-9)
        ph = t / duration - n
        support = "left" if n % 2 == 0 else "right"
        s = 1.0 if support == "left" else -1.0
        foot = np.array([n * step_length, s * half_width, 0.0])
        start = np.array([(n - 1) * step_length, -s * half_width])
        end = np.array([(n + 1) * step_length, -s * half_width])
        swing_xy = start + (end - start) * (0.5 - 0.5 * math.cos(math.pi * ph))
        com = np.array([(n - 0.5 + ph) * step_length, sway * math.sin(math.pi * (n + ph)),
                        height]) - foot
        sole = pose_from_xyz_rpy([swing_xy[0] - foot[0], swing_xy[1] - foot[1],
                                  lift * math.sin(math.pi * ph)], [0.0, 0.0, 0.0])
        out.append((support, com, sole, (0.0, 0.0)))
    return out


def test_per_cycle_tracking_of_a_walk(model: NaoModel) -> None:
    """One iteration per 10 ms cycle tracks a 0.16 m/s walk within the IK tolerances.

    The support foot changes every 25 cycles; the solver carries its solution over.
    """
    from naogait.model.ik import walking_stance

    ik = LegIK(model)
    ik.reset(walking_stance(model))
    worst = np.zeros(4)
    for k, (support, com, sole, rp) in enumerate(_walk(model, 0.04, 300)):
        result = ik.step(support, com, sole, rp)
        assert result.status is IKStatus.OK, result.detail
        if k < 5:
            continue
        worst = np.maximum(worst, _errors(model, result, support, com, sole, rp))
    print(f"\nper-cycle walk tracking (max after 5 cycles): CoM {worst[0] * 1e3:.3f} mm, "
          f"swing {worst[1] * 1e3:.2e} mm / {math.degrees(worst[2]):.2e} deg, torso "
          f"{math.degrees(worst[3]):.2e} deg")
    assert worst[0] < COM_TOL
    assert worst[1] < SWING_POS_TOL and worst[2] < SWING_ROT_TOL and worst[3] < TORSO_TOL


def test_support_change_continues_from_the_same_body_pose(model: NaoModel) -> None:
    ik = LegIK(model)
    sole = pose_from_xyz_rpy([0.04, -0.1, 0.0], [0.0, 0.0, 0.15])
    before = ik.solve("left", [0.02, -0.05, 0.25], sole, (0.02, 0.0))
    assert before.ok
    # The same body pose expressed in the right sole's frame: a consistent target.
    com, right_to_left, rp = _fk_targets(model, before.q_vector, "right")
    after = ik.step("right", com, right_to_left, rp)
    assert after.ok
    np.testing.assert_allclose(after.q_vector, before.q_vector, atol=1e-6)
    assert after.com_error < 1e-6


def test_extra_cycle_iterations_reduce_the_lag(model: NaoModel) -> None:
    from naogait.model.ik import walking_stance

    worst = {}
    for iterations in (1, 2):
        ik = LegIK(model, config=IKConfig(cycle_iterations=iterations))
        ik.reset(walking_stance(model))
        errors = [ik.step(*target).com_error for target in _walk(model, 0.05, 150)][5:]
        worst[iterations] = max(errors)
    assert worst[2] < 0.2 * worst[1]


def test_step_never_raises_or_returns_nan_on_arbitrary_input(model: NaoModel) -> None:
    """Fuzz the per-cycle path: any finite numbers (and junk) give a finite, in-limit pose."""
    from hypothesis import HealthCheck, given, settings
    from hypothesis import strategies as st

    ik = LegIK(model)
    finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
    small = st.floats(min_value=-0.5, max_value=0.5)
    lower, upper = model.joint_limits()

    @settings(max_examples=150, deadline=None, database=None,
              suppress_health_check=list(HealthCheck))
    @given(support=st.sampled_from(["left", "right"]),
           com=st.lists(st.one_of(finite, small), min_size=3, max_size=3),
           sole=st.lists(st.one_of(finite, small), min_size=16, max_size=16),
           rp=st.lists(st.one_of(finite, small), min_size=2, max_size=2))
    def check(support: str, com: list[float], sole: list[float], rp: list[float]) -> None:
        result = ik.step(support, com, np.array(sole).reshape(4, 4), rp)
        q = result.q_vector
        assert np.all(np.isfinite(q)) and np.all(q >= lower - LIMIT_SLACK)
        assert np.all(q <= upper + LIMIT_SLACK)
        assert not any(math.isnan(v) for v in (
            result.com_error, result.swing_position_error, result.swing_orientation_error,
            result.torso_roll_error, result.torso_pitch_error))

    check()
    for junk in (None, object(), {"x": 1.0}, "com", [[1.0, 2.0]], np.array(["a", "b", "c"])):
        assert ik.step("left", junk, np.eye(4)).status is IKStatus.HELD_PREVIOUS
    assert ik.step(np.array(["left"]), [0.0, 0.0, 0.2], np.eye(4)).status \
        is IKStatus.HELD_PREVIOUS
