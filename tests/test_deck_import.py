"""Import of the paper's own Abaqus decks (Yin et al. 2024, Sec. 5) into our mesh.

What is checked, against what:

* 1DTerzaghi deck: 1,271 nodes, 627 aggregates, 5,710 tets (the counts its
  ``_particles.dat`` header and ``NumberOfUserElement`` state); the tet volumes
  sum to the prism 0.5 x 0.1 x 0.1 m^3. The box is polyhedral, so only
  floating-point summation error remains: rtol 1e-12.
* Every deck node set becomes a named boundary set with boundary faces, named
  by position as our generated prism's (the deck's LeftNodes at z = 500 mm,
  the loaded face, is our ``top``), and the face sets together cover the whole
  surface; the loaded face carries as many triangles as the deck's S3R
  pressure skin.
* Grassl's disk (RadialExpansion deck): rotated so that its axis (the deck's
  y) is our z; the inner (r = 0.1 m) and outer (r = 0.725 m) cylinders are
  recognised, the union of the four face sets is
  the whole surface, and the tet volume lies between the volumes of the
  inscribed polygonal prisms, bounded from the largest angle a boundary
  triangle subtends at the axis (derivation in the test). No tolerance: the
  bound is rigorous.
* Units: E0 = 21500 MPa -> 2.15e10 Pa exactly (rtol 1e-15, one multiplication),
  density 2.46e-9 tonne/mm^3 -> 2460 kg/m^3; every length, area, volume and
  modulus is checked against its SI scale so that a value left in mm or MPa
  (a factor 1e3..1e9 off) fails.

The decks are read where they are (``$MLDPM_DECKS``, default
``<repo>/../shared/external/mldpm-abaqus-benchmarks``); these tests skip,
saying why, when they are absent.
"""

import numpy as np
import pytest
from reference.paper_decks import paper_deck

from mesh_gen import decks
from mesh_gen.io import read_mesh, write_mesh


@pytest.fixture(scope="module")
def terzaghi():
    p = paper_deck("terzaghi")
    return decks.read_deck(p), decks.import_deck(p)


@pytest.fixture(scope="module")
def disk():
    p = paper_deck("radial_expansion")
    return decks.read_deck(p), decks.import_deck(p)


def test_terzaghi_counts_and_volume(terzaghi):
    deck, mesh = terzaghi
    assert mesh.particles.n == 1271
    assert int((mesh.particles.diameter > 0).sum()) == 627
    assert mesh.tets.n == 5710
    np.testing.assert_allclose(mesh.tets.volume.sum(), 0.5 * 0.1 * 0.1, rtol=1e-12)
    assert np.all(mesh.tets.volume > 0)
    # the tets are the deck's, node for node (orientation may be swapped)
    np.testing.assert_array_equal(np.sort(mesh.tets.nodes, axis=1), np.sort(deck.tets, axis=1))
    assert mesh.metadata["source"] == "abaqus-deck"


def test_terzaghi_every_deck_set_is_a_boundary_set(terzaghi):
    deck, mesh = terzaghi
    assert deck.set_names == {
        "top": "LeftNodes",
        "bottom": "RightNodes",
        "front": "BottomNodes",
        "back": "TopNodes",
        "left": "BackNodes",
        "right": "FrontNodes",
    }
    assert deck.axes == (0, 1, 2)
    assert set(decks.PRISM_SETS) <= set(mesh.face_sets)
    for name in decks.PRISM_SETS:
        # completion found nothing to add on the prism: the deck's sets are whole faces
        np.testing.assert_array_equal(mesh.node_sets[name], deck.deck_node_sets[name])
        assert deck.surfaces[name].startswith("plane")
        assert len(mesh.face_sets[name]) > 0
    covered = np.unique(np.concatenate([mesh.face_sets[n] for n in decks.PRISM_SETS]))
    np.testing.assert_array_equal(covered, np.arange(mesh.boundary_faces.n))
    # our convention: left/right x = 0/Lx, front/back y, bottom/top z = 0/Lz
    x = mesh.particles.coords
    for name, axis, at in (
        ("left", 0, 0.0),
        ("right", 0, 0.1),
        ("front", 1, 0.0),
        ("back", 1, 0.1),
        ("bottom", 2, 0.0),
        ("top", 2, 0.5),
    ):
        np.testing.assert_allclose(x[mesh.node_sets[name], axis], at, rtol=0, atol=1e-15)
    # the deck loads "LeftNodes" (z = 500 mm), our "top", through 68 S3R skin triangles
    assert deck.loaded_set == "top" and mesh.metadata["loaded_set"] == "top"
    assert len(mesh.face_sets["top"]) == 68
    np.testing.assert_allclose(
        mesh.boundary_faces.area[mesh.face_sets["top"]].sum(), 0.01, rtol=1e-12
    )
    # flow deck: the drained (p = 1 MPa) face is the same set; the base is fixed in all dofs
    assert deck.flow.pressure_bcs == [("top", pytest.approx(1.0e6))]
    assert [d for s, d, _ in deck.fixed_dofs if s == "bottom"] == [1, 2, 3, 4, 5, 6]
    assert [d for s, d, _ in deck.fixed_dofs if s == "top"] == [1, 2, 4, 5, 6]


@pytest.mark.slow
def test_disk_inner_outer_recognised_and_volume_bound(disk):
    deck, mesh = disk
    assert {"inner", "outer", "top", "bottom"} <= set(mesh.face_sets)
    assert deck.set_names["inner"] == "InnerNodes_LDPM"
    assert deck.axes == (2, 0, 1)  # deck y -> our z
    assert deck.surfaces["inner"].startswith("cylinder r = 0.1 m about the z axis")
    assert deck.surfaces["outer"].startswith("cylinder r = 0.725 m about the z axis")
    assert deck.surfaces["bottom"] == "plane z = 0 m"
    assert deck.surfaces["top"] == "plane z = 0.1 m"
    x = mesh.particles.coords
    r = np.hypot(x[:, 0], x[:, 1])
    # the axial faces are held axially (deck dof 2 -> our dof 3) with the rotations
    assert [d for s, d, _ in deck.fixed_dofs if s == "top"] == [3, 4, 5, 6]
    np.testing.assert_allclose(r[mesh.node_sets["inner"]], 0.1, rtol=1e-12)
    np.testing.assert_allclose(r[mesh.node_sets["outer"]], 0.725, rtol=1e-12)
    # the deck's own sets are subsets of the recognised surfaces
    assert np.isin(deck.deck_node_sets["inner"], mesh.node_sets["inner"]).all()
    assert np.isin(deck.deck_node_sets["outer"], mesh.node_sets["outer"]).all()
    # the pressure skin (S3R, 122 triangles) sits on exactly the inner face set
    assert deck.loaded_set == "inner"
    assert len(mesh.face_sets["inner"]) == 122
    covered = np.unique(np.concatenate([mesh.face_sets[n] for n in decks.DISK_SETS]))
    np.testing.assert_array_equal(covered, np.arange(mesh.boundary_faces.n))

    ri, ro, d = 0.1, 0.725, 0.1
    lower, upper = _polygonal_bounds(mesh, ri, ro, d)
    v = mesh.tets.volume.sum()
    assert lower <= v <= upper, (lower, v, upper)
    # and the bound is tight enough to mean something (0.5 % of the annulus)
    assert (upper - lower) < 5e-3 * np.pi * (ro**2 - ri**2) * d


@pytest.fixture(scope="module")
def fracture():
    p = paper_deck("hydrofrac")
    return decks.read_deck(p, tets="delaunay"), decks.import_deck(p, tets="delaunay")


def _polygonal_bounds(mesh, ri, ro, d):
    """(lower, upper) volume of the annulus between inscribed polygonal prisms.

    A boundary triangle with vertices on the cylinder r = R spanning the angle
    theta about the axis stays at r >= R cos(theta/2); so the solid contains
    r in [r_i, r_o cos(th_o/2)] and lies inside r in [r_i cos(th_i/2), r_o]."""
    x = mesh.particles.coords

    def span(name):
        th = np.arctan2(x[:, 1], x[:, 0])[mesh.boundary_faces.nodes[mesh.face_sets[name]]]
        dth = np.abs(np.angle(np.exp(1j * (th[:, :, None] - th[:, None, :]))))
        return dth.max()

    lower = np.pi * ((ro * np.cos(span("outer") / 2)) ** 2 - ri**2) * d
    upper = np.pi * (ro**2 - (ri * np.cos(span("inner") / 2)) ** 2) * d
    return lower, upper


@pytest.mark.slow
def test_fracture_deck_fragment_tetrahedralized(fracture):
    """The HydraulicFracturing .inp has no tets or sets (a fragment, see
    test_deck_errors): with tets = "delaunay" its 5,367 particles are
    tetrahedralized as a generated mesh is, the sets found from the geometry:
    the same inner/outer node counts (77/523) as the RadialExpansion deck's own
    sets; the volume within the polygonal bound (rigorous, no tolerance)."""
    deck, mesh = fracture
    assert deck.tets_source == "delaunay" and mesh.metadata["tets_source"] == "delaunay"
    assert mesh.particles.n == 5367 and deck.n_aggregates == 2426
    assert {"inner", "outer", "top", "bottom"} == set(mesh.face_sets)
    assert deck.surfaces["inner"].startswith("cylinder r = 0.1 m about the z axis")
    assert deck.surfaces["outer"].startswith("cylinder r = 0.725 m about the z axis")
    assert (len(deck.node_sets["inner"]), len(deck.node_sets["outer"])) == (77, 523)
    covered = np.unique(np.concatenate([mesh.face_sets[n] for n in decks.DISK_SETS]))
    np.testing.assert_array_equal(covered, np.arange(mesh.boundary_faces.n))
    assert mesh.metadata["unassigned_boundary_faces"] == 0
    lower, upper = _polygonal_bounds(mesh, 0.1, 0.725, 0.1)
    assert lower <= mesh.tets.volume.sum() <= upper
    c = mesh.tets.tet_point  # no tet point in the hole
    assert np.hypot(c[:, 0], c[:, 1]).min() > 0.09
    # the fragment's parameter block is read: Table 3's fracture E0 and sigma_t
    assert deck.material["E0"] == pytest.approx(4.648e10, rel=1e-15)
    assert deck.material["sigma_t"] == pytest.approx(2.1e6, rel=1e-12)
    assert deck.dt is None and len(deck.exchange_times) == 198


def test_units_si(terzaghi, disk):
    deck, mesh = terzaghi
    m = deck.material
    assert m["E0"] == pytest.approx(2.15e10, rel=1e-15)
    assert m["rho_s"] == pytest.approx(2460.0, rel=1e-12)
    assert m["sigma_t"] == pytest.approx(2.65e6, rel=1e-12)
    assert m["sigma_c0"] == pytest.approx(1.0e8, rel=1e-12)
    assert m["sigma_N0"] == pytest.approx(6.0e8, rel=1e-12)
    assert m["l_t"] == pytest.approx(0.2, rel=1e-12)
    assert m["k_time"] == pytest.approx(17.28e6, rel=1e-12)
    assert m["b"] == 0.5
    f = deck.flow.properties
    assert f["rho_f"] == pytest.approx(1000.0, rel=1e-12)
    assert f["mu_f"] == pytest.approx(8.9e-4, rel=1e-12)
    assert f["K_f"] == pytest.approx(2.15e9, rel=1e-12)
    assert f["kappa_0"] == pytest.approx(1.97e-20, rel=1e-12)
    assert f["M_b"] == pytest.approx(6.1728e10, rel=1e-12)
    assert deck.skin_elastic[0] == pytest.approx(1.45e10)
    # lengths in metres: a value left in mm is 1000x too large
    for mesh_ in (mesh, disk[1]):
        ext = np.ptp(mesh_.particles.coords, axis=0)
        assert ext.max() <= 1.5 and ext.min() >= 0.05, ext
        assert mesh_.particles.diameter.max() < 0.05
        assert mesh_.facets.edge_length.max() < 0.2
        assert mesh_.facets.area.max() < 1e-3
        assert mesh_.boundary_faces.area.sum() < 10.0
        assert mesh_.flow.length.max() < 0.2
        assert mesh_.tets.volume.sum() < 1.0
    # moduli and strengths in Pa: a value left in MPa is 1e6x too small
    for deck_ in (deck, disk[0]):
        for key, _fac, unit in decks.LDPM_PARAMETERS.values():
            val = deck_.material.get(key)
            if val is None or val == 0 or unit != "Pa":
                continue
            assert 1e5 <= val <= 1e12, (key, val)
        assert deck_.dt < deck_.t_sim <= 1.0
    assert disk[0].surface_pressure == pytest.approx(5.0e7)


def test_mesh_file_round_trip(terzaghi, tmp_path):
    _, mesh = terzaghi
    back = read_mesh(write_mesh(mesh, tmp_path / "mesh.h5"))
    assert back.fingerprint == mesh.fingerprint
    assert back.counts == mesh.counts
    for k in decks.PRISM_SETS:
        np.testing.assert_array_equal(back.face_sets[k], mesh.face_sets[k])


def test_schedule_values(terzaghi, disk):
    deck, _ = terzaghi
    assert deck.dt == pytest.approx(5.0e-7) and deck.t_sim == pytest.approx(2.5e-2)
    t = deck.exchange_times
    assert len(t) == 198
    # the exchange times are flow (physical) times: 198 interior points of [0, 864000 s]
    np.testing.assert_allclose(t, np.linspace(0.0, 864000.0, 200)[1:-1], rtol=1e-10)
    assert deck.flow.dt == pytest.approx(864.0) and deck.flow.period == pytest.approx(4.32e5)
    dd, _ = disk
    assert len(dd.exchange_times) == 198
    np.testing.assert_allclose(dd.exchange_times, np.linspace(0.0, 450000.0, 200)[1:-1], rtol=1e-7)
    assert dd.material["k_time"] == pytest.approx(9.0e6)
