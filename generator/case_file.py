"""Reading case files: TOML with its ``meta.base`` chain, validation with the lab test's [loading]
section, and errors as ``file: dotted.key: message``."""

from __future__ import annotations

import os
import tomllib
from pathlib import Path
from typing import Any, Optional

from cdem.errors import CaseError
from cdem.generator.case import Case
from cdem.generator.case_validation import loading_section, validate_case_model
from cdem.generator.loading_section import Loading
from cdem.io import UnreadableFile, read_user_text


def parse_case(data: dict[str, Any], path: str = "<case>", *, sections: Optional[dict[str, type[Loading]]]) -> Case:
    """Validate a parsed TOML mapping with the [loading] section of its test (``loading_section``);
    raise CaseError naming every bad key."""
    return validate_case_model(Case[loading_section(data, path, sections)], data, path)


CASE_FILE_LIMIT = 1_000_000  # bytes: a case file is a few kB
MAX_NESTING = 8  # tables and arrays within each other
MAX_BASES = 8  # meta.base files in one chain


def _depth(value: Any) -> int:
    """Nesting depth of parsed TOML (tables and arrays), without recursion."""
    deepest, stack = 0, [(value, 0)]
    while stack:
        node, level = stack.pop()
        deepest = max(deepest, level)
        if isinstance(node, dict):
            stack.extend((v, level + 1) for v in node.values())
        elif isinstance(node, list):
            stack.extend((v, level + 1) for v in node)
    return deepest


def _read_toml(path: Path, label: str) -> dict[str, Any]:
    where = "" if str(path) == label else f"base file {path}: "
    try:
        text = read_user_text(path, CASE_FILE_LIMIT)
    except UnreadableFile as exc:
        raise CaseError(label, [("", f"case file: {exc}")]) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CaseError(label, [("", f"{where}not valid TOML: {exc}")]) from None
    except RecursionError:
        raise CaseError(
            label, [("", f"{where}arrays or tables nested too deeply (at most {MAX_NESTING} levels)")]
        ) from None
    if _depth(data) > MAX_NESTING:
        raise CaseError(label, [("", f"{where}arrays or tables nested too deeply (at most {MAX_NESTING} levels)")])
    return data


def _merge(base: dict[str, Any], over: dict[str, Any], top: bool = True) -> dict[str, Any]:
    """``over`` on top of ``base``: tables merge key by key, anything else (numbers, arrays) is
    replaced; a [loading] table that names its ``test`` replaces the base's whole (another test
    takes other keys) and drops the base's [reference] unless this file has its own."""
    out = dict(base)
    if top and "test" in over.get("loading", {}) and "reference" not in over:
        out.pop("reference", None)  # the base's reference values belong to the base's test
    for key, value in over.items():
        whole = top and key == "loading" and isinstance(value, dict) and "test" in value
        mergeable = isinstance(value, dict) and isinstance(out.get(key), dict) and not whole
        out[key] = _merge(out[key], value, top=False) if mergeable else value
    return out


def resolved_case_data(path: str | Path) -> dict[str, Any]:
    """The case file's TOML with its ``meta.base`` chain applied: ``base`` names another case file
    (relative to this one) whose keys this file overrides, table by table."""
    path = Path(path)
    label = str(path)
    data = _read_toml(path, label)
    seen = [path.resolve()]
    while isinstance(data.get("meta"), dict) and "base" in data["meta"]:
        base_name = data["meta"].pop("base")
        if not isinstance(base_name, str):
            raise CaseError(label, [("meta.base", f"must be a file name (string), got {base_name!r}")])
        base_path = (seen[-1].parent / base_name).resolve()
        if base_path in seen:
            raise CaseError(label, [("meta.base", f"{base_name}: the base chain comes back to {base_path}")])
        seen.append(base_path)
        if len(seen) > MAX_BASES + 1:
            raise CaseError(label, [("meta.base", f"more than {MAX_BASES} base files in one chain")])
        base = _read_toml(base_path, label)
        _rebase_calibration(base, base_path.parent, path.parent)
        data = _merge(base, data)
    return data


def _rebase_calibration(data: dict[str, Any], declared_in: Path, case_dir: Path) -> None:
    """A base file's ``meta.calibration`` is relative to the base file: make it relative to the case file."""
    meta = data.get("meta")
    if isinstance(meta, dict) and isinstance(meta.get("calibration"), str):
        meta["calibration"] = os.path.relpath((declared_in / meta["calibration"]).resolve(), case_dir.resolve())


def read_case(path: str | Path, *, sections: Optional[dict[str, type[Loading]]]) -> Case:
    """Read and validate a case file (with its ``meta.base`` chain, if any); ``sections`` as in
    ``parse_case``. The case knows its file (``Case.source``). ``cdem.labtests.load_case``, the one every
    caller uses, passes the lab tests' sections."""
    case = parse_case(resolved_case_data(path), str(path), sections=sections)
    case.set_source(Path(path))
    return case
