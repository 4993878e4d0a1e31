"""Per-cycle records made without their ``__init__`` against the dataclass constructor."""

from __future__ import annotations

import dataclasses
import gc
import sys
import weakref

import numpy as np
import pytest

from naogait import records
from naogait.native import kernels


@dataclasses.dataclass(frozen=True, slots=True, weakref_slot=True)
class _Record:
    angle: float
    name: str
    values: tuple = dataclasses.field(repr=False)
    array: np.ndarray | None = None


@dataclasses.dataclass(frozen=True, slots=True)
class _Other:
    angle: float
    name: str
    values: tuple
    array: np.ndarray | None = None


def _values() -> tuple:
    return (0.25, "left", (1.0, -0.0), np.arange(3.0))


def _fields(record) -> list:
    return [getattr(record, f.name) for f in dataclasses.fields(_Other)]


@pytest.mark.parametrize("compiled", [True, False])
def test_the_made_record_is_the_constructed_one(monkeypatch, compiled: bool) -> None:
    if compiled and kernels is None:
        pytest.skip("the compiled kernels are not built")
    if not compiled:
        monkeypatch.setattr(records, "_kernels", None)
    make = records.record_maker(_Other)
    values = _values()
    made, built = make(*values), _Other(*values)
    assert type(made) is _Other
    assert all(a is b for a, b in zip(_fields(made), _fields(built), strict=True))
    assert repr(made) == repr(built)
    with pytest.raises(dataclasses.FrozenInstanceError):
        made.angle = 1.0  # type: ignore[misc]
    assert dataclasses.replace(made, angle=2.0).angle == 2.0


def test_a_class_without_slots_is_refused() -> None:
    @dataclasses.dataclass(frozen=True)
    class WithDict:
        angle: float

    with pytest.raises(TypeError):
        records.record_maker(WithDict)


@pytest.mark.skipif(kernels is None, reason="the compiled kernels are not built")
def test_the_kernel_checks_its_layout() -> None:
    slots = tuple(_Other.__dict__[f.name] for f in dataclasses.fields(_Other))
    layout = kernels.record_layout(_Other, slots)
    assert type(kernels.new_record(_Other, layout, *_values())) is _Other
    with pytest.raises(TypeError):  # the descriptors of another class
        kernels.record_layout(_Record, slots)
    with pytest.raises(TypeError):  # not a slot
        kernels.record_layout(_Other, (_Other.__init__,))
    with pytest.raises(TypeError):  # a layout of another class
        kernels.new_record(_Record, layout, *_values())
    with pytest.raises(TypeError):  # one value short
        kernels.new_record(_Other, layout, *_values()[:-1])


@pytest.mark.skipif(kernels is None, reason="the compiled kernels are not built")
def test_the_compiled_record_owns_its_values_and_is_collected() -> None:
    make = records.record_maker(_Record)
    name = "a name of its own"
    before = sys.getrefcount(name)
    record = make(0.5, name, (), None)
    assert sys.getrefcount(name) == before + 1
    del record
    assert sys.getrefcount(name) == before
    # a cycle through the record: the garbage collector frees it
    holder: list = []
    record = make(0.5, name, (holder,), None)
    holder.append(record)
    assert gc.is_tracked(record)
    alive = weakref.ref(record)
    del record, holder
    gc.collect()
    assert alive() is None
