"""State kept in a monitor's float array ``_st`` (a declared layout of slots), so that a
compiled tick can read and update it with one array argument; `Slot` is the attribute view of
one slot, `rebind` moves a monitor's state into a part of a larger array (the supervisor's
packed state, `wbc.controller.safety_tick`)."""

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


def rebind(obj: Any, buffer: np.ndarray) -> None:
    """Copy ``obj._st`` into ``buffer`` (a 1-D float view of the same size) and keep the state
    there from now on; ``obj._views()``, when defined, rebuilds the views into it."""
    buffer[:] = obj._st
    obj._st = buffer
    views = getattr(obj, "_views", None)
    if views is not None:
        views()
