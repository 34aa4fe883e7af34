"""Analytical reference solutions for the paper's poroelastic benchmarks (Sec. 5.1-5.2).

Everything here is rederived from Biot's linear poroelasticity in the form of
Detournay & Cheng (1993), "Fundamentals of poroelasticity" (D&C below), written in
*our* notation and sign conventions (docs/analytical.md has the derivations):

- solid stress and strain tension-positive, pore pressure compression-positive,
  total stress ``sigma = sigma' - b p I`` (the facet form is ``t_total = t - b p n``,
  paper Eq. 8);
- fluid content ``zeta = b e_v + p / M_b`` and Darcy flux ``q = -(kappa_0/mu_f) grad p``
  (paper Eqs. 11-12, 18), so the hydraulic mobility is ``kappa_0 / mu_f``.

The fluid bulk modulus ``K_f`` does not appear: in our Flow Lattice Model it enters
only the fluid density (slightly compressible fluid, paper Sec. 3.1) and the storage
of *cracked* volumes (Eq. 13); the storage of the uncracked skeleton is
``b de_v/dt + dp/dt / M_b`` alone, with ``M_b`` the Biot modulus given as an input.

Contents
--------
- :class:`PoroelasticConstants`: drained/undrained moduli, storage and consolidation
  coefficient, built from the LDPM mesoscale parameters (``from_ldpm``).
- Terzaghi's 1-D consolidation, both loading modes of the paper (Eqs. 29-36), for a
  step load or a linear ramp of the load (Duhamel superposition in closed form):
  :func:`terzaghi_pressure`, :func:`terzaghi_displacement`, :func:`terzaghi_settlement`,
  the series :func:`terzaghi_F1`, :func:`terzaghi_F2`.
- The pressurised hollow cylinder at steady state (Sec. 5.2): pore pressure (Eq. 37)
  and the plane-strain poroelastic displacement and stresses, rederived (the paper's
  Eq. 38 as printed is garbled): :func:`hollow_cylinder_pressure`,
  :func:`hollow_cylinder_steady`.
- :func:`bin_profile`: averages of particle/node values in coordinate bins, for
  comparing simulated profiles with the curves above.

All inputs and outputs are SI: [m], [s] (physical, i.e. flow-solver, time), [Pa].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import special

__all__ = [
    "PoroelasticConstants",
    "macroscopic_elastic_constants",
    "alpha_from_poisson",
    "terzaghi_F1",
    "terzaghi_F2",
    "terzaghi_initial_pressure",
    "terzaghi_pressure",
    "terzaghi_displacement",
    "terzaghi_settlement",
    "hollow_cylinder_pressure",
    "HollowCylinderSolution",
    "hollow_cylinder_steady",
    "bin_profile",
]

#: Default absolute tolerance of the normalised Terzaghi series [-].
SERIES_TOL = 1e-12
#: Dimensionless time tau = c t / (4 L^2) below which the short-time (image/erfc)
#: form is used instead of the Fourier series; both converge in a handful of terms
#: there, and tests check that they agree on both sides of the switch.
_TAU_SWITCH = 0.02


# --------------------------------------------------------------------------------------
# Constants
# --------------------------------------------------------------------------------------
def macroscopic_elastic_constants(E0: float, alpha: float) -> tuple[float, float]:
    """Macroscopic drained Young's modulus and Poisson's ratio of the elastic LDPM.

    ``E = E0 (2 + 3 alpha) / (4 + alpha)``, ``nu = (1 - alpha) / (4 + alpha)``
    (paper Sec. 5.1, below Eq. 28; Cusatis et al. 2011).

    Parameters
    ----------
    E0 : float
        Mesoscale normal modulus [Pa].
    alpha : float
        Mesoscale shear-to-normal coupling coefficient [-].

    Returns
    -------
    (E, nu) : tuple of float
        Young's modulus [Pa] and Poisson's ratio [-].
    """
    if not E0 > 0.0:
        raise ValueError(f"E0 must be > 0 Pa, got {E0!r}")
    if not alpha >= 0.0:
        raise ValueError(f"alpha must be >= 0, got {alpha!r}")
    return E0 * (2.0 + 3.0 * alpha) / (4.0 + alpha), (1.0 - alpha) / (4.0 + alpha)


def alpha_from_poisson(nu: float) -> float:
    """Mesoscale coefficient alpha giving the macroscopic Poisson's ratio ``nu``.

    Inverse of ``nu = (1 - alpha)/(4 + alpha)``: ``alpha = (1 - 4 nu)/(1 + nu)``;
    nu = 0, 0.1, 0.2 give alpha = 1, 0.5455, 0.1667 (paper Table 2).
    """
    if not -1.0 < nu <= 0.25:
        raise ValueError(f"nu must be in (-1, 0.25] for alpha >= 0, got {nu!r}")
    return (1.0 - 4.0 * nu) / (1.0 + nu)


@dataclass(frozen=True)
class PoroelasticConstants:
    """Isotropic linear poroelastic constants in the FLM's parametrisation.

    Attributes
    ----------
    E : float
        Drained Young's modulus [Pa].
    nu : float
        Drained Poisson's ratio [-].
    b : float
        Biot coefficient [-].
    M_b : float
        Biot modulus [Pa] (storage ``1/M_b`` at constant strain, paper Eq. 11).
    mobility : float
        Hydraulic mobility ``kappa_0 / mu_f`` [m^2/(Pa s)] (paper Eq. 12). It is
        what D&C and the paper's Eq. 29 call "kappa".
    """

    E: float
    nu: float
    b: float
    M_b: float
    mobility: float = 0.0

    def __post_init__(self) -> None:
        if not self.E > 0.0:
            raise ValueError(f"E must be > 0 Pa, got {self.E!r}")
        if not -1.0 < self.nu < 0.5:
            raise ValueError(f"nu must be in (-1, 0.5), got {self.nu!r}")
        if not 0.0 <= self.b <= 1.0:
            raise ValueError(f"Biot coefficient b must be in [0, 1], got {self.b!r}")
        if not (self.M_b > 0.0 and math.isfinite(self.M_b)):
            raise ValueError(f"Biot modulus M_b must be finite and > 0 Pa, got {self.M_b!r}")
        if not (self.mobility >= 0.0 and math.isfinite(self.mobility)):
            raise ValueError(f"mobility must be finite and >= 0 m^2/(Pa s), got {self.mobility!r}")

    @classmethod
    def from_ldpm(
        cls,
        E0: float,
        alpha: float,
        b: float,
        M_b: float,
        kappa_0: float = 0.0,
        mu_f: float = 1.0,
    ) -> PoroelasticConstants:
        """Constants from the LDPM/FLM parameters of the paper's Tables 1-2.

        Parameters
        ----------
        E0 : float
            Mesoscale normal modulus [Pa].
        alpha : float
            Mesoscale shear-to-normal coefficient [-].
        b : float
            Biot coefficient [-].
        M_b : float
            Biot modulus [Pa].
        kappa_0 : float
            Intrinsic permeability [m^2].
        mu_f : float
            Dynamic viscosity of the fluid [Pa s].
        """
        if not mu_f > 0.0:
            raise ValueError(f"mu_f must be > 0 Pa s, got {mu_f!r}")
        if not kappa_0 >= 0.0:
            raise ValueError(f"kappa_0 must be >= 0 m^2, got {kappa_0!r}")
        E, nu = macroscopic_elastic_constants(E0, alpha)
        return cls(E=E, nu=nu, b=b, M_b=M_b, mobility=kappa_0 / mu_f)

    # drained moduli ------------------------------------------------------------------
    @property
    def G(self) -> float:
        """Shear modulus ``E / (2 (1 + nu))`` [Pa]."""
        return self.E / (2.0 * (1.0 + self.nu))

    @property
    def K(self) -> float:
        """Drained bulk modulus ``E / (3 (1 - 2 nu))`` [Pa]."""
        return self.E / (3.0 * (1.0 - 2.0 * self.nu))

    @property
    def lame_lambda(self) -> float:
        """Lame's first parameter ``K - 2G/3`` [Pa]."""
        return self.K - 2.0 * self.G / 3.0

    @property
    def oedometric_modulus(self) -> float:
        """Drained constrained (uniaxial-strain) modulus ``H = K + 4G/3`` [Pa]."""
        return self.K + 4.0 * self.G / 3.0

    # undrained moduli ----------------------------------------------------------------
    @property
    def K_u(self) -> float:
        """Undrained bulk modulus ``K_u = K + b^2 M_b`` [Pa] (D&C; paper below Eq. 29)."""
        return self.K + self.b**2 * self.M_b

    @property
    def nu_u(self) -> float:
        """Undrained Poisson's ratio ``(3 K_u - 2G) / (2 (3 K_u + G))`` [-]."""
        return (3.0 * self.K_u - 2.0 * self.G) / (2.0 * (3.0 * self.K_u + self.G))

    @property
    def undrained_oedometric_modulus(self) -> float:
        """Undrained constrained modulus ``H_u = K_u + 4G/3 = H + b^2 M_b`` [Pa]."""
        return self.K_u + 4.0 * self.G / 3.0

    @property
    def skempton_B(self) -> float:
        """Skempton's coefficient ``B = b M_b / K_u`` [-]."""
        return self.b * self.M_b / self.K_u

    # storage and diffusivity -------------------------------------------------------
    @property
    def uniaxial_storage(self) -> float:
        """Uniaxial-strain storage coefficient ``S = 1/M_b + b^2/H`` [1/Pa].

        Equal to D&C's ``S = (1-nu_u)(1-2nu) / [M (1-nu)(1-2nu_u)]`` (paper below
        Eq. 29); tested.
        """
        return 1.0 / self.M_b + self.b**2 / self.oedometric_modulus

    @property
    def consolidation_coefficient(self) -> float:
        """Consolidation coefficient of the oedometric problem [m^2/s].

        ``c = (kappa_0/mu_f) / S = (kappa_0/mu_f) M_b H / (H + b^2 M_b)``, equal to the
        paper's ``2 kappa G (1-nu)(nu_u-nu) / [b^2 (1-2nu)^2 (1-nu_u)]`` with
        ``kappa = kappa_0/mu_f`` (for b > 0).
        """
        return self.mobility / self.uniaxial_storage

    @property
    def loading_efficiency(self) -> float:
        """Undrained pore-pressure rise per unit uniaxial compressive load [-].

        ``gamma = p0 / t* = b M_b / (H + b^2 M_b) = b / (H S)``; the paper's
        ``Upsilon / (G S)`` (Eq. 31) and D&C's ``B (1 + nu_u) / (3 (1 - nu_u))``.
        """
        return self.b * self.M_b / self.undrained_oedometric_modulus


# --------------------------------------------------------------------------------------
# Terzaghi: normalised kernels
# --------------------------------------------------------------------------------------
# The four kernels of the dimensionless depth chi = z/L and time tau = c t/(4 L^2):
#   E_sin(chi, tau) = sum_{m odd} 4/(m pi)     sin(m pi chi/2) exp(-m^2 pi^2 tau) = 1 - F1
#   E_cos(chi, tau) = sum_{m odd} 8/(m pi)^2   cos(m pi chi/2) exp(-m^2 pi^2 tau) = (1-chi) - F2
#   I_sin(chi, tau) = int_0^tau E_sin dtau',   I_cos(chi, tau) = int_0^tau E_cos dtau'
# evaluated either as Fourier series (tau >= _TAU_SWITCH) or by the method of images
# with erfc and its repeated integrals (tau < _TAU_SWITCH).


def _ierfc(z: np.ndarray, n: int) -> np.ndarray:
    """Repeated integral ``i^n erfc(z)`` for n = 0..3, z >= 0 (upward recurrence).

    ``2k i^k erfc = i^(k-2) erfc - 2 z i^(k-1) erfc``, ``i^-1 erfc = 2/sqrt(pi) e^(-z^2)``.
    The recurrence loses relative accuracy for large z, but its absolute error stays
    ~1e-16 times ``erfc(z)``, which is what the (absolute) series tolerance needs.
    """
    i_m1 = 2.0 / math.sqrt(math.pi) * np.exp(-z * z)
    i_0 = special.erfc(z)
    if n == 0:
        return i_0
    prev2, prev1 = i_m1, i_0
    for k in range(1, n + 1):
        cur = (prev2 - 2.0 * z * prev1) / (2.0 * k)
        prev2, prev1 = prev1, cur
    return prev1


def _fourier_terms(tau: float, tol: float) -> np.ndarray:
    """Odd wave numbers m needed so the tail of every kernel series is below ``tol``.

    All kernel coefficients are bounded by 4/pi; the tail after the last kept term M is
    bounded by ``(4/pi) exp(-(M+2)^2 pi^2 tau) / (1 - exp(-4 pi^2 tau))``.
    """
    log_term = math.log(4.0 / (math.pi * tol)) - math.log1p(-math.exp(-4.0 * math.pi**2 * tau))
    m_tail = math.sqrt(max(log_term, 0.0) / (math.pi**2 * tau))
    m_max = max(1, int(math.ceil(m_tail)))
    return np.arange(1, m_max + 2, 2, dtype=np.float64)


def _image_count(tau: float, tol: float) -> int:
    """Number of image pairs so the omitted terms (alternating, decreasing) are < tol."""
    z_tol = float(special.erfcinv(tol / 4.0))
    return int(math.ceil(z_tol * 4.0 * math.sqrt(tau) / 2.0)) + 2


def _kernel_fourier(kind: str, chi: np.ndarray, tau: float, tol: float, weight_tau: float = 0.0):
    """Fourier form of a kernel; ``weight_tau`` > 0 gives the ramp-difference modal form.

    With ``weight_tau = tau_r`` and ``tau`` the time since the end of the ramp, returns
    ``sum c_m X_m(chi) exp(-m^2 pi^2 tau) (1 - exp(-m^2 pi^2 tau_r)) / (m^2 pi^2 tau_r)``,
    i.e. ``[I(tau + tau_r) - I(tau)] / tau_r`` without cancellation.
    """
    m = _fourier_terms(tau, tol)
    lam = m * (math.pi / 2.0)  # (n_terms,)
    decay = np.exp(-((m * math.pi) ** 2) * tau)
    arg = np.multiply.outer(chi, lam)  # (n_chi, n_terms)
    if kind in ("E_sin", "I_sin"):
        shape = np.sin(arg) * (4.0 / (m * math.pi))
    else:
        shape = np.cos(arg) * (8.0 / (m * math.pi) ** 2)
    if weight_tau > 0.0:
        k = (m * math.pi) ** 2
        return shape @ (decay * (-np.expm1(-k * weight_tau)) / (k * weight_tau))
    if kind in ("E_sin", "E_cos"):
        return shape @ decay
    tail = shape @ (decay / (m * math.pi) ** 2)
    if kind == "I_sin":
        return 0.25 * (chi - 0.5 * chi**2) - tail
    return 0.25 * (1.0 / 3.0 - 0.5 * chi**2 + chi**3 / 6.0) - tail


def _kernel_images(kind: str, chi: np.ndarray, tau: float, tol: float) -> np.ndarray:
    """Short-time (method of images) form of a kernel, exact in the limit of many images.

    ``1 - F1 = 1 - sum_n (-1)^n [erfc(A_n/s) + erfc(B_n/s)]`` with ``s = 4 sqrt(tau)``,
    ``A_n = 2n + chi``, ``B_n = 2n + 2 - chi``; the other kernels follow by integrating
    over chi (i erfc) or over tau (i^2 erfc, i^3 erfc).
    """
    if tau == 0.0:
        if kind == "E_sin":
            return np.where(chi > 0.0, 1.0, 0.0)
        if kind == "E_cos":
            return 1.0 - chi
        return np.zeros_like(chi)
    s = 4.0 * math.sqrt(tau)
    acc = np.zeros_like(chi)
    for n in range(_image_count(tau, tol)):
        za = (2.0 * n + chi) / s
        zb = (2.0 * n + 2.0 - chi) / s
        sign = -1.0 if n % 2 else 1.0
        if kind == "E_sin":
            acc += sign * (special.erfc(za) + special.erfc(zb))
        elif kind == "E_cos":
            acc += sign * (_ierfc(za, 1) - _ierfc(zb, 1))
        elif kind == "I_sin":
            acc += sign * (_ierfc(za, 2) + _ierfc(zb, 2))
        else:
            acc += sign * (_ierfc(za, 3) - _ierfc(zb, 3))
    if kind == "E_sin":
        return 1.0 - acc
    if kind == "E_cos":
        return (1.0 - chi) - s * acc
    if kind == "I_sin":
        return tau - 4.0 * tau * acc
    return (1.0 - chi) * tau - 16.0 * tau**1.5 * acc


def _kernel(kind: str, chi: np.ndarray, tau: float, tol: float) -> np.ndarray:
    if tau >= _TAU_SWITCH:
        return _kernel_fourier(kind, chi, tau, tol)
    return _kernel_images(kind, chi, tau, tol)


def _load_kernel(kind: str, chi: np.ndarray, tau: float, tau_r: float, tol: float) -> np.ndarray:
    """Response kernel to the load history: step (tau_r = 0) or linear ramp over tau_r.

    Duhamel: for the ramp ``r(tau) = min(tau/tau_r, 1)`` the step kernel ``E`` becomes
    ``[I(tau) - I(tau - min(tau, tau_r))] / tau_r``.
    """
    base = "E_sin" if kind == "sin" else "E_cos"
    if tau_r == 0.0:
        return _kernel(base, chi, tau, tol)
    integ = "I_sin" if kind == "sin" else "I_cos"
    if tau <= tau_r:
        return _kernel(integ, chi, tau, tol) / tau_r
    since_end = tau - tau_r
    if since_end >= _TAU_SWITCH:
        return _kernel_fourier(base, chi, since_end, tol, weight_tau=tau_r)
    return (_kernel(integ, chi, tau, tol) - _kernel(integ, chi, since_end, tol)) / tau_r


def _per_time(kind: str, chi: np.ndarray, tau: np.ndarray, tau_r: float, tol: float):
    """Evaluate a load kernel for broadcast arrays chi, tau (one series per distinct tau)."""
    out = np.empty(chi.shape, dtype=np.float64)
    flat_chi = chi.ravel()
    flat_tau = tau.ravel()
    flat_out = out.reshape(-1)
    uniq, inverse = np.unique(flat_tau, return_inverse=True)
    for j, tau_j in enumerate(uniq):
        sel = inverse == j
        flat_out[sel] = _load_kernel(kind, flat_chi[sel], float(tau_j), tau_r, tol)
    return out


def _check_tol(tol: float) -> None:
    if not 0.0 < tol < 1e-2:
        raise ValueError(f"tol must be in (0, 1e-2), got {tol!r}")


def terzaghi_F1(chi, tau, *, tol: float = SERIES_TOL) -> np.ndarray:
    """Terzaghi series ``F1(chi, tau)`` of paper Eq. 32 (D&C), converged to ``tol``.

    ``F1 = 1 - sum_{m=1,3,..} 4/(m pi) sin(m pi chi / 2) exp(-m^2 pi^2 tau)``.

    Parameters
    ----------
    chi : array_like
        Dimensionless depth ``z / L`` in [0, 1] [-].
    tau : array_like
        Dimensionless time ``c t / (4 L^2)`` >= 0 [-]; ``tau = 0`` is the limit 0+.
    tol : float
        Absolute tolerance of the truncated series [-]; the number of terms (or, for
        ``tau < 0.02``, of erfc image terms) is chosen to meet it.
    """
    _check_tol(tol)
    chi_b, tau_b = _broadcast_dimensionless(chi, tau)
    return 1.0 - _per_time("sin", chi_b, tau_b, 0.0, tol)


def terzaghi_F2(chi, tau, *, tol: float = SERIES_TOL) -> np.ndarray:
    """Terzaghi series ``F2(chi, tau)`` of paper Eq. 34 (D&C), converged to ``tol``.

    ``F2 = sum_{m=1,3,..} 8/(m pi)^2 cos(m pi chi / 2) [1 - exp(-m^2 pi^2 tau)]``,
    evaluated as ``(1 - chi) - sum 8/(m pi)^2 cos(.) exp(.)`` (exponentially convergent).
    Arguments as in :func:`terzaghi_F1`.
    """
    _check_tol(tol)
    chi_b, tau_b = _broadcast_dimensionless(chi, tau)
    return (1.0 - chi_b) - _per_time("cos", chi_b, tau_b, 0.0, tol)


def _broadcast_dimensionless(chi, tau):
    chi_b, tau_b = np.broadcast_arrays(
        np.asarray(chi, dtype=np.float64), np.asarray(tau, dtype=np.float64)
    )
    if np.any(~np.isfinite(chi_b)) or np.any(chi_b < 0.0) or np.any(chi_b > 1.0):
        raise ValueError("chi = z/L must be finite and in [0, 1]")
    if np.any(~np.isfinite(tau_b)) or np.any(tau_b < 0.0):
        raise ValueError("tau must be finite and >= 0")
    return np.array(chi_b, dtype=np.float64), np.array(tau_b, dtype=np.float64)


# --------------------------------------------------------------------------------------
# Terzaghi: dimensional solutions
# --------------------------------------------------------------------------------------
def terzaghi_initial_pressure(constants: PoroelasticConstants, load: float) -> float:
    """Undrained pore pressure right after a mode-1 step load (paper Eq. 31 at tau=0).

    ``p0 = b M_b t* / (H + b^2 M_b)`` [Pa], ``H = K + 4G/3``; equals the paper's
    ``Upsilon t* / (G S)``.

    Parameters
    ----------
    constants : PoroelasticConstants
    load : float
        Compressive total normal traction t* on the top [Pa] (positive = compression).
    """
    return constants.loading_efficiency * float(load)


def _terzaghi_setup(depth, t, constants, mode, load, L, rise_time, tol):
    if mode not in (1, 2):
        raise ValueError(
            f"mode must be 1 (traction t* on top) or 2 (fluid pressure p* on top), got {mode!r}"
        )
    if not (L > 0.0 and math.isfinite(L)):
        raise ValueError(f"L must be finite and > 0 m, got {L!r}")
    if not (rise_time >= 0.0 and math.isfinite(rise_time)):
        raise ValueError(f"rise_time must be finite and >= 0 s, got {rise_time!r}")
    if not math.isfinite(load):
        raise ValueError(f"load must be finite [Pa], got {load!r}")
    _check_tol(tol)
    c = constants.consolidation_coefficient
    if not c > 0.0:
        raise ValueError(
            "Terzaghi needs mobility kappa_0/mu_f > 0 (consolidation coefficient c > 0)"
        )
    z, time = np.broadcast_arrays(
        np.asarray(depth, dtype=np.float64), np.asarray(t, dtype=np.float64)
    )
    if np.any(~np.isfinite(z)) or np.any(z < 0.0) or np.any(z > L * (1.0 + 1e-12)):
        raise ValueError(f"depth must be in [0, L] = [0, {L}] m")
    if np.any(~np.isfinite(time)) or np.any(time < 0.0):
        raise ValueError("t must be finite and >= 0 s (t = 0 is 0+ for a step load)")
    chi = np.array(np.clip(z / L, 0.0, 1.0), dtype=np.float64)
    scale = c / (4.0 * L * L)
    tau = np.array(time * scale, dtype=np.float64)
    tau_r = rise_time * scale
    ramp = np.ones_like(tau) if tau_r == 0.0 else np.minimum(tau / tau_r, 1.0)
    return chi, tau, tau_r, ramp


def terzaghi_pressure(
    depth,
    t,
    constants: PoroelasticConstants,
    *,
    mode: int,
    load: float,
    L: float,
    rise_time: float = 0.0,
    tol: float = SERIES_TOL,
) -> np.ndarray:
    """Pore pressure of Terzaghi's consolidation (paper Eqs. 31, 35) [Pa].

    Layer of thickness ``L`` in uniaxial strain on a rigid impervious base, drained
    top (``z = 0``). Mode 1: compressive total traction ``load = t*`` on the top,
    ``p = 0`` there; ``p = p0 [1 - F1]`` with ``p0`` of
    :func:`terzaghi_initial_pressure`. Mode 2: fluid pressure ``load = p*`` on the top,
    zero total traction; ``p = p* F1``.

    With ``rise_time > 0`` the load grows linearly from 0 at t = 0 to its full value at
    ``t = rise_time`` and then stays (Duhamel superposition of the step solution, in
    closed form); ``rise_time = 0`` is the step of the paper.

    Parameters
    ----------
    depth : array_like
        Depth below the loaded top, ``z`` in [0, L] [m].
    t : array_like
        Physical (flow) time since the start of loading [s], >= 0; broadcast with
        ``depth``. Mechanical-solver time must be multiplied by ``k_time`` first.
    constants : PoroelasticConstants
    mode : {1, 2}
    load : float
        ``t*`` [Pa] (mode 1, compression positive) or ``p*`` [Pa] (mode 2).
    L : float
        Layer thickness [m].
    rise_time : float
        Duration of the linear load ramp [s] (physical time).
    tol : float
        Absolute tolerance of the normalised series [-] (times p0 or p* in Pa).
    """
    chi, tau, tau_r, ramp = _terzaghi_setup(depth, t, constants, mode, load, L, rise_time, tol)
    k_sin = _per_time("sin", chi, tau, tau_r, tol)
    if mode == 1:
        return terzaghi_initial_pressure(constants, load) * k_sin
    return load * (ramp - k_sin)


def terzaghi_displacement(
    depth,
    t,
    constants: PoroelasticConstants,
    *,
    mode: int,
    load: float,
    L: float,
    rise_time: float = 0.0,
    tol: float = SERIES_TOL,
) -> np.ndarray:
    """Displacement toward the base (settlement positive) in Terzaghi's problem [m].

    From ``u(z) = -int_z^L e_zz dz'`` with ``u(L) = 0`` and the uniaxial strain
    ``e_zz = (b p + sigma_zz) / H`` (``sigma_zz = -t*`` in mode 1, 0 in mode 2):

    - mode 1 (paper Eq. 33, with its ``p*`` read as ``t*``):
      ``u = t* L (1 - chi) / H_u + (b p0 L / H) F2``;
    - mode 2 (paper Eq. 36): ``u = -(b p* L / H) F2`` (rebound, negative).

    Arguments as in :func:`terzaghi_pressure`; with a ramp, the load term and the
    F2 term are both superposed over the ramp.
    """
    chi, tau, tau_r, ramp = _terzaghi_setup(depth, t, constants, mode, load, L, rise_time, tol)
    k_cos = _per_time("cos", chi, tau, tau_r, tol)
    H = constants.oedometric_modulus
    b = constants.b
    if mode == 1:
        p0 = terzaghi_initial_pressure(constants, load)
        return L * (ramp * load * (1.0 - chi) - b * p0 * k_cos) / H
    return -(b * load * L / H) * (ramp * (1.0 - chi) - k_cos)


def terzaghi_settlement(t, constants: PoroelasticConstants, **kwargs) -> np.ndarray:
    """Settlement of the loaded top, ``terzaghi_displacement(0, t, ...)`` [m].

    Keyword arguments are those of :func:`terzaghi_displacement`.
    """
    return terzaghi_displacement(0.0, t, constants, **kwargs)


# --------------------------------------------------------------------------------------
# Hollow cylinder (steady state)
# --------------------------------------------------------------------------------------
def _check_radii(r_i: float, r_o: float) -> None:
    if not (0.0 < r_i < r_o and math.isfinite(r_o)):
        raise ValueError(f"radii must satisfy 0 < r_i < r_o, got r_i={r_i!r}, r_o={r_o!r}")


def _radius_array(r, r_i: float, r_o: float) -> np.ndarray:
    r = np.asarray(r, dtype=np.float64)
    tol = 1e-12 * r_o
    if np.any(~np.isfinite(r)) or np.any(r < r_i - tol) or np.any(r > r_o + tol):
        raise ValueError(f"r must be in [r_i, r_o] = [{r_i}, {r_o}] m")
    return np.clip(r, r_i, r_o)


def hollow_cylinder_pressure(r, *, r_i: float, r_o: float, p_i: float) -> np.ndarray:
    """Steady pore pressure of the hollow cylinder, paper Eq. 37 [Pa].

    ``p(r) = p_i ln(r_o / r) / ln(r_o / r_i)``: steady radial Darcy flow with
    ``p(r_i) = p_i`` and ``p(r_o) = 0`` (independent of permeability and of the
    mechanics, since at steady state the storage terms vanish).

    Parameters
    ----------
    r : array_like
        Radius in [r_i, r_o] [m].
    r_i, r_o : float
        Inner and outer radius [m].
    p_i : float
        Pore pressure prescribed at the bore [Pa].
    """
    _check_radii(r_i, r_o)
    r = _radius_array(r, r_i, r_o)
    return p_i * np.log(r_o / r) / math.log(r_o / r_i)


@dataclass(frozen=True)
class HollowCylinderSolution:
    """Steady poroelastic state of the hollow cylinder at the radii ``r``.

    Stresses are total stresses, tension-positive (``sigma = sigma' - b p I``).
    """

    #: (n,) radius [m]
    r: np.ndarray
    #: (n,) pore pressure [Pa]
    pressure: np.ndarray
    #: (n,) radial displacement, outward positive [m]
    displacement: np.ndarray
    #: (n,) total radial stress [Pa]
    sigma_r: np.ndarray
    #: (n,) total hoop stress [Pa]
    sigma_theta: np.ndarray
    #: (n,) total axial stress [Pa] (0 in plane stress)
    sigma_z: np.ndarray
    #: inner radius [m]
    r_i: float
    #: bore pore pressure [Pa]
    p_i: float
    #: drained Young's modulus used for normalising [Pa]
    E: float

    @property
    def r_bar(self) -> np.ndarray:
        """Dimensionless radius ``r / r_i`` [-] (paper Figs. 14-16)."""
        return self.r / self.r_i

    @property
    def u_bar(self) -> np.ndarray:
        """Dimensionless displacement ``u / r_i`` [-]."""
        return self.displacement / self.r_i

    @property
    def p_bar(self) -> float:
        """Dimensionless bore pressure ``p_i / E`` [-]."""
        return self.p_i / self.E

    @property
    def u_bar_over_p_bar(self) -> np.ndarray:
        """``(u / r_i) / (p_i / E)`` [-], the ordinate of the paper's Figs. 14-16."""
        return self.u_bar / self.p_bar


def hollow_cylinder_steady(
    r,
    constants: PoroelasticConstants,
    *,
    r_i: float,
    r_o: float,
    p_i: float,
    p_m: float | None = None,
    outer: str = "free",
    plane: str = "strain",
) -> HollowCylinderSolution:
    """Steady poroelastic displacement and stresses of the pressurised hollow cylinder.

    The pore pressure is Eq. 37 (``p_i`` at ``r_i``, 0 at ``r_o``). The radial Navier
    equation ``H d/dr[(1/r) d(r u)/dr] = b dp/dr`` integrates to

        ``u(r) = q r (ln(r_o/r) + 1/2) + A r + B / r``,  ``q = b p_i / (2 H ln(r_o/r_i))``,

    with total stresses ``sigma_r = 2(lambda+G) A - 2G B/r^2 - G q (2 ln(r_o/r) + 1)``
    and ``sigma_theta = 2(lambda+G) A + 2G B/r^2 - G q (2 ln(r_o/r) - 1)``; A and B
    follow from the boundary conditions (docs/analytical.md). This replaces the
    paper's Eq. 38, which is garbled as printed.

    Parameters
    ----------
    r : array_like
        Radii in [r_i, r_o] [m].
    constants : PoroelasticConstants
        Only E, nu and b are used (steady state).
    r_i, r_o : float
        Inner and outer radius [m].
    p_i : float
        Bore pore pressure [Pa].
    p_m : float, optional
        Mechanical (total) pressure on the bore [Pa]: ``sigma_r(r_i) = -p_m``, so the
        effective radial stress there is ``-(p_m - b p_i)``. Defaults to ``p_i`` (the
        simulated setup: the fluid in the bore pushes on the wall). ``p_m = 0`` loads
        the wall through the pore pressure only.
    outer : {"free", "fixed"}
        Outer surface free of total traction (simulated setup) or held, ``u(r_o) = 0``.
    plane : {"strain", "stress", "2d"}
        ``"strain"``: plane strain ``e_zz = 0`` (faces held axially, the simulated
        setup). ``"stress"``: a 3-D poroelastic body in plane stress ``sigma_zz = 0``,
        for which ``lambda`` and ``b`` become ``2 G lambda / (lambda + 2G)`` and
        ``2 G b / (lambda + 2G)``. ``"2d"``: a two-dimensional plane-stress continuum
        whose in-plane total stress is ``sigma' - b p I`` with ``b`` unreduced (the
        setting of the 2-D lattice of Grassl et al. 2015); with ``outer="free"`` and
        ``p_m = p_i`` it reproduces the paper's Eq. 38 up to its sign (tested).
    """
    _check_radii(r_i, r_o)
    if outer not in ("free", "fixed"):
        raise ValueError(f"outer must be 'free' or 'fixed', got {outer!r}")
    if plane not in ("strain", "stress", "2d"):
        raise ValueError(f"plane must be 'strain', 'stress' or '2d', got {plane!r}")
    r = _radius_array(r, r_i, r_o)
    if p_m is None:
        p_m = p_i
    G = constants.G
    lam3 = constants.lame_lambda
    if plane == "strain":
        lam, b = lam3, constants.b
    elif plane == "stress":
        lam = 2.0 * G * lam3 / (lam3 + 2.0 * G)
        b = constants.b * 2.0 * G / (lam3 + 2.0 * G)
    else:
        lam = 2.0 * G * lam3 / (lam3 + 2.0 * G)
        b = constants.b
    H = lam + 2.0 * G
    log_io = math.log(r_o / r_i)
    q = b * p_i / (2.0 * H * log_io)

    def sigma_r_coeffs(radius: float) -> tuple[float, float, float]:
        # sigma_r(radius) = cA * A + cB * B + c0
        return 2.0 * (lam + G), -2.0 * G / radius**2, -G * q * (2.0 * math.log(r_o / radius) + 1.0)

    rows = []
    rhs = []
    cA, cB, c0 = sigma_r_coeffs(r_i)
    rows.append([cA, cB])
    rhs.append(-p_m - c0)
    if outer == "free":
        cA, cB, c0 = sigma_r_coeffs(r_o)
        rows.append([cA, cB])
        rhs.append(-c0)
    else:
        rows.append([r_o, 1.0 / r_o])
        rhs.append(-0.5 * q * r_o)
    A, B = np.linalg.solve(np.array(rows), np.array(rhs))

    ell = np.log(r_o / r)
    pressure = p_i * ell / log_io
    u = q * r * (ell + 0.5) + A * r + B / r
    sigma_r = 2.0 * (lam + G) * A - 2.0 * G * B / r**2 - G * q * (2.0 * ell + 1.0)
    sigma_theta = 2.0 * (lam + G) * A + 2.0 * G * B / r**2 - G * q * (2.0 * ell - 1.0)
    if plane == "strain":
        # sigma_z = lambda (e_r + e_theta) - b p, with e_r + e_theta = (1/r) d(r u)/dr
        vol = 2.0 * q * ell + 2.0 * A
        sigma_z = lam * vol - b * pressure
    else:
        sigma_z = np.zeros_like(r)
    return HollowCylinderSolution(
        r=r,
        pressure=pressure,
        displacement=u,
        sigma_r=sigma_r,
        sigma_theta=sigma_theta,
        sigma_z=sigma_z,
        r_i=float(r_i),
        p_i=float(p_i),
        E=constants.E,
    )


# --------------------------------------------------------------------------------------
# Profiles
# --------------------------------------------------------------------------------------
def bin_profile(coord, values, edges) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Average ``values`` in bins of ``coord`` (depth or radius) for profile comparison.

    Bins are ``[edges[k], edges[k+1])``, the last one closed on the right; points
    outside ``[edges[0], edges[-1]]`` are ignored. Empty bins give NaN.

    Parameters
    ----------
    coord : array_like, shape (n,)
        Coordinate of each sample (e.g. particle depth or radius) [m].
    values : array_like, shape (n,) or (n, k)
        Samples to average (e.g. pressure [Pa], displacement [m]).
    edges : array_like, shape (n_bins + 1,)
        Strictly increasing bin edges [m].

    Returns
    -------
    centers : ndarray, shape (n_bins,)
        Bin mid-points [m].
    means : ndarray, shape (n_bins,) or (n_bins, k)
        Bin averages (NaN where a bin is empty).
    counts : ndarray of int64, shape (n_bins,)
        Number of samples per bin.
    """
    coord = np.asarray(coord, dtype=np.float64)
    values = np.asarray(values, dtype=np.float64)
    edges = np.asarray(edges, dtype=np.float64)
    if coord.ndim != 1:
        raise ValueError(f"coord must be 1-D, got shape {coord.shape}")
    if values.shape[:1] != coord.shape or values.ndim not in (1, 2):
        raise ValueError(
            f"values must have shape (n,) or (n, k) with n = {coord.size}, got {values.shape}"
        )
    if (
        edges.ndim != 1
        or edges.size < 2
        or np.any(np.diff(edges) <= 0.0)
        or not np.all(np.isfinite(edges))
    ):
        raise ValueError(
            "edges must be a finite, strictly increasing 1-D array of at least 2 values"
        )
    n_bins = edges.size - 1
    idx = np.searchsorted(edges, coord, side="right") - 1
    idx[coord == edges[-1]] = n_bins - 1
    inside = (idx >= 0) & (idx < n_bins) & np.isfinite(coord)
    idx = idx[inside]
    counts = np.bincount(idx, minlength=n_bins).astype(np.int64)
    vals = values[inside]
    with np.errstate(invalid="ignore", divide="ignore"):
        if vals.ndim == 1:
            means = np.bincount(idx, weights=vals, minlength=n_bins) / counts
        else:
            sums = np.stack(
                [
                    np.bincount(idx, weights=vals[:, j], minlength=n_bins)
                    for j in range(vals.shape[1])
                ],
                axis=1,
            )
            means = sums / counts[:, None]
    centers = 0.5 * (edges[:-1] + edges[1:])
    return centers, means, counts
