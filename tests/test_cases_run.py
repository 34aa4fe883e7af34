"""The shipped ``cases/hollow_cylinder.toml`` and ``cases/hydrofrac.toml`` run, reduced.

The style rule "every shipped case runs": each case is loaded as shipped
(``mldpm_case.Case.load``), one variant of its ``[sweep]`` is taken
(``coupler_cli.cli.sweep_variants``), only what makes it small is overridden
(coarser aggregates through ``[mesh.aggregates]``, fewer outputs and coupling
steps, a shorter ``t_sim`` where the physics allows), and the result is run
through ``mldpm-run`` (``python -m coupler_cli``: both solvers as processes over
real FIFOs, the case's ``[post]`` hook) and checked against one physical number.
The ``paper_*`` cases need the decks and are covered by ``tests/test_cases_shipped.py``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from coupler_cli.analytical import hollow_cylinder_pressure
from coupler_cli.cli import sweep_variants
from coupler_cli.post.results import read_profiles
from mldpm_case import Case
from mldpm_case import writer as tomlwrite

REPO = Path(__file__).resolve().parent.parent
CASES = REPO / "cases"


def variant(name: str, **values) -> dict:
    """The data of the ``[sweep]`` variant of ``cases/<name>.toml`` with these values."""
    for vals, vcase in sweep_variants(Case.load(CASES / f"{name}.toml")):
        if all(vals[k] == v for k, v in values.items()):
            return vcase.data
    raise AssertionError(f"{name}: no sweep variant with {values}")


def run_case(tmp: Path, name: str, data: dict) -> tuple[Path, float]:
    """Write ``data`` as ``tmp/<name>.toml``, run it through mldpm-run; (out dir, wall [s])."""
    path = tmp / f"{name}.toml"
    path.write_text(tomlwrite.dumps(data))
    out = tmp / "out"
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", MLDPM_CACHE=str(tmp / "cache"))
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(REPO), env.get("PYTHONPATH", "")]))
    t0 = time.perf_counter()
    p = subprocess.run(
        [sys.executable, "-m", "coupler_cli", str(path), "--out", str(out)],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    wall = time.perf_counter() - t0
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-3000:]
    assert "post: failed" not in p.stderr, p.stderr[-3000:]
    return out, wall


# ------------------------------------------------------------------ hollow cylinder
CYL_D = (0.030, 0.060)  # aggregates [m] (shipped: 20-40 mm)
CYL_P_TOL = 0.04  # max |p - Eq. 37| / p_i over the bins


@pytest.mark.slow
def test_hollow_cylinder_steady_pressure_matches_eq37(tmp_path):
    """nu = 0.1, b = 0.5, seed 1 (a variant of the shipped sweep) on 30-60 mm
    aggregates, t_sim 1 ms instead of 2 ms, 10 coupling steps instead of 40, 2
    outputs. The loads reach 50 MPa at 0.2 ms (the second coupling step); each
    coupling step is 1e7 s of flow time, about 16 times the diffusion time
    r_o^2/c ~ 6e5 s, so the flow is steady from the first step after the ramp.
    Wall 4.5-6 s here (mesh included).

    Checked: the binned pore pressure at t_sim (``profiles.csv`` of the
    ``[post]`` hook, ten radius bins) against Eq. 37 at the bin centres,
    max |p - Eq. 37| / p_i <= 4 %. Measured on this reduced mesh (about 1,800
    particles, 10,000 flow nodes) with the case's orthogonal lattice flux:
    2.42 %, 1.98 % and 2.31 % for seeds 1, 2, 3, in the first bin: the bore's
    40 boundary faces are chords at an effective radius of 0.0967 m, which
    alone lowers Eq. 37 there by 1.46 % of p_i (0.64 % on the shipped 20-40 mm
    mesh, where the worst bin is 0.94 %; docs/verification/cylinder.md). The
    paper's Eq. 17 flux gives 0.99, 0.44, 1.89 % here: its ~10 % low interior
    conductance against the boundary layer offsets the polygonal bore. The
    tolerance is 1.65 times the worst seed. A linear (1-D)
    profile instead of the logarithmic one is 23.5 % off, a flow still in its
    transient or a bore load lost is off by tens of % up to 100 %.
    """
    data = variant(
        "hollow_cylinder",
        **{"biot.b": 0.5, "mesh.seed": 1, "mech.material.alpha": 0.5454545454545454},
    )
    data["mesh"]["aggregates"].update(d_min=CYL_D[0], d_max=CYL_D[1])
    data["coupling"].update(t_sim=1.0e-3, n_sync=10, n_output=2)
    data["case"]["name"] = "ci_hollow_cylinder"
    out, wall = run_case(tmp_path, "hollow_cylinder", data)
    prof = read_profiles(out / "profiles.csv")
    last = prof["time_s"] == prof["time_s"].max()
    assert prof["time_s"].max() == pytest.approx(1.0e-3 * data["coupling"]["k_time"], rel=1e-9)
    m = data["mesh"]
    p_i = data["flow"]["bc"][0]["value"]
    r = prof["coordinate_m"][last]
    ref = hollow_cylinder_pressure(r, r_i=m["inner_radius"], r_o=m["outer_radius"], p_i=p_i)
    err = np.abs(prof["pressure_Pa"][last] - ref) / p_i
    print(f"hollow cylinder: max |p - Eq. 37| / p_i = {err.max():.4f}, wall {wall:.1f} s")
    assert r.size == 10 and err.max() <= CYL_P_TOL, err
    # the hook's own figure (against the bin-averaged Eq. 37) agrees
    e = json.loads((out / "errors.json").read_text())
    assert e["pressure"]["max_abs_error_over_p_i"] <= CYL_P_TOL, e["pressure"]


# ------------------------------------------------------------------ hydraulic fracturing
HF_D = (0.030, 0.060)  # aggregates [m] (shipped: 20-40 mm)
HF_P_END = 12.0e6  # bore pressure at the shortened t_sim [Pa] (shipped: 24 MPa)
HF_BAND = (6.5e6, 10.5e6)  # failure bore pressure, b = 0.5 [Pa]


@pytest.mark.slow
def test_hydrofrac_b05_fails_within_band(tmp_path):
    """b = 0.5, seed 1, two-way (a variant of the shipped sweep) on 30-60 mm
    aggregates, with the shipped ramp rate (2.5 MPa per ms of mech time, the
    same k_time, so the same penetration of the pressure) stopped at 12 MPa:
    t_sim, the bore loads, n_sync and n_output all halved.

    Checked: ``errors.json`` of the ``[post]`` hook reports a runaway (failure,
    ``coupler_cli.post.hydrofrac.peak_pressure``) at a bore pressure within
    6.5-10.5 MPa, and some facets are fully damaged (> 0.9) by the end.
    Measured on this reduced mesh: 8.0, 9.0 and 8.0 MPa for seeds 1, 2, 3 with
    Jacobi, 8.0 MPa for seed 1 with the shipped implicit scheme
    (the shipped 20-40 mm mesh: 8.5-9.5 MPa, docs/verification/hydrofrac.md);
    the band is those +- 1.5 MPa, three outputs of 0.5 MPa. It excludes both
    neighbours in b: b = 1 fails at 6.0 MPa on the shipped mesh (earlier on
    coarser ones), and the uncoupled b = 0 wall does not run away up to the
    12 MPa end of this ramp (measured on this mesh, seed 1), so a coupling that
    lost the crack pressurisation cannot pass.
    """
    data = variant("hydrofrac", **{"biot.b": 0.5, "mesh.seed": 1})
    assert data["case"]["mode"] == "two-way"
    f = HF_P_END / data["mech"]["load"][0]["value"]
    data["mesh"]["aggregates"].update(d_min=HF_D[0], d_max=HF_D[1])
    c = data["coupling"]
    c.update(t_sim=c["t_sim"] * f, n_sync=round(c["n_sync"] * f), n_output=round(c["n_output"] * f))
    (ld,) = data["mech"]["load"]
    ld.update(value=HF_P_END, rise_time=ld["rise_time"] * f)
    bore = data["flow"]["bc"][0]
    assert bore["set"] == "inner"
    bore.update(value=HF_P_END, rise_time=bore["rise_time"] * f)
    # wall ~70 s here with the case's implicit windows (12-23 s with Jacobi), mesh included
    data["case"]["name"] = "ci_hydrofrac"
    out, wall = run_case(tmp_path, "hydrofrac", data)
    e = json.loads((out / "errors.json").read_text())
    pk = e["peak"]
    print(
        f"hydrofrac b=0.5: failure at {pk['pressure_Pa'] / 1e6:.2f} MPa "
        f"(ran away {pk['ran_away']}), wall {wall:.1f} s"
    )
    assert max(e["bore_pressure_Pa"]) == pytest.approx(HF_P_END, rel=1e-6)
    assert pk["ran_away"], pk
    assert HF_BAND[0] <= pk["pressure_Pa"] <= HF_BAND[1], pk
    with h5py.File(out / "mech.h5") as h:
        dmax = float(np.max(h["facets/damage"][-1])) if "facets/damage" in h else None
    print(f"hydrofrac b=0.5: max facet damage at t_sim {dmax}")
    assert dmax is not None and dmax > 0.9, dmax
