"""State kept in a monitor's float array ``_st`` (a declared layout of slots), so that a
compiled tick can read and update it with one array argument; `Slot` is the attribute view of
one slot (`OptionalSlot`: a number or None), `pack` moves several monitors' arrays into one
(the supervisor's packed state, `wbc.controller.safety_tick`)."""

from __future__ import annotations

from typing import Any

import numpy as np


class Slot:
    """An attribute kept in slot ``i`` of the owner's ``_st``, read back through ``cast``
    (float; int for a counter, exact below 2**53; bool for a flag)."""

    def __init__(self, i: int, cast: type = float):
        self.i, self.cast = i, cast

    def __get__(self, obj: Any, cls: Any = None) -> Any:
        return self if obj is None else self.cast(obj._st[self.i])

    def __set__(self, obj: Any, value: Any) -> None:
        obj._st[self.i] = value


class OptionalSlot:
    """An attribute that is a number or None: slot ``i`` of the owner's ``_st`` holds the
    value, slot ``has`` whether there is one."""

    def __init__(self, i: int, has: int, cast: type = float):
        self.i, self.has, self.cast = i, has, cast

    def __get__(self, obj: Any, cls: Any = None) -> Any:
        if obj is None:
            return self
        st = obj._st
        return self.cast(st[self.i]) if st[self.has] else None

    def __set__(self, obj: Any, value: Any) -> None:
        st = obj._st
        st[self.has] = value is not None
        if value is not None:
            st[self.i] = value


def pack(parts: list[tuple[Any, str]]) -> np.ndarray:
    """One float array holding the arrays ``getattr(obj, name)`` of ``parts`` one after the
    other (flattened); each attribute becomes a view of its part (same shape and values) and
    ``obj._views()``, when defined, rebuilds the views into it. Returns the array."""
    sizes = [getattr(obj, name).size for obj, name in parts]
    out = np.zeros(sum(sizes))
    o = 0
    for (obj, name), size in zip(parts, sizes, strict=True):
        a = getattr(obj, name)
        view = out[o : o + size].reshape(a.shape)
        view[...] = a
        setattr(obj, name, view)
        o += size
    for obj in {id(obj): obj for obj, _ in parts}.values():
        views = getattr(obj, "_views", None)
        if views is not None:
            views()
    return out
