"""The stage graph: checks the declarations of the stages and orders them (once, at build).

The order follows two kinds of constraint between stages, from their declarations
(:mod:`naogait.engine.stage`):

- ``b requires x`` provided by ``a``: ``a`` runs before ``b`` (this cycle's value);
- ``b uses x`` provided by ``a``: ``b`` runs before ``a`` (last cycle's value).

Among the stages free to run, the one registered first runs first, so the order is the
registration order wherever the declarations allow it. A graph is refused with a
:class:`~naogait.errors.StageGraphError` naming the stages and fields at fault, in B-Human's
words:

- ``No provider for 'x' required by b`` (or ``used by b``),
- ``'x' is provided by more than one stage: a, b``,
- ``Cyclic dependency a.x -> b.y -> a.x``: ``a`` provides ``x``, which ``b`` requires, and
  ``b`` provides ``y``, which ``a`` requires. A link through a used field reads
  ``b.x (last cycle)``: ``b`` uses ``x`` and so runs before its provider.

The record type gets one slot per field (the inputs the engine writes plus every provided
field), so a stage that writes an undeclared name fails at once.
"""

from __future__ import annotations

import heapq
from collections.abc import Iterable, Sequence
from typing import Any

from naogait.engine.stage import CycleRecord, Stage
from naogait.errors import StageGraphError

__all__ = ["StageGraph"]

#: Provider name of the engine's own inputs in the messages.
INPUT = "input"


class StageGraph:
    """The checked, ordered stages of one control cycle.

    Args:
        stages: The stages, in registration order.
        inputs: Fields the engine writes before the first stage of each cycle.

    Raises:
        StageGraphError: a missing provider, a field provided twice, or a cycle.
    """

    def __init__(self, stages: Sequence[Stage], inputs: Iterable[str] = ()) -> None:
        self.inputs = tuple(inputs)
        names = [stage.name for stage in stages]
        for name in names:
            if names.count(name) > 1:
                raise StageGraphError(f"two stages are named {name!r}")
        self.providers: dict[str, str] = dict.fromkeys(self.inputs, INPUT)
        for stage in stages:
            for field in stage.provides:
                if field in self.providers:
                    raise StageGraphError(f"{field!r} is provided by more than one stage: "
                                          f"{self.providers[field]}, {stage.name}")  # fmt: skip
                self.providers[field] = stage.name
        index = {stage.name: i for i, stage in enumerate(stages)}
        # edges[i]: (j, label) with stage i before stage j
        edges: list[list[tuple[int, str]]] = [[] for _ in stages]
        for j, stage in enumerate(stages):
            for kind, fields in (("required", stage.requires), ("used", stage.uses)):
                for field in fields:
                    provider = self.providers.get(field)
                    if provider is None:
                        raise StageGraphError(f"No provider for {field!r} {kind} by "
                                              f"{stage.name}")  # fmt: skip
                    if provider == INPUT:
                        if kind == "used":
                            raise StageGraphError(f"{field!r} is an input of every cycle: "
                                                  f"{stage.name} must require it, not use it")
                        continue
                    i = index[provider]
                    if kind == "required":
                        edges[i].append((j, f"{provider}.{field}"))
                    else:
                        edges[j].append((i, f"{stage.name}.{field} (last cycle)"))
        self.stages: tuple[Stage, ...] = tuple(stages[i] for i in _order(stages, edges))
        self.used = {field: stage.name for stage in stages for field in stage.uses
                     if self.providers[field] != INPUT}  # fmt: skip
        fields = sorted(self.providers)
        self.record_type: type[CycleRecord] = type(
            "CycleRecord", (CycleRecord,), {"__slots__": tuple(fields), "__doc__": (
                "The per-cycle record of one engine: " + ", ".join(fields) + ".")})

    def stage(self, name: str) -> Stage:
        """The stage called ``name``.

        Raises:
            StageGraphError: no stage has that name.
        """
        for stage in self.stages:
            if stage.name == name:
                return stage
        raise StageGraphError(f"no stage named {name!r}; the stages are {self.order}")

    @property
    def order(self) -> tuple[str, ...]:
        """The stage names in the order they run."""
        return tuple(stage.name for stage in self.stages)

    def new_record(self) -> CycleRecord:
        """An empty record with the graph's fields."""
        return self.record_type()

    def reset(self, record: Any) -> None:
        """Reset every stage in order, then check that every used field has a value.

        Raises:
            StageGraphError: a used field that its provider's reset left unset.
        """
        for stage in self.stages:
            stage.reset(record)
        for field, reader in self.used.items():
            if not hasattr(record, field):
                raise StageGraphError(
                    f"{field!r} is used by {reader} before {self.providers[field]} provides "
                    f"it: {self.providers[field]}.reset must give it its initial value")


def _order(stages: Sequence[Stage], edges: list[list[tuple[int, str]]]) -> list[int]:
    """Topological order, registration order among the free stages (Kahn's algorithm)."""
    indegree = [0] * len(stages)
    for targets in edges:
        for j, _ in targets:
            indegree[j] += 1
    ready = [i for i, d in enumerate(indegree) if d == 0]
    heapq.heapify(ready)
    out: list[int] = []
    while ready:
        i = heapq.heappop(ready)
        out.append(i)
        for j, _ in edges[i]:
            indegree[j] -= 1
            if indegree[j] == 0:
                heapq.heappush(ready, j)
    if len(out) < len(stages):
        left = {i for i, d in enumerate(indegree) if d > 0}
        raise StageGraphError("Cyclic dependency " + _cycle(min(left), left, edges))
    return out


def _cycle(start: int, left: set[int], edges: list[list[tuple[int, str]]]) -> str:
    """A cycle among the stages ``left`` (each has a predecessor in ``left``), as text.

    Walking back from ``start`` through predecessors in ``left`` must repeat a stage; the
    stages between the two visits form a cycle, given from its first-registered stage.
    """
    before: dict[int, tuple[int, str]] = {}
    for i, targets in enumerate(edges):
        for j, label in targets:
            if i in left and j in left and j not in before:
                before[j] = (i, label)
    seen: list[int] = []
    node = start
    while node not in seen:
        seen.append(node)
        node = before[node][0]
    loop = seen[seen.index(node):]  # walked backwards: loop[k + 1] runs before loop[k]
    loop.reverse()
    first = loop.index(min(loop))
    loop = loop[first:] + loop[:first]
    labels = [_label(loop[k], loop[(k + 1) % len(loop)], edges) for k in range(len(loop))]
    return " -> ".join([*labels, labels[0]])


def _label(i: int, j: int, edges: list[list[tuple[int, str]]]) -> str:
    """The label of the first edge from stage ``i`` to stage ``j``."""
    return next(label for k, label in edges[i] if k == j)
