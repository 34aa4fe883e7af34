"""Linear solvers: same answer from every backend, set-ups reused when they may be.

* ``direct``, ``cg-jacobi`` and ``cg-amg`` give the same pressures after 6
  steps of a cracked, compressible run (openings growing every step) to 1e-7
  of p*: CG stops at cg_rtol 1e-10 / Newton target/10, Newton at rtol 1e-8.
* Factorization reuse (item 3): an uncracked incompressible run (linear, fixed
  dt) factors once for all steps; changing openings refactor every step.
* AMG keeps its hierarchy while openings change a little (1 -> 1.2 um: one
  set-up for 6 steps) and rebuilds when they change a lot (1 -> 100 um: the
  crack's conductance grows 1e6 times; measured 3 set-ups).
* ``auto``: direct up to linalg.AUTO_DIRECT_MAX unknowns, AMG-CG above
  (Jacobi-CG without pyamg), by benchmarks/flow_step.py.
"""

from __future__ import annotations

import numpy as np
import pytest
from reference.flow_reference import material_toml, pressure_bcs, run_flow

from flow_solver import linalg
from flow_solver.synthetic import crack_plane_facets, structured_lattice

P_STAR = 1e6


def case(linear: str, K_f: float, crack_where=None, delta_end: float = 0.0) -> str:
    cracks = ""
    if crack_where is not None:
        cracks = (
            f'[flow.mechanics.crack_opening_normal]\nkind = "table"\n'
            f'times = [0.0, 6e4]\nvalues = [1e-6, {delta_end}]\nwhere = "{crack_where}"\n'
        )
    return f"""
[coupling]
t_sim = 6e4
n_sync = 6
[flow]
{material_toml(K_f=K_f, kappa_0=1e-18)}
[flow.solver]
linear = "{linear}"
{pressure_bcs({"left": P_STAR, "right": 0.0})}
{cracks}
"""


@pytest.fixture(scope="module")
def lattice(tmp_path_factory):
    lat = structured_lattice(8, 4, 4, 0.02)
    where = tmp_path_factory.mktemp("lin") / "crack.npy"
    np.save(where, crack_plane_facets(lat, 2, 1))
    return lat, where


def test_backends_agree(lattice):
    lat, where = lattice
    p = {}
    for lin in ("direct", "cg-jacobi", "cg-amg"):
        s = run_flow(case(lin, 2.15e9, where, 3e-5), lat.geometry)
        p[lin] = s.p.copy()
        print(lin, s.model.linear.stats())
    np.testing.assert_allclose(p["cg-jacobi"], p["direct"], rtol=0, atol=1e-7 * P_STAR)
    np.testing.assert_allclose(p["cg-amg"], p["direct"], rtol=0, atol=1e-7 * P_STAR)


def test_direct_factors_once_for_a_linear_run(lattice):
    lat, _ = lattice
    s = run_flow(case("direct", float("inf")), lat.geometry)
    assert s.n_steps == 6 and s.model.linear.n_setups == 1


def test_direct_refactors_when_openings_change(lattice):
    lat, where = lattice
    s = run_flow(case("direct", float("inf"), where, 3e-5), lat.geometry)
    assert s.model.linear.n_setups == 6


def test_amg_keeps_its_hierarchy_while_it_works(tmp_path):
    # large enough for a real hierarchy (more unknowns than pyamg's coarse grid)
    lat = structured_lattice(16, 8, 8, 0.02)
    where = tmp_path / "crack.npy"
    np.save(where, crack_plane_facets(lat, 2, 4))
    small = run_flow(case("cg-amg", float("inf"), where, 1.2e-6), lat.geometry)
    big = run_flow(case("cg-amg", float("inf"), where, 1e-4), lat.geometry)
    print(
        "AMG set-ups: small opening change",
        small.model.linear.n_setups,
        "large",
        big.model.linear.n_setups,
    )
    assert small.model.linear.n_setups < 6
    assert big.model.linear.n_setups > small.model.linear.n_setups


def test_auto_choice():
    n = linalg.AUTO_DIRECT_MAX
    assert linalg.resolve_backend("auto", n) == "direct"
    assert linalg.resolve_backend("auto", n + 1) == (
        "cg-jacobi" if linalg.pyamg is None else "cg-amg"
    )
    assert linalg.resolve_backend("cg-jacobi", 10) == "cg-jacobi"
