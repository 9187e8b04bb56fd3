"""Scenarios: the paper's experiments as closed-loop simulations, one module per scenario
(`wbc.scenarios.registry`), one closed loop for every command (`wbc.scenarios.loop`)."""

from wbc.scenarios.kind import ScenarioKind
from wbc.scenarios.registry import KINDS, SCENARIOS, scenario_kind
from wbc.scenarios.runner import run_scenario
from wbc.scenarios.scenario import Push, Scenario, ScenarioError

__all__ = ["KINDS", "SCENARIOS", "Push", "Scenario", "ScenarioError", "ScenarioKind",
           "run_scenario", "scenario_kind"]
