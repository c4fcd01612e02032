"""Triangle meshes of the LIGGGHTS stage's walls (mould, platens, rollers, boxes), as closed solids.

Every body is a watertight solid with outward normals, so any mesh here can be checked the same way
(``check_solid``). Faces are kept close to equilateral: each straight run of the profile is split into
pieces no longer than ``edge`` (m), because LIGGGHTS rejects slivers ("minimum angle of mesh element
is lower than the specified curvature"). A cylinder's polygon is placed on the radius whose polygon
has the circle's area (``area_radius``), so a mould of n sides holds the volume of the round one.
Meshes are made with trimesh and written as ASCII STL, the format LIGGGHTS 3.8.0 reads.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import trimesh
from trimesh.exchange.stl import export_stl_ascii

from cdem.io import write_text


def sections_for(radius: float, edge: float, minimum: int = 24) -> int:
    """Polygon sides so that each side is at most ``edge`` long (radius and edge in m)."""
    return max(minimum, int(math.ceil(2.0 * math.pi * radius / edge)))


def area_radius(radius: float, sections: int) -> float:
    """Vertex radius (m) of the regular polygon of ``sections`` sides whose area is pi radius^2."""
    return radius * math.sqrt(2.0 * math.pi / (sections * math.sin(2.0 * math.pi / sections)))


def _split(a: tuple[float, float], b: tuple[float, float], edge: float) -> list[tuple[float, float]]:
    """Points from a towards b (b excluded), pieces at most ``edge`` long."""
    n = max(1, int(math.ceil(math.hypot(b[0] - a[0], b[1] - a[1]) / edge)))
    return [(a[0] + (b[0] - a[0]) * k / n, a[1] + (b[1] - a[1]) * k / n) for k in range(n)]


def _profile(corners: list[tuple[float, float]], edge: float) -> np.ndarray:
    """The polyline through ``corners`` with every run split into pieces <= edge."""
    pts: list[tuple[float, float]] = []
    for a, b in zip(corners[:-1], corners[1:]):
        pts += _split(a, b, edge)
    pts.append(corners[-1])
    return np.array(pts)


def _revolve(corners: list[tuple[float, float]], sections: int, edge: float) -> trimesh.Trimesh:
    """Revolve an (r, z) profile about the z axis: a closed loop (a tube) or a run from the axis back
    to the axis (a solid cylinder). Counter-clockwise profiles give outward normals."""
    mesh = trimesh.creation.revolve(_profile(corners, edge), sections=sections)
    mesh.merge_vertices()
    return mesh


def tube(inner_radius: float, thickness: float, z0: float, z1: float, edge: float) -> trimesh.Trimesh:
    """A mould: thick-walled cylinder around the z axis from z0 to z1 (m); its bore has the area of
    a circle of ``inner_radius``."""
    n = sections_for(inner_radius, edge)
    ri = area_radius(inner_radius, n)
    ro = ri + thickness
    corners = [(ri, z0), (ro, z0), (ro, z1), (ri, z1), (ri, z0)]
    return _revolve(corners, n, edge)


def disc(radius: float, thickness: float, z_centre: float, edge: float) -> trimesh.Trimesh:
    """A platen: solid cylinder of ``radius`` (area-equal polygon), axis z, centred at z_centre (m)."""
    n = sections_for(radius, edge)
    r = area_radius(radius, n)
    h = thickness / 2.0
    corners = [(0.0, z_centre - h), (r, z_centre - h), (r, z_centre + h), (0.0, z_centre + h)]
    return _revolve(corners, n, edge)


def roller(radius: float, length: float, centre: tuple[float, float, float], edge: float) -> trimesh.Trimesh:
    """A roller: solid cylinder of ``radius`` and ``length`` with its axis along y, centred at ``centre`` (m)."""
    mesh = disc(radius, length, 0.0, edge)
    mesh.apply_transform(trimesh.transformations.rotation_matrix(math.pi / 2.0, [1.0, 0.0, 0.0]))
    mesh.apply_translation(centre)
    return mesh


def box(lo: tuple[float, float, float], hi: tuple[float, float, float], edge: float) -> trimesh.Trimesh:
    """An axis-aligned solid box from corner lo to corner hi (m), each face a grid of cells <= edge."""
    lo_a, hi_a = np.asarray(lo, float), np.asarray(hi, float)
    counts = [max(1, int(math.ceil((hi_a[k] - lo_a[k]) / edge))) for k in range(3)]
    ticks = [np.linspace(lo_a[k], hi_a[k], counts[k] + 1) for k in range(3)]
    vertices, faces = [], []
    for axis in range(3):
        u_ax, v_ax = [k for k in range(3) if k != axis]
        for side, value in ((0, lo_a[axis]), (1, hi_a[axis])):
            uu, vv = np.meshgrid(ticks[u_ax], ticks[v_ax], indexing="ij")
            pts = np.zeros((uu.size, 3))
            pts[:, axis], pts[:, u_ax], pts[:, v_ax] = value, uu.ravel(), vv.ravel()
            base = sum(len(v) for v in vertices)
            nu, nv = uu.shape
            idx = base + np.arange(nu * nv).reshape(nu, nv)
            a, b, c, d = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
            quads = np.stack([a.ravel(), b.ravel(), c.ravel(), d.ravel()], axis=1)
            tris = np.vstack([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])  # normal along e_u x e_v
            along = 1 if axis != 1 else -1  # e_u x e_v is +x, -y, +z for the three axes
            if along != (1 if side else -1):
                tris = tris[:, ::-1]
            vertices.append(pts)
            faces.append(tris)
    mesh = trimesh.Trimesh(np.vstack(vertices), np.vstack(faces), process=True)
    mesh.merge_vertices()
    return mesh


def check_solid(mesh: trimesh.Trimesh) -> list[str]:
    """Problems that would make a wall mesh unsafe: open edges, inconsistent winding, inward normals."""
    problems = []
    if not mesh.is_watertight:
        problems.append("not watertight")
    if not mesh.is_winding_consistent:
        problems.append("inconsistent winding")
    if mesh.is_watertight and mesh.volume <= 0.0:
        problems.append("normals point inwards (negative volume)")
    return problems


def stl_text(mesh: trimesh.Trimesh, name: str) -> str:
    """ASCII STL of one solid."""
    text = export_stl_ascii(mesh)
    return text.replace("solid \n", f"solid {name}\n", 1) if text.startswith("solid \n") else text


def write_stl(path: str | Path, mesh: trimesh.Trimesh, name: str) -> None:
    """Write a checked solid as ASCII STL, atomically."""
    problems = check_solid(mesh)
    if problems:
        raise ValueError(f"mesh {name} for {path}: {', '.join(problems)}")
    write_text(path, stl_text(mesh, name))
