"""Invariants of the facet system, the cells and the flow lattice (mesh_from_nodes).

What is checked, on a coarse prism mesh (d = 20..40 mm) and on small hand-made inputs:

* 12 facets per tet, each (tet, edge, face) pair exactly once, vertices
  (tet point, edge point, face point) as documented;
* the four particle sub-volumes of every tet sum to its volume, the cells sum to the
  domain, and every interior cell is closed (sum of area x outward normal = 0);
* cell first and second moments agree with the closed-form moments of the tets
  (summed over the domain, shifted to a common origin);
* one flow element per interior face plus one per boundary face; l1 + l2 = l;
  A = |n.e| A0; V1 + V2 summed with the boundary layers gives the total volume;
  the side facets contain the shared face point and their l_fj agree across sides;
* equal radii give centroids (the LDPM construction's exact case); very unequal
  radii trigger the clamp and keep every sub-volume positive; flat tets are dropped,
  nodes left without a tet are removed, negative orientation is fixed.

Tolerances: quantities that are sums of exactly decomposed volumes are compared at
rtol 1e-12 (a few thousand additions of float64, each exact to ~1e-16 relative);
closure vectors at 1e-12 of the mean facet area times its length scale.
"""

import numpy as np
import pytest
from reference.cases import prism_mesh_toml

from mesh_gen import build_mesh, mesh_from_nodes
from mesh_gen.tessellation import EDGES, FACES, FACET_EDGE, FACET_FACE, signed_tet_volume
from mldpm_case import Case

COARSE = prism_mesh_toml((0.3, 0.12, 0.1), seed=11, d_min=0.02, d_max=0.04, volume_fraction=0.6)


@pytest.fixture(scope="module")
def mesh():
    return build_mesh(Case.from_text(COARSE))


def _vol4(p0, p1, p2, p3):
    return np.einsum("ni,ni->n", p1 - p0, np.cross(p2 - p0, p3 - p0)) / 6.0


def test_twelve_facets_per_tet_each_once(mesh):
    f, t = mesh.facets, mesh.tets
    assert f.n == 12 * t.n
    np.testing.assert_array_equal(f.tet, np.repeat(np.arange(t.n), 12))
    # facet 12 t + j joins the nodes of local edge FACET_EDGE[j] and lies on face FACET_FACE[j]
    j = np.tile(np.arange(12), t.n)
    ends = EDGES[FACET_EDGE[j]]
    np.testing.assert_array_equal(f.particles[:, 0], t.nodes[f.tet, ends[:, 0]])
    np.testing.assert_array_equal(f.particles[:, 1], t.nodes[f.tet, ends[:, 1]])
    pairs = set(zip(FACET_EDGE.tolist(), FACET_FACE.tolist(), strict=True))
    assert len(pairs) == 12
    for e, k in pairs:  # the face must contain the edge
        assert set(EDGES[e].tolist()) <= set(FACES[k].tolist())
    np.testing.assert_allclose(f.vertices[:, 0], t.tet_point[f.tet], rtol=0, atol=0)
    x = mesh.particles.coords
    e_dir = x[f.particles[:, 1]] - x[f.particles[:, 0]]
    np.testing.assert_allclose(np.linalg.norm(e_dir, axis=1), f.edge_length, rtol=1e-14)
    np.testing.assert_allclose(f.normal, e_dir / f.edge_length[:, None], atol=1e-14)


def test_facet_frames_and_projected_area(mesh):
    f = mesh.facets
    for a, b in ((f.normal, f.m), (f.normal, f.l), (f.m, f.l)):
        np.testing.assert_allclose(np.einsum("ni,ni->n", a, b), 0.0, atol=1e-14)
    np.testing.assert_allclose(np.cross(f.normal, f.m), f.l, atol=1e-14)
    assert np.all(np.einsum("ni,ni->n", f.plane_normal, f.normal) > 0.0)
    v = f.vertices
    area = 0.5 * np.linalg.norm(np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]), axis=1)
    np.testing.assert_allclose(f.area, area, rtol=1e-12)
    # projected area = area of the facet's projection onto the plane orthogonal to n
    proj = v - np.einsum("nki,ni->nk", v, f.normal)[:, :, None] * f.normal[:, None, :]
    parea = 0.5 * np.linalg.norm(np.cross(proj[:, 1] - proj[:, 0], proj[:, 2] - proj[:, 0]), axis=1)
    np.testing.assert_allclose(f.projected_area, parea, rtol=1e-9, atol=1e-12 * f.area.mean())
    assert np.all(f.area > 0.0)


def test_sub_volumes_sum_to_tet_volume(mesh):
    f, x = mesh.facets, mesh.particles.coords
    v = f.vertices
    sub = np.zeros((mesh.tets.n, 4))
    for side in (0, 1):
        owner = f.particles[:, side]
        sv = _vol4(x[owner], v[:, 0], v[:, 1], v[:, 2])
        assert np.all(np.abs(sv) > 0.0)
        local = np.argmax(mesh.tets.nodes[f.tet] == owner[:, None], axis=1)
        np.add.at(sub, (f.tet, local), np.abs(sv))
    assert np.all(sub > 0.0)
    np.testing.assert_allclose(sub.sum(axis=1), mesh.tets.volume, rtol=1e-12)
    np.testing.assert_allclose(mesh.particles.cell_volume.sum(), mesh.tets.volume.sum(), rtol=1e-12)


def test_interior_cells_closed(mesh):
    f, n = mesh.facets, mesh.particles.n
    an = f.area[:, None] * f.plane_normal  # outward for particle I, inward for J
    closure = np.zeros((n, 3))
    np.add.at(closure, f.particles[:, 0], an)
    np.add.at(closure, f.particles[:, 1], -an)
    on_surface = np.zeros(n, dtype=bool)
    on_surface[mesh.boundary_faces.nodes.ravel()] = True
    interior = ~on_surface
    assert interior.sum() > 50
    scale = f.area.mean()
    assert np.abs(closure[interior]).max() < 1e-12 * scale
    # boundary cells are open: they are closed by their part of the surface
    assert np.abs(closure[on_surface]).max() > 1e-3 * scale


def test_cell_moments_match_tets(mesh):
    p, t = mesh.particles, mesh.tets
    x = p.coords[t.nodes]
    first_tets = (t.volume[:, None] * x.mean(axis=1)).sum(axis=0)
    first_cells = (p.cell_volume[:, None] * (p.coords + p.cell_centroid_offset)).sum(axis=0)
    np.testing.assert_allclose(first_cells, first_tets, rtol=1e-12)
    s = x.sum(axis=1)
    second_tets = (
        t.volume[:, None, None]
        / 20.0
        * (np.einsum("nki,nkj->nij", x, x) + s[:, :, None] * s[:, None, :])
    ).sum(0)
    m1 = p.cell_volume[:, None] * p.cell_centroid_offset
    shifted = (
        p.cell_second_moment
        + m1[:, :, None] * p.coords[:, None, :]
        + p.coords[:, :, None] * m1[:, None, :]
        + p.cell_volume[:, None, None] * p.coords[:, :, None] * p.coords[:, None, :]
    )
    np.testing.assert_allclose(
        shifted.sum(axis=0), second_tets, rtol=1e-11, atol=1e-14 * np.abs(second_tets).max()
    )
    # each cell's second moment about its node is symmetric positive definite
    assert np.all(np.linalg.eigvalsh(p.cell_second_moment) > 0.0)


def test_flow_lattice_counts_and_volumes(mesh):
    fl, t, b = mesh.flow, mesh.tets, mesh.boundary_faces
    n_faces = (4 * t.n + b.n) // 2  # each interior face is seen twice, each boundary face once
    n_interior = n_faces - b.n
    assert fl.n_elements == n_interior + b.n
    assert fl.n_nodes == t.n + b.n
    inner = fl.boundary_face < 0
    assert inner.sum() == n_interior
    np.testing.assert_array_equal(fl.boundary_face[~inner], np.arange(b.n))
    np.testing.assert_allclose(fl.volume.sum(), t.volume.sum(), rtol=1e-12)
    np.testing.assert_allclose(fl.half_length.sum(axis=1), fl.length, rtol=1e-12)
    cos = np.einsum("ni,ni->n", fl.face_normal, fl.direction)
    assert np.all(cos > 0.0)
    np.testing.assert_allclose(fl.area, cos * fl.face_area, rtol=1e-12)
    np.testing.assert_allclose(fl.volume, fl.area[:, None] * fl.half_length / 3.0, rtol=1e-12)
    n0, n1 = fl.node_coords[fl.nodes[:, 0]], fl.node_coords[fl.nodes[:, 1]]
    np.testing.assert_allclose(
        n1 - n0, fl.length[:, None] * fl.direction, atol=1e-12 * fl.length.max()
    )
    assert np.all(fl.g >= 0.0) and np.all(fl.g <= 1.0)
    # boundary layers: V2 = 0, no side-2 facets, e = outward normal, node 1 on the face
    assert np.all(fl.volume[~inner, 1] == 0.0) and np.all(fl.facets[~inner, 1] == -1)
    np.testing.assert_allclose(fl.direction[~inner], b.normal, atol=1e-14)
    foot = fl.node_coords[fl.nodes[~inner, 1]]
    dist = np.einsum("ni,ni->n", foot - b.centroid, b.normal)
    np.testing.assert_allclose(dist, 0.0, atol=1e-14)


def test_sub_parallel_facets(mesh):
    fl, f = mesh.flow, mesh.facets
    inner = fl.boundary_face < 0
    for side in (0, 1):
        rows = inner if side == 1 else slice(None)
        ids = fl.facets[rows, side]
        tets = fl.nodes[rows, side]
        assert np.all(f.tet[ids] == tets[:, None])
        # the three facets share one face point: the point of the shared face
        fp = f.vertices[ids, 2]
        np.testing.assert_allclose(fp, fp[:, :1].repeat(3, axis=1), rtol=0, atol=1e-15)
        np.testing.assert_allclose(
            fl.facet_length[rows, side], np.linalg.norm(f.vertices[ids, 1] - fp, axis=2), rtol=1e-14
        )
    # facet j on either side belongs to the same edge, so l_fj agree across sides
    a, b = fl.facets[inner, 0], fl.facets[inner, 1]
    np.testing.assert_array_equal(np.sort(f.particles[a], axis=2), np.sort(f.particles[b], axis=2))
    np.testing.assert_allclose(fl.facet_length[inner, 0], fl.facet_length[inner, 1], rtol=1e-14)
    # the face point lies on the shared face (its plane through the face's first node)
    fp = f.vertices[a[:, 0], 2]
    ref = mesh.particles.coords[f.particles[a[:, 0], 0]]
    np.testing.assert_allclose(
        np.einsum("ni,ni->n", fp - ref, fl.face_normal[inner]), 0.0, atol=1e-14
    )


def test_equal_radii_give_centroids():
    """With equal radii the edge points are midpoints, the face lines are the
    medians (concurrent at the centroid) and the tet point is the tet centroid."""
    rng = np.random.default_rng(4)
    x = rng.random((40, 3))
    mesh = mesh_from_nodes(x, np.zeros(40))
    tx = mesh.particles.coords[mesh.tets.nodes]
    np.testing.assert_allclose(mesh.tets.tet_point, tx.mean(axis=1), atol=1e-13)
    np.testing.assert_allclose(
        mesh.facets.vertices[:, 1],
        0.5
        * (
            mesh.particles.coords[mesh.facets.particles[:, 0]]
            + mesh.particles.coords[mesh.facets.particles[:, 1]]
        ),
        atol=1e-15,
    )
    assert mesh.metadata["clamped"] == {"face_points": 0, "tet_points": 0}


def test_single_tet_unequal_radii_clamped_and_positive():
    x = np.array([[0.0, 0, 0], [1.0, 0, 0], [0.0, 1, 0], [0.0, 0, 1]])
    d = np.array([1.8, 0.0, 0.0, 0.0])  # a huge particle at node 0 pushes every point away
    mesh = mesh_from_nodes(x, d)
    assert mesh.tets.n == 1 and mesh.facets.n == 12
    assert sum(mesh.metadata["clamped"].values()) > 0
    np.testing.assert_allclose(mesh.particles.cell_volume.sum(), 1.0 / 6.0, rtol=1e-13)
    assert np.all(mesh.particles.cell_volume > 0.0)
    assert np.all(mesh.facets.area > 0.0)
    assert np.all(np.isfinite(mesh.flow.half_length))
    # node 0's cell takes most of the tet
    assert mesh.particles.cell_volume[0] > 0.5 / 6.0


def test_flat_tets_dropped_nodes_compacted_orientation_fixed():
    # a unit cube's corners plus its centre: 4 coplanar corners form no tet of volume
    cube = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)], float)
    pts = np.vstack([cube, [[0.5, 0.5, 0.5]], [[5.0, 5.0, 5.0]]])  # last node unused
    tets = np.array(
        [
            [8, 0, 1, 3],
            [8, 0, 3, 2],
            [8, 4, 7, 5],
            [8, 4, 6, 7],
            [8, 0, 5, 1],
            [8, 0, 4, 5],
            [8, 2, 3, 7],
            [8, 2, 7, 6],
            [8, 0, 2, 6],
            [8, 0, 6, 4],
            [8, 1, 7, 3],
            [8, 1, 5, 7],
            [0, 1, 3, 2],
        ]
    )  # the last one is flat
    mesh = mesh_from_nodes(pts, np.zeros(10), tets=tets, node_sets={"z0": [0, 2, 4, 6, 9]})
    assert mesh.metadata["dropped_tets"] == 1
    assert mesh.metadata["dropped_nodes"] == 1
    assert mesh.particles.n == 9 and mesh.tets.n == 12
    assert np.all(mesh.tets.volume > 0.0)
    np.testing.assert_allclose(
        signed_tet_volume(mesh.particles.coords[mesh.tets.nodes]), mesh.tets.volume, rtol=1e-14
    )
    np.testing.assert_allclose(mesh.tets.volume.sum(), 1.0, rtol=1e-14)
    np.testing.assert_array_equal(mesh.node_sets["z0"], [0, 2, 4, 6])
    assert mesh.face_sets["z0"].size == 2
    np.testing.assert_allclose(
        mesh.boundary_faces.normal[mesh.face_sets["z0"]], [[0.0, 0, -1.0]] * 2, atol=1e-15
    )
    assert mesh.boundary_faces.n == 12


def test_near_sliver_stays_finite():
    """A nearly flat interior tet (four nodes 1e-7 off a plane) gives finite, positive
    geometry everywhere: no NaN or zero division reaches a solver."""
    rng = np.random.default_rng(0)
    base = np.array([[0.4, 0.4, 0.5], [0.6, 0.4, 0.5], [0.4, 0.6, 0.5], [0.6, 0.6, 0.5 + 1e-7]])
    pts = np.vstack(
        [base, rng.random((30, 3)) * [1, 1, 0.3], rng.random((30, 3)) * [1, 1, 0.3] + [0, 0, 0.7]]
    )
    mesh = mesh_from_nodes(pts, np.full(pts.shape[0], 0.01))
    assert mesh.tets.volume.min() / mesh.tets.volume.mean() < 1e-4  # the sliver is there
    for arr in (
        mesh.flow.length,
        mesh.flow.face_area,
        mesh.facets.area,
        mesh.particles.cell_volume,
        mesh.flow.facet_length[mesh.flow.facets >= 0],
    ):
        assert np.all(np.isfinite(arr)) and np.all(arr > 0.0)
    np.testing.assert_allclose(mesh.flow.volume.sum(), mesh.tets.volume.sum(), rtol=1e-12)


def test_bad_input_rejected():
    with pytest.raises(ValueError, match="coords must be"):
        mesh_from_nodes(np.zeros((5, 2)), np.zeros(5))
    with pytest.raises(ValueError, match=">= 0"):
        mesh_from_nodes(np.random.default_rng(0).random((6, 3)), -np.ones(6))
    with pytest.raises(ValueError, match="outside"):
        mesh_from_nodes(np.random.default_rng(0).random((6, 3)), np.zeros(6), tets=[[0, 1, 2, 9]])
