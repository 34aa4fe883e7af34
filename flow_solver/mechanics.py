"""Mechanical inputs of the flow solver: crack openings and volumetric strains.

Two sources, same result -- per-facet normal openings delta_N (n_facets,) [m]
and per-tet volumetric strains e_V (n_tets,) [-] at any flow time inside the
current coupling step:

* :class:`PeerInputs` -- received from the mechanical process at sync points;
  between two coupling times the flow side ramps linearly from the previous
  received values to the latest (paper Sec. 4.3.2, Fig. 6).
* :class:`CaseInputs` -- prescribed by ``[flow.mechanics]`` for one-way runs:
  zero, a constant, a table in (flow) time, or a file, optionally on a subset
  of entries (``where``).

Only positive openings count as cracks; that is applied where openings are
used (``terms.crack_storage.positive_opening``), so a negative delta_N (a
crack pressed shut) is passed through unchanged here.
"""

from __future__ import annotations

import numpy as np

from .case import PrescribedField, load_array


class PrescribedArray:
    """One prescribed field, f(t) = base * history(t) on the ``where`` entries."""

    def __init__(self, pf: PrescribedField, n: int):
        self.kind = pf.kind
        self.n = n
        self.history = pf.history
        mask = np.ones(n, dtype=bool)
        if pf.where is not None:
            w = np.load(pf.where, allow_pickle=False)
            mask = w if w.dtype == np.bool_ else np.isin(np.arange(n), w)
        if pf.kind == "file":
            base = np.asarray(load_array(pf.path, pf.dataset), dtype=np.float64)
        else:
            base = np.ones(n)
        self.base = np.where(mask, base, 0.0)

    @property
    def time_dependent(self) -> bool:
        return self.kind == "table" or (self.kind == "file" and self.history is not None)

    def __call__(self, t: float) -> np.ndarray:
        if self.kind == "zero":
            return np.zeros(self.n)
        s = 1.0 if self.history is None else self.history(t)
        return self.base * s


class CaseInputs:
    """Openings and strains prescribed by the case (one-way runs)."""

    def __init__(
        self, opening: PrescribedField, strain: PrescribedField, n_facets: int, n_tets: int
    ):
        self.opening = PrescribedArray(opening, n_facets)
        self.strain = PrescribedArray(strain, n_tets)

    def at(self, t_flow: float) -> tuple[np.ndarray, np.ndarray]:
        """(opening (n_facets,) [m], volumetric strain (n_tets,) [-]) at flow time t."""
        return self.opening(t_flow), self.strain(t_flow)

    @property
    def opening_time_dependent(self) -> bool:
        return self.opening.time_dependent


class PeerInputs:
    """Fields received from the mechanical solver, ramped over a coupling step."""

    def __init__(self, n_facets: int, n_tets: int):
        self.prev = (np.zeros(n_facets), np.zeros(n_tets))
        self.latest = (np.zeros(n_facets), np.zeros(n_tets))
        #: the pore pressures the mechanics applied when it produced prev / latest [Pa]
        #: (the lagged pressures of the fixed-stress split)
        self.applied_prev = np.zeros(n_tets)
        self.applied_latest = np.zeros(n_tets)
        self.t0 = 0.0
        self.t1 = 0.0

    def receive(
        self, opening: np.ndarray, strain: np.ndarray, pressure_applied: np.ndarray | None = None
    ) -> None:
        self.latest = (np.array(opening, dtype=np.float64), np.array(strain, dtype=np.float64))
        if pressure_applied is not None:
            self.applied_latest = np.array(pressure_applied, dtype=np.float64)

    def begin_step(self, t0: float, t1: float) -> None:
        """The coupling step (t0, t1] in flow time over which prev -> latest is ramped."""
        self.t0, self.t1 = t0, t1

    def end_step(self) -> None:
        self.prev = self.latest
        self.applied_prev = self.applied_latest

    def _fraction(self, t_flow: float) -> float:
        span = self.t1 - self.t0
        return 1.0 if span <= 0.0 else min(max((t_flow - self.t0) / span, 0.0), 1.0)

    def at(self, t_flow: float) -> tuple[np.ndarray, np.ndarray]:
        s = self._fraction(t_flow)
        (o0, e0), (o1, e1) = self.prev, self.latest
        return o0 + s * (o1 - o0), e0 + s * (e1 - e0)

    def applied_at(self, t_flow: float) -> np.ndarray:
        """The mechanics' applied pressures, ramped as the strains are [Pa]."""
        s = self._fraction(t_flow)
        return self.applied_prev + s * (self.applied_latest - self.applied_prev)

    def state(self) -> dict:
        """Plain arrays for a checkpoint."""
        return {
            "prev_opening": self.prev[0],
            "prev_strain": self.prev[1],
            "latest_opening": self.latest[0],
            "latest_strain": self.latest[1],
            "applied_prev": self.applied_prev,
            "applied_latest": self.applied_latest,
            "t01": np.array([self.t0, self.t1]),
        }

    def load_state(self, st: dict) -> None:
        self.prev = (np.array(st["prev_opening"]), np.array(st["prev_strain"]))
        self.latest = (np.array(st["latest_opening"]), np.array(st["latest_strain"]))
        self.applied_prev = np.array(st["applied_prev"])
        self.applied_latest = np.array(st["applied_latest"])
        self.t0, self.t1 = (float(x) for x in st["t01"])

    @property
    def opening_time_dependent(self) -> bool:
        return not np.array_equal(self.prev[0], self.latest[0])
