"""Linear inverted pendulum helpers for the balance controllers (thesis 5.4, 2.5).

Frontal-plane LIPM with a fixed base: ``u_dd = k^2 u`` with ``k = sqrt(g / z)``, where ``u`` is
the CoM's horizontal distance from the pendulum base [m] and ``z`` the constant CoM height [m].

    u(t)   = u_0 cosh(k t) + (u_d0 / k) sinh(k t)                         (thesis 5.12)
    u_d(t) = u_0 k sinh(k t) + u_d0 cosh(k t)                              (thesis 5.13)
    E      = (u_d^2 - k^2 u^2) / 2    orbital energy [m^2/s^2], constant   (thesis 5.11)

With the time origin at the apex (``u_d = 0``) the orbit is ``u = u_apex cosh(k t)`` (5.14,
5.15); the apex phase of a state is found with (5.16)-(5.17). The energy of the same state
relative to a second base at distance ``S`` along ``u`` is (5.18); the instant at which it
reaches a target ``E_t`` is (5.19). Errata: (5.16)-(5.19) hold with ``k = sqrt(g/z)``;
``atanh`` needs ``|u_d / (k u)| < 1`` and ``acosh`` an argument >= 1. These functions report
the domain violations (``None``) and leave the decision to the caller (``step_timing``).

All functions are pure, scalar and cheap (they run every control cycle).
"""

from __future__ import annotations

import math

from naogait.errors import InvalidInput
from naogait.physics import GRAVITY


def pendulum_rate(com_height: float, gravity: float = GRAVITY) -> float:
    """LIPM rate ``k = sqrt(g / z)`` [1/s] (thesis 5.12).

    Args:
        com_height: CoM height z above the pendulum base [m], > 0.
        gravity: g [m/s^2].
    """
    return math.sqrt(gravity / com_height)


def orbital_energy(position: float, velocity: float, k: float) -> float:
    """Orbital energy ``E = (u_d^2 - k^2 u^2) / 2`` [m^2/s^2] (thesis 5.11).

    Args:
        position: CoM distance u from the pendulum base [m].
        velocity: CoM velocity u_d [m/s].
        k: LIPM rate sqrt(g/z) [1/s].
    """
    return 0.5 * (velocity * velocity - k * k * position * position)


def energy_relative_to(position: float, velocity: float, k: float, base: float) -> float:
    """Orbital energy relative to a base at ``base`` [m] on the same axis (thesis 5.18).

    ``E_sw = (u_d^2 - k^2 (u - S)^2) / 2`` [m^2/s^2].
    """
    d = position - base
    return 0.5 * (velocity * velocity - k * k * d * d)


def lipm_state(position: float, velocity: float, k: float, t: float) -> tuple[float, float]:
    """State of the fixed-base LIPM after ``t`` seconds (thesis 5.12-5.13).

    Returns:
        ``(u(t), u_d(t))`` [m, m/s].
    """
    c, s = math.cosh(k * t), math.sinh(k * t)
    return position * c + velocity / k * s, position * k * s + velocity * c


def apex_phase(position: float, velocity: float, k: float) -> tuple[float, float] | None:
    """Time since the apex and apex distance of an oscillating orbit (thesis 5.16-5.17).

    ``t_n = atanh(u_d / (k u)) / k`` [s] (negative before the apex) and
    ``u_apex = u / cosh(k t_n)`` [m].

    Args:
        position: CoM distance u from the base [m].
        velocity: CoM velocity u_d [m/s].
        k: LIPM rate [1/s].

    Returns:
        ``(t_n, u_apex)``, or ``None`` when the state has no apex (``u <= 0`` or
        ``|u_d| >= k u``: the ``atanh`` domain of the errata).
    """
    if not position > 0.0:
        return None
    ratio = velocity / (k * position)
    if not abs(ratio) < 1.0:
        return None
    t_n = math.atanh(ratio) / k
    return t_n, position / math.cosh(k * t_n)


def apex_exchange_time(apex: float, k: float, step_length: float,
                       target_energy: float) -> float | None:
    """Time after the apex at which the energy relative to the next base is ``E_t`` (5.19).

    ``t_s = acosh((2 E_t + k^2 (S^2 + u_apex^2)) / (2 u_apex k^2 S)) / k`` [s], the root after
    the apex (the energy relative to the next base is even in time about the apex).

    Args:
        apex: Apex distance u_apex from the current base [m], > 0.
        k: LIPM rate [1/s].
        step_length: Distance S from the current to the next base along u [m], > 0.
        target_energy: Target orbital energy E_t relative to the next base [m^2/s^2].

    Returns:
        ``t_s`` [s] >= 0, or ``None`` when the ``acosh`` argument is below 1 (the energy
        relative to the next base exceeds ``E_t`` all along this orbit).
    """
    arg = (2.0 * target_energy + k * k * (step_length * step_length + apex * apex)) / (
        2.0 * apex * k * k * step_length)
    if not arg >= 1.0:
        return None
    return math.acosh(arg) / k


def crossing_position(position: float, velocity: float, k: float, step_length: float,
                      target_energy: float) -> float:
    """CoM distance u* from the current base at which the energy relative to the next base is E_t.

    From (5.11) and (5.18): ``E_sw = E - k^2 S^2 / 2 + k^2 S u``, with E the (constant) energy
    relative to the current base, so ``E_sw = E_t`` at ``u* = (E_t - E) / (k^2 S) + S / 2`` [m].
    This is the same condition as (5.19), written without the apex, so it also holds for
    states that have no apex.
    """
    energy = orbital_energy(position, velocity, k)
    return (target_energy - energy) / (k * k * step_length) + 0.5 * step_length


def time_to_reach(position: float, velocity: float, k: float, target: float) -> float | None:
    """Time [s] until the fixed-base LIPM reaches ``u = target`` for the last time.

    Writes (5.12) as ``u(t) = A e^{kt} + B e^{-kt}`` with ``A = (u + u_d/k)/2`` and
    ``B = (u - u_d/k)/2`` and takes the larger root of ``A x^2 - target x + B = 0``,
    ``x = e^{kt}``. The result is negative when that crossing lies in the past.

    Returns:
        The time, or ``None`` when the orbit never reaches ``target`` (``A <= 0``: the CoM
        runs away from it, or the discriminant is negative).
    """
    a = 0.5 * (position + velocity / k)
    b = 0.5 * (position - velocity / k)
    if not a > 0.0:
        return None
    disc = target * target - 4.0 * a * b
    if disc < 0.0:
        return None
    x = (target + math.sqrt(disc)) / (2.0 * a)
    if not x > 0.0:
        return None
    return math.log(x) / k


def nominal_exchange_state(step_duration: float, ankle_distance: float,
                           k: float) -> tuple[float, float]:
    """CoM state at the support exchange of the undisturbed periodic lateral gait.

    The MPC puts the ZMP on the ankle projections, alternating between two ankles
    ``ankle_distance`` apart with no double support (errata, chapter 4). The periodic LIPM
    orbit about each ankle is symmetric about its apex at mid-step, so the exchange is at the
    midpoint between the ankles with inward speed ``(w/2) k tanh(k T_s / 2)``:

        u_ankle = w / 2,   u_d = (w / 2) k tanh(k T_s / 2)

    Args:
        step_duration: Scheduled step duration T_s [s].
        ankle_distance: Lateral ankle-to-ankle distance w of the step [m].
        k: LIPM rate [1/s].

    Returns:
        ``(distance from the support ankle toward the next one [m], inward velocity [m/s])``.
    """
    half = 0.5 * ankle_distance
    return half, half * k * math.tanh(0.5 * k * step_duration)


def nominal_target_energy(step_duration: float, ankle_distance: float, edge_offset: float,
                          com_height: float, gravity: float = GRAVITY) -> float:
    """Target orbital energy E_t of the step-timing controller from the nominal gait (5.18).

    The energy, relative to the next pendulum base, of the undisturbed CoM state at the
    scheduled exchange (:func:`nominal_exchange_state`), with the pendulum bases at the outer
    sole edges (thesis 5.4, errata): the next base lies ``S = w + 2 e`` from the current one
    and the exchange state is ``u = e + w/2`` from the current base, so

        E_t = ((w/2)^2 k^2 tanh^2(k T_s / 2) - k^2 (e + w/2)^2) / 2              [m^2/s^2]

    The undisturbed walk then meets ``E_t`` exactly at its scheduled exchange.

    Args:
        step_duration: Scheduled step duration T_s [s] (250 ms in the thesis' gait, 6.2).
        ankle_distance: Lateral ankle-to-ankle distance w [m] (about 0.10 m, the hip width).
        edge_offset: Lateral distance e from an ankle to its sole's outer edge [m].
        com_height: CoM height z of the MPC [m] (0.26 m, thesis Table 4.1).
        gravity: g [m/s^2].

    Raises:
        InvalidInput: a non-finite argument, a non-positive duration, height or gravity, or
            a negative distance.
    """
    for name, value, positive in (("step_duration", step_duration, True),
                                  ("ankle_distance", ankle_distance, False),
                                  ("edge_offset", edge_offset, False),
                                  ("com_height", com_height, True),
                                  ("gravity", gravity, True)):  # fmt: skip
        if not (math.isfinite(value) and (value > 0.0 if positive else value >= 0.0)):
            bound = "> 0" if positive else ">= 0"
            raise InvalidInput(f"{name} must be finite and {bound}, got {value!r}")
    k = pendulum_rate(com_height, gravity)
    u_ankle, velocity = nominal_exchange_state(step_duration, ankle_distance, k)
    step_length = ankle_distance + 2.0 * edge_offset
    return energy_relative_to(edge_offset + u_ankle, velocity, k, step_length)
