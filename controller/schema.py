"""Field types of the validated configurations (scenario sections, law and trajectory
configurations) and the one-line wording of their errors.

A law's or a trajectory's configuration model is used both for its scenario table and for its
Python constructor, so these types accept what a caller in Python has at hand (a tuple, a NumPy
array) as well as what TOML gives (a list), and always store a list of floats.
"""

from __future__ import annotations

from typing import Annotated, Any

import numpy as np
from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, ValidationError


def _real(**bounds) -> Any:
    """A finite real number (an integer is accepted, a string or a bool is not)."""
    return Annotated[float, Field(strict=True, allow_inf_nan=False, **bounds)]


def _as_list(value):
    """A tuple or a NumPy array as a list (of Python floats for an array), anything else as is."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, tuple):
        return list(value)
    return value


def _vector(item, n: int) -> Any:
    return Annotated[list[item], Field(min_length=n, max_length=n), BeforeValidator(_as_list)]


Real = _real()
Positive = _real(gt=0)
NonNegative = _real(ge=0)
Pair = _vector(Real, 2)
PositivePair = _vector(Positive, 2)
Six = _vector(Real, 6)
PositiveSix = _vector(Positive, 6)
NonNegativeSix = _vector(NonNegative, 6)


class Section(BaseModel):
    """A table of a configuration: unknown keys are errors; `lambda` may be given by its alias."""

    model_config = ConfigDict(extra="forbid", populate_by_name=True)


def dotted(loc: tuple) -> str:
    """("controller", "Lambda", 1) -> "controller.Lambda[1]"."""
    key = ""
    for part in loc:
        if isinstance(part, int):
            key += f"[{part}]"
        else:
            key += ("." if key else "") + str(part)
    return key or "(top level)"


def problem(error: dict) -> str:
    """The problem of one pydantic error, in a few words."""
    kind = error["type"]
    if kind == "extra_forbidden":
        return "unknown key"
    if kind == "missing":
        return "required key is missing"
    msg = error["msg"].removeprefix("Value error, ")
    if "input" in error and kind not in ("model_type", "dict_type"):
        msg += f" (got {error['input']!r})"
    return msg


def validated(model: type[BaseModel], params: dict, what: str) -> BaseModel:
    """`model(**params)`, or a ValueError "<what>: <key>: <problem>" on one line."""
    try:
        return model.model_validate(params)
    except ValidationError as exc:
        error = exc.errors()[0]
        raise ValueError(f"{what}: {dotted(error['loc'])}: {problem(error)}") from None
