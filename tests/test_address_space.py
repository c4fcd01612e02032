"""The report and `cdem vtk` under an address-space limit (`ulimit -v`), as on a cluster's login node.

The offscreen picture is drawn in a child process, whose OpenGL driver ends it with a segmentation fault
where it cannot map its buffers: the command goes on without the picture and says why. Below what the
report's libraries need, the report stops with one line that names the limit. Run on the small run
folder of tests/data (the tiny cylinder's files; tests/scripts/make_small_run.py).
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

SMALL_RUN = Path(__file__).parent / "data" / "small_run"
GIB_KB = 1024 * 1024  # ulimit -v counts kB


def _limited(cmd: list[str], limit_kb: int) -> subprocess.CompletedProcess:
    """``cmd`` under `ulimit -v limit_kb` (set in the child before it starts)."""
    import resource

    def limit():
        resource.setrlimit(resource.RLIMIT_AS, (limit_kb * 1024, limit_kb * 1024))

    return subprocess.run(cmd, capture_output=True, text=True, timeout=600, preexec_fn=limit)


@pytest.fixture
def run_copy(tmp_path) -> Path:
    folder = tmp_path / "small_run"
    shutil.copytree(SMALL_RUN, folder)
    return folder


def test_the_report_and_its_picture_run_under_two_and_a_half_gib(run_copy):
    res = _limited([sys.executable, "-m", "cdem.cli", "report", str(run_copy)], int(2.5 * GIB_KB))
    assert res.returncode == 0, res.stdout + res.stderr
    assert (run_copy / "particles_end.png").stat().st_size > 10_000
    assert "](particles_end.png)" in (run_copy / "report.md").read_text()


def test_a_renderer_that_cannot_start_costs_the_picture_only(run_copy):
    """1.2 GiB: the libraries of `cdem vtk` load, the renderer's child crashes; the VTK files are written,
    the picture is left out with a warning that names the limit, and nothing crashes the command."""
    res = _limited([sys.executable, "-m", "cdem.cli", "vtk", str(run_copy)], int(1.2 * GIB_KB))
    assert res.returncode == 0, res.stdout + res.stderr
    out = run_copy / "analysis" / "vtk"
    assert (out / "particles.pvd").exists() and not (out / "particles_end.png").exists()
    warning = [line for line in res.stdout.splitlines() if line.startswith("warning: particles_end.png not drawn")]
    assert len(warning) == 1 and "ulimit -v" in warning[0] and "open them in ParaView" in warning[0], res.stdout


def test_a_report_below_what_its_libraries_need_says_so_before_and_after(run_copy):
    """0.9 GiB: a warning before anything starts, then one line when a library cannot be mapped."""
    res = _limited([sys.executable, "-m", "cdem.cli", "report", str(run_copy)], int(0.9 * GIB_KB))
    assert res.returncode == 1
    assert "Traceback" not in res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 2, res.stderr
    assert lines[0].startswith("warning: cdem report: this session may map at most 0.9 GiB of address space")
    assert (
        lines[1].startswith("error: cdem report ran out of memory")
        and "0.9 GiB of address space (ulimit -v)" in lines[1]
    )


def test_the_picture_without_a_limit_is_drawn_in_its_child(run_copy, tmp_path):
    from cdem.postproc.picture import draw_picture
    from cdem.postproc.vtk_export import export_vtk

    vdir = tmp_path / "vtk"
    export_vtk(run_copy, vdir)
    said = []
    assert draw_picture(run_copy, vdir / "picture.png", vdir=vdir, root=vdir, echo=said.append) == vdir / "picture.png"
    assert said == [] and (vdir / "picture.png").stat().st_size > 10_000
