"""Steady hollow-cylinder references of `coupler_cli.analytical` (paper Sec. 5.2).

What each test checks, against what, and why the tolerance is what it is:

- pressure: Eq. 37 meets p(r_i) = p_i, p(r_o) = 0 and the steady radial Darcy
  equation (r p')' = 0 (finite differences, atol 1e-6 of p_i: O(h^2) with h = 1e-4 m).
- b = 0 reduces to the Lame solution for a bore pressure p_m (plane strain and plane
  stress textbook forms, Timoshenko & Goodier Sec. 33): round-off, rtol 1e-12.
- an independent numerical solution of the radial Navier equation with the Biot
  pressure gradient, (lambda + 2G) (u'' + u'/r - u/r^2) = b p', by
  scipy.integrate.solve_bvp with the same boundary conditions, for every b, nu, outer
  condition, bore loading and plane condition offered: solve_bvp is run with tol 1e-8
  on a 200-node initial mesh, so rtol 1e-6 of the displacement scale has a wide margin.
- equilibrium of total stresses, d(sigma_r)/dr + (sigma_r - sigma_theta)/r = 0, and the
  equivalent effective-stress form with the Biot term -b dp/dr, by central differences
  (h = 1e-6 r_i; residual < 1e-6 of p_i / r_i, the truncation error being ~h^2 times
  the third derivative, ~1e-10 of it, and round-off ~1e-16 / h ~ 1e-10 of it).
- the stresses agree with the displacement through Hooke's law plus -b p (numerical
  derivative of u, same tolerance reasoning), and sigma_z of plane strain equals
  nu (sigma_r + sigma_theta) - (1 - 2 nu) b p.
- boundary conditions: sigma_r(r_i) = -p_m, sigma_r(r_o) = 0 or u(r_o) = 0, round-off.
- the paper's printed Eq. 38 equals, up to its overall sign and with r read as r/r_i,
  our "2d" plane-stress variant with a free outer surface: rtol 1e-12.
"""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import solve_bvp

from coupler_cli.analytical import (
    PoroelasticConstants,
    alpha_from_poisson,
    hollow_cylinder_pressure,
    hollow_cylinder_steady,
)

R_I, R_O, P_I = 0.1, 0.725, 50.0e6
E0, M_B = 4.648e10, 6.1728e10


def constants_for(nu, b):
    return PoroelasticConstants.from_ldpm(E0=E0, alpha=alpha_from_poisson(nu), b=b, M_b=M_B)


def effective_parameters(c, plane):
    G = c.G
    lam = c.lame_lambda
    if plane == "strain":
        return lam, G, c.b
    lam_ps = 2 * G * lam / (lam + 2 * G)
    if plane == "stress":
        return lam_ps, G, c.b * 2 * G / (lam + 2 * G)
    return lam_ps, G, c.b


CASES = [
    (nu, b, outer, p_m, plane)
    for nu in (0.0, 0.1, 0.2)
    for b in (0.0, 0.5, 1.0)
    for outer in ("free", "fixed")
    for p_m in (P_I, 0.0)
    for plane in ("strain", "stress", "2d")
    if not (b == 0.0 and p_m == 0.0)  # no load at all
]


def test_pressure_eq37():
    r = np.linspace(R_I, R_O, 2001)
    p = hollow_cylinder_pressure(r, r_i=R_I, r_o=R_O, p_i=P_I)
    assert_allclose(p[0], P_I, rtol=1e-14)
    assert abs(p[-1]) < 1e-6
    h = 1e-4
    rr = r[1:-1]

    def flux(x):
        p_hi = hollow_cylinder_pressure(np.clip(x + h / 2, R_I, R_O), r_i=R_I, r_o=R_O, p_i=P_I)
        p_lo = hollow_cylinder_pressure(np.clip(x - h / 2, R_I, R_O), r_i=R_I, r_o=R_O, p_i=P_I)
        return x * (p_hi - p_lo) / h

    inner = rr[(rr > R_I + h) & (rr < R_O - h)]
    div = (flux(inner + h / 2) - flux(inner - h / 2)) / h
    assert np.max(np.abs(div)) * R_I < 1e-6 * P_I


@pytest.mark.parametrize("plane", ["strain", "stress"])
@pytest.mark.parametrize("outer", ["free", "fixed"])
@pytest.mark.parametrize("nu", [0.0, 0.1, 0.2, 0.3])
def test_b0_reduces_to_lame(plane, outer, nu):
    c = PoroelasticConstants(E=3.0e10, nu=nu, b=0.0, M_b=M_B)
    r = np.linspace(R_I, R_O, 50)
    sol = hollow_cylinder_steady(r, c, r_i=R_I, r_o=R_O, p_i=P_I, outer=outer, plane=plane)
    E, a2, b2 = c.E, R_I**2, R_O**2
    if outer == "free":
        if plane == "strain":
            u = P_I * a2 * r / (E * (b2 - a2)) * ((1 - nu - 2 * nu**2) + b2 * (1 + nu) / r**2)
        else:
            u = P_I * a2 / (E * (b2 - a2)) * ((1 - nu) * r + (1 + nu) * b2 / r)
        sr = P_I * a2 / (b2 - a2) * (1 - b2 / r**2)
        st = P_I * a2 / (b2 - a2) * (1 + b2 / r**2)
        assert_allclose(sol.displacement, u, rtol=1e-12)
        assert_allclose(sol.sigma_r, sr, rtol=1e-12, atol=1e-9 * P_I)
        assert_allclose(sol.sigma_theta, st, rtol=1e-12)
    else:
        # u = A r + B/r with u(r_o) = 0 and sigma_r(r_i) = -p
        lam = (
            c.lame_lambda
            if plane == "strain"
            else 2 * c.G * c.lame_lambda / (c.lame_lambda + 2 * c.G)
        )
        G = c.G
        # sigma_r = 2(lam+G) A - 2G B / r^2 ; A = -B / r_o^2
        B = P_I / (2 * (lam + G) / b2 + 2 * G / a2)
        A = -B / b2
        assert_allclose(sol.displacement, A * r + B / r, rtol=1e-12, atol=1e-12 * abs(B / R_I))


def _bvp_displacement(c, outer, p_m, plane, r_eval):
    lam, G, b = effective_parameters(c, plane)
    H = lam + 2 * G
    log_io = math.log(R_O / R_I)

    def dpdr(r):
        return -P_I / (r * log_io)

    def pressure(r):
        return P_I * np.log(R_O / r) / log_io

    def rhs(r, y):
        u, du = y
        return np.vstack([du, -du / r + u / r**2 + b * dpdr(r) / H])

    def sigma_r(r, u, du):
        return H * du + lam * u / r - b * pressure(r)

    def bc(ya, yb):
        first = sigma_r(R_I, ya[0], ya[1]) + p_m
        second = sigma_r(R_O, yb[0], yb[1]) if outer == "free" else yb[0] * H / R_O
        return np.array([first / P_I, second / P_I])

    mesh = np.linspace(R_I, R_O, 200)
    guess = np.zeros((2, mesh.size))
    sol = solve_bvp(rhs, bc, mesh, guess, tol=1e-8, max_nodes=100000)
    assert sol.success, sol.message
    return sol.sol(r_eval)[0]


@pytest.mark.parametrize("nu,b,outer,p_m,plane", CASES)
def test_against_solve_bvp(nu, b, outer, p_m, plane):
    c = constants_for(nu, b)
    r = np.linspace(R_I, R_O, 60)
    sol = hollow_cylinder_steady(r, c, r_i=R_I, r_o=R_O, p_i=P_I, p_m=p_m, outer=outer, plane=plane)
    u_bvp = _bvp_displacement(c, outer, p_m, plane, r)
    scale = np.max(np.abs(sol.displacement))
    assert_allclose(sol.displacement, u_bvp, rtol=0, atol=1e-6 * scale)


@pytest.mark.parametrize("nu,b,outer,p_m,plane", CASES)
def test_equilibrium_constitution_and_bcs(nu, b, outer, p_m, plane):
    c = constants_for(nu, b)
    lam, G, b_eff = effective_parameters(c, plane)
    H = lam + 2 * G
    h = 1e-6 * R_I
    r = np.linspace(R_I + 2 * h, R_O - 2 * h, 80)

    def at(x):
        return hollow_cylinder_steady(
            x, c, r_i=R_I, r_o=R_O, p_i=P_I, p_m=p_m, outer=outer, plane=plane
        )

    s, sp, sm = at(r), at(r + h), at(r - h)
    scale = P_I / R_I
    # total-stress equilibrium (no body force)
    dsr = (sp.sigma_r - sm.sigma_r) / (2 * h)
    assert np.max(np.abs(dsr + (s.sigma_r - s.sigma_theta) / r)) < 1e-6 * scale
    # effective-stress form: d sigma'_r/dr + (sigma'_r - sigma'_theta)/r - b dp/dr = 0
    eff = lambda sol: sol.sigma_r + b_eff * sol.pressure  # noqa: E731
    d_eff = (eff(sp) - eff(sm)) / (2 * h)
    dp = (sp.pressure - sm.pressure) / (2 * h)
    assert np.max(np.abs(d_eff + (s.sigma_r - s.sigma_theta) / r - b_eff * dp)) < 1e-6 * scale
    # Hooke's law with the Biot term, from the displacement alone
    du = (sp.displacement - sm.displacement) / (2 * h)
    ur = s.displacement / r
    assert np.max(np.abs(H * du + lam * ur - b_eff * s.pressure - s.sigma_r)) < 1e-6 * P_I
    assert np.max(np.abs(lam * du + H * ur - b_eff * s.pressure - s.sigma_theta)) < 1e-6 * P_I
    if plane == "strain":
        expect_z = c.nu * (s.sigma_r + s.sigma_theta) - (1 - 2 * c.nu) * c.b * s.pressure
        assert_allclose(s.sigma_z, expect_z, rtol=0, atol=1e-9 * P_I)
    else:
        assert np.all(s.sigma_z == 0.0)
    # boundary conditions
    ends = at(np.array([R_I, R_O]))
    assert_allclose(ends.sigma_r[0], -p_m, rtol=0, atol=1e-9 * P_I)
    assert_allclose(ends.pressure, [P_I, 0.0], rtol=1e-14, atol=1e-6)
    if outer == "free":
        assert abs(ends.sigma_r[1]) < 1e-9 * P_I
    else:
        assert abs(ends.displacement[1]) < 1e-12 * np.max(np.abs(s.displacement))


def _eq38_printed(r_bar, b, nu, p_bar, r_o_bar):
    """The paper's Eq. 38 as printed, reading its bare 'r' as r_bar."""
    k = r_o_bar**2 / (r_o_bar**2 - 1)
    first = (
        -b
        * p_bar
        * (1 - nu**2)
        / 2
        * (
            k * ((1 + nu) / (1 - nu) / r_bar + r_bar)
            + r_bar * (1 / (1 + nu) - np.log(r_bar)) / np.log(r_o_bar)
        )
    )
    second = -(1 - b) * p_bar * k * ((1 + nu) / r_bar + r_bar * (1 - nu) / r_o_bar**2)
    return first + second


@pytest.mark.parametrize("nu", [0.0, 0.1, 0.2])
@pytest.mark.parametrize("b", [0.0, 0.5, 1.0])
def test_eq38_is_the_2d_plane_stress_solution_with_flipped_sign(nu, b):
    c = constants_for(nu, b)
    r = np.linspace(R_I, R_O, 40)
    sol = hollow_cylinder_steady(r, c, r_i=R_I, r_o=R_O, p_i=P_I, outer="free", plane="2d")
    printed = _eq38_printed(sol.r_bar, b, nu, sol.p_bar, R_O / R_I)
    assert_allclose(sol.u_bar, -printed, rtol=1e-12)
    # and it differs from the plane-strain 3-D solution we simulate once nu > 0
    strain = hollow_cylinder_steady(r, c, r_i=R_I, r_o=R_O, p_i=P_I, outer="free", plane="strain")
    gap = np.max(np.abs(strain.u_bar - sol.u_bar)) / np.max(np.abs(sol.u_bar))
    assert (gap < 1e-12) if nu == 0.0 else (gap > 1e-3)


def test_normalised_output_and_sign():
    c = constants_for(0.1, 0.5)
    r = np.linspace(R_I, R_O, 11)
    sol = hollow_cylinder_steady(r, c, r_i=R_I, r_o=R_O, p_i=P_I)
    assert_allclose(sol.r_bar, r / R_I, rtol=1e-15)
    assert_allclose(sol.u_bar_over_p_bar, sol.displacement / R_I / (P_I / c.E), rtol=1e-14)
    assert np.all(sol.displacement > 0.0)  # outward expansion
    # a stiffer Biot coupling pushes the wall further out (paper Figs. 14-16)
    u_b = [
        hollow_cylinder_steady(r, constants_for(0.1, b), r_i=R_I, r_o=R_O, p_i=P_I).displacement[-1]
        for b in (0.0, 0.5, 1.0)
    ]
    assert u_b[0] < u_b[1] < u_b[2]


def test_invalid_arguments():
    c = constants_for(0.1, 0.5)
    with pytest.raises(ValueError):
        hollow_cylinder_steady(0.05, c, r_i=R_I, r_o=R_O, p_i=P_I)
    with pytest.raises(ValueError):
        hollow_cylinder_steady(0.2, c, r_i=R_I, r_o=R_O, p_i=P_I, outer="clamped")
    with pytest.raises(ValueError):
        hollow_cylinder_steady(0.2, c, r_i=R_I, r_o=R_O, p_i=P_I, plane="axisymmetric")
    with pytest.raises(ValueError):
        hollow_cylinder_pressure(0.2, r_i=0.8, r_o=R_O, p_i=P_I)
