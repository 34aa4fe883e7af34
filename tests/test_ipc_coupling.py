"""The coupling loop (ipc.runner.couple) over the in-memory channel.

Driven with the toy poroelastic pair of ``tests/fake_solvers`` (one scalar per
tet): mech ``e = rate t + b p / K``, flow ``dp/dt = -(p - p_bc)/tau - (b/S) de/dt``.
Its monolithic solution is ``p(t) = p_inf (1 - exp(-t / tau_eff))`` with
``tau_eff = tau (1 + b^2/(S K))`` and ``p_inf = p_bc - b rate tau / S``.

* Jacobi and Gauss-Seidel are both explicit (staggered) couplings: their error
  against the monolithic answer is first order in the coupling step, so
  quadrupling n_sync must cut it by more than 2.5x (a first-order method gives
  4x; 2.5 leaves room for the flow's own backward-Euler error, made small with
  2000 substeps per run), and the two schemes must agree to within that error.
* With b = 0 the coupling is one-way: both schemes must give exactly (1e-14)
  the standalone flow answer.
* Handshake, step/time and abort checks must refuse with expected-vs-got text.
"""

import math
import threading

import numpy as np
import pytest
from fake_solvers.solver import FakeSolver

from ipc.channel import memory_pair
from ipc.errors import HandshakeMismatch, PeerAborted, ProtocolError
from ipc.runner import couple, run_standalone
from mldpm_case import Case


def toy_case(n_sync=10, scheme="jacobi", b=0.5, extra=""):
    return Case.from_text(
        f"[coupling]\nt_sim = 2.0\nn_sync = {n_sync}\nscheme = '{scheme}'\n"
        f"[fake]\nb = {b}\nnsub = {max(2000 // n_sync, 1)}\n{extra}",
        "toy.toml",
    )


def run_pair(case_mech, case_flow=None, chan_wrap=None):
    """Run both sides in two threads; return ({role: solver}, {role: result|exception})."""
    case_flow = case_flow or case_mech
    cm, cf = memory_pair()
    if chan_wrap:
        cm, cf = chan_wrap(cm, cf)
    solvers = {"mech": FakeSolver("mech", case_mech), "flow": FakeSolver("flow", case_flow)}
    out = {}

    def go(role, ch):
        try:
            out[role] = couple(solvers[role], solvers[role].schedule, ch)
        except BaseException as exc:  # noqa: BLE001 - recorded for the test
            out[role] = exc
            ch.close()

    th = threading.Thread(target=go, args=("flow", cf))
    th.start()
    go("mech", cm)
    th.join(30)
    assert not th.is_alive(), "coupling loop hung"
    return solvers, out


def p_exact(t, b, K=1.0, S=1.0, tau=1.0, p_bc=1.0, rate=0.1):
    c = 1.0 + b * b / (S * K)
    return (p_bc - b * rate * tau / S) * (1.0 - math.exp(-t / (tau * c)))


@pytest.mark.parametrize("scheme", ["jacobi", "gauss-seidel"])
def test_staggered_schemes_converge_first_order(scheme):
    errs = []
    for n in (10, 40):
        solvers, out = run_pair(toy_case(n, scheme))
        assert out["mech"]["steps"] == n and out["flow"]["steps"] == n
        errs.append(abs(solvers["flow"].p[0] - p_exact(2.0, 0.5)))
    assert errs[1] < errs[0] / 2.5, errs
    assert errs[1] < 2e-3


def test_jacobi_and_gauss_seidel_agree_within_coupling_error():
    pj = run_pair(toy_case(40, "jacobi"))[0]["flow"].p[0]
    pg = run_pair(toy_case(40, "gauss-seidel"))[0]["flow"].p[0]
    err = abs(pj - p_exact(2.0, 0.5))
    assert abs(pj - pg) <= 2 * err
    assert abs(pj - pg) > 0  # the schemes differ: the loop really changed order


@pytest.mark.parametrize("scheme", ["jacobi", "gauss-seidel"])
def test_b_zero_equals_one_way(scheme):
    case = toy_case(10, scheme, b=0.0)
    solvers, _ = run_pair(case)
    alone = FakeSolver("flow", case)
    run_standalone(alone, alone.schedule)
    np.testing.assert_allclose(solvers["flow"].p, alone.p, rtol=1e-14, atol=0)
    np.testing.assert_allclose(solvers["mech"].e, 0.1 * 2.0, rtol=1e-14)


def test_gauss_seidel_flow_sees_current_mechanics():
    """GS: the flow step k receives m_k (mech at the end of the step); Jacobi: m_{k-1}."""
    for scheme, lag in (("gauss-seidel", 0), ("jacobi", 1)):
        solvers, _ = run_pair(toy_case(4, scheme, b=0.0))
        # mech e = rate t; after the last step flow holds e at t_{n - lag}
        t_seen = 2.0 * (4 - lag) / 4
        np.testing.assert_allclose(solvers["flow"].e_in, 0.1 * t_seen, rtol=1e-14)


@pytest.mark.parametrize(
    "extra_flow, case_flow_text, match",
    [
        (
            "fingerprint_flow = 'other-mesh'\n",
            None,
            r"mesh_fingerprint: mech has 'fake-mesh-1', flow has 'other-mesh'",
        ),
        ("n_tets_flow = 11\n", None, r"counts.tets: mech has 10, flow has 11"),
        ("", "k_time = 2.0", r"k_time: mech has 1.0, flow has 2.0"),
        ("", "scheme_gs", r"scheme: mech has 'jacobi', flow has 'gauss-seidel'"),
    ],
)
def test_handshake_refuses_with_what_differs(extra_flow, case_flow_text, match):
    cm = toy_case(4)
    if case_flow_text == "scheme_gs":
        cf = toy_case(4, "gauss-seidel")
    elif case_flow_text:
        cf = Case.from_text(cm.text.replace("[fake]", case_flow_text + "\n[fake]"))
    else:
        cf = toy_case(4, extra=extra_flow)
    _, out = run_pair(cm, cf)
    for role in ("mech", "flow"):
        assert isinstance(out[role], (HandshakeMismatch, PeerAborted)), out[role]
    assert isinstance(out["mech"], HandshakeMismatch)
    import re

    assert re.search(match, str(out["mech"])), str(out["mech"])


def test_biot_coefficient_compared():
    _, out = run_pair(toy_case(4, b=0.5), toy_case(4, b=0.25))
    assert "biot_coefficient: mech has 0.5, flow has 0.25" in str(out["mech"])


class _Tamper:
    """Wrap a channel; rewrite the step or time of one outgoing fields message."""

    def __init__(self, inner, at_step, step=None, time=None):
        self.inner, self.at_step, self.step, self.time = inner, at_step, step, time

    def __getattr__(self, name):
        return getattr(self.inner, name)

    def send(self, msg, wait=True):
        if msg.type == "fields" and msg.step == self.at_step:
            if self.step is not None:
                msg.step = self.step
            if self.time is not None:
                msg.time = self.time
        self.inner.send(msg, wait)


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"step": 3}, r"flow: step number disagrees: expected 2, got 3 from mech"),
        ({"time": 0.77}, r"flow: time disagrees at sync point 2: expected t = 1.0 s, got 0.77 s"),
    ],
)
def test_disagreeing_step_or_time_refused(kw, match):
    _, out = run_pair(toy_case(4), chan_wrap=lambda m, f: (_Tamper(m, 2, **kw), f))
    assert isinstance(out["flow"], ProtocolError)
    import re

    assert re.search(match, str(out["flow"])), str(out["flow"])
    assert isinstance(out["mech"], PeerAborted)
    assert "step number" in str(out["mech"]) or "time disagrees" in str(out["mech"])


def test_solver_error_reaches_peer_as_abort():
    _, out = run_pair(toy_case(4, extra="crash_at_step = 2\ncrash_role = 'flow'\n"))
    assert isinstance(out["flow"], RuntimeError)
    assert isinstance(out["mech"], PeerAborted)
    assert "fake flow crashed on purpose at step 2" in str(out["mech"])


def test_wrong_field_shape_refused():
    class Short(_Tamper):
        def send(self, msg, wait=True):
            if msg.type == "fields" and msg.step == 1:
                msg.fields["pressure"] = msg.fields["pressure"][:-1]
            self.inner.send(msg, wait)

    _, out = run_pair(toy_case(4), chan_wrap=lambda m, f: (m, Short(f, 1)))
    assert isinstance(out["mech"], ProtocolError)
    assert (
        "field 'pressure' from flow at sync point 1: expected float64 of shape (10,), "
        "got float64 of shape (9,)" in str(out["mech"])
    )
