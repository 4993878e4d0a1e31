"""The NAO model: its description (:mod:`naogait.model.description`) and its kinematics.

:class:`NaoModel` is the :class:`~naogait.model.description.NaoDescription` of the robot with
the two shortcuts of the public API, :meth:`NaoModel.forward_kinematics` (thesis 3.5) and
:meth:`NaoModel.inverse_kinematics` (thesis 3.6). The kinematics modules need only the
description, so the imports run one way: description <- kinematics, ik <- nao.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from naogait.model.description import (
    DEFAULT_DATA_FILE,
    FSR_NAMES,
    LINK_NAMES,
    FootSpec,
    ImuSpec,
    JointSpec,
    LinkSpec,
    NaoDescription,
)
from naogait.model.ik import IKResult, inverse_kinematics
from naogait.model.kinematics import ForwardKinematics, forward_kinematics

__all__ = ["DEFAULT_DATA_FILE", "FSR_NAMES", "LINK_NAMES", "FootSpec", "ImuSpec", "JointSpec",
           "LinkSpec", "NaoModel"]


class NaoModel(NaoDescription):
    """The NAO H25 model: the description of the data file and its kinematics.

    Build with :meth:`default` (the shipped V5 table) or :meth:`from_file`. The kinematics
    methods are thin wrappers over :mod:`naogait.model.kinematics` and
    :mod:`naogait.model.ik`.
    """

    def forward_kinematics(self, q: Mapping[str, float] | np.ndarray | None = None,
                           support: str = "left") -> ForwardKinematics:
        """Forward kinematics (thesis 3.5); see :func:`naogait.model.kinematics.forward_kinematics`."""  # noqa: E501
        return forward_kinematics(self, q, support=support)

    def inverse_kinematics(self, support: str, com: np.ndarray, swing_sole: np.ndarray,
                           torso_rp: tuple[float, float] | np.ndarray = (0.0, 0.0),
                           **kwargs: Any) -> IKResult:
        """Three-stage leg IK (thesis 3.6); see :func:`naogait.model.ik.inverse_kinematics`."""
        return inverse_kinematics(self, support=support, com=com, swing_sole=swing_sole,
                                  torso_rp=torso_rp, **kwargs)  # fmt: skip

