"""What a scenario is: its parameters, the references it feeds the stack, its extra log
columns, metrics and figures (`ScenarioKind`); one module per scenario, listed in
`wbc.scenarios.registry`."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any, ClassVar

from wbc.exceptions import WbcError
from wbc.scenarios import metrics
from wbc.scenarios.events import contact_expected


class ScenarioError(WbcError):
    """A scenario is asked for with out-of-range or inconsistent settings."""


def param(default: float | str, help: str, unit: str, lo: float | None = None,
          hi: float | None = None, *, strict: bool = False) -> Any:
    """A scenario parameter: a dataclass field with its ``help``, ``unit`` and, for a number,
    its range ``[lo, hi]`` (``(lo, hi]`` if ``strict``), from which the CLI option is made
    (its type: the default's, ``int``, ``float`` or ``str``)."""
    meta: dict[str, Any] = {"help": help, "unit": unit}
    if lo is not None and hi is not None:
        meta["range"] = (lo, hi, strict)
    return field(default=default, metadata=meta)


def choice(default: str, help: str, choices: tuple[str, ...]) -> Any:
    """A scenario parameter taking one of ``choices`` (a CLI option with those choices)."""
    return field(default=default, metadata={"help": help, "unit": "", "choices": tuple(choices)})


def vector(default: tuple[float, ...] | None, help: str, unit: str, lo: float, hi: float,
           size: int = 3) -> Any:
    """A scenario parameter of ``size`` numbers, each within ``[lo, hi]`` (a CLI option
    ``X,Y,Z``); a None default: optional (None is valid)."""
    return field(default=None if default is None else tuple(default), metadata={
        "help": help, "unit": unit, "vector": (size, lo, hi)})


def parse_vector(text: str, size: int) -> tuple[float, ...]:
    """``"0.2,0.1,0.3"`` → ``(0.2, 0.1, 0.3)``; ScenarioError unless ``size`` finite numbers."""
    try:
        values = tuple(float(v) for v in str(text).split(","))
    except ValueError:
        values = ()
    if len(values) != size or not all(math.isfinite(v) for v in values):
        raise ScenarioError(f"want {size} finite numbers separated by commas, got {text!r}")
    return values


def check_range(name: str, value: float, lo: float, hi: float, strict: bool = False) -> None:
    """Raise ScenarioError unless ``value`` is finite and within ``[lo, hi]``
    (``(lo, hi]`` if ``strict``)."""
    v = float(value)
    if not math.isfinite(v) or v < lo or v > hi or (strict and v == lo):
        bound = f"{'(' if strict else '['}{lo}, {hi}]"
        raise ScenarioError(f"{name} must be in {bound}, got {value}")


@dataclass(frozen=True)
class NoParams:
    """A scenario without parameters of its own."""


class ScenarioKind:
    """One scenario: override what differs from standing still.

    ``Params``: a dataclass of `param` fields (units, ranges; the CLI options of
    ``wbc run NAME``). By default a scenario's parameters are `Scenario.params` (a dict).
    The hooks receive the run's settings ``sc`` (a `wbc.scenarios.scenario.Scenario`), its
    ``loop`` (a `wbc.scenarios.loop.ClosedLoop`) or its ``log`` (a
    `wbc.scenarios.log.RunLog`); this module imports none of them (they import it).
    """

    name: ClassVar[str] = ""
    description: ClassVar[str] = ""
    default_duration: ClassVar[float] = 8.0
    #: the keyframe a run starts in unless the `Scenario` names one (None: the robot's default)
    stance: ClassVar[str | None] = None
    Params: ClassVar[type] = NoParams
    #: further columns of ``log.csv``, filled by `log_row`
    log_columns: ClassVar[tuple[str, ...]] = ()

    def params(self, sc: Any) -> Any:
        """This run's parameters (a ``Params``), from the scenario's settings."""
        try:
            p = self.Params(**sc.params)
        except TypeError:
            names = ", ".join(f.name for f in fields(self.Params)) or "none"
            raise ScenarioError(f"unknown parameter(s) {', '.join(sorted(sc.params))} for the "
                                f"{self.name} scenario; its parameters: {names}") from None
        texts = {f.name: parse_vector(getattr(p, f.name), f.metadata["vector"][0])
                 for f in fields(p) if "vector" in f.metadata and isinstance(getattr(p, f.name), str)}
        return replace(p, **texts) if texts else p

    def duration_for(self, params: Any) -> float:
        """The run's length [s] when none is given (default: ``default_duration``)."""
        return self.default_duration

    def scenario_fields(self, params: Any) -> dict[str, Any]:
        """The `Scenario` keyword arguments that carry ``params``."""
        values = {f.name: getattr(params, f.name) for f in fields(params)}
        return {"params": values} if values else {}

    def validate(self, sc: Any) -> None:
        """Check the parameters against their ranges; raise ScenarioError on the first bad one."""
        p = self.params(sc)
        for f in fields(p):
            name, value = f.name.replace("_", " "), getattr(p, f.name)
            if "range" in f.metadata:
                check_range(name, value, *f.metadata["range"])
            elif "choices" in f.metadata and value not in f.metadata["choices"]:
                raise ScenarioError(f"{name} must be one of {', '.join(f.metadata['choices'])}, "
                                    f"got {value!r}")
            elif "vector" in f.metadata and value is not None:
                size, lo, hi = f.metadata["vector"]
                if isinstance(value, str):
                    value = parse_vector(value, size)
                try:
                    values = [float(v) for v in value]
                except (TypeError, ValueError):
                    raise ScenarioError(f"{name} must be {size} numbers, got {value!r}") from None
                if len(values) != size:
                    raise ScenarioError(f"{name} must be {size} numbers, got {value!r}")
                for i, v in enumerate(values):
                    check_range(f"{name} [{i}]", v, lo, hi)

    def start(self, loop: Any) -> None:
        """Give the stack its references, once the controller is reset (default: hold the
        captured targets)."""

    def fell(self, loop: Any) -> bool:
        """Whether the simulated robot fell this tick (default: `MujocoRobot.fell`: torso low
        or tilted)."""
        return loop.sim.fell()

    def log_row(self, loop: Any, row: Any, index: dict[str, int]) -> None:
        """Fill the `log_columns` of one ``log.csv`` row (``index``: column → position)."""

    def contact_expected(self, sc: Any, t: Any) -> Any:
        """(k, 2) bool per tick time ``t``: which feet are meant to be on the floor (None: both,
        always); the lift-off metric counts only the others. Default: the events' (a foot
        lift, `wbc.scenarios.events.contact_expected`)."""
        return contact_expected(sc, t)

    def metrics(self, sc: Any, log: Any) -> dict[str, Any]:
        """Further entries of ``summary.json``."""
        return {}

    def targets(self, sc: Any, summary: dict[str, Any]) -> dict[str, Any]:
        """The run's targets, {name: {value, target, met}} (``summary.json``'s ``targets``):
        by default the standing ones, the feet and CoM tracking errors."""
        return metrics.tracking_targets(summary["feet_pos_err_max_m"],
                                        summary["feet_ori_err_max_rad"], summary["com_err_rms_m"])

    def figures(self, log: dict[str, Any], out: Path) -> list[str]:
        """Further figures written into ``out`` (their file names)."""
        return []
