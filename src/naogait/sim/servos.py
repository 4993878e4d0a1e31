"""The joint servos of the simulated NAO: command delay line and servo law.

A :class:`~naogait.signals.JointCommand` reaches the motors in three steps:

1. :meth:`naogait.sim.plant.Plant.apply` passes it through the command policy
   (:mod:`naogait.command_safety`: hold a non-finite command, clip to the joint limits, limit
   the step per cycle, clip stiffness to [0, 1]), the same as the LoLA client's;
2. :meth:`Servos.send`: an accepted command waits in the command delay line until the physics
   step it is due at (``command_delay`` of :class:`~naogait.sim.gap.LagConfig`);
3. :meth:`Servos.control`, once per physics step: the newest due command becomes the set
   point, and the servo law

       tau = clip(k (q_cmd - q_fb), -s tau_max, s tau_max)

   sets the motor torques (``d.ctrl``) from the set point ``q_cmd`` and the regulated angles
   ``q_fb``: the joint output angles (motor angle plus gear play, what the encoders measure)
   or the motor angles (``ServoConfig.feedback``). ``s`` is the commanded stiffness,
   ``tau_max`` the joint's torque limit and ``k`` the joint's gain (or ``s k`` with
   ``gain_follows_stiffness``); see :class:`~naogait.sim.gap.ServoConfig` and
   :func:`naogait.sim.motors.servo_law`. The back-EMF damping acts through the joints'
   MuJoCo damping.
"""

from __future__ import annotations

from collections import deque

import mujoco
import numpy as np

from naogait.errors import InvalidInput
from naogait.model.joints import JOINT_NAMES
from naogait.model.postures import WALKING_STIFFNESS
from naogait.signals import JointCommand
from naogait.sim.gap import ServoConfig
from naogait.sim.motors import servo_law
from naogait.sim.sensors import NaoIndex

# The ufunc np.clip ends in, without its Python-level argument handling (same result, NaN
# and signed zeros included). Private on purpose: the public spellings cost more per call on
# these (26,) / (78,) vectors (numpy 2.4: np.clip(..., out=) ~1.6 us more, its wrapper;
# np.minimum(np.maximum(x, lo, out=buf), hi, out=buf) ~0.35 us more, two ufunc calls), and
# this runs once per physics step (servo law) or per cycle (command policy). np.clip is the
# fallback where the private module is absent: the same values.
try:
    from numpy._core.umath import clip as _clip
except ImportError:  # pragma: no cover - another numpy layout
    _clip = np.clip

#: Stiffness the servos hold before the first command arrives, in NAOqi order: the walking
#: stiffness (:data:`naogait.model.postures.WALKING_STIFFNESS`, thesis 3.4.2).
DEFAULT_STIFFNESS = np.array([WALKING_STIFFNESS[n] for n in JOINT_NAMES])


class Servos:
    """The position servos of the actuated joints, with their command delay line.

    Args:
        m: The compiled model; its actuators must be the joint servos in NAOqi order.
        index: Ids and addresses of ``m``.
        config: Gain and stiffness law.
        delay_steps: Length of the command delay line [physics steps].

    Attributes:
        target: Set point in force, NAOqi order [rad], (26,).

    Raises:
        InvalidInput: the model's actuators are not the joint servos in NAOqi order.
    """

    def __init__(self, m: mujoco.MjModel, index: NaoIndex, config: ServoConfig,
                 delay_steps: int) -> None:
        ix = index
        n_act = len(ix.actuated)
        if not np.array_equal(ix.actuator_id, np.arange(n_act)) or m.nu != n_act:
            raise InvalidInput("model actuators must be the joint servos, in NAOqi order")
        self._actuated = ix.actuated
        self._kp = np.array([servo_law(config, JOINT_NAMES[i]).kp for i in ix.actuated])
        self._gain_scaling = config.gain_follows_stiffness
        self._torque_limit = ix.torque_limit
        self._err = np.zeros(n_act)
        self._q_out = np.zeros(n_act)
        # q_fb (actuated joints) = selector @ qpos: the motor angle, plus the play angle when
        # the board regulates the output
        self._output_selector = np.zeros((n_act, m.nq))
        self._output_selector[np.arange(n_act), ix.motor_qadr[ix.actuated]] = 1.0
        if config.feedback == "output":
            play_rows = np.nonzero(ix.has_play[ix.actuated])[0]
            self._output_selector[play_rows, ix.play_qadr[ix.actuated][play_rows]] = 1.0
        self._delay_steps = delay_steps
        self._queue: deque[tuple[int, np.ndarray, np.ndarray]] = deque()

    def reset(self, positions: np.ndarray, stiffness: np.ndarray) -> None:
        """Empty the delay line and hold ``positions`` [rad] at ``stiffness``, both (26,)."""
        self._set(positions, stiffness)
        self._queue = deque()

    def send(self, step: int, command: JointCommand) -> None:
        """Put ``command``, sent at physics step ``step``, in the delay line.

        It becomes the set point ``delay_steps`` physics steps later.
        """
        self._queue.append((step + self._delay_steps, command.positions, command.stiffness))

    def control(self, step: int, qpos: np.ndarray, ctrl: np.ndarray) -> None:
        """The servo law at physics step ``step``: motor torques into ``ctrl`` [N m].

        Args:
            step: Physics step counter since reset.
            qpos: ``mjData.qpos`` (the joint output angles are read from it).
            ctrl: ``mjData.ctrl``, written.
        """
        queue = self._queue
        if queue and queue[0][0] <= step:
            while queue and queue[0][0] <= step:
                _, pos, stiff = queue.popleft()
            self._set(pos, stiff)
        # q_fb = selector @ qpos; tau = clip(k (q_cmd - q_fb), -s tau_max, s tau_max), in place
        q_out, err = self._q_out, self._err
        np.dot(self._output_selector, qpos, out=q_out)
        np.subtract(self._target_act, q_out, out=err)
        np.multiply(err, self._kp_act, out=err)
        _clip(err, self._neg_limit_act, self._limit_act, out=ctrl)

    def _set(self, positions: np.ndarray, stiffness: np.ndarray) -> None:
        """New set points: target angles and per-joint gain and torque limit."""
        act = self._actuated
        self.target = positions
        s = stiffness[act]
        self._target_act = positions[act].copy()
        self._limit_act = s * self._torque_limit
        self._neg_limit_act = -self._limit_act
        self._kp_act = self._kp * s if self._gain_scaling else self._kp
