"""Terzaghi, coupled two-way, as the exchange interval shrinks: implicit converges, Jacobi does not.

The CI version (20-40 mm aggregates, ~700 tets) of ``cases/terzaghi_mode{1,2}.toml``
run through ``mldpm-run`` by ``benchmarks/coupling_convergence.py``'s case builder,
with the damping fixed at the case's (critical for the fundamental mode):

* ``scheme = "implicit"`` (IQN-ILS, tol 1e-3) at ``n_sync`` = 50, 199, 796 must end
  every run, converge every window (no ``windows_not_converged``), and its worst
  pressure error against Terzaghi (relative L2 over the five output times) must not
  grow with ``n_sync``: each refinement within 0.5 points of the coarsest run's
  error, and all below 3 % (the mesh's own error, measured 1.8-2.0 % mode 1 and
  1.6-1.7 % mode 2 over the table; the 3184-exchange row, 1.7 %, is in the
  benchmark). A coupling that drifted with the exchange interval would show as a
  trend, an unstable one as a failed run.
* the paper's plain Jacobi at ``n_sync = 796`` must fail (measured: the pressures
  oscillate with growing amplitude until the flow's Newton gives up, exit code 1):
  the table in docs/verification/coupling.md shows where each scheme breaks.

~25 s per implicit run here.
"""

from __future__ import annotations

import importlib.util
import json
import os
from pathlib import Path

import pytest

#: long runs (seconds to minutes each here): outside the fast tier, pytest -m "not slow"
pytestmark = pytest.mark.slow

REPO = Path(__file__).resolve().parent.parent
_spec = importlib.util.spec_from_file_location(
    "coupling_convergence", REPO / "benchmarks" / "coupling_convergence.py"
)
bench = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bench)

N_SYNC = (50, 199, 796)
P_TOL = 0.03
TREND = 0.005


@pytest.fixture(scope="module")
def tmp(tmp_path_factory):
    path = tmp_path_factory.mktemp("coupling-convergence")
    os.environ.setdefault("MLDPM_CACHE", str(path / "cache"))
    return path


@pytest.fixture(scope="module", params=[1, 2], ids=["mode1", "mode2"])
def implicit_rows(request, tmp):
    return request.param, [
        bench.run_one(tmp, request.param, "ci", "implicit", n, 1.0, timeout=600) for n in N_SYNC
    ]


def test_implicit_error_does_not_grow_with_the_exchange_count(implicit_rows):
    mode, rows = implicit_rows
    for r in rows:
        assert r["exit_code"] == 0 and "p_err" in r, r.get("error")
        assert r["coupling"]["windows_not_converged"] == 0, r["coupling"]
        assert r["coupling"]["windows"] >= r["n_sync"]  # + the merged output times
        assert r["p_err"] < P_TOL, r
    errs = [r["p_err"] for r in rows]
    assert max(errs[1:]) <= errs[0] + TREND, errs
    summary = json.loads((Path(rows[0]["dir"]) / "summary.json").read_text())
    assert summary["processes"]["flow"]["coupling"]["iterations_max"] <= 30


def test_plain_jacobi_fails_at_796_exchanges(tmp):
    r = bench.run_one(tmp, 1, "ci", "jacobi", 796, 1.0, timeout=600)
    assert r["exit_code"] != 0
    log = (Path(r["dir"]) / "flow.log").read_text()
    assert "Newton did not converge" in log


def test_the_case_builder_sets_what_it_says():
    text = bench.case_text(1, "ci", "implicit", 796, 2.0)
    from ipc.schedule import Schedule
    from mldpm_case import Case

    sched = Schedule.from_case(Case.from_text(text, "t.toml"))
    assert sched.scheme == "implicit" and sched.iteration.acceleration == "iqn-ils"
    assert 796 <= sched.n_steps <= 796 + 5  # + the output times merged in
    assert "mass_damping = 32000" in text and "d_min = 0.020" in text
