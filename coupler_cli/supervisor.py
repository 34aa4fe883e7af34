"""The process supervisor of ``mldpm-run``: the two solver children, their display,
the results folder's lock, and the watch loop.

- :class:`Child`: one solver process in its own session, dying with us
  (``PR_SET_PDEATHSIG``), its output in ``DIR/<role>.log``, its ``@progress`` /
  ``@event`` lines parsed (:mod:`ipc.progress`);
- :class:`Display`: one progress line for both;
- :func:`claim_out_dir`: the lock file naming our pid (a dead run's is taken over);
  :func:`clean_stale_fifo_dirs`, :func:`write_atomic`, :func:`restrict_umask`;
- :func:`watch`: wait for both; if one fails, stop the other (SIGTERM, then SIGKILL
  after :data:`GRACE`) and name the one that failed; on SIGINT/SIGTERM stop both
  (:class:`Interrupt`).
"""

from __future__ import annotations

import collections
import ctypes
import fcntl
import json
import logging
import os
import signal
import stat
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from ipc import progress as _progress
from ipc.channel import remove_fifo_dir
from ipc.errors import (
    EXIT_CHILD_FAILED,
    EXIT_INTERRUPT,
    EXIT_LOST_PEER,
    EXIT_NAMES,
    EXIT_OK,
    EXIT_PEER_ABORT,
    EXIT_TIMEOUT,
)
from mesh_gen.io import make_dirs
from mldpm_case import CaseError

#: seconds a child gets to end after SIGINT/SIGTERM before SIGKILL
GRACE = 5.0
#: seconds the survivor gets to notice its peer's death by itself before SIGTERM
SELF_EXIT = 2.0
FIFO_PREFIX = "mldpm-ipc-"
LOCK_NAME = ".mldpm-run.lock"
PR_SET_PDEATHSIG = 1


_log = logging.getLogger(__name__)


# ---------------------------------------------------------------------- children
def _pdeathsig():
    """preexec_fn: die with the parent (SIGTERM lets the child close its files)."""
    parent = int(os.environ.get("MLDPM_PARENT_PID", "0"))
    try:
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
    except OSError:
        pass
    if parent and os.getppid() != parent:  # the parent died before prctl took effect
        os._exit(EXIT_CHILD_FAILED)


class Child:
    """One solver process and the thread that reads its output."""

    def __init__(self, role: str, cmd: list[str], env: dict, log_path: Path):
        self.role = role
        self.cmd = cmd
        #: seen stopped (SIGSTOP) when its peer failed: the culprit of a timeout
        self.was_stopped = False
        self.log_path = log_path
        self.tail: collections.deque = collections.deque(maxlen=30)
        self.errors: list[str] = []
        self.progress: dict = {}
        self.sync: dict = {}
        self.summary: dict = {}
        self.error_event: dict = {}
        self.t_start = time.monotonic()
        self.t_end: float | None = None
        self._log = open(log_path, "w", buffering=1)
        self._log.write("$ " + " ".join(cmd) + "\n")
        self.proc = subprocess.Popen(
            cmd,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            env=env,
            preexec_fn=_pdeathsig,
            start_new_session=True,
            close_fds=True,
        )
        self._thread = threading.Thread(target=self._pump, name=f"pump-{role}", daemon=True)
        self._thread.start()

    def _pump(self) -> None:
        assert self.proc.stdout is not None
        for raw in iter(self.proc.stdout.readline, b""):
            line = raw.decode("utf-8", "replace").rstrip("\n")
            if line.startswith(_progress.PREFIX):
                try:
                    self.progress = json.loads(line[len(_progress.PREFIX) :])
                except ValueError:
                    pass
                continue
            if line.startswith(_progress.EVENT_PREFIX):
                try:
                    ev = json.loads(line[len(_progress.EVENT_PREFIX) :])
                except ValueError:
                    ev = {}
                kind = ev.get("event")
                if kind == "sync":
                    self.sync = ev
                elif kind == "summary":
                    self.summary = ev
                elif kind == "error":
                    self.error_event = ev
                self._log.write(line + "\n")
                continue
            self._log.write(line + "\n")
            self.tail.append(line)
        self.proc.stdout.close()

    def poll(self) -> int | None:
        rc = self.proc.poll()
        if rc is not None and self.t_end is None:
            self.t_end = time.monotonic()
        return rc

    def send_signal(self, sig: int) -> None:
        if self.proc.poll() is None:
            try:
                os.kill(self.proc.pid, sig)
            except ProcessLookupError:
                pass

    def stop(self, first: int = signal.SIGTERM, grace: float = GRACE) -> None:
        """Ask the child to end; SIGKILL it (and its group) after ``grace``."""
        self.send_signal(first)
        try:
            self.proc.wait(grace)
        except subprocess.TimeoutExpired:
            try:
                os.killpg(self.proc.pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                self.send_signal(signal.SIGKILL)
            self.proc.wait(5.0)
        self.poll()

    def close(self) -> None:
        self._thread.join(5.0)
        if self.proc.poll() is None:  # never leave a child behind
            self.stop(signal.SIGKILL, 1.0)
        try:
            self._log.close()
        except OSError:
            pass

    def last_error(self, n: int = 8) -> str:
        if self.error_event.get("error"):
            return str(self.error_event["error"])
        lines = [ln for ln in self.tail if ln.strip()]
        mpi = mpi_rank_failure(lines)
        if mpi:
            return mpi
        for i in range(len(lines) - 1, -1, -1):
            if lines[i].startswith("error:") or "Traceback" in lines[i]:
                return "\n".join(lines[i:][-n:])
        return "\n".join(lines[-n:]) if lines else "(no output)"

    @property
    def wall(self) -> float:
        return (self.t_end or time.monotonic()) - self.t_start


def mpi_rank_failure(lines: list[str]) -> str | None:
    """mpiexec's (MPICH hydra's) report of an MPI rank that died, as one line naming its
    pid and how it ended; None if ``lines`` hold no such report."""
    if not any("BAD TERMINATION OF ONE OF YOUR APPLICATION PROCESSES" in ln for ln in lines):
        return None

    def field(key: str) -> str | None:
        for ln in lines:
            if key in ln:
                return ln.split(key, 1)[1].strip()
        return None

    pid = (field("=   PID ") or "?").split()[0]
    how = field("EXIT STRING:") or f"exit code {field('EXIT CODE:') or '?'}"
    return (
        f"an MPI rank of the mechanics (pid {pid}) ended: {how}; mpiexec ended the "
        "other ranks (its report is in mech.log)"
    )


def _describe_rc(rc: int | None) -> str:
    if rc is None:
        return "still running or stopped"
    if rc < 0:
        try:
            return f"killed by {signal.Signals(-rc).name}"
        except ValueError:
            return f"killed by signal {-rc}"
    return f"exit code {rc} ({EXIT_NAMES.get(rc, 'error')})"


# ---------------------------------------------------------------------- display
class Display:
    """One status line for both children (\\r-updated on a terminal)."""

    def __init__(self, n_steps: int, stream=None):
        self.n_steps = n_steps
        self.stream = stream or sys.stderr
        self.tty = self.stream.isatty()
        self.t0 = time.monotonic()
        self._last = 0.0
        self._width = 0

    def line(self, children: list[Child]) -> str:
        parts, fracs = [], []
        steps = [c.sync.get("step", 0) for c in children]
        parts.append(f"sync {min(steps) if steps else 0}/{self.n_steps}")
        iters = [c.sync["iterations"] for c in children if "iterations" in c.sync]
        if iters:  # implicit coupling: passes the last window took
            parts.append(f"it {max(iters)}")
        for c in children:
            p = c.progress
            s = f"{c.role}:"
            if p.get("t") is not None:
                s += f" t={p['t']:.3g}s"
            if p.get("step") is not None:  # the solver's own (sub)steps, never sync points
                s += f" steps={p['step']}"
            frac = p.get("frac")
            if c.sync.get("step") is not None and self.n_steps:
                frac = max(frac or 0.0, c.sync["step"] / self.n_steps)
            if frac is not None:
                s += f" {100 * frac:.0f}%"
                fracs.append(frac)
            parts.append(s)
        el = time.monotonic() - self.t0
        if fracs and min(fracs) > 0:
            f = min(fracs)
            parts.append(f"ETA {_progress._fmt_dt(el * (1 - f) / f)}")
        parts.append(f"[{_progress._fmt_dt(el)}]")
        return " | ".join(parts)

    def update(self, children: list[Child], force: bool = False) -> None:
        now = time.monotonic()
        every = 0.5 if self.tty else 5.0
        if not force and now - self._last < every:
            return
        self._last = now
        text = self.line(children)
        if self.tty:
            pad = max(0, self._width - len(text))
            self.stream.write("\r" + text + " " * pad)
            self._width = len(text)
        else:
            self.stream.write(text + "\n")
        self.stream.flush()

    def done(self) -> None:
        if self.tty and self._width:
            self.stream.write("\n")
            self.stream.flush()


# ---------------------------------------------------------------------- run dirs
def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to a private file beside ``path``, then rename it onto ``path``: a
    reader (or a full disk, issue 13.5) never leaves ``path`` empty or half written."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "w") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def restrict_umask() -> int:
    """Never make world-writable files (issue 13.10: with umask 000 the results, the
    run folder and the mesh cache were): add o-w to the umask of this process and
    so of the solvers it starts; returns the previous umask."""
    old = os.umask(0o022)
    os.umask(old | 0o002)
    return old


def claim_out_dir(out: Path) -> Path:
    """Create ``out`` and lock it; a lock left by a dead run is taken over.

    The lock is a file naming the owner's pid. Claimers of one folder take turns
    (``flock`` on the folder, held for the few system calls of the check), so that two
    runs cannot both see "no lock" or both take over one stale lock; the pid is written
    to a private file that is then renamed onto the lock, so a reader never finds the
    lock without its pid (issue 13.4: read as pid 0, a dead run, it was taken twice).
    """
    make_dirs(out)
    lock = out / LOCK_NAME
    tmp = out / f"{LOCK_NAME}.{os.getpid()}.tmp"
    guard = os.open(out, os.O_RDONLY | os.O_DIRECTORY)
    try:
        fcntl.flock(guard, fcntl.LOCK_EX)
        try:
            text = lock.read_text().strip()
        except FileNotFoundError:
            text = None
        except OSError:
            text = ""
        if text is not None:
            try:
                pid = int(text or "0")
            except ValueError:
                pid = 0
            if pid and pid != os.getpid() and _pid_alive(pid):
                raise CaseError(
                    f"{out}: another mldpm-run (pid {pid}) is writing there; wait for it or "
                    "choose another --out"
                )
            _log.warning(f"note: {out}: taking over a stale lock left by a dead run (pid {pid})")
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        with os.fdopen(fd, "w") as f:
            f.write(str(os.getpid()))
        os.replace(tmp, lock)
    finally:
        os.close(guard)  # releases the flock
        tmp.unlink(missing_ok=True)
    return lock


def clean_stale_fifo_dirs(parent: str | None = None) -> int:
    """Remove FIFO directories of runs whose orchestrator is dead; return how many."""
    parent = parent or tempfile.gettempdir()
    n = 0
    try:
        entries = list(Path(parent).glob(FIFO_PREFIX + "*"))
    except OSError:
        return 0
    for d in entries:
        owner = d / "owner.pid"
        try:
            st = d.lstat()  # a symlink planted by another user is never followed
            if not stat.S_ISDIR(st.st_mode) or st.st_uid != os.getuid():
                continue
            pid = int(owner.read_text().strip())
        except (OSError, ValueError):
            # no owner file: old enough to be stale?
            try:
                if time.time() - d.lstat().st_mtime < 3600:
                    continue
            except OSError:
                continue
            pid = 0
        if pid and _pid_alive(pid):
            continue
        remove_fifo_dir(d, also=("owner.pid",))
        n += 1
    return n


# ---------------------------------------------------------------------- signals
class Interrupt:
    """SIGINT/SIGTERM to the orchestrator: remember, forward, do not raise."""

    def __init__(self):
        self.signum: int | None = None
        self._old = {}

    def __enter__(self):
        for s in (signal.SIGINT, signal.SIGTERM):
            try:
                self._old[s] = signal.signal(s, self._handler)
            except ValueError:
                pass
        return self

    def _handler(self, signum, frame):
        if self.signum is None:
            self.signum = signum

    def __exit__(self, *exc):
        for s, h in self._old.items():
            signal.signal(s, h)


# ---------------------------------------------------------------------- watch
def watch(children: list[Child], plan, intr: Interrupt, display_stream) -> int:
    disp = Display(plan.schedule.n_steps, display_stream)
    failed: Child | None = None
    interrupted_at: float | None = None
    done_at: float | None = None
    while True:
        time.sleep(0.1)
        rcs = {c.role: c.poll() for c in children}
        disp.update(children)
        if intr.signum is not None and interrupted_at is None:
            interrupted_at = time.monotonic()
            disp.done()
            _log.info(
                f"mldpm-run: {signal.Signals(intr.signum).name} received, stopping "
                + " and ".join(c.role for c in children if c.poll() is None)
            )
            # with checkpoints on, SIGTERM: each solver ends its window and checkpoints
            # it (ipc.runner.StopRequest); else SIGINT stops them at once
            stop_sig = signal.SIGTERM if plan.schedule.checkpoint_every else signal.SIGINT
            for c in children:
                c.send_signal(stop_sig)
        if all(rc is not None for rc in rcs.values()):
            break
        if interrupted_at is not None:
            if time.monotonic() - interrupted_at > GRACE:
                for c in children:
                    if c.poll() is None:
                        c.stop(signal.SIGTERM, 2.0)
            continue
        bad = [c for c in children if c.poll() not in (None, 0)]
        if bad and failed is None:
            for c in children:  # a peer that timed out waiting for a stopped solver
                if c.poll() is None and _is_stopped(c.proc.pid):
                    c.was_stopped = True
                    _log.info(
                        f"mldpm-run: the {c.role} solver is stopped (SIGSTOP?): it sent "
                        "nothing, so its peer timed out"
                    )
                    bad = [c, *bad]
            failed = _culprit(bad)
            disp.done()
            # the survivor usually sees the EOF itself and ends with its own report
            end = time.monotonic() + SELF_EXIT
            while time.monotonic() < end and any(c.poll() is None for c in children):
                time.sleep(0.05)
            for c in children:
                if c.poll() is None:
                    _log.info(
                        f"mldpm-run: {failed.role} failed ({_describe_rc(failed.proc.returncode)}); "
                        f"stopping {c.role}"
                    )
                    c.stop(signal.SIGTERM, GRACE)
            continue
        if any(rc == 0 for rc in rcs.values()):
            # one side finished cleanly; the other must follow soon (it got "final")
            done_at = done_at or time.monotonic()
            if time.monotonic() - done_at > plan.schedule.timeouts.io + GRACE:
                for c in children:
                    if c.poll() is None:
                        _log.info(
                            f"mldpm-run: {c.role} did not end after its peer finished; stopping it"
                        )
                        c.stop(signal.SIGTERM, GRACE)
    disp.update(children, force=True)
    disp.done()
    for c in children:
        c._thread.join(2.0)
    rcs = {c.role: c.proc.returncode for c in children}
    if interrupted_at is not None:
        _log.info(
            "mldpm-run: interrupted; "
            + ", ".join(f"{r} {_describe_rc(rc)}" for r, rc in rcs.items())
        )
        return EXIT_INTERRUPT
    bad = [c for c in children if c.proc.returncode != 0]
    if not bad:
        return EXIT_OK
    # judged on all exits: the first one seen may be a peer reporting the culprit's abort
    failed = _culprit(bad)
    _log.error(
        f"mldpm-run: the {failed.role} solver failed ({_describe_rc(failed.proc.returncode)}); "
        f"its last error:\n  " + failed.last_error().replace("\n", "\n  ")
    )
    for c in children:
        if c is not failed:
            said = ""
            if c.proc.returncode == EXIT_TIMEOUT:  # its words say what the culprit did
                said = ": " + c.last_error().splitlines()[-1].removeprefix("error: ")
            _log.info(f"mldpm-run: {c.role}: {_describe_rc(c.proc.returncode)}{said}")
    rc = failed.proc.returncode
    return rc if 0 < rc < 128 else EXIT_CHILD_FAILED


def _culprit(bad: list[Child]) -> Child:
    """Of the children that failed, the one that caused it: one that was stopped
    (SIGSTOP) while its peer timed out waiting, else one killed by a signal or
    failing on its own, rather than one reporting its lost or aborting peer."""

    def rank(c: Child):
        rc = c.proc.returncode
        secondary = rc in (
            EXIT_LOST_PEER,
            EXIT_PEER_ABORT,
            EXIT_INTERRUPT,
            -signal.SIGTERM,
            EXIT_TIMEOUT,
        )
        return (not c.was_stopped, secondary, c.t_end or 0.0)

    return sorted(bad, key=rank)[0]


def _is_stopped(pid: int) -> bool:
    """Whether a process is stopped (SIGSTOP / SIGTSTP): state T in /proc/PID/stat."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat[stat.rindex(")") + 2 :].startswith(("T", "t"))
