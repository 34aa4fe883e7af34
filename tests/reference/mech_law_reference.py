"""Naive twin of the LDPM facet law (mech_solver.law), plain Python.

Written from the equations (paper Eqs. 2-7 as corrected in docs/ldpm-law.md,
Cusatis et al. 2011), not from the kernel: it works on a MaterialParams and a
dict of named state, uses the trigonometric form of sigma_0(omega) (Eq. 4 as in
C2011) with omega from atan, and spells out every regime with if/else. The
kernel's branch-light rewrites (algebraic sin/cos, cancellation-free sigma_0,
skipped boundaries) must agree with it to round-off.
"""

from __future__ import annotations

import math

CHI = 0.99


def new_state() -> dict:
    return dict(eN=0.0, eM=0.0, eL=0.0, tN=0.0, tM=0.0, tL=0.0, eN_max=0.0, eT_max=0.0, W=0.0)


def sigma0_trig(omega, st, alpha, r_st):
    """Eq. 4 in C2011's form (r_st = sigma_s / sigma_t), trigonometric."""
    s = math.sin(omega)
    c2 = math.cos(omega) ** 2
    if c2 < 1e-10:
        return st
    a = alpha * c2 / r_st**2
    return st * (-s + math.sqrt(s * s + 4.0 * a)) / (2.0 * a)


def update(P, st_, eN, eM, eL, eV, ell):
    """Advance the state dict ``st_``; return (tN, tM, tL, dN, dM, dL).

    eV: relative volume change dV / V0 of the facet's tet (as the kernel takes it).
    """
    E0 = P.E0
    ET = P.alpha * E0
    a = P.alpha
    if P.elastic_only:
        tN, tM, tL = E0 * eN, ET * eM, ET * eL
    else:
        eT = math.hypot(eM, eL)
        st_["eN_max"] = max(st_["eN_max"], eN)
        st_["eT_max"] = max(st_["eT_max"], eT)
        eps_max = math.sqrt(st_["eN_max"] ** 2 + a * st_["eT_max"] ** 2)
        if eN > 0.0:
            # --- fracture (Eqs. 3-4)
            if ell < CHI * P.l_t:
                ft = P.sigma_t
                Ht = 2.0 * E0 / (P.l_t / ell - 1.0)
            else:
                ft = P.sigma_t * math.sqrt(CHI * P.l_t / ell)
                Ht = 2.0 * E0 / (1.0 / CHI - 1.0)
            r_st = P.r_st * P.sigma_t / ft  # sigma_s is not lowered with ft
            eps = math.sqrt(eN**2 + a * eT**2)
            omega = math.atan(eN / (math.sqrt(a) * eT)) if eT > 0.0 else math.pi / 2
            s0 = sigma0_trig(omega, ft, a, r_st)
            e0 = s0 / E0
            Hs = P.r_s * E0
            H0 = Hs / a + (Ht - Hs / a) * (2.0 * omega / math.pi) ** P.n_t
            if eps_max > e0:
                sbt = s0 * math.exp(-H0 * (eps_max - e0) / s0)
            else:
                sbt = s0
            if eps < P.k_t * (eps_max - sbt / E0):
                sbt = 0.0
            eps_o = math.sqrt(st_["eN"] ** 2 + a * (st_["eM"] ** 2 + st_["eL"] ** 2))
            sig_o = math.sqrt(st_["tN"] ** 2 + (st_["tM"] ** 2 + st_["tL"] ** 2) / a)
            sig = sig_o + E0 * (eps - eps_o)
            sig = min(max(sig, 0.0), sbt)
            tN = sig * eN / eps
            tM = a * sig * eM / eps
            tL = a * sig * eL / eps
        else:
            # --- compaction (Eq. 6); C2011's e_V is dV / (3 V0), the input is dV / V0
            eV = eV / 3.0
            ec0 = P.sigma_c0 / E0
            ec1 = P.kappa_c0 * ec0
            eV0 = P.kappa_c3 * ec0
            eD = eN - eV
            if eV <= 0.0:
                rDV = -abs(eD) / (eV - eV0) if eV - eV0 != 0.0 else math.inf
            else:
                rDV = abs(eD) / eV0 if eV0 > 0.0 else math.inf
            Hc0 = P.H_c0 * E0
            Hc1 = P.H_c1 * E0
            Hc = Hc1 + (Hc0 - Hc1) / (1.0 + P.kappa_c2 * max(rDV - P.kappa_c1, 0.0))
            x = -(eV + P.beta * eD)
            if x <= ec0:
                sbc = P.sigma_c0
            elif x <= ec1:
                sbc = P.sigma_c0 + (x - ec0) * Hc
            else:
                sc1 = P.sigma_c0 + (ec1 - ec0) * Hc
                sbc = sc1 * math.exp((x - ec1) * Hc / sc1)
            dEN = eN - st_["eN"]
            if st_["tN"] < -P.sigma_c0:
                # strain increment that brings t_N back to -sigma_c0 with E_d
                d0 = (-P.sigma_c0 - st_["tN"]) / (P.k_d * E0)
                if dEN <= d0:
                    tN = st_["tN"] + P.k_d * E0 * dEN
                else:
                    tN = -P.sigma_c0 + E0 * (dEN - d0)
            else:
                tN = st_["tN"] + E0 * dEN
            tN = max(min(tN, 0.0), -sbc)
            # --- friction (Eq. 7 generalised)
            ss = P.r_st * P.sigma_t
            Hs = P.r_s * E0
            ex = eps_max / math.sqrt(a) - ss / ET
            coh = ss * math.exp(-Hs * ex / ss) if ex > 0.0 else ss
            sbs = (
                coh
                + (P.mu_0 - P.mu_inf) * P.sigma_N0 * (1.0 - math.exp(tN / P.sigma_N0))
                - P.mu_inf * tN
            )
            tMe = st_["tM"] + ET * (eM - st_["eM"])
            tLe = st_["tL"] + ET * (eL - st_["eL"])
            te = math.hypot(tMe, tLe)
            if te > sbs:
                tM, tL = tMe * sbs / te, tLe * sbs / te
            else:
                tM, tL = tMe, tLe
    st_["W"] += 0.5 * (
        (tN + st_["tN"]) * (eN - st_["eN"])
        + (tM + st_["tM"]) * (eM - st_["eM"])
        + (tL + st_["tL"]) * (eL - st_["eL"])
    )
    st_.update(eN=eN, eM=eM, eL=eL, tN=tN, tM=tM, tL=tL)
    return (tN, tM, tL, ell * (eN - tN / E0), ell * (eM - tM / ET), ell * (eL - tL / ET))
