"""The laws by name: `[controller] law = "<name>"` -> the law's class and its configuration.

A law class has a `Config` (a pydantic model whose `law` field is `Literal["<name>"]`; its
fields and defaults are the keys of [controller] for that law) and is built as
``cls(trajectory, period, config, g=g)``. The package's laws are listed in SHIPPED; others
are found through the Python entry-point group ``twolink.laws`` (docs/extending.md).
"""

from __future__ import annotations

import functools
import warnings
from importlib.metadata import entry_points
from typing import Annotated, Union

from pydantic import Field

from .adaptive import AdaptiveLaw
from .base import ControlLaw
from .fuzzy_adaptive import FuzzyAdaptiveLaw
from .robust import RobustLaw

ENTRY_POINT_GROUP = "twolink.laws"

SHIPPED: tuple[type[ControlLaw], ...] = (
    RobustLaw,
    AdaptiveLaw,
    FuzzyAdaptiveLaw,
)


def law_name(cls) -> str:
    """The name a law class answers to: the only value of its Config's `law` field."""
    return cls.Config.model_fields["law"].default


@functools.cache
def laws() -> dict[str, type[ControlLaw]]:
    """Every law by name: the shipped ones, then those of installed plug-ins (entry points of
    the group ``twolink.laws``, ``<name> = "<module>:<class>"``). A plug-in that cannot be
    loaded, or that reuses a name, is left out with a warning naming it."""
    found = {law_name(cls): cls for cls in SHIPPED}
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        try:
            cls = ep.load()
            name = law_name(cls)
        except Exception as exc:  # a broken plug-in must not stop the shipped laws
            warnings.warn(f"{ENTRY_POINT_GROUP}: {ep.name} = {ep.value!r} not loaded: "
                          f"{type(exc).__name__}: {exc}", stacklevel=2)
            continue
        if name != ep.name or name in found:
            warnings.warn(f"{ENTRY_POINT_GROUP}: {ep.name} = {ep.value!r} not loaded: its Config "
                          f"says law = {name!r}" + (", a name already taken" if name in found else ""),
                          stacklevel=2)
            continue
        found[name] = cls
    return found


def controller_config():
    """The type of a scenario's [controller] table: one model per law, chosen by `law`."""
    configs = tuple(cls.Config for cls in laws().values())
    return Annotated[Union[configs], Field(discriminator="law")]


def build_law(scenario) -> ControlLaw:
    """The ControlLaw of a scenario's [controller] and [trajectory] tables, at its control
    period and with its plant's gravity."""
    config = scenario.controller
    cls = laws()[config.law]
    return cls(scenario.trajectory, scenario.run.period, config, g=scenario.plant.resolved()["g"])
