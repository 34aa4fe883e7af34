"""``mldpm-run`` with real processes and real FIFOs (fake solvers from tests/fake_solvers).

Every run is a subprocess under a hard timeout. Time bounds ("within a few
seconds") are the issue's: a dead child must be reported within seconds, not
at the next timeout; 10 s leaves room for a loaded 2-core machine.
"""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ipc.errors import EXIT_CASE, EXIT_FAILED, EXIT_HANDSHAKE, EXIT_INTERRUPT, EXIT_TIMEOUT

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


def write_case(tmp_path, body="", coupling="", name="fake"):
    p = tmp_path / f"{name}.toml"
    p.write_text(
        f"[case]\nname = '{name}'\n[coupling]\nt_sim = 2.0\nn_sync = 20\n"
        f"n_output = 20\n{coupling}\n[fake]\n{body}\n"
    )
    return p


def start(case, out, *extra, modules=FAKES):
    return subprocess.Popen(
        [sys.executable, "-m", "coupler_cli", str(case), "--out", str(out), *modules, *extra],
        env=ENV,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def run(case, out, *extra, timeout=60, modules=FAKES):
    p = start(case, out, *extra, modules=modules)
    so, se = p.communicate(timeout=timeout)
    return p.returncode, so + se


def summary(out):
    return json.loads((Path(out) / "summary.json").read_text())


def fifo_dirs(s):
    out = []
    for proc in s["processes"].values():
        cmd = proc["command"]
        if "--coupled" in cmd:
            out.append(Path(cmd[cmd.index("--coupled") + 1]))
    return out


def assert_clean(s):
    """No child left, no FIFO left."""
    for role, proc in s["processes"].items():
        assert proc["exit_code"] is not None, role
        assert not Path(f"/proc/{proc['pid']}").exists() or "fake_solvers" not in Path(
            f"/proc/{proc['pid']}/cmdline"
        ).read_text(errors="replace")
    for d in fifo_dirs(s):
        assert not d.exists(), f"FIFO dir {d} left behind"


def children_of(pid):
    kids = {}
    for st in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = st.read_text().rsplit(")", 1)[1].split()
            if int(fields[1]) == pid:
                cmd = (st.parent / "cmdline").read_text().replace("\0", " ")
                kids[int(st.parent.name)] = cmd
        except (OSError, IndexError, ValueError):
            pass
    return kids


def wait_for(pred, timeout=20.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        v = pred()
        if v:
            return v
        time.sleep(0.05)
    raise AssertionError("condition not reached")


def after(p, action, timeout=30):
    """Do ``action()`` to the running mldpm-run ``p``; (stdout, stderr, seconds
    from the action to its exit). ``p`` is killed if anything goes wrong."""
    try:
        action()
        t0 = time.monotonic()
        so, se = p.communicate(timeout=timeout)
        return so, se, time.monotonic() - t0
    finally:
        if p.poll() is None:
            p.kill()


def test_coupled_run_completes_and_records(tmp_path):
    case = write_case(tmp_path)
    out = tmp_path / "out"
    rc, text = run(case, out)
    assert rc == 0, text
    s = summary(out)
    assert s["status"] == "ok" and s["mode"] == "two-way" and s["n_sync"] == 20
    assert s["package_version"] and "git_commit" in s
    for role in ("mech", "flow"):
        p = s["processes"][role]
        assert p["exit_code"] == 0 and p["steps"] == 20 and 0 <= p["wait_share"] < 1
        assert (out / f"{role}.log").read_text().count("init sync ok") == 1
        assert len((out / f"{role}.jsonl").read_text().splitlines()) == 20
    assert (out / "case.toml").read_text() == case.read_text()
    assert "time waiting at sync points: mech" in text
    assert_clean(s)


@pytest.mark.parametrize("victim", ["mech", "flow"])
def test_kill_9_of_a_child(tmp_path, victim):
    case = write_case(tmp_path, "step_sleep = 0.3\n")  # ~6 s run
    out = tmp_path / "out"
    p = start(case, out)

    def kill():
        wait_for(
            lambda: (
                (out / f"{victim}.jsonl").exists()
                and len((out / f"{victim}.jsonl").read_text().splitlines()) >= 2
            )
        )
        kids = children_of(p.pid)
        pid = next(k for k, cmd in kids.items() if f"fake_solvers.{victim}" in cmd)
        os.kill(pid, signal.SIGKILL)

    so, se, dt = after(p, kill)
    assert p.returncode != 0
    assert dt < 10.0, f"mldpm-run took {dt:.1f} s to notice"
    assert f"the {victim} solver failed (killed by SIGKILL)" in se, se
    s = summary(out)
    assert s["processes"][victim]["exit_code"] == -9
    assert_clean(s)
    survivor = "flow" if victim == "mech" else "mech"
    lines = (out / f"{survivor}.jsonl").read_text().splitlines()
    assert len(lines) >= 1 and all("t" in json.loads(ln) for ln in lines)


def test_solver_error_is_named_with_its_message(tmp_path):
    case = write_case(tmp_path, "crash_at_step = 3\ncrash_role = 'flow'\n")
    out = tmp_path / "out"
    rc, text = run(case, out)
    assert rc == EXIT_FAILED
    assert "the flow solver failed (exit code 1 (solver failure))" in text
    assert "RuntimeError: fake flow crashed on purpose at step 3" in text
    assert_clean(summary(out))


def test_handshake_mismatch_exit_code(tmp_path):
    case = write_case(tmp_path, "fingerprint_flow = 'another-mesh'\n")
    out = tmp_path / "out"
    rc, text = run(case, out)
    assert rc == EXIT_HANDSHAKE, text
    # both sides see the mismatch and exit 4; the one that ends first is reported,
    # in its own words (seen both ways when the machine is loaded)
    assert (
        "mesh_fingerprint: mech has 'fake-mesh-1', flow has 'another-mesh'" in text
        or "mesh_fingerprint: flow has 'another-mesh', mech has 'fake-mesh-1'" in text
    ), text
    assert_clean(summary(out))


def test_peer_that_never_starts(tmp_path):
    case = write_case(tmp_path, coupling="[coupling.timeouts]\nopen = 1.5\n")
    out = tmp_path / "out"
    mods = [
        "--mech-module",
        "fake_solvers.mech",
        "--flow-module",
        "fake_solvers.sleeper",
        "--pythonpath",
        str(HERE),
    ]
    t0 = time.monotonic()
    rc, text = run(case, out, modules=mods)
    assert rc == EXIT_TIMEOUT, text
    assert time.monotonic() - t0 < 20
    assert "the flow solver did not open its end" in text and "within 1.5 s" in text
    assert_clean(summary(out))


def test_sigint_stops_both_cleanly(tmp_path):
    case = write_case(tmp_path, "step_sleep = 0.3\n")
    out = tmp_path / "out"
    p = start(case, out)
    try:
        wait_for(
            lambda: (
                (out / "flow.jsonl").exists() and (out / "flow.jsonl").read_text().count("\n") >= 1
            )
        )
        p.send_signal(signal.SIGINT)
        so, se = p.communicate(timeout=30)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == EXIT_INTERRUPT, se
    assert "interrupted; mech exit code 130 (interrupted), flow exit code 130 (interrupted)" in se
    s = summary(out)
    assert s["status"] == "interrupted"
    assert_clean(s)


def test_stale_run_dir_and_fifo_dir_do_not_block(tmp_path):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    out = tmp_path / "out"
    out.mkdir()
    (out / ".mldpm-run.lock").write_text(str(dead.pid))
    import tempfile

    stale = Path(tempfile.mkdtemp(prefix="mldpm-ipc-"))
    os.mkfifo(stale / "mech_to_flow", 0o600)
    (stale / "owner.pid").write_text(str(dead.pid))
    rc, text = run(write_case(tmp_path), out)
    assert rc == 0, text
    assert "taking over a stale lock" in text
    assert not stale.exists()
    assert not (out / ".mldpm-run.lock").exists()


def test_live_lock_refuses(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / ".mldpm-run.lock").write_text(str(os.getpid()))
    rc, text = run(write_case(tmp_path), out)
    assert rc == EXIT_CASE and f"another mldpm-run (pid {os.getpid()})" in text


def test_bad_case_refused_before_start(tmp_path):
    case = write_case(tmp_path, coupling="n_synk = 3\n")
    out = tmp_path / "out"
    rc, text = run(case, out)
    assert rc == EXIT_CASE
    assert "[coupling] n_synk: unknown key; did you mean 'n_sync'?" in text
    assert not (out / "mech.log").exists()


def test_one_way_mode_runs_one_solver(tmp_path):
    case = tmp_path / "one.toml"
    case.write_text("[case]\nmode = 'mech'\n[coupling]\nt_sim = 1.0\nn_sync = 5\n")
    out = tmp_path / "out"
    rc, text = run(case, out)
    assert rc == 0, text
    s = summary(out)
    assert list(s["processes"]) == ["mech"] and s["processes"]["mech"]["steps"] == 5
    assert (out / "mech.jsonl").exists() and not (out / "flow.log").exists()


def test_sweep_runs_each_variant(tmp_path):
    case = write_case(tmp_path, "b = 0.5\n")
    case.write_text(
        case.read_text() + '\n[sweep]\n"fake.b" = [0.0, 0.25]\n"coupling.n_sync" = [40]\n'
    )
    out = tmp_path / "sweep"
    rc, text = run(case, out, "--sweep", timeout=120)
    assert rc == 0, text
    res = json.loads((out / "sweep.json").read_text())
    assert [r["values"] for r in res] == [
        {"fake.b": 0.0, "coupling.n_sync": 40},
        {"fake.b": 0.25, "coupling.n_sync": 40},
    ]
    for r in res:
        assert r["exit_code"] == 0
        s = summary(out / r["dir"])
        assert s["n_sync"] == 40
        assert f"b = {r['values']['fake.b']}" in (out / r["dir"] / "case.toml").read_text()


def test_sweep_of_unknown_key_refused(tmp_path):
    case = write_case(tmp_path)
    case.write_text(case.read_text() + '\n[sweep]\n"fake.bb" = [0.0, 0.25]\n')
    rc, text = run(case, tmp_path / "sweep", "--sweep")
    assert rc == EXIT_CASE and "the case has no key 'fake.bb'" in text


def test_children_die_with_the_orchestrator(tmp_path):
    """kill -9 of mldpm-run: PR_SET_PDEATHSIG ends both children; the next run
    removes the FIFO directory and the lock the killed run left."""
    case = write_case(tmp_path, "step_sleep = 0.3\n")
    out = tmp_path / "out"
    p = start(case, out)
    wait_for(lambda: (out / "flow.jsonl").exists())
    kids = wait_for(lambda: children_of(p.pid) if len(children_of(p.pid)) == 2 else None)
    fifo = next(Path(c.split("--coupled ")[1].split()[0]) for c in kids.values())
    assert fifo.exists()
    p.kill()
    p.wait(10)
    wait_for(
        lambda: (
            not any(
                Path(f"/proc/{k}").exists()
                and "fake_solvers" in Path(f"/proc/{k}/cmdline").read_text(errors="replace")
                for k in kids
            )
        ),
        timeout=10,
    )
    rc, text = run(case, out)
    assert rc == 0, text
    assert not fifo.exists()


def test_a_live_peer_that_never_progresses_is_named(tmp_path):
    """Issue 13.7: the fake flow hangs in its step 3 but its heartbeat thread goes on;
    with [coupling.timeouts] step = 3 s the mech side stops waiting and names it
    (exit 7, the message says the flow solver is alive but has not reached the sync
    point), and mldpm-run blames the flow solver, within 3 s + the 5 s grace + slack."""
    case = write_case(
        tmp_path,
        "hang_at_step = 3\nhang_role = 'flow'\n",
        "[coupling.timeouts]\nstep = 3.0\nio = 30.0\n",
    )
    t0 = time.monotonic()
    code, out = run(case, tmp_path / "out", timeout=60)
    assert time.monotonic() - t0 < 25.0
    assert code != 0
    assert "the flow solver is alive (it sends heartbeats) but has not reached sync point" in out
    assert "the flow solver failed" in out, out[-2000:]


def test_a_stopped_solver_is_named_not_its_waiting_peer(tmp_path):
    """Issue 13.7: SIGSTOP of the mech solver: it sends no heartbeats, the flow side
    times out after io = 3 s, and mldpm-run names mech as the culprit."""
    case = write_case(tmp_path, "step_sleep = 0.3\n", "[coupling.timeouts]\nio = 3.0\n")
    out = tmp_path / "out"
    p = start(case, out)
    deadline = time.monotonic() + 30
    pid = None
    while time.monotonic() < deadline and pid is None:
        log = out / "flow.log"
        if log.exists():
            for ln in log.read_text().splitlines():
                if ln.startswith("[flow] init sync ok with mech (pid "):
                    pid = int(ln.split("(pid ")[1].split(")")[0])
        time.sleep(0.05)
    assert pid is not None
    os.kill(pid, signal.SIGSTOP)
    try:
        so, se = p.communicate(timeout=60)
    finally:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    text = so + se
    assert "the mech solver is stopped" in text, text[-2000:]
    assert "the mech solver failed" in text, text[-2000:]
