"""What a trial is: its controller configuration, its specification and its record.

A trial is described by a :class:`TrialSpec` (a small frozen dataclass: experiment section,
trial kind, seed, controller configuration and parameters), run by a trial function
``trial(spec) -> dict`` (:func:`naogait.experiments.campaign.run_trial` for the simulator),
and kept with its outcome as a :class:`TrialRecord`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from naogait.errors import InvalidInput

__all__ = ["CONTROLLERS", "CONTROLLER_NAMES", "MAP_CONTROLLERS", "ParamValue", "TrialRecord",
           "TrialSpec"]

#: Controller configurations of the thesis' chapter 6: the open-loop pattern generator; with
#: the angular-momentum controller (5.3); with angular-momentum and step-timing control (5.4).
CONTROLLERS: tuple[str, ...] = ("open_loop", "am", "am_timing")

#: The push-recovery map's configurations, every one a trial may name: the thesis' three
#: and, beyond the thesis, AM + timing with the capture-point step adjustment
#: (:mod:`naogait.balance.step_adjustment`), and the engine's own defaults (every addition
#: beyond the thesis on, the engine's swing with its catching step).
MAP_CONTROLLERS: tuple[str, ...] = (*CONTROLLERS, "am_timing_step", "defaults")

#: Readable names of the controller configurations (tables, figures, claims).
CONTROLLER_NAMES: dict[str, str] = {
    "open_loop": "open loop",
    "am": "AM",
    "am_timing": "AM + timing",
    "am_timing_step": "AM + timing + step",
    "defaults": "engine defaults",
}

ParamValue = float | int | str | bool | tuple


@dataclass(frozen=True)
class TrialSpec:
    """One seeded trial of an experiment.

    Attributes:
        experiment: Report section the trial belongs to (``"6.2"``, ``"6.3.1"``, ``"map"``).
        kind: Trial function to run (a key of ``naogait.experiments.trials.TRIALS``).
        seed: Seed of the simulation (reality-gap draws, noise) [-].
        controller: One of :data:`MAP_CONTROLLERS`.
        params: Sorted ``(name, value)`` pairs, values in SI units (see :meth:`make`).
    """

    experiment: str
    kind: str
    seed: int
    controller: str
    params: tuple[tuple[str, ParamValue], ...] = ()

    def __post_init__(self) -> None:
        if self.controller not in MAP_CONTROLLERS:
            raise InvalidInput(f"controller must be one of {MAP_CONTROLLERS}, got "
                               f"{self.controller!r}")  # fmt: skip
        if not isinstance(self.seed, int) or isinstance(self.seed, bool) or self.seed < 0:
            raise InvalidInput(f"seed must be a non-negative int, got {self.seed!r}")
        names = [name for name, _ in self.params]
        if len(set(names)) != len(names):
            raise InvalidInput(f"params must have unique names, got {names}")
        object.__setattr__(self, "params", tuple(sorted(self.params)))

    @classmethod
    def make(cls, experiment: str, kind: str, seed: int, controller: str,
             **params: ParamValue) -> TrialSpec:  # fmt: skip
        """Build a spec with keyword parameters (``impulse=2.0, direction=90.0``)."""
        return cls(experiment, kind, seed, controller, tuple(params.items()))

    def param(self, name: str, default: Any = ...) -> Any:
        """Value of a parameter.

        Raises:
            InvalidInput: The parameter is missing and no default is given.
        """
        for key, value in self.params:
            if key == name:
                return value
        if default is ...:
            raise InvalidInput(f"trial {self.label}: missing parameter {name!r}")
        return default

    @property
    def label(self) -> str:
        """Short readable label: ``6.2/walk/am/seed0(step=0.02,...)``."""
        args = ",".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}"
                        for k, v in self.params)  # fmt: skip
        return f"{self.experiment}/{self.kind}/{self.controller}/seed{self.seed}({args})"

    def as_dict(self) -> dict[str, Any]:
        """Plain JSON-able form."""
        return {"experiment": self.experiment, "kind": self.kind, "seed": self.seed,
                "controller": self.controller, "params": dict(self.params)}  # fmt: skip



@dataclass(frozen=True)
class TrialRecord:
    """A spec with its outcome.

    Attributes:
        spec: The trial.
        result: The trial function's result (empty if it raised).
        error: ``"Type: message"`` and the traceback if the trial raised, else None.
    """

    spec: TrialSpec
    result: Mapping[str, Any] = field(default_factory=dict)
    error: str | None = None

    @property
    def ok(self) -> bool:
        """True if the trial ran to the end (whether or not the robot fell)."""
        return self.error is None
