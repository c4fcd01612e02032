"""The ParaView state script of `cdem vtk` (open_in_paraview.py). ParaView is not installed here: the script
is compiled, its file and array names are checked against the .vtp files it opens, and it is run end to
end against a stub of paraview.simple that records the pipeline it builds."""

from __future__ import annotations

import contextlib
import io
import re
import runpy
import sys
import types
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from cdem.postproc.paraview_state import STATE_SCRIPT, state_script


class Proxy:
    """A stand-in for a ParaView proxy: records the properties set on it and the methods called on it."""

    def __init__(self, kind: str, **props):
        object.__setattr__(self, "kind", kind)
        object.__setattr__(self, "props", {})
        object.__setattr__(self, "calls", [])
        for k, v in props.items():
            setattr(self, k, v)

    def __setattr__(self, name, value):
        self.props[name] = Proxy(value) if name == "GlyphType" else value  # a glyph source is a proxy

    def __getattr__(self, name):
        if name in self.props:
            return self.props[name]
        if name[:1].isupper():  # a method of the proxy
            return lambda *a, **k: self.calls.append((name, a, k))
        raise AttributeError(name)


class FakeParaView:
    """paraview.simple as far as the script uses it; every call lands in ``calls``."""

    def __init__(self):
        self.calls: list[tuple[str, tuple, dict]] = []
        self.sources: list[Proxy] = []
        self.displays: list[Proxy] = []
        self.luts: dict[str, Proxy] = {}
        self.view = Proxy("RenderView")
        self.scene = Proxy("AnimationScene")

    def module(self) -> types.ModuleType:
        mod = types.ModuleType("paraview.simple")

        def record(name, make=None):
            def f(*args, **kwargs):
                self.calls.append((name, args, kwargs))
                return make(*args, **kwargs) if make else None
            setattr(mod, name, f)

        def source(kind):
            def make(*args, **kwargs):
                p = Proxy(kind, **kwargs)
                self.sources.append(p)
                return p
            return make

        def show(proxy, view=None, *rest):
            d = Proxy("display", input=proxy)
            self.displays.append(d)
            return d

        for kind in ("PVDReader", "XMLPolyDataReader", "Glyph", "AnnotateTimeFilter"):
            record(kind, source(kind))
        record("Show", show)
        record("GetActiveViewOrCreate", lambda *a: self.view)
        record("GetAnimationScene", lambda: self.scene)
        record("GetColorTransferFunction", lambda name, *a: self.luts.setdefault(name, Proxy("LUT", name=name)))
        record("GetScalarBar", lambda lut, view: Proxy("ScalarBar", lut=lut))
        for name in ("ColorBy", "Render", "ResetCamera", "SaveScreenshot"):
            record(name)
        return mod

    def called(self, name) -> list[tuple[tuple, dict]]:
        return [(a, k) for n, a, k in self.calls if n == name]


@pytest.fixture
def paraview(monkeypatch):
    fake = FakeParaView()
    monkeypatch.setitem(sys.modules, "paraview", types.ModuleType("paraview"))
    monkeypatch.setitem(sys.modules, "paraview.simple", fake.module())
    return fake


def _reader_file(proxy) -> Path:
    name = proxy.FileName
    return Path(name[0] if isinstance(name, list) else name)


def _series_files(path: Path) -> list[Path]:
    """The .vtp files of a .pvd (or the .vtp itself)."""
    if path.suffix != ".pvd":
        return [path]
    return [path.parent / d.get("file") for d in ET.parse(path).getroot().iter("DataSet")]


def _reader_of(proxy):
    """The reader at the top of a pipeline branch (a Glyph's input, a display's input)."""
    while proxy.kind not in ("PVDReader", "XMLPolyDataReader"):
        proxy = proxy.Input if "Input" in proxy.props else proxy.input
    return proxy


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
    assert named == {p.name for p in out.glob("*.pvd")} | {"walls.vtp"} == {
        "particles.pvd", "bonds.pvd", "cracks.pvd", "walls.vtp"}
    assert all((script.parent / n).is_file() for n in named)


@pytest.mark.engine
def test_state_script_builds_the_scene_from_the_files_beside_it(vtk_run, paraview):
    out, _ = vtk_run
    runpy.run_path(str(out / STATE_SCRIPT), run_name="__main__")
    readers = {_reader_file(p).name: p for p in paraview.sources if p.kind.endswith("Reader")}
    assert set(readers) == {"particles.pvd", "bonds.pvd", "cracks.pvd", "walls.vtp"}
    assert all(_reader_file(p).parent == out for p in readers.values())  # resolved from the script's folder

    (glyph,) = [p for p in paraview.sources if p.kind == "Glyph"]
    assert glyph.Input is readers["particles.pvd"]
    assert glyph.props["GlyphType"].kind == "Sphere" and glyph.GlyphType.Radius == 0.5
    assert glyph.ScaleArray == ["POINTS", "radius"] and glyph.GlyphMode == "All Points"
    assert glyph.GlyphType.Radius * glyph.ScaleFactor == 1.0  # a sphere of the particle's radius

    colours = {value[1]: (display, value) for (display, value), _ in paraview.called("ColorBy") if value}
    assert colours["displacement"][1] == ("POINTS", "displacement", "Magnitude")
    assert colours["displacement"][0].input is glyph
    assert colours["mode"][1] == ("CELLS", "mode") and colours["mode"][0].input is readers["cracks.pvd"]
    modes = paraview.luts["mode"]
    assert modes.InterpretValuesAsCategories == 1
    names = modes.Annotations[1::2]
    assert set(names) <= {"tension", "shear", "bending", "twisting", "unknown"} and names
    assert len(modes.IndexedColors) == 3 * len(names)
    ((lo, hi),) = [a for n, a, _ in paraview.luts["displacement"].calls if n == "RescaleTransferFunction"]
    assert lo == 0.0 and hi > 0.0

    (walls,) = [d for d in paraview.displays if d.input is readers["walls.vtp"]]
    assert 0.0 < walls.Opacity < 1.0
    assert not [d for d in paraview.displays if d.input is readers["bonds.pvd"]]  # loaded, hidden
    (clock,) = [p for p in paraview.sources if p.kind == "AnnotateTimeFilter"]
    assert clock.Input is readers["particles.pvd"] and "{time" in clock.Format
    assert [d for d in paraview.displays if d.input is clock]
    assert ("GoToLast", (), {}) in paraview.scene.calls
    assert paraview.called("ResetCamera") and paraview.called("Render")
    assert not paraview.called("SaveScreenshot")  # only with a picture name on the command line

    # each array the script colours or scales by is in every file of the series it reads, where it says
    from cdem.postproc.vtk_export import read_vtp

    uses = [(glyph, glyph.ScaleArray)] + [(d, v) for d, v in colours.values()]
    for proxy, (where, name, *_) in uses:
        for f in _series_files(_reader_file(_reader_of(proxy))):
            poly = read_vtp(f)
            data = poly.GetPointData() if where == "POINTS" else poly.GetCellData()
            assert data.GetArray(name) is not None, (f.name, where, name)
    codes = set()
    for f in _series_files(out / "cracks.pvd"):
        arr = read_vtp(f).GetCellData().GetArray("mode")
        codes |= {int(arr.GetValue(i)) for i in range(arr.GetNumberOfTuples())}
    assert codes and codes == {int(c) for c in modes.Annotations[0::2]}  # every code present is named


@pytest.mark.engine
def test_state_script_moves_with_its_folder_and_runs_without_file(vtk_run, paraview, tmp_path, monkeypatch):
    """A copy of the folder elsewhere opens its own files; run without __file__ (as a loaded state may be),
    the script takes the current directory."""
    import shutil

    out, _ = vtk_run
    moved = tmp_path / "elsewhere"
    shutil.copytree(out, moved)
    code = compile((moved / STATE_SCRIPT).read_text(), STATE_SCRIPT, "exec")
    monkeypatch.chdir(moved)
    exec(code, {"__name__": "__main__"})  # noqa: S102  (a loaded state: no __file__)
    assert {_reader_file(p).parent for p in paraview.sources if p.kind.endswith("Reader")} == {moved}
    monkeypatch.chdir(tmp_path)
    with pytest.raises(RuntimeError, match="particles.pvd"):
        exec(code, {"__name__": "__main__"})  # noqa: S102


def test_state_script_of_a_run_without_cracks_or_walls(paraview, tmp_path, monkeypatch):
    """Only the series a run has: no cracks and no walls, times in steps; a picture when pvpython is given one."""
    text = state_script(title="plain", n_particles=10, displacement_max=0.0, time_in_seconds=False, bonds=True,
                        cracks=False, crack_modes=None, walls=None)
    assert "cracks.pvd" not in text and '"mode"' not in text and "walls.vtp" not in text
    (tmp_path / STATE_SCRIPT).write_text(text)
    for name in ("particles.pvd", "bonds.pvd"):
        (tmp_path / name).write_text("")
    monkeypatch.setattr(sys, "argv", [STATE_SCRIPT, "shot.png"])
    runpy.run_path(str(tmp_path / STATE_SCRIPT), run_name="__main__")
    assert {_reader_file(p).name for p in paraview.sources if p.kind.endswith("Reader")} == {
        "particles.pvd", "bonds.pvd"}
    assert [v for (_, v), _ in paraview.called("ColorBy")] == [("POINTS", "displacement", "Magnitude")]
    (clock,) = [p for p in paraview.sources if p.kind == "AnnotateTimeFilter"]
    assert clock.Format.startswith("step")
    assert paraview.called("SaveScreenshot")[0][0][0] == "shot.png"


def test_cracks_without_a_mode_array_are_coloured_by_step(paraview):
    text = state_script(title="old", n_particles=200_000, displacement_max=1e-3, time_in_seconds=True, bonds=False,
                        cracks=True, crack_modes=None, walls="rollers")
    compile(text, STATE_SCRIPT, "exec")
    assert '("CELLS", "step")' in text and '"mode"' not in text and "rollers" in text
    assert "ThetaResolution = 6" in text  # coarser spheres for a big assembly
