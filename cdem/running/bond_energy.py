"""Elastic state, strain energy and dashpot power of bpm/rotational bonds, rebuilt from positions and
orientations (the engine tallies the energy of these bonds as zero).

The formulation is the engine's (Wang 2009; Mora and Wang 2009): the branch vector r = x_1 - x_2
(particle 1 the smaller id) is seen in particle 2's body frame, rb = conj(q_2) r q_2, and compared
with the reference vector r0 stored when the bond was made. Then

- normal force   F_r = K_r (|r| - |r0|)                      (K_r = kr / |r0| with ``normalize yes``)
- shear force    from the angle gamma between rb and r0, F_s = K_s |r| gamma, plus the shear that
                 the relative rotation of the two particles causes, 0.5 K_s |r| theta
- bending torque |T_b| = K_b theta and twisting torque T_t = K_t psi, theta and psi the bending
                 and twisting angles of the relative rotation q_21 (in the bond's frame)

The strain energy is that of PFC's parallel bond, E = F_r^2/(2 K_r) + |F_s|^2/(2 K_s) +
|T_b|^2/(2 K_b) + T_t^2/(2 K_t) (J), which is the work of each linear spring. With the engine's
smoothing (forces x (1 - B^4), B the breakage criterion), the work done on a bond loaded
proportionally to its present state is E (1 - B^4 / 3) (exact for one mode, and for any mix of modes
that grows in proportion); that is the stored energy reported. Everything is vectorised over bonds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

SQRT_HALF = np.sqrt(0.5)


def qconj(q: np.ndarray) -> np.ndarray:
    """Conjugate of quaternions (w, x, y, z), shape (n, 4)."""
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a b of quaternion arrays (n, 4)."""
    aw, ax, ay, az = a.T
    bw, bx, by, bz = b.T
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=1,
    )


def qrot(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """v rotated by the unit quaternions q: q (0, v) conj(q); shapes (n, 4), (n, 3)."""
    w = q[:, :1]
    u = q[:, 1:]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def quat_about(axis, angle: float) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation by ``angle`` (rad) about ``axis``."""
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    return np.concatenate([[np.cos(angle / 2.0)], np.sin(angle / 2.0) * a])


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=1, keepdims=True)
    return np.divide(v, n, out=np.zeros_like(v), where=n > 0)


@dataclass
class BondStiffness:
    """Per bond: K_r, K_s in N/m (already divided by |r0| where the engine normalises), K_t, K_b in
    N m/rad, and the criterion's limits F_cr, F_cs (N), T_ct, T_cb (N m)."""

    kr: np.ndarray
    ks: np.ndarray
    kt: np.ndarray
    kb: np.ndarray
    fcr: np.ndarray
    fcs: np.ndarray
    tct: np.ndarray
    tcb: np.ndarray


@dataclass
class BondState:
    """Elastic state of each bond: forces (N), torques (N m), criterion B and energies (J)."""

    normal: np.ndarray  # F_r, > 0 in tension
    shear: np.ndarray  # |F_s|
    bending: np.ndarray  # |T_b|
    twisting: np.ndarray  # |T_t|
    criterion: np.ndarray  # B = F_r/F_cr + |F_s|/F_cs + |T_b|/T_cb + |T_t|/T_ct, >= 0
    linear_energy: np.ndarray  # sum of F^2 / (2 K) over the four springs
    force_on_1: np.ndarray  # (n, 3): elastic force on particle 1, before smoothing
    term_energy: tuple  # (normal, shear, bending, twisting) parts of linear_energy
    limits: tuple  # (F_cr, F_cs, T_ct, T_cb)

    def stored_energy(self, smooth: bool) -> np.ndarray:
        """J: work done on each bond (proportional loading), the smoothing's share removed."""
        if not smooth:
            return self.linear_energy
        return self.linear_energy * (1.0 - self.criterion**4 / 3.0)

    def energy_at_break(self, smooth: bool) -> np.ndarray:
        """J: estimated energy when the bond reaches B = 1. The terms that push B up (tension, shear,
        bending, twisting) grow in proportion by the factor that brings B to 1; a compressive normal
        force, which holds B down, stays as it is. Energies grow as the square of the force, and
        with the smoothing the work done on the bond is 2/3 of the linear energy at B = 1."""
        tension = self.normal > 0
        neg = np.where(tension, 0.0, self.normal / self.limits[0])
        pos = (
            np.where(tension, self.normal / self.limits[0], 0.0)
            + self.shear / self.limits[1]
            + self.bending / self.limits[3]
            + self.twisting / self.limits[2]
        )
        grow = np.divide(1.0 - neg, pos, out=np.ones_like(pos), where=pos > 0)
        e_pos = (
            self.term_energy[1]
            + self.term_energy[2]
            + self.term_energy[3]
            + np.where(tension, self.term_energy[0], 0.0)
        )
        e_neg = np.where(tension, 0.0, self.term_energy[0])
        at_break = e_neg + grow**2 * e_pos
        return at_break * (2.0 / 3.0) if smooth else at_break


def elastic_state(r: np.ndarray, r0: np.ndarray, q1: np.ndarray, q2: np.ndarray, k: BondStiffness) -> BondState:
    """State of bonds with branch vectors r = x_1 - x_2 (m, (n, 3)), reference vectors r0 (m, in
    particle 2's body frame), and orientations q1, q2 ((n, 4), w first) of particles 1 and 2."""
    r_mag = np.linalg.norm(r, axis=1)
    r0_mag = np.linalg.norm(r0, axis=1)
    rb = qrot(qconj(q2), r)
    fr = k.kr * (r_mag - r0_mag)

    # shear from the tilt of the branch vector against its reference
    c = np.clip(np.sum(r0 * rb, axis=1) / (r_mag * r0_mag), -1.0, 1.0)
    gamma = np.arccos(c)
    s = _unit(np.cross(rb, np.cross(rb, r0)))
    fs = (k.ks * r_mag * gamma)[:, None] * s

    # the bond frame: mq turns the z axis onto rb
    mq = np.zeros((len(r), 4))
    mq[:, 0] = SQRT_HALF * np.sqrt(np.maximum(r_mag + rb[:, 2], 0.0) / r_mag)
    t = np.hypot(rb[:, 0], rb[:, 1])
    m1 = np.divide(
        -SQRT_HALF * np.sqrt(np.maximum(r_mag - rb[:, 2], 0.0) / r_mag), t, out=np.zeros_like(t), where=t > 0
    )
    mq[:, 1] = m1 * rb[:, 1]
    mq[:, 2] = -m1 * rb[:, 0]

    # relative rotation of particle 1 against particle 2, in the bond frame
    q21 = qmul(qmul(qconj(mq), qmul(qconj(q2), q1)), mq)
    w, x, y, z = q21.T
    out = w * w + z * z
    inn = x * x + y * y
    tw = np.sqrt(out)
    psi = np.where(tw > 0, 2.0 * np.arccos(np.clip(np.divide(w, tw, out=np.zeros_like(w), where=tw > 0), -1, 1)), 0.0)
    psi = np.where(z < 0, -psi, psi)
    psi = np.where(z == 0, 0.0, psi)
    theta = np.arccos(np.clip(w * w - x * x - y * y + z * z, -1.0, 1.0))
    both = (inn > 0) & (out > 0)
    norm = np.sqrt(np.where(both, out * inn, 1.0))
    cos_phi = np.where(both, (x * z + w * y) / norm, 0.0)
    sin_phi = np.where(both, (y * z - w * x) / norm, 0.0)
    only_in = (inn > 0) & (out == 0)
    if only_in.any():
        s_in = np.sqrt(inn[only_in])
        cos_phi[only_in] = y[only_in] / s_in
        sin_phi[only_in] = -x[only_in] / s_in
    tb = k.kb * theta * np.hypot(cos_phi, sin_phi)
    tt = np.abs(k.kt * psi)
    fsp = np.stack(
        [-0.5 * k.ks * r_mag * theta * cos_phi, -0.5 * k.ks * r_mag * theta * sin_phi, np.zeros(len(r))], axis=1
    )
    fs = fs + qrot(mq, fsp)
    fs_mag = np.linalg.norm(fs, axis=1)

    # force on particle 1 in the lab frame (the engine's -force1on2)
    f_rot = (fr / r_mag)[:, None] * rb + fs
    force_on_1 = -qrot(q2, f_rot)

    crit = np.maximum(fr / k.fcr + fs_mag / k.fcs + tb / k.tcb + tt / k.tct, 0.0)
    terms = (0.5 * fr**2 / k.kr, 0.5 * fs_mag**2 / k.ks, 0.5 * tb**2 / k.kb, 0.5 * tt**2 / k.kt)
    return BondState(
        fr,
        fs_mag,
        tb,
        tt,
        crit,
        terms[0] + terms[1] + terms[2] + terms[3],
        force_on_1,
        terms,
        (k.fcr, k.fcs, k.tct, k.tcb),
    )


def dashpot_power(
    r: np.ndarray, v1: np.ndarray, v2: np.ndarray, w1: np.ndarray, w2: np.ndarray, gn: np.ndarray, gs: np.ndarray
) -> np.ndarray:
    """W: power dissipated by the engine's bond dashpots (normal gn and sliding gs, N s/m) at
    velocities v (m/s) and angular velocities w (rad/s); r = x_1 - x_2. Before smoothing."""
    rhat = _unit(r)
    dv = v1 - v2
    dvn = np.sum(dv * rhat, axis=1)
    vt = dv - dvn[:, None] * rhat
    d = vt - 0.5 * np.cross(w1 + w2, r)  # objective sliding velocity of 1 against 2 (Wang et al. 2015)
    return gn * dvn**2 + gs * np.sum(d * d, axis=1)
