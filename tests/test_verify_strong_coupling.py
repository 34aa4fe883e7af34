"""Strong coupling: the b = 1, nu = 0.2 hollow cylinder through its transient, implicit.

The variant b = 1, nu = 0.2 of ``cases/hollow_cylinder.toml`` (coupling gain
``b^2 M_b / H`` = 1.99, the strongest of the family) as
``benchmarks/cylinder_strong_coupling.py`` builds it, on 30-60 mm aggregates
(about 1,800 particles, 7,950 tets): a *transient* ``k_time`` = 2.88e9 so that
t_sim = 4 ms of mech time is 10 consolidation times of the wall
(``t_c = r_o^2 / c`` = 1.15e6 s, ``c = (kappa_0/mu_f) / (1/M_b + b^2/H)``), 40
windows plus 9 output times spaced geometrically from 0.1 to 10 t_c, the bore
loads rising over 40 us (0.1 t_c), coupled with ``scheme = "implicit"``
(IQN-ILS, tol 1e-3), through ``mldpm-run``.

Checked, with the tolerance and what was measured on this mesh:

* the run ends, every window converges (``windows_not_converged`` = 0) in at most
  10 iterations (measured mean 1.66-1.74, max 4-5);
* at every output the tet pore pressure lies within -1 % .. 101 % of the bore
  pressure p_i (the issue's bound; measured -0.00 .. 99.95 %: the largest tet value
  sits next to the bore, the smallest next to the drained outer surface);
* the final state (10 t_c) is the steady state: the displacement profile changed
  by < 1e-3 over the last output interval (measured 6e-5..8e-5), and its errors
  against the steady targets of docs/verification/cylinder.md are those of this
  mesh: pressure max |p - Eq. 37| / p_i <= 4 % (the tolerance of the reduced steady
  run in tests/test_cases_run.py; measured 2.29 %, the chord error of this mesh's
  polygonal bore, identical to the shipped steady timing k_time = 1e11 on the same
  mesh), radial displacement over the inner half <= 9 % (measured 7.64 %, again
  identical to the steady run on this mesh; the shipped 20-40 mm mesh gives
  1.17 %, docs/verification/cylinder.md). A scheme that lost the bore load, drifted
  or never drained would be off by tens of %.

About 30 s here (mesh included when not cached).
"""

from __future__ import annotations

import importlib.util
import os
from pathlib import Path

import pytest

#: long runs (seconds to minutes each here): outside the fast tier, pytest -m "not slow"
pytestmark = pytest.mark.slow

REPO = Path(__file__).resolve().parent.parent
_spec = importlib.util.spec_from_file_location(
    "cylinder_strong_coupling", REPO / "benchmarks" / "cylinder_strong_coupling.py"
)
bench = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bench)

P_BAND = (-0.01, 1.01)  # tet pore pressure / p_i, every output
P_ERR = 0.04  # final max |p - Eq. 37| / p_i (mesh: 2.29 %)
U_INNER = 0.09  # final inner-half max |u/u_ref - 1| (mesh: 7.64 %)
U_CHANGE = 1e-3  # change of u over the last output interval, relative
IT_MAX = 10


@pytest.fixture(scope="module")
def row(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("strong-coupling")
    os.environ.setdefault("MLDPM_CACHE", str(tmp / "cache"))
    return bench.run_one(tmp, bench.options(["--mesh", "ci"]), "implicit")


def test_the_case_is_the_transient_it_says():
    a = bench.options(["--mesh", "ci"])
    data, info = bench.cylinder_case(a, "implicit")
    assert data["biot"]["b"] == 1.0
    assert data["mech"]["material"]["alpha"] == pytest.approx(1 / 6, rel=1e-9)  # nu = 0.2
    assert info["coupling_gain_b2Mb_over_H"] == pytest.approx(1.992, abs=1e-3)
    assert info["t_c_s"] == pytest.approx(1.151e6, rel=1e-3)
    cp = data["coupling"]
    assert cp["t_sim"] * cp["k_time"] == pytest.approx(10 * info["t_c_s"], rel=1e-12)
    tau = info["output_flow_times_over_t_c"]
    assert tau[0] == pytest.approx(0.1) and tau[-1] == pytest.approx(10.0)
    assert data["mech"]["load"][0]["rise_time"] <= cp["output_times"][0]


def test_implicit_stays_within_the_bounds_and_ends_steady(row):
    assert row["exit_code"] == 0, row.get("stderr_tail")
    cp = row["coupling"]
    assert cp["windows_not_converged"] == 0 and cp["iterations_max"] <= IT_MAX, cp
    assert row["outputs"] == 9 and row["p_nonfinite"] == 0
    lo, hi = min(row["p_min_over_bore"]), max(row["p_max_over_bore"])
    print(
        f"implicit: p/p_i in {lo:+.4f}..{hi:.4f}, it {cp['iterations_mean']:.2f}/"
        f"{cp['iterations_max']}, p err {row['p_err']:.4f}, u {row['u_inner_half']:.4f}, "
        f"wall {row['wall']:.1f} s"
    )
    assert P_BAND[0] <= lo and hi <= P_BAND[1], (row["p_min_over_bore"], row["p_max_over_bore"])
    assert row["final_flow_time_over_t_c"] == pytest.approx(10.0, rel=1e-6)
    assert row["u_change_last"] < U_CHANGE
    assert row["p_err"] <= P_ERR and row["u_inner_half"] <= U_INNER, row
