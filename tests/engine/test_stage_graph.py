"""The stage graph: its refusals (missing provider, two providers, cycles) and its order."""

from __future__ import annotations

import pytest

from naogait.engine.graph import StageGraph
from naogait.engine.stage import Stage, StandIn
from naogait.errors import NaogaitError, StageGraphError


class Fake(Stage):
    """A stage that only declares; ``update`` writes its fields (as ``"<name>"``)."""

    def __init__(self, name: str, requires=(), uses=(), provides=()) -> None:
        self.name, self.requires, self.uses, self.provides = name, requires, uses, provides

    def reset(self, record) -> None:
        for field in self.provides:
            setattr(record, field, "initial")

    def update(self, record) -> None:
        for field in (*self.requires, *self.uses):
            getattr(record, field)
        for field in self.provides:
            setattr(record, field, self.name)


def test_a_required_field_without_provider_is_refused() -> None:
    with pytest.raises(StageGraphError, match="No provider for 'x' required by b"):
        StageGraph([Fake("a", provides=("y",)), Fake("b", requires=("x", "y"))])
    with pytest.raises(StageGraphError, match="No provider for 'x' used by b"):
        StageGraph([Fake("b", uses=("x",))])
    assert issubclass(StageGraphError, NaogaitError)


def test_a_field_provided_twice_is_refused() -> None:
    with pytest.raises(StageGraphError, match="'x' is provided by more than one stage: a, b"):
        StageGraph([Fake("a", provides=("x",)), Fake("b", provides=("y", "x"))])
    with pytest.raises(StageGraphError, match="'tick' is provided by more than one stage: "
                                              "input, a"):  # fmt: skip
        StageGraph([Fake("a", provides=("tick",))], inputs=("tick",))
    with pytest.raises(StageGraphError, match="two stages are named 'a'"):
        StageGraph([Fake("a"), Fake("a")])
    with pytest.raises(StageGraphError, match="'tick' is an input of every cycle: a must "
                                              "require it"):  # fmt: skip
        StageGraph([Fake("a", uses=("tick",))], inputs=("tick",))


def test_a_cycle_is_refused_with_its_path() -> None:
    with pytest.raises(StageGraphError, match=r"^Cyclic dependency a\.x -> b\.y -> a\.x$"):
        StageGraph([Fake("a", requires=("y",), provides=("x",)),
                    Fake("b", requires=("x",), provides=("y",))])
    # three stages, registered out of order, plus one downstream of the cycle
    with pytest.raises(StageGraphError,
                       match=r"^Cyclic dependency a\.x -> c\.z -> b\.y -> a\.x$"):
        StageGraph([Fake("a", requires=("y",), provides=("x",)),
                    Fake("b", requires=("z",), provides=("y",)),
                    Fake("c", requires=("x",), provides=("z",)),
                    Fake("d", requires=("x",), provides=("w",))])
    # through a used field: a reads last cycle's x, so it must run before b, which needs y
    with pytest.raises(StageGraphError,
                       match=r"^Cyclic dependency a\.x \(last cycle\) -> b\.y -> a\.x "
                             r"\(last cycle\)$"):  # fmt: skip
        StageGraph([Fake("a", requires=("y",), uses=("x",)),
                    Fake("b", provides=("x", "y"))])
    with pytest.raises(StageGraphError, match=r"Cyclic dependency a\.x -> a\.x"):
        StageGraph([Fake("a", requires=("x",), provides=("x",))])


def test_the_order_follows_the_declarations_then_the_registration() -> None:
    graph = StageGraph([
        Fake("late_reader", requires=("x",), provides=("z",)),
        Fake("free", provides=("w",)),
        Fake("provider", uses=("z",), provides=("x",)),
        Fake("user", uses=("x",), provides=("v",)),
    ], inputs=("tick",))  # fmt: skip
    # provider before its reader; user (last cycle's x) before provider
    assert graph.order == ("free", "user", "provider", "late_reader")
    record = graph.new_record()
    assert set(record.fields()) == {"tick", "v", "w", "x", "z"}
    with pytest.raises(AttributeError):
        record.undeclared = 1


def test_reset_checks_that_used_fields_have_initial_values() -> None:
    class Silent(Fake):
        def reset(self, record) -> None:  # forgets the initial value
            pass

    graph = StageGraph([Fake("user", uses=("x",)), Silent("provider", provides=("x",))])
    with pytest.raises(StageGraphError, match="'x' is used by user before provider provides "
                                              r"it: provider\.reset must give it"):  # fmt: skip
        graph.reset(graph.new_record())


def test_a_stage_reads_last_cycle_through_uses_and_this_cycle_through_requires() -> None:
    class Counter(Stage):
        name, provides = "counter", ("count",)

        def reset(self, record) -> None:
            record.count = 0

        def update(self, record) -> None:
            record.count += 1

    class Reader(Stage):
        name, requires, uses, provides = "reader", ("tick",), ("count",), ("seen",)

        def reset(self, record) -> None:
            pass

        def update(self, record) -> None:
            record.seen = (record.tick, record.count)

    graph = StageGraph([Counter(), Reader(), StandIn("copy", copies={"now": "count"}),
                        StandIn("fixed", limit=3.0)], inputs=("tick",))  # fmt: skip
    assert graph.order == ("reader", "counter", "copy", "fixed")
    record = graph.new_record()
    graph.reset(record)
    assert record.limit == 3.0
    for tick in (1, 2, 3):
        record.tick = tick
        for stage in graph.stages:
            stage.update(record)
        assert record.seen == (tick, tick - 1)  # the counter of the last cycle
        assert record.now == tick  # this cycle's
