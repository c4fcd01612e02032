"""Deck of two bonded spheres of radius R (m) for the bond plugin's tests: the shared set-up."""

from __future__ import annotations

R = 1e-3  # m


def two_sphere_deck(x1: float, x2: float, coeffs: str, publish_every: int, extra_setup: str = "") -> str:
    """Two spheres at (x1, 0, 0) and (x2, 0, 0), bond style cdem with ``coeffs`` (bond_coeff values
    after the type), break records published every ``publish_every`` steps, no pair forces."""
    from cdem.running.plugin_build import plugin_path

    return f"""
units si
atom_style bpm/sphere
atom_modify map array
boundary m m m
newton on off
special_bonds lj 1 1 1 coul 1 1 1
comm_modify vel yes
{extra_setup}
region box block -0.01 0.01 -0.01 0.01 -0.01 0.01
create_box 1 box bond/types 1 extra/bond/per/atom 2 extra/special/per/atom 2
create_atoms 1 single {x1} 0.0 0.0
create_atoms 1 single {x2} 0.0 0.0
set type 1 diameter {2 * R}
set type 1 density 2500
pair_style zero {4 * R}
pair_coeff * *
plugin load {plugin_path()}
fix hist all property/atom d2_cdem_hist 30
fix breaks all cdem/bond/breaks {publish_every}
bond_style cdem cdem_hist
bond_coeff 1 {coeffs}
create_bonds single/bond 1 1 2
"""
