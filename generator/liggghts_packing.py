"""The LIGGGHTS packing stage, decided before the engine starts: templates, meshes, deck, servo plan.

LIGGGHTS 3.8.0 only knows constant-radius particle templates, so each sieve bin becomes
``templates_per_bin`` templates: the bin's radius range is cut into equal parts and each part is
represented by the radius with that part's mean R^3, so the bin's solid volume is kept. Every template
gets its exact share of the particle count of eq. 3.1 (the same count the LAMMPS packing uses), and
the templates are inserted one after another, largest first, with ``particles_in_region`` as a
running total: no random draw stands between the sieve curve and the assembly.

Geometry (m): the bottom platen's top face is at z = -height/2, as in the LAMMPS packing. With
``compaction = "grow"`` the particles go in at a reduced size into the mould closed by the top platen
at the height where, at full size, they fill ``growth_fraction`` of it, and grow to full size there,
so that both ends form against a platen; with ``"pour"`` they go in loose above the bottom platen and
settle under gravity, leaving a free top surface. Either way the top platen is then driven by
LIGGGHTS' servo (``fix mesh/surface/stress/servo``) to the compaction force. Masses are scaled by
``packing.density_scale``, as in the LAMMPS packing (statics do not depend on them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from cdem.generator.case import Case

from . import stl
from .grading import SizeBin, particle_counts, size_bins
from .render import header_context, num, render


@dataclass(frozen=True)
class Template:
    radius: float  # m
    count: int
    bin_index: int  # sieve bin it stands for


def grading_templates(case: Case, solid_volume: float) -> list[Template]:
    """Constant-radius templates, largest first, whose counts and volumes follow the sieve curve."""
    g = case.grading
    per_bin = case.packing.liggghts.templates_per_bin
    out: dict[float, list] = {}
    bins = size_bins(g.sieve_sizes, g.passing, g.d_min)
    for i, (b, n) in enumerate(zip(bins, particle_counts(bins, solid_volume))):
        if n == 0:
            continue
        parts = 1 if b.d_hi - b.d_lo < 1e-15 else per_bin
        step = (b.d_hi - b.d_lo) / parts
        for k in range(parts):
            part = SizeBin(b.d_lo + k * step, b.d_lo + (k + 1) * step, 0.0)
            r = part.mean_cubed_radius ** (1.0 / 3.0)  # keeps the part's solid volume
            count = n // parts + (1 if k < n % parts else 0)
            if count:
                entry = out.setdefault(round(r, 15), [r, 0, i])
                entry[1] += count
    return [Template(r, cnt, i) for _, (r, cnt, i) in sorted(out.items(), reverse=True)]


def template_radii(templates: list[Template]) -> np.ndarray:
    """Every particle's radius (m), in insertion order."""
    return np.concatenate([np.full(t.count, t.radius) for t in templates]) if templates else np.empty(0)


def primes(seed: int, count: int) -> list[int]:
    """``count`` distinct primes above 10,000 drawn from ``seed`` (LIGGGHTS wants prime seeds > 10000)."""
    rng = np.random.default_rng(seed)
    found: list[int] = []
    while len(found) < count:
        q = int(rng.integers(10_007, 2_000_000_000))
        while not _is_prime(q):
            q += 1
        if q not in found:
            found.append(q)
    return found


def _is_prime(n: int) -> bool:
    if n < 2 or n % 2 == 0:
        return n == 2
    return all(n % d for d in range(3, int(math.isqrt(n)) + 1, 2))


@dataclass
class LiggghtsPlan:
    deck: str
    meshes: dict[str, str]  # file name under meshes/ -> ASCII STL
    templates: list[Template]
    n_particles: int
    area: float  # m^2, bore cross-section
    z_bottom: float  # m, top face of the bottom platen
    target_force: float  # N, compaction force on the top platen
    servo_stress: float  # Pa
    timestep: float  # s
    plate_thickness: float  # m, of the platens
    hold: dict = field(default_factory=dict)  # what the worker's hold loop needs

    def worker_plan(self, deck_file: str, out_file: str) -> dict:
        return {
            "deck": deck_file,
            "out": out_file,
            "servo_fix": "top",
            "force_fix": "force_avg",
            "target_force": self.target_force,
            **self.hold,
        }


def hertz_timestep(r_min: float, density: float, modulus: float, poisson: float, safety: float) -> float:
    """Rayleigh time step of the smallest sphere (s), times ``safety``."""
    shear = modulus / (2.0 * (1.0 + poisson))
    return safety * math.pi * r_min * math.sqrt(density / shear) / (0.1631 * poisson + 0.8766)


def plan_liggghts_packing(case: Case, case_file: str, case_hash: str) -> LiggghtsPlan:
    p, lg, s = case.packing, case.packing.liggghts, case.specimen
    hx, hy, hz = s.half_extents()
    area = math.pi * hx**2 if s.shape == "cylinder" else 4.0 * hx * hy
    volume = area * s.height
    templates = grading_templates(case, volume * (1.0 - case.grading.porosity))
    radii = template_radii(templates)
    r_min, r_max = float(radii.min()), float(radii.max())
    edge = lg.mesh_edge if lg.mesh_edge is not None else 2.0 * case.grading.d_min
    z_bottom = -hz
    grow = lg.compaction == "grow"
    rho = case.material.density * p.density_scale
    poisson = 0.25
    dt = hertz_timestep(r_min, rho, lg.young_modulus, poisson, p.timestep_safety)
    plate = max(2.0 * edge, 0.05 * min(hx, hy) * 2.0)  # platen thickness, m
    solid = float(np.sum(4.0 / 3.0 * np.pi * radii**3))  # m^3
    scale, fill_height, z_top0, settle_steps = _filling(case, area, solid, dt, r_max, len(templates))
    z_fill = z_bottom + fill_height
    z_mould = z_top0 + plate + 2.0 * r_max
    wall = plate
    meshes = _meshes(s.shape, hx, hy, z_bottom, z_top0, z_mould, plate, wall, edge)
    stress = (
        lg.servo_stress
        if lg.servo_stress is not None
        else (0.5 * p.locked_in_stress_fraction * case.material.compressive_strength)
    )
    force = stress * area
    margin = 2.0 * r_max + wall
    rows = _template_rows(case, templates, scale)
    n_particles = rows[-1]["total"]
    if s.shape == "cylinder":
        fill_region = f"cylinder z 0.0 0.0 {num(hx)} {num(z_bottom)} {num(z_fill)}"
    else:
        fill_region = f"block {num(-hx)} {num(hx)} {num(-hy)} {num(hy)} {num(z_bottom)} {num(z_fill)}"
    ctx = header_context("packing", case_file, case.meta.name, case_hash, case.meta.seed)
    ctx.update(
        box={
            "xlo": num(-hx - margin),
            "xhi": num(hx + margin),
            "ylo": num(-hy - margin),
            "yhi": num(hy + margin),
            "zlo": num(z_bottom - plate - margin),
            "zhi": num(z_mould + margin),
        },
        skin=num(0.3 * r_min),
        modulus=num(lg.young_modulus),
        poisson=num(poisson),
        restitution=num(lg.restitution),
        friction=num(lg.friction),
        timestep=num(dt),
        density=num(rho),
        templates=rows,
        fill_region=fill_region,
        top_centre=num(z_top0 + plate / 2.0),
        target_force=num(force),
        servo_velocity=num(lg.servo_velocity),
        contact_velocity=num(lg.servo_contact_velocity),
        servo_ratio=num(lg.servo_contact_velocity * dt / r_min),
        thermo_every=lg.check_every,
        n_particles=n_particles,
        settle_steps=settle_steps,
        average_every=max(1, lg.check_every // 100),
        average_count=min(100, lg.check_every),
        compaction=lg.compaction,
        scale=num(scale),
        growth_increments=p.growth_increments,
        steps_per_increment=p.steps_per_increment,
        growth_factor=repr((1.0 / scale) ** (1.0 / p.growth_increments)),
        growth_timestep=num(dt * scale),  # the Rayleigh step is proportional to the radius
        fill_text=(
            f"the closed mould ({num(fill_height)} m) at {num(scale)} x their radii (solid fraction "
            f"{num(lg.insertion_fraction)})"
            if grow
            else f"{num(fill_height)} m of bore above the bottom platen at solid fraction {num(lg.insertion_fraction)}"
        ),
        stress=num(stress),
        mesh_edge=num(edge),
    )
    ctx["fixed_meshes"] = [name[:-4] for name in meshes if name != "top.stl"]
    deck = render("liggghts", "pack.lig.j2", ctx)
    hold = {
        "tolerance": lg.servo_tolerance,
        "window": lg.hold_window,
        "check_every": lg.check_every,
        "max_steps": lg.max_steps,
        "n_particles": n_particles,
    }
    return LiggghtsPlan(deck, meshes, templates, n_particles, area, z_bottom, force, stress, dt, plate, hold)


def _filling(case: Case, area: float, solid: float, dt: float, r_max: float, n_templates: int):
    """(radius scale at insertion, fill height m, the top platen's first z m, settling steps) of the
    compaction: 'grow' inserts at reduced radii into the closed mould and grows them to full size (still
    loose) before the servo compacts; 'gravity' inserts loose above the bottom platen and lets them settle."""
    p, lg = case.packing, case.packing.liggghts
    z_bottom = -case.specimen.half_extents()[2]
    if lg.compaction == "grow":
        scale = (lg.insertion_fraction / lg.growth_fraction) ** (1.0 / 3.0)
        fill_height = solid / (lg.growth_fraction * area)
        z_top0 = z_bottom + fill_height  # the top platen closes the mould while the particles grow
        growth_steps = p.growth_increments * p.steps_per_increment
        settle_steps = p.steps_per_increment  # relaxation at full size, platen held
    else:
        scale = 1.0
        fill_height = solid / (lg.insertion_fraction * area)
        z_top0 = z_bottom + fill_height + 0.5 * r_max  # lower face of the top platen at the start
        growth_steps = 0
        settle_steps = int(math.ceil(3.0 * math.sqrt(2.0 * fill_height / 9.81) / dt))  # three fall times
    # the insertions take one step each: the last run before the hold ends on a multiple of a chunk (the
    # hold's chunks must end on multiples of check_every steps, fix ave/time)
    settle_steps += (-(n_templates + growth_steps + settle_steps)) % lg.check_every
    return scale, fill_height, z_top0, settle_steps


def _template_rows(case: Case, templates, scale: float) -> list[dict]:
    """The deck's particle templates: radius (m, at insertion), count, running total and three seeds each."""
    seeds = primes(case.meta.seed, 3 * len(templates))
    cum = np.cumsum([t.count for t in templates])
    return [
        {
            "i": k + 1,
            "radius": repr(scale * t.radius),
            "count": t.count,
            "total": int(cum[k]),
            "seed_template": seeds[3 * k],
            "seed_distribution": seeds[3 * k + 1],
            "seed_insert": seeds[3 * k + 2],
        }
        for k, t in enumerate(templates)
    ]


def _meshes(
    shape: str,
    hx: float,
    hy: float,
    z_bottom: float,
    z_top0: float,
    z_mould: float,
    plate: float,
    wall: float,
    edge: float,
) -> dict[str, str]:
    """ASCII STL of the mould, bottom platen and top platen (closed solids, outward normals)."""
    if shape == "cylinder":
        bodies = {
            "mould": stl.tube(hx, wall, z_bottom - plate, z_mould, edge),
            "bottom": stl.disc(hx, plate, z_bottom - plate / 2.0, edge),
            # the top platen fits the bore with a quarter of a mesh edge to spare, so that it slides
            "top": stl.disc(hx - 0.25 * edge, plate, z_top0 + plate / 2.0, edge),
        }
    else:
        # four walls, each its own closed box (and file); the y walls overlap the x walls' ends
        sides = {
            "mould_xlo": ((-hx - wall, -hy - wall), (-hx, hy + wall)),
            "mould_xhi": ((hx, -hy - wall), (hx + wall, hy + wall)),
            "mould_ylo": ((-hx - 2 * wall, -hy - wall), (hx + 2 * wall, -hy)),
            "mould_yhi": ((-hx - 2 * wall, hy), (hx + 2 * wall, hy + wall)),
        }
        bodies = {
            name: stl.box((a[0], a[1], z_bottom - plate), (b[0], b[1], z_mould), edge) for name, (a, b) in sides.items()
        }
        bodies |= {
            "bottom": stl.box((-hx, -hy, z_bottom - plate), (hx, hy, z_bottom), edge),
            "top": stl.box(
                (-hx + 0.25 * edge, -hy + 0.25 * edge, z_top0),
                (hx - 0.25 * edge, hy - 0.25 * edge, z_top0 + plate),
                edge,
            ),
        }
    out = {}
    for name, mesh in bodies.items():
        problems = stl.check_solid(mesh)
        if problems:
            raise ValueError(f"mesh {name}: {', '.join(problems)}")
        out[f"{name}.stl"] = stl.stl_text(mesh, name)
    return out
