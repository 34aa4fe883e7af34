"""Material parameters of the LDPM facet law and their flat array for numba.

Names follow the paper's Table 3 (Yin et al. 2024) and, for the parameters that
Table 3 does not list, Cusatis, Pelessone & Mencarelli 2011 (LDPM Part I,
"C2011" below). Everything is SI: stresses and moduli in [Pa], lengths in [m].
The hardening moduli ``H_c0``, ``H_c1`` and the shear softening modulus are
given as ratios to ``E0`` (as in the Chrono-style decks of the paper); the
ratios are turned into moduli once, in :meth:`MaterialParams.to_array`.

``to_array`` returns a float64 vector read by the numba kernel
:func:`mech_solver.law.kernel.facet_update`. The ``P_*`` constants below are
its index map; derived quantities (``alpha E0``, ``sigma_s``, ``e_c0`` ...) are
precomputed there so the hot loop does not redo them per facet.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

import numpy as np

#: ell / l_t beyond which the long-edge guard applies (see tension_shear)
CHI = 0.99

# ---------------------------------------------------------------------------
# index map of the parameter array (to_array); never reorder without updating
# the kernel, the naive twin (tests/reference/mech_law_reference.py) and docs.
# ---------------------------------------------------------------------------
#: normal modulus E_N = E0 [Pa] (Eq. 2)
P_E0 = 0
#: normal-shear coupling alpha [-] (Eq. 2)
P_ALPHA = 1
#: shear modulus E_T = alpha E0 [Pa] (Eq. 2)
P_ET = 2
#: mesoscale tensile strength sigma_t [Pa] (Eq. 4)
P_SIGMA_T = 3
#: tensile characteristic length l_t [m] (H_t = 2 E0 / (l_t / ell - 1))
P_L_T = 4
#: shear strength (cohesion) sigma_s = r_st sigma_t [Pa] (Eqs. 4, 7)
P_SIGMA_S = 5
#: 4 alpha / r_st^2 [-], the constant inside sigma_0(omega) (Eq. 4)
P_C_OMEGA = 6
#: softening exponent n_t [-] (H_0(omega))
P_N_T = 7
#: shear softening modulus H_s = r_s E0 [Pa] (H_0(omega))
P_H_S = 8
#: tensile unloading parameter k_t [-] (C2011 / Chrono TensileUnloading)
P_K_T = 9
#: compressive yield stress sigma_c0 [Pa] (Eq. 6)
P_SIGMA_C0 = 10
#: strain at the onset of pore collapse e_c0 = sigma_c0 / E0 [-] (Eq. 6)
P_EPS_C0 = 11
#: strain at the onset of rehardening e_c1 = kappa_c0 e_c0 [-] (Eq. 6)
P_EPS_C1 = 12
#: volumetric strain e_V0 = kappa_c3 e_c0 [-] (r_DV, Eq. 6)
P_EPS_V0 = 13
#: initial hardening modulus H_c0 [Pa] (= ratio H_c0 times E0)
P_H_C0 = 14
#: final hardening modulus H_c1 [Pa] (= ratio H_c1 times E0)
P_H_C1 = 15
#: deviatoric strain threshold ratio kappa_c1 [-]
P_KAPPA_C1 = 16
#: deviatoric damage parameter kappa_c2 [-]
P_KAPPA_C2 = 17
#: volumetric-deviatoric coupling beta [-] (e_DV = e_V + beta e_D)
P_BETA = 18
#: normal unloading modulus in compaction E_d = k_d E0 [Pa]
P_E_D = 19
#: initial friction coefficient mu_0 [-] (Eq. 7)
P_MU_0 = 20
#: asymptotic friction coefficient mu_inf [-]
P_MU_INF = 21
#: transitional normal stress sigma_N0 [Pa]
P_SIGMA_N0 = 22
#: 1.0 for a linear elastic analysis, 0.0 for the full law
P_ELASTIC_ONLY = 23
#: 1 / E0 [1/Pa]
P_INV_E0 = 24
#: 1 / E_T [1/Pa]
P_INV_ET = 25
#: sqrt(alpha) [-]
P_SQRT_ALPHA = 26
#: chi l_t [m]: edges at least this long get the long-edge guard (tension_shear.CHI)
P_CHI_LT = 27
#: (sigma_lb / E0)^2 [-]: below this maximum effective strain (squared) no facet
#: (ell < chi l_t) is damaged, sigma_lb = min over omega of sigma_0(omega) (kernel fast path)
P_EPS_LB2 = 28
#: H_s / alpha [Pa], the pure-shear end of H_0(omega)
P_HS_ALPHA = 29
#: 1 / alpha [-]
P_INV_ALPHA = 30
#: 1 / (2 sigma_t) [1/Pa] (sigma_0 of Eq. 4 without a division)
P_HALF_INV_SIGMA_T = 31
#: length of the parameter array
N_PARAMS = 32


@dataclass(frozen=True)
class MaterialParams:
    """LDPM solid-phase material (paper Table 3; C2011 Sec. 2.4).

    Defaults for the secondary parameters are the paper's decks
    (``external/mldpm-abaqus-benchmarks/*/*.inp``, converted to SI); the
    primary ones (``rho_s``, ``E0``, ``alpha`` and, unless ``elastic_only``,
    ``sigma_t``, ``l_t``, ``r_st``) have no safe default and are required in a
    case file.
    """

    #: solid density rho_s [kg/m^3]
    rho_s: float = 2460.0
    #: mesoscale normal modulus E0 [Pa]
    E0: float = 4.648e10
    #: normal-shear coupling alpha [-]
    alpha: float = 0.5455
    #: mesoscale tensile strength sigma_t [Pa]
    sigma_t: float = 4.648e6
    #: tensile characteristic length l_t = 2 E0 G_t / sigma_t^2 [m]
    l_t: float = 0.2
    #: shear-to-tensile strength ratio r_st = sigma_s / sigma_t [-]
    r_st: float = 4.1
    #: softening exponent n_t [-]
    n_t: float = 0.2
    #: compressive yielding stress sigma_c0 [Pa]
    sigma_c0: float = 1.0e8
    #: initial hardening modulus ratio H_c0 / E0 [-]
    H_c0: float = 0.4
    #: final hardening modulus ratio H_c1 / E0 [-]
    H_c1: float = 0.1
    #: transitional strain ratio kappa_c0 = e_c1 / e_c0 [-]
    kappa_c0: float = 4.0
    #: deviatoric strain threshold ratio kappa_c1 [-]
    kappa_c1: float = 1.0
    #: deviatoric damage parameter kappa_c2 [-]
    kappa_c2: float = 5.0
    #: volumetric strain ratio at the onset of pore collapse kappa_c3 = e_V0 / e_c0 [-]
    kappa_c3: float = 0.1
    #: initial internal friction coefficient mu_0 [-]
    mu_0: float = 0.2
    #: asymptotic internal friction coefficient mu_inf [-]
    mu_inf: float = 0.0
    #: transitional normal stress sigma_N0 [Pa]
    sigma_N0: float = 6.0e8
    #: shear softening ratio r_s = H_s / E0 [-] (deck ShearSoftening; 0: perfectly plastic pure shear)
    r_s: float = 0.0
    #: tensile unloading parameter k_t [-] (deck TensileUnloading), 0 <= k_t <= 1
    k_t: float = 0.0
    #: densification ratio k_d = E_d / E0 [-] (deck DensificationRatio)
    k_d: float = 1.0
    #: volumetric-deviatoric coupling beta [-] (deck VolumetricDeviatoricCoupling)
    beta: float = 0.0
    #: linear elastic analysis (deck ElasticAnalysisFlag)
    elastic_only: bool = False
    #: Biot coefficient b [-] (Eq. 8); the law itself never uses it
    b: float = 0.0

    # ------------------------------------------------------------------
    @property
    def sigma_s(self) -> float:
        """Shear strength (cohesion) sigma_s = r_st sigma_t [Pa]."""
        return self.r_st * self.sigma_t

    @property
    def G_t(self) -> float:
        """Mesoscale tensile fracture energy G_t = l_t sigma_t^2 / (2 E0) [J/m^2]."""
        return self.l_t * self.sigma_t**2 / (2.0 * self.E0)

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "elastic_only":
                continue
            if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
                raise ValueError(f"MaterialParams.{f.name} must be a finite number, got {v!r}")
        positive = ["rho_s", "E0", "alpha"]
        if not self.elastic_only:
            positive += ["sigma_t", "l_t", "r_st", "n_t", "sigma_c0", "kappa_c0", "sigma_N0", "k_d"]
        for name in positive:
            if getattr(self, name) <= 0.0:
                raise ValueError(f"MaterialParams.{name} must be > 0, got {getattr(self, name)!r}")
        nonneg = [
            "H_c0",
            "H_c1",
            "kappa_c1",
            "kappa_c2",
            "kappa_c3",
            "mu_0",
            "mu_inf",
            "r_s",
            "k_t",
            "beta",
        ]
        for name in nonneg:
            if getattr(self, name) < 0.0:
                raise ValueError(f"MaterialParams.{name} must be >= 0, got {getattr(self, name)!r}")
        if self.k_t > 1.0:
            raise ValueError(f"MaterialParams.k_t must be <= 1, got {self.k_t!r}")
        if not 0.0 <= self.b <= 1.0:
            raise ValueError(f"MaterialParams.b must be in [0, 1], got {self.b!r}")

    # ------------------------------------------------------------------
    @classmethod
    def from_section(cls, sec, b: float = 0.0) -> MaterialParams:
        """Read ``[mech.material]`` (SI units) from an :class:`mldpm_case.Section`;
        ``b`` is the Biot coefficient of the case's ``[biot]`` table (one value for
        both solvers).

        Required: ``rho_s``, ``E0``, ``alpha``; and ``sigma_t``, ``l_t``,
        ``r_st`` unless ``elastic_only = true``. The others default to the
        decks' values (see the class). A value outside its ``typical`` range
        is refused as a unit-scale mistake (e.g. ``E0 = 21500``, MPa for Pa).
        Unknown keys are refused.
        """
        d = cls()
        g = sec.get_float
        elastic_only = sec.get_bool("elastic_only", False)

        def frac(key, default, **kw):
            # fracture keys are required unless the analysis is elastic
            return g(key, default, **kw) if elastic_only else g(key, **kw)

        def opt(key, default, **kw):
            return g(key, default, **kw)

        kw_pa = dict(unit="Pa")
        vals = dict(
            rho_s=g("rho_s", min_exclusive=0.0, typical=(100.0, 3.0e4), unit="kg/m^3"),
            E0=g("E0", min_exclusive=0.0, typical=(1.0e6, 1.0e13), **kw_pa),
            alpha=g("alpha", min_exclusive=0.0, max=10.0),
            sigma_t=frac("sigma_t", d.sigma_t, min_exclusive=0.0, typical=(1.0e3, 1.0e10), **kw_pa),
            l_t=frac("l_t", d.l_t, min_exclusive=0.0, typical=(1.0e-5, 1.0e2), unit="m"),
            r_st=frac("r_st", d.r_st, min_exclusive=0.0, max=1.0e3),
            n_t=opt("n_t", d.n_t, min_exclusive=0.0, max=100.0),
            sigma_c0=opt(
                "sigma_c0", d.sigma_c0, min_exclusive=0.0, typical=(1.0e4, 1.0e11), **kw_pa
            ),
            H_c0=opt("H_c0", d.H_c0, min=0.0, max=100.0),
            H_c1=opt("H_c1", d.H_c1, min=0.0, max=100.0),
            kappa_c0=opt("kappa_c0", d.kappa_c0, min_exclusive=0.0, max=1.0e4),
            kappa_c1=opt("kappa_c1", d.kappa_c1, min=0.0, max=1.0e4),
            kappa_c2=opt("kappa_c2", d.kappa_c2, min=0.0, max=1.0e4),
            kappa_c3=opt("kappa_c3", d.kappa_c3, min=0.0, max=1.0e4),
            mu_0=opt("mu_0", d.mu_0, min=0.0, max=100.0),
            mu_inf=opt("mu_inf", d.mu_inf, min=0.0, max=100.0),
            sigma_N0=opt(
                "sigma_N0", d.sigma_N0, min_exclusive=0.0, typical=(1.0e4, 1.0e12), **kw_pa
            ),
            r_s=opt("r_s", d.r_s, min=0.0, max=100.0),
            k_t=opt("k_t", d.k_t, min=0.0, max=1.0),
            k_d=opt("k_d", d.k_d, min_exclusive=0.0, max=1.0e3),
            beta=opt("beta", d.beta, min=0.0, max=100.0),
        )
        sec.reject_unknown()
        if vals["mu_inf"] > vals["mu_0"]:
            raise sec.error("mu_inf", f"must be <= mu_0 = {vals['mu_0']:g}, got {vals['mu_inf']:g}")
        return cls(elastic_only=elastic_only, b=float(b), **vals)

    # ------------------------------------------------------------------
    def to_array(self) -> np.ndarray:
        """The flat float64 parameter vector for the kernel (index map ``P_*``)."""
        p = np.zeros(N_PARAMS, dtype=np.float64)
        E0 = self.E0
        p[P_E0] = E0
        p[P_ALPHA] = self.alpha
        p[P_ET] = self.alpha * E0
        p[P_SIGMA_T] = self.sigma_t
        p[P_L_T] = self.l_t
        p[P_SIGMA_S] = self.r_st * self.sigma_t
        p[P_C_OMEGA] = 4.0 * self.alpha / (self.r_st * self.r_st)
        p[P_N_T] = self.n_t
        p[P_H_S] = self.r_s * E0
        p[P_K_T] = self.k_t
        p[P_SIGMA_C0] = self.sigma_c0
        p[P_EPS_C0] = self.sigma_c0 / E0
        p[P_EPS_C1] = self.kappa_c0 * self.sigma_c0 / E0
        p[P_EPS_V0] = self.kappa_c3 * self.sigma_c0 / E0
        p[P_H_C0] = self.H_c0 * E0
        p[P_H_C1] = self.H_c1 * E0
        p[P_KAPPA_C1] = self.kappa_c1
        p[P_KAPPA_C2] = self.kappa_c2
        p[P_BETA] = self.beta
        p[P_E_D] = self.k_d * E0
        p[P_MU_0] = self.mu_0
        p[P_MU_INF] = self.mu_inf
        p[P_SIGMA_N0] = self.sigma_N0
        p[P_ELASTIC_ONLY] = 1.0 if self.elastic_only else 0.0
        p[P_INV_E0] = 1.0 / E0
        p[P_INV_ET] = 1.0 / (self.alpha * E0)
        p[P_SQRT_ALPHA] = math.sqrt(self.alpha)
        p[P_CHI_LT] = CHI * self.l_t
        sigma_lb = self.min_sigma0()
        p[P_EPS_LB2] = (sigma_lb / E0) ** 2
        p[P_HS_ALPHA] = self.r_s * E0 / self.alpha
        p[P_INV_ALPHA] = 1.0 / self.alpha
        p[P_HALF_INV_SIGMA_T] = 0.5 / self.sigma_t
        return p

    def min_sigma0(self) -> float:
        """min over omega in [0, pi/2] of sigma_0(omega) (Eq. 4) [Pa], with a 1e-9 margin.

        sigma_0 = 2 sigma_t / D(s), D(s) = s + sqrt(c + (1 - c) s^2), s = sin(omega),
        c = 4 alpha / r_st^2. D is largest at s = 1 (D = 2) for c <= 2 and at
        s = 1/sqrt(c - 1) (D = c / sqrt(c - 1)) for c > 2.
        """
        c = 4.0 * self.alpha / self.r_st**2
        d_max = 2.0 if c <= 2.0 else c / math.sqrt(c - 1.0)
        return 2.0 * self.sigma_t / d_max * (1.0 - 1.0e-9)

    def as_dict(self) -> dict:
        """Plain dict of the fields (for results metadata)."""
        return asdict(self)
