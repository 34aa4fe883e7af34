"""Pore collapse, compaction and rehardening: the normal stress for e_N <= 0
(paper Eq. 6; C2011 Sec. 2.4.2).

The normal stress is incrementally elastic and bounded, -sigma_bc <= t_N <= 0:

    t_N = clamp(t_N,old + E_Nc (e_N - e_N,old), -sigma_bc, 0)

with E_Nc = E0, or the densified unloading modulus E_d = k_d E0 while the
normal stress is beyond the yield stress (|t_N| > sigma_c0); a step that
unloads across -sigma_c0 is split, E_d above and E0 below (as in the
closed-form reference of Chrono's utest_MaterialVECT).

The boundary depends on the volumetric strain e_V of the facet's tet (tension
positive) and the facet's deviatoric strain e_D = e_N - e_V, through
e_DV = e_V + beta e_D (beta = 0 in C2011 and the paper's decks, giving the
paper's -e_V). Here e_V is C2011's measure, one third of the relative volume
change, e_V = (V - V0) / (3 V0), so that a hydrostatic strain e_ij = e delta_ij
gives e_V = e_N = e and e_D = 0 (Chrono's ChElementLDPM and the
Cusatis-Rezakhani facet law in jax-ldpm divide by 3 the same way). The
functions below take this e_V; :func:`mech_solver.law.facet_update` receives the
tet's relative volume change (V - V0) / V0 and divides it by 3. The facet loop
computes it from the current volume of the tet through its four displaced nodes,
det(I + H) - 1 with H the tet's displacement gradient
(:func:`mech_solver.kinematics.tet_volume_change`), not from the linearised trace
tr H that the flow storage uses; the two differ at second order (a hydrostatic
-5 % per axis: e_V = -4.75 % against -5 %).

    sigma_bc = sigma_c0                                  for -e_DV <= e_c0
             = sigma_c0 + (-e_DV - e_c0) H_c(r_DV)       for e_c0 < -e_DV <= e_c1
             = sigma_c1 exp((-e_DV - e_c1) H_c / sigma_c1) for -e_DV > e_c1

with e_c0 = sigma_c0 / E0 (the paper prints sigma_c0/mu_0; C2011 uses E0),
e_c1 = kappa_c0 e_c0, sigma_c1 = sigma_c0 + (e_c1 - e_c0) H_c and

    H_c(r_DV) = H_c1 + (H_c0 - H_c1) / (1 + kappa_c2 <r_DV - kappa_c1>)
    r_DV = |e_D| / (e_V0 + <-e_V>),   e_V0 = kappa_c3 e_c0.

This r_DV equals -|e_D| / (e_V - e_V0) for e_V <= 0 and |e_D| / e_V0 for
e_V > 0 (the paper writes e_V in the latter denominator; the Cusatis-Rezakhani
facet law and Chrono use e_V0, which keeps r_DV continuous at e_V = 0).
"""

from __future__ import annotations

import math

from ._jit import law_jit
from .params import (
    P_BETA,
    P_E0,
    P_E_D,
    P_EPS_C0,
    P_EPS_C1,
    P_EPS_V0,
    P_H_C0,
    P_H_C1,
    P_KAPPA_C1,
    P_KAPPA_C2,
    P_SIGMA_C0,
)

_TINY = 1.0e-300


@law_jit
def hardening_modulus(eD, eV, p):
    """H_c(r_DV) [Pa] from the deviatoric e_D and volumetric e_V = dV / (3 V0) strains [-]."""
    r_dv = abs(eD) / max(p[P_EPS_V0] + max(-eV, 0.0), _TINY)
    return p[P_H_C1] + (p[P_H_C0] - p[P_H_C1]) / (
        1.0 + p[P_KAPPA_C2] * max(r_dv - p[P_KAPPA_C1], 0.0)
    )


@law_jit
def compressive_boundary(eN, eV, p):
    """Eq. 6: sigma_bc [Pa] (> 0) for facet normal strain e_N and tet e_V = dV / (3 V0) [-]."""
    eD = eN - eV
    compaction = -(eV + p[P_BETA] * eD)
    sc0 = p[P_SIGMA_C0]
    ec0 = p[P_EPS_C0]
    ec1 = p[P_EPS_C1]
    if compaction <= ec0:
        return sc0
    Hc = hardening_modulus(eD, eV, p)
    if compaction <= ec1:
        return sc0 + (compaction - ec0) * Hc
    sc1 = sc0 + (ec1 - ec0) * Hc
    return sc1 * math.exp((compaction - ec1) * Hc / sc1)


@law_jit
def compression_normal(eN, eN_old, tN_old, eV, p):
    """Normal traction t_N [Pa] for e_N <= 0 (Eq. 6 boundary, elastic inside).

    eN, eN_old: normal strain now and at the previous step [-]; tN_old [Pa];
    eV = dV / (3 V0): C2011's volumetric strain of the facet's tet [-].
    """
    sc0 = p[P_SIGMA_C0]
    if tN_old < -sc0:
        # densified unloading with E_d until |t_N| = sigma_c0, then E0 (bilinear
        # increment, exact for a step that crosses sigma_c0)
        trial = tN_old + p[P_E_D] * (eN - eN_old)
        if trial > -sc0:
            trial = -sc0 + (trial + sc0) * p[P_E0] / p[P_E_D]
    else:
        trial = tN_old + p[P_E0] * (eN - eN_old)
    trial = min(trial, 0.0)
    if trial < -sc0:
        # sigma_bc >= sigma_c0 always, so the boundary is needed only here
        trial = max(trial, -compressive_boundary(eN, eV, p))
    return trial
