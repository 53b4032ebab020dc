"""Field types of the validated configurations (scenario sections, law and trajectory
configurations) and the one-line wording of their errors.

A law's or a trajectory's configuration model is used both for its scenario table and for its
Python constructor, so these types accept what a caller in Python has at hand (a tuple, a NumPy
array) as well as what TOML gives (a list), and always store a list of floats.
"""

from __future__ import annotations

import types
import typing
from typing import Annotated, Any, Literal, Union

import numpy as np
from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, ValidationError

from controller.errors import closest, unknown_key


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


_UNIONS = (Union, types.UnionType)


def _tagged_member(members: tuple, tag: Any) -> Any:
    """The model of a tagged union (a law's Config, a trajectory kind) whose tag is ``tag``."""
    for member in members:
        if isinstance(member, type) and issubclass(member, BaseModel):
            for field in member.model_fields.values():
                if typing.get_origin(field.annotation) is Literal and tag in typing.get_args(field.annotation):
                    return member
    return None


def table_keys(model: Any, loc: tuple) -> set[str] | None:
    """The keys of the table at pydantic location ``loc`` inside ``model`` (a field's alias
    where it has one), or None when ``loc`` is not a table of models."""
    kind = model
    for part in loc:
        origin, args = typing.get_origin(kind), typing.get_args(kind)
        if origin is Annotated:
            kind, origin, args = args[0], typing.get_origin(args[0]), typing.get_args(args[0])
        if origin in _UNIONS:
            models = [a for a in args if a is not type(None)]
            kind = models[0] if len(models) == 1 else _tagged_member(args, part)
            if len(models) != 1:
                continue  # the part was the union's tag
            origin, args = typing.get_origin(kind), typing.get_args(kind)
        if isinstance(kind, type) and issubclass(kind, BaseModel):
            fields = {f.alias or name: f for name, f in kind.model_fields.items()}
            field = fields.get(part) or kind.model_fields.get(part)
            if field is None:
                return None
            kind = field.annotation
        elif origin is list and isinstance(part, int):
            kind = args[0]
        elif origin is dict:
            kind = args[1]
        else:
            return None
    if typing.get_origin(kind) in _UNIONS:
        models = [a for a in typing.get_args(kind) if a is not type(None)]
        kind = models[0] if len(models) == 1 else None
    if isinstance(kind, type) and issubclass(kind, BaseModel):
        return {f.alias or name for name, f in kind.model_fields.items()}
    return None


def first_error(errors: list[dict], keys_at=lambda loc: None) -> tuple[dict, str | None]:
    """The error to report of a pydantic ValidationError's ``errors`` and, for an unknown key,
    the closest valid key of its table (``keys_at(loc)``: the keys of the table at ``loc``).

    A required key that is missing while an unknown key of the same table is close to it
    (``alpha`` missing, ``alpah`` given) is the unknown key's fault: that error comes first.
    """
    missing: dict[tuple, list[str]] = {}
    for e in errors:
        if e["type"] == "missing" and e["loc"]:
            missing.setdefault(e["loc"][:-1], []).append(e["loc"][-1])
    for e in errors:
        if e["type"] == "extra_forbidden" and e["loc"]:
            match = closest(e["loc"][-1], missing.get(e["loc"][:-1]))
            if match is not None:
                return e, match
    error = errors[0]
    if error["type"] != "extra_forbidden" or not error["loc"]:
        return error, None
    return error, closest(error["loc"][-1], keys_at(error["loc"][:-1]))


def problem(error: dict, match: str | None = None) -> str:
    """The problem of one pydantic error, in a few words (``match``: the valid key an unknown
    key most likely means, from :func:`first_error`)."""
    kind = error["type"]
    if kind == "extra_forbidden":
        return unknown_key(dotted(error["loc"]), match)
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
        error, match = first_error(exc.errors(), lambda loc: table_keys(model, loc))
        raise ValueError(f"{what}: {dotted(error['loc'])}: {problem(error, match)}") from None
