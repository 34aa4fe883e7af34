"""Flow terms and the element kernel against their definitions and a naive twin.

* Cubic law (Eq. 15): one crack of uniform opening through both sides gives
  exactly ``l_f delta^3 / 12`` (series of equal resistances); a closed side
  (I_c = 0, also from a negative opening) gives kappa_c = 0 exactly, with no
  division by zero; boundary-layer elements use their one side.
* Density: rho / rho_0 = 1 + (p - p_0)/K_f, and K_f = inf gives 1 exactly.
* Kernel twin: residual of ``flow_solver.assembly`` vs the paper's matrix form
  written element by element in tests/reference/flow_reference.py, on a small
  structured lattice with random pressures, strains and openings, both
  variants; rtol 1e-12 (the same sums in another order).
* Jacobian: kernel values vs central finite differences of the twin residual;
  rtol 1e-6 relative to the largest entry (FD truncation with h = 1e-6 p).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from reference import flow_reference as ref

from flow_solver.assembly import (
    StepInputs,
    assemble,
    crack_state,
)
from flow_solver.synthetic import structured_lattice
from flow_solver.terms.cubic_law import (
    SERIES_LENGTHS,
    SERIES_PAPER,
    crack_conductance_area,
    crack_permeability,
    side_conductance,
)
from flow_solver.terms.density import FluidParams, face_relative_density, relative_density
from flow_solver.terms.permeability import effective_permeability


def test_cubic_law_uniform_crack_is_parallel_plate():
    delta, lf = 1e-4, 0.02
    I = side_conductance(lf, 0.0, 0.0, delta, 0.0, 0.0)
    for g1 in (0.1, 0.5, 0.9):
        for mode in (SERIES_LENGTHS, SERIES_PAPER):
            assert_allclose(
                crack_conductance_area(I, I, g1, 1 - g1, False, mode),
                lf * delta**3 / 12.0,
                rtol=1e-14,
            )


def test_cubic_law_series_weights_by_length():
    # side 1 twice as open (8x conductance), 30% of the length: R = 0.3/8I + 0.7/I
    I = 1e-15
    got = crack_conductance_area(8 * I, I, 0.3, 0.7, False, SERIES_LENGTHS)
    assert_allclose(got, 1.0 / (12.0 * (0.3 / (8 * I) + 0.7 / I)), rtol=1e-14)
    paper = crack_conductance_area(8 * I, I, 0.3, 0.7, False, SERIES_PAPER)
    assert_allclose(paper, 1.0 / (12.0 * (0.7 / (8 * I) + 0.3 / I)), rtol=1e-14)


@pytest.mark.parametrize("I1,I2", [(0.0, 1e-15), (1e-15, 0.0), (0.0, 0.0)])
def test_cubic_law_zero_opening_limits_are_exact(I1, I2):
    with np.errstate(all="raise"):
        assert crack_conductance_area(I1, I2, 0.5, 0.5, False, SERIES_LENGTHS) == 0.0
        assert crack_conductance_area(I1, I2, 0.5, 0.5, False, SERIES_PAPER) == 0.0
        assert crack_permeability(I1, I2, 0.5, 0.5, 0.0, False, SERIES_LENGTHS) == 0.0


def test_cubic_law_boundary_layer_one_sided():
    I = 2e-15
    assert_allclose(
        crack_conductance_area(I, 0.0, 1.0, 0.0, True, SERIES_LENGTHS), I / 12, rtol=1e-14
    )
    assert crack_conductance_area(0.0, 0.0, 1.0, 0.0, True, SERIES_LENGTHS) == 0.0


def test_negative_openings_do_not_count():
    lat = structured_lattice(2, 1, 1, 0.1)
    g = lat.geometry
    op = np.full(g.n_facets, -1e-4)
    vc, kc = crack_state(g, op)
    assert np.all(vc == 0.0) and np.all(kc == 0.0)


def test_density_and_permeability():
    fl = FluidParams(rho_0=1000.0, mu_f=1e-3, K_f=2e9, p_0=1e5)
    assert_allclose(relative_density(1e5 + 2e6, fl.p_0, fl.inv_K_f), 1.001, rtol=1e-14)
    assert FluidParams(1000.0, 1e-3, math.inf).inv_K_f == 0.0
    assert relative_density(5e7, 0.0, 0.0) == 1.0
    assert_allclose(face_relative_density(1.0, 2.0, 0.25, 0.75), 0.75 * 1 + 0.25 * 2)
    assert_allclose(effective_permeability(1.0, 1e-18, 1e-18, 1e-3), 2e-15, rtol=1e-14)


def _setup(seed, variant):
    rng = np.random.default_rng(seed)
    g, pat = ref.small_lattice()
    mat = dict(b=0.7, M_b=2e9, K_f=3e7, kappa_0=1e-15, mu_f=1e-3, p_0=1e5)
    kp = ref.kernel_params(mat, variant)
    op_old = rng.uniform(-1e-5, 2e-5, g.n_facets)
    op_new = op_old + rng.uniform(0, 1e-5, g.n_facets)
    vc_old, _ = crack_state(g, op_old)
    vc_new, kc = crack_state(g, op_new)
    rv, rkc = ref.crack_state(g, op_new)
    assert_allclose(vc_new, rv, rtol=1e-13, atol=1e-300)
    assert_allclose(kc, rkc, rtol=1e-13, atol=1e-300)
    p_old = rng.uniform(0, 2e6, g.n_nodes)
    p = rng.uniform(0, 2e6, g.n_nodes)
    step = StepInputs(
        p_old=p_old,
        ev_old=rng.normal(0, 1e-4, g.n_tets),
        ev_new=rng.normal(0, 1e-4, g.n_tets),
        vc_old=vc_old,
        vc_new=vc_new,
        crack_cond=kc,
        dt=3.0,
    )
    return g, pat, kp, mat, step, p


@pytest.mark.parametrize("variant", ["full", "averaged"])
def test_kernel_matches_naive_twin(variant):
    g, pat, kp, mat, step, p = _setup(1, variant)
    out = assemble(g, pat, kp, step, p, symmetric=False)

    def fun(pp):
        return ref.residual(
            g,
            pat.active,
            mat,
            pp,
            step.p_old,
            step.ev_old,
            step.ev_new,
            step.vc_old,
            step.vc_new,
            step.crack_cond,
            step.dt,
            variant,
        )

    ref.assert_kernel_matches(out, pat, fun, p)
    # the symmetric (Picard-in-density) matrix is symmetric
    out_s = assemble(g, pat, kp, step, p, symmetric=True)
    Js = pat.matrix(out_s["data"]).toarray()
    assert_allclose(Js, Js.T, rtol=1e-13, atol=1e-13 * np.abs(Js).max())
    assert_allclose(out_s["residual"], out["residual"], rtol=1e-14)


def test_pattern_positions_cover_every_entry():
    g, pat, kp, mat, step, p = _setup(2, "full")
    n = pat.n_free
    assert pat.indptr[-1] == pat.nnz and pat.indptr.size == n + 1
    used = np.zeros(pat.nnz, dtype=bool)
    used[pat.pos[pat.pos >= 0]] = True
    assert used.all()
