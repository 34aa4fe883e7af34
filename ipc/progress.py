"""Progress reports from inside a solver's subcycles.

A solver calls :meth:`Progress.update` as often as it likes (every substep is
fine: the call costs a clock read unless a line is due)::

    from ipc.progress import Progress
    progress = Progress("mech")
    for n in range(n_substeps):
        ...
        progress.update(step=n, t=t_mech, dt=dt, ke=kinetic_energy)

Standalone, a human line goes to stderr at most every ``interval`` (1 s).
Under ``mldpm-run`` (environment variable ``MLDPM_PROGRESS=json``, set by the
orchestrator) a machine line ``@progress {json}`` goes to stderr instead, at most
every 0.5 s, and ``mldpm-run`` merges both children's lines into one display.

While a coupled run computes, :meth:`Progress.update` also runs the watchdogs
the coupling runner registered (:func:`set_watchdog`): if the peer died
meanwhile, the update raises :class:`ipc.errors.LostPeer` at once instead of
letting the solver compute to the next sync point for nothing.
"""

from __future__ import annotations

import json
import logging
import math
import os
import time
from collections.abc import Callable

from mldpm_case.plain import plain

from . import log as _logsetup

#: environment variable the orchestrator sets to ask for machine-readable lines
ENV = "MLDPM_PROGRESS"
PREFIX = "@progress "
EVENT_PREFIX = "@event "

_watchdogs: list[Callable[[], None]] = []
_log = logging.getLogger(__name__)


def machine_mode() -> bool:
    """Whether this process runs under ``mldpm-run`` (machine-readable lines)."""
    return os.environ.get(ENV, "") == "json"


def set_watchdog(fn: Callable[[], None] | None) -> None:
    """Register (or with ``None`` clear) the check run by every update.

    ``fn`` raises if the run must stop (e.g. the peer died)."""
    _watchdogs.clear()
    if fn is not None:
        _watchdogs.append(fn)


def emit_event(kind: str, **data) -> None:
    """A one-off machine line (``@event {json}``) for the orchestrator; in
    standalone mode a readable line. Used by the runner for sync points."""
    data = {"event": kind, **data}
    if machine_mode():
        say(EVENT_PREFIX + json.dumps(_plain(data)))


def _plain(d: dict) -> dict:
    """JSON-able: plain values (:func:`mldpm_case.plain.plain`), non-finite floats as text."""
    return {
        k: str(v) if isinstance(v, float) and not math.isfinite(v) else v
        for k, v in plain(d).items()
    }


def say(line: str) -> None:
    """One line for the user (or the orchestrator) through the ``ipc`` logger: the
    progress and event lines, and the messages of a command that has not set up logging
    itself (``mldpm-calibrate``; :func:`ipc.log.setup` is done here for it, once)."""
    if not _logsetup.is_setup():
        _logsetup.setup()
    _log.info(line)


class Progress:
    """Rate-limited progress lines of one solver.

    Parameters
    ----------
    role
        "mech" or "flow" (shown in the line).
    t_end
        End time [s, mech time], for the fraction done and the ETA.
    interval
        Least time between two lines [s]; default 1 s standalone, 0.5 s under
        the orchestrator.
    """

    def __init__(self, role: str, t_end: float | None = None, interval: float | None = None):
        self.role = role
        self.t_end = t_end
        self.machine = machine_mode()
        self.interval = interval if interval is not None else (0.5 if self.machine else 1.0)
        self._t0 = time.monotonic()
        self._last = -math.inf
        self._last_check = -math.inf
        self.last: dict = {}

    def update(
        self, step: int | None = None, t: float | None = None, force: bool = False, **numbers
    ) -> None:
        """Report where the solver is; prints only if ``interval`` passed.

        Parameters
        ----------
        step
            The solver's own step (substep) counter.
        t
            Current mech time [s].
        **numbers
            Anything else worth showing (dt, residual, energy, ...), scalars.
        """
        now = time.monotonic()
        if _watchdogs and now - self._last_check > 0.05:
            self._last_check = now
            for fn in _watchdogs:
                fn()
        if not force and now - self._last < self.interval:
            return
        self._last = now
        rec = {"role": self.role, "step": step, "t": t, "wall": now - self._t0, **numbers}
        if self.t_end and t is not None:
            frac = min(max(t / self.t_end, 0.0), 1.0)
            rec["frac"] = frac
            if frac > 0:
                rec["eta"] = (now - self._t0) * (1.0 - frac) / frac
        self.last = rec
        if self.machine:
            say(PREFIX + json.dumps(_plain(rec)))
        else:
            say(self.format(rec))

    @staticmethod
    def format(rec: dict) -> str:
        parts = [f"[{rec.get('role', '?')}]"]
        if rec.get("step") is not None:
            parts.append(f"step {rec['step']}")
        if rec.get("t") is not None:
            parts.append(f"t={rec['t']:.4g} s")
        if rec.get("frac") is not None:
            parts.append(f"{100 * rec['frac']:5.1f}%")
        if rec.get("eta") is not None:
            parts.append(f"ETA {_fmt_dt(rec['eta'])}")
        for k, v in rec.items():
            if k in ("role", "step", "t", "frac", "eta", "wall"):
                continue
            parts.append(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}")
        return " ".join(parts)


def _fmt_dt(s: float) -> str:
    if s < 60:
        return f"{s:.0f}s"
    if s < 3600:
        return f"{s // 60:.0f}m{s % 60:02.0f}s"
    return f"{s // 3600:.0f}h{(s % 3600) // 60:02.0f}m"
