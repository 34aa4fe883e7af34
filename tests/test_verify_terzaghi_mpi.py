"""Terzaghi's consolidation through ``mldpm-run --mech-ranks 2`` (issue 15, "the Show").

The reduced ``cases/terzaghi_mode1.toml`` of ``test_verify_terzaghi`` (20-40 mm
aggregates, the shipped implicit IQN-ILS coupling, 199 windows, both solvers as
processes over FIFOs), run twice here: serial and with the mechanics on 2 MPI
ranks (``mpiexec -n 2``, rank 0 on the FIFOs). What is compared:

* the 2-rank run meets the serial test's verification targets against the
  analytical solution at every output time: the same ``P_TOL`` on the binned
  pressure profile and ``U_TOL[1]`` on the top settlement, imported from
  ``test_verify_terzaghi`` (their reasons are stated there);
* its pressures (flow and held by the mechanics), displacements and top
  settlement equal the serial run's to round-off: ``ROUND_OFF = 1e-9`` of each
  field's largest value. Not zero: the serial mechanics sums a particle's facet
  forces over numba threads, each rank over its interior and boundary tets,
  so the grouping of the floating-point sums differs (the 1e-15..1e-14 of
  ``test_mech_mpi``); the implicit window iteration takes those differences
  into its convergence test. A genuine difference (a lost Biot force, a wrong
  gather or scatter of a field, a window restored from another state) moves
  the fields by 1e-3 or more. The measured differences are printed.
* the same number of window iterations in every window (the scheme's history).

Measured (2026-12-20, both runs 43 s together): 2 ranks, pressure 2.0, 2.0, 1.5,
0.6, 0.07 % and settlement 0.95, 0.69, 0.31, 0.18, 0.46 % at the five output
times (the serial run's numbers of ``test_verify_terzaghi``); against the serial
run: flow pressure 1.3e-14, held pressure 3.0e-14, displacement 1.8e-15, e_V
7.8e-15 of their largest values.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
from test_verify_terzaghi import P_TOL, P_TOL_FIRST, U_TOL, reduced_case

REPO = Path(__file__).resolve().parent.parent
ROUND_OFF = 1e-9
MODE = 1


def _run(tmp: Path, case: Path, label: str, ranks: int | None) -> Path:
    out = tmp / label
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", MLDPM_CACHE=str(tmp / "cache"))
    extra = ["--mech-ranks", str(ranks)] if ranks else []
    proc = subprocess.run(
        [sys.executable, "-m", "coupler_cli", str(case), "--out", str(out), *extra],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    return out


# two coupled runs (serial and 2 ranks): ~40 s, out of the fast tier
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    pytest.importorskip("mpi4py", reason="needs the mpi extra: pip install 'mldpm[mpi]'")
    tmp = tmp_path_factory.mktemp("terzaghi_mpi")
    case = tmp / "mode1.toml"
    case.write_text(reduced_case(MODE))
    return _run(tmp, case, "serial", None), _run(tmp, case, "mpi2", 2)


def test_two_ranks_meet_the_serial_targets(runs):
    _, out = runs
    summary = json.loads((out / "summary.json").read_text())
    assert summary["exit_code"] == 0 and summary["mech_ranks"] == 2
    assert summary["processes"]["mech"]["command"][1:3] == ["-n", "2"]
    assert "2 ranks (metis" in (out / "mech.log").read_text()
    err = json.loads((out / "errors.json").read_text())
    for j, t in enumerate(err["times"]):
        tol = P_TOL_FIRST if j == 0 else P_TOL
        print(
            f"2 ranks, t/t_sim = {t['fraction']}: pressure {t['pressure_rel_l2']:.4f}, "
            f"settlement {t['settlement_rel_err']:.4f}"
        )
        assert t["pressure_rel_l2"] < tol, (t["fraction"], t["pressure_rel_l2"])
        assert t["settlement_rel_err"] < U_TOL[MODE], (t["fraction"], t["settlement_rel_err"])


def _fields(out: Path) -> dict:
    with h5py.File(out / "flow.h5") as f, h5py.File(out / "mech.h5") as m:
        return {
            "flow pressure": f["frames/pressure"][()],
            "mech held pressure": m["tets/pressure"][()],
            "displacement": m["particles/displacement"][()],
            "volumetric strain": m["tets/volumetric_strain"][()],
        }


def test_two_ranks_equal_the_serial_run(runs):
    ser, par = runs
    a, b = _fields(ser), _fields(par)
    for k in a:
        assert a[k].shape == b[k].shape, k
        rel = np.abs(a[k] - b[k]).max() / np.abs(a[k]).max()
        print(f"terzaghi mode 1, 2 ranks vs serial: {k} {rel:.2e}")
        assert rel < ROUND_OFF, (k, rel)
    ea = json.loads((ser / "errors.json").read_text())["times"]
    eb = json.loads((par / "errors.json").read_text())["times"]
    for x, y in zip(ea, eb, strict=True):
        assert abs(x["settlement_rel_err"] - y["settlement_rel_err"]) < 1e-6, (x, y)
        assert abs(x["pressure_rel_l2"] - y["pressure_rel_l2"]) < 1e-6, (x, y)
    it_a = json.loads((ser / "summary.json").read_text())["processes"]["mech"]["coupling"]
    it_b = json.loads((par / "summary.json").read_text())["processes"]["mech"]["coupling"]
    assert it_a == it_b, (it_a, it_b)
