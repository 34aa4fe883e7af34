"""The init sync point compares the code both solvers run (issue 13.8).

A copy of the sources with one constant changed (``mu_f x 10`` in the issue's
attack) must have another source digest, and two hello messages that differ in
it (or in the package version) must be refused naming the key. The recorded git
commit carries ``-dirty`` when tracked files differ from HEAD.
"""

import shutil
import subprocess

from ipc import version
from ipc.runner import compare_hello, hello_info
from ipc.schedule import Schedule
from mldpm_case import Case


def test_a_changed_copy_has_another_source_digest(tmp_path):
    for pkg in version.PACKAGES:
        shutil.copytree(
            version._REPO / pkg, tmp_path / pkg, ignore=shutil.ignore_patterns("__pycache__")
        )
    same = version.source_digest(tmp_path)
    assert same == version.source_digest()
    f = tmp_path / "flow_solver" / "solver.py"
    f.write_text(f.read_text().replace("inv_mu_f=1.0 / m.mu_f", "inv_mu_f=10.0 / m.mu_f"))
    assert version.source_digest(tmp_path) != same


def test_the_handshake_refuses_another_code():
    sched = Schedule.from_case(Case.from_text("[coupling]\nt_sim = 1.0\n", "t.toml"))
    mine = hello_info({"role": "mech"}, sched, "mech")
    theirs = dict(hello_info({"role": "flow"}, sched, "flow"))
    assert compare_hello(mine, theirs, "mech") == []
    theirs["source_digest"] = "0" * 64
    theirs["package_version"] = "9.9"
    diffs = compare_hello(mine, theirs, "mech")
    assert any(d.startswith("source_digest:") for d in diffs), diffs
    assert any(d.startswith("package_version:") for d in diffs), diffs


def test_git_commit_marks_local_changes():
    commit = version.git_commit()
    if not commit:  # not a git checkout (an installed copy): nothing to mark
        return
    dirty = subprocess.run(
        ["git", "-C", str(version._REPO), "status", "--porcelain", "--untracked-files=no"],
        capture_output=True,
        text=True,
    ).stdout
    assert commit.endswith("-dirty") == bool(dirty.strip())
    assert len(commit.split("-")[0]) == 40
