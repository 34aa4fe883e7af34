"""[mech.material] validation and the parameter array of the facet law.

Each bad input must raise mldpm_case.CaseError naming the key (the user fixes
the case file from the message alone); good input must land in the right slot
of the kernel's parameter vector (exact equality: these are copies and
products of the inputs).
"""

from __future__ import annotations

import numpy as np
import pytest

from mech_solver.law import N_PARAMS, MaterialParams
from mech_solver.law import params as P
from mldpm_case import Case, CaseError

GOOD = """
[biot]
b = 0.5                         # Biot coefficient [-], shared by [mech] and [flow]

[mech.material]
rho_s = 2460.0
E0 = 4.648e10
alpha = 0.5455
sigma_t = 4.648e6
l_t = 0.2
r_st = 4.1
n_t = 0.2
sigma_c0 = 1.0e8
mu_0 = 0.2
mu_inf = 0.0
sigma_N0 = 6.0e8
"""


def section(text):
    return Case.from_text(text, "case.toml").section("mech.material")


def test_good_section_reads_and_maps_to_array():
    m = MaterialParams.from_section(section(GOOD), b=0.5)
    assert m.E0 == 4.648e10 and m.alpha == 0.5455 and m.b == 0.5 and not m.elastic_only
    a = m.to_array()
    assert a.shape == (N_PARAMS,) and a.dtype == np.float64
    assert a[P.P_E0] == m.E0
    assert a[P.P_ET] == m.alpha * m.E0
    assert a[P.P_SIGMA_S] == m.r_st * m.sigma_t
    assert a[P.P_EPS_C0] == m.sigma_c0 / m.E0
    assert a[P.P_EPS_C1] == m.kappa_c0 * m.sigma_c0 / m.E0
    assert a[P.P_H_C0] == m.H_c0 * m.E0
    assert a[P.P_ELASTIC_ONLY] == 0.0
    assert a[P.P_HS_ALPHA] == m.r_s * m.E0 / m.alpha
    assert a[P.P_INV_ALPHA] == 1.0 / m.alpha
    assert np.isclose(m.G_t, m.l_t * m.sigma_t**2 / (2 * m.E0))


def _without(key):
    return "\n".join(line for line in GOOD.splitlines() if not line.startswith(key + " "))


def _with(key, value):
    return "\n".join(
        f"{key} = {value}" if line.startswith(key + " ") else line for line in GOOD.splitlines()
    )


@pytest.mark.parametrize("key", ["E0", "rho_s", "alpha", "sigma_t", "l_t", "r_st"])
def test_missing_required_key_is_named(key):
    with pytest.raises(CaseError, match=rf"\] {key}: missing"):
        MaterialParams.from_section(section(_without(key)))


def test_negative_modulus_is_named():
    with pytest.raises(CaseError, match=r"E0: must be > 0"):
        MaterialParams.from_section(section(_with("E0", "-4.6e10")))


@pytest.mark.parametrize(
    "key,value", [("E0", "21500"), ("sigma_t", "2.65e-3"), ("sigma_c0", "100"), ("l_t", "200")]
)
def test_unit_scale_mistakes_are_flagged(key, value):
    with pytest.raises(CaseError, match=rf"{key}: .*unit scale"):
        MaterialParams.from_section(section(_with(key, value)))


def test_unknown_key_is_refused_with_suggestion():
    with pytest.raises(CaseError, match=r"sigma_tt: unknown key; did you mean 'sigma_t'"):
        MaterialParams.from_section(section(GOOD + "sigma_tt = 1.0\n"))


def test_elastic_only_needs_no_fracture_keys():
    text = "[mech.material]\nrho_s = 2400.0\nE0 = 3.0e10\nalpha = 0.3\nelastic_only = true\n"
    m = MaterialParams.from_section(section(text))
    assert m.elastic_only and m.to_array()[P.P_ELASTIC_ONLY] == 1.0


def test_mu_inf_above_mu_0_is_refused():
    with pytest.raises(CaseError, match="mu_inf"):
        MaterialParams.from_section(section(_with("mu_inf", "0.5")))


def test_dataclass_checks_direct_construction():
    with pytest.raises(ValueError, match="E0"):
        MaterialParams(E0=-1.0)
    with pytest.raises(ValueError, match="k_t"):
        MaterialParams(k_t=1.5)
