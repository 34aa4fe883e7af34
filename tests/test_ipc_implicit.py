"""Fixed-stress split and implicit coupling on the toy poroelastic pair (in memory).

The toy of ``tests/fake_solvers`` (one scalar per tet): mech ``e = rate t + b p / K``
(quasi-static), flow ``S dp/dt = -(S/tau)(p - p_bc) - b de/dt``. One round trip of a
pressure error through the explicit stagger multiplies it by ``g = b^2 / (S K)``
(the coupling gain; ``b^2 M_b / K_dr`` of the real lattice). With ``b = 1``,
``K = 0.4`` the gain is 2.5: the explicit schemes must blow up, and

* the fixed-stress split (``beta = b^2 / K``, exact for this mechanics) must make
  both explicit orders stable and first-order accurate: Gauss-Seidel reproduces
  the monolithic step exactly (the mechanics answers the lagged pressure with the
  very ``b/K`` the split assumes), so its error is the flow's own backward-Euler
  error (< 1e-4 with 2000 substeps per run); Jacobi's one-window lag leaves a
  first-order error that must fall at least 2.5x when ``n_sync`` quadruples;
* the implicit scheme must converge every window below ``tol`` with each
  acceleration; its answer must be the monolithic one to within the flow's
  backward-Euler and the ``tol`` error (5e-4 of p_inf ~ 0.39), Aitken and
  IQN-ILS in at most 6 iterations per window, constant relaxation
  (omega = 0.5, contraction |1 - omega (1 + g)| = 0.75) in at most 60.

Tolerances: the monolithic reference is exact for the ODE; the flow's own
time error with ``nsub = 2000 / n_sync`` substeps is ~4e-5 (measured with
b = 0 against the closed form).
"""

import numpy as np
import pytest
from test_ipc_coupling import run_pair, toy_case

from ipc.schedule import Schedule
from mldpm_case import Case, CaseError

B, K = 1.0, 0.4  # gain b^2 / (S K) = 2.5


def mono(t, b=B, K=K, S=1.0, tau=1.0, p_bc=1.0, rate=0.1):
    tau_eff = tau * (1 + b * b / (S * K))
    return (p_bc - b * rate * tau / S) * (1 - np.exp(-t / tau_eff))


def case(n_sync, scheme, coupling=""):
    text = toy_case(n_sync, scheme, b=B, extra=f"K = {K}\n").text
    return Case.from_text(text.replace("[fake]", coupling + "[fake]"), "toy.toml")


def run(n_sync, scheme, coupling=""):
    solvers, out = run_pair(case(n_sync, scheme, coupling))
    for role in ("mech", "flow"):
        if isinstance(out[role], BaseException):
            raise out[role]
    flow = solvers["flow"]
    return abs(float(flow.p.mean()) - mono(flow.t)), out


@pytest.mark.parametrize("scheme", ["jacobi", "gauss-seidel"])
def test_plain_explicit_schemes_blow_up_at_gain_2_5(scheme):
    err, _ = run(40, scheme)
    assert err > 1e3


def test_fixed_stress_gauss_seidel_is_the_monolithic_step():
    for n in (10, 40):
        err, out = run(n, "gauss-seidel", "stabilization = 'fixed-stress'\n")
        assert err < 1e-4, (n, err)
        assert out["flow"]["stabilization"] == "fixed-stress"


def test_fixed_stress_jacobi_is_stable_and_first_order():
    e10, _ = run(10, "jacobi", "stabilization = 'fixed-stress'\n")
    e40, _ = run(40, "jacobi", "stabilization = 'fixed-stress'\n")
    assert e10 < 1e-2 and e40 < e10 / 2.5, (e10, e40)


@pytest.mark.parametrize("acc, max_mean", [("constant", 60.0), ("aitken", 6.0), ("iqn-ils", 6.0)])
def test_implicit_converges_with_every_acceleration(acc, max_mean):
    err, out = run(20, "implicit", f"acceleration = '{acc}'\ntol = 1e-5\nmax_iterations = 100\n")
    st = out["flow"]["coupling"]
    assert st["windows"] == 20 and st["windows_not_converged"] == 0, st
    assert st["iterations_mean"] <= max_mean, st
    assert out["mech"]["coupling"]["iterations_total"] == st["iterations_total"]
    assert err < 5e-4, err


def test_implicit_max_iterations_warns_or_stops():
    err, out = run(10, "implicit", "acceleration = 'constant'\nmax_iterations = 2\n")
    assert out["flow"]["coupling"]["windows_not_converged"] == 10
    solvers, res = run_pair(
        case(
            10,
            "implicit",
            "acceleration = 'constant'\nmax_iterations = 2\non_max_iterations = 'error'\n",
        )
    )
    assert "not converged after 2 iterations" in str(res["flow"])
    assert isinstance(res["mech"], BaseException)


def test_implicit_keys_are_refused_for_explicit_schemes():
    with pytest.raises(CaseError, match=r"\[coupling\] tol.*implicit"):
        Schedule.from_case(case(10, "jacobi", "tol = 1e-4\n"))
    with pytest.raises(CaseError, match="acceleration"):
        Schedule.from_case(case(10, "implicit", "acceleration = 'broyden'\n"))


def test_handshake_compares_the_coupling_settings():
    solvers, out = run_pair(
        case(10, "implicit", "tol = 1e-4\n"), case(10, "implicit", "tol = 1e-5\n")
    )
    assert "coupling.iteration.tol: mech has 0.0001, flow has 1e-05" in str(out["mech"])
