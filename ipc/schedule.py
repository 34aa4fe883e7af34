"""The coupling schedule: when the two solvers meet, in which order, how long to wait.

Read from the case's ``[coupling]`` table (keys in ``docs/case-coupling.md``).
All times here are *mechanical* time ``t_m`` [s]; the flow solver converts to
physical time itself, ``t_f = k_time * t_m`` (paper Sec. 4.3.2).

Steps are numbered by sync point: sync point ``k`` is at ``sync_times[k]``;
``k = 0`` is the initial state (the init sync point of paper Sec. 4.2) and
coupling step ``k >= 1`` is the interval ``(sync_times[k-1], sync_times[k]]``.
``n_steps = len(sync_times) - 1``. Output times are merged into the sync times,
so every output falls on a sync point; :meth:`Schedule.is_output` tells which.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mldpm_case import Case, CaseError, Section, register_section

from .acceleration import ACCELERATIONS

SCHEMES = ("jacobi", "gauss-seidel", "implicit")
STABILIZATIONS = ("none", "fixed-stress")
ON_MAX_ITERATIONS = ("warn", "error")

#: two times closer than this fraction of ``t_sim`` are the same time
TIME_TOL = 1e-9
#: adaptive progress deadline: this many times the longest interval between two of
#: the peer's messages so far [-], and never below STEP_FLOOR [s]
STEP_FACTOR = 20.0
STEP_FLOOR = 600.0


#: [coupling] keys of the window iteration: accepted only with scheme = "implicit"
IMPLICIT_KEYS = (
    "acceleration",
    "tol",
    "max_iterations",
    "on_max_iterations",
    "relaxation",
    "reuse",
    "filter_eps",
)


@dataclass(frozen=True)
class Timeouts:
    """Deadlines of the channel [s]."""

    #: how long to wait for the peer to open its end of the FIFOs [s]
    open: float = 120.0
    #: longest silence (no message and no heartbeat) before the peer is taken as hung [s]
    io: float = 60.0
    #: interval between heartbeats sent while this side computes [s]
    heartbeat: float = 1.0
    #: longest wait for the peer's next sync point while it still heartbeats [s];
    #: None: adaptive, STEP_FACTOR x the longest interval between its messages so
    #: far, at least STEP_FLOOR
    step: float | None = None

    def to_dict(self) -> dict:
        return {"open": self.open, "io": self.io, "heartbeat": self.heartbeat, "step": self.step}


@dataclass(frozen=True)
class Iteration:
    """The implicit scheme's window iteration (``scheme = "implicit"``)."""

    #: "constant" | "aitken" | "iqn-ils" (:mod:`ipc.acceleration`)
    acceleration: str = "iqn-ils"
    #: relative change of every exchanged field below which a window is converged [-]
    tol: float = 1e-3
    #: most iterations of one window [-]
    max_iterations: int = 30
    #: "warn" (log, summary, go on) or "error" when a window hits max_iterations
    on_max_iterations: str = "warn"
    #: (initial) under-relaxation factor omega [-]
    relaxation: float = 0.5
    #: IQN-ILS: previous windows whose columns are reused [-]
    reuse: int = 8
    #: IQN-ILS: QR1 filter threshold [-]
    filter_eps: float = 1e-2

    def to_dict(self) -> dict:
        return {
            "acceleration": self.acceleration,
            "tol": self.tol,
            "max_iterations": self.max_iterations,
            "on_max_iterations": self.on_max_iterations,
            "relaxation": self.relaxation,
            "reuse": self.reuse,
            "filter_eps": self.filter_eps,
        }


@dataclass(frozen=True)
class Schedule:
    """When the solvers synchronize and what order they go in (paper Sec. 4.3)."""

    #: end of the run [s, mech time]
    t_sim: float
    #: time scaling factor: flow time = k_time * mech time [-] (Sec. 4.3.2)
    k_time: float
    #: (n_steps + 1,) sync times incl. 0 and t_sim, strictly increasing [s, mech time]
    sync_times: np.ndarray
    #: "jacobi" (parallel explicit, the paper's default) or "gauss-seidel"
    #: (serial explicit, mechanics leading by one coupling step)
    scheme: str = "jacobi"
    #: (n_out,) output times, each one of the sync times [s, mech time]
    output_times: np.ndarray = field(default_factory=lambda: np.zeros(0))
    #: channel deadlines
    timeouts: Timeouts = field(default_factory=Timeouts)
    #: "none" or "fixed-stress": the flow carries beta (p - p_lagged) (docs/coupling.md)
    stabilization: str = "none"
    #: drained bulk modulus K_dr for beta = b^2 / K_dr [Pa]; None: the mechanics' own
    drained_bulk_modulus: float | None = None
    #: the window iteration of scheme = "implicit"
    iteration: Iteration = field(default_factory=Iteration)
    #: write a restart checkpoint every this many sync points (0: never) [-]
    checkpoint_every: int = 0

    def __post_init__(self) -> None:
        st = np.ascontiguousarray(self.sync_times, dtype=np.float64)
        ot = np.ascontiguousarray(self.output_times, dtype=np.float64)
        if st.ndim != 1 or st.size < 2:
            raise ValueError("sync_times needs at least 0 and t_sim")
        if st[0] != 0.0 or not np.all(np.diff(st) > 0.0):
            raise ValueError("sync_times must start at 0 and increase strictly")
        if self.scheme not in SCHEMES:
            raise ValueError(f"scheme must be one of {SCHEMES}, got {self.scheme!r}")
        if self.stabilization not in STABILIZATIONS:
            raise ValueError(
                f"stabilization must be one of {STABILIZATIONS}, got {self.stabilization!r}"
            )
        object.__setattr__(self, "sync_times", st)
        object.__setattr__(self, "output_times", ot)
        tol = TIME_TOL * max(self.t_sim, 1e-300)
        is_out = np.zeros(st.size, dtype=bool)
        for t in ot:
            k = int(np.argmin(np.abs(st - t)))
            if abs(st[k] - t) > tol:
                raise ValueError(f"output time {t:g} is not a sync time")
            is_out[k] = True
        object.__setattr__(self, "_is_output", is_out)

    # ------------------------------------------------------------------ reading
    @classmethod
    def from_case(cls, case: Case) -> Schedule:
        """Read and validate ``[coupling]`` (see docs/case-coupling.md).

        Raises
        ------
        CaseError
            Naming the file, the key and the fix.
        """
        sec = case.section("coupling")
        # no plausible range: a flow-only steady run takes one step of t_sim = 1e15 s (k_time = 1)
        t_sim = sec.get_float("t_sim", min_exclusive=0.0, unit="s")
        k_time = sec.get_float("k_time", 1.0, min_exclusive=0.0, typical=(1e-9, 1e14))
        scheme = sec.get_str("scheme", "jacobi", choices=SCHEMES)
        stabilization = sec.get_str("stabilization", "none", choices=STABILIZATIONS)
        k_dr = None
        if sec.has("drained_bulk_modulus"):
            k_dr = sec.get_float(
                "drained_bulk_modulus", min_exclusive=0.0, typical=(1e5, 1e13), unit="Pa"
            )
            if stabilization != "fixed-stress":
                raise sec.error(
                    "drained_bulk_modulus",
                    'is used only with stabilization = "fixed-stress"; remove it or set that',
                )
        iteration = Iteration()
        it_keys = IMPLICIT_KEYS
        if scheme == "implicit":
            iteration = Iteration(
                acceleration=sec.get_str(
                    "acceleration", Iteration.acceleration, choices=ACCELERATIONS
                ),
                tol=sec.get_float("tol", Iteration.tol, min_exclusive=0.0, max=0.5),
                max_iterations=_bounded_int(
                    sec, "max_iterations", Iteration.max_iterations, 1, 10_000
                ),
                on_max_iterations=sec.get_str(
                    "on_max_iterations", Iteration.on_max_iterations, choices=ON_MAX_ITERATIONS
                ),
                relaxation=sec.get_float(
                    "relaxation", Iteration.relaxation, min_exclusive=0.0, max=1.0
                ),
                reuse=_bounded_int(sec, "reuse", Iteration.reuse, 0, 1000),
                filter_eps=sec.get_float(
                    "filter_eps", Iteration.filter_eps, min_exclusive=0.0, max=1.0
                ),
            )
        else:
            for key in it_keys:
                if sec.has(key):
                    raise sec.error(
                        key,
                        'is a setting of scheme = "implicit" (the window '
                        'iteration); remove it or set scheme = "implicit"',
                    )
        checkpoint_every = sec.get_int("checkpoint_every", 0, min=0)
        tol = TIME_TOL * t_sim

        has_n, has_list = sec.has("n_sync"), sec.has("sync_times")
        if has_n and has_list:
            raise sec.error("n_sync", "give either n_sync or sync_times, not both")
        if has_list:
            raw = _time_list(sec, "sync_times", t_sim)
            sync = np.unique(np.concatenate([[0.0], raw, [t_sim]]))
        else:
            n_sync = sec.get_int("n_sync", 1, min=1)
            sync = np.linspace(0.0, t_sim, n_sync + 1)

        if sec.has("output_times") and sec.has("n_output"):
            raise sec.error("n_output", "give either n_output or output_times, not both")
        if sec.has("output_times"):
            out = _time_list(sec, "output_times", t_sim)
        elif sec.has("n_output"):
            n_out = sec.get_int("n_output", min=1)
            out = np.linspace(0.0, t_sim, n_out + 1)[1:]
        else:
            out = np.array([t_sim])

        sync = _merge_times(sync, out, tol)
        # snap outputs onto the merged sync times so is_output() is exact
        out = np.unique(sync[[int(np.argmin(np.abs(sync - t))) for t in out]])

        timeouts = Timeouts()
        if sec.has("timeouts"):
            ts = sec.subsection("timeouts")
            timeouts = Timeouts(
                open=ts.get_float("open", Timeouts.open, min_exclusive=0.0, max=1e7, unit="s"),
                io=ts.get_float("io", Timeouts.io, min_exclusive=0.0, max=1e7, unit="s"),
                heartbeat=ts.get_float(
                    "heartbeat", Timeouts.heartbeat, min_exclusive=0.0, max=1e7, unit="s"
                ),
                step=ts.get_float("step", None, min_exclusive=0.0, max=1e7, unit="s"),
            )
            ts.reject_unknown()
            if timeouts.heartbeat * 3.0 > timeouts.io:
                raise ts.error(
                    "heartbeat",
                    f"must be at most io/3 = {timeouts.io / 3:g} s so that a live peer is "
                    f"not taken for a hung one; got {timeouts.heartbeat:g} s",
                )
        sec.reject_unknown()
        return cls(
            t_sim=t_sim,
            k_time=k_time,
            sync_times=sync,
            scheme=scheme,
            output_times=out,
            timeouts=timeouts,
            stabilization=stabilization,
            drained_bulk_modulus=k_dr,
            iteration=iteration,
            checkpoint_every=checkpoint_every,
        )

    # ------------------------------------------------------------------ queries
    @property
    def n_steps(self) -> int:
        """Number of coupling steps (sync points after the initial one)."""
        return int(self.sync_times.size - 1)

    def time(self, step: int) -> float:
        """Mech time of sync point ``step`` [s]."""
        return float(self.sync_times[step])

    def is_output(self, step: int) -> bool:
        """Whether sync point ``step`` is an output time."""
        return bool(self._is_output[step])  # type: ignore[attr-defined]

    def flow_time(self, t_mech: float) -> float:
        """Physical (flow) time of a mech time: ``k_time * t_mech`` [s]."""
        return self.k_time * t_mech

    def same_time(self, a: float, b: float) -> bool:
        """Whether two mech times are the same sync time (relative ``TIME_TOL``)."""
        return abs(a - b) <= TIME_TOL * max(self.t_sim, abs(a), abs(b))

    def to_dict(self) -> dict:
        """Plain-data description, compared at the init sync point and logged."""
        return {
            "t_sim": self.t_sim,
            "k_time": self.k_time,
            "scheme": self.scheme,
            "sync_times": self.sync_times.tolist(),
            "output_times": self.output_times.tolist(),
            "stabilization": self.stabilization,
            "drained_bulk_modulus": self.drained_bulk_modulus,
            "iteration": self.iteration.to_dict() if self.scheme == "implicit" else None,
            "checkpoint_every": self.checkpoint_every,
        }

    def describe(self) -> str:
        """One line for logs."""
        dts = np.diff(self.sync_times)
        return (
            f"coupling: scheme={self.scheme}"
            + (
                f" ({self.iteration.acceleration}, tol {self.iteration.tol:g}, "
                f"<= {self.iteration.max_iterations} iterations)"
                if self.scheme == "implicit"
                else ""
            )
            + f", stabilization={self.stabilization}, {self.n_steps} steps over t_sim={self.t_sim:g} s "
            f"(mech time; dt_sync {dts.min():g}..{dts.max():g} s), k_time={self.k_time:g}, "
            f"{self.output_times.size} output time(s)"
        )


def _bounded_int(sec: Section, key: str, default: int, lo: int, hi: int) -> int:
    v = sec.get_int(key, default, min=lo)
    if v > hi:
        raise sec.error(key, f"must be <= {hi}, got {v}")
    return v


def _time_list(sec: Section, key: str, t_sim: float) -> np.ndarray:
    vals = sec.get_list(key)
    if not vals:
        raise sec.error(key, "must not be empty")
    for v in vals:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise sec.error(key, f"entries must be numbers in s (mech time), got {v!r}")
    arr = np.asarray(vals, dtype=np.float64)
    if np.any(arr < 0.0) or np.any(arr > t_sim * (1 + TIME_TOL)):
        raise sec.error(key, f"entries must lie in [0, t_sim = {t_sim:g}] s, got {vals}")
    if np.any(np.diff(arr) <= 0.0):
        raise sec.error(key, f"entries must increase strictly, got {vals}")
    return np.minimum(arr, t_sim)


def _merge_times(sync: np.ndarray, extra: np.ndarray, tol: float) -> np.ndarray:
    """Sorted union of two time lists, dropping points within ``tol`` of another."""
    allt = np.unique(np.concatenate([sync, extra]))
    keep = [allt[0]]
    for t in allt[1:]:
        if t - keep[-1] > tol:
            keep.append(t)
    merged = np.asarray(keep)
    merged[-1] = max(merged[-1], sync[-1])
    if merged.size >= 2 and merged[-1] - merged[-2] <= tol:
        merged = np.delete(merged, -2)
    return merged


def schedule_error(case: Case, key: str, msg: str) -> CaseError:
    """A CaseError about ``[coupling] key`` (for callers that cross-check)."""
    return CaseError(f"{case.path}: [coupling] {key}: {msg}")


def _read_section(case: Case, sections) -> Schedule:
    return Schedule.from_case(case)


register_section("coupling", _read_section, "docs/case-coupling.md")
