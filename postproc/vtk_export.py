"""VTK output for ParaView: per frame, the particles (points with radius, displacement, broken-bond
count, fragment id), the intact bonds (lines) and the cracks (oriented disks), plus the rollers or
platens as surfaces; ``.pvd`` files tie the frames into time series. Also an offscreen picture.

Files go to ``<run>/vtk/``: particles_<step>.vtp for every frame; bonds_<step>.vtp and
cracks_<step>.vtp for the labelled frames (initial, peak, final: a bond network of a million lines
per frame would not fit on a disk); cracks_all.vtp (every crack with the step it broke); walls.vtp;
particles.pvd, bonds.pvd, cracks.pvd; open_in_paraview.py, a ParaView Python state script that opens
them (postproc/paraview_state.py). Lengths in m.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from cdem.bond_states import MODES
from cdem.bounded import check_file
from cdem.errors import RunFolderError
from cdem.io import atomic_path, output_dir, output_root, root_for, write_text

from .fragments import bond_break_steps, fragment_labels, id_lookup, rows_of_pairs
from .paraview_state import write_state_script
from .run_folder import RunFolder

DISK_SIDES = 8
MODE_NAMES = (*MODES, "unknown")  # the failure mode code of a crack is its position here


def mode_codes(modes) -> np.ndarray:
    """The failure-mode codes (positions in MODE_NAMES; -1 for a name not there) of a column of mode names."""
    return pd.Categorical(modes, categories=MODE_NAMES).codes.astype(np.int8)


# the vtk modules the toolkit uses: importing these, not the whole `vtk` package (some 150 modules),
# keeps a report's address space some 0.5 GiB smaller, which counts under a login node's `ulimit -v`
VTK_MODULES = (
    "vtkCommonCore",
    "vtkCommonDataModel",
    "vtkFiltersCore",
    "vtkFiltersSources",
    "vtkIOXML",
    "vtkIOImage",
    "vtkRenderingCore",
    "vtkRenderingAnnotation",
    "vtkRenderingFreeType",
    "vtkRenderingOpenGL2",
)


def _vtk():
    """(a namespace of the vtk classes the toolkit uses, vtk's numpy_support); imported on first use."""
    import importlib  # noqa: PLC0415
    import types  # noqa: PLC0415

    from vtkmodules.util import numpy_support  # noqa: PLC0415  (vtk, only where VTK is written)

    space = types.SimpleNamespace()
    for name in VTK_MODULES:  # the rendering backends register themselves on import
        module = importlib.import_module(f"vtkmodules.{name}")
        space.__dict__.update({k: v for k, v in vars(module).items() if k.startswith("vtk")})
    return space, numpy_support


def _points(vtk, ns, xyz: np.ndarray):
    pts = vtk.vtkPoints()
    pts.SetData(ns.numpy_to_vtk(np.ascontiguousarray(xyz, dtype=np.float32), deep=True))
    return pts


def _add_array(ns, data, name: str, values: np.ndarray) -> None:
    arr = ns.numpy_to_vtk(np.ascontiguousarray(values), deep=True)
    arr.SetName(name)
    data.AddArray(arr)


def _cells(vtk, ns, conn: np.ndarray, width: int):
    """vtkCellArray of cells with ``width`` points each from an (n, width) connectivity."""
    cells = vtk.vtkCellArray()
    n = len(conn)
    offsets = np.arange(0, (n + 1) * width, width, dtype=np.int64)
    cells.SetData(
        ns.numpy_to_vtkIdTypeArray(offsets, deep=True),
        ns.numpy_to_vtkIdTypeArray(np.ascontiguousarray(conn, dtype=np.int64).ravel(), deep=True),
    )
    return cells


def _write(vtk, poly, path: Path) -> None:
    with atomic_path(path) as tmp:
        w = vtk.vtkXMLPolyDataWriter()
        w.SetFileName(str(tmp))
        w.SetInputData(poly)
        w.SetDataModeToAppended()
        w.SetCompressorTypeToLZ4()
        w.EncodeAppendedDataOff()  # raw binary: no base64 copy of the data in memory
        if not w.Write():
            raise RunFolderError(f"{path}: VTK could not write it")


def particles_polydata(frame, initial, broken_counts: np.ndarray, fragment: np.ndarray):
    vtk, ns = _vtk()
    poly = vtk.vtkPolyData()
    xyz = frame[["x", "y", "z"]].to_numpy()
    poly.SetPoints(_points(vtk, ns, xyz))
    poly.SetVerts(_cells(vtk, ns, np.arange(len(xyz))[:, None], 1))
    pd_ = poly.GetPointData()
    ini = initial.set_index("id").loc[frame["id"].to_numpy()]
    _add_array(ns, pd_, "radius", frame["radius"].to_numpy())
    _add_array(ns, pd_, "id", frame["id"].to_numpy().astype(np.int64))
    _add_array(ns, pd_, "type", frame["type"].to_numpy().astype(np.int32))
    _add_array(ns, pd_, "displacement", xyz - ini[["x", "y", "z"]].to_numpy())
    _add_array(ns, pd_, "broken_bonds", broken_counts.astype(np.int32))
    _add_array(ns, pd_, "fragment", fragment.astype(np.int64))
    if "c_bonds_per_atom" in frame:
        _add_array(ns, pd_, "bonds", frame["c_bonds_per_atom"].to_numpy().astype(np.int32))
    if "c_contacts" in frame:
        _add_array(ns, pd_, "contacts", frame["c_contacts"].to_numpy().astype(np.int32))
    return poly


def bonds_polydata(frame, bonds_ids: np.ndarray):
    vtk, ns = _vtk()
    conn = rows_of_pairs(id_lookup(frame["id"].to_numpy()), bonds_ids)
    poly = vtk.vtkPolyData()
    poly.SetPoints(_points(vtk, ns, frame[["x", "y", "z"]].to_numpy()))
    poly.SetLines(_cells(vtk, ns, conn, 2))
    return poly


def disk_vertices(centres: np.ndarray, normals: np.ndarray, radii: np.ndarray, sides: int = DISK_SIDES) -> np.ndarray:
    """(n * sides, 3) float32 vertices of regular polygons of the given radii in the planes normal to
    ``normals`` (built one polygon corner at a time: a million disks stay within a few hundred MB)."""
    n = np.asarray(normals, dtype=float)
    helper = np.where(np.abs(n[:, [0]]) < 0.9, np.array([[1.0, 0.0, 0.0]]), np.array([[0.0, 1.0, 0.0]]))
    u = np.cross(n, helper)
    u /= np.linalg.norm(u, axis=1)[:, None]
    v = np.cross(n, u)
    u *= np.asarray(radii, dtype=float)[:, None]
    v *= np.asarray(radii, dtype=float)[:, None]
    out = np.empty((len(n), sides, 3), dtype=np.float32)
    for k, t in enumerate(np.linspace(0.0, 2.0 * np.pi, sides, endpoint=False)):
        out[:, k, :] = centres + np.cos(t) * u + np.sin(t) * v
    return out.reshape(-1, 3)


def cracks_polydata(cracks):
    vtk, ns = _vtk()
    poly = vtk.vtkPolyData()
    m = len(cracks)
    verts = (
        disk_vertices(
            cracks[["x", "y", "z"]].to_numpy(), cracks[["nx", "ny", "nz"]].to_numpy(), cracks["radius_m"].to_numpy()
        )
        if m
        else np.empty((0, 3))
    )
    poly.SetPoints(_points(vtk, ns, verts))
    poly.SetPolys(_cells(vtk, ns, np.arange(m * DISK_SIDES).reshape(m, DISK_SIDES), DISK_SIDES))
    cd = poly.GetCellData()
    _add_array(ns, cd, "radius", cracks["radius_m"].to_numpy() if m else np.empty(0))
    _add_array(ns, cd, "step", cracks["step"].to_numpy().astype(np.int64) if m else np.empty(0, dtype=np.int64))
    _add_array(ns, cd, "dip", cracks["dip_deg"].to_numpy() if m else np.empty(0))
    _add_array(ns, cd, "dip_direction", cracks["dip_direction_deg"].to_numpy() if m else np.empty(0))
    if "mode" in cracks:
        # failure mode code: 0 tension, 1 shear, 2 bending, 3 twisting, 4 unknown (MODE_NAMES)
        codes = mode_codes(cracks["mode"])
        _add_array(ns, cd, "mode", codes if m else np.empty(0, dtype=np.int8))
    return poly


def walls_polydata(run: RunFolder):
    """Rollers (cylinders along y) of a bending run, or the platen planes of a uniaxial run, at the start."""
    vtk, _ = _vtk()
    app = vtk.vtkAppendPolyData()
    case = run.case
    hx, hy, hz = case.specimen.half_extents()
    if case.rollers:
        for r in case.rollers:
            src = vtk.vtkCylinderSource()  # axis along y by construction
            src.SetRadius(r.radius)
            src.SetHeight(2.0 * hy + 4.0 * r.radius)
            src.SetCenter(r.x, 0.0, r.z)
            src.SetResolution(48)
            src.Update()
            app.AddInputData(src.GetOutput())
    elif case.specimen.shape == "cylinder":
        ini = run.initial
        top = float((ini["z"] + ini["radius"]).max())
        bottom = float((ini["z"] - ini["radius"]).min())
        for z in (top, bottom):
            src = vtk.vtkPlaneSource()
            src.SetOrigin(-1.2 * hx, -1.2 * hy, z)
            src.SetPoint1(1.2 * hx, -1.2 * hy, z)
            src.SetPoint2(-1.2 * hx, 1.2 * hy, z)
            src.Update()
            app.AddInputData(src.GetOutput())
    else:
        return None
    app.Update()
    return app.GetOutput()


def _pvd(entries: list[tuple[float, str]]) -> str:
    lines = [
        '<?xml version="1.0"?>',
        '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">',
        "  <Collection>",
    ]
    lines += [f'    <DataSet timestep="{t:.9g}" group="" part="0" file="{name}"/>' for t, name in entries]
    lines += ["  </Collection>", "</VTKFile>"]
    return "\n".join(lines) + "\n"


class VtkSeries:
    """Writes one frame at a time into ``out`` (default ``<run>/vtk/``) and the .pvd series files at the end."""

    def __init__(self, run: RunFolder, out: Path | None = None):
        self.vtk, self.ns = _vtk()
        self.run = run
        self.out = output_dir(Path(out) if out is not None else run.path / "vtk")
        ini = run.initial
        self.ids_ini = ini["id"].to_numpy()
        self.lookup = id_lookup(self.ids_ini)
        self.series: dict[str, list[tuple[float, str]]] = {"particles": [], "bonds": [], "cracks": []}
        self.seen: set[int] = set()
        self.last_displacements: np.ndarray | None = None  # m, the last frame's: the state script's colour range

    def add(self, ref, frame, intact: np.ndarray) -> None:
        """One frame: particles, its intact bonds and the cracks so far."""
        if ref.step in self.seen:
            return  # a labelled frame at the step of another: the state is written once
        self.seen.add(ref.step)
        run, hist = self.run, self.run.history
        t = float(np.interp(ref.step, hist["step"], hist["time_s"])) if "time_s" in hist else float(ref.step)
        gone = run.broken[run.broken["step"] <= ref.step]
        counts = np.bincount(
            np.concatenate([gone["id1"].to_numpy(), gone["id2"].to_numpy()]).astype(np.int64),
            minlength=int(self.ids_ini.max()) + 1,
        )
        labels_ini = fragment_labels(len(self.ids_ini), rows_of_pairs(self.lookup, intact))
        label_of = np.full(int(self.ids_ini.max()) + 1, -1, dtype=np.int64)
        label_of[self.ids_ini] = labels_ini
        ids = frame["id"].to_numpy()
        frag = label_of[np.clip(ids, 0, len(label_of) - 1)]
        # every frame carries its intact bonds and the cracks so far (each with the step it broke), so that
        # ParaView animates the crack growth over the particles' frames
        polys = [
            ("particles", lambda: particles_polydata(frame, run.initial, counts[ids], frag)),
            ("bonds", lambda: bonds_polydata(frame, intact)),
            ("cracks", lambda: cracks_polydata(run.cracks[run.cracks["step"] <= ref.step])),
        ]
        for name, make in polys:
            fname = f"{name}_{ref.step}.vtp"
            poly = make()
            if name == "particles":  # the colour map's range: the last frame's (the script opens the last frame)
                disp = poly.GetPointData().GetArray("displacement")
                self.last_displacements = (
                    np.linalg.norm(self.ns.vtk_to_numpy(disp).reshape(-1, 3), axis=1)
                    if disp.GetNumberOfTuples()
                    else None
                )
            _write(self.vtk, poly, self.out / fname)
            self.series[name].append((t, fname))

    def finish(self) -> list[Path]:
        # every crack once, at its final place, with the step it broke: a Threshold on 'step' in
        # ParaView shows the cracks up to any moment
        _write(self.vtk, cracks_polydata(self.run.cracks), self.out / "cracks_all.vtp")
        written = [self.out / "cracks_all.vtp"]
        for name, entries in self.series.items():
            write_text(self.out / f"{name}.pvd", _pvd(entries))
            written.append(self.out / f"{name}.pvd")
        walls = walls_polydata(self.run)
        if walls is not None:
            _write(self.vtk, walls, self.out / "walls.vtp")
            written.append(self.out / "walls.vtp")
        written.append(self.state_script(walls is not None))
        return written

    def state_script(self, walls: bool) -> Path:
        """open_in_paraview.py: the particles, the cracks (where there are any), the walls."""
        run, cracks = self.run, self.run.cracks
        modes = None
        if "mode" in cracks:
            codes = np.unique(mode_codes(cracks["mode"]))
            modes = {int(c): MODE_NAMES[c] for c in codes if c >= 0}  # the codes of cracks_polydata
        return write_state_script(
            self.out,
            title=run.case.meta.name,
            n_particles=len(self.ids_ini),
            displacement_range=displacement_range(self.last_displacements),
            time_in_seconds="time_s" in run.history,
            bonds=bool(self.series["bonds"]),
            cracks=len(cracks) > 0,
            crack_modes=modes,
            walls=("rollers" if run.case.rollers else "platens") if walls else None,
        )


DISPLACEMENT_PERCENTILES = (2.0, 98.0)  # the state script's colour range over the last frame's displacements


def displacement_range(values: np.ndarray | None) -> tuple[float, float]:
    """(low, high) m: the 2nd and 98th percentiles of the displacements (a few fast fragments would else set the
    upper end, and almost every particle would take the darkest colour); (0, 0) without any."""
    if values is None or len(values) == 0:
        return 0.0, 0.0
    low, high = np.percentile(values, DISPLACEMENT_PERCENTILES)
    return float(low), float(high)


def export_vtk(folder: str | Path, out: Path | None = None) -> list[Path]:
    """Write the VTK series of a run folder into ``out`` (default its vtk/; one frame in memory at a time);
    returns the files."""
    run = RunFolder(folder)
    with output_root(root_for(run.path, out)):
        series = VtkSeries(run, out)
        bonds, broke_at = bond_break_steps(run.bonds_at_start, run.broken)
        for ref, frame in run.iter_frames():
            series.add(ref, frame.data, bonds[broke_at > ref.step])
        return series.finish()


def read_vtp(path: str | Path, root: str | Path | None = None):
    """Read a .vtp back with VTK's XML reader (what ParaView uses), once ``cdem.bounded`` has checked it."""
    check_file(path, "vtk", root)
    vtk, _ = _vtk()
    r = vtk.vtkXMLPolyDataReader()
    r.SetFileName(str(path))
    r.Update()
    return r.GetOutput()
