"""Checks of scalar parameters: one function, one message format.

`real` returns a parameter as a float, or raises the caller's exception type (a
`wbc.exceptions.WbcError` subclass) with one line ``"WHAT must be EXPECTED, got VALUE"``, e.g.
``cutoff_hz must be a finite number > 0 [Hz], got -1``. It uses plain ``float`` comparisons only
(no NumPy), so it is cheap enough for a control tick.
"""

from __future__ import annotations

import math
from typing import Any

from wbc.exceptions import InvalidGain, WbcError

__all__ = ["real"]


def real(
    value: Any,
    what: str,
    error: type[WbcError] = InvalidGain,
    *,
    minimum: float | None = None,
    maximum: float | None = None,
    strict: bool = False,
    allow_inf: bool = False,
    unit: str | None = None,
) -> float:
    """``value`` as a float, checked; raises ``error`` naming ``what`` and the expectation.

    Accepted: anything ``float()`` takes (ints, floats, NumPy scalars, numeric strings) except
    booleans (Python or NumPy), NaN always, and ±inf unless ``allow_inf``. Bounds: ``minimum``
    (inclusive, or exclusive if ``strict``) and ``maximum`` (always inclusive). ``unit`` (e.g.
    ``"Hz"``) is only shown in the message, as ``[Hz]``.
    """
    if type(value) is float:
        x = value
    elif isinstance(value, bool) or getattr(getattr(value, "dtype", None), "kind", None) == "b":
        raise error(_message(value, None, what, minimum, maximum, strict, allow_inf, unit))
    else:
        try:
            x = float(value)
        except (TypeError, ValueError, OverflowError):
            raise error(_message(value, None, what, minimum, maximum, strict, allow_inf, unit)) from None
    if (
        x == x  # not NaN
        and (allow_inf or not math.isinf(x))
        and (minimum is None or x > minimum or (x == minimum and not strict))
        and (maximum is None or x <= maximum)
    ):
        return x
    raise error(_message(value, x, what, minimum, maximum, strict, allow_inf, unit))


def _bound(x: float) -> str:
    """A bound as written: ``0`` for 0.0, ``86400`` for 86400.0, else the float's repr."""
    x = float(x)
    return str(int(x)) if x.is_integer() and abs(x) < 1e16 else repr(x)


def _message(
    value: Any,
    x: float | None,
    what: str,
    minimum: float | None,
    maximum: float | None,
    strict: bool,
    allow_inf: bool,
    unit: str | None,
) -> str:
    expected = "a number" if allow_inf else "a finite number"
    if minimum is not None and maximum is not None:
        expected += f" in {'(' if strict else '['}{_bound(minimum)}, {_bound(maximum)}]"
    elif minimum is not None:
        expected += f" {'>' if strict else '>='} {_bound(minimum)}"
    elif maximum is not None:
        expected += f" <= {_bound(maximum)}"
    if allow_inf:
        expected += " (inf allowed)"
    if unit:
        expected += f" [{unit}]"
    # Plain Python values as given; others (NumPy scalars, ...) as the float they convert to.
    shown = repr(value) if x is None or type(value) in (int, float, str) else repr(x)
    return f"{what} must be {expected}, got {shown}"
