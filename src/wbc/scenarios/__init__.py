"""Scenarios: the paper's experiments as closed-loop simulations."""

from wbc.scenarios.runner import run_scenario
from wbc.scenarios.scenario import SCENARIOS, Push, Scenario, ScenarioError

__all__ = ["SCENARIOS", "Push", "Scenario", "ScenarioError", "run_scenario"]
