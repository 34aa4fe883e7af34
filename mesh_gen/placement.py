"""Random sequential addition of aggregates, largest first (Cusatis 2011, Sec. 2.1).

A candidate centre for a particle of diameter ``d_i`` is drawn uniformly in the
domain's bounding box and accepted when

* its distance to the domain surface is at least ``d_i/2 + h`` (surface offset ``h``),
* its distance to every placed particle ``j`` is at least ``delta (d_i + d_j)/2``
  (minimum-distance factor ``delta >= 1``: no overlap, a mortar gap).

Neighbours are found through a uniform grid whose cell is the largest possible
interaction distance ``delta d_max``, so each check visits 27 cells. The whole
loop runs in one numba kernel seeded from the case seed, so a seed reproduces the
placement exactly.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from mesh_gen.geometry import surface_distance


@njit(cache=True)
def _place(diameter, kind, params, lo, hi, offset, delta, seed, max_tries, out):
    """Place particles in order; return how many were placed (stops at the first failure).

    ``out`` (n, 3) receives the centres. Candidates that fail are redrawn, up to
    ``max_tries`` per particle.
    """
    np.random.seed(seed)
    n = diameter.shape[0]
    if n == 0:
        return 0
    cell = delta * diameter[0]
    if cell <= 0.0:
        cell = 1.0
    nc0 = max(1, int((hi[0] - lo[0]) / cell) + 1)
    nc1 = max(1, int((hi[1] - lo[1]) / cell) + 1)
    nc2 = max(1, int((hi[2] - lo[2]) / cell) + 1)
    head = np.full(nc0 * nc1 * nc2, -1, dtype=np.int64)
    nxt = np.full(n, -1, dtype=np.int64)
    for i in range(n):
        ri = 0.5 * diameter[i]
        clearance = ri + offset
        ok = False
        for _ in range(max_tries):
            x = lo[0] + clearance + np.random.random() * (hi[0] - lo[0] - 2.0 * clearance)
            y = lo[1] + clearance + np.random.random() * (hi[1] - lo[1] - 2.0 * clearance)
            z = lo[2] + clearance + np.random.random() * (hi[2] - lo[2] - 2.0 * clearance)
            if surface_distance(kind, params, x, y, z) < clearance:
                continue
            c0 = min(nc0 - 1, int((x - lo[0]) / cell))
            c1 = min(nc1 - 1, int((y - lo[1]) / cell))
            c2 = min(nc2 - 1, int((z - lo[2]) / cell))
            clash = False
            for a in range(max(0, c0 - 1), min(nc0, c0 + 2)):
                for b in range(max(0, c1 - 1), min(nc1, c1 + 2)):
                    for c in range(max(0, c2 - 1), min(nc2, c2 + 2)):
                        j = head[(a * nc1 + b) * nc2 + c]
                        while j >= 0:
                            dmin = delta * (ri + 0.5 * diameter[j])
                            dx = x - out[j, 0]
                            dy = y - out[j, 1]
                            dz = z - out[j, 2]
                            if dx * dx + dy * dy + dz * dz < dmin * dmin:
                                clash = True
                                break
                            j = nxt[j]
                        if clash:
                            break
                    if clash:
                        break
                if clash:
                    break
            if not clash:
                out[i, 0], out[i, 1], out[i, 2] = x, y, z
                k = (c0 * nc1 + c1) * nc2 + c2
                nxt[i] = head[k]
                head[k] = i
                ok = True
                break
        if not ok:
            return i
    return n


def place_particles(
    diameter: np.ndarray, domain, offset: float, delta: float, seed: int, max_tries: int = 200_000
) -> tuple[np.ndarray, int]:
    """Centres [m] for ``diameter`` (sorted largest first) inside ``domain``.

    Returns ``(coords, n_placed)``; ``n_placed < len(diameter)`` means particle
    ``n_placed`` found no room in ``max_tries`` draws (the volume fraction is more
    than random sequential addition can pack) and ``coords[n_placed:]`` is garbage.
    """
    diameter = np.ascontiguousarray(diameter, dtype=np.float64)
    if diameter.size > 1 and np.any(np.diff(diameter) > 0.0):
        raise ValueError("diameters must be sorted largest first")
    if delta < 1.0:
        raise ValueError(f"minimum-distance factor must be >= 1, got {delta}")
    lo, hi = domain.bbox
    out = np.zeros((diameter.size, 3))
    n = _place(
        diameter,
        int(domain.kind),
        domain.params,
        np.asarray(lo, float),
        np.asarray(hi, float),
        float(offset),
        float(delta),
        int(seed) % (2**32),
        int(max_tries),
        out,
    )
    return out, int(n)
