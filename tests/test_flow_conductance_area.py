"""``[flow] conductance_area``: the element area of the Darcy conductance.

Three choices: ``"projected"`` (the paper's Eq. 17, the default), ``"face"``
(A_0 over the tet-point length) and ``"orthogonal"`` (A_0 over the distance of
the two tets' circumcentres along n: the Voronoi-dual two-point flux, exact
for linear pressure fields on a Delaunay mesh; flow_solver.geometry).

An LDPM prism (0.1 x 0.1 x 0.2 m, d_min = 20 mm), b = 0, incompressible fluid,
p = p* on ``bottom`` and 0 on ``top``, run to steady state. The exact flux of
the continuum is ``kappa_0 A p* / (mu_f L)`` (A = 0.1 x 0.1 m^2, L = 0.2 m).
With the paper's projected area ``A = |n.e| A_0`` (Eq. 17, the default) the
lattice conducts a measured 0.889 of it; with the face area ``A_0``
(``conductance_area = "face"``) 0.989. Asserted: "face" is closer to 1 than
"projected", each within its measured value +- 0.01 (the ratio is a property
of this seeded mesh; the mesh is deterministic, so only round-off moves it).

The default is the paper's formulation: omitting the key and giving
``"projected"`` give bit-identical pressures (asserted with ``array_equal``),
and both equal the code before the key existed (checked once by running the
same case on the parent commit: identical to the last bit).
"""

from __future__ import annotations

import numpy as np
import pytest
from reference.flow_reference import TABLE1, material_toml, pressure_bcs, prism_mesh_toml, run_flow

from flow_solver.case import validate_case
from flow_solver.geometry import ORTHOGONAL_FLOOR, circumcentres, orthogonal_lengths
from flow_solver.synthetic import structured_lattice
from mesh_gen.build import build_mesh
from mldpm_case import Case, CaseError

SIZE = (0.1, 0.1, 0.2)
L = SIZE[2]
P_STAR = 1.0e6
MESH = prism_mesh_toml(size=SIZE, d_min=0.02)


def case_text(key: str, mesh_toml: str = MESH) -> str:
    return (
        mesh_toml
        + f"""
[coupling]
t_sim = 1e15
[flow]
{key}
{material_toml(K_f=float("inf"))}
{pressure_bcs({"bottom": P_STAR, "top": 0.0})}
"""
    )


@pytest.fixture(scope="module")
def runs():
    mesh = build_mesh(Case.from_text(MESH))
    return {
        name: run_flow(case_text(key), mesh)
        for name, key in (
            ("omitted", ""),
            ("projected", 'conductance_area = "projected"'),
            ("face", 'conductance_area = "face"'),
        )
    }


def flux_ratio(solver) -> float:
    q = solver.boundary_fluxes()
    assert q["bottom"] == pytest.approx(-q["top"], rel=1e-8)  # steady: in = out
    q_exact = TABLE1["kappa_0"] / TABLE1["mu_f"] * P_STAR / L * SIZE[0] * SIZE[1]
    return abs(q["top"]) / q_exact


def test_face_area_conducts_closer_to_kappa_0(runs):
    r_proj = flux_ratio(runs["projected"])
    r_face = flux_ratio(runs["face"])
    print(f"flux / (kappa_0 A p* / (mu_f L)): projected {r_proj:.4f}, face {r_face:.4f}")
    assert abs(r_face - 1.0) < abs(r_proj - 1.0)
    assert r_proj == pytest.approx(0.889, abs=0.01)
    assert r_face == pytest.approx(0.989, abs=0.01)


def test_default_is_projected_bit_identical(runs):
    assert np.array_equal(runs["omitted"].p, runs["projected"].p)
    assert runs["omitted"].model.darcy_area is runs["omitted"].geom.area
    assert not np.array_equal(runs["face"].p, runs["projected"].p)


def test_bad_value_names_the_key():
    with pytest.raises(CaseError, match="conductance_area"):
        validate_case(Case.from_text(case_text('conductance_area = "normal"')))


# ------------------------------------------------------------------ "orthogonal"
#: the Terzaghi prism of cases/terzaghi_mode*.toml (10-20 mm, 5,668 tets, ~0.3 s)
LONG = (0.1, 0.1, 0.5)
LONG_MESH = prism_mesh_toml(size=LONG, d_min=0.01)


@pytest.fixture(scope="module")
def long_mesh():
    return build_mesh(Case.from_text(LONG_MESH))


def test_circumcentres_are_equidistant():
    rng = np.random.default_rng(3)
    x = rng.random((50, 4, 3))
    c = circumcentres(x)
    r = np.linalg.norm(x - c[:, None, :], axis=2)
    np.testing.assert_allclose(r, np.repeat(r[:, :1], 4, axis=1), rtol=1e-9)


def test_orthogonal_flux_is_exact_for_a_linear_field(long_mesh):
    """Discrete balance of p = G.c (c the circumcentres) at tets with four
    interior faces none of which hit the floor: zero to round-off (rel 1e-9 of
    the sum of |element fluxes|); the paper's projected conductance leaves a
    residual of a third of it (measured mean 0.343; asserted > 0.05): the source of its
    ~10 % low apparent permeability."""
    mesh = long_mesh
    fl = mesh.flow
    d = orthogonal_lengths(mesh)
    cc = circumcentres(mesh.particles.coords[mesh.tets.nodes])
    inner = fl.boundary_face < 0
    G = np.array([0.3, -0.5, 1.0])
    n0, n1 = fl.nodes[inner, 0], fl.nodes[inner, 1]
    dp = (cc[n1] - cc[n0]) @ G
    nt = mesh.tets.n
    floored = np.zeros(nt, dtype=bool)
    low = d[inner] <= ORTHOGONAL_FLOOR * fl.length[inner] * (1 + 1e-12)
    floored[n0[low]] = floored[n1[low]] = True
    n_inner = np.bincount(n0, minlength=nt) + np.bincount(n1, minlength=nt)
    ok = (n_inner == 4) & ~floored
    assert ok.sum() > 0.5 * nt

    def balance(cond):
        q = cond * dp
        net = np.bincount(n0, q, nt) - np.bincount(n1, q, nt)
        size = np.bincount(n0, np.abs(q), nt) + np.bincount(n1, np.abs(q), nt)
        return np.abs(net[ok]) / size[ok]

    orth = balance(fl.face_area[inner] / d[inner])
    proj = balance(fl.area[inner] / fl.length[inner])
    print(
        f"linear-field residual / sum |q|: orthogonal max {orth.max():.1e}, "
        f"projected mean {proj.mean():.3f}"
    )
    assert orth.max() < 1e-9
    assert proj.mean() > 0.05


def test_orthogonal_conducts_kappa_0(long_mesh):
    """Steady flow along the Terzaghi prism: "orthogonal" conducts a measured
    0.9993 of the continuum (the floor on 2 % of the elements and the boundary
    tets whose circumcentre lies beyond the face keep it from 1 exactly);
    asserted within 0.5 %. The paper's projected area: 0.904 (+- 0.01)."""

    def ratio(key):
        s = run_flow(case_text(key, LONG_MESH), long_mesh)
        q = s.boundary_fluxes()
        assert q["bottom"] == pytest.approx(-q["top"], rel=1e-8)
        return abs(q["top"]) / (
            TABLE1["kappa_0"] / TABLE1["mu_f"] * P_STAR / LONG[2] * LONG[0] * LONG[1]
        )

    r_orth = ratio('conductance_area = "orthogonal"')
    r_proj = ratio("")
    print(f"prism 0.1 x 0.1 x 0.5 m: orthogonal {r_orth:.4f}, projected {r_proj:.4f}")
    assert r_orth == pytest.approx(1.0, abs=0.005)
    assert r_proj == pytest.approx(0.904, abs=0.01)


def test_structured_lattice_all_three_agree():
    """On a structured lattice every element is normal to its face (n.e = 1,
    circumcentre distance = l): the three conductances are one, the steady
    pressures agree to round-off (rtol 1e-12)."""
    lat = structured_lattice(1, 1, 5, 0.1)
    text = case_text("{key}", "")
    p = {
        k: run_flow(text.replace("{key}", f'conductance_area = "{k}"'), lat.geometry).p
        for k in ("projected", "face", "orthogonal")
    }
    np.testing.assert_allclose(p["orthogonal"], p["projected"], rtol=1e-12, atol=1e-6)
    np.testing.assert_allclose(p["face"], p["projected"], rtol=1e-12, atol=1e-6)
    assert 0.1 * P_STAR < p["projected"][2] < 0.9 * P_STAR  # a real gradient, not a constant


def test_orthogonal_without_tets_is_a_case_error():
    """A lattice given without its tets has no circumcentres: a clear error naming
    the key, before any step."""
    import dataclasses

    lat = structured_lattice(1, 1, 5, 0.1)
    geom = dataclasses.replace(lat.geometry, orthogonal_length=None)
    with pytest.raises(CaseError, match="conductance_area"):
        run_flow(case_text('conductance_area = "orthogonal"', ""), geom)
