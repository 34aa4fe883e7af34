"""``cases/demo.toml``, the README's quick-start case, through ``mldpm-run``.

One real coupled run (both solvers, real FIFOs, the ``[post]`` Terzaghi figures),
5-20 s here. Checks that what the case's comments promise is true: it runs in
under a minute, the mesh is the one described, and the physics matches
Terzaghi's consolidation (``coupler_cli.analytical``, load ramped as in the case)
to the stated tolerances.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

from coupler_cli.analytical import PoroelasticConstants, terzaghi_pressure, terzaghi_settlement

#: long runs (seconds to minutes each here): outside the fast tier, pytest -m "not slow"
pytestmark = pytest.mark.slow

REPO = Path(__file__).resolve().parent.parent
DEMO = REPO / "cases" / "demo.toml"
L = 0.1  # column height [m]
LOAD = 1.0e6  # t* [Pa]
RISE = 0.2  # load rise time [s, flow time] = 5e-4 s mech x k_time 400


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo") / "out"
    env = dict(
        os.environ, OPENBLAS_NUM_THREADS="1", MLDPM_CACHE=str(tmp_path_factory.mktemp("mesh-cache"))
    )
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(REPO), env.get("PYTHONPATH", "")]))
    p = subprocess.run(
        [sys.executable, "-m", "coupler_cli", str(DEMO), "--out", str(out)],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert p.returncode == 0, p.stdout + p.stderr
    return out, p.stderr


def test_demo_runs_coupled_in_under_a_minute(demo):
    """The issue's requirement: a few hundred particles, coupled, < 60 s here
    (measured 5-20 s on the shared 2-core machine)."""
    out, log = demo
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "ok" and s["mode"] == "two-way" and s["scheme"] == "gauss-seidel"
    assert s["wall"] < 60.0, s["wall"]
    c = s["counts"]
    assert (c["particles"], c["tets"], c["facets"]) == (223, 878, 10536)  # as the case says
    for name in (
        "mech.h5",
        "flow.h5",
        "mech.xdmf",
        "flow.xdmf",
        "mech.log",
        "flow.log",
        "case.toml",
        "profiles.csv",
        "errors.json",
        "terzaghi_profiles.png",
    ):
        assert (out / name).is_file(), name
    assert "post: failed" not in log
    assert set(s["wait_share"]) == {"mech", "flow"}


def test_demo_consolidates_like_terzaghi(demo):
    """Pore pressures at the tet points vs Terzaghi mode 1 with the case's ramp:
    RMS/p0 <= 0.06 from t = 0.3 s on (measured <= 0.022 with the case's
    orthogonal flux, 0.031 with the paper's Eq. 17) and <= 0.10 at 0.1 and 0.2 s
    (measured 0.055, 0.063: the coupling lag during the ramp); the base
    (depth > 3/4 L) below 0.1 p0 at t = 1 s (measured 0.061; a column that did
    not drain would keep ~p0); top settlement within 4 % of the analytical from
    t = 0.2 s on (measured <= 2.5 %). The tolerances cover a coarse mesh (about
    seven particles over the height) and 20 coupling steps."""
    out, _ = demo
    c = PoroelasticConstants.from_ldpm(
        E0=2.15e10, alpha=0.3, b=0.5, M_b=2.0e10, kappa_0=1.0e-15, mu_f=1.0e-3
    )
    p0 = c.loading_efficiency * LOAD
    with h5py.File(out / "flow.h5") as f, h5py.File(out / "mech.h5") as m:
        nt = m["mesh/tets"].shape[0]
        depth = L - f["lattice/node_coords"][:nt, 2]
        t = f["frames/flow_time"][...]
        p = f["frames/pressure"][:, :nt]
        top = m["mesh/coords"][:, 2] > L - 1e-9
        settle = -m["particles/displacement"][:, top, 2].mean(axis=1)
    np.testing.assert_allclose(t, np.linspace(0.1, 1.0, 10), rtol=1e-9)
    for k, tk in enumerate(t):
        pa = terzaghi_pressure(depth, tk, c, mode=1, load=LOAD, L=L, rise_time=RISE)
        rms = np.sqrt(np.mean((p[k] - pa) ** 2)) / p0
        assert rms <= (0.06 if tk >= 0.3 - 1e-9 else 0.10), (tk, rms)
        if tk >= 0.2 - 1e-9:
            sa = float(terzaghi_settlement(tk, c, mode=1, load=LOAD, L=L, rise_time=RISE))
            assert abs(settle[k] / sa - 1.0) <= 0.04, (tk, settle[k], sa)
    assert p[-1][depth > 0.75 * L].mean() < 0.1 * p0
    assert p[1][depth > 0.75 * L].mean() > 0.6 * p0  # the peak at the end of the ramp
