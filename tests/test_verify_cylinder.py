"""Post-processing of the hollow-cylinder benchmark (coupler_cli.post.cylinder).

Run folders are synthesised here with the layouts of mech.h5 / flow.h5 read by
coupler_cli.post.results: particles and flow nodes at random radii in the
cylinder of cases/hollow_cylinder.toml, carrying the analytical steady fields
(optionally perturbed). The post-processing must then report errors of exactly
the perturbation, which makes each test able to fail on a wrong binning, sign,
normalisation or time conversion. No solver runs (< 5 s).
"""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np
import pytest

from coupler_cli import analytical as an
from coupler_cli.post import cylinder
from coupler_cli.post.results import PROFILE_COLUMNS, read_profiles
from mldpm_case import Case, CaseError

CASE = Path(__file__).resolve().parent.parent / "cases" / "hollow_cylinder.toml"
R_I, R_O, D, P_I = 0.1, 0.725, 0.1, 50.0e6


def _case(text: str | None = None) -> Case:
    return Case.from_text(text if text is not None else CASE.read_text(), str(CASE))


def _points(rng, n):
    # inside the wall, off the bore by more than BORE_TOL, as the mesh's aggregates are
    r = np.sqrt(rng.uniform((R_I + 0.005) ** 2, R_O**2, n))
    r[:40] = R_I  # a bore ring, as the mesh's boundary nodes
    th = rng.uniform(0, 2 * np.pi, n)
    return np.column_stack([r * np.cos(th), r * np.sin(th), rng.uniform(0, D, n)]), r


def write_run(d: Path, case: Case, u_scale=1.0, p_shift=0.0, times=(1e-3, 2e-3), seed=0) -> Path:
    """A fake finished run: analytical fields times u_scale, pressure + p_shift."""
    d.mkdir(parents=True, exist_ok=True)
    (d / "case.toml").write_text(case.text)
    cfg = cylinder.setup(case)
    cons = cylinder.constants(cfg)
    rng = np.random.default_rng(seed)
    xp, rp = _points(rng, 3000)
    xn, rn = _points(rng, 5000)
    u = an.hollow_cylinder_steady(rp, cons, r_i=R_I, r_o=R_O, p_i=P_I).displacement * u_scale
    disp = np.zeros((len(times), xp.shape[0], 3))
    for k, t in enumerate(times):
        f = t / times[-1]
        disp[k, :, 0] = f * u * xp[:, 0] / rp
        disp[k, :, 1] = f * u * xp[:, 1] / rp
        disp[k, :, 2] = 1e-3  # axial motion must not leak into the radial profile
    with h5py.File(d / "mech.h5", "w") as h:
        h["time"] = np.asarray(times)
        h["mesh/coords"] = xp
        h["mesh/tets"] = np.zeros((1, 4), dtype=np.int64)
        h["particles/displacement"] = disp
    p = an.hollow_cylinder_pressure(rn, r_i=R_I, r_o=R_O, p_i=P_I) + p_shift
    with h5py.File(d / "flow.h5", "w") as h:
        h["frames/time"] = np.asarray(times)
        h["frames/flow_time"] = np.asarray(times) * cfg["k_time"]
        h["lattice/node_coords"] = xn
        h["frames/pressure"] = np.tile(p, (len(times), 1))
    return d


@pytest.mark.slow
def test_profiles_csv_layout_and_physical_time(tmp_path):
    """One row per bin per output time, SI, physical time = k_time * mech time (exact)."""
    case = _case()
    d = write_run(tmp_path / "run", case)
    made = cylinder.run(case, d)
    assert {p.name for p in made} >= {"profiles.csv", "errors.json", "cylinder_profile.png"}
    prof = read_profiles(d / "profiles.csv")
    assert tuple(prof) == PROFILE_COLUMNS
    k_time = case.data["coupling"]["k_time"]
    n_bins = cylinder.N_BINS
    assert prof["time_s"].size == 2 * n_bins
    assert np.allclose(np.unique(prof["time_s"]), [1e-3 * k_time, 2e-3 * k_time], rtol=1e-9)
    assert prof["coordinate_m"].min() > R_I and prof["coordinate_m"].max() < R_O
    last = prof["time_s"] == prof["time_s"].max()
    # outward positive and decreasing with r for the pressurised bore
    assert np.all(prof["displacement_m"][last] > 0)
    assert np.all(np.diff(prof["pressure_Pa"][last]) < 0)


def test_errors_zero_for_the_analytical_fields(tmp_path):
    """Analytical fields in, errors out at round-off (1e-12): the reference is binned identically."""
    case = _case()
    d = write_run(tmp_path / "run", case)
    cylinder.run(case, d)
    e = json.loads((d / "errors.json").read_text())
    assert e["displacement"]["inner_half_max_abs_rel"] < 1e-12
    assert e["pressure"]["max_abs_error_over_p_i"] < 1e-12
    assert e["time_s"] == pytest.approx(2e-3 * case.data["coupling"]["k_time"])
    assert e["nu"] == pytest.approx(0.1, abs=1e-12)
    # the bore ring's mean displacement is the analytical bore displacement
    assert e["displacement"]["bore_sim_m"] == pytest.approx(
        e["displacement"]["bore_ref_m"], rel=1e-12
    )


@pytest.mark.slow  # about 1.2 s
def test_errors_report_the_perturbation(tmp_path):
    """u scaled by 1.03 -> 3 % in every bin; p shifted by 1 % of p_i -> 1 % (to 1e-9)."""
    case = _case()
    d = write_run(tmp_path / "run", case, u_scale=1.03, p_shift=0.01 * P_I)
    cylinder.run(case, d)
    e = json.loads((d / "errors.json").read_text())
    assert np.allclose(e["displacement"]["rel_error"], 0.03, atol=1e-9)
    assert e["displacement"]["inner_half_max_abs_rel"] == pytest.approx(0.03, abs=1e-9)
    assert e["pressure"]["max_abs_error_over_p_i"] == pytest.approx(0.01, abs=1e-9)
    # the steady-state check sees the last two outputs differ by half the displacement
    assert e["displacement"]["change_from_previous_output_rel"] == pytest.approx(0.5, rel=1e-9)


@pytest.mark.slow
def test_sweep_groups_by_nu_and_b(tmp_path):
    """Two seeds of one (nu, b): the table holds both, mean and spread of their errors."""
    case = _case()
    results = []
    for seed, scale in ((1, 1.02), (2, 1.04)):
        text = case.text.replace("seed = 1\n", f"seed = {seed}\n", 1)
        vc = _case(text)
        name = f"s{seed}"
        write_run(tmp_path / name, vc, u_scale=scale, seed=seed)
        cylinder.run(vc, tmp_path / name)
        results.append({"values": {"mesh.seed": seed}, "dir": name, "exit_code": 0})
    results.append({"values": {"mesh.seed": 3}, "dir": "failed", "exit_code": 1})
    made = cylinder.run_sweep(case, tmp_path, results)
    names = {p.name for p in made}
    assert {
        "cylinder_errors.json",
        "cylinder_errors.md",
        "cylinder_pressure.png",
        "cylinder_displacement_nu0.1.png",
    } <= names
    table = json.loads((tmp_path / "cylinder_errors.json").read_text())["table"]
    assert len(table) == 1 and table[0]["seeds"] == [1, 2]
    s = table[0]["u_inner_half_max_abs_rel"]
    assert (s["mean"], s["min"], s["max"]) == pytest.approx((0.03, 0.02, 0.04), abs=1e-9)


def test_validate_needs_the_bore_load():
    """A case without the bore pressure load is refused before any work, naming the key."""
    text = CASE.read_text().replace(
        'kind = "pressure"\nset = "inner"', 'kind = "pressure"\nset = "outer"'
    )
    with pytest.raises(CaseError, match=r"\[\[mech.load\]\].*inner"):
        cylinder.validate(_case(text))
    bad = CASE.read_text().replace(
        'benchmark = "hollow_cylinder"', 'benchmark = "hollow_cylinder"\nbins = 3'
    )
    with pytest.raises(CaseError, match="bins"):
        cylinder.validate(_case(bad))


def test_lattice_check_on_a_small_cylinder(tmp_path):
    """The lattice diagnostic: flow between bore and outer surface of a 30-60 mm cylinder.

    Checks that hold for any resistor network (Rayleigh monotonicity: raising every
    conductance from A|n.e|/l to A/l cannot lower the flow rate) and a loose bound on
    the discretisation (flow rate within 30 % of the exact one, pressure error within
    10 % of p_i; measured on this mesh: 0.93 of the exact rate, 3.7 % of p_i).
    """
    from mesh_gen.build import build_mesh
    from mesh_gen.io import write_mesh

    text = CASE.read_text().replace("outer_radius = 0.725", "outer_radius = 0.3")
    text = text.replace("d_min = 0.020", "d_min = 0.030").replace("d_max = 0.040", "d_max = 0.060")
    path = write_mesh(build_mesh(_case(text)), tmp_path / "mesh.h5")
    proj = cylinder.lattice_check(path, 0.1, 0.3)
    face = cylinder.lattice_check(path, 0.1, 0.3, area="face")
    assert face["flow_rate"] >= proj["flow_rate"] > 0.0
    assert 0.7 < proj["flow_rate_over_exact"] < 1.3
    assert np.max(np.abs(proj["pressure_error_over_p_i"])) < 0.1
    assert 0.09 < proj["bore_face_node_mean_radius_m"] <= 0.1
