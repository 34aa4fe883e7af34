"""Single-facet tests of the LDPM constitutive law against hand-computed values.

What is compared and why the tolerances are what they are:

- Elastic (Eq. 2) and ``elastic_only``: exact linear response, rtol 1e-12 (round-off).
- Pure tension (Eqs. 3-4): the peak is sigma_t at e_N = sigma_t/E0 and the
  softening branch is sigma_t exp(-H_t (e - e_0)/sigma_t) with
  H_t = 2 E0/(l_t/ell - 1); checked to rtol 1e-6 (the path's strain steps
  are exact points of the curve, so only round-off and the one step that
  crosses the peak differ). Dissipated energy per unit area, ell * integral
  t_N de_N, equals G_t = l_t sigma_t^2/(2 E0) within 1% (the issue's
  requirement): the path is integrated by the trapezoidal rule with 40000
  steps up to a strain where the exponential tail still holds less than 0.1%
  of G_t, so discretisation and truncation errors stay well below 1%.
- Pure shear: e_N = 0 uses the friction regime with t_N = 0, capped at
  sigma_s = r_st sigma_t; at a small positive angle omega the fracture regime
  peaks at sqrt(alpha) sigma_0(omega) cos(omega) in shear, with sigma_0 from
  Eq. 4 (C2011 form) evaluated independently with trigonometry here (rtol 1e-3:
  the peak is sampled on a strain grid of 2000 points in the pre-peak range).
- Mixed mode (Eqs. 3-4): on proportional paths at omega = 0.2 .. 1.5 the effective
  stress follows sigma_0(omega) exp(-H_0(omega) (e - e_0)/sigma_0) with
  H_0 = H_s/alpha + (H_t - H_s/alpha)(2 omega/pi)^n_t, for r_s = 0 and > 0;
  rtol 1e-9 (the strain grid contains e_0, so only round-off differs).
- Shear softening (r_s > 0): pure shear softens as sigma_s exp(-H_s <e_T - sigma_s/E_T>/sigma_s)
  both at e_N = 0 (friction regime) and at e_N = 0+ (fracture regime, omega -> 0),
  rtol 1e-9.
- Compaction (Eq. 6): hydrostatic compression (C2011's e_V = dV/(3 V0) equals e_N,
  e_D = 0) yields at sigma_c0, hardens linearly with H_c0 E0 up to e_c1 and
  exponentially after; deviatoric strain lowers H_c as in H_c(r_DV); unloading
  with E_d = k_d E0; closed-form values to rtol 1e-9.
- Friction: under a fixed normal traction the shear traction is capped at
  sigma_bs(t_N) (rtol 1e-9), Eq. 7 for mu_inf = mu_0; unloading is elastic and
  reversed slip yields at -sigma_bs.
- Unloading/reloading in tension: slope E0 down to zero stress, the opening
  kept, k_t = 1 reloads from the unloading line's zero, k_t = 0 at once; back
  on the softening boundary beyond; rtol 1e-6 / one strain step.
- History: the stored extremes and last strains are exactly those of the path.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from numpy.testing import assert_allclose

from mech_solver.law import (
    H_EN,
    H_EN_MAX,
    H_EN_MIN,
    H_ET2_MAX,
    H_WORK,
    MaterialParams,
    facet_update,
    init_history,
)
from mech_solver.law.kernel import H_EL, H_EM

BASE = MaterialParams(
    rho_s=2400.0,
    E0=4.0e10,
    alpha=0.25,
    sigma_t=4.0e6,
    l_t=0.12,
    r_st=2.7,
    n_t=0.2,
    sigma_c0=1.0e8,
    H_c0=0.4,
    H_c1=0.1,
    kappa_c0=4.0,
    kappa_c1=1.0,
    kappa_c2=5.0,
    kappa_c3=0.1,
    mu_0=0.2,
    mu_inf=0.0,
    sigma_N0=6.0e8,
)
ELL = 0.012  # [m] edge length, l_t / ell = 10


def run_path(params, strains, eV=None, ell=ELL):
    """Drive one facet along strains (n, 3); returns tractions (n, 3), openings, history."""
    p = params.to_array()
    h = init_history(1, params)[0]
    out = np.zeros(6)
    n = len(strains)
    if eV is None:
        eV = np.zeros(n)
    t = np.empty((n, 3))
    d = np.empty((n, 3))
    for k in range(n):
        facet_update(strains[k, 0], strains[k, 1], strains[k, 2], eV[k], ell, p, h, out)
        t[k] = out[:3]
        d[k] = out[3:6]
    return t, d, h


def path(*columns):
    return np.column_stack(columns)


def trapz(y, x):
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(x)))


# --------------------------------------------------------------------------- elastic
@pytest.mark.slow
def test_elastic_below_strength_follows_eq2():
    e = np.linspace(0.0, 0.5, 50)[:, None] * np.array([[1e-4 * 0.3, 2e-5, -1e-5]])
    t, d, _ = run_path(BASE, e)
    E0, ET = BASE.E0, BASE.alpha * BASE.E0
    assert_allclose(t, e * np.array([E0, ET, ET]), rtol=1e-12, atol=1e-6)
    assert_allclose(d, 0.0, atol=1e-18)


@pytest.mark.slow
def test_elastic_only_is_linear_far_beyond_strength():
    P = replace(BASE, elastic_only=True)
    rng = np.random.default_rng(1)
    e = rng.normal(scale=5e-3, size=(200, 3))  # ~ 50 x the tensile strain at peak
    t, d, h = run_path(P, e)
    E0, ET = P.E0, P.alpha * P.E0
    assert_allclose(t, e * np.array([E0, ET, ET]), rtol=1e-12)
    assert_allclose(d, 0.0, atol=1e-15)
    # no dissipation: work density equals the elastic energy of the last state
    U = 0.5 * (t[-1, 0] ** 2 / E0 + (t[-1, 1] ** 2 + t[-1, 2] ** 2) / ET)
    assert_allclose(h[H_WORK], U, rtol=1e-9)


# --------------------------------------------------------------------------- tension
def test_pure_tension_peak_and_softening_curve():
    E0, st = BASE.E0, BASE.sigma_t
    e0 = st / E0
    Ht = 2 * E0 / (BASE.l_t / ELL - 1)
    eN = np.concatenate([np.linspace(0, e0, 1001)[1:], e0 + np.linspace(0, 20 * e0, 2001)[1:]])
    z = np.zeros_like(eN)
    t, d, _ = run_path(BASE, path(eN, z, z))
    assert_allclose(t[:, 1:], 0.0, atol=1e-12)
    assert_allclose(t[:, 0].max(), st, rtol=1e-12)
    assert_allclose(eN[np.argmax(t[:, 0])], e0, rtol=1e-12)
    pre = eN <= e0
    assert_allclose(t[pre, 0], E0 * eN[pre], rtol=1e-12)
    post = eN > e0
    expect = st * np.exp(-Ht * (eN[post] - e0) / st)
    assert_allclose(t[post, 0], expect, rtol=1e-6)
    # crack opening, Eq. 5
    assert_allclose(d[:, 0], ELL * (eN - t[:, 0] / E0), rtol=1e-12, atol=1e-18)
    assert d[post, 0].min() > 0.0


@pytest.mark.parametrize("ell", [0.004, 0.012, 0.06, 0.2])
def test_pure_tension_dissipates_G_t(ell):
    """ell * integral t_N de_N -> G_t within 1%, for short and long edges.

    ell = 0.2 m > l_t exercises the long-edge guard (H_t capped, strength lowered).
    """
    P = BASE
    E0 = P.E0
    st, e0 = P.sigma_t, P.sigma_t / E0
    q = max(P.l_t / ell, 1 / 0.99)
    st_f = st * math.sqrt(min(0.99 * P.l_t / ell, 1.0))
    Ht = 2 * E0 / (q - 1)
    # strain where the tail beyond holds < 0.1 % of G_t: exp(-Ht x / st) = 1e-3
    e_end = st_f / E0 + 7.0 * st_f / Ht + e0
    eN = np.linspace(0.0, e_end, 40001)
    z = np.zeros_like(eN)
    t, _, h = run_path(P, path(eN, z, z), ell=ell)
    G = ell * trapz(t[:, 0], eN)
    assert_allclose(G, P.G_t, rtol=0.01)
    # the kernel's own work density tells the same
    assert_allclose(ell * h[H_WORK], G, rtol=1e-9)


# --------------------------------------------------------------------------- shear
def test_pure_shear_at_zero_normal_strain_caps_at_cohesion():
    ET = BASE.alpha * BASE.E0
    ss = BASE.r_st * BASE.sigma_t
    eM = np.linspace(0, 3 * ss / ET, 3001)
    z = np.zeros_like(eM)
    t, d, _ = run_path(BASE, path(z, eM, z))
    assert_allclose(t[:, 0], 0.0, atol=0)
    assert_allclose(t[:, 1].max(), ss, rtol=1e-12)
    el = eM <= ss / ET
    assert_allclose(t[el, 1], ET * eM[el], rtol=1e-12)
    assert_allclose(t[~el, 1], ss, rtol=1e-12)  # perfectly plastic (friction, t_N = 0)
    assert_allclose(d[-1, 1], ELL * (eM[-1] - ss / ET), rtol=1e-9)


@pytest.mark.parametrize("omega", [1e-5, 0.05, 0.5, 1.2])
def test_shear_dominated_fracture_peak_follows_eq4(omega):
    """Proportional path at angle omega: peak from Eq. 4; -> r_st sigma_t as omega -> 0."""
    a = BASE.alpha
    # e_N / (sqrt(alpha) e_T) = tan(omega)
    eT_unit = 1.0
    eN_unit = math.tan(omega) * math.sqrt(a) * eT_unit
    s, c = math.sin(omega), math.cos(omega)
    r = BASE.r_st
    sig0 = BASE.sigma_t * (-s + math.sqrt(s * s + 4 * a * c * c / r**2)) / (2 * a * c * c / r**2)
    eps_unit = math.hypot(eN_unit, math.sqrt(a) * eT_unit)
    lam = np.linspace(0, 3 * sig0 / BASE.E0 / eps_unit, 6001)[1:]
    t, _, _ = run_path(BASE, path(lam * eN_unit, lam * eT_unit, 0 * lam))
    tau_peak = t[:, 1].max()
    assert_allclose(tau_peak, math.sqrt(a) * sig0 * c, rtol=1e-3)
    assert_allclose(t[np.argmax(t[:, 1]), 0], sig0 * s, rtol=1e-3)
    if omega < 1e-3:  # the omega -> 0 limit of Eq. 4 is the shear strength r_st sigma_t
        assert_allclose(tau_peak, r * BASE.sigma_t, rtol=1e-3)


@pytest.mark.parametrize("omega,r_s", [(0.2, 0.0), (0.8, 0.0), (0.8, 0.05), (1.5, 0.02)])
def test_mixed_mode_softening_follows_H0(omega, r_s):
    """Proportional path at angle omega past the peak: the effective stress follows
    Eq. 3 with H_0 = H_s/alpha + (H_t - H_s/alpha)(2 omega/pi)^n_t, H_s = r_s E0."""
    P = replace(BASE, r_s=r_s)
    a, E0 = P.alpha, P.E0
    s, c = math.sin(omega), math.cos(omega)
    # unit effective strain: e_N = sin w, e_T = cos w / sqrt(alpha); tan w = e_N / (sqrt(a) e_T)
    eN_u, eT_u = s, c / math.sqrt(a)
    r = P.r_st
    sig0 = P.sigma_t * (-s + math.sqrt(s * s + 4 * a * c * c / r**2)) / (2 * a * c * c / r**2)
    e0 = sig0 / E0
    Ht = 2 * E0 / (P.l_t / ELL - 1)
    Hs = r_s * E0
    H0 = Hs / a + (Ht - Hs / a) * (2 * omega / math.pi) ** P.n_t
    lam = np.concatenate(
        [np.linspace(0, e0, 501)[1:], e0 + np.linspace(0, 4 * sig0 / H0, 2001)[1:]]
    )
    t, d, _ = run_path(P, path(lam * eN_u, lam * eT_u * 0.6, lam * eT_u * 0.8))
    teff = np.sqrt(t[:, 0] ** 2 + (t[:, 1] ** 2 + t[:, 2] ** 2) / a)
    expect = np.where(lam <= e0, E0 * lam, sig0 * np.exp(-H0 * (lam - e0) / sig0))
    assert_allclose(teff, expect, rtol=1e-9)
    # direction: t_N = sin w t, t_T = sqrt(alpha) cos w t (tractions parallel to alpha-weighted strain)
    assert_allclose(t[:, 0], s * teff, rtol=1e-9)
    assert_allclose(np.hypot(t[:, 1], t[:, 2]), math.sqrt(a) * c * teff, rtol=1e-9)
    # Eq. 5 openings grow in the same proportion as the strains
    assert_allclose(
        d[-1],
        ELL
        * (
            lam[-1] * np.array([eN_u, 0.6 * eT_u, 0.8 * eT_u])
            - t[-1] / np.array([E0, a * E0, a * E0])
        ),
        rtol=1e-9,
    )


@pytest.mark.parametrize("eN", [0.0, 1e-300])
def test_shear_softening_with_r_s_is_the_same_in_both_regimes(eN):
    """Pure shear with H_s = r_s E0 > 0: cohesion sigma_s exp(-H_s <e_T - sigma_s/E_T> / sigma_s).

    At e_N = 0 the friction regime applies (C2011's cohesion damage with
    e_max / sqrt(alpha) = e_T); at e_N = +1e-300 (omega ~ 1e-297) the fracture
    regime with H_0 = H_s/alpha (the (2 omega/pi)^n_t term is ~1e-60): both
    reduce to the same curve (hand algebra), rtol 1e-9 (round-off). With
    n_t = 0.2 the limit is slow: at omega = 1e-9 H_0 still differs by 0.2 %.
    """
    P = replace(BASE, r_s=0.05)
    ET = P.alpha * P.E0
    ss = P.r_st * P.sigma_t
    Hs = P.r_s * P.E0
    eT = np.concatenate(
        [np.linspace(0, ss / ET, 401)[1:], ss / ET + np.linspace(0, 5 * ss / Hs, 2001)[1:]]
    )
    t, _, _ = run_path(P, path(np.full_like(eT, eN), eT, 0 * eT))
    expect = np.where(eT <= ss / ET, ET * eT, ss * np.exp(-Hs * (eT - ss / ET) / ss))
    assert_allclose(t[:, 1], expect, rtol=1e-9)


def test_history_keeps_the_extreme_strains():
    rng = np.random.default_rng(5)
    e = np.cumsum(rng.normal(scale=3e-5, size=(300, 3)), axis=0)
    _, _, h = run_path(BASE, e)
    assert h[H_EN_MAX] == max(e[:, 0].max(), 0.0)
    assert h[H_EN_MIN] == min(e[:, 0].min(), 0.0)
    assert_allclose(h[H_ET2_MAX], (e[:, 1] ** 2 + e[:, 2] ** 2).max(), rtol=1e-15)
    assert_allclose(h[[H_EN, H_EM, H_EL]], e[-1], rtol=0)


# --------------------------------------------------------------------------- compaction
def test_compaction_yield_hardening_rehardening():
    """Hydrostatic compression e_ij = -x delta_ij: e_N = -x, dV/V0 = -3x, so C2011's
    e_V = dV/(3 V0) = -x and e_D = 0 (r_DV = 0, H_c = H_c0). Yield at x = e_c0,
    linear hardening to e_c1, exponential rehardening beyond (Eq. 6)."""
    P = BASE
    E0 = P.E0
    ec0 = P.sigma_c0 / E0
    ec1 = P.kappa_c0 * ec0
    Hc0 = P.H_c0 * E0
    eN = -np.linspace(0, 8 * ec0, 8001)[1:]
    z = np.zeros_like(eN)
    t, _, _ = run_path(P, path(eN, z, z), eV=3.0 * eN)
    x = -eN
    sc1 = P.sigma_c0 + (ec1 - ec0) * Hc0
    expect = np.where(
        x <= ec0,
        E0 * x,
        np.where(x <= ec1, P.sigma_c0 + (x - ec0) * Hc0, sc1 * np.exp((x - ec1) * Hc0 / sc1)),
    )
    assert_allclose(-t[:, 0], expect, rtol=1e-9)
    # hardening slope between e_c0 and e_c1 is H_c0 E0
    m = (x > 1.1 * ec0) & (x < 0.9 * ec1)
    slope = np.polyfit(x[m], -t[m, 0], 1)[0]
    assert_allclose(slope, P.H_c0 * E0, rtol=1e-9)


def test_compaction_deviatoric_strain_softens_hardening():
    """r_DV > kappa_c1 lowers H_c towards H_c1: H_c = H_c1 + (H_c0-H_c1)/(1+kappa_c2 (r_DV-kappa_c1))."""
    P = BASE
    E0 = P.E0
    ec0 = P.sigma_c0 / E0
    eV0 = P.kappa_c3 * ec0
    xs = np.linspace(0, 3 * ec0, 3001)[1:]
    eV = -xs  # C2011's e_V = dV / (3 V0); the kernel takes dV / V0 = 3 e_V
    eN = 2.0 * eV  # e_D = e_V
    z = np.zeros_like(eN)
    t, _, _ = run_path(P, path(eN, z, z), eV=3.0 * eV)
    k = -1  # last point: -e_V = 3 e_c0, in the linear hardening range
    rdv = abs(eN[k] - eV[k]) / (eV0 - eV[k])
    Hc = P.H_c1 * E0 + (P.H_c0 - P.H_c1) * E0 / (1 + P.kappa_c2 * max(rdv - P.kappa_c1, 0))
    assert_allclose(-t[k, 0], P.sigma_c0 + (xs[k] - ec0) * Hc, rtol=1e-9)


def test_compaction_unloading_uses_densified_modulus():
    P = replace(BASE, k_d=2.5)
    E0 = P.E0
    ec0 = P.sigma_c0 / E0
    down = -np.linspace(0, 3 * ec0, 301)[1:]
    up = down[-1] + np.linspace(0, 0.8 * ec0, 81)[1:]
    eN = np.concatenate([down, up])
    z = np.zeros_like(eN)
    t, _, _ = run_path(P, path(eN, z, z), eV=3.0 * eN)  # hydrostatic
    n = len(down)
    t_top = t[n - 1, 0]
    # first unloading step from beyond sigma_c0 is stiffer: E_d = k_d E0 ...
    assert_allclose(t[n, 0] - t_top, P.k_d * E0 * (eN[n] - eN[n - 1]), rtol=1e-9)
    # ... until |t_N| < sigma_c0, then E0
    m = t[n:, 0] > -P.sigma_c0
    i = n + np.argmax(m) + 1
    assert_allclose(t[i, 0] - t[i - 1, 0], E0 * (eN[i] - eN[i - 1]), rtol=1e-9)


# --------------------------------------------------------------------------- friction
@pytest.mark.parametrize("mu_inf", [0.2, 0.0])
def test_friction_under_confinement(mu_inf):
    P = replace(BASE, mu_inf=mu_inf)
    E0, ET = P.E0, P.alpha * P.E0
    tN_target = -5.0e7  # [Pa], elastic (sigma_c0 = 100 MPa)
    eN_c = tN_target / E0
    n1 = 50
    ramp = np.linspace(0, 1, n1 + 1)[1:]
    ss = P.r_st * P.sigma_t
    sbs = (
        ss
        + (P.mu_0 - mu_inf) * P.sigma_N0 * (1 - math.exp(tN_target / P.sigma_N0))
        - mu_inf * tN_target
    )
    g = np.linspace(0, 3 * sbs / ET, 3001)[1:]
    ang = math.radians(30.0)
    eN = np.concatenate([eN_c * ramp, np.full_like(g, eN_c)])
    eM = np.concatenate([0 * ramp, g * math.cos(ang)])
    eL = np.concatenate([0 * ramp, g * math.sin(ang)])
    t, d, _ = run_path(P, path(eN, eM, eL), eV=3.0 * eN)
    assert_allclose(t[n1:, 0], tN_target, rtol=1e-12)  # the flow does not change t_N
    tau = np.hypot(t[:, 1], t[:, 2])
    assert_allclose(tau.max(), sbs, rtol=1e-9)
    assert_allclose(tau[-1], sbs, rtol=1e-9)
    assert_allclose(np.arctan2(t[-1, 2], t[-1, 1]), ang, rtol=1e-9)  # radial return
    if mu_inf == P.mu_0:  # Eq. 7: tau = sigma_s - mu_0 t_N
        assert_allclose(sbs, ss - P.mu_0 * tN_target, rtol=1e-12)
    # slip shows up as shear crack opening (Eq. 5)
    slip = ELL * (g[-1] - sbs / ET)
    assert_allclose(math.hypot(d[-1, 1], d[-1, 2]), slip, rtol=1e-9)


def test_friction_unloads_elastically_and_yields_in_reverse():
    P = replace(BASE, mu_inf=0.2)
    ET = P.alpha * P.E0
    ss = P.r_st * P.sigma_t
    g = np.concatenate(
        [np.linspace(0, 2 * ss / ET, 201)[1:], 2 * ss / ET - np.linspace(0, 4 * ss / ET, 401)[1:]]
    )
    z = np.zeros_like(g)
    t, _, _ = run_path(P, path(z, g, z))
    k = 200  # first reversal step
    assert_allclose(t[k, 1] - t[k - 1, 1], ET * (g[k] - g[k - 1]), rtol=1e-9)
    assert_allclose(t[:, 1].min(), -ss, rtol=1e-12)
    assert_allclose(t[-1, 1], -ss, rtol=1e-12)


# --------------------------------------------------------------------------- unloading
def _tension_cycle(P, n_up=3000):
    E0, st = P.E0, P.sigma_t
    e0 = st / E0
    e1 = 4 * e0  # unload from here (post-peak)
    up = np.linspace(0, e1, n_up + 1)[1:]
    down = e1 - np.linspace(0, e1, 1001)[1:]
    re = np.linspace(0, 6 * e0, 3001)[1:]
    eN = np.concatenate([up, down, re])
    z = np.zeros_like(eN)
    t, d, _ = run_path(P, path(eN, z, z))
    return eN, t[:, 0], d[:, 0], n_up


@pytest.mark.parametrize("k_t", [1.0, 0.0])
def test_tension_unloading_and_reloading(k_t):
    P = replace(BASE, k_t=k_t)
    E0 = P.E0
    eN, tN, dN, n_up = _tension_cycle(P)
    e1, s1 = eN[n_up - 1], tN[n_up - 1]
    Ht = 2 * E0 / (P.l_t / ELL - 1)
    e0 = P.sigma_t / E0
    assert_allclose(s1, P.sigma_t * math.exp(-Ht * (e1 - e0) / P.sigma_t), rtol=1e-9)
    down = slice(n_up, n_up + 999)  # e_N > 0 (the last point, e_N = 0, is the compression regime)
    ez = e1 - s1 / E0  # zero-stress strain of the elastic unloading line
    expect = np.maximum(s1 + E0 * (eN[down] - e1), 0.0)
    assert_allclose(tN[down], expect, rtol=1e-9, atol=1e-6)
    # the opening stays where it was while the unloading is elastic
    m = eN[down] > ez
    assert_allclose(dN[down][m], ELL * ez, rtol=1e-6)
    re = slice(n_up + 1000, None)
    er, tr = eN[re], tN[re]
    if k_t == 1.0:
        # crack closed below ez: no stress until e_N is back at ez, then slope E0 to s1
        assert_allclose(tr[er < ez * (1 - 1e-6)], 0.0, atol=1e-6)
        m2 = (er > ez * (1 + 1e-6)) & (er < e1 * (1 - 1e-6))
        # the incremental update restarts at the first grid point past ez, so the
        # line is offset by at most one strain step times E0
        step = er[1] - er[0]
        assert_allclose(tr[m2], E0 * (er[m2] - ez), atol=E0 * step * (1 + 1e-9))
        assert np.all(np.diff(tr[m2]) > 0.99 * E0 * step)
    else:
        # with k_t = 0 the closed crack takes stress at once (from e_N ~ 0)
        assert tr[5] > 0.0
    # and back on the softening boundary beyond e1 in both cases
    far = er > 1.2 * e1
    emax = np.maximum.accumulate(er)
    assert_allclose(tr[far], P.sigma_t * np.exp(-Ht * (emax[far] - e0) / P.sigma_t), rtol=1e-6)


def test_reloading_never_exceeds_the_boundary_and_stress_stays_nonnegative():
    P = replace(BASE, k_t=0.5)
    rng = np.random.default_rng(7)
    e0 = P.sigma_t / P.E0
    eN = np.abs(np.cumsum(rng.normal(scale=0.2 * e0, size=3000)))
    z = np.zeros_like(eN)
    t, _, _ = run_path(P, path(eN, z, z))
    Ht = 2 * P.E0 / (P.l_t / ELL - 1)
    emax = np.maximum.accumulate(eN)
    bound = np.where(emax > e0, P.sigma_t * np.exp(-Ht * (emax - e0) / P.sigma_t), P.sigma_t)
    assert np.all(t[:, 0] >= 0.0)
    assert np.all(t[:, 0] <= bound * (1 + 1e-12))
