"""Hollow cylinder: steady radial pressure against Eq. 37.

The paper's geometry (Sec. 5.2): r_i = 0.1 m, r_o = 0.725 m, thickness 0.1 m;
p = p_i = 50 MPa on ``inner``, 0 on ``outer``, impervious end faces, Table 2
fluid. One backward-Euler step of dt = 1e15 s is the steady state (the storage
term is 1e-25 of the conductances). Reference: ``p_i ln(r_o/r)/ln(r_o/r_i)``
(Eq. 37, coupler_cli.analytical.hollow_cylinder_pressure) at each tet point.

Mesh: d_min = 25 mm, d_max = 50 mm (12.5k tets, about 5 s here) instead of the
paper's finer aggregates. Justification: the error is set by the lattice's
heterogeneity, not by resolution -- measured RMS 0.70 % with d_min = 25 mm and
0.76 % with 20 mm (23.6k tets) -- and the profile still has about 25 tet-point
layers across the wall.

Tolerances: RMS over tet points of (p - p_exact)/p_i < 1 % (measured 0.70 %);
the radial profile binned in 25 rings (>= 100 tet points each) within 1.5 % of
p_i (measured 0.79 %). Single tet points near the inner wall, where the
gradient is steepest, are off by up to 5 %: not asserted. The steady flow rate
into ``inner`` equals the one out of ``outer`` to 1e-8 and is within 0.85..1.0
of the continuum ``2 pi kappa_0 d p_i / (mu_f ln(r_o/r_i))`` (measured 0.963:
the lattice's apparent permeability, see test_flow_terzaghi.py).
"""

from __future__ import annotations

import numpy as np
import pytest
from reference.flow_reference import TABLE1, material_toml, pressure_bcs, run_flow

from coupler_cli.analytical import bin_profile, hollow_cylinder_pressure
from mesh_gen.build import build_mesh
from mldpm_case import Case

R_I, R_O, D, P_I = 0.1, 0.725, 0.1, 5.0e7
MESH = f"""[mesh]
geometry = "hollow_cylinder"
seed = 1
inner_radius = {R_I}
outer_radius = {R_O}
thickness = {D}
[mesh.aggregates]
d_min = 0.025
d_max = 0.05
n_F = 0.5
volume_fraction = 0.56
"""
CASE = (
    MESH
    + f"""
[coupling]
t_sim = 1e15
[flow]
{material_toml()}
{pressure_bcs({"inner": P_I, "outer": 0.0})}
"""
)


@pytest.fixture(scope="module")
def steady():
    mesh = build_mesh(Case.from_text(MESH))
    solver = run_flow(CASE, mesh)
    g = solver.geom
    x = g.node_coords[: g.n_tets]
    r = np.hypot(x[:, 0], x[:, 1])
    p = solver.p[: g.n_tets]
    return solver, r, p, hollow_cylinder_pressure(r, r_i=R_I, r_o=R_O, p_i=P_I)


def test_radial_pressure_matches_eq37(steady):
    _, r, p, p_exact = steady
    rms = np.sqrt(np.mean((p - p_exact) ** 2)) / P_I
    _, mean_err, count = bin_profile(r, p - p_exact, np.linspace(R_I, R_O, 26))
    binned = np.abs(mean_err).max() / P_I
    print(
        f"hollow cylinder: {r.size} tet points, RMS error {rms:.4%}, binned max {binned:.4%}, "
        f"pointwise max {np.abs(p - p_exact).max() / P_I:.2%}"
    )
    print("binned (p - p_exact)/p_i:", np.round(mean_err / P_I, 4))
    assert count.min() >= 100
    assert rms < 0.01
    assert binned < 0.015


def test_steady_flow_rate(steady):
    solver = steady[0]
    q = solver.boundary_fluxes()
    q_exact = 2 * np.pi * TABLE1["kappa_0"] * D * P_I / (TABLE1["mu_f"] * np.log(R_O / R_I))
    ratio = -q["inner"] / q_exact
    print(
        f"inflow {-q['inner']:.4e} m^3/s, outflow {q['outer']:.4e}, continuum {q_exact:.4e} "
        f"(ratio {ratio:.3f})"
    )
    assert q["outer"] == pytest.approx(-q["inner"], rel=1e-8)
    assert q["top"] == 0.0 and q["bottom"] == 0.0
    assert 0.85 < ratio < 1.0
