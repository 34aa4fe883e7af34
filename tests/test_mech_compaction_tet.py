"""Hydrostatic compression of a single LDPM tet to -5 % per axis: the compaction boundary
of Cusatis et al. 2011 (Eq. 6 of the paper) with e_V from the current volume.

The four nodes of one tet move as ``u = e x`` (no rotation), ``e`` from 0 to -0.05 in
2000 equal steps, through the solver's fused facet loop (:class:`FacetSystem`, both
scatter schemes), so e_V comes from the kinematics exactly as in a run.

Closed form. The jump of every facet is ``e (x_J - x_I) = e ell n``, so ``e_N = e`` and
``e_M = e_L = 0`` exactly. The current volume is ``(1 + e)^3 V0``, so C2011's
volumetric strain and the deviatoric strain are

    e_V = ((1 + e)^3 - 1) / 3 = e + e^2 + e^3 / 3,     e_D = e_N - e_V = -(e^2 + e^3/3)

(-0.047542 and -0.002458 at e = -0.05; the linearised trace would give e_V = e,
e_D = 0). With beta = 0 the compaction variable is ``x = -e_V``;
``r_DV = |e_D| / (e_V0 + x) <= 0.052 < kappa_c1`` on the whole path, so
``H_c = H_c0 E0`` and the boundary is

    sigma_bc = sigma_c0                                  x <= e_c0
             = sigma_c0 + (x - e_c0) H_c                 e_c0 < x <= e_c1
             = sigma_c1 exp((x - e_c1) H_c / sigma_c1)   x > e_c1

The normal stress is incrementally elastic with slope E0 (k_d = 1) and clamped at
``-sigma_bc``. The boundary's slope along the path, ``d sigma_bc / d|e| =
(d sigma_bc / dx) (1 + e)^2``, stays below E0 for the parameters here (asserted), so
once yielded the stress stays on the boundary and ``-t_N = min(E0 |e|, sigma_bc(x(e)))``
at every step exactly: rtol 1e-9 (round-off of the clamp and of det(I + H) - 1).
The elastic branch ends at |e| = e_c0, where x = e_c0 - e_c0^2 + ... < e_c0 so
sigma_bc = sigma_c0 = E0 e_c0.

That this test can fail: with the linearised e_V = e the stress at -5 % is 10.3 %
higher than the closed form above (asserted to differ by > 5 %, so the two measures
are told apart with room to spare).
"""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from mech_solver import kinematics
from mech_solver.facet_forces import FacetSystem
from mech_solver.law import MaterialParams, init_history
from mesh_gen.tessellation import mesh_from_nodes

#: E0 3e10 Pa, sigma_c0 60 MPa (e_c0 = 0.002, e_c1 = 0.008), H_c0 = 0.1 E0: the boundary
#: reaches about 360 MPa at -5 % with a slope of at most 0.46 E0 (elastic branch unused)
MAT = MaterialParams(
    rho_s=2400.0,
    E0=3.0e10,
    alpha=0.25,
    sigma_t=3.0e6,
    l_t=0.1,
    r_st=2.7,
    sigma_c0=6.0e7,
    H_c0=0.1,
    H_c1=0.05,
    kappa_c0=4.0,
    kappa_c1=1.0,
    kappa_c2=5.0,
    kappa_c3=0.1,
    k_d=1.0,
    beta=0.0,
)
E_FINAL = -0.05
N_STEPS = 2000


def boundary(x: np.ndarray) -> np.ndarray:
    """C2011's sigma_bc [Pa] of the compaction variable x = -e_V, for H_c = H_c0 E0."""
    E0 = MAT.E0
    ec0 = MAT.sigma_c0 / E0
    ec1 = MAT.kappa_c0 * ec0
    Hc = MAT.H_c0 * E0
    sc1 = MAT.sigma_c0 + (ec1 - ec0) * Hc
    return np.where(
        x <= ec0,
        MAT.sigma_c0,
        np.where(x <= ec1, MAT.sigma_c0 + (x - ec0) * Hc, sc1 * np.exp((x - ec1) * Hc / sc1)),
    )


def closed_form(e: np.ndarray, current_volume: bool = True) -> np.ndarray:
    """-t_N [Pa] along the hydrostatic path e (< 0) per axis."""
    eV = ((1.0 + e) ** 3 - 1.0) / 3.0 if current_volume else e
    return np.minimum(MAT.E0 * -e, boundary(-eV))


@pytest.fixture(scope="module")
def tet():
    x = np.array(
        [[0.0, 0.0, 0.0], [0.012, 0.001, 0.0], [0.002, 0.011, 0.001], [0.001, 0.002, 0.013]]
    )
    return mesh_from_nodes(x, np.full(4, 0.004))


def compress(mesh, scatter: str):
    hist = init_history(mesh.facets.n, MAT)
    grad = kinematics.tet_shape_gradients(mesh.particles.coords, mesh.tets.nodes)
    fs = FacetSystem(mesh, MAT.to_array(), hist, grad, scatter=scatter)
    dof = np.zeros((mesh.particles.n, 6))
    out = np.empty_like(dof)
    e = np.linspace(0.0, E_FINAL, N_STEPS + 1)[1:]
    tN = np.empty((N_STEPS, mesh.facets.n))
    strain = np.empty((N_STEPS, mesh.facets.n, 3))
    for k, ek in enumerate(e):
        dof[:, :3] = ek * mesh.particles.coords
        fs.forces(dof, out, record=True)
        tN[k] = fs.traction[:, 0]
        strain[k] = fs.strain
    return e, tN, strain, fs, dof


def test_the_boundary_is_below_the_elastic_slope():
    """Precondition of the closed form: once on the boundary the stress stays on it."""
    e = np.linspace(0.0, E_FINAL, 20001)
    x = -((1.0 + e) ** 3 - 1.0) / 3.0
    slope = np.diff(boundary(x)) / np.diff(-e)
    assert slope.max() < 0.5 * MAT.E0


@pytest.mark.slow
def test_kinematics_of_the_path(tet):
    """e_N = e on all 12 facets, e_M = e_L = 0; (V - V0)/V0 = (1 + e)^3 - 1; tr H = 3 e."""
    e = E_FINAL
    dof = np.zeros((4, 6))
    dof[:, :3] = e * tet.particles.coords
    assert_allclose(kinematics.facet_strains(tet, dof), [[e, 0.0, 0.0]] * 12, rtol=0, atol=1e-15)
    assert_allclose(kinematics.tet_volume_change(tet, dof), (1.0 + e) ** 3 - 1.0, rtol=1e-13)
    assert_allclose(kinematics.tet_volumetric_strain(tet, dof), 3.0 * e, rtol=1e-13)


@pytest.mark.parametrize("scatter", ["chunks", "csr"])
def test_hydrostatic_compaction_follows_the_c2011_boundary(tet, scatter):
    e, tN, strain, fs, _ = compress(tet, scatter)
    assert_allclose(strain[..., 0], np.repeat(e[:, None], 12, axis=1), rtol=1e-12)
    want = closed_form(e)
    # every facet of the tet carries the same normal stress
    assert_allclose(-tN, np.repeat(want[:, None], 12, axis=1), rtol=1e-9)
    # the path crosses all three branches of Eq. 6
    x_end = -((1.0 + E_FINAL) ** 3 - 1.0) / 3.0
    assert x_end > MAT.kappa_c0 * MAT.sigma_c0 / MAT.E0
    # the flow's volumetric strain stays the linearised trace
    assert_allclose(fs.volumetric_strain, 3.0 * E_FINAL, rtol=1e-12)
    # the linearised e_V would be visibly wrong at -5 % (so this test can fail)
    linear = closed_form(e, current_volume=False)
    assert linear[-1] / want[-1] - 1.0 > 0.05


def test_volume_change_matches_the_determinant_on_random_motion(tet):
    """det(current edges) / det(initial edges) - 1, an independent route, on a large
    random motion (|u| ~ 10 % of the edges), rtol 1e-12."""
    rng = np.random.default_rng(7)
    dof = np.zeros((4, 6))
    dof[:, :3] = rng.normal(scale=1.2e-3, size=(4, 3))
    dof[:, 3:] = rng.normal(scale=1e-2, size=(4, 3))
    x = tet.particles.coords[tet.tets.nodes[0]]
    X = x[1:] - x[0]
    y = x + dof[tet.tets.nodes[0], :3]
    Y = y[1:] - y[0]
    want = np.linalg.det(Y) / np.linalg.det(X) - 1.0
    assert_allclose(kinematics.tet_volume_change(tet, dof), want, rtol=1e-12)
