"""The frames of one robot description: each body's NAO axes, the soles', the sensors'.

The simulator works in the NAO link convention (x forward, y left, z up in the zero pose;
``model/data/nao_h25_v5.json``, ``shared/nao/README.md``): shapes are written in the links'
NAO axes, the sole shapes in the sole frame, and the IMU reads along the torso's axes. A
MuJoCo body need not have those axes (a URDF exported from a CAD tool often gives each link
its joint axis as z). :class:`RobotFrames` holds, for one description, each body's NAO axes
and where the soles and the sensors sit; :class:`BodyAxes` maps what is given in a set of
axes ``a`` with the same origin as the body ``b`` into the body frame,

    ``p_b = R_ba p_a``,  ``q_b = q(R_ba) * q_a``,

for positions, capsule end points, camera axes and orientations (``q`` a unit quaternion,
``*`` the quaternion product). When ``R_ba`` is the identity nothing is computed, so the
data-file model (:func:`naogait.sim.builder.build_spec`) gets exactly the values it is written
with.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import mujoco
import numpy as np

__all__ = ["BodyAxes", "FramePose", "RobotFrames", "matrix_quat"]


@dataclass(frozen=True)
class FramePose:
    """A frame fixed in a body: ``p_body = position + rotation p_frame``.

    Attributes:
        position: The frame's origin in the body [m], (3,).
        rotation: ``R_body_frame``, the frame's axes in body coordinates (3x3).
    """

    position: np.ndarray
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))


@dataclass(frozen=True)
class RobotFrames:
    """Where the links' NAO axes, the soles and the sensors sit on the bodies of one description.

    Attributes:
        link_body: Aldebaran link name -> MuJoCo body name.
        nao_axes: MuJoCo body name -> ``R_body_nao`` (3x3), for every robot body: the axes of
            the NAO link convention (x forward, y left, z up in the zero pose) in the body's
            coordinates, ``p_body = R_body_nao p_nao``; the identity when the body has the NAO
            axes.
        sole: Side -> the sole frame (x forward, z up, origin on the sole plane) in its foot
            body.
        fsr: FSR site name (:data:`~naogait.sim.builder.FSR_SITES`) -> position in its foot
            body [m].
        accelerometer: The accelerometer in the torso body; its axes are the sensor's.
        gyrometer: The gyrometer in the torso body; its axes are the sensor's.
    """

    link_body: Mapping[str, str]
    nao_axes: Mapping[str, np.ndarray]
    sole: Mapping[str, FramePose]
    fsr: Mapping[str, np.ndarray]
    accelerometer: FramePose
    gyrometer: FramePose

    def link_axes(self, link: str) -> np.ndarray:
        """``R_body_nao`` of the body of the Aldebaran link ``link`` (3x3)."""
        return self.nao_axes[self.link_body[link]]


def matrix_quat(rotation: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix, (4,)."""
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(rotation, dtype=float).reshape(-1))
    return quat


class BodyAxes:
    """A body and the axes ``a`` its shapes are given in: ``R_ba``, the axes in the body frame.

    Args:
        body: The MuJoCo body.
        rotation: ``R_ba`` (3x3): columns are the axes ``a`` in body coordinates.
    """

    def __init__(self, body: mujoco.MjsBody, rotation: np.ndarray) -> None:
        self.body = body
        rot = np.asarray(rotation, dtype=float)
        self._rot = None if np.array_equal(rot, np.eye(3)) else rot
        self._quat = None if self._rot is None else matrix_quat(rot)

    def local(self, p_b) -> np.ndarray:
        """``p_a = R_ba^T p_b`` [m], (3,)."""
        p_b = np.asarray(p_b, dtype=float)
        return p_b if self._rot is None else self._rot.T @ p_b

    def _placed(self, kwargs: dict) -> dict:
        """``kwargs`` with ``pos``, ``fromto``, ``xyaxes`` or ``quat`` in the body frame."""
        if self._rot is None:
            return kwargs
        rot = self._rot
        out = dict(kwargs)
        if "pos" in out:
            out["pos"] = (rot @ np.asarray(out["pos"], dtype=float)).tolist()
        if "fromto" in out:  # the end points give the orientation
            ends = np.asarray(out["fromto"], dtype=float).reshape(2, 3)
            out["fromto"] = (ends @ rot.T).reshape(-1).tolist()
        elif "xyaxes" in out:
            axes = np.asarray(out["xyaxes"], dtype=float).reshape(2, 3)
            out["xyaxes"] = (axes @ rot.T).reshape(-1).tolist()
        else:
            quat = np.empty(4)
            mujoco.mju_mulQuat(quat, self._quat,
                               np.asarray(out.get("quat", (1.0, 0.0, 0.0, 0.0)), dtype=float))
            out["quat"] = quat.tolist()
        return out

    def add_geom(self, **kwargs) -> mujoco.MjsGeom:
        """``body.add_geom`` with the placement given in the axes ``a``."""
        return self.body.add_geom(**self._placed(kwargs))

    def add_frame_site(self, position, **kwargs) -> mujoco.MjsSite:
        """``body.add_site``: a site with the axes ``a`` at ``position`` (body coordinates) [m]."""
        if self._quat is not None:
            kwargs["quat"] = self._quat.tolist()
        return self.body.add_site(pos=list(position), **kwargs)

    def add_camera(self, **kwargs) -> mujoco.MjsCamera:
        """``body.add_camera`` with ``pos`` and ``xyaxes`` given in the axes ``a``."""
        return self.body.add_camera(**self._placed(kwargs))
