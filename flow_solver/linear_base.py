"""The contract of the flow solver's linear backends (:mod:`flow_solver.linalg`,
:mod:`flow_solver.petsc`): :class:`LinearSolver` and its error, apart from the
backends so that an optional backend imports the contract and not the factory
that imports it (no import cycle)."""

from __future__ import annotations

import time
from abc import ABC, abstractmethod

import numpy as np
import scipy.sparse as sp

#: a kept AMG hierarchy is rebuilt when CG needs more than REUSE_FACTOR times the
#: iterations it needed right after the set-up plus REUSE_SLACK (a set-up costs
#: about 15 CG iterations at 1M unknowns, benchmarks/flow_step.py)
REUSE_FACTOR = 2.0
REUSE_SLACK = 10
#: ... and at once when a diagonal entry moved by more than this factor since the
#: set-up (a crack opening from zero: the kept hierarchy would be poor)
REUSE_DIAG_CHANGE = 4.0


class LinearSolveError(RuntimeError):
    """The linear solver did not converge or the matrix is singular."""


class LinearSolver(ABC):
    """A linear solver for the Newton systems J dp = -R."""

    #: backend name
    name: str = ""
    #: whether ``solve`` after ``set_operator(A)`` solves with A exactly
    exact_after_set_operator: bool = True
    #: whether the backend needs a symmetric matrix
    needs_symmetric: bool = False
    #: whether a set-up may be kept for a matrix with changed values (costly set-up)
    reuse_setup: bool = False

    def __init__(self) -> None:
        self.n_setups = 0
        self.n_solves = 0
        self.last_iterations = 0
        self.total_iterations = 0
        self.setup_seconds = 0.0
        self.solve_seconds = 0.0
        #: iterations of the first solve after the last set-up (None: none yet)
        self.setup_iterations: int | None = None
        self._fresh = False

    def setup(self, A: sp.csr_matrix) -> None:
        """Factorize / build the preconditioner for ``A`` and take it as operator."""
        t0 = time.perf_counter()
        self._setup(A)
        self.setup_seconds += time.perf_counter() - t0
        self.n_setups += 1
        self._fresh = True

    def setup_still_good(self, A: sp.csr_matrix) -> bool:
        """Whether the kept set-up may serve the changed matrix ``A`` (``reuse_setup`` backends)."""
        if not self.reuse_setup or self.n_setups == 0 or self.setup_iterations is None:
            return False
        if self.last_iterations > REUSE_FACTOR * self.setup_iterations + REUSE_SLACK:
            return False
        ratio = A.diagonal() / self._setup_diag
        return bool(np.all((ratio <= REUSE_DIAG_CHANGE) & (ratio >= 1.0 / REUSE_DIAG_CHANGE)))

    def set_operator(self, A: sp.csr_matrix) -> None:
        """Take ``A`` (same pattern, new values) as operator; keep the preconditioner."""
        self.A = A

    def solve(self, b: np.ndarray, atol: float = 0.0) -> np.ndarray:
        """Solve ``A x = b`` with the current operator (Krylov: to ``max(rtol ||b||, atol)``)."""
        t0 = time.perf_counter()
        x = self._solve(np.ascontiguousarray(b, dtype=np.float64), float(atol))
        self.solve_seconds += time.perf_counter() - t0
        self.n_solves += 1
        self.total_iterations += self.last_iterations
        if self._fresh:
            self.setup_iterations = self.last_iterations
            self._fresh = False
        return x

    @abstractmethod
    def _setup(self, A: sp.csr_matrix) -> None: ...

    @abstractmethod
    def _solve(self, b: np.ndarray, atol: float) -> np.ndarray: ...

    def stats(self) -> dict:
        return {
            "backend": self.name,
            "setups": self.n_setups,
            "solves": self.n_solves,
            "iterations": self.total_iterations,
            "setup_s": self.setup_seconds,
            "solve_s": self.solve_seconds,
        }
