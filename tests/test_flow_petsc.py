"""The ``petsc`` linear backend gives the default backend's pressures, serial and on 2 ranks.

The problem is the flow benchmark's (benchmarks/flow_step.py, through
tests/flow_petsc_driver.py): the paper's Terzaghi flow on a 12^3-cell lattice,
3 steps with closed cracks, then 3 whose mid-plane crack widens 2 um a step.
Both backends stop CG at ``||A x - b|| <= max(1e-10 ||b||, Newton target/10)``
and Newton at its own rtol (1e-8 of the residual scale), so the two pressure
fields are two converged solutions of the same nonlinear system: they agree
to 1e-7 of p* = 1 MPa (the tolerance of tests/test_flow_linear.py for the
scipy backends; measured 1.5e-7 Pa serial, 1.3e-7 Pa on 2 ranks, 2.1e-8 Pa
with GAMG in place of BoomerAMG).

The 2-rank run is ``mpiexec -n 2`` with the MPI that PETSc was built with (its
``MPIEXEC``), the matrix split by rows over the two ranks.

The PETSc runs skip only where petsc4py cannot be imported (``.ci/install-petsc``
installs it where the platform offers PETSc); the reason is the import error.
Without petsc4py, ``linear = "petsc"`` stops with a message naming the fix.
"""

from __future__ import annotations

import os
import shlex
import subprocess
import sys

import numpy as np
import pytest

from flow_solver import petsc

HERE = os.path.dirname(os.path.abspath(__file__))
DRIVER = os.path.join(HERE, "flow_petsc_driver.py")
P_STAR = 1e6
ATOL = 1e-7 * P_STAR
#: cells per edge: 12^3 = 1728 tets, more than pyamg's coarse grid (500)
N_CELLS = 12
# petsc4py starts PETSc's MPI (OpenMPI here) when imported; the mechanics' tests
# load mpi4py on another MPI (the mpich wheel) in this process, so everything
# PETSc runs in child processes
_CHECK = subprocess.run(
    [
        sys.executable,
        "-c",
        "from flow_solver import petsc; ok, why = petsc.available(); print(why)",
    ],
    capture_output=True,
    text=True,
    cwd=os.path.join(HERE, ".."),
)
WHY = (
    _CHECK.stdout.strip()
    if _CHECK.returncode == 0
    else f"checking petsc4py failed: {_CHECK.stderr.strip()[-300:]}"
)
needs_petsc = pytest.mark.skipif(bool(WHY), reason=WHY)
# OpenMPI refuses root without the OMPI_ALLOW_* (harmless elsewhere); ranks spin while
# waiting (OMPI_MCA_mpi_yield_when_idle=1 made the 2-rank run 2.6x slower here, load 15)
ENV = dict(
    os.environ,
    OPENBLAS_NUM_THREADS="1",
    OMP_NUM_THREADS="1",
    OMPI_ALLOW_RUN_AS_ROOT="1",
    OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
)


def run_driver(tmp_path, launcher: list[str], petsc_options: str = "") -> tuple[np.ndarray, str]:
    out = tmp_path / "p.npy"
    cmd = launcher + [
        sys.executable,
        DRIVER,
        "--linear",
        "petsc",
        "--n",
        str(N_CELLS),
        "--out",
        str(out),
    ]
    r = subprocess.run(
        cmd, env=dict(ENV, PETSC_OPTIONS=petsc_options), capture_output=True, text=True, timeout=600
    )
    print(shlex.join(cmd), "\n", r.stdout[-2000:], r.stderr[-2000:])
    assert r.returncode == 0, r.stderr[-2000:]
    return np.load(out), r.stdout


@pytest.fixture(scope="module")
def default_pressures():
    sys.path.insert(0, HERE)
    from flow_petsc_driver import run

    p, stats = run("cg-amg", N_CELLS)
    print("cg-amg", stats)
    return p


@needs_petsc
@pytest.mark.parametrize("options", ["", "-flow_pc_type gamg"], ids=["default", "gamg"])
@pytest.mark.slow
def test_serial_same_pressures(default_pressures, tmp_path, options):
    p, stdout = run_driver(tmp_path, [], options)
    assert "'ranks': 1" in stdout
    assert ("'pc': 'gamg'" in stdout) == ("gamg" in options)
    diff = np.abs(p - default_pressures).max()
    print("petsc serial: max |p - p_cg-amg| =", diff, "Pa")
    np.testing.assert_allclose(p, default_pressures, rtol=0, atol=ATOL)


@needs_petsc
@pytest.mark.slow
def test_two_ranks_same_pressures(default_pressures, tmp_path):
    launcher = subprocess.run(
        [sys.executable, "-c", "from flow_solver import petsc; print(*petsc.mpiexec())"],
        env=ENV,
        capture_output=True,
        text=True,
        check=True,
        cwd=os.path.join(HERE, ".."),
    ).stdout.split()
    p, stdout = run_driver(tmp_path, launcher + ["-n", "2"])
    assert "'ranks': 2" in stdout
    diff = np.abs(p - default_pressures).max()
    print("petsc 2 ranks: max |p - p_cg-amg| =", diff, "Pa")
    np.testing.assert_allclose(p, default_pressures, rtol=0, atol=ATOL)


def test_row_blocks_cover_the_matrix():
    for n, size in ((10, 3), (7, 2), (2, 4)):
        blocks = [petsc.row_range(n, r, size) for r in range(size)]
        assert blocks[0][0] == 0 and blocks[-1][1] == n
        assert all(a[1] == b[0] for a, b in zip(blocks[:-1], blocks[1:], strict=True))
        assert max(b - a for a, b in blocks) - min(b - a for a, b in blocks) <= 1


def test_missing_petsc4py_names_the_fix(monkeypatch):
    from flow_solver import linalg

    monkeypatch.setitem(sys.modules, "petsc4py", None)  # import petsc4py -> ImportError
    with pytest.raises(linalg.LinearSolveError, match="install-petsc.*cg-amg"):
        linalg.make_solver("petsc", 1000)
