"""From nodes to the full LDPM geometry: tets, the 12-facet system, cells, flow lattice.

:func:`mesh_from_nodes` is the one place where geometry is derived. It takes node
positions and diameters (and optionally a tetrahedralization, e.g. from an
imported deck) and returns a :class:`mesh_gen.mesh.Mesh` with every array the
solvers need. Construction follows Cusatis et al. 2011 (LDPM Part I, Sec. 2)
and the paper (Yin et al. 2024, Sec. 2.2.2, Fig. 1b-c; Sec. 3.1, Fig. 2).

Local numbering inside a tet with nodes ``0..3`` (positively oriented):

* edges ``EDGES = (0,1), (0,2), (0,3), (1,2), (1,3), (2,3)``;
* face ``k`` is the face opposite node ``k``;
* facet ``12 t + 2 e + s`` lies on edge ``e = (a, b)`` of tet ``t``; with ``c < d``
  the two other local nodes, ``s = 0`` is the facet on the face containing
  ``a, b, c`` (face ``d``), ``s = 1`` the one on the face containing ``a, b, d``
  (face ``c``). Its vertices are (tet point, edge point of ``e``, face point).

Points:

* edge point of ``I-J``: the middle of the gap between the two particle surfaces,
  ``x_I + (r_I + (l - r_I - r_J)/2) e_IJ`` (the midpoint for zero-size nodes);
* face point: least-squares intersection of the three lines joining each vertex
  of the face to the edge point of the opposite edge (exact for three concurrent
  lines, which holds for equal radii);
* tet point: least-squares intersection of the four lines joining each face point
  to the opposite node.

If a point would fall outside its triangle or tet (possible with very unequal
radii), it is blended toward the centroid until all barycentric coordinates are at
least ``CLAMP_MARGIN``; then no facet is inverted and every sub-volume is positive.
The number of clamped points is recorded in ``metadata["clamped"]``.

Slivers: tets whose volume is below ``volume_tol`` times the mean volume are
dropped before anything is derived (they are flat tets of coplanar boundary nodes;
Delaunay on random interior points does not make them). Nodes referenced by no
remaining tet are removed (a node without a cell has no mass), and node ids are
compacted; ``metadata["dropped_tets"]``, ``metadata["dropped_nodes"]`` say how many.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

import numpy as np
from scipy.spatial import Delaunay

from mesh_gen.mesh import (
    INDEX,
    REAL,
    BoundaryFaces,
    Facets,
    FlowLattice,
    Mesh,
    Particles,
    Tets,
)

EDGES = np.array([(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)], dtype=INDEX)
#: local nodes of face k (the face opposite node k), in increasing order
FACES = np.array([(1, 2, 3), (0, 2, 3), (0, 1, 3), (0, 1, 2)], dtype=INDEX)
#: smallest barycentric coordinate a face or tet point may have [-]
CLAMP_MARGIN = 0.02


def _facet_table() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(12,2) local edge nodes, (12,) edge id, (12,) local face id of each facet."""
    ends = np.zeros((12, 2), dtype=INDEX)
    edge = np.zeros(12, dtype=INDEX)
    face = np.zeros(12, dtype=INDEX)
    for e, (a, b) in enumerate(EDGES):
        c, d = (k for k in range(4) if k not in (a, b))
        for s, opposite in enumerate((d, c)):
            j = 2 * e + s
            ends[j] = (a, b)
            edge[j] = e
            face[j] = opposite
    return ends, edge, face


FACET_ENDS, FACET_EDGE, FACET_FACE = _facet_table()
#: (4, 3) the local facets lying on face k (one per edge of the face)
FACE_FACETS = np.array([np.nonzero(FACET_FACE == k)[0] for k in range(4)], dtype=INDEX)


# --------------------------------------------------------------------------- helpers
def _unit(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    n = np.linalg.norm(v, axis=-1)
    safe = np.where(n > 0.0, n, 1.0)
    return v / safe[..., None], n


def signed_tet_volume(x: np.ndarray) -> np.ndarray:
    """Signed volume [m^3] of tets given as (..., 4, 3) vertex arrays."""
    a = x[..., 1, :] - x[..., 0, :]
    b = x[..., 2, :] - x[..., 0, :]
    c = x[..., 3, :] - x[..., 0, :]
    return np.einsum("...i,...i->...", a, np.cross(b, c)) / 6.0


def _tet_volume4(p0, p1, p2, p3) -> np.ndarray:
    return np.einsum("...i,...i->...", p1 - p0, np.cross(p2 - p0, p3 - p0)) / 6.0


def edge_points(xa: np.ndarray, xb: np.ndarray, ra: np.ndarray, rb: np.ndarray) -> np.ndarray:
    """Edge point at the middle of the gap between two particle surfaces [m].

    ``x_a + (r_a + (l - r_a - r_b)/2) e`` (Cusatis 2011, Sec. 2.2); the parameter is
    kept within ``[CLAMP_MARGIN, 1 - CLAMP_MARGIN]`` of the edge so that overlapping
    input never puts it outside the segment.
    """
    d = xb - xa
    length = np.linalg.norm(d, axis=-1)
    safe = np.where(length > 0.0, length, 1.0)
    s = 0.5 + (ra - rb) / (2.0 * safe)
    s = np.clip(s, CLAMP_MARGIN, 1.0 - CLAMP_MARGIN)
    return xa + s[..., None] * d


def _least_squares_point(points: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """Point nearest (least squares) to the lines ``points[:, k] -> targets[:, k]``.

    Solves ``sum_k (I - d_k d_k^T) p = sum_k (I - d_k d_k^T) x_k`` per row.
    """
    d, _ = _unit(targets - points)
    origin = targets[:, 0]  # a local origin keeps round-off relative to the element size
    eye = np.eye(3)
    proj = eye - d[..., :, None] * d[..., None, :]  # (n, k, 3, 3)
    m = proj.sum(axis=1)
    rhs = np.einsum("nkij,nkj->ni", proj, points - origin[:, None, :])
    # a tiny Tikhonov term (toward the local origin, a vertex) keeps the solve finite
    # for parallel lines without moving the point off the face plane
    scale = np.trace(m, axis1=1, axis2=2)[:, None, None] / 3.0
    m = m + 1e-14 * scale * eye
    return origin + np.linalg.solve(m, rhs[..., None])[..., 0]


def _clamp_toward(
    p: np.ndarray, lam: np.ndarray, centroid: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Blend ``p`` toward ``centroid`` so that every barycentric coordinate >= margin.

    ``lam`` are the barycentric coordinates of ``p`` (n, k); those of the centroid are
    ``1/k``. The blend factor ``s`` is the largest in [0, 1] for which
    ``1/k + s (lam - 1/k) >= margin`` holds for all coordinates.
    """
    k = lam.shape[1]
    c = 1.0 / k
    low = lam < CLAMP_MARGIN
    with np.errstate(divide="ignore", invalid="ignore"):
        s_each = np.where(low, (c - CLAMP_MARGIN) / (c - lam), 1.0)
    s = np.clip(s_each.min(axis=1), 0.0, 1.0)
    bad = s < 1.0
    out = p.copy()
    out[bad] = centroid[bad] + s[bad, None] * (p[bad] - centroid[bad])
    return out, bad


def _face_barycentric(p, a, b, c) -> np.ndarray:
    nrm = np.cross(b - a, c - a)
    den = np.einsum("ni,ni->n", nrm, nrm)
    den = np.where(den > 0.0, den, 1.0)
    la = np.einsum("ni,ni->n", np.cross(b - p, c - p), nrm) / den
    lb = np.einsum("ni,ni->n", np.cross(c - p, a - p), nrm) / den
    return np.stack([la, lb, 1.0 - la - lb], axis=1)


def _tet_barycentric(p, x) -> np.ndarray:
    vol = signed_tet_volume(x)
    vol = np.where(vol != 0.0, vol, 1.0)
    lam = np.empty((p.shape[0], 4))
    for k in range(4):
        y = x.copy()
        y[:, k] = p
        lam[:, k] = signed_tet_volume(y) / vol
    return lam


def _orthonormal_pair(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Deterministic unit m orthogonal to n, and l = n x m."""
    axis = np.zeros_like(n)
    idx = np.argmin(np.abs(n), axis=1)
    axis[np.arange(n.shape[0]), idx] = 1.0
    m, _ = _unit(np.cross(n, axis))
    l = np.cross(n, m)
    return m, l


def _second_moment_tets(y: np.ndarray, vol: np.ndarray) -> np.ndarray:
    """Integral of y y^T over tets with vertices y (n, 4, 3) and volume vol [m^5].

    Closed form ``V/20 (sum_k y_k y_k^T + (sum_k y_k)(sum_k y_k)^T)``.
    """
    s = y.sum(axis=1)
    return (
        vol[:, None, None]
        / 20.0
        * (np.einsum("nki,nkj->nij", y, y) + s[:, :, None] * s[:, None, :])
    )


def fingerprint_arrays(coords: np.ndarray, diameter: np.ndarray, tets: np.ndarray) -> str:
    """sha256 (hex) over node coords, diameters and tet connectivity, in that order.

    Arrays are hashed as little-endian float64 / int64 C-contiguous bytes, so the
    value depends only on the numbers, not on the platform.
    """
    h = hashlib.sha256()
    for arr, dt in ((coords, "<f8"), (diameter, "<f8"), (tets, "<i8")):
        h.update(np.ascontiguousarray(arr, dtype=dt).tobytes())
    return h.hexdigest()


# --------------------------------------------------------------------------- public
def mesh_from_nodes(
    coords,
    diameter,
    tets=None,
    node_sets: dict | None = None,
    metadata: dict | None = None,
    volume_tol: float = 1e-9,
) -> Mesh:
    """Build the complete LDPM mesh from nodes (and optionally tets).

    Parameters
    ----------
    coords : (n, 3) array_like
        Node positions [m].
    diameter : (n,) array_like
        Aggregate diameters [m]; 0 for boundary nodes.
    tets : (n_tets, 4) array_like of int, optional
        Tetrahedralization; scipy's Delaunay of ``coords`` if omitted. Orientation
        is fixed here (two nodes swapped where the volume is negative).
    node_sets : dict[str, array_like of int], optional
        Named node sets (particle ids). Face sets are derived: a boundary face
        belongs to set ``s`` when its three nodes all lie in node set ``s``.
    metadata : dict, optional
        Free-form, JSON-serialisable; copied into ``Mesh.metadata`` and completed
        with the counts of dropped/clamped entities.
    volume_tol : float
        Tets with ``|V| <= volume_tol * mean|V|`` are dropped [-].

    Returns
    -------
    Mesh
        With ``fingerprint`` set (see :func:`fingerprint_arrays`).
    """
    coords = np.ascontiguousarray(coords, dtype=REAL)
    diameter = np.ascontiguousarray(diameter, dtype=REAL)
    if coords.ndim != 2 or coords.shape[1] != 3:
        raise ValueError(f"coords must be (n, 3), got {coords.shape}")
    if diameter.shape != (coords.shape[0],):
        raise ValueError(f"diameter must be ({coords.shape[0]},), got {diameter.shape}")
    if not np.all(np.isfinite(coords)) or not np.all(np.isfinite(diameter)):
        raise ValueError("coords and diameter must be finite")
    if np.any(diameter < 0.0):
        raise ValueError("diameters must be >= 0")
    if coords.shape[0] < 4:
        raise ValueError("at least 4 nodes are needed for a tetrahedralization")
    meta = dict(metadata or {})
    sets_in = {str(k): np.asarray(v, dtype=INDEX).ravel() for k, v in (node_sets or {}).items()}

    if tets is None:
        tet_nodes = Delaunay(coords).simplices.astype(INDEX)
    else:
        tet_nodes = np.array(tets, dtype=INDEX, copy=True)
        if tet_nodes.ndim != 2 or tet_nodes.shape[1] != 4:
            raise ValueError(f"tets must be (n_tets, 4), got {tet_nodes.shape}")
        if tet_nodes.size and (tet_nodes.min() < 0 or tet_nodes.max() >= coords.shape[0]):
            raise ValueError("tets reference node ids outside 0..n-1")

    # --- orientation and slivers
    vol = signed_tet_volume(coords[tet_nodes])
    neg = vol < 0.0
    tet_nodes[neg, 2], tet_nodes[neg, 3] = tet_nodes[neg, 3].copy(), tet_nodes[neg, 2].copy()
    vol = np.abs(vol)
    keep = vol > volume_tol * vol.mean()
    meta["dropped_tets"] = int((~keep).sum()) + int(meta.get("dropped_tets", 0))
    tet_nodes = tet_nodes[keep]
    if tet_nodes.shape[0] == 0:
        raise ValueError("no tets left after removing degenerate ones")

    # --- drop nodes without a tet, compact ids
    used = np.zeros(coords.shape[0], dtype=bool)
    used[tet_nodes.ravel()] = True
    meta["dropped_nodes"] = int((~used).sum()) + int(meta.get("dropped_nodes", 0))
    if not used.all():
        new_id = np.full(coords.shape[0], -1, dtype=INDEX)
        new_id[used] = np.arange(int(used.sum()), dtype=INDEX)
        coords, diameter = coords[used], diameter[used]
        tet_nodes = new_id[tet_nodes]
        sets_in = {k: new_id[v[(v >= 0) & (v < used.size)]] for k, v in sets_in.items()}
        sets_in = {k: v[v >= 0] for k, v in sets_in.items()}
    node_sets_out = {k: np.unique(v) for k, v in sets_in.items()}

    return _build(coords, diameter, tet_nodes, node_sets_out, meta)


@dataclass(frozen=True)
class _FaceTable:
    """The unique faces of a tetrahedralization (sorted node triples) and their points."""

    #: (n_faces, 3) sorted node ids
    nodes: np.ndarray
    #: (n_faces,) first occurrence in the (4 n_tets) face list; (4 n_tets,) unique id of
    #: each occurrence; (n_faces,) occurrences (1: boundary, 2: interior)
    first: np.ndarray
    inverse: np.ndarray
    counts: np.ndarray
    #: (n_faces, 3) the three corners [m]
    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    #: (n_faces, 3) face points and centroids [m]
    point: np.ndarray
    centroid: np.ndarray
    #: (n_faces, 3) unit normals of (b - a) x (c - a) [-]; (n_faces,) areas [m^2]
    normal: np.ndarray
    area: np.ndarray


def _edge_point_fn(coords, radius):
    """Edge points computed in global id order, so that both tets of an edge agree bitwise."""

    def global_edge_points(ia, ib):
        lo = np.minimum(ia, ib)
        hi = np.maximum(ia, ib)
        return edge_points(coords[lo], coords[hi], radius[lo], radius[hi])

    return global_edge_points


def _tet_edge_points(tet_nodes, global_edge_points) -> np.ndarray:
    """(n_tets, 6, 3) the edge point of each tet edge [m]."""
    edge_pt = np.empty((tet_nodes.shape[0], 6, 3))
    for e, (a, b) in enumerate(EDGES):
        edge_pt[:, e] = global_edge_points(tet_nodes[:, a], tet_nodes[:, b])
    return edge_pt


def _unique_faces(coords, tet_nodes, global_edge_points) -> tuple[_FaceTable, int]:
    """The unique faces and their face points (lines vertex -> opposite edge point);
    also the number of face points clamped into their face."""
    n_nodes = coords.shape[0]
    all_faces = np.sort(tet_nodes[:, FACES], axis=2).reshape(-1, 3)  # (4 nt, 3)
    key = (all_faces[:, 0] * n_nodes + all_faces[:, 1]) * n_nodes + all_faces[:, 2]
    _, first, inverse, counts = np.unique(
        key, return_index=True, return_inverse=True, return_counts=True
    )
    if np.any(counts > 2):
        raise ValueError("non-manifold tetrahedralization: a face is shared by more than 2 tets")
    uf = all_faces[first]  # (nf, 3) sorted node ids
    fa, fb, fc = (coords[uf[:, i]] for i in range(3))
    # lines: vertex -> edge point of the opposite edge
    e_bc = global_edge_points(uf[:, 1], uf[:, 2])
    e_ac = global_edge_points(uf[:, 0], uf[:, 2])
    e_ab = global_edge_points(uf[:, 0], uf[:, 1])
    face_pt = _least_squares_point(
        np.stack([fa, fb, fc], axis=1), np.stack([e_bc, e_ac, e_ab], axis=1)
    )
    face_centroid = (fa + fb + fc) / 3.0
    face_pt, clamped_f = _clamp_toward(
        face_pt, _face_barycentric(face_pt, fa, fb, fc), face_centroid
    )
    normal, twice_a0 = _unit(np.cross(fb - fa, fc - fa))
    return _FaceTable(
        nodes=uf,
        first=first,
        inverse=inverse,
        counts=counts,
        a=fa,
        b=fb,
        c=fc,
        point=face_pt,
        centroid=face_centroid,
        normal=normal,
        area=0.5 * twice_a0,
    ), int(clamped_f.sum())


def _tet_points(x, fp_tet) -> tuple[np.ndarray, int]:
    """(n_tets, 3) tet points (lines face point k -> node k) and the number clamped."""
    tet_pt = _least_squares_point(fp_tet, x)
    tet_pt, clamped_t = _clamp_toward(tet_pt, _tet_barycentric(tet_pt, x), x.mean(axis=1))
    return tet_pt, int(clamped_t.sum())


def _facets(coords, tet_nodes, tet_pt, edge_pt, fp_tet) -> Facets:
    """The 12 facets of every tet: triangles (tet point, edge point, face point)."""
    n_tets = tet_nodes.shape[0]
    facet_I = tet_nodes[:, FACET_ENDS[:, 0]].reshape(-1)
    facet_J = tet_nodes[:, FACET_ENDS[:, 1]].reshape(-1)
    v_n = np.repeat(tet_pt, 12, axis=0)
    v_e = edge_pt[:, FACET_EDGE].reshape(-1, 3)
    v_f = fp_tet[:, FACET_FACE].reshape(-1, 3)
    vertices = np.stack([v_n, v_e, v_f], axis=1)
    normal, edge_len = _unit(coords[facet_J] - coords[facet_I])
    cr = np.cross(v_e - v_n, v_f - v_n)
    plane_normal, twice_area = _unit(cr)
    area = 0.5 * twice_area
    sign = np.sign(np.einsum("ni,ni->n", plane_normal, normal))
    sign[sign == 0.0] = 1.0
    plane_normal *= sign[:, None]
    degenerate = twice_area <= 0.0
    plane_normal[degenerate] = normal[degenerate]
    projected = area * np.abs(np.einsum("ni,ni->n", plane_normal, normal))
    m_vec, l_vec = _orthonormal_pair(normal)
    return Facets(
        particles=np.stack([facet_I, facet_J], axis=1),
        tet=np.repeat(np.arange(n_tets, dtype=INDEX), 12),
        vertices=vertices,
        centroid=vertices.mean(axis=1),
        area=area,
        projected_area=projected,
        normal=normal,
        m=m_vec,
        l=l_vec,
        plane_normal=plane_normal,
        edge_length=edge_len,
    )


def _cells(coords, diameter, facets: Facets) -> Particles:
    """Particles with their cells: sub-tets (x_P, N, E, F) for both particles of every
    facet (volume, centroid offset and second moment)."""
    n_nodes = coords.shape[0]
    v_n, v_e, v_f = facets.vertices[:, 0], facets.vertices[:, 1], facets.vertices[:, 2]
    cell_volume = np.zeros(n_nodes)
    first_moment = np.zeros((n_nodes, 3))
    second = np.zeros((n_nodes, 3, 3))
    for owner in (facets.particles[:, 0], facets.particles[:, 1]):
        xp = coords[owner]
        y = np.stack([np.zeros_like(xp), v_n - xp, v_e - xp, v_f - xp], axis=1)
        sv = np.abs(_tet_volume4(y[:, 0], y[:, 1], y[:, 2], y[:, 3]))
        cell_volume += np.bincount(owner, weights=sv, minlength=n_nodes)
        fm = sv[:, None] * y.sum(axis=1) / 4.0
        for i in range(3):
            first_moment[:, i] += np.bincount(owner, weights=fm[:, i], minlength=n_nodes)
        sm = _second_moment_tets(y, sv)
        for i in range(3):
            for j in range(3):
                second[:, i, j] += np.bincount(owner, weights=sm[:, i, j], minlength=n_nodes)
    if np.any(cell_volume <= 0.0):
        raise ValueError("a node has an empty cell")
    return Particles(
        coords=coords,
        diameter=diameter,
        cell_volume=cell_volume,
        cell_centroid_offset=first_moment / cell_volume[:, None],
        cell_second_moment=second,
    )


def _occurrences(n_tets: int) -> tuple[np.ndarray, np.ndarray]:
    """(tet, local face k) of each of the 4 n_tets face occurrences."""
    return (
        np.repeat(np.arange(n_tets, dtype=INDEX), 4),
        np.tile(np.arange(4, dtype=INDEX), n_tets),
    )


def _boundary_faces(coords, tet_nodes, faces: _FaceTable) -> BoundaryFaces:
    """The faces of one tet, their normals pointing out of it."""
    occ_tet, occ_k = _occurrences(tet_nodes.shape[0])
    bnd = np.nonzero(faces.counts == 1)[0]
    b_occ = faces.first[bnd]
    b_tet = occ_tet[b_occ]
    b_k = occ_k[b_occ]
    b_normal = faces.normal[bnd].copy()
    opposite = coords[tet_nodes[b_tet, b_k]]
    flip = np.einsum("ni,ni->n", b_normal, faces.a[bnd] - opposite) < 0.0
    b_normal[flip] *= -1.0
    return BoundaryFaces(
        nodes=faces.nodes[bnd],
        tet=b_tet,
        area=faces.area[bnd],
        normal=b_normal,
        centroid=faces.centroid[bnd],
    )


def _flow_lattice(
    n_nodes, tet_nodes, tet_pt, facets: Facets, faces: _FaceTable, bfaces: BoundaryFaces
) -> FlowLattice:
    """The dual flow lattice: one element per interior face (tet point to tet point)
    and one boundary-layer element per boundary face (tet point to its face)."""
    n_tets = tet_nodes.shape[0]
    occ_tet, occ_k = _occurrences(n_tets)
    v_e = facets.vertices[:, 1]
    counts, inverse = faces.counts, faces.inverse
    bnd = np.nonzero(counts == 1)[0]
    b_k = occ_k[faces.first[bnd]]
    b_tet, b_normal = bfaces.tet, bfaces.normal
    # interior elements
    order = np.argsort(inverse, kind="stable")
    starts = np.zeros(faces.nodes.shape[0] + 1, dtype=INDEX)
    starts[1:] = np.cumsum(counts)
    inner = np.nonzero(counts == 2)[0]
    o1 = order[starts[inner]]
    o2 = order[starts[inner] + 1]
    t1, k1, t2, k2 = occ_tet[o1], occ_k[o1], occ_tet[o2], occ_k[o2]
    n1, n2 = tet_pt[t1], tet_pt[t2]
    e_dir, length = _unit(n2 - n1)
    fnrm = faces.normal[inner].copy()
    dots = np.einsum("ni,ni->n", fnrm, e_dir)
    fnrm[dots < 0.0] *= -1.0
    cos = np.abs(dots)
    a0 = faces.area[inner]
    h1 = np.abs(np.einsum("ni,ni->n", faces.a[inner] - n1, fnrm))
    h2 = np.abs(np.einsum("ni,ni->n", faces.a[inner] - n2, fnrm))
    safe_cos = np.where(cos > 0.0, cos, 1.0)
    l1, l2 = h1 / safe_cos, h2 / safe_cos
    area_proj = a0 * cos

    def side_facets(t, k, face_ids):
        loc = FACE_FACETS[k]  # (n, 3) local facet ids on that face
        gI = tet_nodes[t[:, None], FACET_ENDS[loc, 0]]
        gJ = tet_nodes[t[:, None], FACET_ENDS[loc, 1]]
        ekey = np.minimum(gI, gJ) * n_nodes + np.maximum(gI, gJ)
        srt = np.argsort(ekey, axis=1)
        loc = np.take_along_axis(loc, srt, axis=1)
        fid = 12 * t[:, None] + loc
        lf = np.linalg.norm(v_e[fid] - faces.point[face_ids][:, None, :], axis=2)
        return fid, lf

    f1, lf1 = side_facets(t1, k1, inner)
    f2, lf2 = side_facets(t2, k2, inner)

    # boundary-layer elements
    nb = bnd.size
    bn = tet_pt[b_tet]
    hb = np.einsum("ni,ni->n", faces.a[bnd] - bn, b_normal)  # > 0: tet point is inside
    b_node = bn + hb[:, None] * b_normal
    fb1, lfb1 = side_facets(b_tet, b_k, bnd)

    n_in = inner.size
    nodes_el = np.concatenate(
        [np.stack([t1, t2], axis=1), np.stack([b_tet, n_tets + np.arange(nb, dtype=INDEX)], axis=1)]
    )
    facets_el = np.full((n_in + nb, 2, 3), -1, dtype=INDEX)
    facets_el[:n_in, 0], facets_el[:n_in, 1], facets_el[n_in:, 0] = f1, f2, fb1
    flen = np.zeros((n_in + nb, 2, 3))
    flen[:n_in, 0], flen[:n_in, 1], flen[n_in:, 0] = lf1, lf2, lfb1
    hb_abs = np.abs(hb)
    b_area = faces.area[bnd]
    return FlowLattice(
        node_coords=np.concatenate([tet_pt, b_node]),
        nodes=nodes_el,
        boundary_face=np.concatenate([np.full(n_in, -1, dtype=INDEX), np.arange(nb, dtype=INDEX)]),
        face_area=np.concatenate([a0, b_area]),
        face_normal=np.concatenate([fnrm, b_normal]),
        direction=np.concatenate([e_dir, b_normal]),
        length=np.concatenate([length, hb_abs]),
        area=np.concatenate([area_proj, b_area]),
        half_length=np.concatenate(
            [np.stack([l1, l2], axis=1), np.stack([hb_abs, np.zeros(nb)], axis=1)]
        ),
        volume=np.concatenate(
            [
                np.stack([area_proj * l1 / 3.0, area_proj * l2 / 3.0], axis=1),
                np.stack([b_area * hb_abs / 3.0, np.zeros(nb)], axis=1),
            ]
        ),
        facets=facets_el,
        facet_length=flen,
    )


def _face_sets(n_nodes, node_sets, bfaces: BoundaryFaces) -> tuple[dict, int]:
    """Boundary faces whose three nodes are in a node set, per set; and how many boundary
    faces are in no set."""
    nb = bfaces.nodes.shape[0]
    face_sets = {}
    assigned = np.zeros(nb, dtype=bool)
    for name, ids in node_sets.items():
        member = np.zeros(n_nodes, dtype=bool)
        member[ids] = True
        inset = member[bfaces.nodes].all(axis=1)
        assigned |= inset
        face_sets[name] = np.nonzero(inset)[0].astype(INDEX)
    return face_sets, int((~assigned).sum()) if node_sets else nb


def _build(coords, diameter, tet_nodes, node_sets, meta) -> Mesh:
    """The mesh of a tetrahedralization, stage by stage: edge points, faces and face
    points, tet points, facets, cells, boundary faces, flow lattice, face sets."""
    x = coords[tet_nodes]  # (nt, 4, 3)
    global_edge_points = _edge_point_fn(coords, 0.5 * diameter)
    edge_pt = _tet_edge_points(tet_nodes, global_edge_points)
    faces, clamped_f = _unique_faces(coords, tet_nodes, global_edge_points)
    fp_tet = faces.point[faces.inverse.reshape(-1, 4)]  # (nt, 4, 3) face point of face k
    tet_pt, clamped_t = _tet_points(x, fp_tet)
    meta["clamped"] = {"face_points": clamped_f, "tet_points": clamped_t}
    facets = _facets(coords, tet_nodes, tet_pt, edge_pt, fp_tet)
    particles = _cells(coords, diameter, facets)
    tets = Tets(nodes=tet_nodes, volume=signed_tet_volume(x), tet_point=tet_pt)
    bfaces = _boundary_faces(coords, tet_nodes, faces)
    flow = _flow_lattice(coords.shape[0], tet_nodes, tet_pt, facets, faces, bfaces)
    face_sets, meta["unassigned_boundary_faces"] = _face_sets(coords.shape[0], node_sets, bfaces)
    mesh = Mesh(
        particles=particles,
        tets=tets,
        facets=facets,
        boundary_faces=bfaces,
        flow=flow,
        node_sets=node_sets,
        face_sets=face_sets,
        metadata=meta,
        fingerprint=fingerprint_arrays(coords, diameter, tet_nodes),
    )
    check_finite(mesh)
    return mesh


def check_finite(mesh: Mesh) -> None:
    """Raise if any float array of the mesh holds NaN/inf or a non-positive measure."""
    for part in (mesh.particles, mesh.tets, mesh.facets, mesh.boundary_faces, mesh.flow):
        for name, arr in vars(part).items():
            if isinstance(arr, np.ndarray) and arr.dtype == REAL and not np.all(np.isfinite(arr)):
                raise ValueError(f"mesh {type(part).__name__}.{name} has non-finite values")
    for label, arr in (
        ("tet volume", mesh.tets.volume),
        ("cell volume", mesh.particles.cell_volume),
        ("flow element length", mesh.flow.length),
    ):
        if arr.size and arr.min() <= 0.0:
            raise ValueError(f"non-positive {label} ({arr.min():g})")


#: a tet below this fraction of the mean volume counts as a sliver [-]
SLIVER_FRACTION = 1e-2


def peel_surface_slivers(
    coords: np.ndarray,
    tets: np.ndarray,
    node_sets: dict,
    fraction: float = SLIVER_FRACTION,
    max_rounds: int = 20,
) -> np.ndarray:
    """Remove thin tets that lie on a curved surface.

    Delaunay joins four nodes of a curved wall (e.g. the outer cylinder) into a thin
    tet between the chords. Such a tet has a face on the boundary, all four nodes in
    one named surface set, and a volume below ``fraction`` of the mean; removing it
    leaves the mesh conforming (its other faces become boundary faces, still made of
    nodes of the same wall) and changes the volume only within the chordal
    approximation. Repeated until no such tet is left. Interior slivers are never
    removed (that would open a void); the random interior placement does not make them
    in practice, and :func:`mesh_gen.tessellation.mesh_from_nodes` keeps every derived
    quantity finite for any tet of positive volume.
    """
    if not node_sets:
        return tets
    n = coords.shape[0]
    member = np.zeros((len(node_sets), n), dtype=bool)
    for i, ids in enumerate(node_sets.values()):
        member[i, ids] = True
    for _ in range(max_rounds):
        vol = np.abs(signed_tet_volume(coords[tets]))
        thin = vol < fraction * vol.mean()
        if not thin.any():
            break
        one_set = member[:, tets].all(axis=2).any(axis=0)  # (n_tets,)
        cand = thin & one_set
        if not cand.any():
            break
        faces = np.sort(tets[:, FACES], axis=2).reshape(-1, 3)
        key = (faces[:, 0] * n + faces[:, 1]) * n + faces[:, 2]
        _, inv, cnt = np.unique(key, return_inverse=True, return_counts=True)
        on_boundary = (cnt[inv] == 1).reshape(-1, 4).any(axis=1)
        drop = cand & on_boundary
        if not drop.any():
            break
        tets = tets[~drop]
    return tets
