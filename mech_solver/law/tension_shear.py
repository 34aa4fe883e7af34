"""Tension-shear fracture: effective strain and stress, sigma_0(omega), the
exponential stress boundary and its energy regularisation (paper Eqs. 3-4;
Cusatis, Pelessone & Mencarelli 2011, "C2011", Sec. 2.4.1).

For e_N > 0 the facet works with the effective strain and stress

    e = sqrt(e_N^2 + alpha (e_M^2 + e_L^2)),   t = sqrt(t_N^2 + (t_M^2 + t_L^2) / alpha)

and the tractions follow from t as t_N = e_N t / e, t_{M,L} = alpha e_{M,L} t / e
(C2011; also Chrono's ChMaterialVECT and the Cusatis-Rezakhani facet law; the
paper's text drops the factor alpha on the shear tractions, which would make
the effective-stress definition inconsistent).
The effective stress is incrementally elastic, t_new = t_old + E0 (e_new - e_old),
and is kept in 0 <= t <= sigma_bt (Eq. 3):

    sigma_bt = sigma_0(omega) exp(-H_0(omega) <e_max - e_0(omega)> / sigma_0(omega))

with tan(omega) = e_N / (sqrt(alpha) e_T), e_0 = sigma_0 / E0 and the maximum
effective strain e_max = sqrt(e_N,max^2 + alpha e_T,max^2) built from the
largest normal and total shear strains the facet has seen.

sigma_0 (Eq. 4, written as in C2011 with r_st = sigma_s / sigma_t) is

    sigma_0 = sigma_t (-sin w + sqrt(sin^2 w + 4 alpha cos^2 w / r_st^2)) / (2 alpha cos^2 w / r_st^2)

The paper's Eq. 4 prints r_st^2 in the numerator of both terms, which gives a
pure-shear strength sigma_t / r_st instead of sigma_s = r_st sigma_t; C2011's
form is used. It is evaluated in the algebraically equal, cancellation-free form

    sigma_0 = 2 sigma_t / (sin w + sqrt(sin^2 w + 4 alpha cos^2 w / r_st^2))

with sin w = e_N / e and cos^2 w = alpha e_T^2 / e^2 (no trigonometric call;
omega itself, through atan, is needed only once the facet is damaged).

H_0(omega) = H_s / alpha + (H_t - H_s / alpha) (2 omega / pi)^n_t, with the
shear softening modulus H_s = r_s E0 and the energy-regularised tensile
softening modulus H_t = 2 E0 / (l_t / ell - 1). For long edges (ell >= chi l_t,
chi = 0.99) H_t would be infinite or negative (snap-back); there H_t is fixed at
2 E0 / (1/chi - 1) and the facet's tensile strength is lowered to
sigma_t sqrt(chi l_t / ell) so that the dissipated energy per unit area stays
G_t = l_t sigma_t^2 / (2 E0) (as in the Cusatis-Rezakhani LDPM facet law).

Unloading (C2011): elastic with slope E0 in the effective stress, down to t = 0
(no compressive effective stress in tension). The tensile unloading parameter
k_t (0..1) sets the crack-closure strain e_tr = k_t (e_max - sigma_bt / E0)
below which the boundary is zero: k_t = 1 makes reloading retrace the E0 line
of the last unloading (permanent opening), k_t = 0 lets a closed crack pick up
stress again immediately.
"""

from __future__ import annotations

import math

from ._jit import law_jit
from .params import (
    CHI,
    P_ALPHA,
    P_C_OMEGA,
    P_CHI_LT,
    P_E0,
    P_HALF_INV_SIGMA_T,
    P_HS_ALPHA,
    P_INV_E0,
    P_K_T,
    P_L_T,
    P_N_T,
)

_TWO_OVER_PI = 2.0 / math.pi
_INV_CHI = 1.0 / CHI


@law_jit
def tensile_softening_modulus(p, ell):
    """H_t = 2 E0 / (l_t / ell - 1) [Pa], capped at 2 E0 / (1/chi - 1) for ell >= chi l_t.

    Written 2 E0 ell / (l_t - ell): one division (the divider is the law's bottleneck).
    """
    if ell < p[P_CHI_LT]:
        return 2.0 * p[P_E0] * ell / (p[P_L_T] - ell)
    return 2.0 * p[P_E0] / (_INV_CHI - 1.0)


@law_jit
def facet_half_inv_strength(p, ell):
    """1 / (2 st) [1/Pa] and c_omega = 4 alpha (st / sigma_s)^2 [-] of the facet.

    The facet tensile strength st = sigma_t for ell < chi l_t (then no division);
    st = sigma_t sqrt(chi l_t / ell) beyond, which with the capped H_t keeps the
    dissipated energy per unit area at G_t.
    """
    if ell < p[P_CHI_LT]:
        return p[P_HALF_INV_SIGMA_T], p[P_C_OMEGA]
    f2 = p[P_CHI_LT] / ell
    return p[P_HALF_INV_SIGMA_T] / math.sqrt(f2), p[P_C_OMEGA] * f2


@law_jit
def softening_modulus_H0(omega_ratio, H_t, H_s_over_alpha, n_t):
    """H_0(omega) = H_s/alpha + (H_t - H_s/alpha) (2 omega/pi)^n_t [Pa].

    omega_ratio = 2 omega / pi in [0, 1]. The power is exp(n_t ln(omega_ratio)),
    a little cheaper than pow and equal to it within a few ulp; omega_ratio = 0
    gives exp(-inf) = 0 (error_model "numpy").
    """
    return H_s_over_alpha + (H_t - H_s_over_alpha) * math.exp(n_t * math.log(omega_ratio))


@law_jit
def tensile_boundary(eN, eT2, inv_eps, eps, eps_max, ell, p):
    """Eq. 3: the stress boundary sigma_bt [Pa] for e_N > 0 (after k_t closure).

    eN: normal strain (> 0); eT2 = e_M^2 + e_L^2; eps, inv_eps: effective strain
    and its inverse; eps_max: maximum effective strain so far [-]; ell [m].
    """
    return _boundary(eN, eT2, inv_eps, eps, eps_max * eps_max, ell, p, math.inf)


@law_jit
def _boundary(eN, eT2, inv_eps, eps, eps_max2, ell, p, sig_trial):
    """sigma_bt, or +inf when it cannot cap ``sig_trial`` (then omega is not needed).

    H_0(omega) lies between H_t and H_s/alpha, so sigma_0 exp(-max(H_t, H_s/alpha) x)
    (x = <e_max - e_0>/sigma_0) is a lower bound of sigma_bt. A trial at or below
    it (an unloading or closing damaged facet) is not capped, and the k_t
    closure cannot apply either when e >= k_t (e_max - bound/E0): the exact
    boundary, with its atan, log and two exp, is then skipped. The bound is
    lowered by 1e-12 so that round-off cannot put it above sigma_bt.
    """
    alpha = p[P_ALPHA]
    half_inv_st, c_omega = facet_half_inv_strength(p, ell)
    # 1/sigma_0 of Eq. 4 with sin w = e_N / e, cos^2 w = alpha e_T^2 / e^2 multiplied
    # out: (e_N + sqrt(e_N^2 + c_omega alpha e_T^2)) / (2 st e); the root does not
    # wait for e and 1/e (two square roots in parallel instead of in series)
    inv_sigma0 = (eN + math.sqrt(eN * eN + c_omega * alpha * eT2)) * half_inv_st * inv_eps
    r = p[P_E0] * inv_sigma0  # 1 / e_0
    if eps_max2 * r * r <= 1.0:
        # undamaged (e_max <= e_0): the boundary is sigma_0, needed only if it caps
        # the trial (no square root of e_max^2, no division unless capped)
        if sig_trial * inv_sigma0 <= 1.0:
            return math.inf
        return 1.0 / inv_sigma0
    # damaged: only here e_max and the transcendental functions are needed
    sigma0 = 1.0 / inv_sigma0
    eps_max = math.sqrt(eps_max2)
    excess = eps_max - sigma0 * p[P_INV_E0]
    H_t = tensile_softening_modulus(p, ell)
    x = excess * inv_sigma0
    lower = sigma0 * math.exp(-max(H_t, p[P_HS_ALPHA]) * x) * (1.0 - 1.0e-12)
    if sig_trial <= lower and eps >= p[P_K_T] * (eps_max - lower * p[P_INV_E0]):
        return math.inf
    # omega = atan(e_N / (sqrt(alpha) e_T)) in [0, pi/2]; e_T = 0 gives
    # atan(inf) = pi/2 exactly (error_model "numpy": no branch, no raise). Not
    # asin(sin w), which would save the root and the division: near pure tension
    # its round-off is sqrt(eps) ~ 1e-8 in omega.
    omega_ratio = _TWO_OVER_PI * math.atan(eN / math.sqrt(alpha * eT2))
    H0 = softening_modulus_H0(omega_ratio, H_t, p[P_HS_ALPHA], p[P_N_T])
    sigma_bt = sigma0 * math.exp(-H0 * x)
    if eps < p[P_K_T] * (eps_max - sigma_bt * p[P_INV_E0]):
        sigma_bt = 0.0
    return sigma_bt


@law_jit
def fracture_tractions(eN, eM, eL, eT2, eps, sig_trial, eps_max2, ell, p):
    """Tension-shear fracture (e_N > 0): tractions t_N, t_M, t_L [Pa] and t [Pa].

    eT2 = e_M^2 + e_L^2; eps: effective strain [-] (> 0); sig_trial: the
    elastic trial of the effective stress, t_old + E0 (e - e_old) [Pa];
    eps_max2: squared maximum effective strain including this step [-].
    t = min(max(sig_trial, 0), sigma_bt) (Eq. 3: incrementally elastic, 0 <= t <= sigma_bt).
    """
    inv_eps = 1.0 / eps
    sigma_bt = _boundary(eN, eT2, inv_eps, eps, eps_max2, ell, p, sig_trial)
    sig = min(max(sig_trial, 0.0), sigma_bt)
    s = sig * inv_eps
    a_s = p[P_ALPHA] * s
    return s * eN, a_s * eM, a_s * eL, sig
