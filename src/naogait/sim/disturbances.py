"""Disturbances of the thesis' experiments (6.3): pushes, the pendulum ball, tilt-and-release.

Each disturbance is a small frozen dataclass handed to :meth:`naogait.sim.Simulation.run`. The
run calls :meth:`start` once after reset, :meth:`before_cycle` at the start of every control
cycle (before the sensors are read) and :meth:`after_cycle` after the cycle's physics. Each
carries its own mechanics and acts on the simulation through :class:`Host`, the part of the
physics backend (:class:`naogait.sim.plant.Plant`) a disturbance may use: the MuJoCo model,
data and ids, the ground truth, an external-force hook for the torso, a notice that the robot
was moved by hand, per-run state and the event record. Directions are in the robot's heading
frame at the moment the disturbance acts (x forward, y left), so "from behind" means the same
for any walking direction.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import mujoco
import numpy as np

from naogait.errors import InvalidInput
from naogait.model.nao import NaoModel
from naogait.physics import GRAVITY
from naogait.sim.builder import SceneConfig
from naogait.sim.sensors import FootContact, NaoIndex, TrueSensors

#: Travel direction of the ball at impact relative to the robot's heading, per side hit [rad].
_BALL_SIDES = {"back": 0.0, "front": math.pi, "left": -0.5 * math.pi, "right": 0.5 * math.pi}

_NAMED_DIRECTIONS = {"forward": 0.0, "backward": math.pi, "left": 0.5 * math.pi,
                     "right": -0.5 * math.pi}  # fmt: skip


def _finite(value: object, name: str, positive: bool = False) -> float:
    try:
        out = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError) as exc:
        raise InvalidInput(f"{name} must be a number, got {value!r}") from exc
    if not math.isfinite(out) or (positive and out <= 0.0):
        raise InvalidInput(f"{name} must be a finite{' positive' if positive else ''} number, "
                           f"got {value!r}")
    return out


def _heading_angle(direction: float | str | Sequence[float]) -> float:
    """Direction in the robot's heading frame as an angle [rad] (0 forward, pi/2 left)."""
    if isinstance(direction, str):
        if direction not in _NAMED_DIRECTIONS:
            raise InvalidInput(f"direction must be one of {sorted(_NAMED_DIRECTIONS)}, an angle "
                               f"[rad] or a horizontal vector, got {direction!r}")
        return _NAMED_DIRECTIONS[direction]
    if isinstance(direction, int | float | np.floating):
        return _finite(direction, "direction")
    try:
        vec = np.asarray(direction, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInput(f"direction must be an angle or a vector, got {direction!r}") from exc
    if vec.shape not in ((2,), (3,)) or not np.all(np.isfinite(vec)):
        raise InvalidInput(f"direction vector must be 2 or 3 finite numbers, got {direction!r}")
    if vec.shape == (3,) and abs(vec[2]) > 1e-9:
        raise InvalidInput(f"direction must be horizontal (z = 0), got {direction!r}")
    if math.hypot(vec[0], vec[1]) < 1e-12:
        raise InvalidInput(f"direction vector must not be zero, got {direction!r}")
    return math.atan2(vec[1], vec[0])


class Host(Protocol):
    """What a disturbance uses of the simulation (:class:`naogait.sim.plant.Plant` has it).

    Attributes:
        mj_model, mj_data: The MuJoCo model and data. A disturbance that moves bodies (the
            ball's pivot, the robot) recomputes what depends on them itself
            (``mj_kinematics``, ``mj_forward``); one that moves the robot also calls
            :meth:`robot_relocated`.
        index: Ids and addresses in ``mj_model``.
        truth: Ground-truth reader (sole poses and bottoms, torso rotation).
        model: The controller's NAO model (foot geometry: the sole edges).
        scene: Scene shapes: the torso's collision box, where the ball is parked.
        period: Control period [s].
        disturbance_state: Per-run state of the disturbances, keyed by ``id(disturbance)``,
            each entry ``(disturbance, state)`` (:func:`_state`, :func:`_set_state`: an id is
            reused once its object is gone, and the entry keeps the owner to tell); cleared
            when the simulation is reset.
    """

    mj_model: mujoco.MjModel
    mj_data: mujoco.MjData
    index: NaoIndex
    truth: TrueSensors
    model: NaoModel
    scene: SceneConfig
    period: float
    disturbance_state: dict[int, tuple[object, object]]

    @property
    def time(self) -> float:
        """Simulation time [s]: control ticks times the period."""
        ...

    def torso_yaw(self) -> float:
        """Heading of the torso x axis in the world [rad]."""
        ...

    def contacts(self) -> FootContact:
        """True contact state of the current cycle."""
        ...

    def ball_parameters(self) -> tuple[float, float, float]:
        """Mass [kg], radius [m] and cord length [m] of the pendulum ball."""
        ...

    def record_event(self, kind: str, detail: str = "") -> None:
        """Record an event at the current time."""
        ...

    def add_torso_force(self, force: np.ndarray, height: float | None, t0: float,
                        t1: float) -> None:
        """The external-force hook: ``force`` [N] (world) on the torso during ``[t0, t1)``.

        It acts in the coming period, at ``height`` [m] on the vertical through the torso CoM
        (``None``: at the CoM).
        """
        ...

    def robot_relocated(self) -> None:
        """The robot was moved outside the physics: readings and the IMU board restart."""
        ...


def _state(sim: Host, disturbance: object) -> Any:
    """The run state of ``disturbance`` in ``sim.disturbance_state``, or None.

    An entry keyed by the same id but made for another object (one that is gone, whose id
    Python gave to ``disturbance``) is not its state.
    """
    entry = sim.disturbance_state.get(id(disturbance))
    if entry is None or entry[0] is not disturbance:
        return None
    return entry[1]


def _set_state(sim: Host, disturbance: object, state: object) -> None:
    """Keep ``state`` for ``disturbance`` (with the object itself, see :func:`_state`)."""
    sim.disturbance_state[id(disturbance)] = (disturbance, state)


@dataclass(frozen=True)
class Push:
    """A push on the torso: impulse ``J`` [N s] spread as a constant force ``J / duration``.

    Attributes:
        time: Start of the push [s].
        impulse: Impulse [N s] (> 0).
        direction: Direction the push moves the robot, in its heading frame when the push
            starts (then fixed in the world): an angle [rad] (0 forward, pi/2 to the left), a
            horizontal 2- or 3-vector, or one of ``"forward"``, ``"backward"``, ``"left"``,
            ``"right"``.
        height: Height above the ground of the point pushed [m], on the vertical through the
            torso's CoM; ``None`` pushes at the torso's CoM (no torque about it).
        duration: Time over which the impulse is spread [s] (a hand push, 0.1 s).
    """

    time: float
    impulse: float
    direction: float | str | Sequence[float] = "backward"
    height: float | None = None
    duration: float = 0.1

    def __post_init__(self) -> None:
        _finite(self.time, "Push.time")
        _finite(self.impulse, "Push.impulse [N s]", positive=True)
        _finite(self.duration, "Push.duration [s]", positive=True)
        _heading_angle(self.direction)
        if self.height is not None:
            _finite(self.height, "Push.height [m]", positive=True)

    @property
    def force(self) -> float:
        """Force magnitude during the push [N]."""
        return self.impulse / self.duration

    def start(self, sim: Host) -> None:
        """Nothing to prepare."""

    def before_cycle(self, sim: Host) -> None:
        """Register the push force for the physics steps inside its time window."""
        t0, t1 = sim.time, sim.time + sim.period
        if t1 <= self.time or t0 >= self.time + self.duration:
            return
        if t0 <= self.time < t1:
            sim.record_event("push", f"{self.impulse:.3g} N s, {self.force:.3g} N for "
                                     f"{self.duration:.3g} s")
        # The direction is fixed in the world when the push starts (a hand pushes along a line).
        angle = _state(sim, self)
        if angle is None:
            angle = sim.torso_yaw() + _heading_angle(self.direction)
            _set_state(sim, self, angle)
        force = self.force * np.array([math.cos(angle), math.sin(angle), 0.0])
        sim.add_torso_force(force, self.height, self.time, self.time + self.duration)

    def after_cycle(self, sim: Host) -> None:
        """Nothing after the physics."""


@dataclass(frozen=True)
class PendulumBall:
    """The thesis' pendulum: a 450 g, 200 mm ball on 4 m cords hits the robot (6.3.2.2).

    The ball is a free rigid body on a pendulum hinge (the two cords of Fig. 6.5 keep it in
    one swing plane). At ``time`` it is released, at rest, from the height ``h = E / (m g)``
    above its lowest point (430 mm for 1.89 J); its lowest point is where its surface touches
    the robot's torso at ``height`` above the ground (290 mm, 30 mm over the CoM). The impact
    follows about a quarter pendulum period later (about 1.0 s for 4 m). The ball is caught
    ``catch_after`` seconds after the first impact, as an experimenter would.

    Attributes:
        time: Release time [s].
        side: Where the ball hits: ``"back"`` (it moves forward into the robot's back),
            ``"front"``, ``"left"`` or ``"right"``.
        energy: Potential energy at release [J] (1.89 J in the thesis).
        height: Height of the impact point (ball centre at the lowest point) [m].
        catch_after: Time after the first impact at which the ball is removed [s].
    """

    time: float = 0.0
    side: str = "back"
    energy: float = 1.89
    height: float = 0.29
    catch_after: float = 1.0

    def __post_init__(self) -> None:
        _finite(self.time, "PendulumBall.time")
        _finite(self.energy, "PendulumBall.energy [J]", positive=True)
        _finite(self.height, "PendulumBall.height [m]", positive=True)
        _finite(self.catch_after, "PendulumBall.catch_after [s]", positive=True)
        if self.side not in _BALL_SIDES:
            raise InvalidInput(f"PendulumBall.side must be one of {sorted(_BALL_SIDES)}, "
                               f"got {self.side!r}")

    def drop_height(self, mass: float) -> float:
        """Release height above the lowest point [m]: ``h = E / (m g)``."""
        return self.energy / (mass * GRAVITY)

    def start(self, sim: Host) -> None:
        """Check that the energy fits the pendulum (release below the pivot)."""
        mass, _, length = sim.ball_parameters()
        if self.drop_height(mass) >= length:
            raise InvalidInput(
                f"PendulumBall.energy {self.energy} J lifts the {mass} kg ball above its "
                f"{length} m pivot (at most {mass * GRAVITY * length:.3g} J)")

    def before_cycle(self, sim: Host) -> None:
        """Release the ball in the cycle that contains ``time``; catch it after the impact."""
        if sim.time <= self.time < sim.time + sim.period - 1e-12:
            mass, _, length = sim.ball_parameters()
            h = self.drop_height(mass)
            angle = math.acos(1.0 - h / length)
            travel = sim.torso_yaw() + _BALL_SIDES[self.side]
            self._release(sim, travel, angle)
            _set_state(sim, self, _BallState())
            sim.record_event("ball_release", f"{self.energy:.3g} J from {h * 1000:.0f} mm, "
                                             f"side {self.side}")
        state = _state(sim, self)
        if isinstance(state, _BallState) and state.in_play and state.impact is not None and \
                sim.time >= state.impact + self.catch_after:
            self._park(sim)
            state.in_play = False
            sim.record_event("ball_caught", "")

    def after_cycle(self, sim: Host) -> None:
        """Record the first impact: the first cycle that ends with the ball touching the robot."""
        state = _state(sim, self)
        if isinstance(state, _BallState) and state.impact is None and \
                sim.contacts().ball_contact:
            state.impact = sim.time
            sim.record_event("ball_impact", "")

    def _release(self, sim: Host, travel_yaw: float, angle: float) -> None:
        """Hang the pendulum by the torso and release it at rest from ``angle`` [rad].

        The ball's lowest point touches the torso's collision box at ``self.height`` [m] and
        it swings along the world heading ``travel_yaw`` [rad]: the pivot is ``cord_length``
        above the point ``radius`` short of where the line through the box centre along the
        travel direction leaves the box.
        """
        m, d = sim.mj_model, sim.mj_data
        ix = sim.index
        _, radius, length = sim.ball_parameters()
        u = np.array([math.cos(travel_yaw), math.sin(travel_yaw), 0.0])
        rot = sim.truth.torso_rotation(d)
        box = sim.scene.torso_box
        centre_t = np.array([(box[0] + box[1]) / 2, (box[2] + box[3]) / 2, (box[4] + box[5]) / 2])
        half = np.array([(box[1] - box[0]) / 2, (box[3] - box[2]) / 2, (box[5] - box[4]) / 2])
        u_t = rot.T @ u
        reach = float(np.abs(u_t) @ half)
        surface = d.xpos[ix.torso_body] + rot @ centre_t - reach * u
        lowest = surface - radius * u
        pivot = np.array([lowest[0], lowest[1], self.height + length])
        m.body_pos[ix.ball_pivot] = pivot
        m.body_quat[ix.ball_pivot] = (math.cos(travel_yaw / 2), 0.0, 0.0,
                                      math.sin(travel_yaw / 2))
        d.qpos[ix.ball_qadr] = angle
        d.qvel[ix.ball_dof] = 0.0
        mujoco.mj_kinematics(m, d)

    @staticmethod
    def _park(sim: Host) -> None:
        """Take the ball out of play: its pivot back at ``scene.ball_park``, at rest."""
        m, d = sim.mj_model, sim.mj_data
        ix = sim.index
        m.body_pos[ix.ball_pivot] = sim.scene.ball_park
        m.body_quat[ix.ball_pivot] = (1.0, 0.0, 0.0, 0.0)
        d.qpos[ix.ball_qadr] = 0.0
        d.qvel[ix.ball_dof] = 0.0


@dataclass
class _BallState:
    """Per-run state of a released :class:`PendulumBall`.

    Attributes:
        in_play: Released and not caught yet.
        impact: Time of the first impact [s], ``None`` before it.
    """

    in_play: bool = True
    impact: float | None = None


@dataclass(frozen=True)
class TiltRelease:
    """Start tilted about a sole edge and let go (thesis 6.3.1).

    The thesis tilts 45 degrees about the outer edge, the robot standing on that edge; a NAO
    tipped beyond about 21 degrees falls over that edge (errata: treat the tilt as a
    parameter).

    Attributes:
        angle: Tilt [rad], in (0, 80 deg].
        axis: ``"roll"`` (about the outer edge of one sole) or ``"pitch"`` (about both toe or
            heel edges).
        edge: For roll, the side leaned on: ``"left"`` (default) or ``"right"``; for pitch,
            ``"front"`` (default, about the toes) or ``"back"`` (heels).
    """

    angle: float
    axis: str = "roll"
    edge: str | None = None

    def __post_init__(self) -> None:
        a = _finite(self.angle, "TiltRelease.angle [rad]", positive=True)
        if a > math.radians(80.0):
            raise InvalidInput(f"TiltRelease.angle must be at most 80 deg, got {a} rad")
        edges = {"roll": ("left", "right"), "pitch": ("front", "back")}
        if self.axis not in edges:
            raise InvalidInput(f"TiltRelease.axis must be 'roll' or 'pitch', got {self.axis!r}")
        if self.edge is not None and self.edge not in edges[self.axis]:
            raise InvalidInput(f"TiltRelease.edge for axis {self.axis!r} must be one of "
                               f"{edges[self.axis]}, got {self.edge!r}")

    @property
    def resolved_edge(self) -> str:
        """The edge, with the default filled in."""
        if self.edge is not None:
            return self.edge
        return "left" if self.axis == "roll" else "front"

    def start(self, sim: Host) -> None:
        """Rotate the standing robot by ``angle`` about the edge line on the floor.

        The edge is the outer edge of the ``edge`` sole (axis ``"roll"``) or the left sole's
        toe or heel line (axis ``"pitch"``), projected onto the floor; after the rotation the
        robot is lowered until its lowest sole corner touches the floor.
        """
        m, d = sim.mj_model, sim.mj_data
        ix = sim.index
        edge = self.resolved_edge
        mujoco.mj_kinematics(m, d)
        foot = sim.model.foot
        if self.axis == "roll":
            p, r = sim.truth.sole_pose(d, edge)
            point = p + r @ np.array([0.0, foot.outer_edge_y(edge), 0.0])
            direction = r[:, 0]
            sign = -1.0 if edge == "left" else 1.0
        else:
            pl, rl = sim.truth.sole_pose(d, "left")
            x = foot.toe_x if edge == "front" else foot.heel_x
            point = pl + rl @ np.array([x, 0.0, 0.0])
            direction = rl[:, 1]
            sign = 1.0 if edge == "front" else -1.0
        point = point.copy()
        point[2] = 0.0
        rot = _axis_angle(direction, sign * self.angle)
        qa = ix.root_qadr
        pos = d.qpos[qa:qa + 3].copy()
        d.qpos[qa:qa + 3] = point + rot @ (pos - point)
        quat_r = np.empty(4)
        mujoco.mju_mat2Quat(quat_r, rot.reshape(-1))
        quat = np.empty(4)
        mujoco.mju_mulQuat(quat, quat_r, d.qpos[qa + 3:qa + 7].copy())
        d.qpos[qa + 3:qa + 7] = quat
        mujoco.mj_forward(m, d)
        lowest = min(sim.truth.sole_bottom(d, s) for s in ("left", "right"))
        d.qpos[qa + 2] -= lowest
        mujoco.mj_forward(m, d)
        sim.robot_relocated()
        sim.record_event("tilt_release", f"{math.degrees(self.angle):.1f} deg {self.axis} "
                                         f"about the {edge} edge")

    def before_cycle(self, sim: Host) -> None:
        """Nothing per cycle."""

    def after_cycle(self, sim: Host) -> None:
        """Nothing after the physics."""


def _axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrix of ``angle`` [rad] about ``axis`` (Rodrigues' formula), 3x3."""
    axis = np.asarray(axis, dtype=float)
    axis = axis / np.linalg.norm(axis)
    x, y, z = axis
    c, s = math.cos(angle), math.sin(angle)
    v = 1.0 - c
    return np.array([[c + x * x * v, x * y * v - z * s, x * z * v + y * s],
                     [y * x * v + z * s, c + y * y * v, y * z * v - x * s],
                     [z * x * v - y * s, z * y * v + x * s, c + z * z * v]])  # fmt: skip


Disturbance = Push | PendulumBall | TiltRelease
