"""wbc: task-based whole-body control of humanoid robots."""

__version__ = "0.1.0"
