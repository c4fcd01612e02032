"""The committed calibration records still hold: the final compression test of each, rerun on one rank as
the calibration ran it, packs the same specimen (fingerprint) and gives fc and E within 2 % of the record.
Long: about 6 min on 2 cores for the three records (`make test-long`; `make bench-calibration` prints it)."""

from __future__ import annotations

from pathlib import Path

import pytest

from cdem.record_studies import RECHECK_TOLERANCE, recheck

RECORDS = sorted((Path(__file__).resolve().parent.parent / "cases" / "calibration").glob("*.calibration.json"))


@pytest.mark.engine
@pytest.mark.long
@pytest.mark.parametrize("record", RECORDS, ids=[p.name.split(".")[0] for p in RECORDS])
def test_record_reruns_to_within_two_percent(record, tmp_path, monkeypatch):
    monkeypatch.chdir(Path(__file__).resolve().parent.parent)  # records name their case from the project root
    r = recheck(record, tmp_path, progress=False)
    assert r["fingerprint_now"] == r["fingerprint_recorded"], (
        "the specimen generator no longer builds the record's specimen"
    )
    assert abs(r["relative_change"]["fc"]) <= RECHECK_TOLERANCE and abs(r["relative_change"]["E"]) <= RECHECK_TOLERANCE
