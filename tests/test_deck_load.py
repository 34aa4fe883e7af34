"""The deck's applied pressure and the stiffness of its mesh (docs/interop.md,
"The deck's pressure skin and the stiffness of its mesh").

The decks apply ``*Dsload`` on an ``S3R`` shell skin over the loaded surface;
our case applies the same pressure to the face set's boundary triangles
(``mech_solver.loads.load_basis``). What is checked, against what:

* The skin is the loaded face: its triangles are exactly the boundary
  triangles of our loaded set (same node triples; 68 on the 1DTerzaghi top,
  122 on the disk's inner cylinder), so our nodal forces are the consistent
  nodal forces of the deck's load on its linear triangles: ``p A / 3`` per
  corner against the S3R normal (``*Dsload ... P`` on the ``SPOS`` face; in both
  decks that normal points out of the material). Both are sums of the same few
  products: rtol 1e-12; the resultant on the prism's top is ``p x 0.01 m^2``.
* What the skin adds is its own (shell) stiffness, which smooths the settlement
  of the loaded face. A rigid platen (uniform ``u_z`` on the top nodes) is the
  stiffest such smoothing, so it bounds what any skin could change. Static,
  mechanics only (b = 0, no flow), the Terzaghi case's supports, damped to
  equilibrium: the platen takes 0.38 % (of t* L / H) less settlement than the
  free pressure (measured 5.69 % vs 6.07 % above the continuum ``t* L / H``).
  Asserted: < 1 %, far below the 6 % under study, so the skin is not the cause.
* The cause is the mesostructure: the deck's settlement over ``t* L / H`` is
  the affine (uniform-strain) compliance of its facet system along z,
  ``H / H_aff`` with ``H_aff = sum A ell E0 (n_z^4 + alpha n_z^2 (1 - n_z^2)) / V``
  (measured 1 / 0.9955: the deck's facets are isotropic along z), times the
  non-affine relaxation of the lattice, measured 1.056 here and 1.053-1.057 on
  our own meshes (six 10-20 mm seeds and one 20-40 mm mesh), whose facets are
  stiffer along z (H_aff / H = 1.027-1.046). Asserted: the relaxation lies in
  [1.043, 1.067] (the own-mesh range 1.053-1.057 widened by 0.01) and H_aff / H
  of the deck within 1 % of isotropic.

Equilibrium: 4 ms of damped dynamics (the case's critical damping of the
fundamental mode, ~1 ms to settle); the top settlement then changes by < 1e-5
relative per ms (measured 3e-6), far below the tolerances.
"""

import numpy as np
import pytest
from reference.paper_decks import paper_deck

from mech_solver.loads import load_basis
from mech_solver.settings import History, LoadSpec
from mech_solver.solver import MechSolver
from mesh_gen import decks
from mldpm_case import Case

# reads and builds the paper's full decks: out of the fast tier
pytestmark = pytest.mark.slow

E0, ALPHA, T_STAR, L, AREA = 2.15e10, 0.3, 1.0e6, 0.5, 0.01


def _H() -> float:
    """Drained oedometric modulus of the LDPM elastic law's E, nu (docs/analytical.md)."""
    E = E0 * (2.0 + 3.0 * ALPHA) / (4.0 + ALPHA)
    nu = (1.0 - ALPHA) / (4.0 + ALPHA)
    return E * (1.0 - nu) / ((1.0 + nu) * (1.0 - 2.0 * nu))


def _deck_and_mesh(key: str):
    p = paper_deck(key)
    return decks.read_deck(p), decks.import_deck(p)


@pytest.fixture(scope="module")
def terzaghi():
    return _deck_and_mesh("terzaghi")


def _pressure(name: str, p: float) -> LoadSpec:
    return LoadSpec(
        name="p", kind="pressure", set=name, value=p, vector=np.zeros(3), history=History.constant()
    )


def test_skin_is_the_loaded_face_and_our_load_its_consistent_load(terzaghi):
    for (deck, mesh), n_tri in ((terzaghi, 68), (_deck_and_mesh("radial_expansion"), 122)):
        skin = deck.skin_triangles
        assert skin.shape == (n_tri, 3)
        bf = mesh.boundary_faces
        faces = mesh.face_sets[deck.loaded_set]
        assert {tuple(sorted(t)) for t in skin.tolist()} == {
            tuple(sorted(t)) for t in bf.nodes[faces].tolist()
        }
        # consistent nodal forces of the deck's load: *Dsload P on the skin's SPOS
        # face pushes against the S3R normal (x1 - x0) x (x2 - x0), A n / 3 per corner
        x = mesh.particles.coords[skin]
        cr = np.cross(x[:, 1] - x[:, 0], x[:, 2] - x[:, 0])
        f_skin = np.zeros((mesh.particles.n, 3))
        for c in range(3):
            np.add.at(f_skin, skin[:, c], -cr / 6.0)
        f = load_basis(mesh, _pressure(deck.loaded_set, 1.0))
        np.testing.assert_allclose(f[:, :3], f_skin, rtol=1e-12, atol=1e-12 * np.abs(f_skin).max())
        assert not f[:, 3:].any()
    _, mesh = terzaghi
    f = load_basis(mesh, _pressure("top", T_STAR))
    np.testing.assert_allclose(
        f[:, :3].sum(axis=0), [0.0, 0.0, -T_STAR * AREA], rtol=1e-12, atol=1e-9
    )


def _static_case(deck_path, platen: float | None) -> Case:
    """The Terzaghi mode-1 supports, b = 0, no flow: the top pressure t*, or
    (``platen``) a uniform prescribed u_z on the top nodes instead."""
    load = (
        '[[mech.load]]\nname = "t_star"\nkind = "pressure"\nset = "top"\n'
        f'value = {T_STAR!r}\nhistory = "ramp"\nrise_time = 1.0e-3\n'
    )
    if platen is not None:
        load = (
            '[[mech.bc]]\nname = "platen"\nset = "top"\ncomponents = ["uz"]\n'
            f'kind = "displacement"\nvalue = {platen!r}\nhistory = "ramp"\n'
            "rise_time = 1.0e-3\n"
        )
    bcs = "".join(
        f'[[mech.bc]]\nname = "{s}"\nset = "{s}"\ncomponents = ["ux", "uy", "r"]\n'
        for s in ("left", "right", "front", "back", "top")
    )
    text = (
        f'[case]\nname = "deck_static"\nmode = "mech"\n[mesh]\ndeck = "{deck_path}"\n'
        f"[mech.material]\nrho_s = 2460.0\nE0 = {E0!r}\nalpha = {ALPHA!r}\n"
        "elastic_only = true\n[mech.time]\nmass_damping = 1.6e4\n"
        '[[mech.bc]]\nname = "base"\nset = "bottom"\ncomponents = ["all"]\n' + bcs + load
    )
    return Case.from_text(text)


def _settle(case: Case, mesh) -> tuple[MechSolver, list[float]]:
    s = MechSolver(case, mesh)
    s.initialize()
    top = mesh.node_sets["top"]
    hist = []
    for t in (3.0e-3, 4.0e-3):
        s.advance_to(t)
        hist.append(float(s.state.u[top, 2].mean()))
    return s, hist


def affine_modulus(mesh, axis: int = 2) -> float:
    """Uniaxial-strain (oedometric) modulus [Pa] of the facet system under a
    uniform strain along ``axis``: sum A ell (E_N n^4 + E_T n^2 (1 - n^2)) / V,
    with A the projected facet area, ell the edge length, n the edge direction's
    component; ``sum A ell = 3 V``. For isotropic facets (<n^4> = 1/5) this is
    the continuum H of E(E0, alpha), nu(alpha)."""
    F = mesh.facets
    w = F.projected_area * F.edge_length
    n2 = F.normal[:, axis] ** 2
    return float((w * E0 * (n2 * n2 + ALPHA * n2 * (1.0 - n2))).sum() / (w.sum() / 3.0))


@pytest.mark.slow
def test_static_settlement_is_the_mesostructure_not_the_skin(terzaghi):
    deck, mesh = terzaghi
    H = _H()
    ref = -T_STAR * L / H
    free, hist = _settle(_static_case(deck.path, None), mesh)
    assert abs(hist[-1] / hist[-2] - 1.0) < 1e-5
    bf = mesh.boundary_faces
    faces = mesh.face_sets["top"]
    u_top = (free.state.u[bf.nodes[faces], 2].mean(axis=1) * bf.area[faces]).sum() / AREA
    err_free = u_top / ref - 1.0
    plat, _ = _settle(_static_case(deck.path, ref), mesh)
    force = -float(plat.reactions()["platen"][2])
    err_platen = T_STAR * AREA / force - 1.0
    # the rigid platen bounds any skin: it changes the settlement by < 1 %
    assert 0.0 <= err_free - err_platen < 0.01
    # the mesostructure: isotropic facets along z, and the lattice's relaxation
    h_aff = affine_modulus(mesh) / H
    assert abs(h_aff - 1.0) < 0.01
    relaxation = (1.0 + err_free) * h_aff
    assert 1.043 < relaxation < 1.067
