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

#: long runs (seconds to minutes each here): outside the fast tier, pytest -m "not slow"
pytestmark = pytest.mark.slow

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
ENV = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO), str(HERE)]))
FAKES = [
    "--mech-module",
    "fake_solvers.mech",
    "--flow-module",
    "fake_solvers.flow",
    "--pythonpath",
    str(HERE),
]


def _fake_case(path: Path, name_toml: str) -> Path:
    path.write_text(f"[case]\nname = {name_toml}\n[coupling]\nt_sim = 1.0\nn_sync = 2\n[fake]\n")
    return path


@pytest.mark.parametrize(
    "name_toml",
    ['"../../../escaped"', '"/tmp/mldpm-abs-escape"', '"a\\u0000b"', '"sub/dir"', '".."', '""'],
)
def test_case_name_that_is_not_a_folder_name_is_refused(tmp_path, name_toml):
    work = tmp_path / "a" / "b" / "c"
    work.mkdir(parents=True)
    case = _fake_case(work / "case.toml", name_toml)
    before = set(tmp_path.rglob("*"))
    p = subprocess.run(
        [sys.executable, "-m", "coupler_cli", str(case), *FAKES],
        cwd=work,
        env=ENV,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert p.returncode == EXIT_CASE, p.stderr
    assert "[case] name" in p.stderr and "Traceback" not in p.stderr
    assert set(tmp_path.rglob("*")) == before
    assert not Path("/tmp/mldpm-abs-escape").exists()


def test_plain_case_name_still_names_the_results_folder(tmp_path):
    case = _fake_case(tmp_path / "case.toml", '"plain-name_1.2"')
    p = subprocess.run(
        [sys.executable, "-m", "coupler_cli", str(case), *FAKES],
        cwd=tmp_path,
        env=ENV,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "results" / "plain-name_1.2" / "summary.json").is_file()


def test_stale_fifo_clean_up_does_not_follow_a_planted_symlink(tmp_path):
    """Another user's symlink ``mldpm-ipc-x -> victim`` in the temp folder: the victim's
    files (named like our FIFOs and owner file) must survive."""
    from coupler_cli import cli

    victim = tmp_path / "victim"
    victim.mkdir()
    for name in ("mech_to_flow", "flow_to_mech", "owner.pid"):
        (victim / name).write_text("precious")
    temp = tmp_path / "tmp"
    temp.mkdir()
    (temp / f"{cli.FIFO_PREFIX}planted").symlink_to(victim)
    old = os.stat(victim).st_mtime
    os.utime(victim, (old - 7200, old - 7200))  # "old enough to be stale"
    cli.clean_stale_fifo_dirs(str(temp))
    assert sorted(p.name for p in victim.iterdir()) == ["flow_to_mech", "mech_to_flow", "owner.pid"]
    assert (temp / f"{cli.FIFO_PREFIX}planted").is_symlink()


def test_remove_fifo_dir_removes_only_fifos_and_never_through_a_link(tmp_path):
    from ipc.channel import make_fifo_dir, remove_fifo_dir

    d = make_fifo_dir(parent=tmp_path)
    (d / "owner.pid").write_text("1")
    remove_fifo_dir(d, also=("owner.pid",))
    assert not d.exists()
    # a regular file where a FIFO should be is not ours: kept (and so is the folder)
    d = tmp_path / "fake"
    d.mkdir()
    (d / "mech_to_flow").write_text("precious")
    remove_fifo_dir(d)
    assert (d / "mech_to_flow").read_text() == "precious"


def test_coupled_with_a_missing_folder_names_it(tmp_path):
    case = _fake_case(tmp_path / "case.toml", '"x"')
    missing = tmp_path / "no-such-fifo-dir"
    p = subprocess.run(
        [sys.executable, "-m", "fake_solvers.mech", str(case), "--coupled", str(missing)],
        env=ENV,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert p.returncode != 0
    assert str(missing) in p.stderr and "does not exist" in p.stderr, p.stderr
    assert "Traceback" not in p.stderr


def _world_writable(root: Path) -> list[str]:
    return [
        str(p)
        for p in [root, *root.rglob("*")]
        if not p.is_symlink() and os.lstat(p).st_mode & 0o002
    ]


def test_umask_000_makes_nothing_world_writable(tmp_path):
    case = _fake_case(tmp_path / "case.toml", '"u"')
    out = tmp_path / "deep" / "er" / "out"
    p = subprocess.run(
        [sys.executable, "-m", "coupler_cli", str(case), "--out", str(out), *FAKES],
        env=ENV,
        capture_output=True,
        text=True,
        timeout=60,
        preexec_fn=lambda: os.umask(0),
    )
    assert p.returncode == 0, p.stderr
    assert (out / "summary.json").is_file()
    assert _world_writable(tmp_path / "deep") == []


def test_mesh_cache_under_umask_000_is_not_world_writable(tmp_path):
    from mesh_gen.cache import mesh_for_case
    from mldpm_case import Case

    case = Case.from_text(
        '[mesh]\ngeometry = "prism"\nseed = 3\nsize = [0.3, 0.1, 0.1]\n'
        "[mesh.aggregates]\nd_min = 0.02\nd_max = 0.04\n"
        "volume_fraction = 0.5\n"
    )
    old = os.umask(0)
    try:
        _, path = mesh_for_case(case, cache_dir=tmp_path / "cache" / "mldpm")
    finally:
        os.umask(old)
    assert path.is_file()
    assert _world_writable(tmp_path / "cache") == []
