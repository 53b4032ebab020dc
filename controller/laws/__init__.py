"""The control laws of the paper behind one interface (controller.laws.base.ControlLaw)."""

from .adaptive import AdaptiveLaw
from .base import SIGNAL_NAMES, ControlLaw
from .fuzzy_adaptive import FuzzyAdaptiveLaw
from .robust import RobustLaw

__all__ = ["AdaptiveLaw", "ControlLaw", "FuzzyAdaptiveLaw", "RobustLaw", "SIGNAL_NAMES"]
