"""Post-processing of the hydraulic-fracturing benchmark (coupler_cli.post.hydrofrac).

Synthetic run folders (the layouts of mech.h5 / flow.h5) with a bore that
follows a known pressure-controlled curve: elastic, u = C p, up to a failure
pressure p_f, then running away. The post-processing must find p_f exactly (it
falls on an output), handle mech-only and flow-only runs (NaN for the field not
computed), and order the sweep's peak table by b. No solver runs (< 10 s).
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import h5py
import numpy as np
import pytest

from coupler_cli.post import hydrofrac
from coupler_cli.post.results import read_profiles
from mldpm_case import Case

CASE = Path(__file__).resolve().parent.parent / "cases" / "hydrofrac.toml"
R_I, R_O, D = 0.1, 0.725, 0.1
N_OUT = 40
#: the bore load at t_sim [Pa], read from the case; outputs every P_MAX / N_OUT
P_MAX = next(ld["value"] for ld in Case.load(CASE).data["mech"]["load"] if ld["set"] == "inner")
STEP = P_MAX / N_OUT
C_E = 3.0e-12  # elastic bore compliance [m/Pa]


def _case(mode="two-way", b=1.0, seed=1) -> Case:
    text = (
        CASE.read_text()
        .replace('mode = "two-way"', f'mode = "{mode}"', 1)
        .replace("seed = 1\n", f"seed = {seed}\n", 1)
    )
    text = re.sub(r"^b = 1\.0\b", f"b = {b}", text, count=1, flags=re.M)  # [biot] b
    return Case.from_text(text, str(CASE))


def curve(p, p_f):
    """Elastic to p_f, then the compliance grows 20 x (p - p_f)/p_f (> 1.5 x one output later)."""
    return C_E * p * (1.0 + 20.0 * np.maximum(p - p_f, 0.0) / p_f)


def write_run(d: Path, case: Case, p_f: float, mech=True, flow=True) -> Path:
    d.mkdir(parents=True, exist_ok=True)
    (d / "case.toml").write_text(case.text)
    t_sim = case.data["coupling"]["t_sim"]
    times = np.arange(1, N_OUT + 1) * t_sim / N_OUT
    p = P_MAX * times / t_sim
    rng = np.random.default_rng(0)
    n = 2000
    r = np.sqrt(rng.uniform((R_I + 0.005) ** 2, R_O**2, n))
    r[:30] = R_I
    th = rng.uniform(0, 2 * np.pi, n)
    x = np.column_stack([r * np.cos(th), r * np.sin(th), rng.uniform(0, D, n)])
    if mech:
        ur = np.outer(curve(p, p_f), R_I / r)  # every particle ~ 1/r, the bore exactly the curve
        disp = np.zeros((N_OUT, n, 3))
        disp[..., 0] = ur * x[:, 0] / r
        disp[..., 1] = ur * x[:, 1] / r
        nf = 500
        xc = x[:nf] * [1, 1, 0] + [0, 0, 0.5 * D]
        opening = np.zeros((N_OUT, nf, 3))
        opening[:, :, 0] = np.maximum(p - p_f, 0)[:, None] * 1e-12
        with h5py.File(d / "mech.h5", "w") as h:
            h["time"] = times
            h["mesh/coords"] = x
            h["mesh/tets"] = np.zeros((1, 4), dtype=np.int64)
            h["mesh/facet_centroid"] = xc
            h["particles/displacement"] = disp
            h["facets/crack_opening"] = opening
    if flow:
        pn = np.outer(p, np.log(R_O / r) / np.log(R_O / R_I))
        with h5py.File(d / "flow.h5", "w") as h:
            h["frames/time"] = times
            h["frames/flow_time"] = times * case.data["coupling"]["k_time"]
            h["lattice/node_coords"] = x
            h["frames/pressure"] = pn
    return d


def test_peak_pressure_finds_the_knee():
    """Failure on the 10th output: found exactly (the tangent compliance jumps to 21 x the
    elastic one there), elastic compliance exact; the secant +50 % measure one output later."""
    p = np.arange(1, N_OUT + 1) * STEP
    pk = hydrofrac.peak_pressure(p, curve(p, 10 * STEP))
    assert pk["ran_away"]
    assert pk["pressure_Pa"] == pytest.approx(10 * STEP)
    assert pk["elastic_compliance_m_per_Pa"] == pytest.approx(C_E, rel=1e-12)
    assert pk["secant_pressure_Pa"] == pytest.approx(10 * STEP)
    # a purely elastic curve never runs away: the last output is reported as such
    pk = hydrofrac.peak_pressure(p, C_E * p)
    assert not pk["ran_away"] and pk["index"] == N_OUT - 1
    # a non-finite displacement (a blown-up run) counts as failure
    u = curve(p, 1e3 * P_MAX)
    u[20:] = np.nan
    assert hydrofrac.peak_pressure(p, u)["index"] == 19


def test_run_two_way_files_and_peak(tmp_path):
    case = _case()
    d = write_run(tmp_path / "run", case, p_f=10 * STEP)
    names = {p.name for p in hydrofrac.run(case, d)}
    assert {
        "profiles.csv",
        "bore_curve.csv",
        "errors.json",
        "hydrofrac_curve.png",
        "hydrofrac_maps.png",
    } <= names
    e = json.loads((d / "errors.json").read_text())
    assert e["peak"]["pressure_Pa"] == pytest.approx(10 * STEP)
    pre, at, post = e["moments"]
    assert pre < at < post and at == e["peak"]["index"]
    prof = read_profiles(d / "profiles.csv")
    assert prof["time_s"].size == N_OUT * hydrofrac.N_BINS
    assert np.isfinite(prof["pressure_Pa"]).all() and np.isfinite(prof["displacement_m"]).all()
    k_time = case.data["coupling"]["k_time"]
    assert prof["time_s"].max() == pytest.approx(case.data["coupling"]["t_sim"] * k_time)


def test_one_way_runs_write_nan_for_the_missing_field(tmp_path):
    mech_only = write_run(tmp_path / "m", _case("mech", 0.0), p_f=13 * STEP, flow=False)
    hydrofrac.run(_case("mech", 0.0), mech_only)
    prof = read_profiles(mech_only / "profiles.csv")
    assert np.isnan(prof["pressure_Pa"]).all() and np.isfinite(prof["displacement_m"]).all()
    flow_only = write_run(tmp_path / "f", _case("flow", 0.0), p_f=13 * STEP, mech=False)
    hydrofrac.run(_case("flow", 0.0), flow_only)
    prof = read_profiles(flow_only / "profiles.csv")
    assert np.isfinite(prof["pressure_Pa"]).all() and np.isnan(prof["displacement_m"]).all()


@pytest.mark.slow
def test_sweep_peak_table_and_figures(tmp_path):
    """Three b, two seeds each (one stopped early): mean and spread per b; maps for b = 0
    (with its flow-only companion) and b = 1; Fig. 17."""
    results = []
    for b, pf in ((0.0, 20 * STEP), (0.5, 18 * STEP), (1.0, 15 * STEP)):
        for seed, dp in ((1, -STEP), (2, STEP)):
            mode = "mech" if b == 0.0 else "two-way"
            c = _case(mode, b, seed)
            name = f"b{b}_s{seed}"
            write_run(tmp_path / name, c, p_f=pf + dp, flow=(mode != "mech"))
            # a run that stopped after failure (the paper's end at divergence) still counts
            results.append(
                {"values": {}, "dir": name, "exit_code": 1 if (b, seed) == (1.0, 2) else 0}
            )
    write_run(tmp_path / "flow_b0", _case("flow", 0.0, 1), p_f=13 * STEP, mech=False)
    results.append({"values": {}, "dir": "flow_b0", "exit_code": 0})
    names = {p.name for p in hydrofrac.run_sweep(_case(), tmp_path, results)}
    assert {
        "hydrofrac_peaks.json",
        "hydrofrac_peaks.md",
        "hydrofrac_pressure_displacement.png",
        "hydrofrac_cracks_b0.png",
        "hydrofrac_pressure_b0.png",
        "hydrofrac_cracks_b1.png",
        "hydrofrac_pressure_b1.png",
    } <= names
    table = json.loads((tmp_path / "hydrofrac_peaks.json").read_text())["table"]
    assert [t["b"] for t in table] == [0.0, 0.5, 1.0]
    assert [len(t["seeds"]) for t in table] == [2, 2, 2]
    means = [t["peak_Pa"]["mean"] for t in table]
    assert means == pytest.approx([20 * STEP, 18 * STEP, 15 * STEP])
    assert table[0]["peak_Pa"]["min"] == pytest.approx(19 * STEP)
    assert table[0]["peak_Pa"]["max"] == pytest.approx(21 * STEP)
