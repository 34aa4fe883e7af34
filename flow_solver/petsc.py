"""The ``petsc`` linear backend: CG + algebraic multigrid in PETSc (petsc4py).

``[flow.solver] linear = "petsc"`` solves the Newton systems with PETSc's CG,
preconditioned by hypre's BoomerAMG (``PC_TYPE = "hypre"``) when PETSc was
built with hypre, else by PETSc's own smoothed aggregation (``"gamg"``), to
the same stopping rule as the scipy backends: ``||A x - b||_2 <= max(rtol
||b||_2, atol)`` (the unpreconditioned residual norm, zero initial guess).

Distributed: under ``mpiexec -n N`` the matrix and vectors live on
``PETSc.COMM_WORLD`` split by contiguous row blocks; every rank still
assembles the whole Jacobian (the flow assembly is serial), takes its own rows
into the PETSc matrix, and gets the whole solution back (a scatter to all), so
the rest of the flow solver runs unchanged on each rank. Only the linear solve,
the dominant cost at 1 M nodes, is parallel.

Set-up reuse: the matrix object is kept while the pattern is; new values are
written into it, and GAMG then keeps its aggregates and interpolation
(``-pc_gamg_reuse_interpolation``) and redoes only the Galerkin products, as
the ``cg-amg`` backend does. BoomerAMG redoes its set-up.

Any PETSc option can be given at run time with the ``flow_`` prefix, e.g.
``PETSC_OPTIONS="-flow_pc_type gamg -flow_ksp_view"`` (docs/linear-solvers.md).
petsc4py is imported on first use only: importing it starts MPI.
"""

from __future__ import annotations

import os
import shlex

import numpy as np
import scipy.sparse as sp

from .linear_base import LinearSolveError, LinearSolver

#: "auto": hypre's BoomerAMG if PETSc has it, else GAMG (docs/linear-solvers.md)
PC_TYPE = "auto"

_INSTALL_HINT = (
    "install petsc4py (.ci/install-petsc does it where the platform offers "
    'PETSc, docs/linear-solvers.md) or use linear = "cg-amg"'
)


def import_petsc():
    """petsc4py's ``PETSc`` module, initialized; LinearSolveError naming the fix if absent."""
    try:
        import petsc4py
    except ImportError as exc:
        raise LinearSolveError(
            f'linear = "petsc" needs petsc4py ({exc}); {_INSTALL_HINT}'
        ) from None
    try:
        petsc4py.init()
        from petsc4py import PETSc
    except (ImportError, ValueError, RuntimeError) as exc:  # e.g. a numpy ABI mismatch
        raise LinearSolveError(
            f'linear = "petsc": petsc4py does not load ({exc}); {_INSTALL_HINT}'
        ) from None
    return PETSc


def available() -> tuple[bool, str]:
    """(whether the petsc backend can run here, the reason if not)."""
    try:
        import_petsc()
    except LinearSolveError as exc:
        return False, str(exc)
    return True, ""


def mpiexec() -> list[str]:
    """The ``mpiexec`` command of the MPI that PETSc was built with (its ``MPIEXEC``).

    A pip-installed MPI (the ``mpich`` wheel of the mechanics) may come first on
    PATH; a PETSc run must be started by PETSc's own MPI."""
    import petsc4py

    cfg = petsc4py.get_config()
    conf = os.path.join(
        cfg["PETSC_DIR"], cfg.get("PETSC_ARCH") or "", "lib", "petsc", "conf", "petscvariables"
    )
    try:
        with open(conf) as fh:
            for line in fh:
                key, _, value = line.partition("=")
                if key.strip() == "MPIEXEC" and value.strip():
                    return shlex.split(value)
    except OSError:
        pass
    return ["mpiexec"]


def row_range(n: int, rank: int, size: int) -> tuple[int, int]:
    """The contiguous block of rows ``[start, stop)`` that ``rank`` of ``size`` owns."""
    base, extra = divmod(n, size)
    start = rank * base + min(rank, extra)
    return start, start + base + (1 if rank < extra else 0)


class PetscCG(LinearSolver):
    """CG with BoomerAMG or GAMG in PETSc, on PETSc.COMM_WORLD."""

    name = "petsc"
    needs_symmetric = True

    def __init__(self, rtol: float = 1e-10, max_iter: int = 10_000, pc_type: str = PC_TYPE) -> None:
        super().__init__()
        PETSc = import_petsc()
        self._PETSc = PETSc
        self.rtol = rtol
        self.max_iter = max_iter
        self.comm = PETSc.COMM_WORLD
        self.rank, self.size = self.comm.getRank(), self.comm.getSize()
        if pc_type == "auto":
            pc_type = "hypre" if PETSc.Sys.hasExternalPackage("hypre") else "gamg"
        self.pc_type = pc_type
        self._mat = None
        self._pattern = None
        self._ksp = None

    # ------------------------------------------------------------ operator
    def _local_rows(self, A: sp.csr_matrix):
        r0, r1 = self._rows
        ip = A.indptr[r0 : r1 + 1]
        lo, hi = int(ip[0]), int(ip[-1])
        return ip - lo, A.indices[lo:hi], A.data[lo:hi]

    def _new_matrix(self, A: sp.csr_matrix) -> None:
        PETSc = self._PETSc
        n = A.shape[0]
        self._rows = row_range(n, self.rank, self.size)
        nloc = self._rows[1] - self._rows[0]
        ip, ind, val = self._local_rows(A)
        self._mat = PETSc.Mat().createAIJ(((nloc, n), (nloc, n)), comm=self.comm)
        # exact preallocation from the owned rows' CSR, then the values
        self._mat.setPreallocationCSR((ip, ind))
        self._mat.setValuesCSR(ip, ind, val)
        self._mat.assemble()
        self._mat.setOption(PETSc.Mat.Option.SYMMETRIC, True)
        self._mat.setOption(PETSc.Mat.Option.NEW_NONZERO_ALLOCATION_ERR, True)
        self._pattern = (A.shape, A.nnz, A.indptr, A.indices)
        self._b, self._x = self._mat.createVecs()
        self._to_all, self._x_all = PETSc.Scatter.toAll(self._x)

    def _same_pattern(self, A: sp.csr_matrix) -> bool:
        if self._pattern is None:
            return False
        shape, nnz, ip, ind = self._pattern
        return (
            A.shape == shape
            and A.nnz == nnz
            and (A.indptr is ip or np.array_equal(A.indptr, ip))
            and (A.indices is ind or np.array_equal(A.indices, ind))
        )

    def _write_values(self, A: sp.csr_matrix) -> None:
        ip, ind, val = self._local_rows(A)
        self._mat.zeroEntries()
        self._mat.setValuesCSR(ip, ind, val)
        self._mat.assemble()

    def _make_ksp(self) -> None:
        PETSc = self._PETSc
        ksp = PETSc.KSP().create(comm=self.comm)
        ksp.setOptionsPrefix("flow_")
        ksp.setType(PETSc.KSP.Type.CG)
        ksp.setNormType(PETSc.KSP.NormType.UNPRECONDITIONED)
        pc = ksp.getPC()
        pc.setType(self.pc_type)
        if self.pc_type == "hypre":
            pc.setHYPREType("boomeramg")
        opts = PETSc.Options("flow_")
        ours = {  # both sets, so that a user's -flow_pc_type still gets its own
            # symmetric smoothing for CG: hybrid symmetric Gauss-Seidel up and down
            "pc_hypre_boomeramg_relax_type_all": "symmetric-SOR/Jacobi",
            # a new matrix of the same pattern keeps the aggregates and interpolation
            "pc_gamg_reuse_interpolation": "true",
            # GAMG's default Chebyshev/Jacobi smoothing made CG stop with an indefinite
            # preconditioner (reason -8) on the flow benchmark; symmetric SOR does not
            "mg_levels_ksp_type": "richardson",
            "mg_levels_pc_type": "sor",
        }
        for key, value in ours.items():
            if not opts.hasName(key):  # an option the user gave wins
                opts.setValue(key, value)
        ksp.setOperators(self._mat)
        ksp.setFromOptions()  # PETSC_OPTIONS="-flow_..."
        self.pc_type = pc.getType()  # what runs, after the user's options
        self._ksp = ksp

    # ------------------------------------------------------------ interface
    def _setup(self, A):
        A = A.tocsr()
        self.A = A
        if self._same_pattern(A):
            self._write_values(A)
        else:
            self._new_matrix(A)
            self._ksp = None
        if self._ksp is None:
            self._make_ksp()
        else:
            self._ksp.setOperators(self._mat)
        self._ksp.setUp()  # the preconditioner set-up, timed as the set-up

    def set_operator(self, A):
        """New values, same pattern: the preconditioner is kept (PETSc re-uses it)."""
        self.A = A
        self._write_values(A)
        self._ksp.getPC().setReusePreconditioner(True)

    def _solve(self, b, atol):
        ksp = self._ksp
        r0, r1 = self._rows
        self._b.setArray(b[r0:r1])
        # PETSc stops at ||r|| <= max(rtol ||b||, abstol) (zero initial guess,
        # unpreconditioned norm): the scipy backends' rule
        ksp.setTolerances(rtol=self.rtol, atol=atol, max_it=self.max_iter)
        ksp.solve(self._b, self._x)
        ksp.getPC().setReusePreconditioner(False)
        self.last_iterations = ksp.getIterationNumber()
        reason = ksp.getConvergedReason()
        if reason < 0:
            raise LinearSolveError(
                f"petsc ({self.pc_type}): CG did not converge (reason {reason}, "
                f"{self.last_iterations} iterations, residual {ksp.getResidualNorm():.2e}, "
                f"rtol {self.rtol:g}); raise [flow.solver] cg_max_iter, use a smaller dt, "
                'or linear = "direct"'
            )
        self._to_all.scatter(self._x, self._x_all)
        return self._x_all.getArray().copy()

    def stats(self) -> dict:
        return {**super().stats(), "pc": self.pc_type, "ranks": self.size}
