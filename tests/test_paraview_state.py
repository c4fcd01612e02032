"""The ParaView state script of `cdem vtk` (open_in_paraview.py): its file names against the .vtp files it
opens, and the script loaded in the real ParaView (Debian's, under xvfb-run pvpython) where it is installed."""

from __future__ import annotations

import contextlib
import io
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from cdem.postproc.paraview_state import STATE_SCRIPT, state_script


def _no_absolute_path(text: str, where: Path) -> None:
    assert str(where) not in text and str(where.resolve()) not in text
    assert not re.search(r"""["'](/|[A-Za-z]:[\\/])""", text), "an absolute path in a string"


@pytest.fixture(scope="module")
def vtk_run(tiny_run, tmp_path_factory):
    """`cdem vtk` of the tiny cylinder into a folder of its own: (that folder, what it printed)."""
    from cdem.cli import main

    out = tmp_path_factory.mktemp("vtk")
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        assert main(["vtk", str(tiny_run.out), "--out", str(out)]) == 0
    return out, printed.getvalue()


@pytest.mark.engine
def test_cdem_vtk_writes_and_announces_the_state_script(vtk_run):
    out, printed = vtk_run
    script = out / STATE_SCRIPT
    assert script.is_file()
    assert f"ParaView state script: {script}" in printed
    assert f"paraview --script={STATE_SCRIPT}" in printed and "Load State" in printed
    text = script.read_text()
    compile(text, str(script), "exec")
    _no_absolute_path(text, out)
    # every .pvd written (the tiny run has cracks) and the walls, and only those, by their names beside the script
    named = set(re.findall(r'here\("([\w.]+)"\)', text))
    assert (
        named
        == {p.name for p in out.glob("*.pvd")} | {"walls.vtp"}
        == {"particles.pvd", "bonds.pvd", "cracks.pvd", "walls.vtp"}
    )
    assert all((script.parent / n).is_file() for n in named)


def test_state_script_of_a_run_without_cracks_or_walls():
    """Only the series a run has: no cracks and no walls, times in steps."""
    text = state_script(
        title="plain",
        n_particles=10,
        displacement_range=(0.0, 0.0),
        time_in_seconds=False,
        bonds=True,
        cracks=False,
        crack_modes=None,
        walls=None,
    )
    compile(text, STATE_SCRIPT, "exec")
    assert "cracks.pvd" not in text and '"mode"' not in text and "walls.vtp" not in text
    assert set(re.findall(r'here\("([\w.]+)"\)', text)) == {"particles.pvd", "bonds.pvd"}
    assert 'clock.Format = "step {time:.0f}"' in text


def test_cracks_without_a_mode_array_are_coloured_by_step():
    text = state_script(
        title="old",
        n_particles=200_000,
        displacement_range=(0.0, 1e-3),
        time_in_seconds=True,
        bonds=False,
        cracks=True,
        crack_modes=None,
        walls="rollers",
    )
    compile(text, STATE_SCRIPT, "exec")
    assert '("CELLS", "step")' in text and '"mode"' not in text and "rollers" in text
    assert "ThetaResolution = 6" in text  # coarser spheres for a big assembly


PVPYTHON = shutil.which("pvpython")
XVFB = shutil.which("xvfb-run")


def _in_paraview(folder: Path, picture: Path, report: Path, *flags: str) -> dict:
    """What tests/scripts/paraview_check.py found when ParaView loaded the folder's state script."""
    import json

    cmd = [
        XVFB,
        "-a",
        PVPYTHON,
        str(Path(__file__).parent / "scripts" / "paraview_check.py"),
        str(folder),
        str(picture),
        str(report),
        *flags,
    ]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    if res.returncode != 0 and "Signal: SIGABRT" in res.stderr and not report.exists():
        # Debian's pvpython aborted once (of many runs) while starting under a loaded machine's Xvfb: one retry
        res = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    return json.loads(report.read_text())


NO_PARAVIEW = (
    "ParaView is not installed (Debian: apt-get install paraview python3-paraview xvfb xauth, or "
    "`make test-paraview`, which installs it where it may and runs these tests)"
)


@pytest.mark.engine
@pytest.mark.skipif(PVPYTHON is None or XVFB is None, reason=NO_PARAVIEW)
def test_a_state_loaded_without_its_file_in_a_moved_folder_opens_that_folders_files(vtk_run, tmp_path):
    """File > Load State may run the script without __file__: from the folder as the current directory it
    opens the files there, also in a copy of the folder elsewhere."""
    out, _ = vtk_run
    moved = tmp_path / "elsewhere"
    shutil.copytree(out, moved)
    found = _in_paraview(moved, tmp_path / "moved.png", tmp_path / "moved.json", "--loaded")
    assert found["files"] and {Path(f).parent for f in found["files"]} == {moved}


@pytest.mark.engine
@pytest.mark.skipif(PVPYTHON is None or XVFB is None, reason=NO_PARAVIEW)
def test_the_state_script_loads_in_the_real_paraview(vtk_run, tmp_path):
    """Debian's ParaView (5.11) under xvfb-run builds the scene the script describes and saves a picture: the
    particles, bonds, cracks, walls and the clock; two scalar bars in different corners; the displacement's
    colour range from the 2nd to the 98th percentile of the last frame."""
    import matplotlib.image as mpimg

    from cdem.postproc.vtk_export import displacement_range, read_vtp

    out, _ = vtk_run
    picture, report = tmp_path / "scene.png", tmp_path / "scene.json"
    found = _in_paraview(out, picture, report)
    assert {Path(f).parent for f in found["files"]} == {out}
    assert {"particles.pvd", "spheres", "bonds.pvd", "cracks.pvd", "walls.vtp", "time"} <= set(found["sources"])
    bars = {b["array"]: b for b in found["scalar_bars"]}
    assert set(bars) == {"displacement", "mode"}
    assert bars["displacement"]["title"] == "displacement (m)" and bars["mode"]["title"] == "failure mode"
    assert bars["displacement"]["location"] != bars["mode"]["location"]  # the titles cannot overlap
    last = sorted(out.glob("particles_*.vtp"), key=lambda p: int(p.stem.split("_")[1]))[-1]
    disp = read_vtp(last).GetPointData().GetArray("displacement")
    import numpy as np

    values = np.linalg.norm(np.array([disp.GetTuple3(i) for i in range(disp.GetNumberOfTuples())]), axis=1)
    low, high = displacement_range(values)
    assert bars["displacement"]["range"] == pytest.approx([low, high], rel=1e-5)
    assert high < values.max() or values.max() == pytest.approx(high)
    image = mpimg.imread(picture)
    assert image.shape[:2] == (1000, 1600)
    assert image[..., :3].std() > 0.02  # a scene, not a blank window
