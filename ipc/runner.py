"""The coupling loop (paper Fig. 3): drive one solver alone or against its peer.

Standalone (one-way studies, no peer)::

    initialize; [write_output at t=0]; for each sync time: advance_to, write_output

Coupled, the loop of each side reads like the paper (Sec. 4.2-4.3). Sync point
``k`` is at ``t_k = schedule.sync_times[k]``; ``m_k`` are the mechanical fields
(``crack_opening_normal``, ``volumetric_strain``) and ``p_k`` the pressures at
``t_k``.

*Init sync point* (both schemes): both send ``hello`` (protocol version, role,
mesh fingerprint, counts, k_time, schedule, scheme, Biot coefficient) and
compare; any difference stops both sides with :class:`HandshakeMismatch`
listing what differs.

*Jacobi* (parallel explicit, the paper's default), for k = 1..n::

    send own fields at t_{k-1}  |  receive the peer's fields at t_{k-1}   (both at once)
    fields_in(peer's); advance_to(t_k); write_output if t_k is an output time

  Both solvers compute the step ``(t_{k-1}, t_k]`` at the same time, mech with
  ``p_{k-1}`` held constant, flow with mech inputs up to ``m_{k-1}``.

*Gauss-Seidel* (serial explicit, mechanics leading by one coupling step)::

    k = 0:  mech sends m_0 and receives p_0; flow sends p_0 and receives m_0
    k = 1..n:
      mech: advance_to(t_k) holding p_{k-1}; write_output; send m_k;
            receive p_k; fields_in(p_k)
      flow: receive m_k; fields_in(m_k); advance_to(t_k) ramping m_{k-1} -> m_k;
            write_output; send p_k

  so the flow step over ``(t_{k-1}, t_k]`` sees the mechanics *at its end* while
  mechanics sees the pressures at its start; the two solvers never compute at
  the same time.

In both schemes the flow side ramps from the fields of the previous call of
``fields_in`` to the latest, and mech holds the latest pressures (contract
docstring); the scheme only changes which fields are "latest".

*Final*: both send ``final`` (step n, t_n, the solver's summary) and wait for
the peer's. On any error the side sends ``abort`` with its error text (best
effort), calls ``finalize`` to close its files and re-raises; the exit code
follows from the exception (:mod:`ipc.errors`).

Every received message is checked: type, step number and time must be the
ones this side expects (``ProtocolError`` "expected ... got ...") and the field
names and lengths must match the handshake counts.
"""

from __future__ import annotations

import errno
import logging
import os
import signal
import sys
import time
import traceback
from collections.abc import Callable
from pathlib import Path

import numpy as np

from mldpm_case.plain import plain as _plain

from . import checkpoint, log, version
from . import progress as _progress
from .channel import FifoChannel, peer_of
from .contract import FLOW_TO_MECH, MECH_TO_FLOW
from .errors import (
    EXIT_OK,
    HandshakeMismatch,
    Interrupted,
    IpcError,
    IpcTimeout,
    ProtocolError,
    exit_code_for,
)
from .schedule import STEP_FACTOR, STEP_FLOOR, Schedule
from .schemes import make_scheme
from .wire import PROTOCOL_VERSION, Message

#: handshake keys compared exactly (after the solver's info and the schedule)
_COMPARED = (
    "protocol_version",
    "package_version",
    "source_digest",
    "mesh_fingerprint",
    "counts",
    "k_time",
    "scheme",
    "sync_times",
    "biot_coefficient",
    "coupling",
    "resume_from",
)
#: which count sizes each wire field
FIELD_COUNT = {
    "crack_opening_normal": "facets",
    "volumetric_strain": "tets",
    "pressure": "tets",
    "pressure_applied": "tets",
}


_log = logging.getLogger(__name__)


# ---------------------------------------------------------------------- standalone
def run_standalone(solver, schedule: Schedule) -> dict:
    """Run one solver alone over the schedule (no peer, no exchange).

    Returns
    -------
    dict
        ``role``, ``steps``, ``wall`` [s], ``wait`` (0), ``solver`` (finalize's dict).
    """
    role = getattr(solver, "role", "?")
    t0 = time.monotonic()
    prog = _progress.Progress(role, t_end=schedule.t_sim)
    _log.info(f"[{role}] standalone run; {schedule.describe()}")
    ok = False
    try:
        solver.initialize()
        if schedule.is_output(0):
            solver.write_output()
        for k in range(1, schedule.n_steps + 1):
            t_k = schedule.time(k)
            solver.advance_to(t_k)
            if schedule.is_output(k):
                solver.write_output()
            prog.update(t=t_k, sync=k, force=k == schedule.n_steps, n_steps=schedule.n_steps)
        ok = True
    finally:
        if not ok:
            _safe_finalize(solver)
    summary = solver.finalize() or {}
    wall = time.monotonic() - t0
    out = {
        "role": role,
        "mode": "standalone",
        "steps": schedule.n_steps,
        "wall": wall,
        "wait": 0.0,
        "wait_share": 0.0,
        "solver": _plain(summary),
    }
    _progress.emit_event("summary", **{k: v for k, v in out.items() if k != "solver"})
    _log.info(f"[{role}] done: {schedule.n_steps} steps in {wall:.2f} s")
    return out


def _safe_finalize(solver) -> None:
    try:
        solver.finalize()
    except Exception as exc:  # the original error matters more
        _log.info(f"[{getattr(solver, 'role', '?')}] finalize after error failed: {exc}")


# ---------------------------------------------------------------------- coupled
def run_coupled(
    solver, schedule: Schedule, fifo_dir: Path, role: str, resume_from: int | None = None
) -> dict:
    """Run one side of a coupled run over the FIFOs in ``fifo_dir``.

    Opens the channel (timeouts from the schedule), then :func:`couple`.
    SIGTERM is turned into :class:`Interrupted` for the duration, so the
    orchestrator can stop the run cleanly.
    """
    if getattr(solver, "role", role) != role:
        raise ValueError(f"solver role {solver.role!r} does not match {role!r}")
    stop = StopRequest()
    old = _install_sigterm(stop, defer=schedule.checkpoint_every > 0)
    try:
        chan = FifoChannel(Path(fifo_dir), role, schedule.timeouts)
        _log.info(
            f"[{role}] opening channel {fifo_dir} (waiting up to "
            f"{schedule.timeouts.open:g} s for the {peer_of(role)} solver)"
        )
        chan.open()
        return couple(solver, schedule, chan, resume_from=resume_from, stop=stop)
    finally:
        _restore_sigterm(old)


class StopRequest:
    """A SIGTERM that waits for the end of the current window (to checkpoint there)."""

    def __init__(self):
        self.signal_name: str | None = None
        self.armed = False  # True once the loop runs windows (before: stop at once)


def _install_sigterm(stop: StopRequest | None = None, defer: bool = False):
    def handler(signum, frame):
        name = signal.Signals(signum).name
        if defer and stop is not None and stop.armed and stop.signal_name is None:
            stop.signal_name = name
            _log.info(f"{name}: stopping at the end of this window, after its checkpoint")
            return
        raise Interrupted(f"stopped by signal {name}")

    try:
        return signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not in the main thread (tests)
        return None


def _restore_sigterm(old) -> None:
    if old is not None:
        try:
            signal.signal(signal.SIGTERM, old)
        except ValueError:
            pass


class _Sync:
    """The checked exchange of one side: send, receive, compare step/time."""

    def __init__(self, chan, schedule: Schedule, role: str):
        self.chan, self.schedule, self.role = chan, schedule, role
        self.peer = peer_of(role)
        self.wait = 0.0
        self.counts: dict = {}
        self.n_sync = 0
        self.log_fields = True
        self.longest_gap = 0.0
        self._last_msg: float | None = None

    def _expect(self, msg: Message, mtype: str, step: int) -> None:
        if msg.type != mtype:
            raise ProtocolError(
                f"{self.role}: at sync point {step} expected a {mtype!r} message from "
                f"{self.peer}, got {msg.type!r} (step {msg.step})"
            )
        if msg.step != step:
            raise ProtocolError(
                f"{self.role}: step number disagrees: expected {step}, got {msg.step} "
                f"from {self.peer}"
            )
        t = self.schedule.time(step)
        if not self.schedule.same_time(msg.time, t):
            raise ProtocolError(
                f"{self.role}: time disagrees at sync point {step}: expected t = {t!r} s, "
                f"got {msg.time!r} s from {self.peer}"
            )

    def _check_fields(self, fields: dict, names: tuple, who: str, step: int) -> None:
        got = set(fields)
        if got != set(names):
            raise ProtocolError(
                f"{self.role}: fields from {who} at sync point {step}: expected "
                f"{sorted(names)}, got {sorted(got)}"
            )
        for name in names:
            a = fields[name]
            n = self.counts.get(FIELD_COUNT.get(name, ""), None)
            if a.dtype != np.float64 or a.ndim != 1 or (n is not None and a.shape[0] != n):
                raise ProtocolError(
                    f"{self.role}: field {name!r} from {who} at sync point {step}: expected "
                    f"float64 of shape ({n},), got {a.dtype} of shape {a.shape}"
                )

    def own_names(self) -> tuple:
        return MECH_TO_FLOW if self.role == "mech" else FLOW_TO_MECH

    def peer_names(self) -> tuple:
        return FLOW_TO_MECH if self.role == "mech" else MECH_TO_FLOW

    def send_fields(
        self, solver, step: int, wait: bool, fields: dict | None = None, meta: dict | None = None
    ) -> None:
        """Send the solver's fields (or ``fields``) of sync point ``step``."""
        src = solver.fields_out() if fields is None else fields
        fields = {k: np.ascontiguousarray(v, dtype=np.float64) for k, v in src.items()}
        self._check_fields(fields, self.own_names(), f"this side ({self.role})", step)
        t0 = time.monotonic()
        self.chan.send(
            Message("fields", step, self.schedule.time(step), fields, meta=meta or {}), wait=wait
        )
        self.wait += time.monotonic() - t0  # a blocking send is time at the sync point

    def recv(self, mtype: str, step: int) -> Message:
        t0 = time.monotonic()
        deadline = self.step_deadline() if step > 0 else None
        try:
            msg = self.chan.recv(timeout=deadline)
        except IpcTimeout:
            if deadline is None:
                raise
            self.chan.check()  # a dead or silent peer is reported as such
            ts = self.schedule.timeouts
            how = (
                "[coupling.timeouts] step"
                if ts.step is not None
                else f"adaptive: {STEP_FACTOR:g} x the longest interval between its messages "
                f"so far, at least {STEP_FLOOR:g} s; set [coupling.timeouts] step"
            )
            raise IpcTimeout(
                f"{self.role}: the {self.peer} solver is alive (it sends heartbeats) but has "
                f"not reached sync point {step} within {deadline:g} s ({how}): it is stuck "
                "or stopped"
            ) from None
        now = time.monotonic()
        self.wait += now - t0
        if self._last_msg is not None:
            self.longest_gap = max(self.longest_gap, now - self._last_msg)
        self._last_msg = now
        self._expect(msg, mtype, step)
        return msg

    def step_deadline(self) -> float:
        """How long to wait for the peer's next message [s] (``timeouts.step``)."""
        ts = self.schedule.timeouts
        if ts.step is not None:
            return ts.step
        return max(STEP_FLOOR, STEP_FACTOR * self.longest_gap)

    def recv_message(self, step: int, expect_iteration: int | None = None) -> Message:
        """The peer's checked ``fields`` message of sync point ``step``."""
        msg = self.recv("fields", step)
        self._check_fields(msg.fields, self.peer_names(), self.peer, step)
        if expect_iteration is not None and msg.meta.get("iteration") != expect_iteration:
            raise ProtocolError(
                f"{self.role}: window {step}: expected iteration {expect_iteration} from "
                f"{self.peer}, got {msg.meta.get('iteration')!r}"
            )
        self.n_sync += 1
        if self.log_fields:
            self.log_fields = False
            _log.info(
                f"[{self.role}] exchanging: sends {', '.join(self.own_names())}; receives "
                + ", ".join(f"{k} {v.shape}" for k, v in msg.fields.items())
            )
        return msg

    def recv_fields(self, step: int) -> dict:
        return self.recv_message(step).fields

    def wait_sent(self) -> None:
        t0 = time.monotonic()
        self.chan.wait_sent()  # own arrays may be views of the solver state
        self.wait += time.monotonic() - t0


def hello_info(solver_info: dict, schedule: Schedule, role: str) -> dict:
    """What this side sends at the init sync point (plain data)."""
    info = _plain(dict(solver_info or {}))
    sched = schedule.to_dict()
    for key in ("k_time", "scheme", "sync_times"):
        if key in info and not _same(info[key], sched[key]):
            raise HandshakeMismatch(
                f"{role}: the solver reports {key} = {_short(info[key])} but the schedule "
                f"says {_short(sched[key])}"
            )
        info[key] = sched[key]
    # the coupling settings both sides must share (scheme details, stabilization)
    info["coupling"] = {
        k: sched[k]
        for k in ("stabilization", "drained_bulk_modulus", "iteration", "checkpoint_every")
    }
    info["role"] = role
    info["protocol_version"] = PROTOCOL_VERSION
    # the code both run: a changed copy (a constant edited) must not couple with the original
    info["package_version"] = version.package_version()
    info["source_digest"] = version.source_digest()
    info["git_commit"] = version.git_commit()
    info.setdefault("pid", os.getpid())
    return info


def compare_hello(mine: dict, theirs: dict, role: str) -> list[str]:
    """Differences between the two sides' hello info, as readable lines."""
    peer = peer_of(role)
    diffs = []
    if theirs.get("role") != peer:
        diffs.append(f"role: expected the peer to be {peer!r}, got {theirs.get('role')!r}")
    for key in _COMPARED:
        a, b = mine.get(key), theirs.get(key)
        if key == "counts" and isinstance(a, dict) and isinstance(b, dict):
            for c in sorted(set(a) & set(b)):
                if a[c] != b[c]:
                    diffs.append(f"counts.{c}: {role} has {a[c]}, {peer} has {b[c]}")
            continue
        if a is None or b is None:
            if key == "protocol_version" or (a is None) != (b is None):
                diffs.append(f"{key}: {role} has {_short(a)}, {peer} has {_short(b)}")
            continue
        if isinstance(a, dict) and isinstance(b, dict):
            diffs.extend(_dict_diffs(key, a, b, role, peer))
        elif not _same(a, b):
            diffs.append(f"{key}: {role} has {_short(a)}, {peer} has {_short(b)}")
    return diffs


def _dict_diffs(prefix: str, a: dict, b: dict, role: str, peer: str) -> list[str]:
    """Differences of two nested dicts, one line per differing leaf (``a.b.c: ...``)."""
    out = []
    for k in sorted(set(a) | set(b)):
        x, y = a.get(k), b.get(k)
        if isinstance(x, dict) and isinstance(y, dict):
            out.extend(_dict_diffs(f"{prefix}.{k}", x, y, role, peer))
        elif not _same(x, y):
            out.append(f"{prefix}.{k}: {role} has {_short(x)}, {peer} has {_short(y)}")
    return out


def couple(
    solver,
    schedule: Schedule,
    chan,
    resume_from: int | None = None,
    stop: StopRequest | None = None,
) -> dict:
    """The coupling loop of one side over an open channel (FIFO or memory).

    With ``resume_from`` the run restarts from the checkpoint of that sync point
    (:mod:`ipc.checkpoint`) in the solver's results folder.

    Returns
    -------
    dict
        ``role``, ``steps``, ``wall``, ``wait`` [s] (time blocked at sync points),
        ``wait_share``, ``bytes_sent``, ``bytes_received``, ``solver``, ``peer``.
    """
    role = chan.role
    sync = _Sync(chan, schedule, role)
    t0 = time.monotonic()
    prog = _progress.Progress(role, t_end=schedule.t_sim)
    _progress.set_watchdog(chan.check)
    step = 0
    finalized = False
    try:
        _log.info(f"[{role}] {schedule.describe()}")
        restart = _Restart(solver, schedule, role, resume_from)
        # ---- init sync point
        mine = hello_info(solver.initialize(), schedule, role)
        mine["resume_from"] = resume_from
        chan.send(Message("hello", 0, 0.0, meta=mine))
        theirs = sync.recv("hello", 0).meta
        diffs = compare_hello(mine, theirs, role)
        if diffs:
            raise HandshakeMismatch(
                f"{role}: init sync point: the two solvers disagree, refusing to run:\n  "
                + "\n  ".join(diffs)
            )
        sync.counts = dict(mine.get("counts") or theirs.get("counts") or {})
        _log.info(
            f"[{role}] init sync ok with {sync.peer} (pid {theirs.get('pid')}): "
            f"counts {sync.counts}, mesh {str(mine.get('mesh_fingerprint'))[:16]}"
        )
        _setup_stabilization(solver, schedule, mine, theirs, role)
        scheme = make_scheme(solver, schedule, sync, _log.warning)
        n = schedule.n_steps
        # ---- the participant loop (preCICE adapter shape), the same for every scheme
        if restart.resuming:
            restart.restore(scheme)
        else:
            if schedule.is_output(0):
                solver.write_output()
            scheme.initialize()
        if stop is not None:
            stop.armed = True
        while scheme.ongoing:
            scheme.begin_window()
            step = scheme.k
            scheme.read()
            solver.advance_to(scheme.t_next)
            scheme.write()
            if scheme.advance_coupling():
                if schedule.is_output(scheme.k):
                    solver.write_output()
                stopping = stop is not None and stop.signal_name is not None
                restart.after_window(scheme, force=stopping)
                _report(prog, sync, scheme, schedule)
                if stopping:
                    raise Interrupted(
                        f"stopped by signal {stop.signal_name} after the "
                        f"checkpoint of sync point {scheme.k}"
                    )

        # ---- final
        step = n
        summary = _plain(solver.finalize() or {})
        finalized = True
        chan.send(Message("final", n, schedule.time(n), meta={"summary": summary}))
        peer_final = sync.recv("final", n).meta
        chan.close()
        # the wait at the final sync point is part of the run: wall after it
        wall = time.monotonic() - t0
        out = {
            "role": role,
            "mode": "coupled",
            "scheme": schedule.scheme,
            "steps": n,
            "stabilization": schedule.stabilization,
            "coupling": scheme.stats(),
            "checkpoints": restart.stats(),
            "wall": wall,
            "wait": sync.wait,
            "wait_share": sync.wait / wall if wall > 0 else 0.0,
            "bytes_sent": chan.bytes_sent,
            "bytes_received": chan.bytes_received,
            "solver": summary,
            "peer": peer_final.get("summary", {}),
        }
        _progress.emit_event(
            "summary", **{k: v for k, v in out.items() if k not in ("solver", "peer")}
        )
        _log.info(
            f"[{role}] coupled run done: {n} steps in {wall:.2f} s, "
            f"{100 * out['wait_share']:.1f}% waiting at sync points"
        )
        return out
    except BaseException as exc:
        text = _error_text(exc)
        _progress.emit_event(
            "error", role=role, step=step, error=text, exit_code=exit_code_for(exc)
        )
        try:
            chan.abort(text, step, schedule.time(min(step, schedule.n_steps)))
        except Exception:
            pass
        if not finalized:
            _safe_finalize(solver)
        raise
    finally:
        _progress.set_watchdog(None)


class _Restart:
    """The participant's restart checkpoints (:mod:`ipc.checkpoint`): write every
    ``checkpoint_every`` windows, or restore from ``resume_from``."""

    def __init__(self, solver, schedule: Schedule, role: str, resume_from: int | None):
        self.solver, self.schedule, self.role = solver, schedule, role
        out = getattr(solver, "out_dir", None)
        self.folder = Path(out) / "checkpoint" if out is not None else None
        self.case_text = getattr(getattr(solver, "case", None), "text", "") or ""
        self.resuming = resume_from is not None
        self.k = resume_from
        self.seconds, self.count, self.bytes = 0.0, 0, 0
        if not self.resuming:
            return
        if self.folder is None:
            raise ValueError(f"{role}: resume needs the run's results folder")
        self.state, self.scheme_state, attrs = checkpoint.read(self.folder, role, resume_from)
        if attrs.get("case_sha256") != checkpoint.case_digest(self.case_text):
            raise HandshakeMismatch(
                f"{role}: the case differs from the one checkpointed at "
                f"sync point {resume_from}; refusing to resume"
            )
        self.frames = int(attrs.get("frames", 0))
        # the fresh writer of initialize() takes the frames up to the checkpoint
        self.old_results = None
        writer_path = Path(out) / f"{role}.h5"
        if writer_path.exists():
            self.old_results = writer_path.with_name(writer_path.name + ".before-resume")
            os.replace(writer_path, self.old_results)

    def restore(self, scheme) -> None:
        self.solver.load_state(self.state)
        scheme.load_state(self.scheme_state)
        writer = getattr(self.solver, "writer", None)
        if writer is not None and self.old_results is not None:
            writer.resume_frames(self.old_results, self.frames)
            self.old_results.unlink(missing_ok=True)
        if hasattr(self.solver, "_n_frames"):
            self.solver._n_frames = self.frames
        _log.info(
            f"[{self.role}] resumed from the checkpoint of sync point {self.k} "
            f"(t = {self.schedule.time(self.k):g} s, {self.frames} result frames kept)"
        )

    def after_window(self, scheme, force: bool = False) -> None:
        every = self.schedule.checkpoint_every
        if not every or self.folder is None or scheme.k >= self.schedule.n_steps:
            return
        if scheme.k % every and not force:
            return
        t0 = time.monotonic()
        writer = getattr(self.solver, "writer", None)
        frames = len(writer.times) if writer is not None else 0
        # a solver whose in-memory window checkpoint (save_state) is not its whole state
        # on disk gives that as restart_state (the distributed mechanics: gathered)
        state = getattr(self.solver, "restart_state", self.solver.save_state)()
        _, size = checkpoint.write(
            self.folder,
            self.role,
            scheme.k,
            self.schedule.time(scheme.k),
            state,
            scheme.state(),
            frames,
            self.case_text,
        )
        self.seconds += time.monotonic() - t0
        self.count += 1
        self.bytes = size

    def stats(self) -> dict:
        return {"count": self.count, "seconds": self.seconds, "bytes_each": self.bytes}


def _report(prog, sync: _Sync, scheme, schedule: Schedule) -> None:
    k = scheme.k
    extra = {}
    if schedule.scheme == "implicit":
        extra["iterations"] = scheme.iterations[-1]
    prog.update(
        t=schedule.time(k),
        sync=k,
        force=k == schedule.n_steps,
        n_steps=schedule.n_steps,
        wait=round(sync.wait, 3),
        **extra,
    )
    _progress.emit_event(
        "sync", step=k, t=schedule.time(k), n_steps=schedule.n_steps, wait=sync.wait, **extra
    )


def _setup_stabilization(solver, schedule: Schedule, mine: dict, theirs: dict, role: str) -> None:
    """Fixed-stress: the flow side takes beta = b^2 / K_dr (K_dr: case, else the mechanics')."""
    if schedule.stabilization != "fixed-stress" or role != "flow":
        return
    k_dr = schedule.drained_bulk_modulus
    if k_dr is None:
        k_dr = theirs.get("drained_bulk_modulus")
    if not isinstance(k_dr, (int, float)) or not k_dr > 0:
        raise HandshakeMismatch(
            f'{role}: stabilization = "fixed-stress" needs the drained bulk modulus: the '
            f"mechanics reported {k_dr!r}; set [coupling] drained_bulk_modulus [Pa]"
        )
    b = float(mine.get("biot_coefficient") or 0.0)
    if b == 0.0:
        _log.info(f"[{role}] fixed-stress: b = 0, nothing to stabilise")
        return
    beta = b * b / float(k_dr)
    solver.set_fixed_stress(beta)
    _log.info(
        f"[{role}] fixed-stress split: beta = b^2/K_dr = {beta:.4g} 1/Pa "
        f"(K_dr = {float(k_dr):.4g} Pa)"
    )


def _error_text(exc: BaseException) -> str:
    if isinstance(exc, KeyboardInterrupt):
        return "interrupted (SIGINT)"
    if isinstance(exc, IpcError):
        return str(exc)
    return f"{type(exc).__name__}: {exc}"


# ---------------------------------------------------------------------- helpers
def _same(a, b) -> bool:
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, dict) and isinstance(b, dict):
        return set(a) == set(b) and all(_same(a[k], b[k]) for k in a)
    if (
        isinstance(a, (int, float))
        and isinstance(b, (int, float))
        and not isinstance(a, bool)
        and not isinstance(b, bool)
    ):
        return abs(a - b) <= 1e-12 * max(abs(a), abs(b), 1e-300) or a == b
    return a == b


def _short(v) -> str:
    s = repr(v)
    return s if len(s) <= 80 else s[:77] + "..."


def main_guard(fn: Callable[[], object]) -> int:
    """Run a solver CLI body; map its exception to an exit code (ipc.errors).

    Prints ``error: <text>`` (and for unexpected errors the traceback) to
    stderr. Solver CLIs end with ``sys.exit(main_guard(body))``; it sets up their
    messages' handler (:func:`ipc.log.setup`) first."""
    log.setup()
    try:
        fn()
        return EXIT_OK
    except BaseException as exc:
        code = exit_code_for(exc)
        if _disk_full(exc):
            # HDF5 crashes (SIGSEGV) when it later releases a file whose write failed
            # for lack of space: say so and leave without running the finalizers; the
            # peer has had the abort
            _log.error(
                f"error: no space left on device while writing results ({exc}); free space "
                "or choose another --out (the results file may be unreadable: HDF5 does not survive a failed write)"
            )
            try:
                sys.stderr.flush()
                sys.stdout.flush()
            finally:
                os._exit(code)
        if not isinstance(exc, (IpcError, KeyboardInterrupt)) and code != 3:
            traceback.print_exc()
        _log.error(f"error: {_error_text(exc)}")
        return code


def _disk_full(exc: BaseException) -> bool:
    """Whether ``exc`` (or an exception it came from) is ENOSPC."""
    seen = 0
    while exc is not None and seen < 8:
        # h5py raises ENOSPC as OSError, or as RuntimeError quoting HDF5's errno
        if (
            isinstance(exc, OSError) and exc.errno == errno.ENOSPC
        ) or "No space left on device" in str(exc):
            return True
        exc, seen = exc.__cause__ or exc.__context__, seen + 1
    return False
