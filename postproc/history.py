"""Reader of a run folder's history.csv and metadata."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd

from cdem.errors import RunFolderError
from cdem.paths import RunPaths


def read_history(folder: str | Path) -> pd.DataFrame:
    path = RunPaths(Path(folder)).history
    if not path.exists():
        raise RunFolderError(f"{path}: no history (has `cdem run` finished in this folder?)")
    try:
        df = pd.read_csv(path, on_bad_lines="error")
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError, ValueError) as exc:
        raise RunFolderError(f"{path}: corrupt history ({type(exc).__name__}: {str(exc).splitlines()[0]})") from None
    if df.empty or "step" not in df:
        raise RunFolderError(f"{path}: corrupt history (no rows or no step column)")
    numeric = df.apply(pd.to_numeric, errors="coerce")
    if numeric.isna().any().any() and not df.isna().equals(numeric.isna()):
        bad = int(numeric.isna().any(axis=1).to_numpy().argmax()) + 2
        raise RunFolderError(f"{path}: corrupt history (line {bad} holds a value that is not a number)")
    return numeric


def read_json(folder: str | Path, name: str) -> dict:
    path = Path(folder) / name
    if not path.exists():
        raise RunFolderError(f"{path}: missing")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (ValueError, UnicodeDecodeError) as exc:
        raise RunFolderError(f"{path}: corrupt JSON ({type(exc).__name__}: {exc})") from None
    if not isinstance(data, dict):
        raise RunFolderError(f"{path}: corrupt JSON (not an object)")
    return data
