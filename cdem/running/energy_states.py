"""Stored energies and dissipation rates the engine does not tally, sampled after every history chunk.

Every rank works on what it owns and the engine sums over ranks: each interaction's value is put on
its local particle (the first atom of a local pair or bond entry, which the engine always owns) in
per-atom vectors, and ``compute reduce sum`` adds them up. Sampled (J, W):

- bonds (bpm/rotational): the work done on each bond, from its elastic state rebuilt from positions
  and orientations (``cdem.running.bond_energy``; integrated between samples by ``BondStateRecorder``), and
  the power of their normal and sliding dashpots;
- contacts (pair granular, hooke + linear_history): normal spring kn delta^2 / 2 and tangential
  spring |F_t|^2 / (2 kt), the normal dashpot's power F_d^2 / (eta m_eff) with F_d the total normal
  force minus kn delta, and friction F_t |v_t| at the contacts that slide (|F_t| = mu |F_n|), v_t the
  tangential velocity of the contact points.

- steel bonds (bpm/spring/plastic, normalize yes: axial force k (e - e_p) + gamma v_r, times the
  style's smoothing 1 - (e / e_c)^8): from the engine's bond force and length and the bond's length
  when the loading started (r0, from the specimen), the elastic strain e - e_p, so the elastic
  energy k r0 (e - e_p)^2 / 2, the plastic work k e_y r0 |e_p| (the yield force times the plastic
  elongation: exact while a bar yields one way, as under monotonic loading) and the dashpot power
  gamma v_r^2.

The powers are instantaneous values at the end of each chunk; integrated over time (trapezoid rule)
they are the dissipated energies (``cdem.postproc.energy``). The walls' work, local damping and gravity
are summed in the engine every ``output.energy_every`` steps by the plugin's compute cdem/power
(``_energy.lmp.j2``).
"""

from __future__ import annotations

import numpy as np

from cdem.bond_states import pair_keys
from cdem.running.bond_energy import BondStiffness, dashpot_power, elastic_state

SLIDING_TOLERANCE = 1e-6  # relative: a contact slides when |F_t| >= mu |F_n| (1 - this)
COLUMNS = [
    "bond_energy_J",
    "contact_energy_normal_J",
    "contact_energy_tangential_J",
    "power_contact_dashpot_W",
    "power_friction_W",
    "power_bond_dashpot_W",
    "sliding_contacts",
]
STEEL_COLUMNS = ["steel_elastic_J", "steel_plastic_J", "power_steel_dashpot_W"]
_STEEL_VECTORS = ["cdem_esteel", "cdem_psteel", "cdem_pdsteel"]
ENGINE_COLUMNS = {
    "power_in_W": "power_in",
    "power_local_damping_W": "power_local_damping",
    "power_gravity_W": "power_gravity",
    "power_boundary_W": "power_boundary",
}
_VECTORS = ["cdem_ebond", "cdem_ecn", "cdem_ect", "cdem_pdash", "cdem_pfric", "cdem_pbdash", "cdem_nslide"]


class AtomIndex:
    """Position of each id in ``tags`` (by default the atom ids a rank knows, owned or ghost); an id
    not there raises ``unknown``."""

    def __init__(self, tags: np.ndarray, unknown: str = "an atom of a local bond or contact is unknown to its rank"):
        self.order = np.argsort(tags, kind="stable")
        self.sorted = tags[self.order]
        self.unknown = unknown

    def __call__(self, ids: np.ndarray) -> np.ndarray:
        pos = np.searchsorted(self.sorted, ids)
        pos = np.clip(pos, 0, max(len(self.sorted) - 1, 0))
        if len(ids) and (len(self.sorted) == 0 or not np.all(self.sorted[pos] == ids)):
            raise RuntimeError(self.unknown)
        return self.order[pos]


class AtomArrays:
    """Views of the per-atom arrays this rank knows (owned then ghost atoms), copied."""

    def __init__(self, lmp):
        self.nlocal = lmp.setting("nlocal")
        n = self.nlocal + lmp.setting("nghost")

        def get(name):
            return lmp.atom_array(name, n)

        self.tags = get("id").astype(np.int64)
        self.x = get("x").reshape(n, 3)
        self.v = get("v").reshape(n, 3)
        self.omega = get("omega").reshape(n, 3)
        self.quat = get("quat").reshape(n, 4)
        self.radius = get("radius")
        self.mass = get("rmass")
        self.index = AtomIndex(self.tags)


class ContactTable:
    """Pair coefficients by atom type pair: kn (N/m), eta (1/s), kt (N/m), friction."""

    def __init__(self, contacts: list[dict]):
        n = max((max(int(c["i"]), int(c["j"])) for c in contacts), default=0) + 1
        self.kn, self.eta, self.kt, self.mu = (np.zeros((n, n)) for _ in range(4))
        for c in contacts:
            i, j = int(c["i"]), int(c["j"])
            for a, b in ((i, j), (j, i)):
                self.kn[a, b], self.eta[a, b] = float(c["kn"]), float(c["eta"])
                self.kt[a, b], self.mu[a, b] = float(c["kt"]), float(c["friction"])


class BondTable:
    """bpm/rotational coefficients by bond type; ``valid`` marks the types of that style."""

    def __init__(self, bond_table: list[dict]):
        n = max((t["bond_type"] for t in bond_table), default=0) + 1
        self.valid = np.zeros(n, dtype=bool)
        self.coef = {k: np.ones(n) for k in ("kr", "ks", "kt", "kb", "fcr", "fcs", "tct", "tcb")}
        self.gn = np.zeros(n)
        self.gs = np.zeros(n)
        for t in bond_table:
            if t.get("style") != "bpm/rotational":
                continue
            k = t["bond_type"]
            self.valid[k] = True
            for name in self.coef:
                self.coef[name][k] = float(t[name])
            self.gn[k], self.gs[k] = float(t["gn"]), float(t["gs"])

    def stiffness(self, btype: np.ndarray, r0: np.ndarray) -> BondStiffness:
        """Per bond; kr and ks divided by the bonding distance r0 (m), as the engine's ``normalize yes``."""
        c = {k: v[btype] for k, v in self.coef.items()}
        return BondStiffness(c["kr"] / r0, c["ks"] / r0, c["kt"], c["kb"], c["fcr"], c["fcs"], c["tct"], c["tcb"])


class BondReference:
    """Reference vectors of the specimen's bonds (m), x_small - x_large of the two particles (smaller
    and larger atom id) where the loading started, by pair key.

    bpm/rotational keeps exactly this as each bond's reference (its length and direction at the first
    setup, the particles' orientations then the identity; its own extras b1-b4 report the same under
    a single bond style). Under ``bond_style hybrid`` (the reinforced beams) the engine's bond/local
    extras are the previous bond's (the hybrid style copies its sub-style's extras before calling it),
    so the reference is taken from the specimen instead.
    """

    def __init__(self, spec):
        a, b = spec.bonds[:, 0] + 1, spec.bonds[:, 1] + 1  # atom ids of the data file
        small, large = np.minimum(a, b) - 1, np.maximum(a, b) - 1
        self.index = AtomIndex(pair_keys(a, b), unknown="a bond of the engine is not in the specimen")
        self.vector = spec.x[small] - spec.x[large]

    def __call__(self, keys: np.ndarray) -> np.ndarray:
        return self.vector[self.index(keys)]


def _of_types(rows: np.ndarray, atoms: np.ndarray, valid: np.ndarray) -> tuple[np.ndarray, ...]:
    """The bond/local rows whose bond type is marked in ``valid``, with their types and atom ids."""
    btype = atoms[:, 2].astype(np.int64)
    ok = (btype > 0) & (btype < len(valid))
    ok[ok] = valid[btype[ok]]
    return rows[ok], btype[ok], atoms[ok, 0].astype(np.int64), atoms[ok, 1].astype(np.int64)


def bond_sample(
    rows: np.ndarray,
    atoms: np.ndarray,
    arrays: AtomArrays,
    table: BondTable,
    reference: BondReference,
    smooth: bool = True,
) -> dict:
    """Per local bond entry (``compute bond/local dx dy dz`` and ``property/local batom1 batom2 btype``
    rows): ids, elastic state, the four criterion ratios, energy at break (J, upper estimate), dashpot
    power (W) and the local index of its first atom."""
    rows, btype, id1, id2 = _of_types(rows, atoms, table.valid)
    # the engine's frame: particle 1 the smaller id, r = x_1 - x_2, the reference likewise
    flip = id1 > id2
    sign = np.where(flip, -1.0, 1.0)[:, None]
    r = rows[:, 0:3] * sign
    r0 = reference(pair_keys(id1, id2))
    i_entry = arrays.index(id1)
    i_small = np.where(flip, arrays.index(id2), i_entry)
    i_large = np.where(flip, i_entry, arrays.index(id2))
    k = table.stiffness(btype, np.linalg.norm(r0, axis=1))
    st = elastic_state(r, r0, arrays.quat[i_small], arrays.quat[i_large], k)
    smooth_factor = 1.0 - st.criterion**4 if smooth else 1.0
    power = smooth_factor * dashpot_power(
        r,
        arrays.v[i_small],
        arrays.v[i_large],
        arrays.omega[i_small],
        arrays.omega[i_large],
        table.gn[btype],
        table.gs[btype],
    )
    return {
        "id1": id1,
        "id2": id2,
        "state": st,
        "at_break": st.energy_at_break(smooth),
        "power": power,
        "owner": i_entry,
        "tension_ratio": np.maximum(st.normal, 0.0) / k.fcr,
        "shear_ratio": st.shear / k.fcs,
        "bending_ratio": st.bending / k.tcb,
        "twisting_ratio": st.twisting / k.tct,
    }


class SteelTable:
    """bpm/spring/plastic coefficients by bond type: k (N), yield and fracture strains, gamma (N s/m)."""

    def __init__(self, bond_table: list[dict]):
        n = max((t["bond_type"] for t in bond_table), default=0) + 1
        self.valid = np.zeros(n, dtype=bool)
        self.k, self.eps_p, self.eps_c, self.gamma = (np.zeros(n) for _ in range(4))
        for t in bond_table:
            if t.get("style") != "bpm/spring/plastic":
                continue
            k = t["bond_type"]
            self.valid[k] = True
            self.k[k], self.eps_p[k], self.eps_c[k], self.gamma[k] = (
                float(t[c]) for c in ("k", "eps_p", "eps_c", "gamma")
            )


def steel_sample(
    rows: np.ndarray, atoms: np.ndarray, arrays: AtomArrays, table: SteelTable, reference: BondReference
) -> dict:
    """Per local steel bond (``compute bond/local dist force`` and ``property/local batom1 batom2 btype``
    rows): elastic energy and plastic work (J), dashpot power (W), the local index of its first atom."""
    rows, btype, id1, id2 = _of_types(rows, atoms, table.valid)
    i, j = arrays.index(id1), arrays.index(id2)
    r0 = np.linalg.norm(reference(pair_keys(id1, id2)), axis=1)  # the length when the loading started
    r = rows[:, 0]
    d = arrays.x[i] - arrays.x[j]
    v_r = np.sum(d * (arrays.v[i] - arrays.v[j]), axis=1) / r  # separation speed (m/s)
    k, g = table.k[btype], table.gamma[btype]
    strain = (r - r0) / r0
    smooth = 1.0 - (strain / table.eps_c[btype]) ** 8
    tension = np.divide(-rows[:, 1], smooth, out=np.zeros_like(r), where=smooth > 0)  # k (e - e_p) + gamma v_r
    elastic = (tension - g * v_r) / k
    plastic_strain = strain - elastic
    return {
        "owner": i,
        "elastic": 0.5 * k * r0 * elastic**2,
        "plastic": k * table.eps_p[btype] * r0 * np.abs(plastic_strain),
        "power": smooth * g * v_r**2,
    }


def contact_sample(rows: np.ndarray, atoms: np.ndarray, arrays: AtomArrays, table: ContactTable) -> dict:
    """Per local contact (``compute pair/local dist force p1 p2 p3`` and ``property/local patom1 patom2
    ptype1 ptype2`` rows): spring energies (J), dashpot and friction powers (W), sliding flag."""
    i = arrays.index(atoms[:, 0].astype(np.int64))
    j = arrays.index(atoms[:, 1].astype(np.int64))
    ti, tj = atoms[:, 2].astype(np.int64), atoms[:, 3].astype(np.int64)
    dist = rows[:, 0]
    delta = arrays.radius[i] + arrays.radius[j] - dist
    # bonded pairs stay in the pair list with their force switched off (special_bonds lj 0): the
    # engine reports exactly zero for them, which no touching contact has
    engaged = (rows[:, 1] != 0.0) | np.any(rows[:, 2:5] != 0.0, axis=1)
    touch = (delta > 0) & engaged
    i, j, ti, tj, delta, rows = i[touch], j[touch], ti[touch], tj[touch], delta[touch], rows[touch]
    kn, eta, kt, mu = table.kn[ti, tj], table.eta[ti, tj], table.kt[ti, tj], table.mu[ti, tj]
    fn = rows[:, 1]  # total normal force, repulsive positive
    ft = np.linalg.norm(rows[:, 2:5], axis=1)
    e_n = 0.5 * kn * delta**2
    e_t = np.divide(0.5 * ft**2, kt, out=np.zeros_like(ft), where=kt > 0)
    m_eff = arrays.mass[i] * arrays.mass[j] / (arrays.mass[i] + arrays.mass[j])
    f_damp = fn - kn * delta
    p_dash = np.divide(f_damp**2, eta * m_eff, out=np.zeros_like(fn), where=eta > 0)
    n = (arrays.x[i] - arrays.x[j]) / dist[touch][:, None]
    rel = (
        arrays.v[i]
        - arrays.v[j]
        - np.cross(arrays.radius[i][:, None] * arrays.omega[i] + arrays.radius[j][:, None] * arrays.omega[j], n)
    )
    vt = rel - np.sum(rel * n, axis=1)[:, None] * n
    sliding = (ft > 0) & (ft >= mu * np.abs(fn) * (1.0 - SLIDING_TOLERANCE))
    p_fric = np.where(sliding, ft * np.linalg.norm(vt, axis=1), 0.0)
    return {"owner": i, "e_n": e_n, "e_t": e_t, "p_dash": p_dash, "p_fric": p_fric, "sliding": sliding}


# the toolkit's bond style tallies its own bonds (deck variables of _broken.lmp.j2): elastic energy of
# the intact bonds, and since the start of loading, energy released at breakage, dissipated by
# softening and by the bond dashpots (J); and the count of bonds that have begun to soften (cohesive bonds:
# the micro-cracks, broken or not)
ENGINE_BOND_COLUMNS = {
    "bond_energy_J": "bond_energy",
    "bond_released_total_J": "bond_released",
    "bond_softening_total_J": "bond_softening",
    "bond_dashpot_total_J": "bond_dashpot",
    "bond_plastic_total_J": "bond_plastic",
    "softened_bonds_total": "bond_softened",
}


class EnergySampler:
    """Per-rank sampler; ``sample`` returns the global sums (identical on every rank). The bpm bonds
    come from ``BondStateRecorder.record``, which integrates the work done on each one; with
    ``engine_bonds`` (bond style cdem) the bond columns are the engine's own totals."""

    def __init__(
        self,
        contacts: list[dict],
        engine_bonds: bool = False,
        steel: SteelTable | None = None,
        reference: BondReference | None = None,
    ):
        self.contacts = ContactTable(contacts)
        self.engine_bonds = engine_bonds
        self.steel = steel
        if steel is not None and reference is None:
            raise ValueError("the steel bonds' energies need the specimen's bond reference")
        self.reference = reference
        self.vectors = _VECTORS + (_STEEL_VECTORS if self.steel is not None else [])
        self.columns = COLUMNS + (STEEL_COLUMNS if self.steel is not None else [])
        extra = [c for c in ENGINE_BOND_COLUMNS if c not in COLUMNS] if engine_bonds else []
        self.all_columns = self.columns + list(ENGINE_COLUMNS) + extra

    def commands(self) -> list[str]:
        names = " ".join("d_" + v for v in self.vectors)
        out = [
            "compute         cdem_pair all pair/local dist force p1 p2 p3",
            "compute         cdem_pair_atoms all property/local patom1 patom2 ptype1 ptype2",
            f"fix             cdem_energy_atoms all property/atom {names}",
            f"compute         cdem_energy_atoms all property/atom {names}",
            "compute         cdem_energy_sum all reduce sum "
            + " ".join(f"c_cdem_energy_atoms[{k}]" for k in range(1, len(self.vectors) + 1)),
        ]
        if self.steel is not None:
            out += [
                "compute         cdem_steel_force all bond/local dist force",
                "compute         cdem_steel_atoms all property/local batom1 batom2 btype",
            ]
        return out

    def sample(self, lmp, arrays: AtomArrays, bonds: dict | None) -> dict:
        nl = arrays.nlocal
        vec = {v: np.zeros(nl) for v in self.vectors}
        if bonds is not None and len(bonds["owner"]):
            o = bonds["owner"]
            np.add.at(vec["cdem_ebond"], o, bonds["work"])
            np.add.at(vec["cdem_pbdash"], o, bonds["power"])
        rows = lmp.local_array("cdem_pair")
        atoms = lmp.local_array("cdem_pair_atoms")
        if rows is not None and atoms is not None and len(rows):
            c = contact_sample(
                np.asarray(rows, dtype=float).reshape(-1, 5),
                np.asarray(atoms, dtype=float).reshape(-1, 4),
                arrays,
                self.contacts,
            )
            o = c["owner"]
            np.add.at(vec["cdem_ecn"], o, c["e_n"])
            np.add.at(vec["cdem_ect"], o, c["e_t"])
            np.add.at(vec["cdem_pdash"], o, c["p_dash"])
            np.add.at(vec["cdem_pfric"], o, c["p_fric"])
            np.add.at(vec["cdem_nslide"], o, c["sliding"].astype(float))
        if self.steel is not None:
            rows = lmp.local_array("cdem_steel_force")
            atoms = lmp.local_array("cdem_steel_atoms")
            if rows is not None and atoms is not None and len(rows):
                st = steel_sample(
                    np.asarray(rows, dtype=float).reshape(-1, 2),
                    np.asarray(atoms, dtype=float).reshape(-1, 3),
                    arrays,
                    self.steel,
                    self.reference,
                )
                o = st["owner"]
                np.add.at(vec["cdem_esteel"], o, st["elastic"])
                np.add.at(vec["cdem_psteel"], o, st["plastic"])
                np.add.at(vec["cdem_pdsteel"], o, st["power"])
        for v in self.vectors:
            if nl:
                lmp.set_atom_vector(f"d_{v}", vec[v])
        sums = lmp.global_vector("cdem_energy_sum")
        out = dict(zip(self.columns, (float(s) for s in sums)))
        out["sliding_contacts"] = int(round(out["sliding_contacts"]))
        if self.engine_bonds:
            out.update({col: lmp.scalar(var) for col, var in ENGINE_BOND_COLUMNS.items()})
        return out


def engine_powers(lmp) -> dict:
    """Powers (W) summed by the engine, averaged over the samples of the last chunk."""
    return {col: lmp.scalar(var) for col, var in ENGINE_COLUMNS.items()}
