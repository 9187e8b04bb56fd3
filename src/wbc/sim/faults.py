"""Fault injection: a `RobotInterface` wrapper that breaks sensors, timing and the command path.

`FaultyRobot(inner, faults)` sits between the controller and any robot (the MuJoCo simulation
in practice) and alters what ``read`` returns, when ``command`` reaches the servos and how many
control periods one ``step`` lasts. The simulator itself is never touched, and the controller
side never sees the fault list: it has to detect each fault from the data
(``wbc.sensing.plausibility``, ``wbc.controller.safety``).

A fault is ``Fault(kind, at, ...)``: ``at`` [s] is measured from the moment the `FaultyRobot`
is built (the controller's start in ``run_scenario``), ``duration`` [s] (default: until the
end). From the command line a fault is ``NAME@TIME`` with optional ``:key=value,...``
(`parse_fault`), e.g. ``force_stuck@1.5:side=right,channel=2`` or ``encoder_spike@2:joint=l_knee,
value=0.3``. The kinds (`FAULT_KINDS`, ``wbc faults`` lists them):

=================  ===========================================================================
force_nan          one force sensor (side, channel) reads NaN
force_stuck        one force sensor keeps the value it had when the fault started
force_zero         one force sensor reads 0 N
foot_dead          the four sensors of one foot read 0 N
feet_swapped       the left and right feet's readings are exchanged (a swapped connector)
encoder_noise      Gaussian noise of std ``value`` [rad] (default 2e-3) on every encoder
encoder_spike      one encoder (joint) reads ``value`` [rad] (default 0.3) too much, for
                   ``duration`` (default one tick)
tick_missed        one control tick is skipped: the servos hold the command for two periods
tick_late          one control tick comes ``value`` periods late (default 5)
tick_jitter        for ``duration`` (default 1 s), ticks come late by 1..``value`` periods
                   (default 2) with probability 0.1 each
control_delay      commands reach the servos ``value`` ticks late (default 3)
=================  ===========================================================================
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from wbc.exceptions import FaultSpecError
from wbc.interface import RobotInterface, RobotState
from wbc.validation import real

__all__ = [
    "FAULT_KINDS",
    "Fault",
    "FaultKind",
    "FaultyRobot",
    "describe_faults",
    "parse_fault",
]

SIDES = ("left", "right")


@dataclass(frozen=True)
class FaultKind:
    """One injectable fault: what it does (one line), which keys it takes, its defaults."""

    name: str
    description: str
    keys: tuple[str, ...] = ()
    value: float | None = None
    value_unit: str = ""
    duration: float = math.inf
    timing: bool = False


FAULT_KINDS: dict[str, FaultKind] = {
    k.name: k
    for k in (
        FaultKind("force_nan", "one force sensor reads NaN", ("side", "channel")),
        FaultKind("force_stuck", "one force sensor keeps the value it had when the fault began",
                  ("side", "channel")),
        FaultKind("force_zero", "one force sensor reads 0 N", ("side", "channel")),
        FaultKind("foot_dead", "all four force sensors of one foot read 0 N", ("side",)),
        FaultKind("feet_swapped", "the left and right feet's force readings are exchanged"),
        FaultKind("encoder_noise", "Gaussian noise of std VALUE on every encoder", ("value",),
                  2e-3, "rad"),
        FaultKind("encoder_spike", "one encoder (JOINT) reads VALUE too much for DURATION",
                  ("joint", "value"), 0.3, "rad", 0.001),
        FaultKind("tick_missed", "one control tick is skipped (the command is held two periods)",
                  (), None, "", 0.0, True),
        FaultKind("tick_late", "one control tick comes VALUE periods late", ("value",), 5.0,
                  "periods", 0.0, True),
        FaultKind("tick_jitter", "for DURATION, ticks come 1..VALUE periods late (p = 0.1 each)",
                  ("value",), 2.0, "periods", 1.0, True),
        FaultKind("control_delay", "commands reach the servos VALUE ticks late", ("value",), 3.0,
                  "ticks", math.inf, True),
    )
}


def describe_faults() -> list[str]:
    """One line per fault kind: ``name  description (keys, defaults)``."""
    lines = []
    width = max(len(n) for n in FAULT_KINDS)
    for kind in FAULT_KINDS.values():
        extra = []
        if "side" in kind.keys:
            extra.append("side=left|right (left)")
        if "channel" in kind.keys:
            extra.append("channel=0..3 (0)")
        if "joint" in kind.keys:
            extra.append("joint=NAME (l_knee)")
        if kind.value is not None:
            extra.append(f"value={kind.value:g} {kind.value_unit}")
        if "DURATION" in kind.description:
            extra.append(f"duration={kind.duration:g} s")
        more = f"  [{', '.join(extra)}]" if extra else ""
        lines.append(f"{kind.name:<{width}}  {kind.description}{more}")
    return lines


@dataclass(frozen=True)
class Fault:
    """A fault of ``kind`` (a key of `FAULT_KINDS`) from ``at`` [s] for ``duration`` [s].

    side/channel: the force sensor (``"left"``/``"right"``, 0..3 in the robot's sensor order);
    joint: the encoder of ``encoder_spike``; value: the kind's magnitude (noise std [rad], spike
    [rad], late periods, delay ticks), None for the kind's default; duration None for the kind's
    default (until the end for sensor faults, one tick for a spike).
    """

    kind: str
    at: float = 0.0
    duration: float | None = None
    side: str = "left"
    channel: int = 0
    joint: str = "l_knee"
    value: float | None = None

    def validate(self, joint_names: Sequence[str] | None = None, n_sensors: int = 4) -> Fault:
        """Check every field (and the joint name against ``joint_names``); FaultSpecError."""
        if self.kind not in FAULT_KINDS:
            raise FaultSpecError(_unknown(self.kind))
        kind = FAULT_KINDS[self.kind]
        real(self.at, f"{self.kind}: time", FaultSpecError, minimum=0.0, maximum=1e6, unit="s")
        if self.duration is not None:
            real(self.duration, f"{self.kind}: duration", FaultSpecError, minimum=0.0, allow_inf=True,
                 unit="s")
        if self.side not in SIDES:
            raise FaultSpecError(f"{self.kind}: side must be left or right, got {self.side!r}")
        if isinstance(self.channel, bool) or not isinstance(self.channel, int | np.integer) or not (
            0 <= self.channel < n_sensors
        ):
            raise FaultSpecError(
                f"{self.kind}: channel must be an integer in 0..{n_sensors - 1}, got {self.channel!r}"
            )
        if joint_names is not None and "joint" in kind.keys and self.joint not in joint_names:
            import difflib

            close = difflib.get_close_matches(str(self.joint), list(joint_names), n=3)
            hint = f" (did you mean {', '.join(close)}?)" if close else ""
            raise FaultSpecError(f"{self.kind}: unknown joint {self.joint!r}{hint}")
        if self.value is not None:
            v = real(self.value, f"{self.kind}: value", FaultSpecError)
            if kind.value is None:
                raise FaultSpecError(f"{self.kind} takes no value")
            if self.kind == "encoder_noise" and not 0 < v <= 0.5:
                raise FaultSpecError(f"encoder_noise: value (std) must be in (0, 0.5] rad, got {v}")
            if self.kind == "encoder_spike" and not (v != 0 and abs(v) <= 10):
                raise FaultSpecError(f"encoder_spike: value must be non-zero, |value| <= 10 rad, got {v}")
            if kind.timing and not (v == int(v) and 1 <= v <= 1000):
                raise FaultSpecError(
                    f"{self.kind}: value must be a whole number of {kind.value_unit} in 1..1000, got {v}"
                )
        return self

    @property
    def magnitude(self) -> float | None:
        """``value`` or the kind's default."""
        return FAULT_KINDS[self.kind].value if self.value is None else float(self.value)

    @property
    def length(self) -> float:
        """``duration`` or the kind's default [s]."""
        return FAULT_KINDS[self.kind].duration if self.duration is None else float(self.duration)

    def active(self, t: float) -> bool:
        """True at time ``t`` [s] (relative to the start) while the fault lasts."""
        return self.at <= t + 1e-9 and (t < self.at + max(self.length, 1e-9) - 1e-9)

    def describe(self) -> str:
        """A short human description, e.g. ``force_stuck left ch2``."""
        kind = FAULT_KINDS[self.kind]
        parts = [self.kind]
        if "side" in kind.keys:
            parts.append(self.side)
        if "channel" in kind.keys:
            parts.append(f"ch{self.channel}")
        if "joint" in kind.keys:
            parts.append(self.joint)
        if kind.value is not None:
            parts.append(f"{self.magnitude:g} {kind.value_unit}")
        return " ".join(parts)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description (time, kind, detail)."""
        return {"time_s": float(self.at), "kind": self.kind, "detail": self.describe()}


def _unknown(name: str) -> str:
    import difflib

    close = difflib.get_close_matches(name, list(FAULT_KINDS), n=3)
    hint = f"did you mean {', '.join(close)}? " if close else ""
    return f"unknown fault {name!r}; {hint}known faults: {', '.join(FAULT_KINDS)} (wbc faults lists them)"


def parse_fault(text: str) -> Fault:
    """A fault from ``NAME@TIME[:key=value,...]`` (keys: side, channel, joint, value, duration).

    Raises `FaultSpecError` with one clear line on any mistake.
    """
    if not isinstance(text, str) or "@" not in text:
        raise FaultSpecError(
            f"fault {text!r} must be NAME@TIME, e.g. force_stuck@1.5 (wbc faults lists names)"
        )
    name, _, rest = text.partition("@")
    name = name.strip()
    if name not in FAULT_KINDS:
        raise FaultSpecError(_unknown(name))
    when, _, options = rest.partition(":")
    at = real(when.strip(), f"fault {text!r}: time", FaultSpecError)
    fields: dict[str, Any] = {}
    kind = FAULT_KINDS[name]
    allowed = {"duration", *kind.keys}
    for item in filter(None, (s.strip() for s in options.split(","))):
        key, eq, val = item.partition("=")
        key = key.strip()
        if not eq or not val.strip():
            raise FaultSpecError(f"fault {text!r}: option {item!r} must be key=value")
        if key not in allowed:
            raise FaultSpecError(
                f"fault {text!r}: unknown option {key!r}; {name} takes {', '.join(sorted(allowed))}"
            )
        val = val.strip()
        if key == "channel":
            try:
                fields[key] = int(val)
            except ValueError:
                raise FaultSpecError(f"fault {text!r}: channel must be an integer, got {val!r}") from None
        elif key in ("value", "duration"):
            fields[key] = real(val, f"fault {text!r}: {key}", FaultSpecError, allow_inf=key == "duration")
        else:
            fields[key] = val
    return Fault(name, at, **fields).validate()


@dataclass
class _Active:
    fault: Fault
    started: bool = False
    stuck_value: float = 0.0
    spike_index: int = -1
    pending_late: int = 0
    fifo: deque = field(default_factory=deque)


class FaultyRobot:
    """A `RobotInterface` that injects ``faults`` into ``inner`` (any RobotInterface).

    Time ``t`` of a fault is measured from the construction of the wrapper (``inner`` time at
    that moment). ``injected`` lists the faults that have begun (time, kind, detail). Every
    other attribute (``time``, ``q_ref``, ``pushing``, ``fell``, ...) is the inner robot's, so
    the wrapper can stand in for the simulation everywhere. ``seed``: the noise generator.
    """

    def __init__(self, inner: RobotInterface, faults: Iterable[Fault] = (), seed: int = 0):
        self.inner = inner
        names = tuple(inner.joint_names)
        self._joint_index = {n: i for i, n in enumerate(names)}
        self.faults = tuple(f.validate(names) for f in faults)
        self._active = [_Active(f) for f in self.faults]
        self._rng = np.random.default_rng(seed)
        self._t0 = float(getattr(inner, "time", 0.0))
        self._ticks = 0
        self.injected: list[dict[str, Any]] = []
        self.extra_periods = 0
        self._last_q_ref: np.ndarray | None = None

    # --- RobotInterface ------------------------------------------------------------------
    @property
    def dt(self) -> float:
        return self.inner.dt

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(self.inner.joint_names)

    @property
    def elapsed(self) -> float:
        """Time since the wrapper was built [s] (the faults' clock)."""
        return float(getattr(self.inner, "time", self._ticks * self.dt)) - self._t0

    def _begin(self, a: _Active, t: float) -> None:
        if not a.started:
            a.started = True
            record = a.fault.to_dict()
            record["time_s"] = round(t, 6)
            self.injected.append(record)

    def read(self) -> RobotState:
        """The inner reading with the active sensor faults applied (a fresh copy)."""
        state = self.inner.read()
        t = self.elapsed
        forces = state.forces
        for a in self._active:
            f = a.fault
            if f.kind in ("tick_missed", "tick_late", "tick_jitter", "control_delay"):
                continue
            if not f.active(t):
                continue
            first = not a.started
            self._begin(a, t)
            kind = f.kind
            if kind == "force_nan":
                forces[f.side][f.channel] = np.nan
            elif kind == "force_stuck":
                if first:
                    a.stuck_value = float(forces[f.side][f.channel])
                forces[f.side][f.channel] = a.stuck_value
            elif kind == "force_zero":
                forces[f.side][f.channel] = 0.0
            elif kind == "foot_dead":
                forces[f.side][:] = 0.0
            elif kind == "feet_swapped":
                forces["left"], forces["right"] = forces["right"], forces["left"]
            elif kind == "encoder_noise":
                state.q += self._rng.normal(0.0, f.magnitude, state.q.shape)
            elif kind == "encoder_spike":
                state.q[self._joint_index[f.joint]] += f.magnitude
        return state

    def command(self, q_ref: np.ndarray) -> None:
        """Send ``q_ref`` to the inner robot, through the FIFO of an active control delay."""
        t = self.elapsed
        for a in self._active:
            if a.fault.kind == "control_delay" and a.fault.active(t):
                self._begin(a, t)
                a.fifo.append(np.array(q_ref, dtype=float))
                ticks = int(a.fault.magnitude)
                if len(a.fifo) > ticks:
                    self.inner.command(a.fifo.popleft())
                return  # until the FIFO is full the servos hold the last command
        self.inner.command(q_ref)

    def step(self) -> None:
        """One control period, plus the periods of a late or missed tick (command held)."""
        t = self.elapsed
        extra = 0
        for a in self._active:
            f = a.fault
            if f.kind == "tick_missed" and not a.started and f.at <= t + 1e-9:
                self._begin(a, t)
                extra += 1
            elif f.kind == "tick_late" and not a.started and f.at <= t + 1e-9:
                self._begin(a, t)
                extra += int(f.magnitude)
            elif f.kind == "tick_jitter" and f.active(t):
                self._begin(a, t)
                if self._rng.random() < 0.1:
                    extra += int(self._rng.integers(1, int(f.magnitude) + 1))
        self.inner.step()
        for _ in range(extra):
            self.inner.step()
        self.extra_periods += extra
        self._ticks += 1 + extra

    def __getattr__(self, name: str) -> Any:
        # only called for attributes not found on the wrapper: the inner robot's helpers
        if name == "inner":
            raise AttributeError(name)
        return getattr(self.inner, name)

