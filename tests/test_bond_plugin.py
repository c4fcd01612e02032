"""The bond plugin (``cdem/plugin``: bond style cdem, fix cdem/bond/breaks) on two spheres whose
motion is prescribed (fix move), against hand-computed forces, moments, thresholds and energies; and
a free pair across two MPI ranks and through a restart file, compared bit for bit."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from two_spheres import R, two_sphere_deck

pytestmark = pytest.mark.engine

# both spheres of radius R touch at the start (L = D0 = 2R)
E, KRAT = 30e9, 2.4
SIGMA_T, COHESION, PHI = 5e6, 10e6, 20.0
DT = 1e-8  # s
AREA = math.pi * R**2
INERTIA = math.pi * R**4 / 4.0
POLAR = 2.0 * INERTIA
KN = E / (2 * R)  # Pa/m
KS = KN / KRAT
SCRIPT = Path(__file__).parent / "scripts" / "bond_pair_motion.py"


def deck(
    dump: Path,
    model: int = 1,
    beta: float = 1.0,
    softening: float = 0.0,
    cohesion: float = COHESION,
    scatter: float = 0.0,
    seed: int = 0,
    law: int = 0,
) -> str:
    coeffs = f"{model} {E} {KRAT} 1.0 {SIGMA_T} {cohesion} {PHI} {beta} 0.0 {softening} {scatter} {seed} {law}"
    return (
        two_sphere_deck(0.0, 2 * R, coeffs, 1)
        + f"""
dump broken all local 1 {dump} f_breaks[*]
compute bond_local all bond/local engpot
group one id 1
group two id 2
timestep {DT}
fix hold one move linear 0 0 0
thermo_style custom step ebond f_breaks[1]
thermo_modify lost ignore
"""
    )


class Pair:
    """The running engine with the two spheres; sphere 1 held, sphere 2 moved by ``move``."""

    def __init__(self, lmp, dump: Path):
        self.lmp = lmp
        self.dump = dump
        self.n_moves = 0

    def move(self, style: str, steps: int) -> None:
        if self.n_moves:
            self.lmp.command(f"unfix m{self.n_moves}")
        self.n_moves += 1
        self.lmp.command(f"fix m{self.n_moves} two move {style}")
        self.lmp.command(f"run {steps}")

    def force(self, atom: int) -> np.ndarray:
        return np.array(self.lmp._lmp.numpy.extract_atom("f")[atom - 1], dtype=float)

    def torque(self, atom: int) -> np.ndarray:
        return np.array(self.lmp._lmp.numpy.extract_atom("torque")[atom - 1], dtype=float)

    def totals(self) -> np.ndarray:
        from lammps import LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR

        return np.array(
            [self.lmp._lmp.numpy.extract_fix("breaks", LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR, nrow=k) for k in range(10)]
        )

    def broken_rows(self) -> np.ndarray:
        """Every row the fix published, as dump local wrote them."""
        from cdem.postproc.dumps import iter_frames

        self.lmp.command("undump broken")  # flushes the file
        parts = [f.data.to_numpy(dtype=float) for f in iter_frames(self.dump) if len(f.data)]
        self.lmp.command(f"dump broken all local 1 {self.dump} f_breaks[*]")
        self.lmp.command("dump_modify broken append yes")
        return np.vstack(parts) if parts else np.empty((0, 15))

    def ebond(self) -> float:
        return float(self.lmp._lmp.get_thermo("ebond"))

    def bond_local_energy(self) -> float:
        """The one bond's energy as compute bond/local reports it (J)."""
        from lammps import LMP_STYLE_LOCAL, LMP_TYPE_VECTOR

        return float(np.asarray(self.lmp._lmp.numpy.extract_compute("bond_local", LMP_STYLE_LOCAL, LMP_TYPE_VECTOR))[0])


@pytest.fixture
def run_pair(tmp_path, monkeypatch):
    """Factory: (engine, Pair) for a model and coefficients; the caller closes the engine. The engine
    runs in ``tmp_path`` (decks name files by relative paths only)."""
    from cdem.running.engine import Lammps

    monkeypatch.chdir(tmp_path)

    def make(model: int = 1, **kw):
        dump = Path(f"broken_{len(list(tmp_path.iterdir()))}.dump")
        lmp = Lammps()
        lmp.run_deck(deck(dump, model, **kw), "two bonded spheres")
        return lmp, Pair(lmp, dump)

    return make


def test_stretch_stiffness_and_energy(run_pair):
    lmp, p = run_pair()
    with lmp:
        p.move("linear 0.01 0 0", 100)  # opening u = 1e-8 m
        u = 0.01 * DT * 100
        assert p.force(2)[0] == pytest.approx(-KN * AREA * u, rel=1e-9)
        assert p.force(1)[0] == pytest.approx(KN * AREA * u, rel=1e-9)
        assert p.ebond() == pytest.approx(0.5 * KN * AREA * u**2, rel=1e-9)


def test_shear_stiffness_and_its_moment(run_pair):
    lmp, p = run_pair()
    with lmp:
        p.move("linear 0 0.01 0", 100)  # slide s = 1e-8 m along y
        s = 0.01 * DT * 100
        assert p.force(2)[1] == pytest.approx(-KS * AREA * s, rel=1e-6)
        # the shear force acts at the bond's point, R from each centre: torque R F about z on both
        assert p.torque(2)[2] == pytest.approx(KS * AREA * s * R, rel=1e-6)
        assert p.torque(1)[2] == pytest.approx(KS * AREA * s * R, rel=1e-6)
        assert p.ebond() == pytest.approx(0.5 * KS * AREA * s**2, rel=1e-6)
        assert p.bond_local_energy() == pytest.approx(p.ebond(), rel=1e-9)  # per-bond energy


def test_bending_stiffness(run_pair):
    """Sphere 2 turned about its own centre (z axis) by theta: bending moment kn I theta plus the
    shear of its surface point, R theta, acting at lever R."""
    lmp, p = run_pair()
    with lmp:
        period = 1.0
        p.move(f"rotate {2 * R} 0 0 0 0 1 {period}", 100)
        theta = 2 * math.pi / period * DT * 100
        assert p.torque(2)[2] == pytest.approx(-(KN * INERTIA + KS * AREA * R**2) * theta, rel=1e-5)
        assert p.force(2)[1] == pytest.approx(KS * AREA * R * theta, rel=1e-5)
        energy = 0.5 * KN * INERTIA * theta**2 + 0.5 * KS * AREA * (R * theta) ** 2
        assert p.ebond() == pytest.approx(energy, rel=1e-4)
        assert p.bond_local_energy() == pytest.approx(p.ebond(), rel=1e-9)


def test_twisting_stiffness(run_pair):
    lmp, p = run_pair()
    with lmp:
        period = 1.0
        p.move(f"rotate {2 * R} 0 0 1 0 0 {period}", 100)
        theta = 2 * math.pi / period * DT * 100
        assert p.torque(2)[0] == pytest.approx(-KS * POLAR * theta, rel=1e-6)
        assert p.torque(1)[0] == pytest.approx(KS * POLAR * theta, rel=1e-6)
        assert np.abs(p.force(2)).max() < 1e-9 * KS * AREA * R * theta


def test_tensile_break_at_the_strength(run_pair):
    lmp, p = run_pair(beta=1.0)
    with lmp:
        v = 0.01
        u_c = SIGMA_T / KN  # opening at sigma = sigma_t
        steps = int(1.5 * u_c / (v * DT))
        p.move(f"linear {v} 0 0", steps)
        rows = p.broken_rows()
        totals = p.totals()
    assert totals[0] == 1 and totals[1] == 1  # one break, in tension
    step = int(rows[0, 2])
    assert step == math.ceil(u_c / (v * DT) - 1e-9)  # the first step at which sigma >= sigma_t
    assert rows[0, 10] == pytest.approx(SIGMA_T * AREA, rel=v * DT / u_c * 1.01)
    assert rows[0, 9] == 1
    assert rows[0, 14] == pytest.approx(0.5 * rows[0, 10] ** 2 / (KN * AREA), rel=1e-9)
    assert totals[5] == pytest.approx(rows[0, 14])
    assert np.allclose(rows[0, 6:9], [R, 0, 0])  # the bond's point when it was made


@pytest.mark.parametrize("model", [1, 2])
def test_scattered_strength_is_the_hashed_factor_of_the_pair(run_pair, model):
    """bonds.strength_scatter: the bond of particles 1 and 2 breaks at f sigma_t, f = 1 + cv z with z drawn
    from the hash of the two ids and the seed (recomputed here independently of the engine)."""
    from cdem.generator.micro import bond_strength_factors

    cv, seed = 0.3, 7
    f = float(bond_strength_factors(np.array([[1, 2]]), cv, seed)[0])
    assert abs(f - 1.0) > 0.02  # the draw for this pair and seed is not the mean, so the test can tell
    lmp, p = run_pair(model, beta=0.0, scatter=cv, seed=seed)
    with lmp:
        v = 0.01
        u_c = f * SIGMA_T / KN
        p.move(f"linear {v} 0 0", int(1.5 * u_c / (v * DT)))
        rows = p.broken_rows()
    assert len(rows) == 1 and rows[0, 9] == 1
    if model == 1:
        assert rows[0, 10] == pytest.approx(f * SIGMA_T * AREA, rel=v * DT / u_c * 1.01)
    else:  # Hentz without softening breaks on reaching D_max = F_max / K_n
        assert int(rows[0, 2]) == math.ceil(u_c / (v * DT) - 1e-9)


def test_strength_factors_have_the_asked_scatter_and_are_reproducible():
    from cdem.generator.micro import bond_strength_factors

    rng = np.random.default_rng(0)
    pairs = np.sort(rng.integers(1, 10**6, size=(20000, 2)), axis=1)
    f = bond_strength_factors(pairs, 0.2, 11)
    assert np.mean(f) == pytest.approx(1.0, abs=0.01) and np.std(f) == pytest.approx(0.2, rel=0.03)
    assert np.array_equal(f, bond_strength_factors(pairs, 0.2, 11))
    assert not np.array_equal(f, bond_strength_factors(pairs, 0.2, 12))
    assert np.all(bond_strength_factors(pairs, 0.0, 11) == 1.0) and f.min() >= 0.1


@pytest.mark.parametrize("compression", [0.0, 0.5])
def test_shear_strength_rises_with_compression_by_tan_phi(run_pair, compression):
    """Slide after pressing the spheres together to sigma_n = -compression x c: the bond breaks in
    shear when |F_s| / A reaches c + |sigma_n| tan(phi)."""
    lmp, p = run_pair(beta=1.0)
    with lmp:
        v = 0.01
        sigma_n = compression * COHESION
        press_steps = int(round(sigma_n / KN / (v * DT)))
        if press_steps:
            p.move(f"linear {-v} 0 0", press_steps)
        sigma = -KN * press_steps * v * DT  # Pa, the normal stress reached (negative: compression)
        tau_c = COHESION - sigma * math.tan(math.radians(PHI))
        steps = int(1.5 * tau_c / KS / (v * DT))
        p.move(f"linear 0 {v} 0", steps)
        rows = p.broken_rows()
        totals = p.totals()
    assert totals[0] == 1 and totals[2] == 1 and rows[0, 9] == 2  # shear
    # sliding s also opens the pair by sqrt(D^2 + s^2) - D: the normal stress at the break
    s_break = rows[0, 11] / (KS * AREA)
    d = 2 * R - press_steps * v * DT
    sigma_break = KN * (math.hypot(d, s_break) - 2 * R)
    assert rows[0, 10] / AREA == pytest.approx(sigma_break, rel=1e-3, abs=1e-4 * COHESION)
    assert rows[0, 10] / AREA == pytest.approx(sigma, rel=5e-3, abs=1e-3 * COHESION)
    # broke within one step's shear increment of c - sigma tan(phi)
    tau_c_break = COHESION - rows[0, 10] / AREA * math.tan(math.radians(PHI))
    assert tau_c_break <= rows[0, 11] / AREA <= tau_c_break + KS * v * DT * 1.01
    assert rows[0, 11] / AREA == pytest.approx(tau_c, rel=2e-3)


def test_bending_break_is_recorded_as_bending(run_pair):
    lmp, p = run_pair(beta=1.0)
    with lmp:
        period = 0.1  # s: theta grows by 6.3e-5 rad a step, 0.19 % of the bending stress at the break
        p.move(f"rotate {2 * R} 0 0 0 0 1 {period}", 2000)
        rows = p.broken_rows()
    assert len(rows) == 1 and rows[0, 9] == 3  # tensile failure from the bending term
    sigma = rows[0, 10] / AREA + rows[0, 12] * R / INERTIA
    assert SIGMA_T <= sigma <= SIGMA_T * 1.003


def _hentz_pull(run_pair, softening: float, back_at: float | None = None):
    """Pull sphere 2 away 20 steps at a time, recording (opening, force on 2 along x); returns the
    curve, totals, break rows, F_max, K_n, D_max - D_eq, and the open engine and pair."""
    lmp, p = run_pair(model=2, softening=softening)
    fmax = SIGMA_T * AREA
    k = KN * AREA
    d_max = (softening + 1.0) * fmax / k
    v = 0.01
    du = v * DT
    curve = [(0.0, 0.0)]
    lmp.command(f"fix pull two move linear {v} 0 0")
    u = 0.0
    while p.totals()[0] == 0 and u < 1.2 * d_max:
        lmp.command("run 20")
        u += 20 * du
        curve.append((u, -p.force(2)[0]))
        if back_at is not None and u >= back_at * d_max:
            break
    return np.array(curve), p.totals(), p.broken_rows(), fmax, k, d_max, p, lmp


def test_hentz_softening_dissipates_the_area_under_the_curve(run_pair):
    curve, totals, rows, fmax, k, d_max, _, lmp = _hentz_pull(run_pair, softening=2.0)
    lmp.close()
    assert totals[0] == 1 and totals[1] == 1  # broke in tension at D_max
    assert curve[:, 1].max() == pytest.approx(fmax, rel=5e-3)
    area = np.trapezoid(curve[:, 1], curve[:, 0])
    dissipated = totals[6] + totals[5]  # softening + released at breakage (zero left at D_max)
    assert dissipated == pytest.approx(0.5 * fmax * d_max, rel=1e-3)
    assert dissipated == pytest.approx(area, rel=5e-3)
    assert totals[5] < 1e-3 * dissipated


def test_hentz_unloads_along_the_secant(run_pair):
    """Half-way down the softening branch, pushed back: the force follows the line to the origin."""
    lmp_curve, totals, _, fmax, k, d_max, p, lmp = _hentz_pull(run_pair, softening=2.0, back_at=0.6)
    with lmp:
        umax = lmp_curve[-1, 0]
        f_at_umax = lmp_curve[-1, 1]
        assert fmax * 0.5 < f_at_umax < fmax * 0.9  # on the softening branch
        lmp.command("unfix pull")
        lmp.command("fix push two move linear -0.01 0 0")
        lmp.command(f"run {int(round(0.5 * umax / (0.01 * DT)))}")
        u = umax - int(round(0.5 * umax / (0.01 * DT))) * 0.01 * DT
        assert -p.force(2)[0] == pytest.approx(f_at_umax * u / umax, rel=1e-3)
        assert p.totals()[0] == 0


def test_hentz_without_softening_is_brittle(run_pair):
    curve, totals, rows, fmax, k, d_max, _, lmp = _hentz_pull(run_pair, softening=0.0)
    lmp.close()
    assert totals[0] == 1
    assert rows[0, 14] == pytest.approx(0.5 * fmax**2 / k, rel=5e-3)  # all the elastic energy released
    assert totals[6] == pytest.approx(0.0, abs=1e-12)


def _free_pair(model: int, ranks: int, extra: list[str] | None = None, cwd: Path | None = None) -> str:
    mpiexec = Path(sys.executable).parent / "mpiexec"
    cmd = [str(mpiexec), "-n", str(ranks), sys.executable, str(SCRIPT), str(model), *(extra or [])]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=cwd or Path(__file__).parent.parent)
    assert res.returncode == 0, res.stdout + res.stderr
    return next(line for line in res.stdout.splitlines() if line.startswith("STATE"))


@pytest.mark.two_ranks
@pytest.mark.parametrize("model", [1, 2, 3, 4])
def test_bond_across_two_ranks_matches_one_rank_bit_for_bit(model):
    assert _free_pair(model, 2, ["1000"]) == _free_pair(model, 1, ["1000"])


@pytest.mark.parametrize("model", [1, 2, 3, 4])
def test_restart_gives_the_identical_next_1000_steps(tmp_path, model):
    """Run 500 steps and write a restart file; the next 1,000 steps read back from it equal the next
    1,000 steps of the run that carried on (two runs of 500 in the same engine)."""
    _free_pair(model, 1, ["500", "write", "pair.restart"], cwd=tmp_path)  # relative: decks name no absolute path
    resumed = _free_pair(model, 1, ["1000", "read", "pair.restart"], cwd=tmp_path)
    carried_on = _free_pair(model, 1, ["1500", "split500"])
    assert resumed == carried_on


# ---- steel (model 3): sigma_t is the yield stress, c the shear yield, softening the fracture strain ----
FY, TAU_Y, EPS_U = 5e6, 3e6, 0.01  # Pa, Pa, - (a weak "steel" on the test pair: yield at u = FY / KN)


def test_steel_yields_on_a_flat_plateau_and_unloads_elastically(run_pair):
    """Pull past yield: the force stops at f_y A; the plastic work is f_y A times the plastic elongation;
    pushed back, it unloads along the elastic slope and keeps its plastic elongation."""
    lmp, p = run_pair(model=3, cohesion=TAU_Y, softening=EPS_U)
    with lmp:
        v = 0.01
        u_y = FY / KN  # 3e-7 m: 1.5 x 10^-4 strain on L0 = 2R
        steps = int(3 * u_y / (v * DT))
        p.move(f"linear {v} 0 0", steps)
        u = v * DT * steps
        assert -p.force(2)[0] == pytest.approx(FY * AREA, rel=1e-9)
        totals = p.totals()
        assert totals[8] == pytest.approx(FY * AREA * (u - u_y), rel=2e-3)
        assert p.ebond() == pytest.approx(0.5 * (FY * AREA) ** 2 / (KN * AREA), rel=1e-9)  # elastic part only
        assert p.bond_local_energy() == pytest.approx(p.ebond(), rel=1e-9)
        back = int(0.5 * u_y / (v * DT))
        p.move(f"linear {-v} 0 0", back)
        expected = FY * AREA - KN * AREA * v * DT * back
        assert -p.force(2)[0] == pytest.approx(expected, rel=1e-6)
        assert p.totals()[8] == pytest.approx(totals[8], rel=1e-9)  # no plastic work while unloading
        assert p.totals()[0] == 0


def test_steel_yields_in_compression_too(run_pair):
    lmp, p = run_pair(model=3, cohesion=TAU_Y, softening=EPS_U)
    with lmp:
        v = 0.01
        p.move(f"linear {-v} 0 0", int(2 * FY / KN / (v * DT)))
        assert p.force(2)[0] == pytest.approx(FY * AREA, rel=1e-9)  # pushed back by the yield force


def test_steel_bending_moment_is_capped_at_the_plastic_moment(run_pair):
    """Sphere 2 turned about z far past the elastic rotation: the bending moment stays at
    f_y 4 R^3 / 3 (plastic moment of a solid circle) and the shear force at the shear yield."""
    lmp, p = run_pair(model=3, cohesion=TAU_Y, softening=EPS_U)
    with lmp:
        m_p = FY * 4.0 / 3.0 * R**3
        theta_y = m_p / (KN * INERTIA)
        period = 1.0
        steps = int(4 * theta_y / (2 * math.pi / period * DT)) + 1
        p.move(f"rotate {2 * R} 0 0 0 0 1 {period}", steps)
        shear = TAU_Y * AREA
        assert abs(p.force(2)[1]) == pytest.approx(shear, rel=1e-6)
        assert abs(p.torque(2)[2]) == pytest.approx(m_p + shear * R, rel=1e-3)
        assert p.totals()[8] > 0.0 and p.totals()[0] == 0


def test_steel_breaks_at_its_fracture_strain_not_before(run_pair):
    lmp, p = run_pair(model=3, cohesion=TAU_Y, softening=EPS_U)
    with lmp:
        v = 1.0
        u_c = EPS_U * 2 * R  # rest length 2R
        p.move(f"linear {v} 0 0", int(0.98 * u_c / (v * DT)))
        assert p.totals()[0] == 0 and -p.force(2)[0] == pytest.approx(FY * AREA, rel=1e-9)
        p.move(f"linear {v} 0 0", int(0.04 * u_c / (v * DT)))
        rows = p.broken_rows()
        totals = p.totals()
    assert totals[0] == 1 and totals[1] == 1 and rows[0, 9] == 1  # a tension break
    assert rows[0, 10] == pytest.approx(FY * AREA, rel=1e-5)  # the dump writes 6 digits


# ---- cohesive (model 4): the parallel bond softening with one damage variable; softening = G_b (J/m^2) ----
G_B = 2.0  # J/m^2: w_c = 2 um for the bilinear law, six times the elastic opening at the strength
LAW_CODES = {"linear": 1, "bilinear": 2, "exponential": 3}
LAW_K = {"linear": 2.0, "bilinear": 5.0, "exponential": math.log(100.0) / 0.99}


def _shape(law: str, x: np.ndarray) -> np.ndarray:
    """Traction over strength at x = (delta - delta_0) / w_c, the laws' closed forms."""
    x = np.asarray(x, dtype=float)
    if law == "linear":
        return 1.0 - x
    if law == "bilinear":
        return np.where(x <= 0.2, 1.0 - 4.0 * x, 0.25 * (1.0 - x))
    return 100.0 ** (-x)


def _cohesive_drive(run_pair, law: str, direction: str, stop_at: float | None = None):
    """Move sphere 2 along x (opening) or y (slip) 10 steps at a time until the bond breaks (or the
    relative displacement reaches ``stop_at`` m), recording (displacement, force on 2 along it)."""
    lmp, p = run_pair(model=4, softening=G_B, law=LAW_CODES[law], beta=0.0)
    v = 0.05
    axis = 0 if direction == "x" else 1
    motion = f"linear {v} 0 0" if direction == "x" else f"linear 0 {v} 0"
    lmp.command(f"fix pull two move {motion}")
    curve = [(0.0, 0.0)]
    u = 0.0
    w_c = LAW_K[law] * G_B / SIGMA_T
    while p.totals()[0] == 0 and u < 40 * w_c:
        lmp.command("run 10")
        u += 10 * v * DT
        curve.append((u, -p.force(2)[axis]))
        if stop_at is not None and u >= stop_at:
            break
    return np.array(curve), p, lmp


@pytest.mark.parametrize("law", ["linear", "bilinear", "exponential"])
def test_cohesive_tension_follows_the_law_and_dissipates_its_fracture_energy(run_pair, law):
    """Pulled apart: elastic to sigma_t A at delta_0 = sigma_t / kn, then F = sigma_t A g((u - delta_0) / w_c)
    with w_c = k G_b / sigma_t, broken at u = delta_0 + w_c; what it dissipates (softening, plus what is left at
    the break) is the area under the curve, A (sigma_t delta_0 / 2 + G_b)."""
    curve, p, lmp = _cohesive_drive(run_pair, law, "x")
    with lmp:
        totals = p.totals()
        rows = p.broken_rows()
    d0, w_c = SIGMA_T / KN, LAW_K[law] * G_B / SIGMA_T
    u, f = curve[:, 0], curve[:, 1]
    assert totals[0] == 1 and totals[1] == 1 and rows[0, 9] == 1  # one break, in tension
    assert totals[9] == 1  # one bond began to soften
    # the peak is sigma_t A, sampled every 10 steps: the steepest law falls by at most 5 record / w_c between two
    assert SIGMA_T * AREA * (1.0 - 5.0 * 10 * 0.05 * DT / w_c) <= f.max() <= SIGMA_T * AREA * (1.0 + 1e-9)
    soft = (u > d0 * 1.001) & (u < d0 + w_c * 0.999)
    expected = SIGMA_T * AREA * _shape(law, (u[soft] - d0) / w_c)
    assert np.abs(f[soft] - expected).max() < 5e-3 * SIGMA_T * AREA
    elastic = u < d0 * 0.999
    assert f[elastic] == pytest.approx(KN * AREA * u[elastic], rel=1e-6, abs=1e-9)
    u_break = d0 + w_c
    assert curve[-1, 0] == pytest.approx(u_break, abs=20 * 0.05 * DT)  # broke within two records of delta_0 + w_c
    dissipated = totals[6] + totals[5]  # softening, and what the bond still held at the break
    assert dissipated == pytest.approx(AREA * (0.5 * SIGMA_T * d0 + G_B), rel=5e-3)
    if law == "exponential":  # it breaks at 1 % of its strength, releasing what it still holds there
        assert totals[5] == pytest.approx(0.5 * 0.01 * SIGMA_T * AREA * u_break, rel=2e-2)
    else:
        assert totals[5] < 1e-3 * dissipated
    assert dissipated == pytest.approx(np.trapezoid(f, u), rel=5e-3)


def test_cohesive_shear_softens_over_the_same_critical_opening(run_pair):
    """Slid sideways: elastic to c A at delta_0 = c / ks, then the shear force falls along the bilinear law over
    the same w_c, and the bond breaks in shear having dissipated A (c delta_0 / 2 + c w_c / 5)."""
    curve, p, lmp = _cohesive_drive(run_pair, "bilinear", "y")
    with lmp:
        totals = p.totals()
        rows = p.broken_rows()
    d0, w_c = COHESION / KS, 5.0 * G_B / SIGMA_T
    u, f = curve[:, 0], curve[:, 1]
    assert totals[0] == 1 and totals[2] == 1 and rows[0, 9] == 2  # one break, in shear
    assert f.max() == pytest.approx(COHESION * AREA, rel=5e-3)
    soft = (u > d0 * 1.002) & (u < d0 + w_c * 0.999)
    expected = COHESION * AREA * _shape("bilinear", (u[soft] - d0) / w_c)
    assert np.abs(f[soft] - expected).max() < 1e-2 * COHESION * AREA
    assert curve[-1, 0] == pytest.approx(d0 + w_c, rel=5e-3)
    dissipated = totals[6] + totals[5]
    assert dissipated == pytest.approx(AREA * (0.5 * COHESION * d0 + COHESION * w_c / 5.0), rel=1e-2)
    assert dissipated == pytest.approx(np.trapezoid(f, u), rel=1e-2)


def test_cohesive_unloads_towards_the_origin_keeps_its_damage_and_closes_in_compression(run_pair):
    """Half-way down the softening branch and pushed back: the force follows the secant to the origin
    and nothing more is dissipated; pushed past the origin, the closed crack carries the full kn."""
    d0, w_c = SIGMA_T / KN, 5.0 * G_B / SIGMA_T
    curve, p, lmp = _cohesive_drive(run_pair, "bilinear", "x", stop_at=d0 + 0.5 * w_c)
    with lmp:
        umax, fmax_u = curve[-1]
        assert 0.1 * SIGMA_T * AREA < fmax_u < 0.2 * SIGMA_T * AREA  # on the second branch
        dissipated = p.totals()[6]
        lmp.command("unfix pull")
        lmp.command("fix push two move linear -0.05 0 0")
        back = int(round(0.5 * umax / (0.05 * DT)))
        lmp.command(f"run {back}")
        u = umax - back * 0.05 * DT
        assert -p.force(2)[0] == pytest.approx(fmax_u * u / umax, rel=1e-3)
        assert p.totals()[6] == pytest.approx(dissipated, rel=1e-12)
        lmp.command(f"run {back + int(round(d0 / (0.05 * DT)))}")  # to -d0: compression
        u = umax - (2 * back + int(round(d0 / (0.05 * DT)))) * 0.05 * DT
        assert u < 0 and -p.force(2)[0] == pytest.approx(KN * AREA * u, rel=1e-3)
        assert p.totals()[0] == 0 and p.totals()[6] == pytest.approx(dissipated, rel=1e-12)


def test_cohesive_damage_is_reported_per_bond(run_pair):
    """compute bond/local b1: the bond's damage D = 1 - (delta_0 / delta) g, 0 before the strength."""
    d0, w_c = SIGMA_T / KN, 5.0 * G_B / SIGMA_T
    curve, p, lmp = _cohesive_drive(run_pair, "bilinear", "x", stop_at=0.5 * d0)
    with lmp:
        from lammps import LMP_STYLE_LOCAL, LMP_TYPE_VECTOR

        lmp.command("compute damage all bond/local b1")
        lmp.command("run 0")
        assert float(np.asarray(lmp._lmp.numpy.extract_compute("damage", LMP_STYLE_LOCAL, LMP_TYPE_VECTOR))[0]) == 0.0
        lmp.command(f"run {int(round((d0 + 0.1 * w_c - curve[-1, 0]) / (0.05 * DT)))}")
        lmp.command("run 0")
        u = d0 + 0.1 * w_c
        d = float(np.asarray(lmp._lmp.numpy.extract_compute("damage", LMP_STYLE_LOCAL, LMP_TYPE_VECTOR))[0])
        assert d == pytest.approx(1.0 - d0 / u * (1.0 - 4.0 * 0.1), rel=2e-3)
