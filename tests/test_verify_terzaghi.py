"""Terzaghi's consolidation, coupled two-way through ``mldpm-run``, against the analytical solution.

A reduced version of ``cases/terzaghi_mode{1,2}.toml`` (paper Sec. 5.1): the same
physics (Table 1, k_time = 17.28e6, t_sim = 0.05 s, 198 exchanges, the cases'
implicit coupling with IQN-ILS, load ramped over 1e-3 s mech, mass damping 1.6e4
1/s) on a coarse mesostructure (aggregates 20-40 mm instead of 10-20 mm: ~180
particles, ~700 tets), both solvers as separate processes over real FIFOs,
post-processed by ``coupler_cli.post.terzaghi``.

Tolerances (relative L2 of the binned pressure profile, normalised by p0 in mode 1
and p* in mode 2; relative error of the top settlement), from what this coarse mesh
can do and what a wrong coupling would give. Measured on this seeded mesh with the
cases' orthogonal lattice flux and implicit coupling, the five output times:

- mode 1: pressure 2.0, 2.0, 1.5, 0.6, 0.1 %; settlement 1.0, 0.7, 0.3, 0.2, 0.5 %;
- mode 2: pressure 1.2, 0.8, 0.8, 0.5, 0.1 %; settlement 4.2, 3.3, 2.6, 1.7, 1.2 %
  (the paper's explicit Jacobi at the same settings: pressure 3.7 / 2.1 % at t_sim/16,
  settlement 3.4 / 5.5 %; docs/verification/coupling.md).

- ``P_TOL = 0.04`` at every output time: twice the measured worst. A coupling
  without the Biot feedback (p0 = 0 in mode 1) is off by ~50 % and an unstable
  coupling by > 100 %.
- ``U_TOL`` on the top settlement: 2 % in mode 1 (twice the measured worst; the
  drained LDPM column is 0.5 % softer than the continuum, the rest is the pressure
  error times b/H; neglecting the undrained stiffening, t* L / H instead of
  t* L / H_u, would be off by 100 % at early times). 8 % in mode 2: there the top
  displacement is -(b/H) times the integral of the pressure over the depth, so it
  carries the relative error of the *mean* pressure, ~3x the profile error
  normalised by p* while p* has reached only the top third of the column; a missing
  Biot force (b = 0 in the mechanics) would be off by 100 %. The mesh is seeded, so
  only a code change moves these numbers.

One run per mode, ~25 s each here (most of it the explicit mechanics, 2.5 passes
per window).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from coupler_cli.post import terzaghi as T
from coupler_cli.post.results import PROFILE_COLUMNS, read_profiles
from mldpm_case import Case, CaseError

#: long runs (seconds to minutes each here): outside the fast tier, pytest -m "not slow"
pytestmark = pytest.mark.slow

REPO = Path(__file__).resolve().parent.parent
P_TOL_FIRST = 0.04
P_TOL = 0.04
U_TOL = {1: 0.02, 2: 0.08}


def reduced_case(mode: int) -> str:
    """The case of ``mode`` with 20-40 mm aggregates and without the seed sweep."""
    text = (REPO / "cases" / f"terzaghi_mode{mode}.toml").read_text()
    text = text.replace("d_min = 0.010", "d_min = 0.020").replace("d_max = 0.020", "d_max = 0.040")
    text = text.replace(f'name = "terzaghi_mode{mode}"', f'name = "ci_terzaghi_mode{mode}"')
    return text[: text.index("[sweep]")]


def _run(tmp: Path, mode: int) -> Path:
    case = tmp / f"mode{mode}.toml"
    case.write_text(reduced_case(mode))
    out = tmp / f"out{mode}"
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", MLDPM_CACHE=str(tmp / "cache"))
    proc = subprocess.run(
        [sys.executable, "-m", "coupler_cli", str(case), "--out", str(out)],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    return out


@pytest.fixture(scope="module", params=[1, 2], ids=["mode1", "mode2"])
def run_dir(request, tmp_path_factory):
    return request.param, _run(tmp_path_factory.mktemp(f"terzaghi{request.param}"), request.param)


def test_coupled_run_matches_terzaghi(run_dir):
    """Pressure profile and top settlement at t_sim x {1/16, 1/8, 1/4, 1/2, 1}."""
    mode, out = run_dir
    summary = json.loads((out / "summary.json").read_text())
    assert summary["mode"] == "two-way" and summary["exit_code"] == 0
    assert set(summary["processes"]) == {"mech", "flow"}
    err = json.loads((out / "errors.json").read_text())
    assert err["mode"] == mode
    assert [t["fraction"] for t in err["times"]] == list(T.DEFAULT_FRACTIONS)
    for j, t in enumerate(err["times"]):
        tol = P_TOL_FIRST if j == 0 else P_TOL
        assert t["pressure_rel_l2"] < tol, (t["fraction"], t["pressure_rel_l2"])
        assert t["settlement_rel_err"] < U_TOL[mode], (t["fraction"], t["settlement_rel_err"])


def test_profiles_csv_and_figure(run_dir):
    """profiles.csv: SI columns, one row per bin per output time, depth 0..L, physical time."""
    mode, out = run_dir
    prof = read_profiles(out / "profiles.csv")
    assert tuple(prof) == PROFILE_COLUMNS
    times = np.unique(prof["time_s"])
    np.testing.assert_allclose(times, 0.05 * 17.28e6 * np.array(T.DEFAULT_FRACTIONS), rtol=1e-9)
    assert prof["coordinate_m"].size == 10 * times.size
    assert 0.0 < prof["coordinate_m"].min() < 0.05 and 0.45 < prof["coordinate_m"].max() < 0.5
    last = prof["time_s"] == times[-1]
    u_top = prof["displacement_m"][last][np.argmin(prof["coordinate_m"][last])]
    # settlement positive in mode 1 (consolidation), negative in mode 2 (rebound)
    assert (u_top > 0) if mode == 1 else (u_top < 0)
    assert (out / T.FIGURE).stat().st_size > 10_000


def test_sweep_mean(run_dir, tmp_path, monkeypatch):
    """run_sweep's seed statistics: the run and a copy of it whose errors are 3x and whose
    pressures are shifted by 1 % of the norm give mean 2x, min 1x, max 3x, and the
    seed-mean profile's error is recomputed from the mean profile (not averaged)."""
    import copy

    mode, out = run_dir
    evaluate, calls = T.evaluate, []

    def fake(case, d):
        ev = evaluate(case, d)
        calls.append(1)
        if len(calls) % 2 == 0:  # the second "seed": same geometry, other numbers
            ev = copy.deepcopy(ev)
            for row in ev["errors"]["times"]:
                for k in ("pressure_rel_l2", "displacement_rel_l2", "settlement_rel_err"):
                    row[k] *= 3.0
            ev["profiles"]["p_sim"] = np.asarray(ev["profiles"]["p_sim"]) + 0.01 * abs(
                ev["errors"]["pressure_norm_Pa"]
            )
        return ev

    monkeypatch.setattr(T, "evaluate", fake)
    results = [{"values": {"mesh.seed": s}, "dir": str(out), "exit_code": 0} for s in (1, 2)]
    made = T.run_sweep(Case.load(out / "case.toml"), tmp_path, results)
    summ = json.loads((tmp_path / "errors_mean.json").read_text())
    (group,) = summ.values()
    assert group["seeds"] == [1, 2]
    one = evaluate(Case.load(out / "case.toml"), out)
    norm = abs(one["errors"]["pressure_norm_Pa"])
    for j, (row, ref) in enumerate(zip(group["times"], one["errors"]["times"], strict=True)):
        for k in ("pressure_rel_l2", "displacement_rel_l2", "settlement_rel_err"):
            assert row[k]["mean"] == pytest.approx(2.0 * ref[k], rel=1e-12)
            assert row[k]["min"] == pytest.approx(ref[k], rel=1e-12)
            assert row[k]["max"] == pytest.approx(3.0 * ref[k], rel=1e-12)
        pm = np.asarray(one["profiles"]["p_sim"][j]) + 0.005 * norm
        pa = np.asarray(one["profiles"]["p_ana"][j])
        ok = np.isfinite(pm) & np.isfinite(pa)
        want = np.sqrt(np.mean((pm[ok] - pa[ok]) ** 2)) / norm
        assert row["pressure_rel_l2_of_mean"] == pytest.approx(want, rel=1e-9)
        assert row["pressure_rel_l2_of_mean"] != pytest.approx(ref["pressure_rel_l2"], rel=1e-3)
    assert any(p.suffix == ".png" for p in made)


# ------------------------------------------------------------------ validation (no runs)
def _case(mode: int, edit=lambda s: s) -> Case:
    return Case.from_text(edit(reduced_case(mode)), "t.toml")


def test_setup_read_from_the_case():
    """Load, rise time (mech ramp x k_time in mode 1, flow rise_time in mode 2) and p0."""
    s1, s2 = T.read_setup(_case(1)), T.read_setup(_case(2))
    assert (s1.mode, s1.load, s2.mode, s2.load) == (1, 1e6, 2, 1e6)
    assert s1.rise_time == pytest.approx(1e-3 * 17.28e6) and s2.rise_time == pytest.approx(17280.0)
    assert s1.norm == pytest.approx(0.99845e6, rel=1e-4)  # p0 = gamma t*, docs/analytical.md
    assert s2.norm == 1e6


@pytest.mark.parametrize(
    "mode,edit,key",
    [
        (1, lambda s: s.replace("mode = 1\n", "mode = 3\n"), "[post] mode"),
        (1, lambda s: s.replace("n_bins = 10", "n_bins = 10\nbins = 3"), "bins"),
        (1, lambda s: s.replace("0.003125, ", ""), "output_times"),
        (
            1,
            lambda s: s.replace('kind = "pressure"\nvalue = 0.0', 'kind = "pressure"\nvalue = 5.0'),
            "[[flow.bc]] value",
        ),
        (
            1,
            lambda s: s.replace(
                'history = "ramp"                # fast',
                'times = [0.0, 1.0e-3]\nvalues = [0.0, 1.0]\nhistory = "table"  # x',
            ).replace(
                "rise_time = 1.0e-3              # [s, mech time]; the "
                "reference is the response to this ramp",
                "",
            ),
            "[mech.load[0]] history",
        ),
        (2, lambda s: s.replace('top = "top"', 'top = "bottom"'), "[[flow.bc]]"),
    ],
)
def test_bad_post_setup_is_refused(mode, edit, key):
    """A [post] that does not fit the case stops before any work, naming the key."""
    with pytest.raises(CaseError, match=key.replace("[", r"\[").replace("]", r"\]")):
        T.validate(_case(mode, edit))
