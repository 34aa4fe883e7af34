"""Coupling schemes: who sends what when, and whether a window is done.

The participant loop of :mod:`ipc.runner` is the same for every scheme and
both roles::

    scheme.initialize()                       # init exchange (sync point 0)
    while scheme.ongoing:
        scheme.begin_window()                 # checkpoint if the scheme iterates
        scheme.read()                         # peer's fields -> solver.fields_in
        solver.advance_to(scheme.t_next)
        scheme.write()                        # solver.fields_out -> peer
        scheme.advance_coupling()             # exchange; converged? else restore

A scheme owns the exchange order and, for the implicit scheme, the in-memory
checkpoint of its solver and the acceleration. Window ``k`` is the coupling step
``(t_{k-1}, t_k]`` (``schedule.sync_times``).

* :class:`Jacobi` (the paper's): at sync point ``k-1`` both sides send at once,
  then both compute window ``k`` with the peer's ``t_{k-1}`` fields.
* :class:`GaussSeidel`: the mechanics computes window ``k`` with ``p_{k-1}``,
  sends ``m_k``; the flow computes it with ``m_k`` and sends ``p_k``.
* :class:`ImplicitSerial`: Gauss-Seidel order, each window repeated from its
  checkpoint until the exchanged fields stop changing (``tol``), the pressure
  the mechanics gets proposed by an acceleration (:mod:`ipc.acceleration`).
  The mechanics holds the proposed end-of-window pressures over the window
  (explicit schemes hold the start-of-window ones), so a converged window is
  backward Euler in the pore-pressure feedback as the flow is in time.

Fixed-stress (``stabilization``) is not a scheme: the flow solver carries the
term in every scheme (:meth:`flow_solver.solver.FlowSolver.set_fixed_stress`),
set up by the participant after the handshake.
"""

from __future__ import annotations

import numpy as np

from .acceleration import make_acceleration
from .errors import IpcError, ProtocolError
from .schedule import Schedule

#: RMS below which a mechanical field counts as zero in the window's change test:
#: an elastic lattice's openings are round-off (~1e-20 m), whose relative change is
#: O(1); 1e-8 m (10 nm) of crack conducts ~1e-24 m^3/s per metre, nothing [m], [-]
MECH_FIELD_FLOOR = {"crack_opening_normal": 1e-8, "volumetric_strain": 1e-9}


class CouplingNotConverged(IpcError):
    """A window of the implicit scheme hit max_iterations (``on_max_iterations = "error"``)."""


class _Scheme:
    def __init__(self, solver, schedule: Schedule, sync, log):
        self.solver, self.schedule, self.sync, self.log = solver, schedule, sync, log
        self.role = sync.role
        #: the window being computed (1..n); 0 before the first
        self.k = 0
        self.iteration = 0
        self._pending: dict | None = None
        #: iterations of every completed window
        self.iterations: list[int] = []
        self.not_converged: list[int] = []

    # -- loop state
    @property
    def ongoing(self) -> bool:
        """Windows left, or the current one is being repeated."""
        return self.k < self.schedule.n_steps or self.iteration > 0

    @property
    def t_next(self) -> float:
        return self.schedule.time(self.k)

    def begin_window(self) -> None:
        if self.iteration == 0:
            self.k += 1

    def read(self) -> None:
        if self._pending is not None:
            self.solver.fields_in(self._pending)
            self._pending = None

    def stats(self) -> dict:
        it = np.asarray(self.iterations or [1])
        return {
            "windows": len(self.iterations),
            "iterations_mean": float(it.mean()),
            "iterations_max": int(it.max()),
            "iterations_total": int(it.sum()),
            "windows_not_converged": len(self.not_converged),
        }

    def state(self) -> dict:
        """What a restart checkpoint needs of the scheme (at a window's end)."""
        st = {"k": np.array([self.k]), "iterations": np.asarray(self.iterations, dtype=np.int64)}
        for name, a in (self._pending or {}).items():
            st[f"pending_{name}"] = np.asarray(a)
        return st

    def load_state(self, st: dict) -> None:
        """Continue after the window of a :meth:`state` (instead of :meth:`initialize`)."""
        self.k = int(np.asarray(st["k"])[0])
        self.iterations = [int(x) for x in np.asarray(st["iterations"])]
        pending = {
            k[len("pending_") :]: np.array(v) for k, v in st.items() if k.startswith("pending_")
        }
        self._pending = pending or None


class Jacobi(_Scheme):
    """Parallel explicit: exchange at ``t_{k-1}``, then both compute window ``k``."""

    def initialize(self) -> None:
        self._exchange(0)

    def _exchange(self, step: int) -> None:
        self.sync.send_fields(self.solver, step, wait=False)
        self._pending = self.sync.recv_fields(step)
        self.sync.wait_sent()

    def write(self) -> None:
        pass

    def advance_coupling(self) -> bool:
        if self.k < self.schedule.n_steps:
            self._exchange(self.k)
        self.iterations.append(1)
        return True


class GaussSeidel(_Scheme):
    """Serial explicit, mechanics leading by one window."""

    def initialize(self) -> None:
        self.sync.send_fields(self.solver, 0, wait=False)
        self._pending = self.sync.recv_fields(0)
        self.sync.wait_sent()
        if self.role == "flow":
            _Scheme.read(self)  # m_0 now; the flow ramps from it to m_1

    def read(self) -> None:
        if self.role == "flow":
            self._pending = self.sync.recv_fields(self.k)
        _Scheme.read(self)

    def write(self) -> None:
        self.sync.send_fields(self.solver, self.k, wait=True)

    def advance_coupling(self) -> bool:
        if self.role == "mech":
            self._pending = self.sync.recv_fields(self.k)
        self.iterations.append(1)
        return True


class ImplicitSerial(GaussSeidel):
    """Gauss-Seidel order, each window iterated to convergence from a checkpoint.

    Mech: ``advance`` with the proposed end-of-window pressures ``x_i``, send
    ``m_i`` (with ``iteration = i``); the flow answers with either the next
    proposal ``x_{i+1}`` (``converged = false``: mech restores its checkpoint)
    or its converged ``p_k`` (``converged = true``: the window is done and
    ``p_k`` is the first proposal of the next window).

    Flow: restore, take ``m_i``, advance, ``x_hat_i = H(x_i)``; converged when
    ``|x_hat_i - x_i| <= tol |x_hat_i|`` and every mechanical field changed by at
    most ``tol`` of its norm since iteration ``i - 1`` (``x_i`` is the
    ``pressure_applied`` the mechanics reports, so both sides test the same
    numbers).
    """

    def __init__(self, solver, schedule, sync, log):
        super().__init__(solver, schedule, sync, log)
        it = schedule.iteration
        self.settings = it
        self.acceleration = make_acceleration(
            it.acceleration, it.relaxation, it.reuse, it.filter_eps
        )
        self._checkpoint: dict | None = None
        self._converged = False
        self._m_prev: dict | None = None
        self._received: dict | None = None
        self.residuals: list[float] = []

    def initialize(self) -> None:
        super().initialize()
        if self.role == "mech":
            _Scheme.read(self)  # hold p_0 until the first window proposes its end pressures
            self.solver.hold_next_window_pressure = True

    def begin_window(self) -> None:
        if self.iteration == 0:
            self.k += 1
            self._checkpoint = self.solver.save_state()
            self._m_prev = None
            if self.role == "flow":
                self.acceleration.begin_window()

    def read(self) -> None:
        if self.role == "flow":
            msg = self.sync.recv_message(self.k, expect_iteration=self.iteration)
            self._received = msg.fields
            self._pending = msg.fields
        _Scheme.read(self)

    def write(self) -> None:
        if self.role == "mech":
            self.sync.send_fields(
                self.solver, self.k, wait=True, meta={"iteration": self.iteration}
            )
            return
        x_hat = np.array(self.solver.fields_out()["pressure"], dtype=np.float64)
        x = np.asarray(self._received["pressure_applied"], dtype=np.float64)
        r = float(np.linalg.norm(x_hat - x)) / max(float(np.linalg.norm(x_hat)), 1e-300)
        mech_change = self._mech_change()
        self.residuals.append(r)
        # x = H(x) is the window's fixed point; from the second iteration on the
        # mechanical fields must have settled too (a per-field test, as preCICE's)
        converged = r <= self.settings.tol and (
            self.iteration == 0 or mech_change <= self.settings.tol
        )
        last = self.iteration + 1 >= self.settings.max_iterations
        if converged or last:
            if not converged:
                self.not_converged.append(self.k)
                text = (
                    f"[flow] window {self.k} (t = {self.t_next:g} s) not converged after "
                    f"{self.iteration + 1} iterations: pressure residual {r:.2e}, "
                    f"mechanics change {mech_change:.2e} (tol {self.settings.tol:g})"
                )
                if self.settings.on_max_iterations == "error":
                    raise CouplingNotConverged(
                        text + "; raise [coupling] max_iterations or "
                        'tol, or set on_max_iterations = "warn"'
                    )
                self.log(text + '; going on (on_max_iterations = "warn")')
            self._converged = True
            self.acceleration.end_window()
            out = x_hat
        else:
            self._converged = False
            out = self.acceleration.next(x, x_hat)
        self.sync.send_fields(
            self.solver,
            self.k,
            wait=True,
            fields={"pressure": out},
            meta={"iteration": self.iteration, "converged": self._converged},
        )

    def _mech_change(self) -> float:
        m = self._received
        prev, self._m_prev = (
            self._m_prev,
            {k: np.array(v) for k, v in m.items() if k != "pressure_applied"},
        )
        if prev is None:
            return 0.0
        worst = 0.0
        for name, a in self._m_prev.items():
            floor = MECH_FIELD_FLOOR.get(name, 0.0) * np.sqrt(a.size)
            scale = max(float(np.linalg.norm(a)), floor)
            d = float(np.linalg.norm(a - prev[name]))
            if scale > 0.0:
                worst = max(worst, d / scale)
            elif d > 0.0:
                worst = np.inf
        return worst

    def advance_coupling(self) -> bool:
        if self.role == "mech":
            msg = self.sync.recv_message(self.k, expect_iteration=self.iteration)
            self._converged = bool(msg.meta.get("converged"))
            self._pending = msg.fields
        if self._converged:
            self.iterations.append(self.iteration + 1)
            self.iteration = 0
            return True
        self.solver.load_state(self._checkpoint)
        self.iteration += 1
        return False

    def stats(self) -> dict:
        out = super().stats()
        out["acceleration"] = self.acceleration.name
        return out

    def state(self) -> dict:
        st = super().state()
        for key, v in self.acceleration.state().items():
            st[f"acceleration_{key}"] = v
        return st

    def load_state(self, st: dict) -> None:
        super().load_state(st)
        if self.role == "mech":
            self.solver.hold_next_window_pressure = True
        self.acceleration.load_state(
            {k[len("acceleration_") :]: v for k, v in st.items() if k.startswith("acceleration_")}
        )


SCHEMES = {"jacobi": Jacobi, "gauss-seidel": GaussSeidel, "implicit": ImplicitSerial}


def make_scheme(solver, schedule: Schedule, sync, log) -> _Scheme:
    """The scheme object of ``schedule.scheme`` for this side."""
    try:
        cls = SCHEMES[schedule.scheme]
    except KeyError:
        raise ProtocolError(f"unknown coupling scheme {schedule.scheme!r}") from None
    return cls(solver, schedule, sync, log)
