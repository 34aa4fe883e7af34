"""The one door to linear algebra: ``LinearSolver.setup(A)``, ``.solve(b)``.

Newton (``flow_solver.newton``) sees only this interface. Backends:

* ``direct`` -- sparse LU (``scipy.sparse.linalg.splu``, COLAMD ordering).
  Exact; the factorization is reused for as long as the matrix is unchanged.
  Fill grows fast on 3-D lattices: 0.35 s per factorization at 8k unknowns,
  about 50 s and 1.5 GB at 100k (benchmarks/flow_step.py).
* ``cg-jacobi`` -- conjugate gradients with a diagonal preconditioner
  (``scipy.sparse.linalg.cg``). Needs a symmetric positive definite matrix;
  iterations grow with the lattice size and with ``c dt / h^2``.
* ``cg-amg`` -- conjugate gradients preconditioned by one V-cycle of classical
  (Ruge-Stueben) AMG with symmetric Gauss-Seidel smoothing (``pyamg``): about
  7 iterations whatever the size. The hierarchy is kept while the matrix
  changes (openings, dt) as long as CG needs at most ``REUSE_FACTOR`` times
  the iterations it needed right after the set-up plus ``REUSE_SLACK`` and no
  diagonal entry moved by more than ``REUSE_DIAG_CHANGE``; then it is set up
  again, and that set-up keeps the splittings and interpolations and redoes
  only the Galerkin products (:class:`AMGCG`; a cracked step then costs a
  fifth of a full set-up, docs/linear-solvers.md).
* ``petsc`` -- CG with BoomerAMG or GAMG in PETSc (``flow_solver.petsc``),
  distributed by rows under ``mpiexec``; needs petsc4py.

``setup`` builds the factorization or preconditioner *and* sets the operator;
``set_operator`` swaps in a matrix with new values but the same pattern while
keeping the preconditioner (Krylov backends only: a direct backend keeps
solving with its old factors, which makes Newton a chord method -- callers
decide when to refactor, see ``exact_after_set_operator``).

``solve(b, atol)`` stops a Krylov solve at ``||A x - b||_2 <= max(rtol ||b||_2,
atol)``; Newton passes ``atol`` = a tenth of its own residual target (an
inexact Newton step that never limits the nonlinear convergence test).

``auto`` (:func:`resolve_backend`) picks, by the measurements of
benchmarks/flow_step.py: ``direct`` up to ``AUTO_DIRECT_MAX`` unknowns (exact
Newton, cheap factors), ``cg-amg`` above (``cg-jacobi`` if pyamg is missing).
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse.linalg as spla

from .linear_base import (  # noqa: F401  (part of this module's API)
    REUSE_DIAG_CHANGE,
    REUSE_FACTOR,
    REUSE_SLACK,
    LinearSolveError,
    LinearSolver,
)

try:  # optional
    import pyamg  # type: ignore
except ImportError:  # pragma: no cover - depends on the machine
    pyamg = None

BACKENDS = ("direct", "cg-jacobi", "cg-amg", "petsc")
#: "auto" picks the direct solver up to this many unknowns, CG above
AUTO_DIRECT_MAX = 5_000


class DirectSolver(LinearSolver):
    """Sparse LU (SuperLU through scipy)."""

    name = "direct"
    exact_after_set_operator = False

    def _setup(self, A):
        self.A = A
        try:
            self._lu = spla.splu(A.tocsc(), permc_spec="COLAMD")
        except RuntimeError as exc:  # "Factor is exactly singular"
            raise LinearSolveError(
                f"sparse LU failed ({exc}); the flow matrix is singular: is every "
                "connected part of the lattice tied to a pressure or storage?"
            ) from None
        self.last_iterations = 0

    def _solve(self, b, atol):
        return self._lu.solve(b)


class _CG(LinearSolver):
    needs_symmetric = True

    def __init__(self, rtol: float = 1e-10, max_iter: int = 10_000) -> None:
        super().__init__()
        self.rtol = rtol
        self.max_iter = max_iter
        self.M = None

    def _solve(self, b, atol):
        count = [0]

        def cb(_xk):
            count[0] += 1

        x, info = spla.cg(
            self.A, b, rtol=self.rtol, atol=atol, maxiter=self.max_iter, M=self.M, callback=cb
        )
        self.last_iterations = count[0]
        if info != 0:
            res = np.linalg.norm(b - self.A @ x) / max(np.linalg.norm(b), 1e-300)
            raise LinearSolveError(
                f"{self.name}: no convergence in {self.max_iter} iterations "
                f"(relative residual {res:.2e}, rtol {self.rtol:g}); raise "
                '[flow.solver] cg_max_iter, use a smaller dt, or linear = "direct"'
            )
        return x


class JacobiCG(_CG):
    """CG with the diagonal (Jacobi) preconditioner."""

    name = "cg-jacobi"

    def _setup(self, A):
        self.A = A
        d = A.diagonal()
        if np.any(d <= 0.0):
            raise LinearSolveError("cg-jacobi: non-positive diagonal in the flow matrix")
        inv = 1.0 / d
        n = A.shape[0]
        self.M = spla.LinearOperator((n, n), matvec=lambda x: inv * x, dtype=np.float64)


class AMGCG(_CG):
    """CG preconditioned by a V-cycle of classical (Ruge-Stueben) AMG (pyamg).

    Classical AMG beat smoothed aggregation on the flow lattice (7 against 10
    CG iterations and 0.16 against 0.39 s per solve at 91k unknowns, same
    set-up time); the default symmetric Gauss-Seidel smoothing keeps the
    preconditioner symmetric, as CG needs.

    Set-up reuse (``refresh``, on by default): a set-up of a matrix with the
    pattern of the last one keeps the hierarchy's C/F splittings and
    interpolations ``P`` and redoes only the Galerkin products ``P^T A P`` and
    the coarse-grid inverse. Splitting and interpolation are 80-85 % of a
    classical set-up (1.8 of 2.3 s at 216k unknowns), and a ``P`` built on a
    cracked matrix serves later, wider openings of the same crack as well as a
    new one: 11-12 CG iterations both ways at 91k unknowns for openings
    2.5 um .. 10 um, 16 against 12 at 100 um, from a hierarchy built at 2 um
    (benchmarks/flow_step.py, docs/linear-solvers.md). A refreshed hierarchy
    whose first solve needs more than ``REUSE_FACTOR`` times the iterations of
    the last full build plus ``REUSE_SLACK`` (a crack where there was none) is
    rebuilt from scratch at once; a kept hierarchy (``setup_still_good``) that
    runs out is first refreshed on the current matrix.
    """

    name = "cg-amg"
    reuse_setup = True

    def __init__(self, rtol: float = 1e-10, max_iter: int = 10_000, refresh: bool = True) -> None:
        super().__init__(rtol, max_iter)
        self.refresh = refresh
        self._ml = None
        #: hierarchies built from scratch / refreshed (Galerkin products only)
        self.n_builds = 0
        self.n_refreshes = 0
        #: CG iterations of the first solve after the last full build
        self._build_iterations: int | None = None
        self._refreshed = False

    def _same_pattern(self, A) -> bool:
        A0 = self._ml.levels[0].A
        if A.shape != A0.shape or A.nnz != A0.nnz:
            return False
        return (A.indptr is A0.indptr or np.array_equal(A.indptr, A0.indptr)) and (
            A.indices is A0.indices or np.array_equal(A.indices, A0.indices)
        )

    def _setup(self, A):
        if pyamg is None:
            raise LinearSolveError("cg-amg needs the pyamg package (pip install pyamg)")
        A = A.tocsr()
        self.A = A
        self._setup_diag = A.diagonal()
        if (
            self.refresh
            and self._ml is not None
            and self._build_iterations is not None
            and self._same_pattern(A)
        ):
            self._galerkin_refresh(A)
        else:
            self._build(A)

    def _build(self, A) -> None:
        self._ml = pyamg.ruge_stuben_solver(A, max_coarse=500)
        self.M = self._ml.aspreconditioner(cycle="V")
        self.n_builds += 1
        self._build_iterations = None
        self._refreshed = False

    def _galerkin_refresh(self, A) -> None:
        """New operators on the kept splittings and interpolations: A_l+1 = R_l A_l P_l."""
        levels = self._ml.levels
        levels[0].A = A
        for fine, coarse in zip(levels[:-1], levels[1:], strict=True):
            coarse.A = (fine.R @ fine.A @ fine.P).tocsr()
        # the coarse-grid solver caches its pseudo-inverse on first use
        self._ml.coarse_solver = pyamg.multilevel.coarse_grid_solver("pinv")
        self.M = self._ml.aspreconditioner(cycle="V")
        self.n_refreshes += 1
        self._refreshed = True

    def _budget(self) -> int:
        return min(self.max_iter, int(REUSE_FACTOR * self._build_iterations) + REUSE_SLACK)

    def _solve(self, b, atol):
        if self._build_iterations is None:
            # first solve after a full build: it sets the reference
            x = super()._solve(b, atol)
            self._build_iterations = self.last_iterations
            return x
        # a kept or refreshed hierarchy: give it what a fresh build would need;
        # if it runs out, refresh a kept one and try again, then build from scratch
        full = self.max_iter
        self.max_iter = self._budget()
        try:
            try:
                return super()._solve(b, atol)
            except LinearSolveError:
                if not self.refresh or self._fresh:
                    raise
            self.setup(self.A)  # kept -> refreshed on the current matrix
            return super()._solve(b, atol)
        except LinearSolveError:
            self.max_iter = full
            self.setup_with_build(self.A)
            x = super()._solve(b, atol)
            self._build_iterations = self.last_iterations
            return x
        finally:
            self.max_iter = full

    def setup_with_build(self, A) -> None:
        """A set-up that builds the hierarchy from scratch (never a refresh)."""
        t0 = time.perf_counter()
        self.A = A.tocsr()
        self._setup_diag = self.A.diagonal()
        self._build(self.A)
        self.setup_seconds += time.perf_counter() - t0
        self.n_setups += 1
        self._fresh = True

    def stats(self) -> dict:
        return {**super().stats(), "builds": self.n_builds, "refreshes": self.n_refreshes}


def resolve_backend(name: str, n_unknowns: int) -> str:
    """The backend ``auto`` stands for at this size (by measurement, docs/flow-solver.md)."""
    if name != "auto":
        return name
    if n_unknowns <= AUTO_DIRECT_MAX:
        return "direct"
    return "cg-jacobi" if pyamg is None else "cg-amg"


def make_solver(
    name: str, n_unknowns: int, rtol: float = 1e-10, max_iter: int = 10_000
) -> LinearSolver:
    """A linear solver by name (``auto``, ``direct``, ``cg-jacobi``, ``cg-amg``, ``petsc``)."""
    name = resolve_backend(name, n_unknowns)
    if name == "direct":
        return DirectSolver()
    if name == "cg-jacobi":
        return JacobiCG(rtol, max_iter)
    if name == "cg-amg":
        if pyamg is None:
            raise LinearSolveError('linear = "cg-amg" needs the pyamg package')
        return AMGCG(rtol, max_iter)
    if name == "petsc":
        from .petsc import PetscCG  # imports petsc4py, which starts MPI: only when asked

        return PetscCG(rtol, max_iter)
    raise ValueError(f"unknown linear solver {name!r}; choose one of {BACKENDS}")
