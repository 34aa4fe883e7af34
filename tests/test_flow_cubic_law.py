"""Cubic law: a planar crack of uniform opening across a prism (Eqs. 14-15, 18).

A structured lattice of 10 x 4 x 5 cells of h = 20 mm (L = 0.2 m along x,
width W = 0.08 m, height 0.1 m). The crack is the mid-plane z = 0.05 m of the
third cell layer: every facet of that plane (normal z) is given the normal
opening delta = 50 um through ``[flow.mechanics.crack_opening_normal]`` -- once
as a file of per-facet openings (type "file") and once as a constant on a
``where`` index file; both must give the same field. p = 0.1 MPa on ``left``,
0 on ``right``, the rest impervious; one step of 1e15 s is the steady state;
incompressible fluid (K_f = inf) so that rho = rho_0 and the flow is exactly
linear in the pressure difference.

Expected, since every row of cells between the two faces has a linear
pressure and no cross flow:

* crack: ``delta^3 / (12 mu_f) * W * dp / L`` (parallel plates);
* each uncracked x-element (rock next to the crack, other layers):
  ``kappa_0 h^2 / mu_f * dp / L``;
* total through ``right`` = crack + ``kappa_0 W H / mu_f * dp / L``.

Tolerance rtol 1e-9: the only error is the linear solve and round-off.
kappa_0 = 1e-16 m^2 so that rock and crack flows are both well above it.
"""

from __future__ import annotations

import numpy as np
import pytest
from reference.flow_reference import material_toml, pressure_bcs, run_flow

from flow_solver.synthetic import crack_plane_facets, structured_lattice

NX, NY, NZ, H = 10, 4, 5, 0.02
DELTA, DP, KAPPA0, MU = 50e-6, 1.0e5, 1e-16, 8.9e-4
LAYER = 2


def case_text(mechanics: str) -> str:
    return f"""
[coupling]
t_sim = 1e15
[flow]
{material_toml(K_f=float("inf"), kappa_0=KAPPA0, mu_f=MU)}
{pressure_bcs({"left": DP, "right": 0.0})}
[flow.mechanics.crack_opening_normal]
{mechanics}
"""


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("cubic")
    lat = structured_lattice(NX, NY, NZ, H)
    g = lat.geometry
    crack = crack_plane_facets(lat, 2, LAYER)
    opening = np.zeros(g.n_facets)
    opening[crack] = DELTA
    np.save(tmp / "opening.npy", opening)
    np.save(tmp / "crack.npy", crack)
    by_file = run_flow(case_text(f'kind = "file"\npath = "{tmp / "opening.npy"}"'), g)
    by_where = run_flow(
        case_text(f'kind = "constant"\nvalue = {DELTA}\nwhere = "{tmp / "crack.npy"}"'), g
    )
    return lat, by_file, by_where


def test_crack_carries_parallel_plate_flow(runs):
    lat, solver, _ = runs
    g = lat.geometry
    W, Hz, L = NY * H, NZ * H, NX * H
    q_crack = DELTA**3 / (12 * MU) * W * DP / L
    q_rock = KAPPA0 / MU * W * Hz * DP / L
    q = solver.boundary_fluxes()
    print(f"through right: {q['right']:.6e} m^3/s; crack {q_crack:.6e} + rock {q_rock:.6e}")
    assert q["right"] == pytest.approx(q_crack + q_rock, rel=1e-9)
    assert q["left"] == pytest.approx(-(q_crack + q_rock), rel=1e-9)
    # per element: the interior x-elements of the crack layer carry crack + rock
    a, b = g.nodes[:, 0], g.nodes[:, 1]
    interior = g.boundary_face < 0
    along_x = interior & (np.abs(g.node_coords[b, 0] - g.node_coords[a, 0]) > 0.5 * H)
    layer = np.floor(g.node_coords[a, 2] / H).astype(int)
    cracked = along_x & (layer == LAYER)
    per_cell_crack = DELTA**3 / (12 * MU) * H * DP / L
    per_cell_rock = KAPPA0 / MU * H * H * DP / L
    assert cracked.sum() == (NX - 1) * NY
    assert np.allclose(solver.flux[cracked], per_cell_crack + per_cell_rock, rtol=1e-9, atol=0)


def test_rock_next_to_the_crack_carries_kappa0_flow(runs):
    lat, solver, _ = runs
    g = lat.geometry
    a, b = g.nodes[:, 0], g.nodes[:, 1]
    dx = g.node_coords[b, 0] - g.node_coords[a, 0]
    along_x = (g.boundary_face < 0) & (np.abs(dx) > 0.5 * H)
    layer = np.floor(g.node_coords[a, 2] / H).astype(int)
    rock = along_x & (layer != LAYER)
    expected = KAPPA0 / MU * H * H * DP / (NX * H)
    assert rock.sum() == (NX - 1) * NY * (NZ - 1)
    np.testing.assert_allclose(solver.flux[rock], expected, rtol=1e-9, atol=0)
    # no flow across the crack plane or sideways
    across = (g.boundary_face < 0) & ~along_x
    assert np.abs(solver.flux[across]).max() <= 1e-9 * expected
    # the element permeability output: kappa_0 + kappa_c
    perm = KAPPA0 + solver.kc / g.area
    np.testing.assert_allclose(perm[rock], KAPPA0, rtol=1e-14)


def test_file_and_where_inputs_agree(runs):
    _, by_file, by_where = runs
    np.testing.assert_array_equal(by_file.opening, by_where.opening)
    np.testing.assert_allclose(by_file.p, by_where.p, rtol=1e-12, atol=1e-6)
