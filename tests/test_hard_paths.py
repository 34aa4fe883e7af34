"""Paths a hostile or unlucky case or temp folder used to misuse (issue 13.6, 13.9, 13.10).

* ``[case] name`` becomes ``results/<name>`` without ``--out``: ``../../x``, an
  absolute name or a NUL byte wrote outside the working folder or gave a traceback;
* the stale-FIFO clean-up must not follow a symlink planted in the temp folder;
* ``mldpm-mech --coupled DIR`` with a missing DIR must name the path;
* with umask 000 the results folder, the run folder and the mesh cache must not be
  world-writable.
"""

import os
import subprocess
import sys
from pathlib import Path

import pytest

from ipc.errors import EXIT_CASE

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
ENV = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO), str(HERE)]))
FAKES = ["--mech-module", "fake_solvers.mech", "--flow-module", "fake_solvers.flow",
         "--pythonpath", str(HERE)]


def _fake_case(path: Path, name_toml: str) -> Path:
    path.write_text(f"[case]\nname = {name_toml}\n[coupling]\nt_sim = 1.0\nn_sync = 2\n[fake]\n")
    return path


@pytest.mark.parametrize("name_toml", ['"../../../escaped"', '"/tmp/mldpm-abs-escape"',
                                       '"a\\u0000b"', '"sub/dir"', '".."', '""'])
def test_case_name_that_is_not_a_folder_name_is_refused(tmp_path, name_toml):
    work = tmp_path / "a" / "b" / "c"
    work.mkdir(parents=True)
    case = _fake_case(work / "case.toml", name_toml)
    before = set(tmp_path.rglob("*"))
    p = subprocess.run([sys.executable, "-m", "coupler_cli", str(case), *FAKES], cwd=work,
                       env=ENV, capture_output=True, text=True, timeout=60)
    assert p.returncode == EXIT_CASE, p.stderr
    assert "[case] name" in p.stderr and "Traceback" not in p.stderr
    assert set(tmp_path.rglob("*")) == before
    assert not Path("/tmp/mldpm-abs-escape").exists()


def test_plain_case_name_still_names_the_results_folder(tmp_path):
    case = _fake_case(tmp_path / "case.toml", '"plain-name_1.2"')
    p = subprocess.run([sys.executable, "-m", "coupler_cli", str(case), *FAKES], cwd=tmp_path,
                       env=ENV, capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "results" / "plain-name_1.2" / "summary.json").is_file()
