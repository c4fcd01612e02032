"""Fuzzing a finished run folder: every file cdem reads is, in turn, cut in half, linked to /dev/zero, given two
swapped columns and given non-finite values (and some are replaced by a FIFO, a 2 GB sparse file or a link out
of the folder). The report and the readers of the Python API then run in-process on the broken folder, and each
must either succeed or raise the project's own one-line error naming a file of the folder: never another
exception, never a peak resident memory more than MEMORY_BOUND above what the process held before the call
(Linux's VmHWM, reset through /proc/self/clear_refs before each call), never a hang (each call has
CASE_SECONDS).

The folder is tests/data/small_run (the tiny cylinder's files, tests/scripts/make_small_run.py). Figures and the
offscreen VTK picture are not drawn (their writers are stubbed): what is fuzzed is what reads the folder.
No engine runs; the whole module takes about 30 s on a 2-core machine.
"""

from __future__ import annotations

import io
import json
import os
import re
import shutil
import signal
from pathlib import Path

import numpy as np
import pytest

import cdem
from cdem.errors import CaseError, CdemError

SMALL_RUN = Path(__file__).parent / "data" / "small_run"
FILES = sorted(p.relative_to(SMALL_RUN).as_posix() for p in SMALL_RUN.rglob("*") if p.is_file())
MUTATIONS = ("truncate", "dev_zero", "swap_columns", "non_finite")
EXTRA = [
    ("history.csv", "fifo"),
    ("summary.json", "fifo"),
    ("dumps/atoms.initial.dump", "fifo"),
    ("specimen/specimen.data", "sparse_2g"),
    ("dumps/atoms.final.dump", "sparse_2g"),
    ("history.csv", "sparse_2g"),
    ("run.json", "link_outside"),
    ("broken_bonds.dump", "link_outside"),
    ("dumps/atoms.peak.dump", "link_inside"),
]
CASES = [(f, m) for f in FILES for m in MUTATIONS] + EXTRA
MEMORY_BOUND = 256 * 2**20  # bytes of resident memory one call may add at its peak
CASE_SECONDS = 60  # a call that takes longer hangs


def _swap_text_columns(text: str, sep: str | None, skip) -> str:
    out = []
    for line in text.splitlines(keepends=True):
        parts = line.rstrip("\n").split(sep)
        if not skip(line) and len(parts) >= 2:
            parts[0], parts[1] = parts[1], parts[0]
            line = (sep or " ").join(parts) + "\n"
        out.append(line)
    return "".join(out)


def _non_finite_text(text: str, pattern: str, value: str) -> str:
    """The middle match of ``pattern`` (a number in a data row) replaced by ``value``."""
    hits = list(re.finditer(pattern, text, flags=re.M))
    m = hits[len(hits) // 2]
    return text[: m.start(1)] + value + text[m.end(1) :]


def _npz(path: Path, change) -> None:
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    change(arrays)
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    path.write_bytes(buf.getvalue())


def _swap_npz(a: dict) -> None:
    a["keys"], a["step"] = a["step"], a["keys"]


def _inf_npz(a: dict) -> None:
    k = next(k for k, v in a.items() if v.dtype.kind == "f")
    a[k] = a[k].copy()
    a[k][len(a[k]) // 2] = np.inf


def _json_swap(text: str) -> str:
    d = json.loads(text)
    keys = list(d)
    d[keys[0]], d[keys[1]] = d[keys[1]], d[keys[0]]
    return json.dumps(d)


def mutate(folder: Path, rel: str, how: str, tmp: Path) -> None:
    p = folder / rel
    if how == "truncate":
        data = p.read_bytes()
        p.write_bytes(data[: len(data) // 2])
    elif how == "dev_zero":
        p.unlink()
        p.symlink_to("/dev/zero")
    elif how == "fifo":
        p.unlink()
        os.mkfifo(p)
    elif how == "sparse_2g":
        with open(p, "r+b") as fh:
            fh.truncate(2 * 2**30)
    elif how == "link_outside":
        outside = tmp / "outside" / Path(rel).name
        outside.parent.mkdir(exist_ok=True)
        shutil.copyfile(p, outside)
        p.unlink()
        p.symlink_to(outside)
    elif how == "link_inside":  # a link that stays inside the folder is read
        p.unlink()
        p.symlink_to("atoms.final.dump")
    elif p.suffix == ".npz":
        _npz(p, _swap_npz if how == "swap_columns" else _inf_npz)
    else:
        p.write_text(_text_mutation(p.read_text(), p.suffix, how))


def _text_mutation(text: str, suffix: str, how: str) -> str:
    swap = how == "swap_columns"
    if suffix == ".json":
        return _json_swap(text) if swap else re.sub(r"(?<=: )-?\d+\.\d+(e-?\d+)?", "NaN", text, count=1)
    if suffix == ".toml":  # two values of the [specimen] section swapped, or the first float made nan
        if swap:
            return text.replace('shape = "cylinder"\ndiameter = 0.04', 'shape = 0.04\ndiameter = "cylinder"')
        return re.sub(r"= \d+\.\d+", "= nan", text, count=1)
    if suffix == ".csv":
        if swap:
            return _swap_text_columns(text, ",", lambda line: line.startswith("step"))
        return _non_finite_text(text, r"^[^,\n]*,[^,\n]*,([^,\n]*),", "inf")
    # dumps and the data file: rows of numbers separated by spaces
    if swap:
        return _swap_text_columns(text, " ", lambda line: not line[:1].isdigit() or len(line.split()) < 4)
    return _non_finite_text(text, r"^\d+ \S+ \S+ (\S+) ", "nan")


def _entry_points(folder: Path):
    """(name, call) of what reads a run folder: the Python API's readers, then the whole report."""
    from cdem.postproc.run_folder import RunFolder  # noqa: PLC0415
    from cdem.postproc.universe import universe  # noqa: PLC0415
    from cdem.report import make_report  # noqa: PLC0415

    yield "open_run().summary", lambda: cdem.open_run(folder).summary
    yield "open_run().history", lambda: cdem.open_run(folder).history
    yield "open_run().cracks", lambda: cdem.open_run(folder).cracks
    yield "open_run().frames()", lambda: sum(1 for _ in cdem.open_run(folder).frames())
    yield "RunFolder.bonds_at_start", lambda: RunFolder(folder).bonds_at_start
    yield "universe", lambda: universe(folder).trajectory[-1]
    yield "make_report", lambda: make_report(folder)


def _one_line(exc: CdemError, folder: Path) -> bool:
    lines = str(exc).splitlines()
    if isinstance(exc, CaseError):  # one line per bad key, each naming the case file
        return bool(lines) and all(str(folder) in line for line in lines)
    return len(lines) == 1 and str(folder) in lines[0]


@pytest.fixture(scope="module", autouse=True)
def no_pictures():
    """Figures and the VTK picture are not drawn (what is fuzzed is the reading)."""
    from matplotlib.figure import Figure  # noqa: PLC0415

    import cdem.report  # noqa: PLC0415

    mp = pytest.MonkeyPatch()
    mp.setattr(Figure, "savefig", lambda self, path, **kw: Path(path).write_bytes(b""))
    mp.setattr(Figure, "tight_layout", lambda self, **kw: None)
    mp.setattr(cdem.report, "draw_section", lambda *a, **kw: None)
    yield
    mp.undo()


def _alarm(signum, frame):
    raise TimeoutError(f"a call ran past {CASE_SECONDS} s")


def _kb(field: str) -> int:
    with open("/proc/self/status") as fh:
        return next(int(line.split()[1]) for line in fh if line.startswith(field + ":"))


def _reset_peak() -> int:
    """Reset the peak resident memory (VmHWM) to the present one (VmRSS) and return it, in bytes."""
    with open("/proc/self/clear_refs", "w") as fh:
        fh.write("5")
    return _kb("VmRSS") * 1024


@pytest.mark.skipif(not Path("/proc/self/clear_refs").exists(), reason="needs Linux's /proc/self/clear_refs")
@pytest.mark.parametrize("rel,how", CASES, ids=[f"{f}-{m}" for f, m in CASES])
def test_a_broken_file_is_read_or_refused_in_one_line(rel, how, tmp_path):
    folder = tmp_path / "run"
    shutil.copytree(SMALL_RUN, folder)
    mutate(folder, rel, how, tmp_path)
    old = signal.signal(signal.SIGALRM, _alarm)
    try:
        for name, call in _entry_points(folder):
            base = _reset_peak()
            signal.alarm(CASE_SECONDS)
            try:
                call()
            except CdemError as exc:
                assert _one_line(exc, folder), f"{name}: not one line naming the folder's file: {exc}"
            finally:
                signal.alarm(0)
            added = _kb("VmHWM") * 1024 - base
            assert added < MEMORY_BOUND, (
                f"{name}: {added / 2**20:.0f} MB more at the peak, the bound is {MEMORY_BOUND / 2**20:.0f}"
            )
    finally:
        signal.signal(signal.SIGALRM, old)
