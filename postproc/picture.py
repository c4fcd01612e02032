"""The offscreen picture of a run's particles and cracks (one VTK frame), for the report and `cdem vtk`.

The picture is drawn in a child process (``python -m cdem.postproc.picture``): the OpenGL driver of the
vtk wheel (Mesa's llvmpipe behind EGL or X) maps some 0.7 GB of address space when it starts, and where
it cannot, as under the address-space limit (``ulimit -v``) of a cluster's login node, it ends its process
with a segmentation fault and no message. In a child that costs the picture only: the caller says why
and goes on, and the VTK files are there to open in ParaView.
"""

from __future__ import annotations

import signal
import subprocess
import sys
from pathlib import Path

import numpy as np

from cdem.errors import RunFolderError, address_space_note
from cdem.io import atomic_path, current_root, output_root

from .vtk_export import _vtk, read_vtp

MAX_PICTURE_CRACKS = 20_000  # the picture draws at most this many cracks (an even sample)
PICTURE_ADDRESS_SPACE_GIB = (
    1.7  # measured: the child drew ucs_small_calibrated's picture under `ulimit -v 1800000` (kB), not 1500000
)
PICTURE_TIMEOUT_S = 600  # the child's limit: a picture of the thesis beam takes about a minute


def draw_picture(
    folder: str | Path, path: str | Path, vdir: str | Path | None = None, root: str | Path | None = None, echo=print
) -> Path | None:
    """``render_picture`` of the last frame in a child process; the picture's path, or None after saying
    through ``echo`` why it could not be drawn. ``root`` is the folder the output must stay in."""
    path = Path(path)
    root = root if root is not None else current_root()
    cmd = [sys.executable, "-m", "cdem.postproc.picture", str(folder), str(path), str(vdir or ""), str(root or "")]
    try:
        res = subprocess.run(cmd, capture_output=True, text=True, timeout=PICTURE_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        reason = f"took more than {PICTURE_TIMEOUT_S} s"
    else:
        if res.returncode == 0:
            return path
        reason = _why(res.returncode, res.stderr)
    echo(
        f"warning: {path.name} not drawn: the offscreen renderer {reason}{_limit_note()}; the VTK files are "
        "written (open them in ParaView)"
    )
    return None


def _why(returncode: int, stderr: str) -> str:
    if returncode < 0:
        try:
            name = signal.Signals(-returncode).name
        except ValueError:
            name = f"signal {-returncode}"
        return f"crashed ({name})"
    lines = [line for line in stderr.splitlines() if line.strip()]
    return f"failed ({lines[-1].strip() if lines else f'exit code {returncode}'})"


def _limit_note() -> str:
    """What the address-space limit is, where one is set (the usual cause of the driver's crash)."""
    note = address_space_note()
    return note + f" and the renderer needs about {PICTURE_ADDRESS_SPACE_GIB} GiB" if note else ""


def render_picture(
    folder: str | Path,
    step: int | None,
    path: str | Path,
    size: tuple[int, int] = (1200, 800),
    vdir: Path | None = None,
) -> Path:
    """Offscreen picture of the particles (coloured by broken bonds) and cracks of one VTK frame of the
    series in ``vdir`` (default the run folder's vtk/)."""
    vtk, _ = _vtk()
    vdir = Path(vdir) if vdir is not None else Path(folder) / "vtk"
    steps = sorted(int(p.stem.split("_")[1]) for p in vdir.glob("particles_*.vtp"))
    if not steps:
        raise RunFolderError(f"{vdir}: no particles_*.vtp (run `cdem vtk` first)")
    step = steps[-1] if step is None else min(steps, key=lambda s: abs(s - step))
    ren = vtk.vtkRenderer()
    ren.SetBackground(1.0, 1.0, 1.0)
    actor, lut = _particle_actor(vtk, read_vtp(vdir / f"particles_{step}.vtp", vdir))
    ren.AddActor(actor)
    crack_file = vdir / f"cracks_{step}.vtp"
    cracks = read_vtp(crack_file, vdir) if crack_file.exists() else None
    if cracks is not None and cracks.GetNumberOfCells():
        ren.AddActor(_crack_actor(vtk, cracks))
    ren.AddViewProp(_scalar_bar(vtk, lut, "broken bonds"))
    cam = ren.GetActiveCamera()
    cam.SetPosition(0.0, -1.0, 0.25)
    cam.SetFocalPoint(0.0, 0.0, 0.0)
    cam.SetViewUp(0.0, 0.0, 1.0)
    ren.ResetCamera()
    return _write_png(vtk, ren, Path(path), size)


def _particle_actor(vtk, parts):
    """(spheres scaled by radius and coloured by broken bonds per particle, half transparent; their colour table)."""
    parts.GetPointData().SetActiveScalars("radius")
    coarse = parts.GetNumberOfPoints() > 20_000  # a picture: fewer facets per sphere for big assemblies
    sphere = vtk.vtkSphereSource()
    sphere.SetThetaResolution(6 if coarse else 10)
    sphere.SetPhiResolution(4 if coarse else 8)
    sphere.SetRadius(1.0)
    glyph = vtk.vtkGlyph3D()
    glyph.SetInputData(parts)
    glyph.SetSourceConnection(sphere.GetOutputPort())
    glyph.SetScaleModeToScaleByScalar()
    glyph.SetColorModeToColorByScalar()
    glyph.Update()
    out = glyph.GetOutput()
    out.GetPointData().SetActiveScalars("broken_bonds")
    mapper = vtk.vtkPolyDataMapper()
    mapper.SetInputData(out)
    rng = parts.GetPointData().GetArray("broken_bonds").GetRange()
    mapper.SetScalarRange(0.0, max(1.0, rng[1]))
    lut = viridis_table(vtk)
    mapper.SetLookupTable(lut)
    actor = vtk.vtkActor()
    actor.SetMapper(mapper)
    actor.GetProperty().SetOpacity(0.35)
    return actor, lut


def viridis_table(vtk, n: int = 256):
    """A VTK colour table of matplotlib's viridis (perceptually uniform, as every figure of the report)."""
    from matplotlib import colormaps  # noqa: PLC0415  (matplotlib, only where a figure is drawn)

    cmap = colormaps["viridis"]
    lut = vtk.vtkLookupTable()
    lut.SetNumberOfTableValues(n)
    for i in range(n):
        r, g, b, _ = cmap(i / (n - 1))
        lut.SetTableValue(i, r, g, b, 1.0)
    lut.Build()
    return lut


def _crack_actor(vtk, cracks):
    """The crack disks in dark grey (an even sample of at most MAX_PICTURE_CRACKS: every k-th crack)."""
    if cracks.GetNumberOfCells() > MAX_PICTURE_CRACKS:
        thin = vtk.vtkMaskPolyData()
        thin.SetInputData(cracks)
        thin.SetOnRatio(int(np.ceil(cracks.GetNumberOfCells() / MAX_PICTURE_CRACKS)))
        thin.Update()
        cracks = thin.GetOutput()
    mapper = vtk.vtkPolyDataMapper()
    mapper.SetInputData(cracks)
    mapper.ScalarVisibilityOff()
    actor = vtk.vtkActor()
    actor.SetMapper(mapper)
    actor.GetProperty().SetColor(0.1, 0.1, 0.1)
    return actor


def _scalar_bar(vtk, lut, title: str):
    bar = vtk.vtkScalarBarActor()
    bar.SetLookupTable(lut)
    bar.SetTitle(title)
    bar.GetTitleTextProperty().SetColor(0, 0, 0)
    bar.GetLabelTextProperty().SetColor(0, 0, 0)
    bar.SetNumberOfLabels(4)
    return bar


def _write_png(vtk, ren, path: Path, size: tuple[int, int]) -> Path:
    """Render ``ren`` offscreen at ``size`` pixels into ``path`` (atomically)."""
    # the wheel tries an X display first and falls back to EGL offscreen: keep its warning off the terminal
    vtk.vtkObject.GlobalWarningDisplayOff()
    win = vtk.vtkRenderWindow()
    win.SetOffScreenRendering(1)
    win.AddRenderer(ren)
    win.SetSize(*size)
    win.Render()
    grab = vtk.vtkWindowToImageFilter()
    grab.SetInput(win)
    grab.Update()
    with atomic_path(path, suffix=".png") as tmp:
        w = vtk.vtkPNGWriter()
        w.SetFileName(str(tmp))
        w.SetInputConnection(grab.GetOutputPort())
        w.Write()
    return path


def main(argv: list[str]) -> int:
    """``python -m cdem.postproc.picture FOLDER PATH [VDIR] [ROOT]``: the picture, or one line on stderr."""
    folder, path = argv[0], argv[1]
    vdir = Path(argv[2]) if len(argv) > 2 and argv[2] else None
    root = argv[3] if len(argv) > 3 and argv[3] else None
    try:
        if root:
            with output_root(root):
                render_picture(folder, None, path, vdir=vdir)
        else:
            render_picture(folder, None, path, vdir=vdir)
    except RunFolderError as exc:
        print(str(exc).splitlines()[0], file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
