"""cdem.postproc.universe on the tiny cylinder: the MDAnalysis Universe holds what the toolkit's own
readers read (atoms, positions, bonds, frames, in mm and ms) and MDAnalysis' analyses run on it."""

from __future__ import annotations

import pickle
import shutil
from pathlib import Path

import MDAnalysis as mda
import numpy as np
import pytest
from MDAnalysis.analysis.rdf import InterRDF

import cdem
from cdem.errors import RunFolderError
from cdem.postproc.dumps import FrameRef
from cdem.postproc.run_folder import RunFolder, read_data_bonds
from cdem.postproc.universe import distinct_frames, read_data_atoms, universe


@pytest.fixture(scope="module")
def run(tiny_run) -> RunFolder:
    return RunFolder(tiny_run.out)


@pytest.fixture(scope="module")
def u(tiny_run) -> mda.Universe:
    return cdem.open_run(tiny_run.out).universe()  # through the API, as a notebook would


def by_id(frame):
    return frame.data.sort_values("id").reset_index(drop=True)


def test_peak_and_final_at_one_step_are_one_frame_with_both_labels():
    refs = [
        FrameRef(0, "initial", Path("a")),
        FrameRef(4000, "", Path("b")),
        FrameRef(5000, "peak", Path("c")),
        FrameRef(5000, "final", Path("d")),
    ]
    frames = distinct_frames(refs)
    assert [(r.step, r.path.name, label) for r, label in frames] == [
        (0, "a", "initial"),
        (4000, "b", ""),
        (5000, "c", "peak,final"),
    ]


@pytest.mark.engine
def test_atoms_are_the_specimen_in_id_order_with_types_radii_and_masses(u, run):
    first = by_id(run.frames[0].read())
    assert u.atoms.n_atoms == len(first) == run.specimen_report["n_particles"]
    np.testing.assert_array_equal(u.atoms.ids, first["id"].to_numpy())
    assert np.all(np.diff(u.atoms.ids) > 0)
    np.testing.assert_array_equal(u.atoms.types, first["type"].astype(str).to_numpy())
    np.testing.assert_allclose(u.atoms.radii, first["radius"].to_numpy() * 1e3, rtol=1e-12)  # mm
    data = read_data_atoms(run.path / "specimen" / "specimen.data").set_index("id").loc[first["id"]]
    np.testing.assert_allclose(data["diameter"].to_numpy() / 2, first["radius"].to_numpy(), rtol=1e-5)
    rho = run.case.material.density
    np.testing.assert_allclose(
        u.atoms.masses, rho * 4 / 3 * np.pi * (data["diameter"].to_numpy() / 2) ** 3, rtol=1e-12
    )  # kg
    assert run.specimen_report["n_steel"] == 0 and set(u.atoms.names) == {"C"}


@pytest.mark.engine
@pytest.mark.parametrize("which", ["final", "intermediate"])
def test_positions_are_the_dumps_in_mm_atom_by_atom(u, run, which):
    frames = [r for r, _ in distinct_frames(run.frames)]
    i = len(frames) - 1 if which == "final" else len(frames) // 2
    assert 0 < i < len(frames)
    ref = frames[i]
    assert (ref.label == "final") == (which == "final")
    df = by_id(ref.read())
    ts = u.trajectory[i]
    assert ts.data["step"] == ref.step and ts.data["label"] == ref.label
    np.testing.assert_array_equal(u.atoms.ids, df["id"].to_numpy())
    expected = (df[["x", "y", "z"]].to_numpy() * 1e3).astype(np.float32)  # MDAnalysis holds float32
    np.testing.assert_array_equal(u.atoms.positions, expected)
    np.testing.assert_array_equal(u.atoms.velocities, df[["vx", "vy", "vz"]].to_numpy().astype(np.float32))
    box = ref.read().box
    np.testing.assert_allclose(ts.dimensions[:3], (box[:, 1] - box[:, 0]) * 1e3, rtol=1e-6)
    np.testing.assert_array_equal(ts.dimensions[3:], [90, 90, 90])
    assert ts.time == pytest.approx(ref.step * run.timestep * 1e3, rel=1e-12)  # ms
    assert not np.array_equal(u.trajectory[0].positions, expected)  # the specimen did move


@pytest.mark.engine
def test_bonds_are_the_specimens_bond_list(u, run):
    listed = read_data_bonds(run.path / "specimen" / "specimen.data")
    assert len(u.bonds) == run.specimen_report["n_bonds"] == len(listed) > 0
    pairs = {tuple(sorted(p)) for p in u.atoms.ids[u.bonds.indices].tolist()}
    assert pairs == {tuple(sorted(p)) for p in listed.tolist()}


@pytest.mark.engine
def test_trajectory_is_every_distinct_step_in_order(u, run):
    steps = sorted({r.step for r in run.frames})
    assert len(u.trajectory) == len(steps) == len(distinct_frames(run.frames))
    assert len(steps) >= 4  # initial, periodic, peak, final
    seen = [(ts.data["step"], ts.data["label"], ts.time) for ts in u.trajectory]
    assert [s for s, _, _ in seen] == steps
    assert seen[0][1] == "initial" and "final" in seen[-1][1] and any("peak" in lab for _, lab, _ in seen)
    assert np.all(np.diff([t for _, _, t in seen]) > 0)
    assert seen[-1][0] == run.step_of("final")
    assert next(s for s, lab, _ in seen if "peak" in lab) == run.step_of("peak")


@pytest.mark.engine
def test_rdf_first_peak_lies_at_the_bonded_contact_distance(u, run):
    """On the initial frame, the pair distribution's highest bin (below 12 mm) lies within the inter-quartile
    range of the bonded pairs' contact distance r_i + r_j, taken from the dump's radii: a bonded pair sits
    at contact (give or take the bond gap, 0.2 mm), and the contacts of a dense packing make its first shell.
    Nothing lies closer than the smallest diameter less 5 % (spheres interpenetrate far less), and the
    shell stands out: beyond 1.5 x the median contact distance the rdf is below half the peak. A finite
    cylinder in a larger box has no g(r) -> 1 at long range (the box density is not the specimen's)."""
    first = by_id(run.frames[0].read())
    r_mm = dict(zip(first["id"].to_numpy(), first["radius"].to_numpy() * 1e3))
    bonds = read_data_bonds(run.path / "specimen" / "specimen.data")
    contact = np.array([r_mm[a] + r_mm[b] for a, b in bonds.tolist()])
    q25, median, q75 = np.percentile(contact, [25, 50, 75])

    u.trajectory[0]
    r_max = 12.0
    # MDAnalysis takes the box as periodic: no image of the specimen comes within r_max of it
    extent = u.atoms.positions.max(axis=0) - u.atoms.positions.min(axis=0)
    assert np.all(extent + r_max < u.dimensions[:3])
    rdf = InterRDF(u.atoms, u.atoms, nbins=48, range=(0.0, r_max), exclusion_block=(1, 1)).run(0, 1)
    bins, g = rdf.results.bins, rdf.results.rdf
    peak = bins[np.argmax(g)]
    print(f"rdf first peak {peak:.3f} mm; bonded r_i + r_j: median {median:.3f} mm, IQR [{q25:.3f}, {q75:.3f}]")
    assert q25 <= peak <= q75
    width = bins[1] - bins[0]
    assert np.all(g[bins + width / 2 < 0.95 * 2 * first["radius"].min() * 1e3] == 0)
    assert np.all(g[bins > 1.5 * median] < 0.5 * g.max())


@pytest.mark.engine
def test_selections_by_radius_and_name(u, run):
    first = by_id(run.frames[0].read())
    x = float(np.median(first["radius"])) * 1e3
    assert len(u.select_atoms(f"prop radius > {x}")) == int((first["radius"] * 1e3 > x).sum()) > 0
    assert len(u.select_atoms("name C")) == u.atoms.n_atoms
    heavy = u.select_atoms(f"prop mass > {np.median(u.atoms.masses)}")
    assert 0 < len(heavy) < u.atoms.n_atoms


@pytest.mark.engine
def test_universe_pickles_for_parallel_analyses(u):
    u.trajectory[2]
    v = pickle.loads(pickle.dumps(u))
    assert len(v.trajectory) == len(u.trajectory) and len(v.bonds) == len(u.bonds)
    assert v.trajectory.ts.frame == 2 and v.trajectory.ts.data["step"] == u.trajectory.ts.data["step"]
    np.testing.assert_array_equal(v.atoms.positions, u.atoms.positions)


def _copy_run(src: Path, dst: Path) -> Path:
    dst.mkdir()
    for name in ("case.toml", "summary.json", "history.csv", "run.json"):
        if (src / name).exists():
            shutil.copy(src / name, dst / name)
    for name in ("specimen", "dumps"):
        shutil.copytree(src / name, dst / name)
    return dst


def _drop_atom(path: Path, atom_id: int, renumber: int | None = None) -> None:
    """Remove (or, with ``renumber``, rename) one atom of a one-frame dump file."""
    lines = path.read_text().splitlines(keepends=True)
    at = lines.index(next(line for line in lines if line.startswith("ITEM: ATOMS"))) + 1
    rows = [i for i in range(at, len(lines)) if int(lines[i].split()[0]) == atom_id]
    assert len(rows) == 1
    if renumber is None:
        del lines[rows[0]]
        n_at = lines.index("ITEM: NUMBER OF ATOMS\n") + 1
        lines[n_at] = f"{int(lines[n_at]) - 1}\n"
    else:
        lines[rows[0]] = f"{renumber} " + lines[rows[0]].split(" ", 1)[1]
    path.write_text("".join(lines))


@pytest.mark.engine
def test_a_lost_atom_is_an_error_naming_the_frame(tiny_run, tmp_path):
    folder = _copy_run(tiny_run.out, tmp_path / "run")
    _drop_atom(folder / "dumps" / "atoms.8000.dump", 56)
    with pytest.raises(RunFolderError, match=r"atoms\.8000\.dump.*step 8000 holds 647 atoms.*648"):
        universe(folder)


@pytest.mark.engine
def test_a_replaced_atom_is_an_error_naming_the_frame(tiny_run, tmp_path):
    folder = _copy_run(tiny_run.out, tmp_path / "run")
    _drop_atom(folder / "dumps" / "atoms.final.dump", 56, renumber=100000)
    v = universe(folder)  # same number of atoms in every header: found when the frame is read
    with pytest.raises(RunFolderError, match=r"atoms\.final\.dump.*ids missing: \[56\], new: \[100000\]"):
        for _ in v.trajectory:
            pass
