"""``mldpm-run CASE [--out DIR] [--sweep]``: validate, mesh, launch, watch, collect.

What a run does, in order (issue 5, DESIGN.md "Data flow"):

1. read the case and validate *every* section before anything starts:
   ``[case]`` and ``[sweep]`` here, ``[coupling]`` by :class:`ipc.schedule.Schedule`,
   ``[mesh]``, ``[mech]``, ``[flow]`` by each package's ``validate_case``;
2. build or reuse the mesh (``mesh_gen.cache.mesh_for_case``, cached by content hash);
3. make a private FIFO directory (0700, FIFOs 0600) and claim ``DIR``
   (a lock file naming our pid; a lock left by a dead run is taken over);
4. launch ``python -m mech_solver CASE --mesh MESH --out DIR --coupled FIFO_DIR``
   and the same for ``flow_solver`` as real subprocesses, each in its own
   session, dying with us (``PR_SET_PDEATHSIG``), their output going to
   ``DIR/mech.log`` and ``DIR/flow.log``;
5. show one progress line for both (coupling step, times, ETA) from the
   children's ``@progress`` / ``@event`` lines (:mod:`ipc.progress`);
6. if one child fails, stop the other (SIGTERM, then SIGKILL after a grace
   period) and exit non-zero naming the one that failed and its last error
   lines; on Ctrl-C (SIGINT/SIGTERM to us) stop both cleanly;
7. in every case remove the FIFOs and write ``DIR/summary.json`` (mesh hash,
   package version, git commit, counts, wall times, exit codes, the share of
   each process's wall time spent waiting at sync points).

Exit codes: 0 ok; :data:`ipc.errors.EXIT_CASE` for a bad case; the failing
child's own code (4 handshake, 5 lost peer, 6 protocol, 7 timeout, 1 solver
error) when it exited with one, :data:`ipc.errors.EXIT_CHILD_FAILED` when it
was killed by a signal; 130 on interrupt.
"""

from __future__ import annotations

import collections
import ctypes
import difflib
import fcntl
import importlib
import json
import os
import signal
import stat
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import click

from ipc import progress as _progress
from ipc.channel import make_fifo_dir, remove_fifo_dir
from ipc.errors import (
    EXIT_CASE,
    EXIT_CHILD_FAILED,
    EXIT_FAILED,
    EXIT_INTERRUPT,
    EXIT_LOST_PEER,
    EXIT_NAMES,
    EXIT_OK,
    EXIT_PEER_ABORT,
    EXIT_TIMEOUT,
)
from ipc.schedule import Schedule
from ipc.version import git_commit, package_version
from mesh_gen.io import make_dirs
from mldpm_case import ORDER, Case, CaseConfig, CaseError, read_config, read_sweep, registered
from mldpm_case.config import read_common

from . import post as _post

ROLES = ("mech", "flow")
DEFAULT_MODULES = {"mech": "mech_solver", "flow": "flow_solver"}
#: seconds a child gets to end after SIGINT/SIGTERM before SIGKILL
GRACE = 5.0
#: seconds the survivor gets to notice its peer's death by itself before SIGTERM
SELF_EXIT = 2.0
FIFO_PREFIX = "mldpm-ipc-"
LOCK_NAME = ".mldpm-run.lock"
PR_SET_PDEATHSIG = 1
_REPO = Path(__file__).resolve().parent.parent


def _say(msg: str) -> None:
    click.echo(msg, err=True)


# ---------------------------------------------------------------------- validation
@dataclass
class Plan:
    """Everything decided before launching."""

    #: the case, read and checked (the typed configuration)
    case: CaseConfig
    mode: str
    schedule: Schedule
    modules: dict
    name: str
    notes: list = field(default_factory=list)


def read_case_section(case: Case | CaseConfig) -> tuple[str, str]:
    """``[case]``: name and mode."""
    common = case if isinstance(case, CaseConfig) else read_common(case)
    if isinstance(common, CaseConfig):
        return common.name, common.mode
    return common["name"], common["mode"]


def _launch_module(name: str) -> None:
    """Import a non-default solver module named on the command line (a test double), so
    that the section reader it registers, if any, takes part in the validation."""
    if name not in DEFAULT_MODULES.values():
        importlib.import_module(name)


def validate(case: Case | CaseConfig, modules: dict) -> Plan:
    """Validate every section of the case; raise CaseError before any work.

    Each section is read by the reader its package registered (imported above:
    ``mesh_gen.params``, ``mech_solver.settings``, ``flow_solver.case``,
    ``ipc.schedule``, ``coupler_cli.post``); a role launched with another module
    (``--mech-module``) leaves its section to that module."""
    # the section readers register themselves on import (plain imports, no probing)
    import flow_solver.case  # noqa: F401
    import mech_solver.settings  # noqa: F401
    import mesh_gen.params  # noqa: F401

    doc = case if isinstance(case, Case) else Case.from_text(case.text, case.path)
    common = read_common(doc)
    mode = common["mode"]
    roles = ROLES if mode == "two-way" else (mode,)
    for role in ROLES:
        _launch_module(modules[role])
    ours = [r for r in ROLES if modules[r] == DEFAULT_MODULES[r] and
            (r in roles or doc.has(r))]
    sections = ("coupling", "sweep", "mesh", *ours, "post",
                *(n for n in registered() if n not in ORDER))
    if not doc.has("mesh") and any(modules[r] == DEFAULT_MODULES[r] for r in roles):
        raise CaseError(f"{doc.path}: missing section [mesh]; the solvers need a mesh: add "
                        "[mesh] (geometry = ... or deck = ...; see docs/case-mesh.md)")
    for role in ours:
        if role in roles and not doc.has(role):
            raise CaseError(f"{doc.path}: missing section [{role}]; add it (see "
                            "docs/case-format.md)")
    cfg = read_config(doc, sections)
    if cfg.coupling is None:
        raise CaseError(f"{doc.path}: missing section [coupling]; add it (see "
                        "docs/case-format.md)")
    return Plan(cfg, mode, cfg.coupling, modules, cfg.name, [])


#: measured on the shipped prisms: tets per node (4.8), facets per tet (12), the explicit
#: step as a fraction of d_min / c_p (0.85-1.03 with the default safety factor 0.8), and
#: the facet loop's throughput with 2 threads [facet updates / s] (benchmarks/mech_kernel.py)
_TETS_PER_NODE, _FACETS_PER_TET, _DT_PER_DMIN_OVER_CP, _FACET_RATE = 4.8, 12, 0.9, 3.0e7
#: passes per window of the implicit scheme on the shipped Terzaghi cases (2.5)
_IMPLICIT_PASSES = 2.5


def check_plan(plan: Plan) -> list[str]:
    """``mldpm-run --check``: what a run would do and roughly cost (nothing is run)."""
    from mesh_gen.params import (
        MESH_BYTES_PER_NODE,
        RUN_MEMORY_FACTOR,
        MeshParams,
        estimated_nodes,
        machine_memory,
    )

    case, sched = plan.case, plan.schedule
    lines = [f"case {plan.name!r}: {plan.mode}; {sched.describe()}"]
    if not case.has("mesh"):
        return lines
    params = case.mesh
    if not isinstance(params, MeshParams):
        lines.append("mesh: from the deck (sizes as the deck's)")
        return lines
    nodes = estimated_nodes(params)
    tets = _TETS_PER_NODE * nodes
    facets = _FACETS_PER_TET * tets
    need = nodes * MESH_BYTES_PER_NODE * RUN_MEMORY_FACTOR
    have = machine_memory()
    lines.append(f"mesh (estimate, +-20 %): about {nodes:.3g} particles, {tets:.3g} tets, "
                 f"{facets:.3g} facets; memory about {need / 1e9:.2g} GB of "
                 f"{have / 1e9:.3g} GB")
    if plan.mode in ("two-way", "mech") and case.has("mech"):
        ms = case.mech
        mat = ms.material
        c_p = (mat.E0 * max(1.0, mat.k_d, mat.H_c0, mat.H_c1) / mat.rho_s) ** 0.5
        dt = ms.time.dt or (ms.time.safety_factor / 0.8) * _DT_PER_DMIN_OVER_CP * \
            params.d_min * ms.time.mass_scale ** 0.5 / c_p
        steps = sched.t_sim / dt
        passes = _IMPLICIT_PASSES if sched.scheme == "implicit" else 1.0
        wall = steps * facets * passes / _FACET_RATE
        lines.append(f"mechanics (estimate, +-50 %): dt about {dt:.3g} s, {steps:.3g} explicit "
                     f"steps{f' x {passes:g} passes per window' if passes > 1 else ''}, "
                     f"about {wall:.3g} s of facet loop at {_FACET_RATE:.2g} facet updates/s")
    return lines


# ---------------------------------------------------------------------- mesh
def _mesh(case: CaseConfig, out: Path) -> tuple[Path | None, str, dict]:
    """(mesh path, mesh hash, counts); (None, "", {}) when the case has no [mesh]."""
    if not case.has("mesh"):
        return None, "", {}
    from mesh_gen.cache import mesh_for_case

    mesh, path = mesh_for_case(case)
    counts = dict(getattr(mesh, "counts", {}) or {})
    return Path(path), str(getattr(mesh, "fingerprint", "")), counts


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
            cmd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
            env=env, preexec_fn=_pdeathsig, start_new_session=True, close_fds=True,
        )
        self._thread = threading.Thread(target=self._pump, name=f"pump-{role}", daemon=True)
        self._thread.start()

    def _pump(self) -> None:
        assert self.proc.stdout is not None
        for raw in iter(self.proc.stdout.readline, b""):
            line = raw.decode("utf-8", "replace").rstrip("\n")
            if line.startswith(_progress.PREFIX):
                try:
                    self.progress = json.loads(line[len(_progress.PREFIX):])
                except ValueError:
                    pass
                continue
            if line.startswith(_progress.EVENT_PREFIX):
                try:
                    ev = json.loads(line[len(_progress.EVENT_PREFIX):])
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
        for i in range(len(lines) - 1, -1, -1):
            if lines[i].startswith("error:") or "Traceback" in lines[i]:
                return "\n".join(lines[i:][-n:])
        return "\n".join(lines[-n:]) if lines else "(no output)"

    @property
    def wall(self) -> float:
        return (self.t_end or time.monotonic()) - self.t_start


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
            _say(f"note: {out}: taking over a stale lock left by a dead run (pid {pid})")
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


# ---------------------------------------------------------------------- one run
class _Interrupt:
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


def resume_point(case: CaseConfig, out: Path) -> int:
    """The sync point ``mldpm-run --resume`` restarts ``out`` from; CaseError if it cannot.

    The run folder's ``case.toml`` must be the case given now, line for line (a
    changed case is refused with the changed lines), and both solvers must have a
    complete checkpoint of one sync point (:func:`ipc.checkpoint.latest_common`)."""
    from ipc import checkpoint

    old_file = out / "case.toml"
    if not old_file.exists():
        raise CaseError(f"--resume {out}: no case.toml there, so it is not a run folder of "
                        "mldpm-run; give the folder the run wrote")
    old = old_file.read_text()
    new = case.text
    if old != new:
        diff = [ln for ln in difflib.unified_diff(old.splitlines(), new.splitlines(),
                                                  "checkpointed", "now", n=0, lineterm="")
                if ln[:1] in "+-" and ln[:3] not in ("---", "+++")]
        raise CaseError(f"--resume {out}: the case changed since the checkpoint, refusing to "
                        "resume (run it into a new --out folder instead); changed lines:\n  "
                        + "\n  ".join(diff[:20]))
    k = checkpoint.latest_common(out / "checkpoint")
    if k is None:
        raise CaseError(f"--resume {out}: no complete checkpoint of both solvers in "
                        f"{out / 'checkpoint'}; a run writes them with [coupling] "
                        "checkpoint_every = N")
    return k


def run_case(case: Case | CaseConfig, out: Path, modules: dict | None = None, extra_pythonpath=(),
             display_stream=None, resume: bool = False) -> int:
    """Run one (already loaded) case into ``out``; return the exit code.

    With ``resume`` continue the run in ``out`` from its last common checkpoint."""
    modules = {**DEFAULT_MODULES, **(modules or {})}
    t0 = time.monotonic()
    try:
        plan = validate(case, modules)
        case = plan.case
    except CaseError as exc:
        _say(f"error: {exc}")
        return EXIT_CASE
    for note in plan.notes:
        _say(f"note: {note}")
    out = Path(out)
    try:
        lock = claim_out_dir(out)
    except CaseError as exc:
        _say(f"error: {exc}")
        return EXIT_CASE
    except OSError as exc:  # a full disk, a folder we may not write
        _say(f"error: {out}: cannot make or lock the results folder: {exc.strerror or exc}")
        return EXIT_FAILED
    summary: dict = {
        "case": plan.name, "case_path": case.path, "mode": plan.mode,
        "scheme": plan.schedule.scheme, "n_sync": plan.schedule.n_steps,
        "t_sim": plan.schedule.t_sim, "k_time": plan.schedule.k_time,
        "package_version": package_version(), "git_commit": git_commit(),
        "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }
    fifo_dir: Path | None = None
    children: list[Child] = []
    # not "ok" until the watch says so: any way out before it is a failure in the summary
    code = EXIT_FAILED
    resume_from = None
    try:
        if resume:
            resume_from = resume_point(case, out)
            summary["resumed_from"] = resume_from
            _say(f"mldpm-run: resuming {out} from the checkpoint of sync point {resume_from} "
                 f"(t = {plan.schedule.time(resume_from):g} s)")
        (out / "case.toml").write_text(case.text)
        clean_stale_fifo_dirs()
        _say(f"mldpm-run: case {plan.name!r} ({plan.mode}); {plan.schedule.describe()}")
        mesh_path, mesh_hash, counts = _mesh(case, out)
        summary.update(mesh_path=str(mesh_path) if mesh_path else None, mesh_hash=mesh_hash,
                       counts=counts)
        if mesh_path:
            _say(f"mesh: {mesh_path} (hash {mesh_hash[:16]}), counts {counts}")
        roles = ROLES if plan.mode == "two-way" else (plan.mode,)
        if plan.mode == "two-way":
            fifo_dir = make_fifo_dir(prefix=FIFO_PREFIX)
            (fifo_dir / "owner.pid").write_text(str(os.getpid()))
        env = dict(os.environ)
        pp = [str(_REPO), *map(str, extra_pythonpath)]
        if env.get("PYTHONPATH"):
            pp.append(env["PYTHONPATH"])
        env.update(PYTHONPATH=os.pathsep.join(pp), PYTHONUNBUFFERED="1",
                   OPENBLAS_NUM_THREADS="1", MLDPM_PARENT_PID=str(os.getpid()))
        env[_progress.ENV] = "json"
        case_file = Path(case.path).resolve() if case.path != "<string>" else out / "case.toml"
        with _Interrupt() as intr:
            for role in roles:
                cmd = [sys.executable, "-m", modules[role], str(case_file), "--out", str(out)]
                if mesh_path:
                    cmd += ["--mesh", str(mesh_path)]
                if fifo_dir:
                    cmd += ["--coupled", str(fifo_dir)]
                if resume_from is not None:
                    cmd += ["--resume-from", str(resume_from)]
                children.append(Child(role, cmd, env, out / f"{role}.log"))
            code = _watch(children, plan, intr, display_stream)
    except CaseError as exc:  # found while meshing
        code, summary["error"] = EXIT_CASE, str(exc)
    except MemoryError:
        summary["error"] = ("out of memory before the solvers started (while meshing); lower "
                            "[mesh] size or raise [mesh.aggregates] d_min")
    except OSError as exc:  # a full disk, a folder we may not write
        summary["error"] = f"{exc.strerror or exc} ({exc.filename or out})"
    except KeyboardInterrupt:
        code, summary["error"] = EXIT_INTERRUPT, "interrupted before the solvers started"
    except BaseException as exc:  # a bug: the summary says so, the traceback follows
        summary["error"] = f"{type(exc).__name__}: {exc}"
        raise
    finally:
        if summary.get("error"):
            _say(f"error: {summary['error']}")
        for c in children:
            c.close()
        if fifo_dir is not None:
            remove_fifo_dir(fifo_dir, also=("owner.pid",))
        summary["exit_code"] = code
        summary["status"] = EXIT_NAMES.get(code, "error")
        summary["wall"] = time.monotonic() - t0
        summary["processes"] = {
            c.role: {"exit_code": c.proc.returncode, "pid": c.proc.pid, "wall": c.wall,
                     "loop_wall": c.summary.get("wall"), "wait": c.summary.get("wait"),
                     "wait_share": c.summary.get("wait_share"),
                     "steps": c.summary.get("steps"), "bytes_sent": c.summary.get("bytes_sent"),
                     "coupling": c.summary.get("coupling"),
                     "checkpoints": c.summary.get("checkpoints"),
                     "log": str(c.log_path.name), "command": c.cmd}
            for c in children
        }
        # share of each coupling loop's wall time spent blocked at sync points
        summary["wait_share"] = {c.role: c.summary.get("wait_share") for c in children
                                 if c.summary.get("wait_share") is not None}
        try:
            write_atomic(out / "summary.json", json.dumps(summary, indent=2, default=str) + "\n")
        except OSError as exc:  # a full disk: say so; a previous summary stays whole
            _say(f"error: cannot write {out / 'summary.json'}: {exc.strerror or exc}")
        lock.unlink(missing_ok=True)
    shares = [f"{c.role} {100 * c.summary['wait_share']:.1f}% "
              f"({c.summary.get('wait', 0.0):.2f} of {c.summary.get('wall', 0.0):.2f} s)"
              for c in children if c.summary.get("wait_share") is not None]
    if shares and plan.mode == "two-way":
        _say("time waiting at sync points: " + ", ".join(shares))
    if code == EXIT_OK and case.has("post"):
        try:
            for p in _post.run(case, out):
                _say(f"post: {p}")
        except Exception as exc:  # a failed plot must not hide a finished run
            _say(f"post: failed ({type(exc).__name__}: {exc}); the run's results are intact; "
                 f"retry with: mldpm-post {out}")
    _say(f"mldpm-run: {summary['status']} (exit {code}) in {summary['wall']:.1f} s; results in {out}")
    return code


def _watch(children: list[Child], plan: Plan, intr: _Interrupt, display_stream) -> int:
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
            _say(f"mldpm-run: {signal.Signals(intr.signum).name} received, stopping "
                 + " and ".join(c.role for c in children if c.poll() is None))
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
                    _say(f"mldpm-run: the {c.role} solver is stopped (SIGSTOP?): it sent "
                         "nothing, so its peer timed out")
                    bad = [c, *bad]
            failed = _culprit(bad)
            disp.done()
            # the survivor usually sees the EOF itself and ends with its own report
            end = time.monotonic() + SELF_EXIT
            while time.monotonic() < end and any(c.poll() is None for c in children):
                time.sleep(0.05)
            for c in children:
                if c.poll() is None:
                    _say(f"mldpm-run: {failed.role} failed ({_describe_rc(failed.proc.returncode)}); "
                         f"stopping {c.role}")
                    c.stop(signal.SIGTERM, GRACE)
            continue
        if any(rc == 0 for rc in rcs.values()):
            # one side finished cleanly; the other must follow soon (it got "final")
            done_at = done_at or time.monotonic()
            if time.monotonic() - done_at > plan.schedule.timeouts.io + GRACE:
                for c in children:
                    if c.poll() is None:
                        _say(f"mldpm-run: {c.role} did not end after its peer finished; stopping it")
                        c.stop(signal.SIGTERM, GRACE)
    disp.update(children, force=True)
    disp.done()
    for c in children:
        c._thread.join(2.0)
    rcs = {c.role: c.proc.returncode for c in children}
    if interrupted_at is not None:
        _say("mldpm-run: interrupted; " + ", ".join(
            f"{r} {_describe_rc(rc)}" for r, rc in rcs.items()))
        return EXIT_INTERRUPT
    bad = [c for c in children if c.proc.returncode != 0]
    if not bad:
        return EXIT_OK
    # judged on all exits: the first one seen may be a peer reporting the culprit's abort
    failed = _culprit(bad)
    _say(f"mldpm-run: the {failed.role} solver failed ({_describe_rc(failed.proc.returncode)}); "
         f"its last error:\n  " + failed.last_error().replace("\n", "\n  "))
    for c in children:
        if c is not failed:
            said = ""
            if c.proc.returncode == EXIT_TIMEOUT:  # its words say what the culprit did
                said = ": " + c.last_error().splitlines()[-1].removeprefix("error: ")
            _say(f"mldpm-run: {c.role}: {_describe_rc(c.proc.returncode)}{said}")
    rc = failed.proc.returncode
    return rc if 0 < rc < 128 else EXIT_CHILD_FAILED


def _culprit(bad: list[Child]) -> Child:
    """Of the children that failed, the one that caused it: one that was stopped
    (SIGSTOP) while its peer timed out waiting, else one killed by a signal or
    failing on its own, rather than one reporting its lost or aborting peer."""
    def rank(c: Child):
        rc = c.proc.returncode
        secondary = rc in (EXIT_LOST_PEER, EXIT_PEER_ABORT, EXIT_INTERRUPT, -signal.SIGTERM,
                           EXIT_TIMEOUT)
        return (not c.was_stopped, secondary, c.t_end or 0.0)
    return sorted(bad, key=rank)[0]


def _is_stopped(pid: int) -> bool:
    """Whether a process is stopped (SIGSTOP / SIGTSTP): state T in /proc/PID/stat."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat[stat.rindex(")") + 2:].startswith(("T", "t"))


# ---------------------------------------------------------------------- sweep
def sweep_variants(case: Case | CaseConfig) -> list[tuple[dict, Case]]:
    """[(values, variant document)] of the case's ``[sweep]`` table
    (:func:`mldpm_case.read_sweep`)."""
    doc = case if isinstance(case, Case) else Case.from_text(case.text, case.path)
    return [(dict(v.values), Case.from_text(v.text, doc.path))
            for v in read_sweep(doc).variants]


def _variant_name(values: dict) -> str:
    s = ",".join(f"{k}={v}" for k, v in values.items())
    return "".join(c if c.isalnum() or c in "._=,-+" else "_" for c in s)


def run_sweep(case: Case, out: Path, modules: dict | None = None, extra_pythonpath=()) -> int:
    try:
        read_common(case)
        variants = sweep_variants(case)
    except CaseError as exc:
        _say(f"error: {exc}")
        return EXIT_CASE
    out.mkdir(parents=True, exist_ok=True)
    # validate all variants before running any
    cases = []
    for values, variant in variants:
        sub = out / _variant_name(values)
        sub.mkdir(parents=True, exist_ok=True)
        text = variant.text
        path = sub / "case.toml"
        path.write_text(text)
        try:
            vcase = validate(Case.from_text(text, str(path)),
                             {**DEFAULT_MODULES, **(modules or {})}).case
        except CaseError as exc:
            _say(f"error: variant {values}: {exc}")
            return EXIT_CASE
        cases.append((values, sub, vcase))
    _say(f"mldpm-run: sweep of {len(cases)} variants into {out}")
    # the sweep's own case, for mldpm-post (also after a partial sweep)
    (out / "sweep_case.toml").write_text(case.text)
    results, worst = [], EXIT_OK
    for i, (values, sub, vcase) in enumerate(cases):
        _say(f"--- variant {i + 1}/{len(cases)}: {values}")
        code = run_case(vcase, sub, modules, extra_pythonpath)
        results.append({"values": values, "dir": sub.name, "exit_code": code})
        (out / "sweep.json").write_text(json.dumps(results, indent=2) + "\n")
        if code == EXIT_INTERRUPT:
            return code
        worst = worst or code
    done = [r for r in results if r["exit_code"] == EXIT_OK]
    if done and case.has("post"):
        if len(done) < len(results):
            _say(f"post: {len(results) - len(done)} of {len(results)} variants failed; "
                 "post-processing the others")
        try:
            for p in _post.run_sweep(case, out, done):
                _say(f"post: {p}")
        except Exception as exc:  # a failed plot must not hide finished runs
            _say(f"post: failed ({type(exc).__name__}: {exc}); the runs' results are intact; "
                 f"retry with: mldpm-post {out}")
    return worst


# ---------------------------------------------------------------------- CLI
@click.command(context_settings={"help_option_names": ["-h", "--help"]})
@click.argument("case_file", metavar="CASE", type=click.Path(dir_okay=False))
@click.option("--out", "out", type=click.Path(file_okay=False), default=None,
              help="Results folder (default: results/<case name>).")
@click.option("--sweep", is_flag=True, help="Run every variant of the case's [sweep] table.")
@click.option("--mech-module", default=DEFAULT_MODULES["mech"], hidden=True)
@click.option("--flow-module", default=DEFAULT_MODULES["flow"], hidden=True)
@click.option("--pythonpath", multiple=True, hidden=True)
@click.option("--resume", "resume_dir", type=click.Path(file_okay=False), default=None,
              help="Continue the run in this folder from its last checkpoint "
                   "([coupling] checkpoint_every).")
@click.option("--check", "check_only", is_flag=True,
              help="Validate everything and print the plan and its estimated size and cost; "
                   "run nothing (exit code as a run that would fail: 3 for a bad case).")
def main(case_file, out, sweep, mech_module, flow_module, pythonpath, resume_dir, check_only):
    """Run a coupled (or one-way) M-LDPM case: validate, mesh, launch both solvers."""
    for p in pythonpath:
        if p not in sys.path:
            sys.path.insert(0, p)
    restrict_umask()
    try:
        case = Case.load(case_file)
    except CaseError as exc:
        _say(f"error: {exc}")
        sys.exit(EXIT_CASE)
    if check_only:
        modules = {"mech": mech_module, "flow": flow_module}
        try:
            variants = sweep_variants(case) if sweep and case.has("sweep") else [({}, None)]
            for values, variant in variants:
                vcase = case
                if variant is not None:
                    vcase = variant
                    _say(f"variant {values}:")
                for line in check_plan(validate(vcase, modules)):
                    _say(("  " if values else "") + line)
        except CaseError as exc:
            _say(f"error: {exc}")
            sys.exit(EXIT_CASE)
        _say("mldpm-run --check: the case is valid; nothing was run")
        sys.exit(EXIT_OK)
    if resume_dir is not None:
        if sweep or (out is not None and Path(out) != Path(resume_dir)):
            _say("error: --resume RUN_DIR is the results folder; do not combine it with "
                 "--sweep or another --out")
            sys.exit(EXIT_CASE)
        out = resume_dir
    if out is None:
        try:
            name = read_common(case)["name"]
        except CaseError as exc:
            _say(f"error: {exc}")
            sys.exit(EXIT_CASE)
        out = Path("results") / name
    modules = {"mech": mech_module, "flow": flow_module}
    try:
        if sweep:
            code = run_sweep(case, Path(out), modules, pythonpath)
        else:
            code = run_case(case, Path(out), modules, pythonpath,
                            resume=resume_dir is not None)
    except OSError as exc:  # a full disk outside what run_case reports itself
        _say(f"error: {exc.filename or out}: {exc.strerror or exc}")
        code = EXIT_FAILED
    sys.exit(code)


if __name__ == "__main__":
    main()
