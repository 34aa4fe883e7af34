"""The lattice's measured elastic constants (``mldpm-calibrate measure``): operator, invariants, bounds.

Mesh: the 0.06 x 0.06 x 0.12 m prism of ``tests/test_mech_solver.py`` (6-12 mm
aggregates, 480 nodes, 25,884 facets), built once per module.

What each test checks and why its tolerance is what it is:

* The sparse stiffness ``K = B^T W B`` is the solver's own elastic operator: ``K d``
  equals minus ``FacetSystem.elastic_forces`` and minus the full law's forces with
  ``elastic_only`` for random motions, and the Biot load equals
  ``FacetSystem.pressure_forces``; all to 1e-12 (round-off of sums of ~30 terms).
* A rigid motion gives no force (1e-9 of the force of a unit-size strain).
* Affine bound: the isotropic projection of the affine stiffness is exactly
  ``E(E0, alpha)``, ``nu(alpha)`` (it depends only on ``sum A ell = 3 V``, a mesh
  contract; 1e-10), and relaxing the interior can only soften: ``C_affine - C`` is
  positive semi-definite and E, G, K lie below the affine values.
* The volume-average facet stress equals the support reactions' ``(1/V) sum x f``
  (the average-stress theorem; 1e-9).
* The free Biot expansion is the uniform strain ``b p / E0`` (exact: it zeroes
  ``t - b p n`` on every facet; 1e-9), so ``b_eff = b K / (E0 / 3)``.
* The direct solve is the end state of the explicit solver: an oedometer run with
  ``MechSolver`` (same supports, damped, ramped platen) relaxes to the same
  displacements (measured 2.6e-5 of the largest, the damped run's residual
  motion; asserted 2e-4) and the same H (measured 2e-6; asserted 1e-4).
* ``mldpm-calibrate measure`` prints the table and writes the JSON.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner
from test_mech_solver import MESH  # the 6-12 mm prism, seed 3

from coupler_cli.calibrate import affine_constants, lattice, measure
from coupler_cli.calibrate.cli import main
from coupler_cli.calibrate.virtual import (
    EPS,
    LinearTest,
    affine_dofs,
    biot_free_expansion,
    constants_from_stiffness,
    kinematic_stiffness,
    oedometer_dofs,
    oedometer_moduli,
    surface_nodes,
    voigt_strain,
)
from mech_solver.facet_forces import FacetSystem
from mech_solver.kinematics import tet_shape_gradients
from mech_solver.law import init_history
from mech_solver.law.params import MaterialParams
from mech_solver.solver import MechSolver
from mesh_gen.build import build_mesh
from mldpm_case import Case

MATERIAL = """
[biot]
b = 0.8                         # Biot coefficient [-], shared by [mech] and [flow]

[mech.material]
rho_s = 2400.0
E0 = 3.0e10
alpha = 0.3
elastic_only = true
"""
E0, ALPHA, B = 3.0e10, 0.3, 0.8


@pytest.fixture(scope="module")
def mesh():
    return build_mesh(Case.from_text(MESH))


@pytest.fixture(scope="module")
def lat(mesh):
    return lattice(mesh)


@pytest.fixture(scope="module")
def stiff(mesh, lat):
    return kinematic_stiffness(mesh, lat, E0, ALPHA)


@pytest.mark.slow  # explicit solver runs: 17-26 s each here
def test_stiffness_is_the_solvers_elastic_operator(mesh, lat):
    mat = MaterialParams(rho_s=2400.0, E0=E0, alpha=ALPHA, elastic_only=True)
    grad = tet_shape_gradients(mesh.particles.coords, mesh.tets.nodes)
    fs = FacetSystem(mesh, mat.to_array(), init_history(mesh.facets.n, mat), grad)
    K = lat.stiffness(E0, ALPHA)
    d = np.random.default_rng(0).normal(size=(mesh.particles.n, 6)) * 1e-7
    scale = np.abs(K @ d.ravel()).max()
    f_el = fs.elastic_forces(d, E0, ALPHA * E0)
    np.testing.assert_allclose(K @ d.ravel(), -f_el.ravel(), rtol=0, atol=1e-12 * scale)
    f_law = np.empty_like(d)
    fs.forces(d, f_law)
    np.testing.assert_allclose(K @ d.ravel(), -f_law.ravel(), rtol=0, atol=1e-12 * scale)
    # the Biot load of virtual.biot_free_expansion is the solver's -b p n A
    p = np.full(mesh.tets.n, 1.0e6)
    t = np.zeros((mesh.facets.n, 3))
    t[:, 0] = lat.weight * B * 1.0e6
    f_p = fs.pressure_forces(p, B)
    np.testing.assert_allclose(
        lat.B.T @ t.ravel(), f_p.ravel(), rtol=0, atol=1e-12 * np.abs(f_p).max()
    )


def test_rigid_motion_gives_no_force(mesh, lat):
    x = mesh.particles.coords
    w = np.array([1e-3, -2e-3, 0.5e-3])
    d = np.zeros((mesh.particles.n, 6))
    d[:, :3] = np.array([1e-4, 2e-4, -3e-4]) + np.cross(w, x)
    d[:, 3:] = w
    K = lat.stiffness(E0, ALPHA)
    unit = np.abs(K @ affine_dofs(x, voigt_strain(2, 1.0)).ravel()).max()
    assert np.abs(K @ d.ravel()).max() < 1e-9 * unit


@pytest.mark.parametrize("alpha", [0.3, 1.0])
def test_affine_projection_is_the_formula(mesh, lat, alpha):
    _, C_aff = kinematic_stiffness(mesh, lat, E0, alpha)
    c, want = constants_from_stiffness(C_aff), affine_constants(E0, alpha)
    for k in ("E", "nu", "K", "G", "H"):
        assert getattr(c, k) == pytest.approx(getattr(want, k), rel=1e-10), k
    assert c.K == pytest.approx(E0 / 3.0, rel=1e-12)


def test_relaxed_lattice_is_softer_than_affine(stiff):
    C, C_aff = stiff
    ev = np.linalg.eigvalsh(C_aff - C)
    assert ev.min() > -1e-9 * np.abs(C_aff).max(), ev
    c, a = constants_from_stiffness(C), affine_constants(E0, ALPHA)
    assert c.E < a.E and c.G < a.G and c.K < E0 / 3.0
    # and not absurdly so: the relaxation of LDPM lattices is a few percent
    assert c.E > 0.9 * a.E and c.K > 0.9 * E0 / 3.0


def test_average_stress_equals_reactions(mesh, lat):
    K = lat.stiffness(E0, ALPHA)
    nodes = surface_nodes(mesh)
    test = LinearTest(K, (6 * nodes[:, None] + np.arange(6)).ravel())
    x = mesh.particles.coords
    strain = voigt_strain(3) + voigt_strain(0)  # shear yz plus uniaxial xx
    aff = affine_dofs(x, strain).ravel()
    d = test.solve(aff[test.p]).reshape(-1, 6)
    f = (K @ d.ravel()).reshape(-1, 6)  # support reactions (interior: 0)
    inner = np.setdiff1d(np.arange(mesh.particles.n), nodes)
    assert np.abs(f[inner]).max() < 1e-9 * np.abs(f).max()
    s_react = (x - x.mean(axis=0)).T @ f[:, :3] / lat.volume
    s_react = 0.5 * (s_react + s_react.T)
    s_facet = lat.mean_stress(d, E0, ALPHA)
    np.testing.assert_allclose(s_facet, s_react, rtol=0, atol=1e-9 * np.abs(s_facet).max())


def test_biot_free_expansion_is_uniform(mesh, lat, stiff):
    p = 2.0e6
    r = biot_free_expansion(mesh, lat, E0, ALPHA, B, p)
    assert r["volumetric_strain"] == pytest.approx(3.0 * B * p / E0, rel=1e-9)
    np.testing.assert_allclose(r["axial_strain"], B * p / E0, rtol=1e-9)
    m = measure(mesh, E0, ALPHA, B, lat=lat, p=p, oedometer=False)
    assert m.biot_effective == pytest.approx(B * m.measured.K / (E0 / 3.0), rel=1e-9)
    assert m.biot_effective < B


OEDOMETER = """
[mech.time]
mass_damping = 6.0e4
[[mech.bc]]
set = "left"
components = ["ux", "r"]
[[mech.bc]]
set = "right"
components = ["ux", "r"]
[[mech.bc]]
set = "front"
components = ["uy", "r"]
[[mech.bc]]
set = "back"
components = ["uy", "r"]
[[mech.bc]]
set = "bottom"
components = ["uz", "r"]
[[mech.bc]]
name = "top"
set = "top"
components = ["uz", "r"]
kind = "displacement"
value = -2.4e-6
history = "ramp"
rise_time = 2.0e-4
"""


@pytest.mark.slow  # explicit solver runs: 17-26 s each here
def test_direct_solve_is_the_explicit_end_state(mesh, lat):
    s = MechSolver(Case.from_text(MESH + MATERIAL + OEDOMETER), mesh)
    s.initialize()
    s.advance_to(5.0e-4)
    assert np.array_equal(np.sort(s.bc_dof), oedometer_dofs(mesh))
    u_exp = s.state.u
    test = LinearTest(lat.stiffness(E0, ALPHA), oedometer_dofs(mesh))
    u_dir = test.solve(u_exp.ravel()[test.p]).reshape(-1, 6)
    assert np.abs(u_dir - u_exp).max() < 2e-4 * np.abs(u_dir).max()
    H_exp = (s.reactions()["top"][2] / (0.06 * 0.06)) / (-2.4e-6 / 0.12)
    H_dir = oedometer_moduli(mesh, lat, E0, ALPHA)[2]
    assert H_exp == pytest.approx(H_dir, rel=1e-4)
    assert EPS < 1e-3  # small strain, elastic law


def test_cli_measure_writes_table_and_json(tmp_path, monkeypatch):
    monkeypatch.setenv("MLDPM_CACHE", str(tmp_path / "cache"))
    case = tmp_path / "c.toml"
    case.write_text(MESH + MATERIAL)
    res = CliRunner().invoke(main, ["measure", str(case), "--json", str(tmp_path / "m.json")])
    assert res.exit_code == 0, res.output
    assert "H_z oedo" in res.output and "b_eff" in res.output
    data = json.loads((tmp_path / "m.json").read_text())
    assert data["material"] == {"E0": E0, "alpha": ALPHA, "b": B}
    assert data["affine"]["K"] == pytest.approx(E0 / 3.0)
    assert len(data["measured"]["H_axis"]) == 3 and len(data["oedometer"]["H_axis"]) == 3
    assert data["measured"]["E"] < data["affine"]["E"]
    bad = tmp_path / "bad.toml"
    bad.write_text(MESH + MATERIAL.replace("E0 = 3.0e10", "E0 = 3.0e4"))
    res = CliRunner().invoke(main, ["measure", str(bad)])
    assert res.exit_code == 2 and "E0" in res.output
