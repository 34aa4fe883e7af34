"""The numba facet kernel against its naive plain-Python twin on random strain paths.

Reference: tests/reference/mech_law_reference.py, written from the equations
with trigonometric sigma_0(omega) and explicit if/else per regime. The kernel
uses algebraic sin/cos, a cancellation-free sigma_0 and skips boundaries that
cannot be active, so the two must agree to round-off: rtol 1e-8 on tractions,
with atol 1e-6 Pa (1e-12 of the strengths) for values that should be zero.
Random walks visit tension, softening, unloading of damaged facets, crack
closure, compaction and frictional slip; each path is checked for having visited those regimes,
so the comparison cannot pass on elastic steps alone.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from numpy.testing import assert_allclose
from reference.mech_law_reference import new_state, update

from mech_solver.law import (
    H_EN_MAX,
    H_WORK,
    MaterialParams,
    facet_update,
    init_history,
    update_facets,
)
from mech_solver.law.tension_shear import _boundary, tensile_boundary

BASE = MaterialParams(
    rho_s=2400.0,
    E0=4.0e10,
    alpha=0.25,
    sigma_t=4.0e6,
    l_t=0.12,
    r_st=2.7,
    n_t=0.2,
    sigma_c0=3.0e7,
    H_c0=0.4,
    H_c1=0.1,
    kappa_c0=4.0,
    kappa_c1=1.0,
    kappa_c2=5.0,
    kappa_c3=0.1,
    mu_0=0.2,
    mu_inf=0.05,
    sigma_N0=6.0e7,
)

VARIANTS = {
    "decks": BASE,
    "softening-unloading": replace(BASE, r_s=0.05, k_t=0.6, k_d=1.8, beta=0.3),
    "eq7-friction": replace(BASE, mu_inf=0.2, kappa_c3=0.0),
}


def random_path(rng, n, scale):
    steps = rng.normal(scale=scale, size=(n, 3)) * np.array([1.0, 1.5, 1.5])
    drift = rng.normal(scale=0.3 * scale, size=3)
    return np.cumsum(steps + drift, axis=0)


@pytest.mark.parametrize("name", list(VARIANTS))
@pytest.mark.slow
def test_kernel_matches_twin_on_random_paths(name):
    P = VARIANTS[name]
    p = P.to_array()
    rng = np.random.default_rng(sum(map(ord, name)))  # fixed per variant
    e0 = P.sigma_t / P.E0
    visited = set()
    for f in range(12):
        ell = rng.uniform(0.2, 1.3) * P.l_t if f % 4 == 3 else rng.uniform(0.02, 0.5) * P.l_t
        strains = random_path(rng, 400, 0.6 * e0)
        eV = 0.5 * strains[:, 0] + rng.normal(scale=0.2 * e0, size=len(strains)).cumsum() * 0.1
        h = init_history(1, P)[0]
        out = np.zeros(6)
        ref = new_state()
        t_prev = 0.0
        eN_prev = 0.0
        for k in range(len(strains)):
            eN, eM, eL = strains[k]
            facet_update(eN, eM, eL, eV[k], ell, p, h, out)
            want = update(P, ref, eN, eM, eL, eV[k], ell)
            assert_allclose(out[:3], want[:3], rtol=1e-8, atol=1e-6, err_msg=f"facet {f} step {k}")
            assert_allclose(out[3:6], want[3:6], rtol=1e-8, atol=1e-14)
            if eN > 0 and np.sqrt(eN**2 + P.alpha * (eM**2 + eL**2)) > 2 * e0:
                visited.add("softening")
            if eN > 0 and out[0] == 0.0:
                visited.add("open crack")
            if eN > 0 and h[H_EN_MAX] > 3 * e0 and 0.0 < out[0] < t_prev:
                visited.add("damaged unloading")
            if out[0] < -P.sigma_c0 * (1 - 1e-9):
                visited.add("compaction")
            if eN <= 0 and np.hypot(out[1], out[2]) > P.r_st * P.sigma_t:
                visited.add("friction")
            if eN > 0 >= eN_prev and h[H_EN_MAX] > e0:
                # the kernel rebuilds its H_Q (sigma - E0 e) from the compression step's
                # tractions here; everywhere else it carries it from the last tension step
                visited.add("damaged facet reopened after compression")
            t_prev = out[0]
            eN_prev = eN
        assert_allclose(h[H_WORK], ref["W"], rtol=1e-8, atol=1e-6)
    assert {
        "softening",
        "open crack",
        "damaged unloading",
        "compaction",
        "friction",
        "damaged facet reopened after compression",
    } <= visited, visited


@pytest.mark.slow
def test_parallel_wrapper_matches_single_facet_calls():
    P = VARIANTS["softening-unloading"]
    p = P.to_array()
    rng = np.random.default_rng(3)
    n = 500
    e0 = P.sigma_t / P.E0
    hist = init_history(n, P)
    hist1 = init_history(n, P)
    ell = rng.uniform(0.01, 0.1, size=n)
    strain = np.zeros((n, 3))
    out1 = np.zeros(6)
    for _ in range(30):
        strain += rng.normal(scale=e0, size=(n, 3))
        eV = strain[:, 0] / 3
        out = update_facets(strain, eV, ell, p, hist)
        for i in range(n):
            facet_update(strain[i, 0], strain[i, 1], strain[i, 2], eV[i], ell[i], p, hist1[i], out1)
            assert_allclose(out[i], out1, rtol=0, atol=0)
    assert_allclose(hist, hist1, rtol=0, atol=0)


def test_wrapper_rejects_bad_shapes():
    p = BASE.to_array()
    hist = init_history(4)
    with pytest.raises(ValueError, match="strain"):
        update_facets(np.zeros((4, 2)), np.zeros(4), np.ones(4), p, hist)
    with pytest.raises(ValueError, match="hist"):
        update_facets(np.zeros((4, 3)), np.zeros(4), np.ones(4), p, init_history(3))
    with pytest.raises(ValueError, match="ell"):
        update_facets(np.zeros((4, 3)), np.zeros(4), np.zeros(4), p, hist)


@pytest.mark.parametrize("name", list(VARIANTS))
@pytest.mark.slow
def test_bounded_shortcut_gives_the_exact_effective_stress(name):
    """The kernel skips the exact sigma_bt when a lower bound shows it cannot cap the
    trial; the capped stress must equal the one with the exact boundary (exactly:
    the bound is below sigma_bt, so min(trial, sigma_bt) = trial there), and the
    shortcut must really be taken on part of the samples."""
    P = VARIANTS[name]
    p = P.to_array()
    rng = np.random.default_rng(11)
    e0 = P.sigma_t / P.E0
    skipped = 0
    for _ in range(4000):
        eN = abs(rng.normal(scale=3 * e0))
        eT2 = rng.normal(scale=2 * e0) ** 2 + rng.normal(scale=2 * e0) ** 2
        eps = np.sqrt(eN**2 + P.alpha * eT2)
        eps_max = eps * rng.uniform(1.0, 4.0)
        ell = rng.uniform(0.05, 1.2) * P.l_t
        trial = rng.uniform(-0.2, 1.2) * P.sigma_t * rng.choice([1.0, 0.1, 0.01])
        exact = tensile_boundary(eN, eT2, 1.0 / eps, eps, eps_max, ell, p)
        fast = _boundary(eN, eT2, 1.0 / eps, eps, eps_max * eps_max, ell, p, trial)
        skipped += fast == np.inf
        assert min(max(trial, 0.0), fast) == min(max(trial, 0.0), exact)
    assert 200 < skipped < 3800, skipped
