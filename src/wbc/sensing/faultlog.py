"""The log the plausibility checks share: one `FaultEvent` per fault, opened, counted and
cleared (`wbc.sensing.plausibility`)."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any


@dataclass
class FaultEvent:
    """One detected fault: when it began, what it is, what the controller does about it.

    time_s [s]: first detection; kind: what was detected (e.g. ``force_stuck``); source: where
    (``left ch1``, ``l_knee``, ``feet``, ``clock``, ``command``); detail: numbers; fallback:
    what the controller does; count: ticks it was seen while active; cleared_s: when it was
    last seen plausible again (None while still active).
    """

    time_s: float
    kind: str
    source: str
    detail: str
    fallback: str
    count: int = 1
    cleared_s: float | None = None

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["time_s"] = round(self.time_s, 6)
        if self.cleared_s is not None:
            d["cleared_s"] = round(self.cleared_s, 6)
        return d


class FaultLog:
    """Active faults keyed by (kind, source); each appearance opens one `FaultEvent`.

    ``events`` keeps at most ``max_events`` of them (``dropped`` counts the rest); ``new`` holds
    the events opened since the last `drain_new`.
    """

    def __init__(self, max_events: int = 1000):
        self.events: list[FaultEvent] = []
        self.active: dict[tuple[str, str], FaultEvent] = {}
        self.new: list[FaultEvent] = []
        self.dropped = 0
        self.max_events = max_events

    def report(self, t: float, kind: str, source: str, detail: str, fallback: str) -> FaultEvent:
        """Note the fault at ``t``: opens an event if it is not active, else counts it."""
        key = (kind, source)
        event = self.active.get(key)
        if event is not None:
            event.count += 1
            return event
        event = FaultEvent(float(t), kind, source, detail, fallback)
        self.active[key] = event
        if len(self.events) < self.max_events:
            self.events.append(event)
        else:
            self.dropped += 1
        self.new.append(event)
        return event

    def is_active(self, kind: str, source: str) -> bool:
        return (kind, source) in self.active

    def clear(self, t: float, kind: str, source: str) -> None:
        """Close the fault (no-op when not active)."""
        event = self.active.pop((kind, source), None)
        if event is not None:
            event.cleared_s = float(t)

    def drain_new(self) -> list[FaultEvent]:
        new, self.new = self.new, []
        return new

    def to_list(self) -> list[dict[str, Any]]:
        return [e.to_dict() for e in self.events]
