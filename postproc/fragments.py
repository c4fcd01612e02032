"""Fragments: connected components of the graph of intact bonds (docs/method/cracks.md).

The bonds of the specimen at the start of loading, less those broken up to a step, form the intact
graph; every particle belongs to one component (a particle that lost all its bonds is a fragment of its own).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from cdem.bond_states import pair_keys


def id_lookup(ids: np.ndarray) -> np.ndarray:
    """Array mapping atom id -> row (-1 where absent): O(n) lookups instead of searches."""
    ids = np.asarray(ids, dtype=np.int64)
    out = np.full(int(ids.max()) + 1 if len(ids) else 1, -1, dtype=np.int64)
    out[ids] = np.arange(len(ids))
    return out


def pair_rows(lookup: np.ndarray, pairs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(m, 2) rows of id pairs through ``lookup`` (-1 where unknown) and the mask of pairs with both known."""
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    inside = (pairs >= 0) & (pairs < len(lookup))
    rows = np.where(inside, lookup[np.clip(pairs, 0, len(lookup) - 1)], -1)
    return rows, (rows >= 0).all(axis=1)


def rows_of_pairs(lookup: np.ndarray, pairs: np.ndarray) -> np.ndarray:
    """(m, 2) rows of the id pairs whose two atoms are both known to ``lookup`` (others dropped)."""
    rows, ok = pair_rows(lookup, pairs)
    return rows[ok]


def fragment_labels(n_particles: int, bonds: np.ndarray) -> np.ndarray:
    """Component label (0-based) of each particle; ``bonds`` (m, 2) 0-based particle indices."""
    bonds = np.asarray(bonds, dtype=np.int64).reshape(-1, 2)
    graph = coo_matrix((np.ones(len(bonds)), (bonds[:, 0], bonds[:, 1])), shape=(n_particles, n_particles))
    _, labels = connected_components(graph, directed=False)
    return labels


def intact_bonds(bonds_ids: np.ndarray, broken: pd.DataFrame, step: int) -> np.ndarray:
    """Bonds (pairs of atom ids) still intact at ``step``: all initial bonds less those broken by then."""
    bonds, broke_at = bond_break_steps(bonds_ids, broken)
    return bonds[broke_at > step]


def bond_break_steps(bonds_ids: np.ndarray, broken: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    """The bonds (pairs of atom ids) and the step each broke at (max int64 for the intact ones), so that
    the intact bonds at any step are ``bonds[break_step > step]``."""
    bonds_ids = np.asarray(bonds_ids, dtype=np.int64).reshape(-1, 2)
    at = np.full(len(bonds_ids), np.iinfo(np.int64).max, dtype=np.int64)
    if broken is None or len(broken) == 0 or len(bonds_ids) == 0:
        return bonds_ids, at
    keys = pair_keys(bonds_ids[:, 0], bonds_ids[:, 1])
    gone = pair_keys(broken["id1"].to_numpy(), broken["id2"].to_numpy())
    order = np.argsort(keys)  # one sort for all broken bonds
    pos = np.clip(np.searchsorted(keys, gone, sorter=order), 0, len(keys) - 1)
    hit = keys[order][pos] == gone
    at[order[pos[hit]]] = broken["step"].to_numpy()[hit]
    return bonds_ids, at


def fragment_stats(
    ids: np.ndarray, volumes: np.ndarray, bonds_ids: np.ndarray, lookup: np.ndarray | None = None
) -> dict[str, float]:
    """Number of fragments and the volume fraction of the largest (particles given by id, with volumes m^3)."""
    ids = np.asarray(ids, dtype=np.int64)
    pairs = rows_of_pairs(id_lookup(ids) if lookup is None else lookup, bonds_ids)
    labels = fragment_labels(len(ids), pairs)
    vol = np.bincount(labels, weights=np.asarray(volumes, dtype=float))
    return {
        "n_fragments": int(labels.max() + 1) if len(labels) else 0,
        "largest_fragment_volume_fraction": float(vol.max() / vol.sum()) if vol.sum() > 0 else float("nan"),
        "n_fragments_multi_particle": int(np.sum(np.bincount(labels) > 1)),
    }
