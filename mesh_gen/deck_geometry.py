"""Geometry of an imported deck: our frame, our set names, tets and surfaces.

The decks name their boundary sets in their own frame (``LeftNodes``...) or, for a
fragment, not at all; these functions infer from the coordinates the rotation to
our frame (a cylinder's axis to z), our set names (:data:`mesh_gen.deck_reader.PRISM_SETS`,
:data:`~mesh_gen.deck_reader.DISK_SETS`), a Delaunay tetrahedralization when the deck has
no tets, the surface triangles of a node set, and positively oriented tets. Pure
geometry on arrays: no file is read here.
"""

from __future__ import annotations

import numpy as np

#: boundary sets every deck of a kind must carry (our lowercase names)
PRISM_SETS = ("left", "right", "top", "bottom", "front", "back")
DISK_SETS = ("inner", "outer", "top", "bottom")

#: position names of the prism's faces by axis: (at the minimum, at the maximum)
_FACE_NAMES = (("left", "right"), ("front", "back"), ("bottom", "top"))


def _our_frame(coords: np.ndarray, sets: dict[str, np.ndarray]):
    """(axes, shift) taking the deck's frame to ours: a cylinder's axis to z
    through the origin with its base at z = 0; a box's corner to the origin."""
    axis, centre = None, None
    for ids_ in sets.values():
        cyl = _cylinder_fit(coords, ids_)
        if cyl is not None:
            axis, centre = cyl[0], cyl[1]
            break
    lo = coords.min(axis=0)
    if axis is None:
        return (0, 1, 2), np.where(np.abs(lo) <= 1e-12, 0.0, lo)
    axes = {0: (1, 2, 0), 1: (2, 0, 1), 2: (0, 1, 2)}[axis]
    b, e = axes[0], axes[1]
    shift = np.array([centre[b], centre[e], lo[axis]])
    return axes, np.where(np.abs(shift) <= 1e-12, 0.0, shift)


def _our_dofs(dofs, axes) -> list[int]:
    """Deck dofs (1-3 displacements, 4-6 rotations along the deck's axes) -> ours."""
    inv = {a: i for i, a in enumerate(axes)}
    return sorted((d - 1) // 3 * 3 + inv[(d - 1) % 3] + 1 for d in dofs)


def _our_names(coords: np.ndarray, sets: dict[str, np.ndarray]) -> dict[str, str]:
    """Deck set name (lowercased) -> ours, by where the set lies (see :class:`Deck`)."""
    lo, hi = coords.min(axis=0), coords.max(axis=0)
    tol = 1e-7 * float(np.max(hi - lo))
    cyl = {k: c for k, c in ((k, _cylinder_fit(coords, v)) for k, v in sets.items()) if c}
    out: dict[str, str] = {}
    for k, ids_ in sets.items():
        x = coords[ids_]
        name = None
        if k in cyl:
            a, c, R = cyl[k]
            b, e = [j for j in range(3) if j != a]
            r_all = np.hypot(coords[:, b] - c[b], coords[:, e] - c[e])
            if abs(R - r_all.min()) <= tol:
                name = "inner"
            elif abs(R - r_all.max()) <= tol:
                name = "outer"
        else:
            for a in range(3):
                if np.ptp(x[:, a]) <= tol and len(ids_) >= 3:
                    if abs(x[0, a] - lo[a]) <= tol:
                        name = _FACE_NAMES[a][0]
                    elif abs(x[0, a] - hi[a]) <= tol:
                        name = _FACE_NAMES[a][1]
                    break
        out[k] = name
    taken = [v for v in out.values() if v]
    for k, v in out.items():
        if v is None or taken.count(v) > 1:
            out[k] = k if k not in taken else f"deck_{k}"
    return out


def _cylinder_fit(coords: np.ndarray, ids: np.ndarray, rel_tol: float = 1e-7):
    """(axis, centre (3,), R) when the nodes ``ids`` lie on one cylinder
    ``r = R`` about a coordinate axis (and not on a plane), else None."""
    if len(ids) < 3:
        return None
    lo, hi = coords.min(axis=0), coords.max(axis=0)
    tol = rel_tol * float(np.max(hi - lo))
    x = coords[ids]
    if any(np.ptp(x[:, a]) <= tol for a in range(3)):
        return None
    for a in range(3):
        b, e = [k for k in range(3) if k != a]
        # algebraic (Kasa) circle fit in the plane orthogonal to axis a
        A = np.column_stack([2 * x[:, b], 2 * x[:, e], np.ones(len(x))])
        rhs = x[:, b] ** 2 + x[:, e] ** 2
        (cb, ce, k), *_ = np.linalg.lstsq(A, rhs, rcond=None)
        if k + cb * cb + ce * ce <= 0:
            continue
        R = float(np.sqrt(k + cb * cb + ce * ce))
        r = np.hypot(x[:, b] - cb, x[:, e] - ce)
        if R > tol and np.all(np.abs(r - R) <= tol):
            centre = np.zeros(3)
            centre[b], centre[e] = cb, ce
            return a, centre, R
    return None


def infer_sets(coords: np.ndarray, diameter: np.ndarray, rel_tol: float = 1e-7) -> dict:
    """Boundary-node sets of a deck without ``*NSET`` (a fragment), from the geometry.

    A cylinder about axis ``a`` when the bounding box is square across ``a``
    and the farthest node from its centre line lies at half its width: sets
    ``outer`` (r = r_max), ``inner`` (r = r_min > 0, if any) and the two end
    planes; otherwise a box, one set per face. Only zero-diameter (boundary)
    nodes go in the sets; names are then given by :func:`_our_names`.
    """
    b = np.flatnonzero(diameter == 0.0)
    lo, hi = coords.min(axis=0), coords.max(axis=0)
    ext = float(np.max(hi - lo))
    tol = rel_tol * ext
    half, mid = 0.5 * (hi - lo), 0.5 * (hi + lo)
    for a in range(3):
        j, k = [i for i in range(3) if i != a]
        if abs(half[j] - half[k]) > 1e-3 * ext:
            continue
        r0 = np.hypot(coords[b, j] - mid[j], coords[b, k] - mid[k])
        if abs(r0.max() - half[j]) > 1e-3 * ext:
            continue  # a box: its corners lie farther out than half its width
        # the outer circle through the outermost boundary nodes (algebraic fit)
        x = coords[b[r0 >= 0.99 * r0.max()]]
        A = np.column_stack([2 * x[:, j], 2 * x[:, k], np.ones(len(x))])
        (cj, ck, q), *_ = np.linalg.lstsq(A, x[:, j] ** 2 + x[:, k] ** 2, rcond=None)
        R = float(np.sqrt(q + cj * cj + ck * ck))
        r = np.hypot(coords[:, j] - cj, coords[:, k] - ck)
        if np.abs(r[b[r0 >= 0.99 * r0.max()]] - R).max() > tol:
            continue
        sets = {"outer": b[np.abs(r[b] - R) <= tol]}
        if r.min() > 1e-3 * ext:
            inner = b[np.abs(r[b] - r.min()) <= tol]
            if inner.size >= 3:
                sets["inner"] = inner
        sets["end_min"] = b[np.abs(coords[b, a] - lo[a]) <= tol]
        sets["end_max"] = b[np.abs(coords[b, a] - hi[a]) <= tol]
        return sets
    sets = {
        f"{'xyz'[a]}_{m}": b[np.abs(coords[b, a] - v[a]) <= tol]
        for a in range(3)
        for m, v in (("min", lo), ("max", hi))
    }
    return {k: v for k, v in sets.items() if v.size >= 3}


def delaunay_tets(coords: np.ndarray, node_sets: dict) -> np.ndarray:
    """Delaunay tets of ``coords`` [m, our frame] as for a generated mesh: for a
    hollow cylinder (an ``inner`` set about z) the tets with their centroid in
    the hole are removed, then surface slivers are peeled
    (:func:`mesh_gen.tessellation.peel_surface_slivers`)."""
    from scipy.spatial import Delaunay

    from mesh_gen.tessellation import peel_surface_slivers

    t = Delaunay(coords).simplices.astype(np.int64)
    if "inner" in node_sets:
        r_i = float(np.hypot(*coords[node_sets["inner"], :2].T).mean())
        c = coords[t].mean(axis=1)
        t = t[np.hypot(c[:, 0], c[:, 1]) >= r_i]
    faces = {k: v for k, v in node_sets.items() if k in PRISM_SETS + DISK_SETS}
    return peel_surface_slivers(coords, t, faces)


def surface_of(coords: np.ndarray, ids: np.ndarray, rel_tol: float = 1e-7):
    """The plane or cylinder a node set lies on, and every node on it.

    A set lies on the plane ``x_a = c`` when its nodes share coordinate ``a``;
    on the cylinder ``r = R`` about the axis ``a`` through the centre of the
    bounding box when they share that radius (Grassl's disk: axis y in the
    deck, z in our frame). Both within ``rel_tol`` times the domain size.

    Returns
    -------
    (description, ids on that surface) or None when the set is not on one
    (e.g. the disk's interior monitoring sets).
    """
    if len(ids) < 3:
        return None
    lo, hi = coords.min(axis=0), coords.max(axis=0)
    tol = rel_tol * float(np.max(hi - lo))
    x = coords[ids]
    for a in range(3):
        c = float(np.median(x[:, a]))
        if np.all(np.abs(x[:, a] - c) <= tol):
            on = np.flatnonzero(np.abs(coords[:, a] - c) <= tol)
            return f"plane {'xyz'[a]} = {c:.9g} m", on
    cyl = _cylinder_fit(coords, ids, rel_tol)
    if cyl is not None:
        a, c, R = cyl
        b, e = [k for k in range(3) if k != a]
        r_all = np.hypot(coords[:, b] - c[b], coords[:, e] - c[e])
        on = np.flatnonzero(np.abs(r_all - R) <= tol)
        cb, ce = (0.0 if abs(v) <= tol else float(v) for v in (c[b], c[e]))
        return (
            f"cylinder r = {R:.9g} m about the {'xyz'[a]} axis through "
            f"({'xyz'[b]}, {'xyz'[e]}) = ({cb:.6g}, {ce:.6g}) m"
        ), on
    return None


def oriented_tets(coords: np.ndarray, tets: np.ndarray) -> np.ndarray:
    """Tets with two nodes swapped where needed so that every volume is positive."""
    t = np.array(tets, dtype=np.int64, copy=True)
    x = coords[t]
    vol = np.einsum("ij,ij->i", np.cross(x[:, 1] - x[:, 0], x[:, 2] - x[:, 0]), x[:, 3] - x[:, 0])
    neg = vol < 0
    t[neg, 2], t[neg, 3] = tets[neg, 3], tets[neg, 2]
    return t
