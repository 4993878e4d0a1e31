"""Full-chain least-squares leg IK: the second attempt when the three stages fail.

The three-stage IK (:mod:`naogait.model.ik`, thesis 3.6) is the normal path. It parameterises
the pose by the support hip position and the torso yaw and lets the closed form of stage 3
(:mod:`naogait.model.ik_geometry`) fill in the eleven joint angles, on one branch of each
``acos``/``atan2`` (knee bent forward, support hip above its ankle, swing ankle below its
hip, one sign of the hip's Euler decomposition). Two things defeat it on targets that are
reachable within the joint limits:

- the reachable configuration lies on another branch, or the closed form's branch needs a
  joint beyond its limit, so stage 3 clips it and misses the target;
- the fixed-point iteration of stages 1 and 2 (thesis 3.14, 3.15) converges slowly or walks
  to a torso yaw where HipYawPitch sits at a limit.

This module solves the same targets directly in joint space. The unknowns are the eleven
leg angles ``x = (HipYawPitch, support HipRoll..AnkleRoll, swing HipRoll..AnkleRoll)``
within their limits ``lo <= x <= hi``; the residual, all in the support-sole frame, is

    r(x) = [ CoM(x) - CoM_ref                              (3)  [m]
             L (n_s(x) - n_ref)                            (3)  [m]
             p_w(x) - p_ref                                (3)  [m]
             L vec(R_w(x) - R_ref)                         (9)  [m] ]

with ``n_s`` the support sole's normal in the torso frame (the third row of the torso
rotation O_torso, which fixes the torso's roll and pitch and leaves its yaw free, as in
thesis 3.6), ``n_ref = (-sin pitch, cos pitch sin roll, cos pitch cos roll)``, ``p_w`` and
``R_w`` the swing sole's position and rotation, and ``L`` a length that weighs orientation
against position (:attr:`ChainConfig.orientation_length`). It is minimised by a projected
Levenberg-Marquardt iteration,

    (J_F^T J_F + lambda (diag(J_F^T J_F) + I)) dx_F = -J_F^T r,     x <- clip(x + dx, lo, hi)

where ``J = dr/dx`` is a forward-difference Jacobian of the fast forward kinematics
(:class:`~naogait.model.kinematics.FastLegKinematics`) and ``F`` the joints not held at a
bound by the gradient (a joint at its lower bound with ``(J^T r)_i > 0``, or at its upper
bound with ``(J^T r)_i < 0``, is fixed for the step). ``lambda`` shrinks after a step that
lowers ``|r|^2`` and grows after one that does not. At a solution inside the limits this is
Gauss-Newton, quadratic up to the Jacobian's difference error.

The iteration starts from several poses (:func:`solve_chain`): the three stages' last
iterate, the solve's initial pose, then the entries of a table of poses spread over the
joint limits (:class:`StartTable`) whose targets lie nearest the requested one, so that
some start lies in the basin of a solution on whatever branch of the legs it is; if all
fail, the best runs are restarted with a near-straight knee bent the other way
(:func:`flip_knee`), since the iteration cannot cross the straight leg. A target is solved
when every error is below the tolerance; otherwise the pose with the smallest
``|r|`` is returned, the nearest the chain found.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from naogait.errors import InvalidInput
from naogait.model.kinematics import FastLegKinematics

__all__ = ["ChainConfig", "ChainSolution", "StartTable", "chain_residual", "flip_knee",
           "solve_chain"]


@dataclass(frozen=True)
class ChainConfig:
    """Tunables of the full-chain least-squares fallback.

    Attributes:
        orientation_length: ``L`` [m] converting orientation errors (unit vectors and
            rotation matrices, [-]) to lengths: 0.1 m, about a foot's length, so a 0.01 rad
            sole tilt counts as much as the 1 mm its toe moves.
        max_iterations: Levenberg-Marquardt iterations per start [-]; the runs that solve
            take a median of 10, 99 % of them fewer than 25 (``benchmarks/ik_reachable.py``).
        finite_difference_step: Step of the forward-difference Jacobian [rad]; 1e-7 balances
            truncation (1e-7 relative) against rounding (1e-16 / 1e-7 = 1e-9).
        initial_damping: ``lambda`` of the first step [-].
        max_damping: A start is abandoned when ``lambda`` grows past this [-] (no descent
            left: a local minimum or a limit holds the pose).
        bound_margin: Starts are moved this far inside the joint limits [rad], so the first
            difference step stays within them.
        table_size: Poses in the start table [-] (:class:`StartTable`): the eleven angles
            on a Sobol sequence over the joint limits (a power of 2, where the sequence is
            balanced).
        table_starts: Nearest table entries tried as starts [-]. With 8192 entries and 6
            starts, 5 in 10,000 reachable targets found no solving start (all with a
            near-straight knee); 12 starts and the knee-mirrored restarts solve them.
        flip_starts: When no start solves the target, the ends (and starts) of this many
            runs with the smallest residual are tried again with a near-straight knee
            mirrored (:func:`flip_knee`) [-].
        flip_knee_max: A knee is near-straight when ``|KneePitch|`` is below this [rad];
            the NAO's knee range starts at -0.09 rad, so a solution may lie on either side
            of the straight leg.
    """

    orientation_length: float = 0.1
    max_iterations: int = 60
    finite_difference_step: float = 1e-7
    initial_damping: float = 1e-3
    max_damping: float = 1e8
    bound_margin: float = 1e-9
    table_size: int = 8192
    table_starts: int = 12
    flip_starts: int = 3
    flip_knee_max: float = 0.3

    def __post_init__(self) -> None:
        for name in ("orientation_length", "finite_difference_step", "initial_damping",
                     "max_damping"):  # fmt: skip
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0.0):
                raise InvalidInput(f"ChainConfig.{name} must be a finite number > 0, "
                                   f"got {value!r}")  # fmt: skip
        if not (isinstance(self.bound_margin, (int, float)) and 0.0 <= self.bound_margin < 1e-3):
            raise InvalidInput(f"ChainConfig.bound_margin must be in [0, 1e-3) [rad], "
                               f"got {self.bound_margin!r}")  # fmt: skip
        if not (isinstance(self.flip_knee_max, (int, float)) and self.flip_knee_max >= 0.0):
            raise InvalidInput(f"ChainConfig.flip_knee_max must be a number >= 0 [rad], "
                               f"got {self.flip_knee_max!r}")  # fmt: skip
        if isinstance(self.flip_starts, bool) or not isinstance(self.flip_starts, int) \
                or self.flip_starts < 0:
            raise InvalidInput(f"ChainConfig.flip_starts must be an int >= 0, "
                               f"got {self.flip_starts!r}")  # fmt: skip
        for name in ("table_size", "table_starts"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise InvalidInput(f"ChainConfig.{name} must be an int >= 1, got {value!r}")
        if self.table_size & (self.table_size - 1):
            raise InvalidInput(f"ChainConfig.table_size must be a power of 2, "
                               f"got {self.table_size!r}")  # fmt: skip
        value = self.max_iterations
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise InvalidInput(f"ChainConfig.max_iterations must be an int >= 1, got {value!r}")


@dataclass(frozen=True)
class ChainSolution:
    """Result of :func:`solve_chain`.

    Attributes:
        x: The eleven leg angles [rad]: HipYawPitch, support HipRoll..AnkleRoll, swing
            HipRoll..AnkleRoll, within the limits.
        errors: ``(CoM [m], swing position [m], swing orientation [rad], torso tilt [rad])``
            at ``x``; the orientation and tilt errors are rotation angles.
        solved: Every error below the tolerance.
        start: Index of the start the pose came from (the knee-mirrored restarts count
            on after the given and table starts).
        iterations: Levenberg-Marquardt iterations over all starts [-].
        first_errors: ``errors`` at the first start.
    """

    x: np.ndarray
    errors: tuple[float, float, float, float]
    solved: bool
    start: int
    iterations: int
    first_errors: tuple[float, float, float, float]


def chain_residual(fk: FastLegKinematics, support: str, com_ref: Sequence[float],
                   up_ref: Sequence[float], position_ref: Sequence[float],
                   rotation_ref: Sequence[float], length: float) -> Callable[
                       [np.ndarray], np.ndarray]:
    """The residual ``r(x)`` of the module docstring, (18,), as a function of the 11 angles.

    Args:
        fk: Fast leg kinematics of the model and upper-body posture.
        support: ``"left"`` or ``"right"``.
        com_ref: CoM target in the support-sole frame [m], (3,).
        up_ref: Target third row of O_torso, ``n_ref`` [-], (3,).
        position_ref: Swing-sole position target [m], (3,).
        rotation_ref: Swing-sole rotation target, row-major 9-tuple.
        length: ``L`` [m].
    """
    cx, cy, cz = (float(v) for v in com_ref)
    ux, uy, uz = (float(v) for v in up_ref)
    px, py, pz = (float(v) for v in position_ref)
    ref = tuple(float(v) for v in rotation_ref)
    chain = fk.com_and_soles
    left_support = support == "left"

    def residual(x: np.ndarray) -> np.ndarray:
        xs = x.tolist()
        q_support, q_swing = xs[:6], [xs[0], *xs[6:]]
        if left_support:
            com, rs, ps, rw, pw = chain(q_support, q_swing)
        else:
            com, rw, pw, rs, ps = chain(q_swing, q_support)
        s00, s01, s02, s10, s11, s12, s20, s21, s22 = rs
        w00, w01, w02, w10, w11, w12, w20, w21, w22 = rw
        dx, dy, dz = com[0] - ps[0], com[1] - ps[1], com[2] - ps[2]
        ex, ey, ez = pw[0] - ps[0], pw[1] - ps[1], pw[2] - ps[2]
        # Swing rotation in the support frame: Rs^T Rw.
        m = (s00 * w00 + s10 * w10 + s20 * w20, s00 * w01 + s10 * w11 + s20 * w21,
             s00 * w02 + s10 * w12 + s20 * w22,
             s01 * w00 + s11 * w10 + s21 * w20, s01 * w01 + s11 * w11 + s21 * w21,
             s01 * w02 + s11 * w12 + s21 * w22,
             s02 * w00 + s12 * w10 + s22 * w20, s02 * w01 + s12 * w11 + s22 * w21,
             s02 * w02 + s12 * w12 + s22 * w22)  # fmt: skip
        return np.array((
            s00 * dx + s10 * dy + s20 * dz - cx, s01 * dx + s11 * dy + s21 * dz - cy,
            s02 * dx + s12 * dy + s22 * dz - cz,
            length * (s02 - ux), length * (s12 - uy), length * (s22 - uz),
            s00 * ex + s10 * ey + s20 * ez - px, s01 * ex + s11 * ey + s21 * ez - py,
            s02 * ex + s12 * ey + s22 * ez - pz,
            *(length * (a - b) for a, b in zip(m, ref, strict=True)),
        ))  # fmt: skip

    return residual


#: Index of the support and the swing HipPitch in ``x``.
_HIP_PITCH = (2, 7)


def flip_knee(x: np.ndarray, hip_pitch: int, thigh: float, tibia: float) -> np.ndarray:
    """The same leg end pose with the knee bent the other way.

    The hip, knee and ankle pitch axes are parallel, so in the leg's plane the thigh and
    the tibia are a two-link chain from the hip to the ankle. Mirroring it about the
    hip-ankle line keeps the ankle's position and the foot's orientation:

        theta = atan2(THL sin p + TBL sin(p + k), THL cos p + TBL cos(p + k))
        p' = 2 theta - p,    k' = -k,    a' = a + 2 (p + k - theta)

    with ``p, k, a`` the HipPitch, KneePitch and AnklePitch and ``theta`` the direction of
    the hip-ankle line (thesis 3.40-3.45 write the same triangle for the swing leg).

    Args:
        x: The eleven angles [rad].
        hip_pitch: Index of the leg's HipPitch in ``x`` (2 support, 7 swing).
        thigh: THL [m].
        tibia: TBL [m].

    Returns:
        A copy of ``x`` with the leg's pitch angles mirrored (possibly past their limits).
    """
    p, k, a = (float(v) for v in x[hip_pitch:hip_pitch + 3])
    theta = math.atan2(thigh * math.sin(p) + tibia * math.sin(p + k),
                       thigh * math.cos(p) + tibia * math.cos(p + k))
    y = np.array(x, dtype=float)
    y[hip_pitch:hip_pitch + 3] = (2.0 * theta - p, -k, a + 2.0 * (p + k - theta))
    return y


class StartTable:
    """Poses spread over the joint limits with their targets: starts near a solution.

    The entries are the eleven angles of ``x`` on an unscrambled Sobol sequence over
    ``[lo, hi]`` (deterministic, evenly spread), for each support side, with their feature
    vectors ``f(x) = r(x) + f_ref``: CoM, ``L n_s``, swing position, ``L vec(R_w)``. For a
    target ``f_ref`` the nearest entries in ``|f(x) - f_ref|`` (the residual's own norm)
    are the starts. Each side is built on its first use, with ``size`` fast FK
    evaluations (about 0.3 s and 1.9 MB for 8192, plus about 1.5 s to import
    ``scipy.stats`` the first time), once per model and upper-body posture.

    Args:
        fk: Fast leg kinematics of the model and upper-body posture.
        limits: Support side -> ``(lo, hi)``, the eleven limits of ``x`` [rad].
        size: Entries per side [-], a power of 2.
        length: ``L`` [m].
    """

    def __init__(self, fk: FastLegKinematics,
                 limits: dict[str, tuple[Sequence[float], Sequence[float]]], size: int,
                 length: float) -> None:
        self.length = length
        self._fk = fk
        self._limits = limits
        self._size = size
        self._poses: dict[str, np.ndarray] = {}
        self._features: dict[str, np.ndarray] = {}

    def _build(self, support: str) -> None:
        """The entries of one support side (on its first use)."""
        from scipy.stats import qmc

        lo, hi = (np.asarray(v, dtype=float) for v in self._limits[support])
        poses = lo + (hi - lo) * qmc.Sobol(11, scramble=False).random(self._size)
        zero = (0.0, 0.0, 0.0)
        features = chain_residual(self._fk, support, zero, zero, zero, (0.0,) * 9,
                                  self.length)  # fmt: skip
        self._features[support] = np.array([features(x) for x in poses])
        self._poses[support] = poses

    def nearest(self, support: str, com_ref: Sequence[float], up_ref: Sequence[float],
                position_ref: Sequence[float], rotation_ref: Sequence[float],
                count: int) -> list[np.ndarray]:
        """The ``count`` entries nearest the target, nearest first (see the class)."""
        if support not in self._features:
            self._build(support)
        target = np.concatenate((np.asarray(com_ref, dtype=float),
                                 self.length * np.asarray(up_ref, dtype=float),
                                 np.asarray(position_ref, dtype=float),
                                 self.length * np.asarray(rotation_ref, dtype=float)))
        d = self._features[support] - target
        dist = np.einsum("ij,ij->i", d, d)
        count = min(count, dist.size)
        best = np.argpartition(dist, count - 1)[:count]
        best = best[np.argsort(dist[best])]
        return [self._poses[support][i] for i in best]


def _errors(r: np.ndarray, length: float) -> tuple[float, float, float, float]:
    """Errors of a residual: CoM and swing position [m], swing and torso angles [rad].

    A unit-vector difference ``|n - n_ref| = 2 sin(theta / 2)`` and a rotation difference
    ``|R - R_ref|_F = 2 sqrt(2) sin(theta / 2)`` give the angle ``theta``.
    """
    com = math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
    tilt = 2.0 * math.asin(min(1.0, math.sqrt(float(r[3:6] @ r[3:6])) / length / 2.0))
    pos = math.sqrt(r[6] * r[6] + r[7] * r[7] + r[8] * r[8])
    rot = 2.0 * math.asin(min(1.0, math.sqrt(float(r[9:] @ r[9:])) / length / math.sqrt(8.0)))
    return com, pos, rot, tilt


def _levenberg_marquardt(residual: Callable[[np.ndarray], np.ndarray], x: np.ndarray,
                         lo: np.ndarray, hi: np.ndarray, config: ChainConfig,
                         done: Callable[[np.ndarray], bool]) -> tuple[np.ndarray, np.ndarray,
                                                                      int]:
    """Projected Levenberg-Marquardt from ``x`` (see the module docstring).

    Returns:
        ``(x, r(x), iterations)`` at the best point reached.
    """
    h = config.finite_difference_step
    lam = config.initial_damping
    r = residual(x)
    cost = float(r @ r)
    n = x.size
    eye = np.eye(n)
    it = 0
    while it < config.max_iterations and not done(r):
        it += 1
        # Forward differences, stepping away from the nearer bound.
        steps = np.where(x + h <= hi, h, -h)
        jac = np.empty((r.size, n))
        for i in range(n):
            xi = x.copy()
            xi[i] += steps[i]
            jac[:, i] = (residual(xi) - r) / steps[i]
        grad = jac.T @ r
        free = ~(((x <= lo) & (grad > 0.0)) | ((x >= hi) & (grad < 0.0)))
        if not free.any():
            break
        jf = jac[:, free]
        jtj = jf.T @ jf
        g = grad[free]
        improved = False
        while lam <= config.max_damping:
            a = jtj + lam * (np.diag(np.diag(jtj)) + eye[: g.size, : g.size])
            dx = np.zeros(n)
            dx[free] = -np.linalg.solve(a, g)
            x_new = np.clip(x + dx, lo, hi)
            r_new = residual(x_new)
            cost_new = float(r_new @ r_new)
            if cost_new < cost:
                x, r, cost = x_new, r_new, cost_new
                lam = max(lam / 3.0, 1e-12)
                improved = True
                break
            lam *= 4.0
        if not improved:
            break
    return x, r, it


def solve_chain(fk: FastLegKinematics, support: str, lower: Sequence[float],
                upper: Sequence[float], com_ref: Sequence[float], torso_rp: Sequence[float],
                position_ref: Sequence[float], rotation_ref: Sequence[float],
                starts: Sequence[Sequence[float]], tolerance: float,
                config: ChainConfig | None = None, table: StartTable | None = None,
                leg_lengths: tuple[float, float] | None = None) -> ChainSolution:
    """Least-squares leg angles for the IK targets, from each start until one solves them.

    Args:
        fk: Fast leg kinematics of the model and upper-body posture.
        support: ``"left"`` or ``"right"``.
        lower: The eleven lower limits [rad], same order as ``x``.
        upper: The eleven upper limits [rad].
        com_ref: CoM target in the support-sole frame [m].
        torso_rp: Torso roll and pitch targets [rad].
        position_ref: Swing-sole position target [m].
        rotation_ref: Swing-sole rotation target, row-major 9-tuple.
        starts: Start poses, each eleven angles [rad]; tried in order, then the
            ``config.table_starts`` entries of ``table`` nearest the target.
        tolerance: Solved when the CoM and swing-position errors [m] and the swing and
            torso angle errors [rad] are all below this.
        config: Tunables (:class:`ChainConfig`).
        table: Start table (:class:`StartTable`, built with the same ``L``), or ``None``.
        leg_lengths: ``(THL, TBL)`` [m] for the knee-mirrored restarts (:func:`flip_knee`)
            after every start failed; ``None`` skips them.

    Returns:
        The first solving pose, or the one with the smallest residual over all starts.
    """
    cfg = config if config is not None else ChainConfig()
    roll, pitch = float(torso_rp[0]), float(torso_rp[1])
    up = (-math.sin(pitch), math.cos(pitch) * math.sin(roll), math.cos(pitch) * math.cos(roll))
    length = cfg.orientation_length
    residual = chain_residual(fk, support, com_ref, up, position_ref, rotation_ref, length)
    lo, hi = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    margin = min(cfg.bound_margin, 0.25 * float(np.min(hi - lo)))
    # Stop a start well inside the tolerance: the errors are judged again on the result.
    stop = 1e-3 * tolerance

    def done(r: np.ndarray) -> bool:
        return max(_errors(r, length)) <= stop

    all_starts = list(starts)
    if table is not None:
        all_starts += table.nearest(support, com_ref, up, position_ref, rotation_ref,
                                    cfg.table_starts)  # fmt: skip
    runs: list[tuple[float, np.ndarray, np.ndarray, np.ndarray, int]] = []  # cost x r x0 k
    total = 0
    first_errors = (math.inf,) * 4
    for k, start in enumerate(all_starts):
        x0 = np.clip(np.asarray(start, dtype=float), lo + margin, hi - margin)
        if k == 0:
            first_errors = _errors(residual(x0), length)
        x, r, it = _levenberg_marquardt(residual, x0, lo, hi, cfg, done)
        total += it
        errors = _errors(r, length)
        if max(errors) <= tolerance:
            return ChainSolution(x, errors, True, k, total, first_errors)
        runs.append((float(r @ r), x, r, x0, k))
    if not runs:
        raise InvalidInput("solve_chain: starts must not be empty")
    runs.sort(key=lambda run: run[0])
    if leg_lengths is not None:
        # Restarts with a near-straight knee mirrored: the iteration cannot cross the
        # straight leg (the Jacobian loses rank there), the solution may lie past it.
        k = len(all_starts)
        for _, x_end, _, x_start, _ in runs[:cfg.flip_starts]:
            for base in (x_end, x_start):
                for legs in ((_HIP_PITCH[0],), (_HIP_PITCH[1],), _HIP_PITCH):
                    if any(abs(base[i + 1]) >= cfg.flip_knee_max for i in legs):
                        continue
                    y = base
                    for i in legs:
                        y = flip_knee(y, i, *leg_lengths)
                    x, r, it = _levenberg_marquardt(
                        residual, np.clip(y, lo + margin, hi - margin), lo, hi, cfg, done)
                    total += it
                    errors = _errors(r, length)
                    if max(errors) <= tolerance:
                        return ChainSolution(x, errors, True, k, total, first_errors)
                    k += 1
    _, x, r, _, k = runs[0]
    return ChainSolution(x, _errors(r, length), False, k, total, first_errors)
