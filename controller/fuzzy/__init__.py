"""The fuzzy gain scheduler (docs/paper.md §7): schedulers as data (Table 1 is the default file),
the scikit-fuzzy reference and the fast evaluator the control law runs.

The scikit-fuzzy reference is imported on first use: importing scikit-fuzzy costs about a
second, which a control run does not need.
"""

from .fast import FuzzyScheduler, paper_scheduler
from .rules import OUTPUTS, read_rules
from .scheduler_file import TABLE1_FILE, SchedulerSpec, load_scheduler, write_scheduler

_REFERENCE = ("paper_control_system", "paper_simulation", "reference_gains")

__all__ = ["FuzzyScheduler", "OUTPUTS", "SchedulerSpec", "TABLE1_FILE", "load_scheduler",
           "paper_scheduler", "read_rules", "write_scheduler", *_REFERENCE]


def __getattr__(name):
    if name in _REFERENCE:
        from . import reference
        return getattr(reference, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
