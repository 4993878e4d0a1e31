"""True sensor values of the simulated NAO, before the reality gap.

:class:`NaoIndex` looks up every id the simulation needs once, by name. :class:`TrueSensors`
reads one cycle of ground truth from ``mjData``:

* joint output angles: motor angle + gear play (what the encoders see), NAOqi order;
* gyro and accelerometer at the IMU sites (MuJoCo ``gyro``/``accelerometer`` sensors: body
  rate and specific force in the torso frame, ``+9.81`` on z upright);
* per-foot contact force and centre of pressure from the sole-floor contacts, and the load
  each FSR carries: the sole plate is rigid, so the four sensors share the foot's normal
  force ``F`` and moment as the minimum-norm solution of
  ``sum f_i = F``, ``sum f_i x_i = F x_cop``, ``sum f_i y_i = F y_cop`` (negative shares,
  when the CoP leaves the FSR quadrilateral, are dropped and the rest rescaled to ``F``);
* whole-robot CoM, torso pose, sole poses and tilts, net CoP (the true ZMP on flat ground).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from naogait.model.joints import JOINT_NAMES
from naogait.native import kernels as _kernels
from naogait.sim.builder import FSR_SITES

_SIDES = ("left", "right")


class NaoIndex:
    """Ids and addresses of the NAO model's joints, actuators, sites, geoms and sensors.

    Attributes:
        motor_qadr: qpos address of each NAOqi joint's motor-side hinge, (26,).
        motor_dof: dof address of the same, (26,).
        play_qadr: qpos address of the joint's play hinge, (26,); -1 without play.
        has_play: Mask of joints with play, (26,).
        actuated: Indices (NAOqi order) of the joints with an actuator, (25,).
        actuator_id: Actuator id of each entry of ``actuated``, (25,).
        lower: Motor joint lower limits in NAOqi order [rad], (26,).
        upper: Motor joint upper limits [rad], (26,).
        torso_body: Body id of the torso.
        torso_site: Site id of the torso's NAO frame (``torso``; its axes may differ from the
            torso body's, see :class:`~naogait.sim.frames.RobotFrames`).
        robot_bodies: Body ids of the robot (torso subtree).
        sole_geoms: ``{"left": ids, "right": ids}``: the geoms each sole touches the floor
            with (its box, or the pads of its outline).
        robot_geoms: Mask over geoms: True for robot geoms.
        floor_geom: Floor geom id.
        sole_site: ``{"left": id, "right": id}`` sole frame sites.
        fsr_site: Site ids of the FSRs in :data:`FSR_SITES` order, (8,).
        foot_body: ``{"left": id, "right": id}`` foot bodies.
        gyro_adr, accel_adr, com_adr: sensordata addresses.
        ball_pivot, ball_body, ball_geom, ball_qadr, ball_dof: pendulum ball ids.
    """

    def __init__(self, m: mujoco.MjModel) -> None:
        def jid(name: str) -> int:
            return mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)

        motor = [jid(n) for n in JOINT_NAMES]
        play = [jid(f"{n}_play") for n in JOINT_NAMES]
        self.motor_qadr = np.array([m.jnt_qposadr[j] for j in motor], dtype=np.intp)
        self.motor_dof = np.array([m.jnt_dofadr[j] for j in motor], dtype=np.intp)
        self.play_qadr = np.array([m.jnt_qposadr[j] if j >= 0 else -1 for j in play],
                                  dtype=np.intp)
        self.play_dof = np.array([m.jnt_dofadr[j] if j >= 0 else -1 for j in play],
                                 dtype=np.intp)
        self.has_play = self.play_qadr >= 0
        self.play_width = np.array([m.jnt_range[j, 1] - m.jnt_range[j, 0] if j >= 0 else 0.0
                                    for j in play])
        self.lower = np.array([m.jnt_range[j, 0] for j in motor])
        self.upper = np.array([m.jnt_range[j, 1] for j in motor])
        act, act_ids = [], []
        for i, name in enumerate(JOINT_NAMES):
            a = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
            if a >= 0:
                act.append(i)
                act_ids.append(a)
        self.actuated = np.array(act, dtype=np.intp)
        self.actuator_id = np.array(act_ids, dtype=np.intp)
        self.torque_limit = np.array([m.actuator_ctrlrange[a, 1] for a in act_ids])
        self.torso_body = int(m.jnt_bodyid[jid("root")])  # the floating base
        self.robot_bodies = np.array([b for b in range(m.nbody) if _in_subtree(m, b,
                                                                               self.torso_body)],
                                     dtype=np.intp)  # fmt: skip
        robot = set(self.robot_bodies.tolist())
        self.robot_geoms = np.array([m.geom_bodyid[g] in robot for g in range(m.ngeom)])
        self.floor_geom = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "floor")
        self.sole_site = {s: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f"{s[0]}_sole")
                          for s in _SIDES}  # fmt: skip
        self.foot_body = {s: int(m.site_bodyid[self.sole_site[s]]) for s in _SIDES}
        self.sole_geoms = {s: tuple(g for g in range(m.ngeom)
                                    if m.geom_bodyid[g] == self.foot_body[s] and m.geom_contype[g])
                           for s in _SIDES}  # fmt: skip
        self.fsr_site = np.array([mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, n)
                                  for n in FSR_SITES], dtype=np.intp)  # fmt: skip
        self.imu_site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "imu")
        self.torso_site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "torso")

        def sadr(name: str) -> int:
            return int(m.sensor_adr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, name)])

        self.gyro_adr = sadr("gyro")
        self.accel_adr = sadr("accelerometer")
        self.com_adr = sadr("com")
        self.sole_contact_adr = (sadr("LSoleContact"), sadr("RSoleContact"))
        self.robot_floor_adr = sadr("RobotFloorContact")
        self.ball_contact_adr = sadr("BallContact")
        self.ball_pivot = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "ball_pivot")
        self.ball_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "ball")
        self.ball_geom = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "ball")
        ball_joint = jid("ball_swing")
        self.ball_qadr = int(m.jnt_qposadr[ball_joint])
        self.ball_dof = int(m.jnt_dofadr[ball_joint])
        root = m.body_jntadr[self.torso_body]
        self.root_qadr = int(m.jnt_qposadr[root])
        self.root_dof = int(m.jnt_dofadr[root])


def _in_subtree(m: mujoco.MjModel, body: int, root: int) -> bool:
    while body > 0:
        if body == root:
            return True
        body = int(m.body_parentid[body])
    return False


@dataclass(frozen=True)
class FootContact:
    """Contact state of the two feet.

    Attributes:
        force: Normal force per foot [N], (2,) left, right.
        cop_world: Centre of pressure per foot in the world [m], (2, 3); NaN without contact.
        cop_in_sole: The same in each sole frame [m], (2, 2); NaN without contact.
        fsr: Load on each FSR [N], (8,) in :data:`FSR_SITES` order.
        zmp_world: Net centre of pressure of both feet [m], (3,); NaN without contact.
        other_contact: True when a robot geom other than the soles touches the floor.
        ball_contact: True when the pendulum ball touches the robot.
    """

    force: np.ndarray
    cop_world: np.ndarray
    cop_in_sole: np.ndarray
    fsr: np.ndarray
    zmp_world: np.ndarray
    other_contact: bool
    ball_contact: bool


class TrueSensors:
    """Reads ground truth from ``mjData`` (after ``mj_step``, sensors are current).

    Attributes:
        sole_sites: Site ids of the left and right sole frames.
    """

    def __init__(self, m: mujoco.MjModel, index: NaoIndex) -> None:
        self.m = m
        self.ix = index
        # FSR load sharing: pseudo-inverse of [1; x; y] per foot, positions in the sole frame,
        # R_bs^T (p_fsr - p_sole) from the sites in the foot body.
        self.sole_sites = (index.sole_site["left"], index.sole_site["right"])
        self._fsr_pinv = []
        self._fsr_xy = []
        for k, side in enumerate(_SIDES):
            sole = index.sole_site[side]
            rot = np.empty(9)
            mujoco.mju_quat2Mat(rot, m.site_quat[sole])
            rot = rot.reshape(3, 3)
            pts = []
            for s in index.fsr_site[4 * k: 4 * k + 4]:
                pts.append((rot.T @ (m.site_pos[s] - m.site_pos[sole]))[:2])
            pts = np.array(pts)
            a = np.vstack([np.ones(4), pts[:, 0], pts[:, 1]])
            self._fsr_pinv.append(np.linalg.pinv(a).tolist())
            self._fsr_xy.append(pts)
        # the compiled contacts' constants (naogait._kernels.foot_contacts)
        self._kernel_layout = (*index.sole_contact_adr, *self.sole_sites,
                               index.robot_floor_adr, index.ball_contact_adr)
        self._kernel_pinv = tuple(float(v) for rows in self._fsr_pinv for row in rows
                                  for v in row)  # fmt: skip
        self._play_rows = np.nonzero(index.has_play)[0]
        self._play_qadr = index.play_qadr[index.has_play]
        self._play_runs = _slice_runs(self._play_rows.tolist(), self._play_qadr.tolist())
        #: The qpos span and reduceat group starts of the joint output angles, or None
        #: (:func:`_joint_groups`).
        self.joint_groups = _joint_groups(index.motor_qadr.tolist(), index.play_qadr.tolist())

    def joint_positions(self, d: mujoco.MjData, out: np.ndarray | None = None) -> np.ndarray:
        """Joint output angles (motor + play) in NAOqi order [rad], (26,).

        A new array, or written into ``out`` (26,) and returned.
        """
        qpos = d.qpos
        groups = self.joint_groups
        if groups is not None:  # each joint's motor angle, plus its play, in one call
            span, starts = groups
            return _add_reduceat(qpos[span], starts, out=out)
        if out is None:
            q = qpos[self.ix.motor_qadr]  # fancy indexing: a copy
        else:
            q = np.take(qpos, self.ix.motor_qadr, out=out)
        if self._play_runs is None:
            q[self._play_rows] += qpos[self._play_qadr]
            return q
        add = np.add
        for rows, qadr in self._play_runs:  # q[rows] += qpos[qadr] by strided views, in place
            view = q[rows]
            add(view, qpos[qadr], out=view)
        return q

    def motor_positions(self, d: mujoco.MjData) -> np.ndarray:
        """Motor-side angles (before the play) in NAOqi order [rad], (26,)."""
        return d.qpos[self.ix.motor_qadr].copy()

    def gyro(self, d: mujoco.MjData) -> np.ndarray:
        """Torso angular rate in the torso frame [rad/s], (3,)."""
        a = self.ix.gyro_adr
        return d.sensordata[a:a + 3].copy()

    def imu_values(self, d: mujoco.MjData) -> list[float]:
        """:meth:`gyro` then :meth:`accel` as 6 Python floats."""
        g, a = self.ix.gyro_adr, self.ix.accel_adr
        sd = d.sensordata
        if a == g + 3:
            return sd[g:g + 6].tolist()
        return sd[g:g + 3].tolist() + sd[a:a + 3].tolist()

    def accel(self, d: mujoco.MjData) -> np.ndarray:
        """Specific force at the accelerometer in the torso frame [m/s^2], (3,)."""
        a = self.ix.accel_adr
        return d.sensordata[a:a + 3].copy()

    def com(self, d: mujoco.MjData) -> np.ndarray:
        """Whole-robot CoM in the world [m], (3,)."""
        a = self.ix.com_adr
        return d.sensordata[a:a + 3].copy()

    def torso_rotation(self, d: mujoco.MjData) -> np.ndarray:
        """Orientation of the torso's NAO frame in the world, 3x3."""
        return d.site_xmat[self.ix.torso_site].reshape(3, 3).copy()

    def torso_position(self, d: mujoco.MjData) -> np.ndarray:
        """Torso frame origin in the world [m], (3,)."""
        return d.xpos[self.ix.torso_body].copy()

    def sole_pose(self, d: mujoco.MjData, side: str) -> tuple[np.ndarray, np.ndarray]:
        """Position [m] and rotation (3x3) of ``side``'s sole frame in the world."""
        s = self.ix.sole_site[side]
        return d.site_xpos[s].copy(), d.site_xmat[s].reshape(3, 3).copy()

    def sole_bottom(self, d: mujoco.MjData, side: str) -> float:
        """Lowest z of ``side``'s sole shapes in the world [m] (after kinematics).

        A box contributes its bottom corners, a sphere its lowest point.
        """
        m = self.m
        lowest = math.inf
        for g in self.ix.sole_geoms[side]:
            size = m.geom_size[g]
            if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE:
                lowest = min(lowest, float(d.geom_xpos[g][2] - size[0]))
                continue
            rot = d.geom_xmat[g].reshape(3, 3)
            corners = np.array([[sx, sy, -1.0] for sx in (-1, 1) for sy in (-1, 1)]) * size
            lowest = min(lowest, float(np.min(d.geom_xpos[g][2] + corners @ rot[2])))
        return lowest

    def sole_tilt(self, d: mujoco.MjData) -> np.ndarray:
        """Angle between each sole's normal and the vertical [rad], (2,)."""
        out = np.empty(2)
        for k, side in enumerate(_SIDES):
            zz = d.site_xmat[self.ix.sole_site[side]][8]
            out[k] = math.acos(min(1.0, max(-1.0, zz)))
        return out

    def contacts(self, d: mujoco.MjData) -> FootContact:
        """Foot forces, centres of pressure and FSR loads from the contact sensors.

        Each sole's ``netforce`` contact sensor gives the net sole-floor force and the
        force-weighted centroid of the contact points, which on the flat floor is the foot's
        centre of pressure.
        """
        if _kernels is not None:  # the same floats, compiled (naogait.native)
            arr = np.empty(23)
            flags = _kernels.foot_contacts(arr, d.sensordata, d.site_xpos, d.site_xmat,
                                           self._kernel_layout, self._kernel_pinv)  # fmt: skip
            if flags is not None:
                arr.setflags(write=False)
                return _foot_contact(arr, *flags)
        ix = self.ix
        sd = d.sensordata.tolist()
        nan = math.nan
        # [force (2), cop_world (2 x 3), cop_in_sole (2 x 2), fsr (8), zmp (3)], one array
        out = [0.0, 0.0, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan,
               0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, nan, nan, nan]
        site_xpos, site_xmat = d.site_xpos, d.site_xmat
        for k in range(2):
            a = ix.sole_contact_adr[k]
            found, _, _, f_z, cx, cy, cz = sd[a:a + 7]
            fz = abs(f_z)
            if found <= 0.0 or fz <= 1e-6:
                continue
            out[k] = fz
            out[2 + 3 * k: 5 + 3 * k] = cx, cy, cz
            site = self.sole_sites[k]
            px, py, pz = site_xpos[site].tolist()
            r = site_xmat[site].tolist()
            dx, dy, dz = cx - px, cy - py, cz - pz
            lx = r[0] * dx + r[3] * dy + r[6] * dz  # R^T (cop - p): sole-frame x
            ly = r[1] * dx + r[4] * dy + r[7] * dz
            out[8 + 2 * k: 10 + 2 * k] = lx, ly
            # max(0, fz [1 x y] pinv row) per FSR, written out (max(0.0, v) is v if v > 0.0
            # else 0.0, a NaN included); their sum left to right, as sum() adds floats in 3.11
            (a0, a1, a2), (b0, b1, b2), (c0, c1, c2), (e0, e1, e2) = self._fsr_pinv[k]
            s0 = fz * (a0 + a1 * lx + a2 * ly)
            s0 = s0 if s0 > 0.0 else 0.0
            s1 = fz * (b0 + b1 * lx + b2 * ly)
            s1 = s1 if s1 > 0.0 else 0.0
            s2 = fz * (c0 + c1 * lx + c2 * ly)
            s2 = s2 if s2 > 0.0 else 0.0
            s3 = fz * (e0 + e1 * lx + e2 * ly)
            s3 = s3 if s3 > 0.0 else 0.0
            total = s0 + s1 + s2 + s3
            scale = fz / total if total > 0.0 else 0.0
            out[12 + 4 * k: 16 + 4 * k] = s0 * scale, s1 * scale, s2 * scale, s3 * scale
        total = out[0] + out[1]
        if total > 1e-6:  # the force-weighted mean of the feet's CoPs (a foot off: weight 0)
            wl, wr = out[0] / total, out[1] / total
            if wl and wr:
                out[20:23] = (out[2] * wl + out[5] * wr, out[3] * wl + out[6] * wr,
                              out[4] * wl + out[7] * wr)
            elif wl:
                out[20:23] = (out[2] * wl + 0.0, out[3] * wl + 0.0, out[4] * wl + 0.0)
            else:
                out[20:23] = (0.0 + out[5] * wr, 0.0 + out[6] * wr, 0.0 + out[7] * wr)
        n_soles = sd[ix.sole_contact_adr[0]] + sd[ix.sole_contact_adr[1]]
        arr = np.array(out)  # the fields are views of it: fresh each call, never written again
        arr.setflags(write=False)
        return _foot_contact(arr, sd[ix.robot_floor_adr] > n_soles,
                             sd[ix.ball_contact_adr] > 0.0)  # fmt: skip


def _foot_contact(arr: np.ndarray, other_contact: bool, ball_contact: bool) -> FootContact:
    """The contact whose array fields are views of the read-only 23 floats ``arr``."""
    # the frozen record's fields set at once (its __init__ sets each by object.__setattr__)
    contact = _new(FootContact)
    _set(contact, "__dict__", {
        "force": arr[0:2], "cop_world": arr[2:8].reshape(2, 3),
        "cop_in_sole": arr[8:12].reshape(2, 2), "fsr": arr[12:20], "zmp_world": arr[20:23],
        "other_contact": other_contact, "ball_contact": ball_contact})  # fmt: skip
    return contact


_new, _set = object.__new__, object.__setattr__


def _joint_groups(motor: list[int], play: list[int]) -> tuple[slice, np.ndarray] | None:
    """The qpos span and group starts that make ``add.reduceat`` the joint output angles.

    When the joints' hinges fill one run of qpos in NAOqi order, each joint's motor hinge
    followed by its play hinge (``play`` -1 without one), as the builder lays them out,
    ``np.add.reduceat(qpos[span], starts)`` is per joint the motor angle alone or
    ``motor + play``: the same sums as ``qpos[motor]`` with ``qpos[play]`` added, and a
    one-element group is the element itself (a -0.0 stays -0.0). None for any other layout.
    """
    if not motor:
        return None
    lo = pos = motor[0]
    starts = []
    for m, p in zip(motor, play, strict=True):
        if m != pos:
            return None
        starts.append(pos - lo)
        pos += 1
        if p >= 0:
            if p != pos:
                return None
            pos += 1
    return slice(lo, pos), np.array(starts, dtype=np.intp)


_add_reduceat = np.add.reduceat


def _slice_runs(rows: list[int], cols: list[int]) -> list[tuple[slice, slice]] | None:
    """``rows`` and ``cols`` as runs of (rows slice, cols slice) of equal steps, or None.

    Each run is consecutive ``rows`` (step 1) against ``cols`` of one constant positive step,
    so ``a[r] += b[c]`` over the runs is ``a[rows] += b[cols]`` element by element. None when
    the pairs split into more than 4 runs (fancy indexing is then as cheap).
    """
    runs: list[tuple[slice, slice]] = []
    k = 0
    while k < len(rows):
        j = k + 1
        step = cols[j] - cols[k] if j < len(rows) else 1
        while (j < len(rows) and rows[j] == rows[j - 1] + 1 and step > 0
               and cols[j] - cols[j - 1] == step):
            j += 1
        if j == k + 1:
            step = 1
        runs.append((slice(rows[k], rows[j - 1] + 1), slice(cols[k], cols[j - 1] + 1, step)))
        k = j
    return runs if len(runs) <= 4 else None


def rotation_tilt(rotation: np.ndarray) -> float:
    """Angle between a frame's z axis and the world vertical [rad]."""
    return math.acos(min(1.0, max(-1.0, float(rotation[2, 2]))))


