"""AMG set-up reuse: a changed matrix of the same pattern keeps the hierarchy's
splittings and interpolations and redoes only the Galerkin products.

* Same answer: a run whose crack opens from 1 um to 100 um over 6 steps (the
  crack's cubic-law conductance grows 1e6 times: 3 of the 6 steps need a new
  set-up, the others keep the hierarchy, linalg.REUSE_*) gives the same pressures with the refresh as with a hierarchy built
  from scratch each time, to 1e-7 of p* (CG stops at cg_rtol 1e-10 / Newton's
  target over 10, Newton at rtol 1e-8: both runs are converged far below it).
* Fewer set-ups: the refreshing run builds one hierarchy and refreshes it for
  the other set-ups; the other builds at every set-up (measured: 1 build + 2
  refreshes, 0.21 s of set-up, against 3 builds, 0.62 s; 63 CG iterations each).
* The refresh itself: the coarse operators are exactly R A P of the new matrix
  on the kept P, and a refreshed hierarchy that no longer fits (a region whose
  couplings are 1e8 times stronger where there was none) is rebuilt within the
  solve once CG exceeds its budget (2 x + 10 the iterations of the last build),
  and the answer meets CG's own stopping rule (1e-10 ||b||, asserted at 1e-9
  ||b||: the rule is on the recursive residual, this on the true one, plus
  the rounding of B x itself, see assert_solves). A kept
  hierarchy (the model's `setup_still_good`) that runs out of budget is
  refreshed on the current matrix before anything is built.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse.linalg as spla
from reference.flow_reference import material_toml, pressure_bcs, run_flow

from flow_solver import linalg
from flow_solver.synthetic import crack_plane_facets, structured_lattice

P_STAR = 1e6


def case(where) -> str:
    return f"""
[coupling]
t_sim = 6e4
n_sync = 6
[flow]
{material_toml(K_f=float("inf"), kappa_0=1e-18)}
[flow.solver]
linear = "cg-amg"
{pressure_bcs({"left": P_STAR, "right": 0.0})}
[flow.mechanics.crack_opening_normal]
kind = "table"
times = [0.0, 6e4]
values = [1e-6, 1e-4]
where = "{where}"
"""


@pytest.fixture(scope="module")
def lattice(tmp_path_factory):
    # more unknowns than pyamg's coarse grid (500): a real hierarchy of 3 levels
    lat = structured_lattice(24, 12, 12, 0.02)
    where = tmp_path_factory.mktemp("reuse") / "crack.npy"
    np.save(where, crack_plane_facets(lat, 0, 12))
    return lat, where


def test_refresh_same_answer_fewer_builds(lattice, monkeypatch):
    lat, where = lattice
    refreshed = run_flow(case(where), lat.geometry)
    make = linalg.make_solver

    def build_always(name, n, rtol=1e-10, max_iter=10_000):
        assert make(name, n, rtol, max_iter).name == "cg-amg"
        return linalg.AMGCG(rtol, max_iter, refresh=False)

    monkeypatch.setattr(linalg, "make_solver", build_always)
    built = run_flow(case(where), lat.geometry)
    a, b = refreshed.model.linear, built.model.linear
    print("refresh:", a.stats(), "\nbuild:", b.stats())
    np.testing.assert_allclose(refreshed.p, built.p, rtol=0, atol=1e-7 * P_STAR)
    assert b.n_builds == b.n_setups >= 3 and b.n_refreshes == 0
    assert a.n_setups == b.n_setups
    assert a.n_builds <= 2 and a.n_refreshes == a.n_setups - a.n_builds


def high_conductivity_region(A, rows, factor):
    """``A`` with the couplings inside ``rows`` ``factor`` times stronger (same pattern)."""
    B = A.copy().tocsr()
    row_of = np.repeat(np.arange(B.shape[0]), np.diff(B.indptr))
    inside = np.zeros(B.shape[0], dtype=bool)
    inside[rows] = True
    off = (row_of != B.indices) & inside[row_of] & inside[B.indices]
    extra = np.zeros(B.shape[0])
    np.add.at(extra, row_of[off], -(factor - 1.0) * B.data[off])  # off-diagonals are < 0
    B.data[off] *= factor
    diag = row_of == B.indices
    B.data[diag] += extra[row_of[diag]]
    return B


def assert_solves(B, x, rhs):
    """``B x = rhs`` to CG's rule (1e-10 ||rhs||) with 10x margin, plus the rounding of
    ``B x`` itself (about 7 eps (|B| |x|)_i a row; 1e-13 leaves 100x margin: B's
    entries span 1e8 here)."""
    r = np.abs(B @ x - rhs)
    bound = 1e-9 * np.linalg.norm(rhs) + 1e-13 * (abs(B) @ np.abs(x))
    assert np.all(r <= bound), (r / bound).max()


def test_galerkin_refresh_is_rap_and_still_solves(lattice):
    lat, where = lattice
    s = run_flow(case(where).replace("values = [1e-6, 1e-4]", "values = [0.0, 0.0]"), lat.geometry)
    A = s.model.pattern.matrix(s.model._ws["data"]).copy().tocsr()
    lin = linalg.AMGCG(1e-10, 10_000)
    lin.setup(A)
    rhs = np.random.default_rng(1).standard_normal(A.shape[0]) * A.diagonal()
    lin.solve(rhs)
    assert len(lin._ml.levels) >= 2
    # a region 1e8 times more conductive where there was none: same pattern
    B = high_conductivity_region(A, np.arange(A.shape[0] // 3), 1e8)
    assert abs(B - B.T).max() <= 1e-12 * abs(B).max()
    lin.setup(B)
    assert (lin.n_builds, lin.n_refreshes) == (1, 1)
    lv = lin._ml.levels
    for fine, coarse in zip(lv[:-1], lv[1:], strict=True):
        np.testing.assert_allclose(
            coarse.A.toarray(), (fine.R @ fine.A @ fine.P).toarray(), rtol=1e-14, atol=0
        )
    x = lin.solve(rhs)
    assert lin.n_builds == 2  # the refresh ran out of budget: built again, solved
    exact = spla.spsolve(B.tocsc(), rhs)
    assert_solves(B, x, rhs)
    print(
        "after the new region:",
        lin.stats(),
        "iterations",
        lin.last_iterations,
        "max |x - LU| / max |LU|",
        np.abs(x - exact).max() / np.abs(exact).max(),
    )


def test_kept_hierarchy_that_runs_out_is_refreshed_first(lattice):
    lat, where = lattice
    s = run_flow(case(where).replace("values = [1e-6, 1e-4]", "values = [0.0, 0.0]"), lat.geometry)
    A = s.model.pattern.matrix(s.model._ws["data"]).copy().tocsr()
    lin = linalg.AMGCG(1e-10, 10_000)
    lin.setup(A)
    rhs = np.random.default_rng(2).standard_normal(A.shape[0]) * A.diagonal()
    lin.solve(rhs)
    B = high_conductivity_region(A, np.arange(A.shape[0] // 3), 1e8)
    lin.set_operator(B)  # what the model does while setup_still_good holds
    x = lin.solve(rhs)
    print("kept, then:", lin.stats())
    assert lin.n_refreshes == 1  # tried before any new build
    assert_solves(B, x, rhs)
