"""Particle partitions for the distributed explicit LDPM, and their quality.

The graph: one vertex per particle, one edge per lattice edge (a pair of
particles joined by facets), weighted by the number of facets on it (2 per
tet that holds the edge); the vertex weight is the number of tets the
particle belongs to (its share of the facet work, 12 facets per tet / 4
nodes). METIS (``pymetis.part_graph``) minimises the weighted cut, i.e. the
facets whose two particles live on different ranks. ``rcb`` is recursive
coordinate bisection along the longest extent, weighted the same way (kept
for comparison: measure both with :func:`partition_quality`).

Quality, as reported by :func:`partition_quality`:

* ``edge_cut_facets``: facets whose particles lie on two ranks;
* ``owned_imbalance``: max / mean of the owned vertex weight;
* ``work_imbalance``: max / mean of the tets a rank computes (its own and the
  halo tets it recomputes, see :mod:`mech_solver.parallel.halo`): this is
  what the step time follows;
* ``redundant_tets``: tets computed by more than one rank, as a fraction of
  all tets (the price of one halo exchange per step);
* ``ghosts``: ghost particles per rank (48 bytes each per step);
* ``neighbours``: ranks each rank receives ghosts from (messages per step).
"""

from __future__ import annotations

import numpy as np

METHODS = ("metis", "rcb")

_TET_EDGES = ((0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3))


def particle_graph(tet_nodes: np.ndarray, n_particles: int):
    """CSR adjacency of the particle graph with facet-count edge weights.

    Returns
    -------
    xadj : (n_particles + 1,) int64
    adjncy : (2 n_edges,) int64
    eweights : (2 n_edges,) int64, facets on each edge
    vweights : (n_particles,) int64, tets per particle
    """
    t = np.asarray(tet_nodes, dtype=np.int64)
    a = np.concatenate([t[:, i] for i, _ in _TET_EDGES])
    b = np.concatenate([t[:, j] for _, j in _TET_EDGES])
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    key = lo * n_particles + hi
    uniq, count = np.unique(key, return_counts=True)
    lo, hi = uniq // n_particles, uniq % n_particles
    src = np.concatenate([lo, hi])
    dst = np.concatenate([hi, lo])
    w = np.concatenate([count, count]) * 2  # 2 facets per tet on each of its edges
    order = np.lexsort((dst, src))
    src, dst, w = src[order], dst[order], w[order]
    xadj = np.zeros(n_particles + 1, dtype=np.int64)
    np.cumsum(np.bincount(src, minlength=n_particles), out=xadj[1:])
    vweights = np.bincount(t.reshape(-1), minlength=n_particles).astype(np.int64)
    return xadj, dst.astype(np.int64), w.astype(np.int64), vweights


def partition_particles(
    coords: np.ndarray, tet_nodes: np.ndarray, n_parts: int, method: str = "metis", seed: int = 0
) -> np.ndarray:
    """The rank owning each particle, (n_particles,) int32 in 0..n_parts-1.

    ``method`` "metis" (pymetis, the particle graph above) or "rcb"
    (recursive coordinate bisection). Deterministic for a given mesh, method,
    n_parts and seed, so every rank computes the same partition without
    communicating.
    """
    n = coords.shape[0]
    if n_parts < 1:
        raise ValueError(f"n_parts must be >= 1, got {n_parts}")
    if method not in METHODS:
        raise ValueError(f"partition method must be one of {METHODS}, got {method!r}")
    if n_parts > n:
        raise ValueError(f"{n_parts} ranks for {n} particles: use at most {n} ranks")
    if n_parts == 1:
        return np.zeros(n, dtype=np.int32)
    xadj, adjncy, ew, vw = particle_graph(tet_nodes, n)
    if method == "rcb":
        return _rcb(coords, vw, n_parts)
    try:
        import pymetis
    except ImportError as exc:  # pragma: no cover - the mpi extra installs it
        raise ImportError(
            "partition method 'metis' needs pymetis: pip install 'mldpm[mpi]' or use method='rcb'"
        ) from exc
    opts = pymetis.Options(seed=seed)
    if hasattr(pymetis, "CSRAdjacency"):  # pymetis >= 2025.2
        graph = {"adjacency": pymetis.CSRAdjacency(xadj, adjncy)}
    else:
        graph = {"xadj": xadj, "adjncy": adjncy}
    _, parts = pymetis.part_graph(n_parts, **graph, vweights=vw, eweights=ew, options=opts)
    parts = np.asarray(parts, dtype=np.int32)
    if np.unique(parts).size != n_parts:
        raise RuntimeError(
            f"METIS left a rank empty ({np.unique(parts).size} of {n_parts} "
            f"parts used): use fewer ranks for this mesh"
        )
    return parts


def _rcb(coords: np.ndarray, weights: np.ndarray, n_parts: int) -> np.ndarray:
    """Recursive coordinate bisection: split the longest extent at the weighted quantile."""
    parts = np.zeros(coords.shape[0], dtype=np.int32)

    def split(ids, first, k):
        if k == 1:
            parts[ids] = first
            return
        x = coords[ids]
        ax = int(np.argmax(x.max(axis=0) - x.min(axis=0)))
        order = ids[np.argsort(x[:, ax], kind="stable")]
        k_lo = k // 2
        cw = np.cumsum(weights[order])
        cut = int(np.searchsorted(cw, cw[-1] * k_lo / k)) + 1
        cut = min(max(cut, 1), len(order) - 1)
        split(order[:cut], first, k_lo)
        split(order[cut:], first + k_lo, k - k_lo)

    split(np.arange(coords.shape[0]), 0, n_parts)
    return parts


def partition_quality(
    parts: np.ndarray, tet_nodes: np.ndarray, facet_particles: np.ndarray
) -> dict:
    """Edge cut, imbalance, redundant tets and ghosts of a partition (see the module doc)."""
    n_parts = int(parts.max()) + 1
    tp = parts[np.asarray(tet_nodes)]  # (n_tets, 4) owner of each node
    cut = int(np.count_nonzero(parts[facet_particles[:, 0]] != parts[facet_particles[:, 1]]))
    computes = np.zeros((tp.shape[0], n_parts), dtype=bool)
    for r in range(n_parts):
        computes[:, r] = (tp == r).any(axis=1)
    work = computes.sum(axis=0)
    owned_w = np.bincount(
        parts,
        weights=np.bincount(np.asarray(tet_nodes).reshape(-1), minlength=parts.size),
        minlength=n_parts,
    )
    ghosts, neighbours = [], []
    for r in range(n_parts):
        nodes = np.unique(np.asarray(tet_nodes)[computes[:, r]])
        owners = parts[nodes]
        ghosts.append(int(np.count_nonzero(owners != r)))
        neighbours.append(int(np.unique(owners[owners != r]).size))
    return {
        "n_parts": n_parts,
        "n_facets": int(facet_particles.shape[0]),
        "edge_cut_facets": cut,
        "edge_cut_fraction": cut / max(facet_particles.shape[0], 1),
        "owned_particles": np.bincount(parts, minlength=n_parts).tolist(),
        "owned_imbalance": float(owned_w.max() / owned_w.mean()),
        "computed_tets": work.tolist(),
        "work_imbalance": float(work.max() / work.mean()),
        "redundant_tets": float(np.count_nonzero(computes.sum(axis=1) > 1) / tp.shape[0]),
        "ghosts": ghosts,
        "neighbours": neighbours,
    }
