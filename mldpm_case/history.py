"""One time function for every section: a load multiplier in ``[mech]``, a boundary
value in ``[flow]``, a scale of a prescribed field.

A :class:`History` is piecewise linear through ``(times, values)`` and constant beyond
its ends. A case writes it with one vocabulary wherever it appears::

    history = "constant"                      # value (flow) or multiplier 1 (mech)
    history = "ramp"                          # linear over rise_time [s], then constant
    rise_time = 1.0e-3
    start = 0.0                               # flow only: value at t = 0 (default p_init
                                              # for a pressure bc, else 0)
    history = "table"                         # piecewise linear, constant outside
    times = [0.0, 1.0]
    values = [0.0, 1.0]

Old spellings (``t_ramp``) are refused by :mod:`mldpm_case.spelling` naming the new one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .document import Section

HISTORIES = ("constant", "ramp", "table")


@dataclass(frozen=True, eq=False)
class History:
    """f(t): piecewise linear through ``(times, values)``, constant beyond its ends."""

    #: (n,) breakpoints [s], strictly increasing
    times: np.ndarray
    #: (n,) values at the breakpoints (a multiplier [-] in [mech], a value in [flow])
    values: np.ndarray
    #: how the case wrote it: "constant", "ramp" or "table" (kept for messages and writing)
    kind: str = "table"

    def __post_init__(self):
        t = np.asarray(self.times, dtype=float).reshape(-1)
        v = np.asarray(self.values, dtype=float).reshape(-1)
        if t.size < 1 or t.size != v.size:
            raise ValueError(
                f"History needs one value per time, got {t.size} times and {v.size} values"
            )
        object.__setattr__(self, "times", t)
        object.__setattr__(self, "values", v)

    # ---------------------------------------------------------------- construction
    @classmethod
    def constant(cls, value: float = 1.0) -> History:
        return cls(np.array([0.0]), np.array([float(value)]), "constant")

    @classmethod
    def ramp(cls, rise_time: float, start: float = 0.0, end: float = 1.0) -> History:
        """Linear from ``start`` at t = 0 to ``end`` at ``rise_time`` [s], then constant."""
        return cls(np.array([0.0, float(rise_time)]), np.array([float(start), float(end)]), "ramp")

    @classmethod
    def table(cls, times, values) -> History:
        return cls(np.asarray(times, dtype=float), np.asarray(values, dtype=float), "table")

    # ---------------------------------------------------------------- properties
    @property
    def is_constant(self) -> bool:
        return self.kind == "constant"

    @property
    def start(self) -> float:
        """f(0) of a ramp (its first value)."""
        return float(self.values[0])

    @property
    def end(self) -> float:
        """The value once the history is over (its last value)."""
        return float(self.values[-1])

    @property
    def rise_time(self) -> float:
        """A ramp's rise time [s]; 0 for a constant."""
        return float(self.times[-1]) if self.kind == "ramp" else 0.0

    def __eq__(self, other) -> bool:
        return (
            isinstance(other, History)
            and self.kind == other.kind
            and np.array_equal(self.times, other.times)
            and np.array_equal(self.values, other.values)
        )

    __hash__ = None  # mutable arrays inside: not hashable

    # ---------------------------------------------------------------- evaluation
    def value(self, t: float) -> float:
        """f(t)."""
        return float(np.interp(t, self.times, self.values))

    __call__ = value

    def rate(self, t: float) -> float:
        """df/dt [1/s] of the segment containing t (right-continuous; 0 outside)."""
        tt, vv = self.times, self.values
        if tt.size < 2 or t < tt[0] or t >= tt[-1]:
            return 0.0
        k = int(np.searchsorted(tt, t, side="right")) - 1
        return float((vv[k + 1] - vv[k]) / (tt[k + 1] - tt[k]))

    def value_at(self, t: np.ndarray) -> np.ndarray:
        """f at each of the times ``t``."""
        return np.interp(t, self.times, self.values)

    def rate_at(self, t: np.ndarray) -> np.ndarray:
        """df/dt at each of the times ``t`` (as :meth:`rate`) [1/s]."""
        tt, vv = self.times, self.values
        t = np.asarray(t, dtype=float)
        if tt.size < 2:
            return np.zeros_like(t)
        k = np.clip(np.searchsorted(tt, t, side="right") - 1, 0, tt.size - 2)
        slope = np.diff(vv) / np.diff(tt)
        return np.where((t >= tt[0]) & (t < tt[-1]), slope[k], 0.0)

    def integral_at(self, t: np.ndarray) -> np.ndarray:
        """int_0^t f(s) ds at each of the times ``t`` (as :meth:`integral`) [s]."""
        t = np.asarray(t, dtype=float)
        pts = np.concatenate([[0.0], self.times[self.times > 0.0]])
        h = np.interp(pts, self.times, self.values)
        cum = np.concatenate([[0.0], np.cumsum(0.5 * (h[1:] + h[:-1]) * np.diff(pts))])
        k = np.clip(np.searchsorted(pts, t, side="right") - 1, 0, pts.size - 1)
        ht = np.interp(t, self.times, self.values)
        return np.where(t > 0.0, cum[k] + 0.5 * (h[k] + ht) * (t - pts[k]), 0.0)

    def integral(self, t: float) -> float:
        """int_0^t f(s) ds [s] (exact for the piecewise-linear f)."""
        if t <= 0.0:
            return 0.0
        pts = np.concatenate([[0.0], self.times[(self.times > 0.0) & (self.times < t)], [t]])
        h = np.interp(pts, self.times, self.values)
        return float(np.sum(0.5 * (h[1:] + h[:-1]) * np.diff(pts)))

    # ---------------------------------------------------------------- writing
    def to_keys(self, value_key: str | None = "value", scale: float = 1.0) -> dict:
        """The case keys that read back as this history (``value_key`` None: a multiplier,
        whose constant/ramp end is 1 and is not written)."""
        if self.kind == "constant":
            out: dict = {"history": "constant"}
            if value_key:
                out[value_key] = self.end
            return out
        if self.kind == "ramp":
            out = {"history": "ramp", "rise_time": float(self.times[-1])}
            if value_key:
                out[value_key] = self.end
                out["start"] = self.start
            return out
        return {
            "history": "table",
            "times": [float(x) for x in self.times],
            "values": [float(x) for x in self.values],
        }


def _numbers(sec: Section, key: str, unit: str) -> list[float]:
    vals = sec.get_list(key)
    if not vals:
        raise sec.error(key, "must not be empty")
    for v in vals:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise sec.error(
                key, f"entries must be finite numbers{' in ' + unit if unit else ''}, got {v!r}"
            )
    return [float(v) for v in vals]


def read_table(
    sec: Section, unit: str = "", typical: tuple | None = None, value_key: str = "values"
) -> History:
    """``times`` [s] -> ``value_key``: piecewise linear, constant outside."""
    times = _numbers(sec, "times", "s")
    values = _numbers(sec, value_key, unit)
    if len(times) != len(values):
        raise sec.error(value_key, f"needs one entry per time ({len(times)}), got {len(values)}")
    if times[0] < 0.0 or any(b <= a for a, b in zip(times, times[1:], strict=False)):
        raise sec.error("times", f"must be >= 0 and increase strictly [s], got {times}")
    if typical:
        for v in values:
            if v != 0.0 and not typical[0] <= abs(v) <= typical[1]:
                raise sec.error(
                    value_key,
                    f"{v:g} {unit} is outside the plausible range "
                    f"{typical[0]:g}..{typical[1]:g} {unit}; check the unit scale",
                )
    return History.table(times, values)


def read_multiplier(sec: Section) -> History:
    """A load multiplier h(t) [-] (``[mech]``): constant 1, a ramp 0 -> 1 over
    ``rise_time``, or a table of multipliers."""
    kind = sec.get_str("history", "constant", choices=HISTORIES)
    if kind == "constant":
        return History.constant(1.0)
    if kind == "ramp":
        # mech time of a quasi-static explicit run: ns..1000 s (a x1e6 slip is refused)
        return History.ramp(
            sec.get_float("rise_time", min_exclusive=0.0, typical=(1e-9, 1e3), unit="s")
        )
    return read_table(sec)


def read_value_history(
    sec: Section,
    unit: str,
    typical: tuple | None,
    default_start: float = 0.0,
    value_key: str = "value",
) -> History:
    """A prescribed value f(t) (``[flow]``): ``value`` constant, a ramp ``start`` ->
    ``value`` over ``rise_time`` (``start`` defaults to ``default_start``), or a table."""
    kind = sec.get_str("history", "constant", choices=HISTORIES)
    if kind == "table":
        return read_table(sec, unit, typical)
    value = sec.get_float(value_key, typical=typical, unit=unit)
    if kind == "ramp":
        # flow (physical) time: up to ~3e5 years
        rise = sec.get_float("rise_time", min_exclusive=0.0, typical=(1e-9, 1e13), unit="s")
        start = sec.get_float("start", default_start, typical=typical, unit=unit)
        return History.ramp(rise, start=start, end=value)
    return History.constant(value)
