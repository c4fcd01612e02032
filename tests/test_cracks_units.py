"""Crack geometry with known answers: dip / dip direction, trace angles, rosettes."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from cdem.postproc.cracks import (
    crack_catalogue,
    dip_and_direction,
    microcrack_catalogue,
    rosette,
    rosette_peaks,
    trace_angle,
)

S45 = np.sqrt(0.5)


@pytest.mark.parametrize(
    "normal, dip, direction",
    [
        ((0.0, 0.0, 1.0), 0.0, 0.0),  # horizontal plane
        ((1.0, 0.0, 0.0), 90.0, 90.0),  # vertical plane facing +x (dip direction east = +x)
        ((0.0, 1.0, 0.0), 90.0, 0.0),  # vertical plane facing +y (north)
        ((S45, 0.0, S45), 45.0, 90.0),
        ((-0.5, 0.0, np.sqrt(0.75)), 30.0, 270.0),
        ((0.0, -S45, -S45), 45.0, 0.0),  # a downward normal describes the same plane as its opposite
    ],
)
def test_dip_and_dip_direction_of_hand_made_normals(normal, dip, direction):
    d, a = dip_and_direction(np.array([normal]))
    assert d[0] == pytest.approx(dip, abs=1e-9)
    assert a[0] % 360.0 == pytest.approx(direction, abs=1e-9)


def test_trace_angles_in_the_xz_plane():
    normals = np.array([[0, 0, 1], [1, 0, 0], [S45, 0, S45], [-S45, 0, S45], [0, 1, 0.0]])
    # horizontal crack -> 0, vertical -> 90, normal tilted to +x -> trace at 135, to -x -> 45
    assert trace_angle(normals[:4], "xz") == pytest.approx([0.0, 90.0, 135.0, 45.0])
    with pytest.raises(ValueError, match="plane"):
        trace_angle(normals, "xq")


def test_rosette_puts_cracks_of_known_orientation_in_their_bins():
    rng = np.random.default_rng(1)
    # 300 vertical cracks (+-3 deg) and 100 at 20 deg
    angles = np.concatenate([90.0 + rng.uniform(-3, 3, 300), 20.0 + rng.uniform(-3, 3, 100)])
    centres, counts = rosette(angles, 10.0)
    assert len(centres) == 36 and counts.sum() == 2 * len(angles)  # axial: each trace twice
    assert counts[list(centres).index(90.0)] == counts[list(centres).index(270.0)] == 300
    assert counts[list(centres).index(20.0)] == counts[list(centres).index(200.0)] == 100
    assert rosette_peaks(centres, counts, 4) == [90.0, 270.0, 20.0, 200.0]
    # weights: area-weighted histogram
    _, w = rosette(np.array([0.0, 90.0]), 10.0, weights=np.array([2.0, 5.0]))
    assert w[0] == 2.0 and w[9] == 5.0 and w[18] == 2.0 and w[27] == 5.0
    with pytest.raises(ValueError, match="divide 180"):
        rosette(angles, 7.0)


def test_catalogue_geometry_and_load_state():
    initial = pd.DataFrame(
        {
            "id": [1, 2, 3],
            "type": [1, 1, 4],
            "radius": [0.002, 0.003, 0.004],
            "x": [0.0, 0.0, 0.005],
            "y": [0.0, 0.0, 0.0],
            "z": [0.0, 0.005, 0.0],
        }
    )
    broken = pd.DataFrame(
        {"id1": [1, 1], "id2": [2, 3], "step": [150, 300], "x": [0.0, 0.0025], "y": [0.0, 0.0], "z": [0.0025, 0.0]}
    )
    history = pd.DataFrame(
        {"step": [0, 200, 400], "load_force_N": [0.0, 100.0, 50.0], "jack_disp_m": [0.0, 1e-4, 2e-4]}
    )
    cat = crack_catalogue(broken, initial, history, radius_multiplier=1.0, n_concrete_types=3)
    assert cat[["nx", "ny", "nz"]].to_numpy() == pytest.approx(np.array([[0, 0, 1.0], [-1.0, 0, 0]]))
    assert list(cat["dip_deg"]) == pytest.approx([0.0, 90.0])
    assert list(cat["radius_m"]) == [0.002, 0.002] and list(cat["diameter_m"]) == [0.004, 0.004]
    assert list(cat["kind"]) == ["concrete", "interface"]
    assert list(cat["load_force_N"]) == pytest.approx([75.0, 75.0])
    assert list(cat["jack_disp_m"]) == pytest.approx([7.5e-5, 1.5e-4])


def test_a_run_without_breaks_has_an_empty_catalogue_with_each_column_once():
    initial = pd.DataFrame(
        {"id": [1, 2], "type": [1, 1], "radius": [0.002, 0.002], "x": [0.0, 0.004], "y": [0.0, 0.0], "z": [0.0, 0.0]}
    )
    history = pd.DataFrame({"step": [0, 100], "stress_Pa": [0.0, 1e6], "gauge_strain": [0.0, 1e-4]})
    cat = crack_catalogue(pd.DataFrame(), initial, history)
    assert len(cat) == 0 and len(set(cat.columns)) == len(cat.columns) and "stress_Pa" in cat


def test_micro_cracks_are_the_softening_bonds_at_their_point_with_their_damage():
    """Of three bonds, the intact one (D 0) and the separated one (D 1) are no micro-cracks; the softening one
    sits between the two surfaces (radii 2 and 3 mm, 1 mm gap: 2.5 mm from the first centre)."""
    initial = pd.DataFrame(
        {
            "id": [1, 2, 3],
            "type": [1, 1, 1],
            "radius": [0.002, 0.003, 0.002],
            "x": [0.0, 0.006, 0.0],
            "y": [0.0, 0.0, 0.0],
            "z": [0.0, 0.0, 0.004],
        }
    )
    damage = pd.DataFrame({"id1": [1, 1, 2], "id2": [2, 3, 3], "damage": [0.4, 0.0, 1.0]})
    micro = microcrack_catalogue(damage, initial, 5000)
    assert len(micro) == 1 and micro["damage"].iloc[0] == 0.4 and micro["step"].iloc[0] == 5000
    assert micro[["x", "y", "z"]].to_numpy()[0] == pytest.approx([0.0025, 0.0, 0.0])
    assert list(micro["state"]) == ["damaged"] and micro["radius_m"].iloc[0] == 0.002


def test_failure_mode_from_the_last_state_before_the_break(tmp_path):
    """Two ranks' tables merge (latest step wins) and a crack takes the larger force ratio of its last
    state at or before its break; a bond never recorded is 'unknown'."""
    from cdem.bond_states import failure_modes, merge_states, pair_keys

    k = pair_keys(np.array([1, 3, 5]), np.array([2, 4, 6]))
    np.savez(
        tmp_path / "rank0.npz",
        keys=k,
        step=np.array([100, 100, 100]),
        tension=np.array([0.1, 0.0, 0.2]),
        shear=np.array([0.05, 0.3, 0.1]),
    )
    # rank 1 saw bond 1-2 later (it migrated), now shear-dominated
    np.savez(tmp_path / "rank1.npz", keys=k[:1], step=np.array([200]), tension=np.array([0.02]), shear=np.array([0.4]))
    states = merge_states(tmp_path)
    assert states["step"].tolist() == [200, 100, 100]
    m = failure_modes(np.array([2, 3, 5, 7]), np.array([1, 4, 6, 8]), np.array([250, 150, 150, 150]), states)
    assert m["mode"].tolist() == ["shear", "shear", "tension", "unknown"]
    assert m["state_step"].tolist() == [200, 100, 100, -1]
    # a state recorded after the break does not count
    late = failure_modes(np.array([1]), np.array([2]), np.array([150]), states)
    assert late["mode"].tolist() == ["unknown"]


def _cube_of_particles(n: int = 8):
    """n^3 equal particles on a grid filling the unit cube (centres at cell centres of side 1/n)."""
    g = (np.arange(n) + 0.5) / n
    centres = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    return centres, np.ones(len(centres))


def test_half_breaks_volume_share_of_a_single_cell_and_of_even_damage():
    from cdem.postproc.crack_plots import half_breaks_volume_share

    centres, volumes = _cube_of_particles()
    lo, hi = np.zeros(3), np.ones(3)
    cell = 0.25  # 64 cells of 8 particles each
    # every break in one cell: half of them lie in 1/64 of the volume
    one_cell = np.full((100, 3), 0.1)
    assert half_breaks_volume_share(one_cell, centres, volumes, lo, hi, cell) == pytest.approx(1 / 64)
    # one break in every cell: half of them need half of the volume
    even = (np.stack(np.meshgrid(*[np.arange(4) * 0.25 + 0.125] * 3, indexing="ij"), axis=-1)).reshape(-1, 3)
    assert half_breaks_volume_share(even, centres, volumes, lo, hi, cell) == pytest.approx(0.5)
    # a band of two cell layers holding all breaks: half of them in a quarter of the band (2/64 of 32/64)
    band = even[even[:, 2] < 0.5]
    assert half_breaks_volume_share(np.repeat(band, 3, axis=0), centres, volumes, lo, hi, cell) == pytest.approx(
        16 / 64
    )
    assert np.isnan(half_breaks_volume_share(np.empty((0, 3)), centres, volumes, lo, hi, cell))


@pytest.mark.parametrize("bin_deg", [1e-9, 0.25, 0.0, -10.0, 7.0, 120.0])
def test_a_rosette_bin_too_fine_or_not_dividing_180_is_refused(bin_deg):
    """A bin of 1e-9 deg divides 180 but would ask for 3.6e11 bins: refused like one that does not divide 180."""
    with pytest.raises(ValueError, match="divide 180"):
        rosette(np.array([10.0, 20.0]), bin_deg)


def test_the_finest_allowed_bin_still_counts_every_trace_twice():
    _, counts = rosette(np.array([10.0, 20.0, 95.0]), 0.5)
    assert len(counts) == 720 and counts.sum() == 6


def test_cdem_cracks_refuses_a_bin_of_1e_9_degrees_in_one_line(tmp_path):
    """Before any run folder is read: exit 1 and one line naming --bin and the allowed range."""
    import subprocess
    import sys

    res = subprocess.run(
        [sys.executable, "-m", "cdem.cli", "cracks", str(tmp_path), "--bin", "1e-9"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert res.returncode == 1
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "--bin" in lines[0] and "[0.5, 90]" in lines[0]
