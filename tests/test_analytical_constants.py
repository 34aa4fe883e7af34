"""Poroelastic constants of `coupler_cli.analytical` against independent expressions.

What is compared: our storage/diffusivity forms (derived from the FLM storage
``b de_v/dt + dp/dt / M_b`` and Darcy mobility ``kappa_0/mu_f``, paper Eqs. 11-12, 18)
against the forms printed in the paper below Eq. 29 (which follow Detournay & Cheng
1993 in terms of the undrained Poisson's ratio), and against D&C's loading efficiency
``gamma = B (1 + nu_u) / (3 (1 - nu_u))`` and Wang's (2000) ``b = 3 (nu_u - nu) /
[B (1 - 2 nu)(1 + nu_u)]``. The two sides are algebraically equal, so
the tolerance is round-off: rtol = 1e-12.
"""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from coupler_cli.analytical import (
    PoroelasticConstants,
    alpha_from_poisson,
    macroscopic_elastic_constants,
)

TABLE1 = dict(E0=2.15e10, alpha=0.3, b=0.5, M_b=6.1728e10, kappa_0=1.97e-20, mu_f=8.9e-4)


@pytest.fixture(params=[(0.3, 0.5), (1.0, 1.0), (0.1667, 0.25), (0.5455, 0.9)])
def constants(request):
    alpha, b = request.param
    kw = dict(TABLE1, alpha=alpha, b=b)
    return PoroelasticConstants.from_ldpm(**kw)


def test_ldpm_macroscopic_constants():
    E, nu = macroscopic_elastic_constants(2.15e10, 0.3)
    assert_allclose(E, 2.15e10 * 2.9 / 4.3, rtol=1e-14)
    assert_allclose(nu, 0.7 / 4.3, rtol=1e-14)
    # alpha = 1 is the isotropic-lattice case nu = 0, E = E0
    assert macroscopic_elastic_constants(3.0e10, 1.0) == (3.0e10, 0.0)


def test_alpha_from_poisson_matches_table2():
    for nu, alpha_table in [(0.0, 1.0), (0.1, 0.5455), (0.2, 0.1667)]:
        alpha = alpha_from_poisson(nu)
        assert round(alpha, 4) == alpha_table
        assert_allclose(macroscopic_elastic_constants(1.0, alpha)[1], nu, rtol=0, atol=1e-15)


def test_moduli_relations(constants):
    c = constants
    assert_allclose(c.G, c.E / (2 + 2 * c.nu), rtol=1e-14)
    assert_allclose(c.K, c.E / (3 * (1 - 2 * c.nu)), rtol=1e-14)
    assert_allclose(c.oedometric_modulus, 2 * c.G * (1 - c.nu) / (1 - 2 * c.nu), rtol=1e-12)
    assert_allclose(c.oedometric_modulus, c.lame_lambda + 2 * c.G, rtol=1e-12)
    # paper: K_u = M_b b^2 + E_c / [3 (1 - 2 nu)]
    assert_allclose(c.K_u, c.M_b * c.b**2 + c.E / (3 * (1 - 2 * c.nu)), rtol=1e-14)
    # undrained constrained modulus from nu_u, as for the drained one
    assert_allclose(
        c.undrained_oedometric_modulus, 2 * c.G * (1 - c.nu_u) / (1 - 2 * c.nu_u), rtol=1e-12
    )
    assert c.nu <= c.nu_u < 0.5


def test_storage_and_consolidation_coefficient_match_paper_forms(constants):
    c = constants
    nu, nu_u, G, b, M = c.nu, c.nu_u, c.G, c.b, c.M_b
    S_paper = (1 - nu_u) * (1 - 2 * nu) / (M * (1 - nu) * (1 - 2 * nu_u))
    assert_allclose(c.uniaxial_storage, S_paper, rtol=1e-12)
    kappa = c.mobility  # the paper's "kappa" is the mobility kappa_0/mu_f
    c_paper = 2 * kappa * G * (1 - nu) * (nu_u - nu) / (b**2 * (1 - 2 * nu) ** 2 * (1 - nu_u))
    assert_allclose(c.consolidation_coefficient, c_paper, rtol=1e-12)
    H = c.oedometric_modulus
    assert_allclose(c.consolidation_coefficient, c.mobility * M * H / (H + b**2 * M), rtol=1e-14)


def test_consolidation_coefficient_from_discrete_storage(constants):
    """c from the FLM storage per unit volume: d(zeta)/dp at fixed total stress.

    zeta = b e + p / M_b with the uniaxial strain e = (sigma + b p)/H; the finite
    difference of this chain gives S without using the closed form (rtol 1e-9:
    the difference quotient of a linear map, round-off only).
    """
    c = constants
    H = c.oedometric_modulus

    def zeta(p, sigma=-1.0e6):
        strain = (sigma + c.b * p) / H
        return c.b * strain + p / c.M_b

    dp = 1.0e5
    S_fd = (zeta(2.0e6 + dp) - zeta(2.0e6 - dp)) / (2 * dp)
    assert_allclose(c.uniaxial_storage, S_fd, rtol=1e-9)
    assert_allclose(c.consolidation_coefficient, c.mobility / S_fd, rtol=1e-9)


def test_loading_efficiency_matches_paper_and_dc(constants):
    c = constants
    upsilon = c.b * (1 - 2 * c.nu) / (2 - 2 * c.nu)
    assert_allclose(c.loading_efficiency, upsilon / (c.G * c.uniaxial_storage), rtol=1e-12)
    gamma_dc = c.skempton_B * (1 + c.nu_u) / (3 * (1 - c.nu_u))
    assert_allclose(c.loading_efficiency, gamma_dc, rtol=1e-12)
    # Wang (2000) Eq. 2.52: b = 3 (nu_u - nu) / [B (1 - 2 nu)(1 + nu_u)]
    assert_allclose(
        c.b, 3 * (c.nu_u - c.nu) / (c.skempton_B * (1 - 2 * c.nu) * (1 + c.nu_u)), rtol=1e-12
    )


def test_table1_numbers():
    """The paper's Table 1 gives c ~ 6.84e-7 m^2/s and tau(t_sim) ~ 0.59 (k_time t_sim)."""
    c = PoroelasticConstants.from_ldpm(**TABLE1)
    assert_allclose(c.consolidation_coefficient, 6.8423e-7, rtol=1e-4)
    tau_sim = c.consolidation_coefficient * 17.28e6 * 0.05 / (4 * 0.5**2)
    assert 0.55 < tau_sim < 0.65
    assert_allclose(c.loading_efficiency, 0.99845, rtol=1e-4)


@pytest.mark.parametrize(
    "bad",
    [
        dict(E=-1.0),
        dict(nu=0.5),
        dict(b=1.5),
        dict(M_b=0.0),
        dict(M_b=math.inf),
        dict(mobility=-1.0),
    ],
)
def test_invalid_constants_rejected(bad):
    kw = dict(E=1e10, nu=0.2, b=0.5, M_b=1e10, mobility=1e-17)
    kw.update(bad)
    with pytest.raises(ValueError):
        PoroelasticConstants(**kw)


def test_frozen():
    c = PoroelasticConstants.from_ldpm(**TABLE1)
    with pytest.raises(AttributeError):
        c.E = 1.0  # type: ignore[misc]
    assert np.isfinite(c.consolidation_coefficient)
