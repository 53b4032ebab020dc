"""The fuzzy gain scheduler of Table 1 (docs/paper.md §7): the rules as data, the scikit-fuzzy
reference and the fast evaluator the control law runs.

The scikit-fuzzy reference is imported on first use: importing scikit-fuzzy costs about a
second, which a control run does not need.
"""

from .fast import FuzzyScheduler, paper_scheduler
from .rules import OUTPUTS, RULES_CSV, read_rules

_REFERENCE = ("paper_control_system", "paper_simulation", "reference_gains")

__all__ = ["FuzzyScheduler", "OUTPUTS", "RULES_CSV", "paper_scheduler", "read_rules", *_REFERENCE]


def __getattr__(name):
    if name in _REFERENCE:
        from . import reference
        return getattr(reference, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
