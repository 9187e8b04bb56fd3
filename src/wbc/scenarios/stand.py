"""Standing: the captured targets held; pushes, a weight shift and faults are its events
(`wbc.scenarios.events`)."""

from __future__ import annotations

from wbc.scenarios.kind import ScenarioKind


class Stand(ScenarioKind):
    """Constant references: the feet and the CoM held where they were at the start."""

    name = "stand"
    description = "stand (optionally pushed)"
    default_duration = 8.0
