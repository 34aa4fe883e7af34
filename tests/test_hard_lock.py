"""The ``--out`` lock holds under a race (issue 13.4).

Two processes claim one results folder at the same instant, many times over, in the
issue's two patterns: no lock yet, and a stale lock of a dead run. The old
``claim_out_dir`` created the lock empty and wrote the pid after, and a claimer that
read the empty file took it for pid 0, a dead run, and took it over: both runs held
the lock in 3 and 199 of 300 trials. Here exactly one of the two may hold it in every
trial.
"""

import multiprocessing as mp
import os
import subprocess
import sys

import pytest

from coupler_cli import cli, supervisor
from mldpm_case import CaseError

TRIALS = 150


def _worker(out, barrier, results):
    supervisor._log.disabled = True  # the take-over notes
    lock = out / cli.LOCK_NAME
    while True:
        barrier.wait()  # start
        if (out / "stop").exists():
            return
        try:
            cli.claim_out_dir(out)
            got = True
        except CaseError:
            got = False
        barrier.wait()  # both have tried
        results.put(got)
        barrier.wait()  # the parent has counted
        if got:
            lock.unlink(missing_ok=True)
        barrier.wait()  # released


@pytest.mark.parametrize("pattern", ["no-lock", "stale-lock"])
def test_two_racing_runs_never_both_hold_the_lock(tmp_path, pattern):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    out = tmp_path / "out"
    out.mkdir()
    ctx = mp.get_context("fork")
    barrier, results = ctx.Barrier(3, timeout=30), ctx.Queue()
    workers = [ctx.Process(target=_worker, args=(out, barrier, results)) for _ in range(2)]
    for w in workers:
        w.start()
    both = none = 0
    try:
        for _ in range(TRIALS):
            if pattern == "stale-lock":
                (out / cli.LOCK_NAME).write_text(str(dead.pid))
            barrier.wait()
            barrier.wait()
            n = results.get(timeout=30) + results.get(timeout=30)
            both += n == 2
            none += n == 0
            barrier.wait()
            barrier.wait()
        (out / "stop").touch()
        barrier.wait()
    finally:
        for w in workers:
            w.join(10)
            if w.is_alive():
                w.kill()
    assert (both, none) == (0, 0), f"{both} trials with two holders, {none} with none"
    assert not [p for p in os.listdir(out) if p.endswith(".tmp")]


def test_a_lock_is_never_seen_without_its_pid(tmp_path, monkeypatch):
    """The lock appears with its content: a reader polling it never reads it empty."""
    out = tmp_path / "out"
    seen = []
    real_replace = os.replace

    def replace(src, dst):
        seen.append((out / cli.LOCK_NAME).exists())
        real_replace(src, dst)
        seen.append((out / cli.LOCK_NAME).read_text())

    monkeypatch.setattr(os, "replace", replace)
    lock = cli.claim_out_dir(out)
    assert seen == [False, str(os.getpid())]
    assert lock.read_text() == str(os.getpid())
