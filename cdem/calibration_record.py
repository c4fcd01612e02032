"""A calibration record (the JSON ``cdem calibrate`` writes) and the cases it vouches for.

A calibrated case names its record with ``meta.calibration``. The record holds, for the virtual tests of
its best iteration, the specimen hash (what decides the specimen: grading, packing, gaps, seed, size),
the specimen fingerprint (a hash of the spheres and bonds actually built) and the toolkit version.

The record is read and validated by ``cdem.generator.record_model`` (a bounded read, then a pydantic model
in the case's style); ``case_record`` gives the record a case names, or one line naming the case, its
``meta.calibration`` and the record's file and key at fault.

- ``record_warnings``: before a run, is this case still the concrete the record calibrated? It rebuilds
  the case's own compression virtual test (no engine) and compares its specimen hash (seed aside: another
  seed is another specimen of the same concrete) and the micro parameters with the record's.

It sits between the lab tests and the studies: it imports no study, and the runner, the API, the sweep and
the calibration import it. Rerunning a record and writing a seed study's scatter into it are studies:
``cdem.record_studies``.
"""

from __future__ import annotations

import copy
import math
from pathlib import Path
from typing import Any

from cdem import __version__
from cdem.errors import CaseError, RecordError
from cdem.generator.case import specimen_hash
from cdem.generator.case_file import resolved_case_data
from cdem.generator.record_model import read_record
from cdem.labtests import parse_case
from cdem.virtual_tests import virtual_case_data


def record_path(case_file: str | Path, data: dict[str, Any]) -> Path | None:
    """The record a case names (``meta.calibration``, relative to the case file), or None."""
    rel = data.get("meta", {}).get("calibration")
    return None if rel is None else (Path(case_file).parent / rel)


def case_record(case_file: str | Path, data: dict[str, Any] | None = None) -> tuple[Path, dict[str, Any]] | None:
    """The record a case names (``data``: its resolved TOML, read when not given), validated; None when it
    names none. A record that is missing, unreadable or malformed raises RecordError in one line naming
    the case file, ``meta.calibration`` and the record's file and key: `cdem run` refuses such a case
    before any engine starts (`cdem validate` warns)."""
    data = resolved_case_data(case_file) if data is None else data
    path = record_path(case_file, data)
    if path is None:
        return None
    try:
        return path, read_record(path)
    except RecordError as exc:
        raise RecordError(f"{case_file}: meta.calibration = {data['meta']['calibration']!r}: {exc}") from None


def virtual_compression_data(data: dict[str, Any], rec: dict[str, Any], seed: int | None = None) -> dict[str, Any]:
    """The compression virtual test the record ran, built from ``data`` (a resolved case) on the record's
    cylinder; ``seed`` replaces the case's."""
    d = copy.deepcopy(data)
    if seed is not None:
        d["meta"]["seed"] = seed
    # packed on the rank count the record's own was packed on (records made before it was recorded: 1)
    packing_ranks = (rec.get("virtual_tests", {}).get("compression") or {}).get("packing_ranks") or 1
    d.setdefault("packing", {})["ranks"] = packing_ranks
    geometry = (rec["rve"]["diameter_m"], rec["rve"]["height_m"])
    return virtual_case_data(d, "compression", geometry, f"{d['meta'].get('name', 'case')}_check")


def record_warnings(case_file: str | Path) -> list[str]:
    """Warnings for a case that names a calibration record: the record is missing, was made by another
    toolkit version, calibrated another specimen, or holds other micro parameters. [] when all agree or
    the case names no record."""
    data = resolved_case_data(case_file)
    try:
        found = case_record(case_file, data)
    except RecordError as exc:
        return [f"{exc}; the calibration cannot be checked (`cdem run` refuses the case)"]
    if found is None:
        return []
    path, rec = found
    where = f"{case_file}: meta.calibration = {data['meta']['calibration']!r}"
    out = []
    test = rec.get("virtual_tests", {}).get("compression")
    if test is None:
        return [f"{where}: the record holds no specimen hash (made before records carried one); rerun cdem calibrate"]
    if test.get("toolkit_version") != __version__:
        out.append(
            f"{where}: calibrated with cdem {test.get('toolkit_version')}, this is cdem {__version__}; "
            f"`cdem recheck {path}` reruns its final test"
        )
    virtual = virtual_compression_data(data, rec, seed=test["seed"])
    try:
        mine = specimen_hash(parse_case(virtual, f"{case_file} (calibration cylinder)"))
    except CaseError as exc:  # the record's cylinder (rve) with this case's concrete is no valid case
        return out + [f"{where}: its calibration cylinder is not a valid case: {'; '.join(str(exc).splitlines())}"]
    if mine != test["specimen_hash"]:
        out.append(
            f"{where}: this case's concrete (grading, packing, bond gap or density) is not the one calibrated: "
            f"specimen hash {mine} of its calibration cylinder, the record's {test.get('specimen_hash')}"
        )
    for dotted, want in rec["parameters"].items():
        section, key = dotted.split(".")
        have = data.get(section, {}).get(key, "bpm" if dotted == "bonds.model" else None)
        same = (
            have == want
            if isinstance(want, str) or want is None or have is None
            else math.isclose(have, want, rel_tol=1e-9)
        )
        if not same:
            out.append(f"{where}: {dotted} = {have!r}, the record calibrated {want!r}")
    return out
