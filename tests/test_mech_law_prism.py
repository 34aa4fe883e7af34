"""Uniaxial tension of small LDPM prisms: softening, and dissipation that follows the crack.

Three prisms of the same mesostructure statistics (d = 6..12 mm, about 130-250
particles) are pulled to complete separation through the public solver API
(``MechSolver`` from a case text): the bottom face fixed, the top face moved in
z at a constant rate, lateral faces free, mass-proportional damping:

* ``base``   0.04 x 0.04 x 0.06 m,
* ``long``   0.04 x 0.04 x 0.12 m: twice the volume, the same crack area,
* ``wide``   0.0566 x 0.0566 x 0.06 m: twice the cross-section (crack area).

What is checked, and why the bounds are what they are:

- Softening curve: the force rises to a peak and falls to < 10 % of it by the
  end (complete separation; the residual is the inertia of the freed part).
  The peak nominal stress lies between 0.4 and 1.0 sigma_t: a facet-level
  strength sigma_t and random facet orientations give a macroscopic strength
  below sigma_t (about 0.7 sigma_t here).
- Dissipation grows with the crack, not with the volume: D_long / D_base in
  [0.8, 1.25] (a volume-proportional dissipation would give 2; the two cracks
  are different random surfaces; measured 1.01), D_wide / D_base in [1.5, 2.5]
  (crack area ratio 2; measured 1.75: with 4-6 particles across, the crack and
  the damage around it are not exactly proportional to the cross-section).
- Energy regularisation at work inside the specimen: the facets that broke
  (traction gone, e_N,max > 10 sigma_t/E0, so < 0.2 % of their softening tail
  is left) in near pure tension (omega_max > 1.3 rad) dissipated G_t per unit
  facet area: for a proportional path at omega in [1.3, pi/2] the hand
  computation with Eqs. 3-4 gives (sigma_0/sigma_t)^2 (ell/l_t + (1 - ell/l_t)
  / (2 omega/pi)^n_t) in [1.00, 1.10] G_t. Real paths are not proportional (a
  few facets take shear after they opened and dissipate 2-4 G_t), so the
  median is tested: in [1.0, 1.12] G_t (measured 1.06 in all three prisms).
  And it does not depend on the edge length: between the longest and the
  shortest third of those facets, pooled over the three prisms (edge ratio
  1.4), the medians differ by a factor below ell_ratio^0.25; without
  H_t = 2 E0 / (l_t/ell - 1) the dissipation per area would be proportional
  to ell (exponent 1; measured factor 1.00).
- Bookkeeping: the dissipated energy from the global energy balance (work of
  the facet forces minus stored energy) equals the sum of the facets' own
  work-density histories to 1e-6 (the same trapezoidal rule, two ways).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from reference.cases import fixed, mech_bcs_toml, mech_material_toml, prism_mesh_toml, pulled

from mech_solver.law import H_EN_MAX, H_ET2_MAX, H_TN, dissipated_density
from mech_solver.solver import MechSolver
from mesh_gen import build_mesh
from mldpm_case import Case

#: long runs (seconds to minutes each here): outside the fast tier, pytest -m "not slow"
pytestmark = pytest.mark.slow

SIGMA_T = 3.0e6
E0 = 3.0e10
ALPHA = 0.25
RATE = 0.025  # [m/s] top-face velocity: about 1/100 of the wave transit per 1e-5 m


def case_text(L: float, Lz: float, u_max: float, rise: float) -> str:
    return (
        prism_mesh_toml((L, L, Lz), seed=1, d_min=0.006, d_max=0.012)
        + mech_material_toml(E0=E0, alpha=ALPHA, sigma_t=SIGMA_T, l_t=0.05, r_st=2.7)
        + """
[mech.time]
mass_damping = 2.0e4

[mech.output]
facets = false
xdmf = false
"""
        + mech_bcs_toml(
            fixed("bottom"),
            fixed("top", ("ux", "uy", "r"), "top_guide"),
            pulled("top", "uz", u_max, rise_time=rise),
        )
    )


def pull(L: float, Lz: float, n_out: int = 40) -> dict:
    u_max = 3.5e-5 + 1.5e-4 * Lz  # elastic stretch at peak plus the crack's softening tail
    rise = u_max / RATE
    case = Case.from_text(case_text(L, Lz, u_max, rise), f"prism-{L}x{Lz}.toml")
    mesh = build_mesh(case)
    s = MechSolver(case, mesh, None)
    s.initialize()
    u, force = [], []
    for k in range(1, n_out + 1):
        s.advance_to(rise * k / n_out)
        u.append(u_max * k / n_out)
        force.append(s.reactions()["top"][2])
    s.update_elastic_energy()
    f = mesh.facets
    D_f = dissipated_density(s.history, s.params) * f.projected_area * f.edge_length
    return dict(
        L=L,
        Lz=Lz,
        u=np.array(u),
        F=np.array(force),
        solver=s,
        mesh=mesh,
        D_f=D_f,
        D=float(D_f.sum()),
        D_global=s.state.energies.dissipated,
    )


@pytest.fixture(scope="module")
def runs():
    return {
        "base": pull(0.04, 0.06),
        "long": pull(0.04, 0.12),
        "wide": pull(0.04 * math.sqrt(2.0), 0.06),
    }


@pytest.mark.parametrize("name", ["base", "long", "wide"])
def test_softening_curve(runs, name):
    r = runs[name]
    F, A = r["F"], r["L"] ** 2
    k = int(np.argmax(F))
    assert 0 < k < len(F) - 5, "peak at an end of the path: no softening branch"
    assert 0.4 * SIGMA_T < F[k] / A < 1.0 * SIGMA_T
    assert np.all(np.diff(F[: k + 1]) > 0.0)  # hardening-free rise to the peak
    assert abs(F[-1]) < 0.1 * F[k]  # separated


def test_dissipation_grows_with_crack_area_not_volume(runs):
    D = {k: r["D"] for k, r in runs.items()}
    assert D["base"] > 0.0
    assert 0.8 < D["long"] / D["base"] < 1.25, D
    assert 1.5 < D["wide"] / D["base"] < 2.5, D


def mode_one_broken(r) -> tuple[np.ndarray, np.ndarray]:
    """D_f / (A_f G_t) [-] and edge lengths [m] of the facets broken in near pure tension."""
    s, f = r["solver"], r["mesh"].facets
    h = s.history
    broken = (h[:, H_TN] < 1e-3 * SIGMA_T) & (h[:, 0] > 0.0) & (h[:, H_EN_MAX] > 10 * SIGMA_T / E0)
    omega_max = np.arctan2(h[:, H_EN_MAX], np.sqrt(ALPHA * h[:, H_ET2_MAX]))
    sel = broken & (omega_max > 1.3)
    return r["D_f"][sel] / (f.projected_area[sel] * s.material.G_t), f.edge_length[sel]


@pytest.mark.parametrize("name", ["base", "long", "wide"])
def test_broken_mode_one_facets_dissipate_G_t(runs, name):
    q, _ = mode_one_broken(runs[name])
    assert q.size > 50, q.size
    assert 1.0 < np.median(q) < 1.12, np.median(q)


def test_facet_dissipation_does_not_depend_on_edge_length(runs):
    parts = [mode_one_broken(r) for r in runs.values()]
    q = np.concatenate([p[0] for p in parts])
    ell = np.concatenate([p[1] for p in parts])
    lo, hi = np.quantile(ell, [1 / 3, 2 / 3])
    q_ratio = np.median(q[ell >= hi]) / np.median(q[ell <= lo])
    ell_ratio = np.median(ell[ell >= hi]) / np.median(ell[ell <= lo])
    assert ell_ratio > 1.3, ell_ratio
    assert abs(math.log(q_ratio)) < 0.25 * math.log(ell_ratio), (q_ratio, ell_ratio)


def test_dissipation_bookkeeping_agrees(runs):
    for r in runs.values():
        np.testing.assert_allclose(r["D_global"], r["D"], rtol=1e-6)
