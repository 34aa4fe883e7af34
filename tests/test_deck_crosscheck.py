"""Our facet system and flow lattice, built from a deck's particles and tets,
against the deck's own geometry files (docs/interop.md, "Cross-check").

* ``*_facetMP.dat``: 12 facets per tet, one flow node per tet -> our facet
  count equals 12 x the deck's tets exactly.
* ``*-edgeEle.inp`` (1DTerzaghi only): its U1 elements are tet-tet (one per
  interior face), tet-face (one per boundary face) and face-ghost (a second
  boundary-layer element out to a node 5 mm outside the surface, which our
  lattice does not have). The first two must equal our interior and
  boundary-layer elements, pair for pair; the ghosts are the whole difference.
  Tet points and boundary nodes are placed by different constructions: we
  bound the tet-point distance by 5 mm (half the smallest aggregate, 10 mm;
  measured 2.8 mm) and the boundary-node distance by 10 mm (measured 6.7 mm:
  the face node's construction differs more), which flags a wrong node
  pairing (tets are ~20 mm apart) without asserting the constructions agree.
* ``*_faceFacets.dat``: its sub-triangles tile the same surface, so the
  areas agree (prism: polyhedral, rtol 1e-12; disk: both inscribed
  polygonal cylinders, rtol 1e-4), but its triangles are those of the
  specimen's surface mesh, with their own vertex numbering (677 vertices for
  the prism, 2,864 for the disk): most vertices are not LDPM nodes (by
  coordinate), so the count differs and no triangle is shared. The test pins
  that finding so a change in it is noticed.
"""

import numpy as np
import pytest
from reference.paper_decks import paper_deck

from mesh_gen import decks

# reads and builds the paper's full decks: out of the fast tier
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def terzaghi():
    p = paper_deck("terzaghi")
    deck = decks.read_deck(p)
    return decks.cross_check(deck, decks.import_deck(p))


@pytest.fixture(scope="module")
def disk():
    p = paper_deck("radial_expansion")
    deck = decks.read_deck(p)
    return decks.cross_check(deck, decks.import_deck(p))


@pytest.mark.slow
def test_facet_counts(terzaghi, disk):
    for cc, n_tets in ((terzaghi, 5710), (disk, 24094)):
        assert cc["facets"]["ours"] == cc["facets"]["deck"] == 12 * n_tets
        assert cc["facets"]["facet_mp_one_node_per_tet"]


def test_flow_elements_against_u1(terzaghi):
    f = terzaghi["flow"]
    assert f["deck_u1_total"] == 13532
    assert f["ours_interior"] == f["deck_tet_tet"] == f["common_tet_pairs"] == 10716
    assert f["ours_boundary_layer"] == f["deck_tet_face"] == 1408
    # the whole difference is the deck's ghost layer: one element and one node per boundary face
    assert f["deck_u1_total"] - f["ours_total"] == f["deck_face_ghost"] == 1408
    assert f["deck_flow_nodes"] - f["ours_flow_nodes"] == 1408
    assert f["face_node_same_tet"] == 1.0
    assert f["tet_point_distance_max"] < 5e-3
    assert f["face_node_distance_max"] < 1e-2


def test_boundary_triangles_against_face_facets(terzaghi, disk):
    b = terzaghi["boundary"]
    np.testing.assert_allclose(b["ours_area"], 0.22, rtol=1e-12)
    np.testing.assert_allclose(b["deck_area"], 0.22, rtol=1e-12)
    assert (b["ours"], b["deck_faces"]) == (1408, 1350)
    assert b["common_triangles"] == 0
    assert b["deck_lines_whose_node_is_a_deck_node"] < 0.5
    assert b["deck_surface_vertices"] == 677 and b["deck_vertices_at_a_node"] < 0.5
    assert b["deck_vertex_node_distance_max"] > 5e-3  # > 5 mm off: not an LDPM node
    d = disk["boundary"]
    np.testing.assert_allclose(d["deck_area"], d["ours_area"], rtol=1e-4)
    assert (d["ours"], d["deck_faces"]) == (6368, 5728)
    assert d["deck_surface_vertices"] == 2864 and d["deck_vertices_at_a_node"] < 0.5
    assert d["common_triangles"] == 0
