"""Servo compliance feed-forward: command the angle at which a soft servo holds its load.

The NAO's joint servos are position servos of finite stiffness: a joint holding a static
torque ``tau`` settles where ``kp (q_cmd - q) = tau``, short of its target by ``tau / kp``
(``shared/nao/servos.md``: kp about 21 N m/rad, "a bent, loaded knee sags by several
degrees"). The thesis' gait (chapter 4) commands the planned angles as if the joints were
rigid; with soft servos the loaded support knee, hip and ankle sag, the torso leans back and
the true CoM ends up behind the planned one. This module computes, for the planned
configuration of each cycle, the torque every leg joint must deliver to hold it, and adds the
servo's deflection under that torque to the command::

    q_cmd_j = q_plan_j + tau_j / kp                                            (1)

``tau_j`` is the static (quasi-static, see below) generalised force of joint ``j``: minus the
moment about the joint axis ``a_j`` (through the joint origin ``p_j``) of every external force
acting on the part of the leg distal to the joint, i.e. the links from the joint to the foot
(gravity ``m_i g``) and the ground reaction ``F`` at its point of application ``r``::

    tau_j = -a_j . [ sum_(i distal) m_i (c_i - p_j) x g + (r - p_j) x F ]        (2)

For a leg in the air ``F = 0`` and (2) is the weight of the links below the joint. For the
support leg, ``F`` is the whole body's ground reaction; with ``F = -M g`` on the vertical
through the CoM, (2) equals the moment of the body above the joint, the textbook load of a
stance joint (and ``qfrc_bias`` of MuJoCo's inverse dynamics, checked in the tests). The
engine uses the reaction of the planned motion instead (quasi-static): on the cart-table
model (thesis 4.3) the ground pushes at the planned ZMP with ``F = M (c_ddot_x, c_ddot_y,
g)``, which is the force whose line passes through the CoM, the force the support leg
carries while walking. Both feet share ``F`` while both are on the
ground (standing): the left foot's share is the CoM's position along the segment between the
two ankles (0 at the right ankle, 1 at the left), and both shares act at their ankle shifted
by the same offset, so that together they act at the CoM's (or ZMP's) point (the split of a
closed chain is not determined by statics; this is the usual minimum-effort guess). While a
step runs the gait has no double support (thesis 4.5: the ZMP jumps at the exchange), and the
support foot takes ``F`` whole.

The HipYawPitch joints of the two legs are one motor (``RHipYawPitch = LHipYawPitch``), so the
motor's torque is the sum of the two legs' ``tau`` about their own axes.

``kp`` is the engine's model of the robot's servo (:class:`ComplianceConfig`), not read from
the simulator: a robot with different servos needs its own value (the ``ideal`` simulation's
stiff servos, kp 300, need ``kp=300``; 21.1 there over-compensates 14 times).

Measured on the simulated robot before the plant identification (today's ``worn`` preset; seeds
0-4, 30 s walks): the feed-forward removes the static sag (knee error 4.5 degrees to below 0.5,
torso pitch -8 degrees to -1 while standing) and turns the walks' drift from backwards to the
commanded direction. There, with the estimator's torso taken as commanded relative to the
sole (the thesis' assumption, 5.2, since removed: ``docs/balance-design.md``), about 41 of 50
walks passed when the engine's servo model was 20 % softer than that robot's (kp 16.9 N m/rad,
the default; :class:`ComplianceConfig` gives the scan). That optimum is sharp and was found in
the simulator: on a robot, ``kp`` is to be identified, not copied. On the identified robot
(the ``thesis`` preset: joint gains of 102-157 N m/rad) kp 16.9 over-compensates about six
times and the engine falls on the spot in 4 of 5 robots within 2 s (seeds 0-4), against 1 of
5 without the feed-forward: it is off there (:func:`naogait.sim.walk_config_for`).

What remains: a soft leg chain leaves the body a lightly damped lean mode (about
0.75 Hz at kp 21 N m/rad, static stiffness of the lean about a third of kp); the torso pitches
a few degrees at each touchdown, the swing foot lands 5-10 mm off its target, and the feet walk
away from the CoM (backwards with too little compensation, forwards with too much). Feedback
from the encoders (the joints' tracking error, or the CoM of the measured joints) cannot
correct what the feed-forward does not know (model errors, the dynamic part of the load):
through the 40 ms lag, integral gains of 2/s and more excite that mode while standing, and
lower gains change nothing measurable. While the robot stands,
:mod:`naogait.balance.gyro_damping` damps that mode.
"""

from __future__ import annotations

import math
import operator
from array import array
from dataclasses import dataclass

import numpy as np

from naogait.errors import InvalidInput, ModelDataError
from naogait.model.joints import JOINT_INDEX, LEG_JOINTS, SIDES
from naogait.model.kinematics import FastLegKinematics, leg_link_names
from naogait.model.nao import NaoModel
from naogait.native import kernels as _kernels
from naogait.physics import GRAVITY

__all__ = ["ComplianceCompensator", "ComplianceConfig"]

#: Tolerance on the joint-axis checks [-] (axes are unit vectors).
_AXIS_TOLERANCE = 1e-9


@dataclass(frozen=True)
class ComplianceConfig:
    """The engine's model of the leg servos, for the compliance feed-forward.

    Attributes:
        kp: Effective stiffness of one leg joint [N m/rad]: 16.9, i.e. 0.8 times the
            position gain identified on a NAO V6 (21.1, HULKs, ``shared/nao/servos.md``).
            The factor is the engine's fit, chosen by a scan on the simulated robot before
            the plant identification (today's ``worn`` preset; 30 s walks, seeds 0-9, five
            walks each: accepted 26, 40, 41, 36 and 3 of 50 at 0.7, 0.75, 0.8, 0.85 and 1.0
            times 21.1) and checked on seeds
            10-19, which the scan had not seen (0.8: 45 of 50; 0.85: 38 of 50): a chain of a
            servo and gear play under load deflects more than the servo alone. The optimum
            is narrow, so on a real robot this value is the first to identify. NAOqi
            stiffness limits the torque and leaves the gain alone, so it does not scale with
            the stiffness command.
        max_offset: Bound of the correction of one joint [rad]: 0.3 (17 degrees, twice the
            largest sag seen in the walking stance; a larger value means the model no longer
            fits and the servo would saturate anyway).
    """

    kp: float = 0.8 * 21.1
    max_offset: float = 0.3

    def __post_init__(self) -> None:
        for name in ("kp", "max_offset"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0.0):
                raise InvalidInput(f"ComplianceConfig.{name} must be a positive number, "
                                   f"got {value!r}")  # fmt: skip


class _LegChain:
    """Per-leg constants: joint origins and axes (parent frame), link masses and mass moments."""

    def __init__(self, model: NaoModel, side: str) -> None:
        self.index = [JOINT_INDEX[n] for n in LEG_JOINTS[side]]
        self.index[0] = JOINT_INDEX["LHipYawPitch"]  # one motor; RHipYawPitch reads it
        self.origins = [tuple(float(v) for v in model.joints[n].origin) for n in LEG_JOINTS[side]]
        self.axes = [tuple(float(v) for v in model.joints[n].axis) for n in LEG_JOINTS[side]]
        links = [model.links[n] for n in leg_link_names(side)]
        self.masses = [float(link.mass) for link in links]
        self.moments = [tuple(float(link.mass * c) for c in link.com) for link in links]
        self.foot_height = float(model.foot.foot_height)
        # joints 2-6 rotate about x (kind 0) or y (kind 1) of their parent frame; the
        # HipYawPitch axis is general (Rodrigues)
        self.kinds = [0 if abs(a[0]) > 0.5 else 1 for a in self.axes]
        for name, axis, kind in zip(LEG_JOINTS[side][1:], self.axes[1:], self.kinds[1:],
                                    strict=True):  # fmt: skip
            want = (1.0, 0.0, 0.0) if kind == 0 else (0.0, 1.0, 0.0)
            if max(abs(u - v) for u, v in zip(axis, want, strict=True)) > _AXIS_TOLERANCE:
                raise ModelDataError(f"joints.{name}.axis: the compliance model needs an "
                                     f"axis along x or y, got {list(axis)}")  # fmt: skip
        #: The leg's six angles hip to ankle of a joint list in NAOqi order (a tuple).
        self.angles = operator.itemgetter(*self.index)
        #: Joints 2-6 for the chain's loop: (origin, kind, link mass, link mass moment).
        self.distal_joints = tuple(zip(self.origins[1:], self.kinds[1:], self.masses[1:],
                                       self.moments[1:], strict=True))  # fmt: skip
        #: The masses from the foot up, summed: the mass distal to each joint, hip first.
        self.distal_masses = tuple(_distal_sums(self.masses))


def _distal_sums(masses: list[float]) -> list[float]:
    """``out[k] = masses[k] + ... + masses[-1]``, summed from the last (the foot) up."""
    out = [0.0] * len(masses)
    total = 0.0
    for k in range(len(masses) - 1, -1, -1):
        total += masses[k]
        out[k] = total
    return out


def _rotation(axis: tuple[float, float, float], angle: float) -> tuple[float, ...]:
    """Rodrigues' rotation about a unit ``axis`` by ``angle`` [rad], row-major 9-tuple."""
    x, y, z = axis
    c, s = math.cos(angle), math.sin(angle)
    v = 1.0 - c
    return (c + x * x * v, x * y * v - z * s, x * z * v + y * s,
            y * x * v + z * s, c + y * y * v, y * z * v - x * s,
            z * x * v - y * s, z * y * v + x * s, c + z * z * v)  # fmt: skip


def _clip(value: float, lower: float, upper: float) -> float:
    """``min(upper, max(lower, value))`` as comparisons (the builtins cost more).

    Bit for bit the builtins' result: ``max(a, b)`` is ``b`` only if ``b > a``, ``min(a, b)``
    is ``b`` only if ``b < a`` (so a NaN ``value`` gives ``lower``).
    """
    value = value if value > lower else lower
    return value if value < upper else upper


def _apply(r: tuple[float, ...], v: tuple[float, float, float]) -> tuple[float, float, float]:
    return (r[0] * v[0] + r[1] * v[1] + r[2] * v[2], r[3] * v[0] + r[4] * v[1] + r[5] * v[2],
            r[6] * v[0] + r[7] * v[1] + r[8] * v[2])  # fmt: skip


class _LegState:
    """One leg's chain in the torso frame for one configuration."""

    __slots__ = ("axes", "distal_mass", "distal_moment", "points", "sole", "sole_rotation")

    def __init__(self, chain: _LegChain, q: list[float]) -> None:
        # T_k = T_(k-1) Trans(o_k) Rot(u_k, q_k) (thesis 3.4), rotation as 9 floats, row-major
        a00, a01, a02, a10, a11, a12, a20, a21, a22 = _rotation(chain.axes[0], q[0])
        px, py, pz = chain.origins[0]
        points = [(px, py, pz)]
        axes = [chain.axes[0]]
        m = chain.masses[0]
        kx, ky, kz = chain.moments[0]
        moments = [(m * px + a00 * kx + a01 * ky + a02 * kz,
                    m * py + a10 * kx + a11 * ky + a12 * kz,
                    m * pz + a20 * kx + a21 * ky + a22 * kz)]  # fmt: skip
        cos, sin = math.cos, math.sin
        for ((ox, oy, oz), kind, m, (kx, ky, kz)), qk in zip(chain.distal_joints, q[1:],
                                                             strict=True):
            px += a00 * ox + a01 * oy + a02 * oz
            py += a10 * ox + a11 * oy + a12 * oz
            pz += a20 * ox + a21 * oy + a22 * oz
            points.append((px, py, pz))
            c, s = cos(qk), sin(qk)
            if kind == 0:  # roll about x: columns 1 and 2 mix
                axes.append((a00, a10, a20))
                a01, a02 = c * a01 + s * a02, c * a02 - s * a01
                a11, a12 = c * a11 + s * a12, c * a12 - s * a11
                a21, a22 = c * a21 + s * a22, c * a22 - s * a21
            else:  # pitch about y: columns 0 and 2 mix
                axes.append((a01, a11, a21))
                a00, a02 = c * a00 - s * a02, s * a00 + c * a02
                a10, a12 = c * a10 - s * a12, s * a10 + c * a12
                a20, a22 = c * a20 - s * a22, s * a20 + c * a22
            moments.append((m * px + a00 * kx + a01 * ky + a02 * kz,
                            m * py + a10 * kx + a11 * ky + a12 * kz,
                            m * pz + a20 * kx + a21 * ky + a22 * kz))  # fmt: skip
        # cumulative sums from the foot up: the links distal to each joint
        dx = dy = dz = 0.0
        distal_moment: list[tuple[float, float, float]] = [(0.0, 0.0, 0.0)] * 6
        for k in range(5, -1, -1):
            mx, my, mz = moments[k]
            dx, dy, dz = dx + mx, dy + my, dz + mz
            distal_moment[k] = (dx, dy, dz)
        self.points, self.axes = points, axes
        self.distal_mass, self.distal_moment = chain.distal_masses, distal_moment
        self.sole_rotation = (a00, a01, a02, a10, a11, a12, a20, a21, a22)
        fh = chain.foot_height
        self.sole = (px - fh * a02, py - fh * a12, pz - fh * a22)

    def torques(self, gravity: tuple[float, float, float], force: tuple[float, float, float],
                at: tuple[float, float, float]) -> list[float]:
        """Equation (2) for the six joints, torso frame [N m]."""
        gx, gy, gz = gravity
        fx, fy, fz = force
        atx, aty, atz = at
        out = []
        for (px, py, pz), m, (dx, dy, dz), (ax, ay, az) in zip(
                self.points, self.distal_mass, self.distal_moment, self.axes, strict=True):
            # gravity moment (D - m p) x g plus reaction moment (r - p) x F
            ux, uy, uz = dx - m * px, dy - m * py, dz - m * pz
            rx, ry, rz = atx - px, aty - py, atz - pz
            mx = uy * gz - uz * gy + ry * fz - rz * fy
            my = uz * gx - ux * gz + rz * fx - rx * fz
            mz = ux * gy - uy * gx + rx * fy - ry * fx
            out.append(-(ax * mx + ay * my + az * mz))
        return out


class ComplianceCompensator:
    """Joint torques of the planned configuration and the command that holds it, eq. (1)-(2).

    Args:
        model: The NAO model (link masses and CoMs, joint axes, foot height).
        upper_body_q: Joint angles in NAOqi order, (26,) [rad]; the head and arm entries fix
            the upper body's mass moment (the walking posture).
        config: The servo model; ``None`` is :class:`ComplianceConfig` ().
        gravity: g [m/s^2] (:data:`naogait.physics.GRAVITY`).

    Raises:
        InvalidInput: ``upper_body_q`` is not a finite (26,) array.
    """

    def __init__(self, model: NaoModel, upper_body_q: np.ndarray,
                 config: ComplianceConfig | None = None, *, gravity: float = GRAVITY) -> None:
        qv = np.asarray(upper_body_q, dtype=float)
        if qv.shape != (len(JOINT_INDEX),) or not np.all(np.isfinite(qv)):
            raise InvalidInput(f"upper_body_q must be a finite ({len(JOINT_INDEX)},) array "
                               f"[rad], got shape {qv.shape}")  # fmt: skip
        self.config = config if config is not None else ComplianceConfig()
        self.gravity = float(gravity)
        fast = FastLegKinematics(model, qv)
        self.total_mass = float(model.total_mass)
        self._upper_moment = fast.upper_body_moment
        self._chains = {side: _LegChain(model, side) for side in SIDES}
        self._leg_index = [JOINT_INDEX[n] for n in LEG_JOINTS["left"] + LEG_JOINTS["right"]]
        lower, upper = model.joint_limits()
        self._lower_list, self._upper_list = lower.tolist(), upper.tolist()
        # the torques and offsets of the last call (lists; the properties' arrays)
        self._torques_list = self._offsets_list = [0.0] * len(JOINT_INDEX)
        self._last_arrays: tuple[np.ndarray, np.ndarray] | None = None
        #: Share of the ground reaction on the left foot in the last call [-].
        self.left_share = 0.5
        self._kernel_setup = None if _kernels is None else self._packed_constants()

    def _packed_constants(self) -> bytes:
        """The constants ``naogait._kernels.compliance_compensate`` reads, as its doubles."""
        values: list[float] = []
        for side in SIDES:
            chain = self._chains[side]
            values += [*chain.axes[0], *(v for o in chain.origins for v in o), *chain.kinds[1:],
                       *chain.masses, *(v for m in chain.moments for v in m),
                       *chain.distal_masses, chain.foot_height, *chain.index]  # fmt: skip
        values += [self.gravity, self.total_mass, *self._upper_moment, 1.0 / self.config.kp,
                   self.config.max_offset, JOINT_INDEX["LHipYawPitch"],
                   JOINT_INDEX["RHipYawPitch"], *self._leg_index, *self._lower_list,
                   *self._upper_list]  # fmt: skip
        return array("d", values).tobytes()

    def joint_torques(self, q: np.ndarray, support: str, both_feet: bool,
                      zmp_in_support: tuple[float, float] | None = None,
                      com_acceleration: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
        """Static joint torques the servos must deliver in configuration ``q``, eq. (2).

        The support sole is flat on level ground (gravity along its -z axis).

        Args:
            q: Joint angles in NAOqi order, (26,) [rad] (the leg entries are used).
            support: ``"left"`` or ``"right"``: the foot on the ground (the reference for the
                ground's orientation; the only loaded foot unless ``both_feet``).
            both_feet: Both soles on the ground: the reaction is shared (standing).
            zmp_in_support: Where the reaction acts, (x, y) in the support-sole frame [m];
                ``None`` is under the CoM (static).
            com_acceleration: Planned horizontal CoM acceleration in the support-sole frame
                [m/s^2]; the reaction is ``M (a_x, a_y, g)``.

        Returns:
            (26,) torques [N m] in NAOqi order; the HipYawPitch motor's (both legs' sum) at
            ``LHipYawPitch`` and ``RHipYawPitch``; zero off the legs. Finite input gives finite
            output.
        """
        qs = q.tolist() if isinstance(q, np.ndarray) else [float(v) for v in q]
        return np.array(self._torques(qs, support, both_feet, zmp_in_support, com_acceleration))

    def _torques(self, qs: list[float], support: str, both_feet: bool,
                 zmp_in_support: tuple[float, float] | None,
                 com_acceleration: tuple[float, float]) -> list[float]:
        """Eq. (2) for the angles ``qs`` (NAOqi order), as a list (see :meth:`joint_torques`)."""
        left_chain, right_chain = self._chains["left"], self._chains["right"]
        left = _LegState(left_chain, left_chain.angles(qs))
        right = _LegState(right_chain, right_chain.angles(qs))
        sup = left if support == "left" else right
        rs = sup.sole_rotation  # R_torso_sole, row-major: the sole's axes are its columns
        g = self.gravity
        gravity = (-g * rs[2], -g * rs[5], -g * rs[8])
        # CoM in the torso frame: the upper body's moment plus the left's, then the right's
        mass = self.total_mass
        cx, cy, cz = self._upper_moment
        for dx, dy, dz in (left.distal_moment[0], right.distal_moment[0]):
            cx, cy, cz = cx + dx, cy + dy, cz + dz
        com = (cx / mass, cy / mass, cz / mass)
        ax, ay = com_acceleration
        if zmp_in_support is None:
            # the point on the ground plane below the CoM: com - (com - sole).z_sole * z_sole
            h = ((com[0] - sup.sole[0]) * rs[2] + (com[1] - sup.sole[1]) * rs[5]
                 + (com[2] - sup.sole[2]) * rs[8])  # fmt: skip
            point = (com[0] - h * rs[2], com[1] - h * rs[5], com[2] - h * rs[8])
        else:
            zx, zy = zmp_in_support
            local = _apply(rs, (zx, zy, 0.0))
            point = (sup.sole[0] + local[0], sup.sole[1] + local[1], sup.sole[2] + local[2])
        f_local = _apply(rs, (mass * ax, mass * ay, mass * g))
        out = [0.0] * len(JOINT_INDEX)
        if both_feet:
            ls, rso = left.sole, right.sole
            ex, ey, ez = ls[0] - rso[0], ls[1] - rso[1], ls[2] - rso[2]
            span2 = ex * ex + ey * ey + ez * ez
            share = 0.5 if span2 <= 0.0 else (
                ((point[0] - rso[0]) * ex + (point[1] - rso[1]) * ey
                 + (point[2] - rso[2]) * ez) / span2)  # fmt: skip
            share = min(1.0, max(0.0, share))
            left_share, right_share = share, 1.0 - share
            mid = [share * a + (1.0 - share) * b for a, b in zip(ls, rso, strict=True)]
            offset = (point[0] - mid[0], point[1] - mid[1], point[2] - mid[2])
        elif support == "left":
            left_share, right_share = 1.0, 0.0
        else:
            left_share, right_share = 0.0, 1.0
        self.left_share = left_share
        hyp = JOINT_INDEX["LHipYawPitch"]
        for leg, w, index in ((left, left_share, left_chain.index),
                              (right, right_share, right_chain.index)):
            if both_feet:
                at = (leg.sole[0] + offset[0], leg.sole[1] + offset[1], leg.sole[2] + offset[2])
            else:
                at = point
            force = (w * f_local[0], w * f_local[1], w * f_local[2])
            tau = leg.torques(gravity, force, at)
            for k in range(1, 6):
                out[index[k]] = tau[k]
            out[hyp] += tau[0]
        out[JOINT_INDEX["RHipYawPitch"]] = out[hyp]
        return out

    def compensate(self, q: np.ndarray, support: str, both_feet: bool,
                   zmp_in_support: tuple[float, float] | None = None,
                   com_acceleration: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
        """The command that holds ``q`` against the servos' compliance, eq. (1).

        Arguments as :meth:`joint_torques`: the engine passes the planned ZMP and CoM
        acceleration (quasi-static); without them the weight acts under the CoM (static).

        Returns:
            A new (26,) array: ``q`` plus ``clip(tau / kp, +-max_offset)`` on the leg joints,
            clipped to the joint limits. Non-finite torques (non-finite input) leave ``q``.

        With the compiled kernels (:mod:`naogait.native`) a float64 ``q`` with finite leg
        angles (and a finite ZMP and acceleration) is ``naogait._kernels
        .compliance_compensate``, this method's transcription: the same floats.
        """
        if self._kernel_setup is not None and type(q) is np.ndarray:  # the same floats
            packed = _kernels.compliance_compensate(  # type: ignore[union-attr]
                self._kernel_setup, q, support == "left", both_feet, zmp_in_support,
                com_acceleration)  # fmt: skip
            if packed is not None:
                command, self._torques_list, self._offsets_list, self.left_share = packed
                self._last_arrays = None
                return np.frombuffer(command)
        cfg = self.config
        out = np.array(q, dtype=float).tolist()
        tau = self._torques(out, support, both_feet, zmp_in_support, com_acceleration)
        offsets = [0.0] * len(out)
        inv_kp, bound = 1.0 / cfg.kp, cfg.max_offset
        lower, upper = self._lower_list, self._upper_list
        for i in self._leg_index:
            d = tau[i] * inv_kp
            if not math.isfinite(d):
                continue
            d = _clip(d, -bound, bound)
            offsets[i] = d
            out[i] = _clip(out[i] + d, lower[i], upper[i])
        self._torques_list, self._offsets_list = tau, offsets
        self._last_arrays = None
        return np.array(out)

    @property
    def torques(self) -> np.ndarray:
        """Joint torques of the last :meth:`compensate`, (26,) NAOqi order [N m], read-only.

        Zero off the legs; the HipYawPitch motor's (both legs' sum) at both HipYawPitch.
        """
        return self._last_call()[0]

    @property
    def offsets(self) -> np.ndarray:
        """Offsets added by the last :meth:`compensate`, (26,) [rad]; read-only."""
        return self._last_call()[1]

    def _last_call(self) -> tuple[np.ndarray, np.ndarray]:
        """The torques and offsets of the last call as arrays, made at the first read."""
        if self._last_arrays is None:
            torques, offsets = np.array(self._torques_list), np.array(self._offsets_list)
            torques.setflags(write=False)
            offsets.setflags(write=False)
            self._last_arrays = (torques, offsets)
        return self._last_arrays
