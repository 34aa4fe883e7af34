"""Terzaghi consolidation references of `coupler_cli.analytical` (paper Eqs. 29-36).

What each test checks, against what, and why the tolerance is what it is:

- limits: t -> inf (mode 1: p -> 0 and settlement -> t* L/H; mode 2: p -> p*,
  rebound -> -b p* L/H = -Upsilon p* L/G) and t -> 0+ (the undrained response,
  p0 = b M_b t*/(H + b^2 M_b) and u = t* L (1 - chi)/H_u, i.e. the paper's
  t* L (1-2nu_u)/(2G(1-nu_u))). The neglected series terms are ~exp(-pi^2 tau), far
  below round-off at tau = 8, so rtol/atol ~1e-10 relative to the load scale.
- series: the Fourier and the short-time erfc (image) forms are derived separately;
  they agree to round-off (atol 1e-13) across the switch; the adaptive truncation meets
  the requested tolerance when compared with a brute-force sum of the series exactly as
  printed in the paper (Eqs. 32 and 34; 4001 or 200001 terms, whose own truncation
  error bounds the tolerance used).
- method of lines: a second-order finite-difference solution of the diffusion equation
  (p_t = c p_zz + source, Dirichlet top, no-flux base; stiff BDF with rtol 1e-10) on
  N = 50, 100, 200 intervals. Its spatial error is O(h^2): we assert the observed rate
  (>= 1.8) and the N = 200 error (< 5e-5 of the load, a margin of ~3 over the measured
  1.7e-5 at the earliest time, where the t = 0 jump at the top makes it largest).
  The displacement is checked by integrating the FD strain with the trapezoid rule
  (same order; < 1e-4 of the settlement scale).
- ramp: the closed-form Duhamel superposition is compared with a numerical
  convolution of the step solution (adaptive quadrature, rtol 1e-10), so agreement to
  rtol 1e-8 (atol 1e-9 of the load) tests the algebra of the modal/erfc ramp forms.
"""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy import integrate, sparse

from coupler_cli.analytical import (
    PoroelasticConstants,
    _kernel_fourier,
    _kernel_images,
    terzaghi_displacement,
    terzaghi_F1,
    terzaghi_F2,
    terzaghi_initial_pressure,
    terzaghi_pressure,
    terzaghi_settlement,
)

L = 0.5
LOAD = 1.0e6
CONSTANTS = PoroelasticConstants.from_ldpm(
    E0=2.15e10, alpha=0.3, b=0.5, M_b=6.1728e10, kappa_0=1.97e-20, mu_f=8.9e-4
)
C = CONSTANTS.consolidation_coefficient
T_OF_TAU = 4.0 * L**2 / C  # physical time per unit tau [s]


def kw(mode, **extra):
    return dict(mode=mode, load=LOAD, L=L, **extra)


# ------------------------------------------------------------------------- limits
def test_mode1_long_time_limit():
    z = np.linspace(0.0, L, 21)
    p = terzaghi_pressure(z, 8.0 * T_OF_TAU, CONSTANTS, **kw(1))
    assert_allclose(p, 0.0, atol=1e-10 * LOAD)
    u = terzaghi_displacement(z, 8.0 * T_OF_TAU, CONSTANTS, **kw(1))
    H = CONSTANTS.oedometric_modulus
    assert_allclose(u, LOAD * (L - z) / H, rtol=1e-10, atol=1e-14)
    assert_allclose(
        terzaghi_settlement(8.0 * T_OF_TAU, CONSTANTS, **kw(1)), LOAD * L / H, rtol=1e-10
    )


def test_mode1_undrained_limit():
    c = CONSTANTS
    p0 = terzaghi_initial_pressure(c, LOAD)
    H, b, M = c.oedometric_modulus, c.b, c.M_b
    assert_allclose(p0, b * M * LOAD / (H + b**2 * M), rtol=1e-14)
    z = np.linspace(0.0, L, 11)
    u_paper = LOAD * L * (1 - 2 * c.nu_u) / (2 * c.G * (1 - c.nu_u)) * (1 - z / L)
    # t = 0 is the limit 0+ (exact); at tau = 1e-12 the drained boundary layer of
    # thickness ~sqrt(c t) has already relieved a fraction ~4 sqrt(tau)/sqrt(pi) = 2.3e-6
    # of the top settlement's consolidation part, hence rtol 1e-5 there.
    for t, rtol in ((0.0, 1e-12), (1e-12 * T_OF_TAU, 1e-5)):
        p = terzaghi_pressure(z, t, c, **kw(1))
        assert p[0] == 0.0  # drained top
        assert_allclose(p[1:], p0, rtol=1e-12)
        u = terzaghi_displacement(z, t, c, **kw(1))
        assert_allclose(u, u_paper, rtol=rtol, atol=1e-16)
        assert_allclose(u[0], LOAD * L / c.undrained_oedometric_modulus, rtol=rtol)


def test_mode1_consolidation_amount_matches_eq33_with_t_star():
    """Eq. 33's second coefficient, read with t* (the printed p* is a typo)."""
    c = CONSTANTS
    du = terzaghi_settlement(8.0 * T_OF_TAU, c, **kw(1)) - terzaghi_settlement(0.0, c, **kw(1))
    assert_allclose(
        du, LOAD * L * (c.nu_u - c.nu) / (2 * c.G * (1 - c.nu) * (1 - c.nu_u)), rtol=1e-10
    )


def test_mode2_limits():
    c = CONSTANTS
    z = np.linspace(0.0, L, 11)
    p_inf = terzaghi_pressure(z, 8.0 * T_OF_TAU, c, **kw(2))
    assert_allclose(p_inf, LOAD, rtol=1e-10)
    upsilon = c.b * (1 - 2 * c.nu) / (2 - 2 * c.nu)
    u_top_inf = terzaghi_settlement(8.0 * T_OF_TAU, c, **kw(2))
    assert_allclose(u_top_inf, -upsilon * LOAD * L / c.G, rtol=1e-10)
    assert u_top_inf < 0.0  # rebound
    p_0 = terzaghi_pressure(z, 1e-9 * T_OF_TAU, c, **kw(2))
    assert p_0[0] == LOAD
    assert_allclose(p_0[1:], 0.0, atol=1e-12 * LOAD)
    assert abs(terzaghi_settlement(1e-9 * T_OF_TAU, c, **kw(2))) < 1e-4 * abs(u_top_inf)


def test_pressure_monotone_in_time_and_bounded():
    z = np.linspace(0.0, L, 51)
    times = np.array([0.001, 0.01, 0.05, 0.2, 0.6]) * T_OF_TAU
    p1 = terzaghi_pressure(z[:, None], times[None, :], CONSTANTS, **kw(1))
    p2 = terzaghi_pressure(z[:, None], times[None, :], CONSTANTS, **kw(2))
    p0 = terzaghi_initial_pressure(CONSTANTS, LOAD)
    assert np.all(np.diff(p1, axis=1) <= 1e-9 * LOAD) and np.all(
        np.diff(p2, axis=1) >= -1e-9 * LOAD
    )
    assert p1.min() >= -1e-12 * LOAD and p1.max() <= p0 * (1 + 1e-12)
    assert p2.min() >= -1e-12 * LOAD and p2.max() <= LOAD * (1 + 1e-12)


# ------------------------------------------------------------------------- series
@pytest.mark.parametrize("kind", ["E_sin", "E_cos", "I_sin", "I_cos"])
@pytest.mark.parametrize("tau", [0.002, 0.01, 0.02, 0.05, 0.1])
def test_fourier_and_image_forms_agree(kind, tau):
    chi = np.linspace(0.0, 1.0, 101)
    fourier = _kernel_fourier(kind, chi, tau, 1e-15)
    images = _kernel_images(kind, chi, tau, 1e-15)
    assert_allclose(fourier, images, rtol=0, atol=1e-13)


def _F1_printed(chi, tau, n_terms):
    m = np.arange(1, 2 * n_terms, 2, dtype=float)
    return 1.0 - np.sum(
        4
        / (m * np.pi)
        * np.sin(np.multiply.outer(chi, m) * np.pi / 2)
        * np.exp(-(m**2) * np.pi**2 * tau),
        axis=-1,
    )


def _F2_printed(chi, tau, n_terms):
    m = np.arange(1, 2 * n_terms, 2, dtype=float)
    return np.sum(
        8
        / (m * np.pi) ** 2
        * np.cos(np.multiply.outer(chi, m) * np.pi / 2)
        * (1 - np.exp(-(m**2) * np.pi**2 * tau)),
        axis=-1,
    )


@pytest.mark.parametrize("tau", [1e-4, 1e-3, 0.03, 0.3])
def test_series_match_printed_sums(tau):
    chi = np.linspace(0.0, 1.0, 41)
    # Eq. 32 printed: 4001 terms; neglected terms < exp(-(8003 pi)^2 1e-4) ~ 0
    assert_allclose(terzaghi_F1(chi, tau), _F1_printed(chi, tau, 4001), rtol=0, atol=1e-12)
    # Eq. 34 printed converges only like 1/m^2: 200001 terms leave a tail < 4/(pi^2 4e5) ~ 1e-6
    assert_allclose(terzaghi_F2(chi, tau), _F2_printed(chi, tau, 200001), rtol=0, atol=2e-6)


def test_requested_tolerance_is_met():
    chi = np.linspace(0.0, 1.0, 41)
    for tau in (1e-5, 1e-3, 0.05, 0.5):
        exact = terzaghi_F1(chi, tau, tol=1e-15)
        for tol in (1e-4, 1e-8):
            assert np.max(np.abs(terzaghi_F1(chi, tau, tol=tol) - exact)) < tol


def test_F_boundary_values():
    tau = np.array([1e-6, 1e-3, 0.05, 1.0])
    assert_allclose(terzaghi_F1(0.0, tau), 1.0, atol=1e-14)  # p = p* at the top (mode 2)
    assert_allclose(terzaghi_F2(1.0, tau), 0.0, atol=1e-14)  # u = 0 at the base
    assert_allclose(terzaghi_F2(0.0, 50.0), 1.0, atol=1e-14)


def test_invalid_arguments():
    with pytest.raises(ValueError):
        terzaghi_pressure(0.1, 1.0, CONSTANTS, mode=3, load=LOAD, L=L)
    with pytest.raises(ValueError):
        terzaghi_pressure(0.6, 1.0, CONSTANTS, **kw(1))
    with pytest.raises(ValueError):
        terzaghi_pressure(0.1, -1.0, CONSTANTS, **kw(1))
    with pytest.raises(ValueError):
        terzaghi_pressure(0.1, 1.0, PoroelasticConstants(E=1e10, nu=0.2, b=0.5, M_b=1e10), **kw(1))


# ---------------------------------------------------------------- method of lines
def _method_of_lines(n_intervals, mode, times, rise_time=0.0):
    """p_t = c p_zz + s(t) on a vertex grid, ghost node for the no-flux base."""
    h = L / n_intervals
    z = np.linspace(0.0, L, n_intervals + 1)
    n = n_intervals
    lower = np.ones(n - 1)
    lower[-1] = 2.0  # p_{N+1} = p_{N-1}
    lap = sparse.diags([lower, -2.0 * np.ones(n), np.ones(n - 1)], [-1, 0, 1], format="csr") * (
        C / h**2
    )
    p0 = terzaghi_initial_pressure(CONSTANTS, LOAD)

    def ramp(t):
        return 1.0 if rise_time == 0.0 else min(t / rise_time, 1.0)

    def top(t):
        return 0.0 if mode == 1 else LOAD * ramp(t)

    def source(t):
        # mode 1: S dp/dt - (b/H) dt*/dt = mobility p_zz  ->  source = p0/t* dt*/dt
        return p0 / rise_time if (mode == 1 and 0.0 < rise_time and t < rise_time) else 0.0

    def rhs(t, y):
        dy = lap @ y + source(t)
        dy[0] += C / h**2 * top(t)
        return dy

    y = np.full(n, p0 if (mode == 1 and rise_time == 0.0) else 0.0)
    pieces = [0.0, rise_time, max(times)] if rise_time > 0.0 else [0.0, max(times)]
    out = {}
    for a, b in zip(pieces[:-1], pieces[1:], strict=True):
        sol = integrate.solve_ivp(
            rhs, (a, b), y, method="BDF", jac=lap, rtol=1e-10, atol=1e-8 * LOAD, dense_output=True
        )
        for t in times:
            if a < t <= b:
                out[t] = np.concatenate([[top(t)], sol.sol(t)])
        y = sol.y[:, -1]
    return z, np.stack([out[t] for t in times], axis=1)


def _fd_displacement(z, p, mode, load_now):
    """u(z) = -int_z^L e dz', e = (b p + sigma_zz)/H, by the trapezoid rule."""
    sigma_zz = -load_now if mode == 1 else 0.0
    strain = (CONSTANTS.b * p + sigma_zz) / CONSTANTS.oedometric_modulus
    int_z_to_L = integrate.cumulative_trapezoid(strain[::-1], -z[::-1], initial=0.0)[::-1]
    return -int_z_to_L


TAUS = np.array([0.005, 0.02, 0.05, 0.2, 0.6])


@pytest.mark.parametrize("mode", [1, 2])
def test_step_against_method_of_lines(mode):
    times = list(TAUS * T_OF_TAU)
    errors = []
    for n in (50, 100, 200):
        z, p_fd = _method_of_lines(n, mode, times)
        p_an = terzaghi_pressure(z[:, None], np.array(times)[None, :], CONSTANTS, **kw(mode))
        errors.append(np.max(np.abs(p_fd - p_an)) / LOAD)
    rate = np.polyfit(np.log([50, 100, 200]), np.log(errors), 1)[0]
    assert rate < -1.8, errors
    assert errors[-1] < 5e-5, errors
    # displacement from the FD pressure (strain integrated numerically)
    u_scale = LOAD * L / CONSTANTS.oedometric_modulus
    for j, t in enumerate(times):
        u_fd = _fd_displacement(z, p_fd[:, j], mode, LOAD)
        u_an = terzaghi_displacement(z, t, CONSTANTS, **kw(mode))
        assert np.max(np.abs(u_fd - u_an)) < 1e-4 * u_scale


@pytest.mark.parametrize("mode", [1, 2])
def test_ramp_against_method_of_lines(mode):
    rise = 0.1 * T_OF_TAU  # about the deck's 1e-2 s mechanical ramp times k_time
    times = list(TAUS * T_OF_TAU)
    z, p_fd = _method_of_lines(200, mode, times, rise_time=rise)
    p_an = terzaghi_pressure(
        z[:, None], np.array(times)[None, :], CONSTANTS, **kw(mode, rise_time=rise)
    )
    assert np.max(np.abs(p_fd - p_an)) < 2e-5 * LOAD
    u_scale = LOAD * L / CONSTANTS.oedometric_modulus
    for j, t in enumerate(times):
        u_fd = _fd_displacement(z, p_fd[:, j], mode, LOAD * min(t / rise, 1.0))
        u_an = terzaghi_displacement(z, t, CONSTANTS, **kw(mode, rise_time=rise))
        assert np.max(np.abs(u_fd - u_an)) < 1e-4 * u_scale


# ------------------------------------------------------------------------- ramp
def _convolved(fun, z, t, mode, rise, scale):
    """(1/t_r) int_{max(0, t - t_r)}^{t} step(z, s) ds  (Duhamel for a linear ramp)."""

    def step(s):
        return float(fun(z, s, CONSTANTS, **kw(mode)))

    lo = max(0.0, t - rise)
    val, _ = integrate.quad(step, lo, t, epsabs=1e-12 * scale * (t - lo), epsrel=1e-11, limit=200)
    return val / rise


@pytest.mark.parametrize("mode", [1, 2])
@pytest.mark.parametrize("fun", [terzaghi_pressure, terzaghi_displacement])
def test_ramp_equals_convolved_step(mode, fun):
    rise = 0.1 * T_OF_TAU
    scale = LOAD if fun is terzaghi_pressure else LOAD * L / CONSTANTS.oedometric_modulus
    for tau in (0.003, 0.05, 0.1, 0.11, 0.13, 0.4):  # during, at, just after, long after
        t = tau * T_OF_TAU
        for z in (0.0, 0.05, 0.25, 0.5):
            closed = float(fun(z, t, CONSTANTS, **kw(mode, rise_time=rise)))
            numeric = _convolved(fun, z, t, mode, rise, scale)
            # mode 2 pressure and both displacements contain a load term r(t) * X
            # that the convolution of the step's constant part reproduces exactly
            assert_allclose(closed, numeric, rtol=1e-8, atol=1e-9 * scale)


def test_ramp_branches_continuous():
    """Switches at tau - tau_r = 0.02 (modal vs erfc difference) and at tau = tau_r."""
    rise = 0.1 * T_OF_TAU
    z = np.linspace(0.0, L, 11)
    for tau in (0.12, 0.1):
        for fun in (terzaghi_pressure, terzaghi_displacement):
            a = fun(z, tau * T_OF_TAU * (1 - 1e-12), CONSTANTS, **kw(1, rise_time=rise))
            b = fun(z, tau * T_OF_TAU * (1 + 1e-12), CONSTANTS, **kw(1, rise_time=rise))
            assert_allclose(a, b, rtol=1e-9, atol=1e-12 * np.max(np.abs(a)))


def test_short_ramp_tends_to_step():
    z = np.linspace(0.0, L, 11)
    t = 0.3 * T_OF_TAU
    for mode in (1, 2):
        step = terzaghi_pressure(z, t, CONSTANTS, **kw(mode))
        ramp = terzaghi_pressure(z, t, CONSTANTS, **kw(mode, rise_time=1e-6 * T_OF_TAU))
        # a ramp of length t_r acts like a step delayed by t_r/2: O(t_r) difference
        assert_allclose(ramp, step, rtol=0, atol=1e-5 * LOAD)
