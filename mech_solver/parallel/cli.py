"""``mpiexec -n N python3 -m mech_solver.parallel CASE [--mesh PATH] [--out DIR] [--coupled DIR]``.

The explicit LDPM of a case on N MPI ranks, standalone (one-way) or, with
``--coupled FIFO_DIR``, as the mechanics of a coupled run (rank 0 on the FIFOs,
:mod:`mech_solver.parallel.coupled`): the same schedule, messages and outputs
as ``mldpm-mech`` (one ``mech.h5``, written by rank 0). Each rank runs one numba thread unless ``MLDPM_MECH_THREADS`` says
otherwise. An error on any rank prints ``[mech rank r/N] error: ...`` and
aborts the whole job (``MPI_Abort`` with the exit code of ``ipc.errors``);
a rank killed from outside (kill -9) makes ``mpiexec`` end the others and exit
non-zero with its own "BAD TERMINATION" report.

:func:`mpiexec_command` is the command line an orchestrator runs to start it.
"""

from __future__ import annotations

import argparse
import logging
import os
import shutil
import sys
import time
from pathlib import Path

from .. import cli as _mech_cli  # noqa: F401  (sets the BLAS/OpenMP thread defaults of mldpm-mech)

_log = logging.getLogger(__name__)


def mpiexec_command(
    n_ranks: int,
    case: str,
    mesh: str | None = None,
    out: str | None = None,
    method: str = "metis",
    mpiexec: str | None = None,
    coupled: str | None = None,
    resume_from: int | None = None,
) -> list[str]:
    """argv of ``mpiexec -n N python -m mech_solver.parallel CASE ...`` (this interpreter).

    The drop-in for ``python -m mech_solver CASE --mesh M --out D --coupled F`` in an
    orchestrator. ``mpiexec`` defaults to the one next to this Python (the mpich
    wheel installs it there), else the first on PATH.
    """
    if mpiexec is None:
        here = Path(sys.executable).parent / "mpiexec"
        mpiexec = str(here) if here.exists() else (shutil.which("mpiexec") or "mpiexec")
    cmd = [
        mpiexec,
        "-n",
        str(int(n_ranks)),
        sys.executable,
        "-m",
        "mech_solver.parallel",
        str(case),
        "--partition",
        method,
    ]
    if mesh:
        cmd += ["--mesh", str(mesh)]
    if out:
        cmd += ["--out", str(out)]
    if coupled:
        cmd += ["--coupled", str(coupled)]
    if resume_from is not None:
        cmd += ["--resume-from", str(int(resume_from))]
    return cmd


def load_mesh(comm, case, mesh_path: str | None):
    """The mesh on every rank: ``--mesh``, or built once by rank 0 into the cache."""
    from mldpm_case import CaseError

    if mesh_path:
        from mesh_gen.io import MeshFileError, read_mesh

        try:
            return read_mesh(mesh_path), mesh_path
        except MeshFileError as exc:
            raise CaseError(f"--mesh {mesh_path}: {exc}") from None
    from mesh_gen.cache import mesh_for_case

    if comm.Get_rank() == 0:
        mesh, path = mesh_for_case(case)
    comm.Barrier()
    if comm.Get_rank() != 0:
        mesh, path = mesh_for_case(case)  # a cache hit now
    return mesh, path


def run(
    case_path: str,
    mesh_path: str | None,
    out: str | None,
    method: str = "metis",
    comm=None,
    coupled: str | None = None,
    resume_from: int | None = None,
) -> dict | None:
    """The body of the command on every rank; returns the solver's summary (standalone)
    or ``run_coupled``'s result on rank 0 (coupled; None on the other ranks)."""
    import numba

    import ipc.schedule  # noqa: F401  (registers the [coupling] reader)
    from ipc.progress import Progress
    from mldpm_case import load, require

    from .solver import DistributedMechSolver

    if comm is None:
        from mpi4py import MPI

        comm = MPI.COMM_WORLD
    rank, size = comm.Get_rank(), comm.Get_size()
    numba.set_num_threads(
        int(os.environ.get("MLDPM_MECH_THREADS", "1" if size > 1 else str(numba.get_num_threads())))
    )
    if not mesh_path:
        import mesh_gen.params  # noqa: F401  (registers the [mesh] reader)
    case = load(case_path, ("mech", "coupling") if mesh_path else ("mesh", "mech", "coupling"))
    require(case, "mech", "mldpm-mech")
    schedule = require(case, "coupling", "mldpm-mech")
    t0 = time.monotonic()
    mesh, mesh_path = load_mesh(comm, case, mesh_path)
    out_dir = Path(out) if out else Path(case_path).with_suffix("").name + "-out"
    solver = DistributedMechSolver(
        case,
        mesh,
        out_dir,
        schedule=schedule,
        method=method,
        comm=comm,
        progress=Progress("mech", t_end=schedule.t_sim),
    )
    q = solver.quality()
    if rank == 0:
        _log.info(
            "[mech] mesh %s: %d particles, %d tets, %d facets; %d ranks (%s: cut %d "
            "facets = %.2f %%, work imbalance %.3f, redundant tets %.2f %%, halo %d B/step) "
            "set up in %.1f s; dt = %.4g s; results in %s/mech.h5",
            mesh_path,
            mesh.particles.n,
            mesh.tets.n,
            mesh.facets.n,
            size,
            method,
            q["edge_cut_facets"],
            100 * q["edge_cut_fraction"],
            q["work_imbalance"],
            100 * q["redundant_tets"],
            sum(q["halo_bytes_per_step"]),
            time.monotonic() - t0,
            solver.dt,
            out_dir,
        )
    if coupled:
        from .coupled import run_coupled_ranks

        return run_coupled_ranks(solver, schedule, coupled, comm, resume_from)
    solver.initialize()
    if schedule.is_output(0):
        solver.write_output()
    for k in range(1, schedule.n_steps + 1):
        solver.advance_to(schedule.time(k))
        if schedule.is_output(k):
            solver.write_output()
    s = solver.finalize()
    if rank == 0:
        _log.info(
            "[mech] done: %s steps to t = %.4g s in %.1f s (%.3g facet updates/s on %d "
            "ranks; halo %s B/step, longest halo wait %.2f s; output %.2f s); energy: "
            "external %.4g J, elastic %.4g J, dissipated %.4g J, kinetic %.4g J",
            s["steps"],
            s["t"],
            s["wall"],
            s["facet_updates_per_s"],
            size,
            s["halo_bytes_per_step"],
            s["halo_wait_max_s"],
            s["output_seconds"],
            s["energy_external"],
            s["energy_elastic"],
            s["energy_dissipated"],
            s["energy_kinetic"],
        )
    return s


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(
        prog="python -m mech_solver.parallel",
        description="The explicit LDPM of CASE on MPI ranks (run under mpiexec -n N).",
    )
    ap.add_argument("case")
    ap.add_argument("--mesh", default=None, help="mesh.h5 (default: build/cache from [mesh])")
    ap.add_argument("--out", default=None, help="directory of mech.h5 (default: CASE-out)")
    ap.add_argument("--partition", default="metis", choices=["metis", "rcb"])
    ap.add_argument("--coupled", default=None, help="FIFO directory of a coupled run")
    ap.add_argument(
        "--resume-from",
        type=int,
        default=None,
        help="restart a coupled run from its checkpoint at this sync point",
    )
    args = ap.parse_args(argv)
    from ipc import log

    log.setup()
    from mpi4py import MPI

    from ipc.errors import exit_code_for

    comm = MPI.COMM_WORLD
    try:
        run(args.case, args.mesh, args.out, args.partition, comm, args.coupled, args.resume_from)
    except BaseException as exc:  # one rank's error must end every rank
        code = exit_code_for(exc)
        if code not in (3, 130):
            import traceback

            traceback.print_exc()
        _log.error(f"[mech rank {comm.Get_rank()}/{comm.Get_size()}] error: {exc}")
        comm.Abort(code or 1)
    sys.exit(0)


if __name__ == "__main__":  # pragma: no cover
    main()
