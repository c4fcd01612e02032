"""Wall meshes: closed solids with outward normals, the right size, no slivers, STL text that reads back."""

from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np
import pytest
import trimesh

from cdem.generator import stl
from cdem.generator.liggghts_packing import plan_liggghts_packing
from cdem.labtests import load_case

DATA = Path(__file__).parent / "data"

EDGE = 0.004


def _outward(mesh: trimesh.Trimesh, centre_of) -> float:
    """Smallest dot product of a face normal with the direction from ``centre_of(face centre)``."""
    c = mesh.triangles_center
    d = c - centre_of(c)
    return float(np.min(np.einsum("ij,ij->i", mesh.face_normals, d)))


BODIES = {
    "disc": lambda: stl.disc(0.02, 0.005, 0.1, EDGE),
    "roller": lambda: stl.roller(0.015, 0.12, (0.05, 0.0, 0.2), EDGE),
    "box": lambda: stl.box((-0.05, -0.01, 0.0), (0.25, 0.04, 0.02), EDGE),
    "tube": lambda: stl.tube(0.02, 0.004, -0.04, 0.12, EDGE),
}


@pytest.mark.parametrize("name", sorted(BODIES))
def test_every_body_is_a_closed_solid_without_slivers(name):
    mesh = BODIES[name]()
    assert stl.check_solid(mesh) == []
    assert mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0.0
    assert np.degrees(mesh.face_angles.min()) > 5.0  # LIGGGHTS rejects near-degenerate triangles
    assert mesh.edges_unique_length.max() <= EDGE * 2.0  # a grid cell is at most EDGE a side; diagonals are longer


def test_convex_bodies_have_normals_pointing_away_from_their_centre():
    disc = BODIES["disc"]()
    assert _outward(disc, lambda c: np.array([0.0, 0.0, 0.1])) > 0.0
    box = BODIES["box"]()
    assert _outward(box, lambda c: box.bounds.mean(axis=0)) > 0.0
    roller = BODIES["roller"]()

    # roller axis along y through (0.05, ., 0.2): the side faces point away from the axis, the caps along +-y
    def axis_point(c):
        return np.column_stack(
            [np.full(len(c), 0.05), np.where(np.abs(c[:, 1]) > 0.0599, 0.0, c[:, 1]), np.full(len(c), 0.2)]
        )

    assert _outward(roller, axis_point) > 0.0


def test_tube_bore_faces_the_axis_and_keeps_the_round_area():
    tube = BODIES["tube"]()
    c = tube.triangles_center
    radial = np.hypot(c[:, 0], c[:, 1])
    bore = radial < 0.021
    side = bore & (c[:, 2] > -0.039) & (c[:, 2] < 0.119)
    towards_axis = -np.column_stack([c[side, 0], c[side, 1], np.zeros(side.sum())])
    assert np.all(np.einsum("ij,ij->i", tube.face_normals[side], towards_axis) > 0.0)
    # the bore polygon has the area of the round bore: the solid's volume is the annulus' exactly
    n = stl.sections_for(0.02, EDGE)
    ri = stl.area_radius(0.02, n)
    ro_poly_area = n / 2 * (ri + 0.004) ** 2 * math.sin(2 * math.pi / n)
    assert tube.volume == pytest.approx((ro_poly_area - math.pi * 0.02**2) * 0.16, rel=1e-9)


def test_area_radius_gives_the_circle_area():
    for n in (24, 50, 200):
        rv = stl.area_radius(0.0375, n)
        assert n / 2 * rv**2 * math.sin(2 * math.pi / n) == pytest.approx(math.pi * 0.0375**2, rel=1e-12)
        assert rv > 0.0375


@pytest.mark.parametrize("case_file", ["ucs_tiny_liggghts.toml", "beam_tiny.toml"])
def test_planned_meshes_read_back_from_their_stl_text_as_closed_solids(case_file):

    case = load_case(DATA / case_file)
    if case.packing.engine != "liggghts":
        case = case.with_changes({"packing.engine": "liggghts"})
    plan = plan_liggghts_packing(case, case_file, "test")
    walls = (
        {"mould.stl"} if case.specimen.shape == "cylinder" else {f"mould_{s}.stl" for s in ("xlo", "xhi", "ylo", "yhi")}
    )
    assert set(plan.meshes) == walls | {"bottom.stl", "top.stl"}
    for name in plan.meshes:
        assert f"meshes/{name}" in plan.deck
    for name, text in plan.meshes.items():
        assert text.startswith(f"solid {name[:-4]}")
        mesh = trimesh.load(io.StringIO(text), file_type="stl")
        parts = trimesh.graph.split(mesh, only_watertight=False, repair=False, engine="scipy")
        assert all(stl.check_solid(p) == [] for p in parts), name
        assert len(parts) == 1
