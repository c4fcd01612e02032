"""A ParaView Python state script beside a VTK series (``open_in_paraview.py``): it opens the .pvd files
next to it with the particles as spheres of their radius coloured by displacement, the cracks coloured
by failure mode, the walls half transparent and the time in a corner.

The script names its files relative to its own folder, so that the folder can be moved or copied to
another machine. It needs ParaView 5.10 or newer (``registrationName``, fmt-style time format, the scalar
bars' corner names); the test suite loads it in the ParaView of Debian 12 (5.11) under ``xvfb-run pvpython``.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

from cdem.io import write_text

STATE_SCRIPT = "open_in_paraview.py"
# colours of the failure-mode codes of cracks_*.vtp (tab10: tension red, shear blue, bending green,
# twisting orange, unknown grey)
MODE_COLOURS = {
    "tension": (0.84, 0.15, 0.16),
    "shear": (0.12, 0.47, 0.71),
    "bending": (0.17, 0.63, 0.17),
    "twisting": (1.0, 0.5, 0.05),
    "unknown": (0.5, 0.5, 0.5),
}
COARSE_ABOVE = 100_000  # particles: coarser spheres beyond this many

HEAD = '''"""Open the VTK series of {title} in ParaView.

{summary}

    paraview --script={script}       (from this folder) opens it in the ParaView window
    ParaView: File > Load State, {script} (a Python state file)
    pvpython {script} picture.png    builds the scene and saves a picture

The data files are looked for next to this file (__file__). ParaView may run a loaded state without
__file__; then they are looked for in the current directory: start ParaView in this folder, or use
--script. ParaView 5.10 or newer; it needs a display (on a machine without one: xvfb-run pvpython ...).
Written by `cdem vtk`; edit freely.
"""

import os
import sys

from paraview.simple import (AnnotateTimeFilter, ColorBy, GetActiveViewOrCreate, GetAnimationScene,
                             GetColorTransferFunction, GetScalarBar, Glyph, PVDReader, Render, ResetCamera,
                             SaveScreenshot, Show, XMLPolyDataReader)

try:
    HERE = os.path.dirname(os.path.abspath(__file__))
except NameError:  # a state loaded in the ParaView window may run without __file__
    HERE = os.getcwd()
if not os.path.isfile(os.path.join(HERE, "particles.pvd")):
    raise RuntimeError(f"no particles.pvd in {{HERE}}: start ParaView in the folder of {script}")


def here(name):
    return os.path.join(HERE, name)


view = GetActiveViewOrCreate("RenderView")

# particles: the Sphere glyph has radius 0.5, so a scale factor 2 x the radius array gives each
# particle its own radius; half transparent, so that the cracks inside show
particles = PVDReader(registrationName="particles.pvd", FileName=here("particles.pvd"))
scene = GetAnimationScene()  # at the last frame: the colour maps see the cracks
scene.UpdateAnimationUsingDataTimeSteps()
scene.GoToLast()
spheres = Glyph(registrationName="spheres", Input=particles, GlyphType="Sphere")
spheres.OrientationArray = ["POINTS", "No orientation array"]
spheres.ScaleArray = ["POINTS", "radius"]
spheres.ScaleFactor = 2.0
spheres.GlyphType.Radius = 0.5
spheres.GlyphType.ThetaResolution = {theta}
spheres.GlyphType.PhiResolution = {phi}
spheres.GlyphMode = "All Points"
shown = Show(spheres, view)
shown.Opacity = 0.35
ColorBy(shown, ("POINTS", "displacement", "Magnitude"))
lut = GetColorTransferFunction("displacement")
lut.ApplyPreset("Viridis (matplotlib)", True)  # as the report's figures
lut.AutomaticRescaleRangeMode = "Never"
# 2nd to 98th percentile of the last frame's displacements (m): a few fast fragments do not darken the rest
lut.RescaleTransferFunction({disp_lo:.6g}, {disp_hi:.6g})
shown.SetScalarBarVisibility(view, True)
bar = GetScalarBar(lut, view)
bar.Title = "displacement (m)"
bar.ComponentTitle = ""
bar.WindowLocation = "Upper Right Corner"
'''

BONDS = """
# intact bonds (lines), hidden: show them with the eye in the Pipeline Browser
bonds = PVDReader(registrationName="bonds.pvd", FileName=here("bonds.pvd"))
"""

CRACKS_HEAD = """
# cracks: a disk for each broken bond, at every frame those broken so far
cracks = PVDReader(registrationName="cracks.pvd", FileName=here("cracks.pvd"))
shown = Show(cracks, view)
"""

CRACKS_BY_MODE = """ColorBy(shown, ("CELLS", "mode"))
modes = GetColorTransferFunction("mode")
modes.InterpretValuesAsCategories = 1
modes.AnnotationsInitialized = 1
modes.Annotations = {annotations!r}
modes.IndexedColors = {colours!r}
shown.SetScalarBarVisibility(view, True)
bar = GetScalarBar(modes, view)
bar.Title = "failure mode"
bar.WindowLocation = "Lower Right Corner"  # clear of the displacement bar's
"""

CRACKS_BY_STEP = """ColorBy(shown, ("CELLS", "step"))
shown.SetScalarBarVisibility(view, True)
bar = GetScalarBar(GetColorTransferFunction("step"), view)
bar.Title = "broken at step"
bar.WindowLocation = "Lower Right Corner"  # clear of the displacement bar's
"""

WALLS = """
# {walls}, at the start, half transparent
walls = XMLPolyDataReader(registrationName="walls.vtp", FileName=[here("walls.vtp")])
shown = Show(walls, view)
shown.ColorArrayName = ["POINTS", ""]  # one colour (ColorBy(shown, None) is refused by ParaView 5.11)
shown.DiffuseColor = [0.75, 0.75, 0.8]
shown.Opacity = 0.3
"""

TAIL = """
clock = AnnotateTimeFilter(registrationName="time", Input=particles)
clock.Format = "{time_format}"
Show(clock, view)

# seen from -y with z up (as the picture of `cdem vtk`), fitted to the view
view.CameraPosition = [0.0, -1.0, 0.25]
view.CameraFocalPoint = [0.0, 0.0, 0.0]
view.CameraViewUp = [0.0, 0.0, 1.0]
ResetCamera(view)
Render(view)

pictures = [a for a in getattr(sys, "argv", [])[1:] if a.lower().endswith(".png")]
if pictures:
    SaveScreenshot(pictures[0], view, ImageResolution=[1600, 1000])
"""


def state_script(
    title: str,
    n_particles: int,
    displacement_range: tuple[float, float],
    time_in_seconds: bool,
    bonds: bool,
    cracks: bool,
    crack_modes: dict[int, str] | None,
    walls: str | None,
) -> str:
    """The script's text. ``displacement_range``: the colour map's ends (m); ``cracks``: whether there is a
    crack series; ``crack_modes``: the failure-mode codes of its 'mode' cell array and their names (None: no
    such array, the cracks are coloured by step); ``walls``: 'rollers', 'platens' or None (no walls.vtp)."""
    coarse = n_particles > COARSE_ABOVE
    by = "failure mode" if crack_modes is not None else "the step they broke"
    shown = ["the particles as spheres of their radius coloured by their displacement (half transparent)"]
    shown += [f"the cracks as disks coloured by {by}"] if cracks else []
    shown += [f"the {walls} (half transparent)"] if walls else []
    summary = (
        "Shown: "
        + "; ".join([*shown, "the time"])
        + "."
        + (" Hidden: the intact bonds (the eye in the Pipeline Browser shows them)." if bonds else "")
    )
    text = HEAD.format(
        title=title.replace("\\", "/").replace('"', "'"),
        script=STATE_SCRIPT,
        summary=textwrap.fill(summary, 100),
        theta=6 if coarse else 12,
        phi=4 if coarse else 8,
        disp_lo=float(displacement_range[0]),
        disp_hi=max(float(displacement_range[1]), float(displacement_range[0]) + 1e-12),
    )
    if bonds:
        text += BONDS
    if cracks:
        text += CRACKS_HEAD
        if crack_modes is None:
            text += CRACKS_BY_STEP
        else:
            codes = sorted(crack_modes)
            annotations = [x for c in codes for x in (str(c), crack_modes[c])]
            colours = [x for c in codes for x in MODE_COLOURS.get(crack_modes[c], MODE_COLOURS["unknown"])]
            text += CRACKS_BY_MODE.format(annotations=annotations, colours=colours)
    if walls:
        text += WALLS.format(walls=walls)
    fmt = "time {time:.4g} s" if time_in_seconds else "step {time:.0f}"
    return text + TAIL.format(time_format=fmt)


def write_state_script(out: Path, **kwargs) -> Path:
    """Write ``open_in_paraview.py`` into ``out`` (the folder of the .pvd files); kwargs as state_script."""
    path = Path(out) / STATE_SCRIPT
    write_text(path, state_script(**kwargs))
    return path
