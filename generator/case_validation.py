"""Validating a case's TOML mapping against the case model: every pydantic error as ``dotted.key:
message`` (with the range and unit hints of ``cdem.generator.units`` and a "did you mean" for an unknown
key), integers where the model wants floats, and the [loading] section of the case's lab test. Imports no
``Case``, so that the case model itself (``Case.with_changes``) validates through it.
"""

from __future__ import annotations

import difflib
import re
import typing
from collections.abc import Mapping
from typing import Any, Optional, TypeVar

from pydantic import BaseModel, ValidationError

from cdem.errors import CaseError, CdemError
from cdem.generator.loading_section import DEFAULT_TEST, FolderLoading, Loading
from cdem.generator.units import range_hint

CaseT = TypeVar("CaseT", bound=BaseModel)


def dotted_location(loc: tuple[Any, ...]) -> str:
    """A pydantic error location as a case key: ``bonds.tensile_strength``, ``rollers[1].x``."""
    parts: list[str] = []
    for item in loc:
        if isinstance(item, int):
            parts[-1] = f"{parts[-1]}[{item}]" if parts else f"[{item}]"
        else:
            parts.append(str(item))
    return ".".join(parts)


def error_message(err: Mapping[str, Any]) -> str:
    """A pydantic error in the case files' words: the bound, the value given and a unit hint."""
    kind = err["type"]
    ctx = err.get("ctx") or {}
    got = err.get("input")
    if kind == "extra_forbidden":
        return "unknown key"
    if kind == "missing":
        return "required key is missing"
    bounds = {
        "greater_than": "> {gt}",
        "greater_than_equal": ">= {ge}",
        "less_than": "< {lt}",
        "less_than_equal": "<= {le}",
    }
    if kind in bounds:
        low = ctx.get("gt", ctx.get("ge"))
        high = ctx.get("lt", ctx.get("le"))
        return f"expected {bounds[kind].format(**ctx)}, got {got!r}" + range_hint(
            dotted_location(err["loc"]), got, _number(low), _number(high)
        )
    msg = err["msg"]
    if msg.startswith("Value error, "):
        msg = msg[len("Value error, ") :]
    if kind not in ("value_error", "assertion_error"):
        msg = f"{msg}, got {got!r}"
    return msg


def _number(value: Any) -> float | None:
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else None


def _coerce_ints(model: type[BaseModel], data: Any) -> Any:
    """TOML writes 1 for 1.0: promote ints to float where the schema wants a float (nothing else)."""
    if not isinstance(data, dict):
        return data
    out = dict(data)
    for name, field in model.model_fields.items():
        if name not in out:
            continue
        ann = field.annotation
        value = out[name]
        sub = _section_type(ann)
        if sub is not None and isinstance(value, list):
            out[name] = [_coerce_ints(sub, v) for v in value]
        elif sub is not None:
            out[name] = _coerce_ints(sub, value)
        elif _wants_float(ann) and isinstance(value, int) and not isinstance(value, bool):
            out[name] = float(value)
        elif _wants_float_list(ann) and isinstance(value, list):
            out[name] = [float(v) if isinstance(v, int) and not isinstance(v, bool) else v for v in value]
    return out


def _section_type(ann):
    """The section model behind ``Model``, ``Optional[Model]`` or ``list[Model]``, else None."""
    for cand in (ann, *typing.get_args(ann)):
        if isinstance(cand, type) and issubclass(cand, BaseModel):
            return cand
    return None


def _wants_float(ann) -> bool:
    return ann is float or ann == Optional[float]


def _wants_float_list(ann) -> bool:
    return ann == list[float]


_FIELD_PREFIX = re.compile(r"^([a-z_][a-z0-9_.\[\]]*): ")


def loading_section(data: dict[str, Any], path: str, sections: Optional[dict[str, type[Loading]]]) -> type[Loading]:
    """The [loading] section class of the test the case names: ``sections`` maps test names to the lab
    tests' sections (``cdem.labtests.SECTIONS``); None takes ``FolderLoading`` (a run folder's copy)."""
    if sections is None:
        return FolderLoading
    loading = data.get("loading") if isinstance(data, dict) else None
    test = loading.get("test", DEFAULT_TEST) if isinstance(loading, dict) else DEFAULT_TEST
    if not isinstance(test, str) or test not in sections:
        raise CaseError(
            path, [("loading.test", f"unknown test {test!r}; the lab tests are {', '.join(sorted(sections))}")]
        )
    return sections[test]


def _did_you_mean(model: type[BaseModel], loc: tuple[Any, ...]) -> str:
    """'; did you mean ...?' for an unknown key at ``loc``: the closest keys its section allows (difflib)."""
    section: Any = model
    for part in loc[:-1]:
        if isinstance(part, int):
            continue
        field = section.model_fields.get(part) if isinstance(section, type) and issubclass(section, BaseModel) else None
        section = _section_type(field.annotation) if field is not None else None
        if section is None:
            return ""
    allowed = list(section.model_fields)
    close = difflib.get_close_matches(str(loc[-1]), allowed, n=1, cutoff=0.6)
    if close:
        return f"; did you mean {close[0]!r}?"
    return f"; the keys of this section are {', '.join(allowed)}"


def validate_case_model(model: type[CaseT], data: Any, path: str) -> CaseT:
    """Validate a parsed TOML mapping with ``model`` (a ``Case[S]``, S the lab test's [loading] section);
    raise CaseError naming every bad key."""
    try:
        return model.model_validate(_coerce_ints(model, data))
    except ValidationError as exc:
        problems: list[tuple[str, str]] = []
        for e in exc.errors():
            key, msg = dotted_location(e["loc"]), error_message(e)
            m = _FIELD_PREFIX.match(msg)
            if m:  # a model-level check that names its field: "passing: ..."
                key = f"{key}.{m.group(1)}" if key else m.group(1)
                msg = msg[m.end() :]
            if e["type"] == "extra_forbidden":
                msg += _did_you_mean(model, e["loc"])
            if (key, msg) not in problems:  # each problem once
                problems.append((key, msg))
        raise CaseError(path, problems) from None


def set_dotted(data: dict[str, Any], dotted: str, value: Any) -> None:
    """Set ``dotted`` (``section.key``) in a case's raw TOML mapping, creating tables on the way."""
    node = data
    keys = dotted.split(".")
    for key in keys[:-1]:
        node = node.setdefault(key, {})
        if not isinstance(node, dict):
            raise CdemError(f"{dotted}: {key} is not a table of the case")
    node[keys[-1]] = value
