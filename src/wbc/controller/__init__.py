"""The controller: the tick, its reference generators and the ZMP regulators."""

from wbc.controller.controller import STAGES, TickInfo, WholeBodyController
from wbc.controller.references import ConstantReference, SquatReference
from wbc.controller.stack import StackConfig, build_stack, default_stack, paper_stack
from wbc.controller.zmp_regulation import (
    REGULATORS,
    DelayRobustDamping,
    PaperPD,
    ZmpRegulator,
    make_regulator,
)

__all__ = [
    "REGULATORS",
    "STAGES",
    "ConstantReference",
    "DelayRobustDamping",
    "PaperPD",
    "SquatReference",
    "StackConfig",
    "TickInfo",
    "WholeBodyController",
    "ZmpRegulator",
    "build_stack",
    "default_stack",
    "make_regulator",
    "paper_stack",
]
