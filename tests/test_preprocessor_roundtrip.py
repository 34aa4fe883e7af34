"""A mesh travels both ways through the LDPM preprocessor's ``-data-*.dat`` files.

* Round trip: our mesh -> files -> our mesh, written in metres, gives the same
  fingerprint (node coordinates, diameters, tets bit for bit: 17 significant
  digits) and so the same facets (rtol 0). Written in the workbench's mm,
  the scaling x / 1e-3 * 1e-3 may move the last bit: coordinates rtol 1e-15,
  facets rebuilt from them rtol 1e-13; counts, tets and lattice identical.
* The exported facet file follows the preprocessor's conventions (docs/interop.md):
  slot k of a tet lies on edge (EDGE_A[k], EDGE_B[k]); its ``p`` is the unit
  vector along that edge; the first facet of an edge lies on the face holding
  the higher of the two other nodes; the vertex triangle turns with ``p``;
  ``q``, ``s`` complete an orthonormal frame; and the 24 pyramids ``Vol`` of a
  tet's facets fill the tet (LDPM's 24 sub-tetrahedra): sum = tet volume,
  rtol 1e-12 (summation round-off only).
* Reading does not depend on our writer: a one-tet file set written by hand in
  the preprocessor's own layout (``//`` headers, zero-based ids, mm) imports.
* Malformed files stop with file:line and what was expected.
"""

import numpy as np
import pytest
from reference.cases import prism_mesh_toml
from reference.paper_decks import paper_deck

import mesh_gen
from mesh_gen import decks
from mesh_gen import ldpm_preprocessor as lp
from mesh_gen.decks import DeckError
from mldpm_case import Case

COARSE = prism_mesh_toml((0.2, 0.1, 0.1), seed=5, d_min=0.02, d_max=0.04)


@pytest.fixture(scope="module")
def mesh():
    return mesh_gen.build_mesh(Case.from_text(COARSE))


@pytest.fixture(scope="module")
def exported(mesh, tmp_path_factory):
    d = tmp_path_factory.mktemp("pre")
    lp.write_preprocessor(mesh, d, "LDPMgeo000")
    return d


def test_round_trip(mesh, exported, tmp_path):
    # in metres the numbers are written and read back bit for bit
    lp.write_preprocessor(mesh, tmp_path, "inm", unit="m")
    exact = lp.read_preprocessor(tmp_path, "inm", unit="m")
    assert exact.fingerprint == mesh.fingerprint
    # in the workbench's mm, x / 1e-3 * 1e-3 may move the last bit: rtol 4 ulp
    back = lp.read_preprocessor(exported, "LDPMgeo000")
    np.testing.assert_allclose(back.particles.coords, mesh.particles.coords, rtol=1e-15, atol=0)
    assert back.counts == mesh.counts
    np.testing.assert_array_equal(back.tets.nodes, mesh.tets.nodes)
    np.testing.assert_array_equal(back.particles.diameter, mesh.particles.diameter)
    np.testing.assert_array_equal(exact.facets.centroid, mesh.facets.centroid)
    np.testing.assert_allclose(back.facets.centroid, mesh.facets.centroid, rtol=1e-13)
    np.testing.assert_array_equal(back.flow.nodes, mesh.flow.nodes)
    assert back.metadata["source"] == "ldpm-preprocessor"


def test_exported_facets_follow_preprocessor_conventions(mesh, exported):
    f = lp.read_facets(exported, "LDPMgeo000")
    n_t = mesh.tets.n
    assert len(f["tet"]) == 12 * n_t
    np.testing.assert_array_equal(f["tet"], np.repeat(np.arange(n_t), 12))
    x = mesh.particles.coords
    tn = mesh.tets.nodes
    k = np.tile(np.arange(12), n_t)
    t = f["tet"]
    xa, xb = x[tn[t, lp.EDGE_A[k]]], x[tn[t, lp.EDGE_B[k]]]
    p = (xb - xa) / np.linalg.norm(xb - xa, axis=1)[:, None]
    np.testing.assert_allclose(f["normal"], p, rtol=0, atol=1e-12)
    # q, s orthonormal, s = p x q
    np.testing.assert_allclose(np.einsum("ij,ij->i", f["q"], p), 0, atol=1e-12)
    np.testing.assert_allclose(f["s"], np.cross(p, f["q"]), atol=1e-12)
    # triangle turns with p
    v = f["vertices"]
    tri_n = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    assert np.all(np.einsum("ij,ij->i", tri_n, p) > 0)
    # the face point (not the tet point, not on the edge) is coplanar with the expected face
    others = np.array(
        [
            [q for q in range(4) if q not in (a, b)]
            for a, b in zip(lp.EDGE_A, lp.EDGE_B, strict=True)
        ]
    )
    face_node = np.where(k % 2 == 0, others[k, 1], others[k, 0])
    xf = x[tn[t, face_node]]
    order, _ = lp.preprocessor_order(mesh)
    fp = mesh.facets.vertices[order, 2]
    coplanar = np.abs(np.einsum("ij,ij->i", np.cross(xb - xa, xf - xa), fp - xa))
    scale = np.linalg.norm(xb - xa, axis=1) ** 3
    assert np.all(coplanar <= 1e-9 * scale)
    # the 24 pyramids fill each tet
    np.testing.assert_allclose(
        f["volume"].reshape(n_t, 12).sum(axis=1), mesh.tets.volume, rtol=1e-12
    )
    np.testing.assert_allclose(f["centroid"], mesh.facets.centroid[order], rtol=0, atol=1e-15)
    np.testing.assert_allclose(f["projected_area"], mesh.facets.projected_area[order], rtol=1e-12)


HAND_NODES = """// Node Data File
// Data Structure:
// X Y Z
0 0 0
30 0 0
0 30 0
0 0 30
"""
HAND_TETS = """// Tetrahedra Data File
// Note: Node numbers are zero-indexed
0 1 2 3
"""
HAND_PARTICLES = """# Particle Data Generated with LDPM Mesh Generation Tool
# [n x y z d]
# Note: Node numbers are zero-indexed

# Number of Nodes: 4
# Number of Aggregates: 4
0 0 0 0 12
1 30 0 0 10
2 0 30 0 10
3 0 0 30 10
"""


def _hand(tmp_path, tets=HAND_TETS, particles=HAND_PARTICLES):
    (tmp_path / "g-data-nodes.dat").write_text(HAND_NODES)
    (tmp_path / "g-data-tets.dat").write_text(tets)
    (tmp_path / "g-data-particles.dat").write_text(particles)
    return tmp_path


def test_reads_hand_written_files(tmp_path):
    m = lp.read_preprocessor(_hand(tmp_path), "g", unit="mm")
    assert m.counts["tets"] == 1 and m.counts["facets"] == 12
    np.testing.assert_allclose(m.tets.volume.sum(), 0.03**3 / 6, rtol=1e-12)
    np.testing.assert_allclose(m.particles.diameter, [0.012, 0.01, 0.01, 0.01], rtol=1e-15)


def test_malformed_files(tmp_path):
    _hand(tmp_path, tets=HAND_TETS.replace("0 1 2 3", "0 1 2"))
    with pytest.raises(DeckError) as e:
        lp.read_preprocessor(tmp_path, "g")
    assert f"{tmp_path / 'g-data-tets.dat'}:3:" in str(e.value)
    assert "'n1 n2 n3 n4'" in str(e.value)
    _hand(tmp_path, tets=HAND_TETS.replace("0 1 2 3", "0 1 2 4"))
    with pytest.raises(DeckError, match=r"g-data-tets.dat:3: expected node ids in 0..3"):
        lp.read_preprocessor(tmp_path, "g")
    _hand(tmp_path, particles=HAND_PARTICLES.replace("2 0 30 0 10", "2 0 31 0 10"))
    with pytest.raises(DeckError, match=r"g-data-particles.dat:9: expected particle 2 at node 2"):
        lp.read_preprocessor(tmp_path, "g")


@pytest.mark.slow
def test_paper_deck_travels_through_preprocessor_files(tmp_path):
    p = paper_deck("terzaghi")
    m = decks.import_deck(p)
    lp.write_preprocessor(m, tmp_path, "prism_100mmx500mm")
    back = lp.read_preprocessor(tmp_path, "prism_100mmx500mm", node_sets=m.node_sets)
    assert back.fingerprint == m.fingerprint
    assert back.counts == {**m.counts}
    assert {k: len(v) for k, v in back.face_sets.items()} == {
        k: len(v) for k, v in m.face_sets.items()
    }
