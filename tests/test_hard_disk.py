"""A full disk (issue 13.5): summary.json never left at 0 bytes, no traceback from mldpm-run.

Where the test can mount a small tmpfs (root) the run writes onto a real full file
system; elsewhere ``ENOSPC`` is simulated at the write.
"""

import errno
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from reference.cases import prism_mesh_toml

from coupler_cli import cli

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
CASE = "[case]\nname = 'disk'\n[coupling]\nt_sim = 1.0\nn_sync = 4\n[fake]\n"


def _enospc(*args, **kwargs):
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


def test_summary_write_that_fails_keeps_the_previous_summary_whole(tmp_path, monkeypatch):
    path = tmp_path / "summary.json"
    cli.write_atomic(path, '{"status": "ok"}\n')
    monkeypatch.setattr(os, "fsync", _enospc)
    with pytest.raises(OSError):
        cli.write_atomic(path, '{"status": "new"}\n')
    assert json.loads(path.read_text()) == {"status": "ok"}
    assert os.listdir(tmp_path) == ["summary.json"]


def test_run_with_enospc_everywhere_ends_cleanly(tmp_path, monkeypatch, capsys):
    """Simulated: every write of run_case fails with ENOSPC -> exit 1, a message, no
    traceback, no empty summary."""
    from pathlib import Path as P

    monkeypatch.setattr(P, "write_text", _enospc)
    monkeypatch.setattr(os, "fsync", _enospc)
    monkeypatch.syspath_prepend(str(HERE))
    from mldpm_case import Case

    out = tmp_path / "out"
    rc = cli.run_case(
        Case.from_text(CASE, str(tmp_path / "disk.toml")),
        out,
        {"mech": "fake_solvers.mech", "flow": "fake_solvers.flow"},
    )
    assert rc == 1
    err = capsys.readouterr().err
    assert "No space left on device" in err and "Traceback" not in err
    assert not (out / "summary.json").exists()


def _mount_tmpfs(where: Path, size: str) -> bool:
    where.mkdir()
    try:
        r = subprocess.run(
            ["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(where)],
            capture_output=True,
            timeout=10,
        )
    except (OSError, subprocess.SubprocessError):
        return False
    return r.returncode == 0


@pytest.mark.parametrize("free", [8 * 1024, 0])
@pytest.mark.slow
def test_mldpm_run_on_a_full_tmpfs(tmp_path, free):
    small = tmp_path / "small"
    if not _mount_tmpfs(small, "256k"):
        pytest.skip("cannot mount a tmpfs here (not root); the ENOSPC simulation covers it")
    try:
        st = os.statvfs(small)
        fill = st.f_bavail * st.f_frsize - free
        with open(small / "filler", "wb") as f:
            try:
                f.write(b"\0" * max(fill, 0))
                f.flush()
            except OSError:
                pass
        case = tmp_path / "disk.toml"
        case.write_text(CASE)
        out = small / "out"
        p = subprocess.run(
            [sys.executable, "-m", "coupler_cli", str(case), "--out", str(out), *FAKES],
            env=ENV,
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert p.returncode != 0
        # the orchestrator itself never ends in a traceback (a child's may be quoted)
        assert "coupler_cli/cli.py" not in p.stderr, p.stderr
        summary = out / "summary.json"
        if summary.exists():
            assert json.loads(summary.read_text())["exit_code"] == p.returncode
        assert not [n for n in (os.listdir(out) if out.is_dir() else []) if n.endswith(".tmp")]
    finally:
        subprocess.run(["umount", "-l", str(small)], capture_output=True, timeout=10)


MECH_CASE = (
    """
[case]
name = "full"
mode = "mech"
"""
    + prism_mesh_toml((0.04, 0.04, 0.08), seed=3, d_min=0.01, d_max=0.02, volume_fraction=0.4)
    + """
[mech.material]
rho_s = 2400.0
E0 = 3.0e10
alpha = 0.3
elastic_only = true
[mech.time]
mass_damping = 1.0e5
[[mech.bc]]
set = "bottom"
components = ["uz"]
[coupling]
t_sim = 1.0e-4
n_sync = 20
n_output = 20
"""
)


@pytest.mark.parametrize("size", ["200k", "1m"])
@pytest.mark.slow
def test_mech_solver_on_a_full_disk_exits_cleanly(tmp_path, size):
    """The mechanical solver on a real full tmpfs: HDF5 segfaulted (exit -11) when it
    released the file whose write had failed; now it exits 1 with a clear message
    (the peer, if any, got the abort first). 200k fails while creating mech.h5, 1m
    after some frames."""
    small = tmp_path / "small"
    if not _mount_tmpfs(small, size):
        pytest.skip("cannot mount a tmpfs here (not root)")
    try:
        case = tmp_path / "mech.toml"
        case.write_text(MECH_CASE)
        env = dict(ENV, MLDPM_CACHE=str(tmp_path / "cache"))
        p = subprocess.run(
            [sys.executable, "-m", "mech_solver", str(case), "--out", str(small / "out")],
            env=env,
            capture_output=True,
            text=True,
            timeout=180,
        )
        assert p.returncode == 1, (p.returncode, p.stderr[-2000:])
        assert "no space left on device while writing results" in p.stderr
    finally:
        subprocess.run(["umount", "-l", str(small)], capture_output=True, timeout=10)
