"""Reader of a run folder's history.csv and metadata."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd

from cdem.errors import RunFolderError


def read_history(folder: str | Path) -> pd.DataFrame:
    path = Path(folder) / "history.csv"
    if not path.exists():
        raise RunFolderError(f"{path}: no history (has `cdem run` finished in this folder?)")
    return pd.read_csv(path)


def read_json(folder: str | Path, name: str) -> dict:
    path = Path(folder) / name
    if not path.exists():
        raise RunFolderError(f"{path}: missing")
    return json.loads(path.read_text())
