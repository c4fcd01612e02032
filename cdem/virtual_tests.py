"""The virtual tests of a calibration (the lab tests that name a ``Calibration``): each as a case on the
calibration cylinder, built from a calibrated case's resolved TOML. ``cdem calibrate`` runs them and a
calibration record (``cdem.calibration_record``) is checked against them.
"""

from __future__ import annotations

import copy
from typing import Any

from cdem.errors import CdemError
from cdem.labtests import LAB_TESTS

VIRTUAL_TESTS = {t.calibration.name: t for t in LAB_TESTS.values() if t.calibration is not None}


def virtual_case_data(data: dict[str, Any], test: str, geometry: tuple[float, float], name: str) -> dict[str, Any]:
    """Resolved TOML of one virtual test on the calibration cylinder: the case's meta (seed), grading,
    material, contacts, bonds and packing; the test's own loading; no rollers, steel, reference, spheres."""
    keep = ("meta", "grading", "material", "contacts", "bonds", "packing")
    d = {k: copy.deepcopy(data[k]) for k in keep if k in data}
    d["meta"]["name"] = name
    d["meta"].pop("calibration", None)  # a virtual test is what a record is made of, not a calibrated case
    d["meta"]["description"] = f"{test} calibration test of {data['meta'].get('name', '')}"
    d["specimen"] = {"shape": "cylinder", "diameter": geometry[0], "height": geometry[1]}
    if test not in VIRTUAL_TESTS:
        raise CdemError(f"unknown virtual test {test!r}; the calibration's tests are {', '.join(VIRTUAL_TESTS)}")
    specimen, d["loading"] = VIRTUAL_TESTS[test].calibration.loading(data.get("loading", {}), geometry)
    d["specimen"].update(specimen)
    spacing = {k: v for k, v in data.get("output", {}).items() if k in ("history_every", "history_interval")}
    d["output"] = {**(spacing or {"history_every": 200}), "dump_every": 0, "checkpoint_every": 0}
    return d
