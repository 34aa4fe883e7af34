"""Newton on the slightly compressible fluid: quadratic with the exact Jacobian.

A structured lattice (6 x 3 x 3 cells of 20 mm) between p = 5 MPa (left) and
0 (right), from p = 0, one backward-Euler step of 2e5 s (about steady).
``K_f = 5 MPa`` makes rho = rho_0 [1 + p/K_f] range over a factor 2, so the
density in the flux (Eqs. 12, 18) is a strong nonlinearity; with the paper's
K_f = 2.15 GPa the same step meets the default rtol = 1e-8 in 2 iterations
(1.8e-4, 2.7e-11; round-off at the third), too few to see an order.
Newton tolerances are tightened (rtol 1e-15) so the history runs to round-off.

* ``jacobian = "exact"`` (Eq. 26 with the density derivatives): the observed
  order ``q_k = log(r_{k+1}/r_k) / log(r_k/r_{k-1})`` must reach 1.8 while the
  relative residual is above 1e-12 (measured: 4.1e-2, 6.8e-4, 3.7e-7, 9.6e-14,
  9.3e-17; q = 1.29, 1.83, and 2.02 for the step to 9.6e-14) and ``r_{k+1} <= r_k^2`` (relative to r_0) there.
* ``jacobian = "symmetric"`` (density derivatives dropped, what CG needs)
  converges only linearly (measured contraction about 0.08 per iteration):
  asserted contraction > 0.01 -- the quadratic check above can fail.
"""

from __future__ import annotations

import numpy as np
from reference.flow_reference import material_toml, pressure_bcs, run_flow

from flow_solver.synthetic import structured_lattice


def residual_history(jacobian: str, K_f: float = 5e6) -> np.ndarray:
    lat = structured_lattice(6, 3, 3, 0.02)
    text = f"""
[coupling]
t_sim = 2e5
[flow]
{material_toml(K_f=K_f, kappa_0=1e-18)}
[flow.solver]
linear = "direct"
jacobian = "{jacobian}"
newton_rtol = 1e-15
newton_ptol = 1e-16
newton_max_iter = 40
{pressure_bcs({"left": 5.0e6, "right": 0.0})}
"""
    solver = run_flow(text, lat.geometry)
    assert solver.last_newton.converged
    r = np.array(solver.last_newton.residuals)
    print(
        f"jacobian = {jacobian}, K_f = {K_f:g}: ||R_k|| / ||R_0|| =",
        np.array2string(r / r[0], precision=2),
    )
    return r / r[0]


def test_exact_jacobian_converges_quadratically():
    r = residual_history("exact")
    big = r[r > 1e-12]
    q = np.log(big[2:] / big[1:-1]) / np.log(big[1:-1] / big[:-2])
    print("observed order:", np.round(q, 2))
    assert q.size >= 1 and q.max() >= 1.8
    assert np.all(big[2:] <= big[1:-1] ** 2)


def test_symmetric_jacobian_is_only_linear():
    r = residual_history("symmetric")
    big = r[r > 1e-12]
    assert np.all(big[1:] / big[:-1] > 0.01)
    assert len(r) > 8


def test_paper_fluid_needs_two_iterations():
    r = residual_history("exact", K_f=2.15e9)
    assert len(r) <= 4 and r[2] < 1e-8
