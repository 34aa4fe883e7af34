"""Checkpoint and restart through ``mldpm-run`` with the real solvers over real FIFOs.

The drained poroelastic column of ``test_run_coupled.py`` (b = 0.5, 20 coupling
steps, a frame at every sync point) with ``[coupling] checkpoint_every = 4``, in
the implicit scheme (so the acceleration's history is part of the checkpoint)
and in Jacobi (so a received-but-not-yet-used field is). For each:

* an uninterrupted run is the reference;
* a second run is killed with SIGKILL of one solver once both solvers' second
  checkpoints exist; ``mldpm-run CASE --resume RUN_DIR`` continues it from the
  newest sync point both have;
* the resumed run must end with exactly the reference's fields in every frame
  (``atol = 0``: the solvers are deterministic and a checkpoint holds their
  whole state, so round-off-identical is the target and is what is measured),
  and its files must hold one frame per sync point, as an uninterrupted run's.

A resume of a changed case and of a folder without checkpoints must be refused
before any work, naming what is wrong.
"""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from test_run_coupled import B, drained_case, env, mldpm_run, read  # noqa: F401

#: long runs (seconds to minutes each here): outside the fast tier, pytest -m "not slow"
pytestmark = pytest.mark.slow

N = 20


def case_text(scheme):
    extra = "checkpoint_every = 4\n"
    if scheme == "implicit":
        extra += 'acceleration = "iqn-ils"\ntol = 1e-6\n'
    return drained_case(scheme, B, N).replace("[coupling]\n", "[coupling]\n" + extra, 1)


def _kill_after_second_checkpoint(run_env, tmp, name, text, victim):
    case = tmp / f"{name}.toml"
    case.write_text(text)
    out = tmp / name
    proc = subprocess.Popen(
        [sys.executable, "-m", "coupler_cli", str(case), "--out", str(out)],
        env=run_env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    ck = out / "checkpoint"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        if (ck / "mech-00000008.h5").exists() and (ck / "flow-00000008.h5").exists():
            break
        if proc.poll() is not None:
            pytest.fail("the run ended before its second checkpoint: " + proc.stderr.read())
        time.sleep(0.005)
    # the victim's pid, as its peer logged it at the init sync point
    peer = "flow" if victim == "mech" else "mech"
    line = next(
        ln
        for ln in (out / f"{peer}.log").read_text().splitlines()
        if ln.startswith(f"[{peer}] init sync ok with {victim} (pid ")
    )
    os.kill(int(line.split("(pid ")[1].split(")")[0]), signal.SIGKILL)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode != 0, err
    return case, out


@pytest.mark.parametrize("scheme,victim", [("implicit", "mech"), ("jacobi", "flow")])
def test_resume_after_kill_reproduces_the_uninterrupted_run(
    env,  # noqa: F811  (the fixture imported above)
    tmp_path,
    scheme,
    victim,
):
    ref_out, _ = mldpm_run(env, tmp_path, f"ref-{scheme}", case_text(scheme))
    ref = read(ref_out)
    case, out = _kill_after_second_checkpoint(
        env, tmp_path, f"killed-{scheme}", case_text(scheme), victim
    )
    p = subprocess.run(
        [sys.executable, "-m", "coupler_cli", str(case), "--resume", str(out)],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.returncode == 0, p.stderr[-3000:]
    assert "resuming" in p.stderr and "from the checkpoint of sync point" in p.stderr
    got = read(out)
    for key in ("t_mech", "t_flow", "u", "ev", "p_mech", "p"):
        assert got[key].shape == ref[key].shape, key
        np.testing.assert_array_equal(got[key], ref[key], err_msg=key)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["resumed_from"] >= 8 and summary["exit_code"] == 0


def test_resume_refuses_a_changed_case_and_a_folder_without_checkpoints(env, tmp_path):  # noqa: F811
    out, _ = mldpm_run(env, tmp_path, "done", case_text("jacobi"))
    changed = tmp_path / "changed.toml"
    changed.write_text(case_text("jacobi").replace("kappa_0 = 1.0e-15", "kappa_0 = 2.0e-15"))
    p = subprocess.run(
        [sys.executable, "-m", "coupler_cli", str(changed), "--resume", str(out)],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert p.returncode == 3, p.stderr
    assert "case changed since the checkpoint" in p.stderr and "kappa_0 = 2.0e-15" in p.stderr
    bare = tmp_path / "bare.toml"
    bare.write_text(drained_case("jacobi", B, N))
    out2, _ = mldpm_run(env, tmp_path, "bare", drained_case("jacobi", B, N))
    p = subprocess.run(
        [sys.executable, "-m", "coupler_cli", str(bare), "--resume", str(out2)],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert p.returncode == 3 and "checkpoint_every" in p.stderr, p.stderr


def test_sigterm_checkpoints_the_current_window_and_resume_reproduces(env, tmp_path):  # noqa: F811
    """SIGTERM to mldpm-run: both solvers end their window and checkpoint it (exit 130);
    the resumed run starts at most two windows before the signal (a side that had
    already left the window the other stopped in keeps its previous checkpoint) and
    ends bit-identical to an uninterrupted run."""
    text = case_text("jacobi").replace("checkpoint_every = 4", "checkpoint_every = 2")
    ref = read(mldpm_run(env, tmp_path, "ref", text)[0])
    case = tmp_path / "term.toml"
    case.write_text(text)
    out = tmp_path / "term"
    proc = subprocess.Popen(
        [sys.executable, "-m", "coupler_cli", str(case), "--out", str(out)],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 120
    step = 0
    while time.monotonic() < deadline and step < 7:
        log = out / "flow.log"
        if log.exists():
            steps = [
                json.loads(ln[len("@event ") :]).get("step", 0)
                for ln in log.read_text().splitlines()
                if ln.startswith("@event ") and '"sync"' in ln
            ]
            step = max(steps, default=0)
        time.sleep(0.005)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err[-2000:]
    assert (
        "after the checkpoint of sync point"
        in (out / "flow.log").read_text() + (out / "mech.log").read_text()
    )
    p = subprocess.run(
        [sys.executable, "-m", "coupler_cli", str(case), "--resume", str(out)],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.returncode == 0, p.stderr[-3000:]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["resumed_from"] >= step - 2
    got = read(out)
    for key in ("u", "p_mech", "p"):
        np.testing.assert_array_equal(got[key], ref[key], err_msg=key)
