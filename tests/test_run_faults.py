"""Faults with the REAL solvers: ``kill -9`` of either one, SIGINT to ``mldpm-run``.

The same behaviour is tested with scriptable stand-ins in
``test_run_orchestrator.py``; here the victims are ``mech_solver`` and
``flow_solver`` themselves, on the tiny drained column of ``test_run_coupled.py``
stretched to 200 coupling steps (a few seconds), killed once both have passed
sync point 5. Time bound: the issue's "within a few seconds"; 10 s leaves room
for a loaded 2-core machine (the survivor sees EOF at once, mldpm-run polls
every 0.1 s and gives it 2 s to end by itself).
"""

import os
import signal
import subprocess
import sys
from pathlib import Path

import h5py
import pytest
from test_run_coupled import B, drained_case, env  # noqa: F401
from test_run_orchestrator import after, children_of, wait_for

from ipc.errors import EXIT_INTERRUPT, EXIT_LOST_PEER

#: long runs (seconds to minutes each here): outside the fast tier, pytest -m "not slow"
pytestmark = pytest.mark.slow

N = 200


def start(env, tmp, scheme="jacobi"):  # noqa: F811
    case = tmp / "long.toml"
    case.write_text(drained_case(scheme, B, N))
    out = tmp / "out"
    p = subprocess.Popen(
        [sys.executable, "-m", "coupler_cli", str(case), "--out", str(out)],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    return p, out


def past_sync(out, role, k):
    log = out / f"{role}.log"
    return log.is_file() and f'"event": "sync", "step": {k},' in log.read_text()


def solver_pids(p):
    kids = children_of(p.pid)
    return {
        role: pid
        for role in ("mech", "flow")
        for pid, cmd in kids.items()
        if f"-m {role}_solver" in cmd
    }


def assert_clean(pids, fifo):
    for role, pid in pids.items():
        alive = False
        try:
            alive = f"{role}_solver" in open(f"/proc/{pid}/cmdline").read()
        except OSError:
            pass
        assert not alive, f"{role} (pid {pid}) left running"
    assert not fifo.exists(), f"FIFO dir {fifo} left behind"


def fifo_dir_of(p):
    cmd = next(iter(children_of(p.pid).values()))
    return Path(cmd.split("--coupled ")[1].split()[0])


@pytest.mark.parametrize("victim", ["mech", "flow"])
def test_kill_9_of_a_real_solver(env, tmp_path, victim):  # noqa: F811
    """mldpm-run exits non-zero within 10 s naming the dead solver; the survivor
    reports the lost peer; no process and no FIFO is left; both result files
    are readable up to their last frame (frames are flushed one by one)."""
    p, out = start(env, tmp_path)
    seen = {}

    def kill():
        wait_for(lambda: past_sync(out, "mech", 5) and past_sync(out, "flow", 5), timeout=60)
        seen.update(pids=solver_pids(p), fifo=fifo_dir_of(p))
        os.kill(seen["pids"][victim], signal.SIGKILL)

    _, err, dt = after(p, kill, timeout=60)
    pids, fifo = seen["pids"], seen["fifo"]
    assert p.returncode != 0 and dt < 10.0, (p.returncode, dt, err)
    assert f"the {victim} solver failed (killed by SIGKILL)" in err, err
    survivor = "flow" if victim == "mech" else "mech"
    assert f"{survivor}: exit code {EXIT_LOST_PEER} (lost peer)" in err, err
    assert_clean(pids, fifo)
    for role, key in (("mech", "time"), ("flow", "frames/time")):
        with h5py.File(out / f"{role}.h5") as h:
            n = h[key].shape[0]
        assert 5 <= n < N + 1, (role, n)


def test_sigint_stops_both_real_solvers(env, tmp_path):  # noqa: F811
    """Ctrl-C: both solvers end, the FIFOs go, mldpm-run exits 130. Each solver
    ends with 130, or with 8 when its peer's abort ("interrupted (SIGINT)")
    reached it before its own SIGINT did (the two signals are sent back to
    back; which one a waiting solver sees first is a race)."""
    p, out = start(env, tmp_path, "gauss-seidel")
    seen = {}

    def interrupt():
        wait_for(lambda: past_sync(out, "mech", 5) and past_sync(out, "flow", 5), timeout=60)
        seen.update(pids=solver_pids(p), fifo=fifo_dir_of(p))
        p.send_signal(signal.SIGINT)

    _, err, _ = after(p, interrupt, timeout=60)
    pids, fifo = seen["pids"], seen["fifo"]
    assert p.returncode == EXIT_INTERRUPT, err
    line = next(ln for ln in err.splitlines() if "mldpm-run: interrupted;" in ln)
    for role in ("mech", "flow"):
        assert (
            f"{role} exit code 130 (interrupted)" in line
            or f"{role} exit code 8 (peer aborted)" in line
        ), line
    assert "exit code 130" in line
    for role in ("mech", "flow"):
        log = (out / f"{role}.log").read_text()
        assert "interrupted" in log, (role, log[-500:])
    assert_clean(pids, fifo)
