"""Read and write the LDPM preprocessor's data files (Chrono Workbench).

The FreeCAD-based Chrono Workbench (``Concrete-Chrono-Development/chrono-preprocessor``,
now ``Computational-Mechanics-Material-Models/LDPM-preprocessor``) writes an
LDPM mesh as plain-text files named ``<geo>-data-<what>.dat``; Project Chrono's
``chrono_ldpm`` builder reads them. The format, as found in that repository
(``output/mkData_LDPMCSL_*.py``, ``generation/gen_LDPMCSL_tesselation.py``,
``generation/gen_LDPM_facetData.py``) and in Chrono's ``ChBuilderLDPM``, is
documented in ``docs/interop.md``; in short (``//`` or ``#`` start comments,
indices are zero-based, lengths in the workbench unit, mm by default):

``-data-nodes.dat``       ``X Y Z`` per node
``-data-tets.dat``        ``n1 n2 n3 n4`` per tet
``-data-particles.dat``   ``n x y z d`` per node; ``d = 0`` for surface nodes
``-data-facets.dat``      per facet, 12 per tet in the fixed order below:
                          ``Tet IDx IDy IDz Vol pArea cx cy cz px py pz qx qy qz sx sy sz mF``
``-data-facetsVertices.dat``  ``X Y Z`` per facet vertex (IDx.. index it)

Facet ``k`` of a tet with local nodes 0..3 lies on edge
``(EDGE_A[k], EDGE_B[k])``; of the edge's two facets, the first lies on the
face that contains the higher of the two other local nodes, the second on
the face that contains the lower one. ``p`` is the unit vector from
``EDGE_A`` to ``EDGE_B`` (the projected normal), ``q, s = p x q`` the projected
tangents, ``Vol`` the volume of the two pyramids on the facet with apices at
the two particles, ``pArea`` the facet area projected orthogonal to ``p``.

:func:`read_preprocessor` builds our :class:`~mesh_gen.mesh.Mesh` from nodes,
tets and particle diameters through :func:`mesh_gen.tessellation.mesh_from_nodes`
(facets are recomputed, and :func:`read_facets` reads theirs for comparison);
:func:`write_preprocessor` writes our mesh to the same files.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mesh_gen.deck_reader import DeckError, deck_error, parse_float, parse_int, read_lines

#: local node pairs of the 12 facets of a tet, in the preprocessor's order
EDGE_A = np.array([0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 2, 2])
EDGE_B = np.array([1, 1, 2, 2, 3, 3, 2, 2, 3, 3, 3, 3])
_EDGES = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)]

#: length unit name -> metres
UNITS = {"mm": 1e-3, "m": 1.0, "cm": 1e-2}

FILES = ("nodes", "tets", "particles", "facets", "facetsVertices")


def preprocessor_files(directory, geo_name: str) -> dict[str, Path]:
    """Paths ``<directory>/<geo_name>-data-<what>.dat`` for each file kind."""
    d = Path(directory)
    return {k: d / f"{geo_name}-data-{k}.dat" for k in FILES}


def _table(path, ncol: int, what: str, kind=float) -> tuple[np.ndarray, list[int]]:
    rows, where = [], []
    conv = parse_float if kind is float else parse_int
    for i, raw in enumerate(read_lines(path), start=1):
        s = raw.strip()
        if not s or s.startswith("//") or s.startswith("#"):
            continue
        toks = s.split()
        if len(toks) != ncol:
            raise deck_error(path, i, f"expected {what} ({ncol} fields), got {len(toks)} fields")
        rows.append([conv(t, path, i, what) for t in toks])
        where.append(i)
    if not rows:
        raise deck_error(path, None, f"expected lines of {what}, found none")
    return np.asarray(rows, dtype=np.float64 if kind is float else np.int64), where


def _scale(unit: str) -> float:
    if unit not in UNITS:
        raise ValueError(f"unit must be one of {sorted(UNITS)}, got {unit!r}")
    return UNITS[unit]


def read_preprocessor(directory, geo_name: str, unit: str = "mm", node_sets=None):
    """Build our mesh from the preprocessor's nodes, tets and particles files.

    Parameters
    ----------
    directory : str or Path
        folder holding ``<geo_name>-data-*.dat``.
    geo_name : str
        the geometry name the files start with.
    unit : {"mm", "m", "cm"}
        length unit of the files (the workbench writes mm).
    node_sets : dict, optional
        named node sets (0-based ids) to attach; the files carry none.

    Returns
    -------
    Mesh
        via :func:`mesh_gen.tessellation.mesh_from_nodes`; SI units.
    """
    from mesh_gen.tessellation import mesh_from_nodes

    f = preprocessor_files(directory, geo_name)
    L = _scale(unit)
    xyz, _ = _table(f["nodes"], 3, "'X Y Z'")
    tets, where = _table(f["tets"], 4, "'n1 n2 n3 n4' (zero-based node ids)", kind=int)
    bad = np.flatnonzero(((tets < 0) | (tets >= len(xyz))).any(axis=1))
    if bad.size:
        k = int(bad[0])
        raise deck_error(
            f["tets"], where[k], f"expected node ids in 0..{len(xyz) - 1}, got {tets[k].tolist()}"
        )
    if not f["particles"].is_file():
        raise DeckError(f"{f['particles']}: expected the particles file (diameters), not found")
    par, pwhere = _table(f["particles"], 5, "'n x y z d'")
    if len(par) != len(xyz):
        raise deck_error(
            f["particles"],
            pwhere[-1],
            f"expected {len(xyz)} particles (as {f['nodes'].name}), got {len(par)}",
        )
    ids = par[:, 0]
    bad = np.flatnonzero(ids != np.arange(len(ids)))
    if bad.size:
        k = int(bad[0])
        raise deck_error(
            f["particles"],
            pwhere[k],
            f"expected particle number {k} (zero-based, consecutive), got {ids[k]:g}",
        )
    tol = 1e-9 * max(1.0, float(np.abs(xyz).max()))
    off = np.flatnonzero(np.abs(par[:, 1:4] - xyz).max(axis=1) > tol)
    if off.size:
        k = int(off[0])
        raise deck_error(
            f["particles"],
            pwhere[k],
            f"expected particle {k} at node {k} of "
            f"{f['nodes'].name} {xyz[k].tolist()}, got {par[k, 1:4].tolist()}",
        )
    if np.any(par[:, 4] < 0):
        k = int(np.flatnonzero(par[:, 4] < 0)[0])
        raise deck_error(f["particles"], pwhere[k], f"expected a diameter >= 0, got {par[k, 4]}")
    meta = {
        "source": "ldpm-preprocessor",
        "files": str(Path(directory).resolve()),
        "geo_name": geo_name,
        "unit": unit,
    }
    return mesh_from_nodes(xyz * L, par[:, 4] * L, tets=tets, node_sets=node_sets, metadata=meta)


def read_facets(directory, geo_name: str, unit: str = "mm") -> dict[str, np.ndarray]:
    """The preprocessor's facets (``-data-facets.dat`` + ``-data-facetsVertices.dat``), SI.

    Returns arrays: ``tet`` (n,), ``vertices`` (n, 3, 3) [m], ``volume`` (n,) [m^3],
    ``projected_area`` (n,) [m^2], ``centroid`` (n, 3) [m], ``normal``, ``q``, ``s``
    (n, 3) [-], ``material`` (n,).
    """
    f = preprocessor_files(directory, geo_name)
    L = _scale(unit)
    verts, _ = _table(f["facetsVertices"], 3, "'X Y Z'")
    fac, where = _table(
        f["facets"], 19, "'Tet IDx IDy IDz Vol pArea cx cy cz px py pz qx qy qz sx sy sz mF'"
    )
    vid = fac[:, 1:4].astype(np.int64)
    bad = np.flatnonzero(((vid < 0) | (vid >= len(verts))).any(axis=1))
    if bad.size:
        k = int(bad[0])
        raise deck_error(
            f["facets"],
            where[k],
            f"expected vertex ids in 0..{len(verts) - 1}, got {vid[k].tolist()}",
        )
    return {
        "tet": fac[:, 0].astype(np.int64),
        "vertices": verts[vid] * L,
        "volume": fac[:, 4] * L**3,
        "projected_area": fac[:, 5] * L**2,
        "centroid": fac[:, 6:9] * L,
        "normal": fac[:, 9:12],
        "q": fac[:, 12:15],
        "s": fac[:, 15:18],
        "material": fac[:, 18].astype(np.int64),
    }


def preprocessor_order(mesh) -> tuple[np.ndarray, np.ndarray]:
    """Our facet index for each preprocessor facet slot, and the normal sign.

    Returns
    -------
    order : (n_facets,) int
        ``order[12 t + k]`` is our facet in slot ``k`` of tet ``t``.
    sign : (n_facets,) float
        +1 where our normal (I -> J) equals the preprocessor's (EDGE_A -> EDGE_B), -1 else.
    """
    tn = mesh.tets.nodes
    fc = mesh.facets
    n_t = tn.shape[0]
    t = fc.tet
    pos_i = np.argmax(tn[t] == fc.particles[:, :1], axis=1)
    pos_j = np.argmax(tn[t] == fc.particles[:, 1:], axis=1)
    a, b = np.minimum(pos_i, pos_j), np.maximum(pos_i, pos_j)
    edge = np.full(len(a), -1)
    for e, (u, v) in enumerate(_EDGES):
        edge[(a == u) & (b == v)] = e
    if np.any(edge < 0):
        raise ValueError("a facet's particles are not two nodes of its tet")
    others = np.array([[k for k in range(4) if k not in (u, v)] for (u, v) in _EDGES])
    c_loc, d_loc = others[edge, 0], others[edge, 1]
    x = mesh.particles.coords
    xa, xb = x[tn[t, a]], x[tn[t, b]]
    fp = fc.vertices[:, 2]

    def vol(p):
        return np.abs(np.einsum("ij,ij->i", np.cross(xb - xa, p - xa), fp - xa))

    # the face point is coplanar with the edge and the node its face contains;
    # the face containing d (opposite c) takes the edge's first slot
    on_face_with_d = vol(x[tn[t, d_loc]]) <= vol(x[tn[t, c_loc]])
    slot = 2 * edge + np.where(on_face_with_d, 0, 1)
    order = np.full(fc.n, -1, dtype=np.int64)
    key = 12 * t + slot
    if len(np.unique(key)) != fc.n or fc.n != 12 * n_t:
        raise ValueError("facets do not fill the 12 slots of every tet once")
    order[key] = np.arange(fc.n)
    sign = np.where(pos_i[order] < pos_j[order], 1.0, -1.0)
    return order, sign


def write_preprocessor(mesh, directory, geo_name: str, unit: str = "mm") -> dict[str, Path]:
    """Write our mesh as the preprocessor's ``-data-*.dat`` files (full precision).

    Facets are written in the preprocessor's slot order with its normal
    orientation (see the module docstring); each facet has its own three
    vertices in ``-data-facetsVertices.dat``. Material flag 0 (single phase).
    """
    L = _scale(unit)
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    f = preprocessor_files(d, geo_name)
    src = "// written by mldpm mesh_gen.ldpm_preprocessor from our mesh.h5"
    x = mesh.particles.coords / L
    np.savetxt(
        f["nodes"],
        x,
        fmt="%.17g",
        header=f"{src}\n// Node Data File\n// Data Structure:\n// X Y Z",
        comments="",
    )
    np.savetxt(
        f["tets"],
        mesh.tets.nodes,
        fmt="%d",
        header=f"{src}\n// Tetrahedra Data File\n// Data Structure:\n"
        "// Node 1 Node 2 Node 3 Node 4\n// Note: Node numbers are zero-indexed",
        comments="",
    )
    par = np.column_stack([np.arange(mesh.particles.n), x, mesh.particles.diameter / L])
    with open(f["particles"], "w") as fh:
        fh.write(f"# {src[3:]}\n# [n x y z d]\n# Note: Node numbers are zero-indexed\n\n")
        fh.write(f"# Number of Nodes: {mesh.particles.n}\n")
        fh.write(f"# Number of Aggregates: {int((mesh.particles.diameter > 0).sum())}\n")
        np.savetxt(fh, par, fmt=["%d", "%.17g", "%.17g", "%.17g", "%.17g"])

    order, sign = preprocessor_order(mesh)
    fc = mesh.facets
    n_vec = fc.normal[order] * sign[:, None]
    q = fc.m[order]
    s = np.cross(n_vec, q)
    vt = fc.vertices[order] / L
    # vertices ordered (T, F, E) or (T, E, F) so that the triangle's normal follows p
    tri_n = np.cross(vt[:, 2] - vt[:, 0], vt[:, 1] - vt[:, 0])
    flip = np.einsum("ij,ij->i", tri_n, n_vec) < 0
    tri = np.stack([vt[:, 0], vt[:, 2], vt[:, 1]], axis=1)
    tri[flip] = vt[flip]
    xi = x[mesh.facets.particles[order, 0]]
    xj = x[mesh.facets.particles[order, 1]]

    def pyramid(apex):
        return (
            np.abs(
                np.einsum(
                    "ij,ij->i", tri[:, 0] - apex, np.cross(tri[:, 1] - apex, tri[:, 2] - apex)
                )
            )
            / 6.0
        )

    vol = pyramid(xi) + pyramid(xj)
    nf = fc.n
    vid = np.arange(3 * nf).reshape(nf, 3)
    data = np.column_stack(
        [
            fc.tet[order],
            vid,
            vol,
            fc.projected_area[order] / L**2,
            fc.centroid[order] / L,
            n_vec,
            q,
            s,
            np.zeros(nf),
        ]
    )
    fmt = ["%d"] * 4 + ["%.17g"] * 14 + ["%d"]
    np.savetxt(
        f["facets"],
        data,
        fmt=fmt,
        comments="",
        header=f"{src}\n// Facet Data File\n// Data Structure:\n"
        "// Tet IDx IDy IDz Vol pArea cx cy cz px py pz qx qy qz sx sy sz mF\n"
        "// One line per facet, ordering is Tet 1 (Facet 1-12),...,Tet N "
        "(Facet 1-12)\n// Note: All indices are zero-indexed",
    )
    np.savetxt(
        f["facetsVertices"],
        tri.reshape(-1, 3),
        fmt="%.17g",
        comments="",
        header=f"{src}\n// Facet Vertex Data File\n// Data Structure:\n// X Y Z",
    )
    return f
