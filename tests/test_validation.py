"""`wbc.validation.real`: the one check of scalar parameters (finite, bounded, not a bool)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wbc.exceptions import (
    FaultSpecError,
    InvalidGain,
    InvalidReference,
    SafetyConfigError,
    WbcError,
)
from wbc.scenarios.soak import SoakError
from wbc.sim.mujoco_backend import SimulationError
from wbc.validation import real


@pytest.mark.parametrize(
    ("value", "expected"),
    [(1.5, 1.5), (-2, -2.0), (0, 0.0), ("0.25", 0.25), (" 3 ", 3.0), (np.float64(0.5), 0.5),
     (np.int64(7), 7.0), (np.float32(0.5), 0.5), (np.array(2.0), 2.0), (1e300, 1e300)],
)
def test_accepts_numbers_and_returns_a_float(value, expected):
    out = real(value, "x")
    assert out == expected and type(out) is float


@pytest.mark.parametrize(
    "value",
    [math.nan, math.inf, -math.inf, np.nan, np.float64(np.inf), "nan", "inf", True, False, np.True_,
     "abc", "", None, [1.0], (1.0,), {}, object(), 10**400, np.zeros(2), 1 + 2j],
)
def test_rejects_what_is_not_a_finite_number(value):
    with pytest.raises(InvalidGain, match=r"^x must be a finite number, got "):
        real(value, "x")


def test_the_default_error_is_invalid_gain_and_every_error_is_passed_through():
    for error in (InvalidGain, InvalidReference, SafetyConfigError, FaultSpecError, SimulationError,
                  SoakError):
        with pytest.raises(error) as info:
            real("abc", "x", error)
        assert type(info.value) is error and isinstance(info.value, WbcError)
        assert info.value.__cause__ is None  # one clear line, no chained float() error


def test_minimum_is_inclusive_unless_strict():
    assert real(0.0, "gain", minimum=0.0) == 0.0
    assert real(1e-300, "gain", minimum=0.0, strict=True) == 1e-300
    with pytest.raises(InvalidGain, match=r"^gain must be a finite number >= 0, got -1e-09$"):
        real(-1e-9, "gain", minimum=0.0)
    with pytest.raises(InvalidGain, match=r"^gain must be a finite number > 0, got 0$"):
        real(0, "gain", minimum=0.0, strict=True)
    with pytest.raises(InvalidGain, match=r"> 0, got nan$"):
        real(math.nan, "gain", minimum=0.0, strict=True)


def test_maximum_is_inclusive():
    assert real(3.2, "bound", maximum=3.2) == 3.2
    with pytest.raises(InvalidGain, match=r"^bound must be a finite number <= 3.2, got 3.3$"):
        real(3.3, "bound", maximum=3.2)


def test_a_range_shows_its_brackets():
    assert real(86400, "duration", minimum=0.0, maximum=86400.0, strict=True) == 86400.0
    for bad in (0.0, -1.0, 86400.5, math.inf):
        with pytest.raises(SoakError, match=r"^duration must be a finite number in \(0, 86400\], got "):
            real(bad, "duration", SoakError, minimum=0.0, maximum=86400.0, strict=True)
    with pytest.raises(SoakError, match=r"in \[0, 1\]"):
        real(2, "fraction", SoakError, minimum=0, maximum=1)


def test_allow_inf_takes_infinity_but_never_nan():
    assert real(math.inf, "duration", allow_inf=True) == math.inf
    assert real("inf", "duration", allow_inf=True) == math.inf
    assert real(-math.inf, "duration", allow_inf=True) == -math.inf
    with pytest.raises(FaultSpecError, match=r"^duration must be a number >= 0 \(inf allowed\) \[s\], got"):
        real(-math.inf, "duration", FaultSpecError, minimum=0.0, allow_inf=True, unit="s")
    with pytest.raises(FaultSpecError, match=r"^duration must be a number \(inf allowed\), got 'nan'$"):
        real("nan", "duration", FaultSpecError, allow_inf=True)


def test_the_message_names_the_parameter_the_expectation_the_unit_and_the_value():
    with pytest.raises(InvalidGain) as info:
        real(-1, "cutoff_hz", minimum=0.0, strict=True, unit="Hz")
    assert str(info.value) == "cutoff_hz must be a finite number > 0 [Hz], got -1"
    with pytest.raises(InvalidGain) as info:
        real(True, "cutoff_hz", minimum=0.0, strict=True, unit="Hz")
    assert str(info.value) == "cutoff_hz must be a finite number > 0 [Hz], got True"
    with pytest.raises(InvalidGain) as info:
        real(np.float64(-0.5), "dt", minimum=0.0)  # NumPy scalars shown as plain floats
    assert str(info.value) == "dt must be a finite number >= 0, got -0.5"
    with pytest.raises(InvalidGain) as info:
        real(1e-4, "dt", minimum=1e-3 / 3, strict=True)  # a bound that is not round stays exact
    assert str(info.value) == f"dt must be a finite number > {1e-3 / 3!r}, got 0.0001"
