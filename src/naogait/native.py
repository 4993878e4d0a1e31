"""The compiled kernels of :mod:`naogait._kernels`, when they are built and allowed.

``naogait._kernels`` is an optional C extension (``setup.py``) with bit-identical
transcriptions of pure-Python float code. In the engine:

- the leg forward kinematics (:func:`naogait.model.kinematics._nao_leg_chain`), the usual case
  of the IK's closed form (:func:`naogait.model.ik_geometry.solve_legs`) and cycle
  (:meth:`naogait.model.ik.LegIK.step`);
- the attitude estimator's cycle (:meth:`naogait.balance.attitude.AttitudeEstimator.step_rows`);
- the angular-momentum and the step-timing controllers' usual cycles
  (:meth:`naogait.balance.angular_momentum.AngularMomentumController.step_values`,
  :meth:`naogait.balance.step_timing.StepTimingController.step`) and the capture point's
  arithmetic (:meth:`naogait.balance.capture_point.CapturePointEstimator.update_from_legs`);
- the swing curve's evaluation and pose (:mod:`naogait.walk.swing`), the footstep planner's
  landing and footstep region (:mod:`naogait.walk.landing`, :mod:`naogait.walk.reach`), the
  ZMP reference's samples (:mod:`naogait.walk.zmp_reference`) and the compliance
  feed-forward (:meth:`naogait.walk.compliance.ComplianceCompensator.compensate`);
- the command policy's quick check (:class:`naogait.command_safety.CommandSafety`);
- the small matrix products of the swing sole's tilt
  (:class:`naogait.engine.stages.joints.SwingLevellingStage`), the attitude's carry-over at a
  support exchange and the encoder odometry's step (:mod:`naogait.walk.odometry`), and the
  CoM MPC's cycle with its dot product (:meth:`naogait.walk.com_mpc.CoMMpc.advance`).

In the simulator, the foot contacts and the usual case of the sensor path's readings
(:mod:`naogait.sim.sensors`, :mod:`naogait.sim.sensor_path`). The
Python functions stay the reference and the fallback:
:data:`kernels` is ``None`` when the extension was not built (no C compiler or Python headers
at install time) or when the environment sets ``NAOGAIT_PURE_PYTHON`` to anything but ``""`` or
``"0"`` (read once, at import), and every caller then runs its Python function. Both paths give
the same numbers bit for bit (tested), so the choice changes only the speed. The matrix
products and the MPC's dot product are the one qualification: their Python paths are numpy's,
whose rounding is its BLAS's; the kernels round as OpenBLAS does on x86-64 with FMA (each
entry fused multiply-adds from zero; the dot in 16 fused lanes), which is numpy's rounding
there and within a few ulps of it elsewhere.
"""

from __future__ import annotations

import os
from types import ModuleType

__all__ = ["PURE_PYTHON_VARIABLE", "kernels", "load_kernels"]

#: The environment variable that turns the compiled kernels off.
PURE_PYTHON_VARIABLE = "NAOGAIT_PURE_PYTHON"


def load_kernels(environ: os._Environ[str] | dict[str, str] | None = None) -> ModuleType | None:
    """``naogait._kernels``, or ``None`` if it is not built or turned off.

    Args:
        environ: The environment to read :data:`PURE_PYTHON_VARIABLE` from (``os.environ``
            when ``None``).
    """
    env = os.environ if environ is None else environ
    if env.get(PURE_PYTHON_VARIABLE, "") not in ("", "0"):
        return None
    try:
        from naogait import _kernels
    except ImportError:
        return None
    return _kernels


#: The compiled kernels this process uses, or ``None`` (pure Python).
kernels: ModuleType | None = load_kernels()
