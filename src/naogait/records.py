"""Per-cycle records built without their dataclass ``__init__``.

A frozen dataclass's generated ``__init__`` sets each field through ``object.__setattr__``
(it must get past the class's own ``__setattr__``, which refuses): 3.5 us for fourteen
fields. The records the engine makes every cycle are frozen and slotted
(``@dataclass(frozen=True, slots=True)``), and :func:`record_maker` gives a function that
makes one from its field values, in field order, as the constructor would (no
``__post_init__`` runs; the values are not checked, so callers pass trusted values): with the
compiled kernels one ``naogait._kernels.new_record`` (0.2 us), without them the slots'
descriptors set in turn.
"""

from __future__ import annotations

import dataclasses
import functools
import types
from collections.abc import Callable
from typing import Any, TypeVar

from naogait.native import kernels as _kernels

__all__ = ["record_maker"]

T = TypeVar("T")


def record_maker(cls: type[T]) -> Callable[..., T]:
    """``make(*values)``: an instance of the frozen slotted dataclass ``cls``.

    Raises:
        TypeError: ``cls`` is not a slotted dataclass (a field without its slot).
    """
    names = [f.name for f in dataclasses.fields(cls)]  # type: ignore[arg-type]
    descriptors = tuple(cls.__dict__.get(n) for n in names)
    if "__slots__" not in cls.__dict__ or not all(
            isinstance(d, types.MemberDescriptorType) for d in descriptors):
        raise TypeError(f"{cls.__name__} is not a slotted dataclass")
    if _kernels is not None:
        return functools.partial(_kernels.new_record, cls,
                                 _kernels.record_layout(cls, descriptors))
    setters = tuple(d.__set__ for d in descriptors)  # type: ignore[union-attr]
    new = object.__new__

    def make(*values: Any) -> T:
        record = new(cls)
        for setter, value in zip(setters, values, strict=True):
            setter(record, value)
        return record

    return make
