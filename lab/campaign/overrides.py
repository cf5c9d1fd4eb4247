"""Dotted-path overrides of a scenario: ``fault_params.magnitude_m``, ``vision_delay_s``,
``controllers.ftc1.params.ka_pos``, ``detector_params.w.1``, ``airframe.mass_kg``.

A path walks the frozen ``Scenario`` dataclass (fields), its airframe (fields, validated), its
mappings (keys; a new key may be added at the end of a path, e.g. a plugin parameter the
scenario leaves at its default) and tuples (integer indices), and returns a new spec with the
value replaced. An unknown field, a missing intermediate key, a bad index or a value of the
wrong type raises ``OverrideError``
naming the path and what is allowed. Plugin parameter names are checked when the plugin is
built (``lab.campaign.expand.validate``).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any

from pydantic import BaseModel, ValidationError

from gcs.scenarios import SCENARIOS, Scenario


class OverrideError(ValueError):
    """An override path or value that does not fit the scenario."""


def _check_type(path: str, old: Any, new: Any) -> Any:
    """``new`` if it has the kind of ``old`` (int -> float allowed), else OverrideError."""
    if old is None or isinstance(old, Mapping):
        return new
    if isinstance(old, bool):
        if not isinstance(new, bool):
            raise OverrideError(f"{path}: expected true/false, got {new!r}")
        return new
    if isinstance(old, int | float):
        if isinstance(new, bool) or not isinstance(new, int | float):
            raise OverrideError(f"{path}: expected a number, got {new!r}")
        if not math.isfinite(float(new)):
            raise OverrideError(f"{path}: expected a finite number, got {new!r}")
        return type(old)(new) if isinstance(old, float) else new
    if isinstance(old, str):
        if not isinstance(new, str):
            raise OverrideError(f"{path}: expected a string, got {new!r}")
        return new
    if isinstance(old, tuple):
        if not isinstance(new, list | tuple):
            raise OverrideError(f"{path}: expected a list, got {new!r}")
        return tuple(new)
    return new


def _set(obj: Any, parts: list[str], value: Any, done: str) -> Any:
    head, rest = parts[0], parts[1:]
    here = f"{done}.{head}" if done else head
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        names = [f.name for f in dataclasses.fields(obj)]
        if head not in names:
            raise OverrideError(f"{here}: unknown field; allowed: {', '.join(names)}")
        old = getattr(obj, head)
        new = _set(old, rest, value, here) if rest else _check_type(here, old, value)
        return dataclasses.replace(obj, **{head: new})
    if isinstance(obj, BaseModel):
        names = list(type(obj).model_fields)
        if head not in names:
            raise OverrideError(f"{here}: unknown field; allowed: {', '.join(names)}")
        old = getattr(obj, head)
        new = _set(old, rest, value, here) if rest else _check_type(here, old, value)
        try:
            return type(obj).model_validate(obj.model_dump() | {head: new})
        except ValidationError as err:
            raise OverrideError(f"{here}: {err.errors()[0]['msg']}") from None
    if isinstance(obj, Mapping):
        if rest and head not in obj:
            raise OverrideError(f"{here}: no such key; have: {', '.join(map(str, obj)) or '-'}")
        old = obj.get(head)
        new = _set(old, rest, value, here) if rest else _check_type(here, old, value)
        return MappingProxyType({**obj, head: new})
    if isinstance(obj, tuple | list):
        try:
            i = int(head)
            old = obj[i]
        except (ValueError, IndexError):
            raise OverrideError(f"{here}: index out of range 0..{len(obj) - 1}") from None
        new = _set(old, rest, value, here) if rest else _check_type(here, old, value)
        return tuple(new if j == i else v for j, v in enumerate(obj))
    raise OverrideError(f"{done}: is a {type(obj).__name__}, cannot go into {head!r}")


PLUGIN_PARAMS = {
    "fault": "fault_params",
    "ground_effect": "ground_effect_params",
    "detector": "detector_params",
}
"""Plugin-name fields and their parameter mappings: swapping the plugin drops the old
plugin's parameters (the new one starts from its defaults; later overrides add to them)."""


def apply_override(spec: Scenario, path: str, value: Any) -> Scenario:
    """``spec`` with the value at dotted ``path`` replaced (see the module)."""
    parts = path.split(".")
    if not all(parts):
        raise OverrideError(f"{path!r}: empty path component")
    if parts[0] == "name":
        raise OverrideError("name: the scenario name cannot be overridden")
    params = PLUGIN_PARAMS.get(path)
    if params is not None and getattr(spec, path) != value:
        spec = _set(spec, [params], MappingProxyType({}), "")
    try:
        return _set(spec, parts, value, "")
    except OverrideError:
        raise
    except ValueError as err:  # Scenario.__post_init__ on the replaced spec
        raise OverrideError(f"{path}={value!r}: {err}") from None


def build_spec(scenario: str, overrides: Mapping[str, Any]) -> Scenario:
    """The built-in ``scenario`` with ``overrides`` applied in order."""
    if scenario not in SCENARIOS:
        raise OverrideError(f"unknown scenario {scenario!r}; choose one of: {', '.join(SCENARIOS)}")
    spec = SCENARIOS[scenario]()
    for path, value in overrides.items():
        spec = apply_override(spec, path, value)
    return spec
