"""A stage of the control cycle: what it requires, uses and provides on the per-cycle record.

The engine's cycle is a sequence of stages that communicate only through one record, an
object with one attribute (*field*) per value a stage hands to another (B-Human's
representations). Each stage declares, by field name:

- ``requires``: fields it reads that are provided earlier **in this cycle**; it runs after
  their providers.
- ``uses``: fields it reads whose value of the **last cycle** is the one it needs; it runs
  before their providers, so it always sees last cycle's value (before the first cycle: the
  initial value the provider's :meth:`Stage.reset` set). This is how a controller downstream
  reaches a stage upstream, one cycle later, without a cycle in the graph.
- ``provides``: fields it writes, each of them at every :meth:`Stage.update`. A field has
  exactly one provider; a feature switch chooses the provider (e.g. the heading hold, or a
  :class:`StandIn` with a turn correction of 0 when it is off).

Stages never write into each other: what a controller changes (a CoM shift, a step delay, a
turn correction) is a field that the stage owning the state reads and applies itself. A
component that acts at two points of the cycle is wrapped by two stages, the one owner of
its state: the phase scheduler (``schedule``, then ``schedule_preview`` after the
controllers) and the CoM MPC (``mpc_state``, then ``com_mpc``).

:class:`naogait.engine.graph.StageGraph` checks the declarations and orders the stages. The
resets run in the same order, so a reset may read the initial value of a field its stage
requires (the encoder odometry starts from the schedule's support foot).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

__all__ = ["CycleRecord", "Stage", "StandIn"]


class CycleRecord:
    """Base of the per-cycle record; the graph adds one slot per field (:meth:`fields`).

    One record lives as long as its engine: a field keeps its value until its provider
    writes it again, which is what ``uses`` reads.
    """

    __slots__ = ()

    @classmethod
    def fields(cls) -> tuple[str, ...]:
        """The field names, sorted."""
        return tuple(getattr(cls, "__slots__", ()))

    def as_dict(self) -> dict[str, Any]:
        """The fields that hold a value, by name (for inspection and tests)."""
        return {name: getattr(self, name) for name in self.fields() if hasattr(self, name)}


class Stage:
    """One box of the control cycle (subclass it; the attributes are its declaration).

    Attributes:
        name: Name in graph errors and in the documentation of the cycle.
        requires: Fields provided earlier in this cycle, read by :meth:`update`.
        uses: Fields whose last-cycle value :meth:`update` reads.
        provides: Fields :meth:`update` writes, every one of them every cycle.
    """

    name: str = "stage"
    requires: tuple[str, ...] = ()
    uses: tuple[str, ...] = ()
    provides: tuple[str, ...] = ()

    def reset(self, record: Any) -> None:
        """Restart; give each provided field that another stage uses its initial value."""

    def update(self, record: Any) -> None:
        """Run one cycle: read the declared fields of ``record``, write the provided ones."""
        raise NotImplementedError


class StandIn(Stage):
    """Provides fixed values and copies of fields: the stand-in of a stage switched off.

    E.g. with the compliance feed-forward off, the feed-forward positions are the planned
    ones (``copies={"feedforward_positions": "planned_positions"}``); with the heading hold
    off, the turn correction is 0 (``turn_correction=0.0``).

    Args:
        name: Stage name.
        copies: Provided field -> required field whose value it takes, every cycle.
        **values: Provided field -> value, every cycle (and from :meth:`reset`).
    """

    def __init__(self, name: str, *, copies: Mapping[str, str] | None = None,
                 **values: Any) -> None:
        copies = dict(copies or {})
        self.name = name
        self.requires = tuple(copies.values())
        self.provides = (*copies, *values)
        self._copies = tuple(copies.items())
        self._values = tuple(values.items())

    def reset(self, record: Any) -> None:
        """Set the fixed values."""
        for field, value in self._values:
            setattr(record, field, value)

    def update(self, record: Any) -> None:
        """Set the fixed values and the copies."""
        for field, value in self._values:
            setattr(record, field, value)
        for field, source in self._copies:
            setattr(record, field, getattr(record, source))
