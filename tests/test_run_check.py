"""``mldpm-run CASE --check`` (issue 13): validate, estimate, run nothing.

On the shipped paper-resolution Terzaghi case the estimates must be within their
stated bands of what a run builds (measured: 1183 particles, 5668 tets, 68016
facets, dt = 2.88e-6 s; the check says about 1170, 5630, 67500 and 3.0e-6 s), no
results folder may appear, and a bad case must exit 3 naming the key, as a run would.
"""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent


def check(case, cwd):
    return subprocess.run(
        [sys.executable, "-m", "coupler_cli", str(case), "--check"],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=120,
        env=dict(os.environ, PYTHONPATH=str(REPO)),
    )


@pytest.mark.slow
def test_check_estimates_and_runs_nothing(tmp_path):
    p = check(REPO / "cases" / "terzaghi_mode1.toml", tmp_path)
    assert p.returncode == 0, p.stderr
    assert "nothing was run" in p.stderr
    assert not (tmp_path / "results").exists()
    m = re.search(r"about ([0-9.e+]+) particles, ([0-9.e+]+) tets, ([0-9.e+]+) facets", p.stderr)
    particles, tets, facets = (float(x) for x in m.groups())
    assert abs(particles / 1183 - 1) < 0.2 and abs(tets / 5668 - 1) < 0.2
    assert abs(facets / 68016 - 1) < 0.2
    dt = float(re.search(r"dt about ([0-9.e+-]+) s", p.stderr).group(1))
    assert abs(dt / 2.884e-6 - 1) < 0.5


@pytest.mark.slow
def test_check_of_a_bad_case_exits_3_naming_the_key(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(
        (REPO / "cases" / "terzaghi_mode1.toml").read_text().replace("E0 = 2.15e10", "E0 = nan")
    )
    p = check(bad, tmp_path)
    assert p.returncode == 3 and "mech.material.E0" in p.stderr, p.stderr
