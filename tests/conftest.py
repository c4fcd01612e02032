"""Shared fixtures. Engine tests run the real LAMMPS engine (never mocked)."""

from __future__ import annotations

from pathlib import Path

import pytest

DATA = Path(__file__).parent / "data"
ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="session")
def tiny_case() -> Path:
    return DATA / "ucs_tiny.toml"


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory, tiny_case):
    """The tiny cylinder run to its stop criterion once per session (about a minute)."""
    from cdem.runner import Runner

    out = tmp_path_factory.mktemp("runs") / "ucs_tiny"
    result = Runner(tiny_case, out, progress=False, echo=None).run()
    return result


def _copy_case(src: Path, dst_dir: Path, replace: dict[str, str] | None = None) -> Path:
    """Copy a case file into ``dst_dir`` with exact text replacements (each must occur)."""
    text = src.read_text()
    for old, new in (replace or {}).items():
        assert old in text, old
        text = text.replace(old, new)
    dst = dst_dir / src.name
    dst.write_text(text)
    return dst


@pytest.fixture(scope="session")
def copy_case():
    return _copy_case
