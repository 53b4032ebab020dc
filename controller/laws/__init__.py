"""The control laws of the paper behind one interface (controller.laws.base.ControlLaw), and
the registry that finds a law by its name (controller.laws.registry)."""

from .adaptive import AdaptiveConfig, AdaptiveLaw
from .base import SIGNAL_NAMES, ControlLaw
from .fuzzy_adaptive import FuzzyAdaptiveLaw, FuzzyConfig
from .registry import build_law, laws
from .robust import RobustConfig, RobustLaw

__all__ = ["AdaptiveConfig", "AdaptiveLaw", "ControlLaw", "FuzzyAdaptiveLaw", "FuzzyConfig",
           "RobustConfig", "RobustLaw", "SIGNAL_NAMES", "build_law", "laws"]
