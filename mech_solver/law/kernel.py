"""The facet law composed: one call per facet per time step.

:func:`facet_update` is what the explicit solver's numba facet loop calls.
It composes the pieces by name: :mod:`.elastic` (Eqs. 2, 5),
:mod:`.tension_shear` (Eqs. 3-4), :mod:`.compaction` (Eq. 6) and
:mod:`.friction` (Eq. 7 / C2011 nonlinear friction). The regime is chosen by
the sign of the new normal strain as in C2011: e_N > 0 fracture, e_N <= 0
compaction for t_N and friction for t_M, t_L.

History per facet (``N_HISTORY`` float64, index constants ``H_*``):

============  =========================================================
``H_EN``      e_N of the previous step [-] (also ``H_EM``, ``H_EL``)
``H_TN``      t_N of the previous step [Pa] (also ``H_TM``, ``H_TL``)
``H_EN_MAX``  largest normal strain seen [-] (starts at 0)
``H_ET2_MAX`` largest squared total shear strain e_M^2 + e_L^2 seen [-]
``H_EN_MIN``  smallest normal strain seen [-] (starts at 0)
``H_WORK``    work density W = integral of t . de [J/m^3], trapezoidal;
              the facet's work is W A ell and its dissipated part is
              W - (t_N^2 / E0 + (t_M^2 + t_L^2) / E_T) / 2
``H_Q``       sigma - E0 e [Pa] (effective stress minus E0 times effective
              strain) of the last step in the fracture regime (e_N > 0), which
              writes it; valid when the previous step had e_N > 0 off the fast
              path (after a compression step it is rebuilt from H_EN..H_TL; on
              the fast path it is 0 by Eq. 2 and not written)
============  =========================================================

The elastic trial of the effective stress in tension is t_old + E0 (e - e_old)
= E0 e + H_Q: the two square roots of t_old and e_old are not taken again each
step (the divide/square-root unit is what the damaged facets wait for).

Fast path. A facet whose whole history stayed inside a conservative elastic
domain -- maximum effective strain below min_omega sigma_0(omega) / E0, never
compressed beyond e_c0 = sigma_c0 / E0, edge shorter than chi l_t -- has, by
induction over the incremental rules, exactly the elastic tractions of Eq. 2
(the friction cap is not reached either: there e_T <= sigma_s / E_T). Such a
facet is answered with t = E e without evaluating any boundary; the test is
three comparisons on squared strains (no square root). This is the common
case in a specimen and costs about what ``elastic_only`` costs. The full path
gives the same result to round-off there (checked by the twin tests).

Bounded shortcut. A damaged facet in tension whose elastic trial lies below a
lower bound of its boundary (unloading or closing cracks, most damaged facets
once a crack has localised) skips omega and H_0(omega) -- atan, log and two exp
(:func:`.tension_shear._boundary`); the result is the same (tested).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ..config import LAW_NJIT_PARALLEL
from ._jit import law_jit, law_jit_inline
from .compaction import compression_normal
from .elastic import crack_openings
from .friction import friction_shear
from .params import (
    N_PARAMS,
    P_ALPHA,
    P_CHI_LT,
    P_E0,
    P_ELASTIC_ONLY,
    P_EPS_C0,
    P_EPS_LB2,
    P_ET,
    P_INV_ALPHA,
    P_INV_E0,
    P_INV_ET,
)
from .tension_shear import fracture_tractions

_ONE_THIRD = 1.0 / 3.0

H_EN = 0
H_EM = 1
H_EL = 2
H_TN = 3
H_TM = 4
H_TL = 5
H_EN_MAX = 6
H_ET2_MAX = 7
H_EN_MIN = 8
H_WORK = 9
H_Q = 10
#: number of float64 history values per facet
N_HISTORY = 11

#: out[] layout written by facet_update
OUT_TN = 0
OUT_TM = 1
OUT_TL = 2
OUT_DN = 3
OUT_DM = 4
OUT_DL = 5
#: minimum length of out
N_OUT = 6


@law_jit_inline
def facet_law(eN, eM, eL, eV, ell, p, hist, k):
    """Advance facet ``k`` to the new total strains; return its tractions and openings.

    The form the facet loops call: it reads and writes row ``k`` of the whole
    history array in place (no per-facet array view, so no reference count
    touched per facet) and returns its results as scalars; it is inlined into
    the caller (``inline="always"``), the regimes off the fast path stay calls.

    Parameters
    ----------
    eN, eM, eL : float
        Total facet strains at the new step (Eq. 1) [-].
    eV : float
        Relative change of the current volume of the facet's tet, (V - V0) / V0,
        tension positive [-] (``det(I + H) - 1`` of the four displaced nodes,
        :func:`mech_solver.kinematics.tet_volume_change`). The compaction law
        (Eq. 6) uses C2011's e_V = (V - V0) / (3 V0).
    ell : float
        Edge length of the facet's lattice element [m] (H_t regularisation).
    p : float64[N_PARAMS]
        ``MaterialParams.to_array()``.
    hist : float64[n_facets, N_HISTORY]
        The history of every facet; row ``k`` is updated in place.
    k : int
        The facet.

    Returns
    -------
    t_N, t_M, t_L [Pa] (solid phase; the caller subtracts b p for Eq. 8) and
    delta_N, delta_M, delta_L [m] (Eq. 5).
    """
    E0 = p[P_E0]
    ET = p[P_ET]
    alpha = p[P_ALPHA]
    eN_o = hist[k, H_EN]
    eM_o = hist[k, H_EM]
    eL_o = hist[k, H_EL]
    tN_o = hist[k, H_TN]
    tM_o = hist[k, H_TM]
    tL_o = hist[k, H_TL]
    eT2 = eM * eM + eL * eL
    eN_max_o = hist[k, H_EN_MAX]
    eT2_max_o = hist[k, H_ET2_MAX]
    eN_min_o = hist[k, H_EN_MIN]
    eN_max = max(eN_max_o, eN)
    eT2_max = max(eT2_max_o, eT2)
    eN_min = min(eN_min_o, eN)
    hist[k, H_EN_MAX] = eN_max
    hist[k, H_ET2_MAX] = eT2_max
    hist[k, H_EN_MIN] = eN_min
    eps_max2 = eN_max * eN_max + alpha * eT2_max
    if p[P_ELASTIC_ONLY] != 0.0 or (
        eps_max2 <= p[P_EPS_LB2] and eN_min >= -p[P_EPS_C0] and ell < p[P_CHI_LT]
    ):
        # Eq. 2 (elastic analysis, or a facet that never left the elastic domain)
        tN = E0 * eN
        tM = ET * eM
        tL = ET * eL
    elif eN > 0.0:
        # effective strain and the elastic trial of the effective stress (C2011),
        # t_old + E0 (e - e_old) = E0 e + q_old
        eps = math.sqrt(eN * eN + alpha * eT2)
        if (
            eN_max_o * eN_max_o + alpha * eT2_max_o <= p[P_EPS_LB2]
            and eN_min_o >= -p[P_EPS_C0]
            and ell < p[P_CHI_LT]
        ):
            q_o = 0.0  # the previous step was on the fast path: t_old = E e_old
        elif eN_o > 0.0:
            q_o = hist[k, H_Q]  # the previous step was in this regime and wrote it
        else:  # the previous step was in compression: from its tractions and strains
            eps_o = math.sqrt(eN_o * eN_o + alpha * (eM_o * eM_o + eL_o * eL_o))
            sig_o = math.sqrt(tN_o * tN_o + (tM_o * tM_o + tL_o * tL_o) * p[P_INV_ALPHA])
            q_o = sig_o - E0 * eps_o
        E0_eps = E0 * eps
        tN, tM, tL, sig = fracture_tractions(eN, eM, eL, eT2, eps, E0_eps + q_o, eps_max2, ell, p)
        hist[k, H_Q] = sig - E0_eps
    else:
        # C2011's e_V is one third of the tet's volume change (see compaction)
        tN = compression_normal(eN, eN_o, tN_o, eV * _ONE_THIRD, p)
        tM, tL = friction_shear(eM, eL, eM_o, eL_o, tM_o, tL_o, tN, eps_max2, p)
    hist[k, H_WORK] += 0.5 * (
        (tN + tN_o) * (eN - eN_o) + (tM + tM_o) * (eM - eM_o) + (tL + tL_o) * (eL - eL_o)
    )
    hist[k, H_EN] = eN
    hist[k, H_EM] = eM
    hist[k, H_EL] = eL
    hist[k, H_TN] = tN
    hist[k, H_TM] = tM
    hist[k, H_TL] = tL
    dN, dM, dL = crack_openings(eN, eM, eL, tN, tM, tL, ell, p[P_INV_E0], p[P_INV_ET])
    return tN, tM, tL, dN, dM, dL


@law_jit
def facet_update(eN, eM, eL, eV, ell, p, h, out):
    """One facet with its own history row: :func:`facet_law` on ``h``, results to ``out``.

    Parameters
    ----------
    eN, eM, eL, eV, ell, p
        As :func:`facet_law`.
    h : float64[N_HISTORY]
        This facet's history, updated in place.
    out : float64[>= 6]
        Written with t_N, t_M, t_L [Pa] and delta_N, delta_M, delta_L [m].
    """
    _store(
        out.reshape((1, out.shape[0])),
        0,
        facet_law(eN, eM, eL, eV, ell, p, h.reshape((1, h.shape[0])), 0),
    )


@law_jit_inline
def _store(out, i, r):
    """out[i, :6] = the (t_N, t_M, t_L, delta_N, delta_M, delta_L) tuple of :func:`facet_law`."""
    out[i, OUT_TN] = r[0]
    out[i, OUT_TM] = r[1]
    out[i, OUT_TL] = r[2]
    out[i, OUT_DN] = r[3]
    out[i, OUT_DM] = r[4]
    out[i, OUT_DL] = r[5]


@njit(**LAW_NJIT_PARALLEL)
def _update_facets(strain, eV, ell, p, hist, out):
    n = strain.shape[0]
    for i in prange(n):
        _store(
            out, i, facet_law(strain[i, 0], strain[i, 1], strain[i, 2], eV[i], ell[i], p, hist, i)
        )


def init_history(n_facets: int, params=None) -> np.ndarray:
    """Zero history for ``n_facets`` virgin facets: (n_facets, N_HISTORY) float64.

    ``params`` is accepted for a stable signature (a law whose virgin state
    depends on the material would use it); the current law starts from zero.
    """
    if n_facets < 0:
        raise ValueError(f"n_facets must be >= 0, got {n_facets}")
    return np.zeros((int(n_facets), N_HISTORY), dtype=np.float64)


def dissipated_density(hist: np.ndarray, params) -> np.ndarray:
    """Energy dissipated per unit facet volume so far, W - U [J/m^3], per facet (n,).

    W is the work density ``hist[:, H_WORK]``, U = (t_N^2 / E0 + (t_M^2 + t_L^2) / E_T) / 2
    the recoverable energy of the current tractions. Times A ell it is the facet's
    dissipated energy [J]; a facet broken in pure tension gives A G_t (Eqs. 3-4).
    ``params`` is a :class:`MaterialParams` or its array.
    """
    p = params.to_array() if hasattr(params, "to_array") else np.asarray(params)
    E0, ET = p[P_E0], p[P_ET]
    U = 0.5 * (hist[:, H_TN] ** 2 / E0 + (hist[:, H_TM] ** 2 + hist[:, H_TL] ** 2) / ET)
    return hist[:, H_WORK] - U


def update_facets(strain, eV, ell, p, hist, out=None) -> np.ndarray:
    """All facets at once (numba ``prange``): a checked wrapper of :func:`facet_update`.

    strain: (n, 3) e_N, e_M, e_L [-]; eV: (n,) relative volume change dV / V0 of
    each facet's tet [-];
    ell: (n,) edge lengths [m]; p: parameter array; hist: (n, N_HISTORY), updated
    in place. Returns out: (n, 6) t_N, t_M, t_L [Pa], delta_N, delta_M, delta_L [m].
    """
    strain = np.ascontiguousarray(strain, dtype=np.float64)
    n = strain.shape[0]
    if strain.ndim != 2 or strain.shape[1] != 3:
        raise ValueError(f"strain must have shape (n, 3), got {strain.shape}")
    eV = np.ascontiguousarray(eV, dtype=np.float64)
    ell = np.ascontiguousarray(ell, dtype=np.float64)
    if eV.shape != (n,) or ell.shape != (n,):
        raise ValueError(f"eV and ell must have shape ({n},), got {eV.shape}, {ell.shape}")
    if np.any(ell <= 0.0):
        raise ValueError("ell must be > 0")
    p = np.ascontiguousarray(p, dtype=np.float64)
    if p.shape != (N_PARAMS,):
        raise ValueError(f"p must have shape ({N_PARAMS},), got {p.shape}")
    if hist.shape != (n, N_HISTORY) or hist.dtype != np.float64 or not hist.flags.c_contiguous:
        raise ValueError(f"hist must be C-contiguous float64 ({n}, {N_HISTORY}), got {hist.shape}")
    if out is None:
        out = np.empty((n, N_OUT), dtype=np.float64)
    elif out.shape != (n, N_OUT) or out.dtype != np.float64:
        raise ValueError(f"out must be float64 ({n}, {N_OUT}), got {out.shape}")
    _update_facets(strain, eV, ell, p, hist, out)
    return out
