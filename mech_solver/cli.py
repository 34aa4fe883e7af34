"""``mldpm-mech CASE [--mesh PATH] [--out DIR] [--coupled FIFO_DIR]``: the explicit LDPM alone or coupled.

Standalone (one-way: pressures from ``[mech.pressure]`` or none) it runs the
``[coupling]`` schedule with ``ipc.runner.run_standalone``; with ``--coupled``
it meets the flow process over the FIFOs in ``FIFO_DIR``
(``ipc.runner.run_coupled``). The whole ``[mech]`` section is validated, with
the mesh, before any step; the mesh is read from ``--mesh`` or built (and
cached) from ``[mesh]``. Exit codes follow ``ipc.errors``.
"""

from __future__ import annotations

import logging
import os
import sys
import time
from pathlib import Path

import click

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
# OpenMP threads sleep at the end of the facet loop instead of spinning: with a
# busy core (the flow process, another job) spinning threads make 2 threads
# several times slower than 1 (benchmarks/mech_kernel.py); one parallel region
# per step makes the wake-up cost small. Set OMP_WAIT_POLICY=active to override.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")


_log = logging.getLogger(__name__)


def run(
    case_path: str,
    mesh_path: str | None,
    out: str | None,
    coupled: str | None,
    resume_from: int | None = None,
) -> dict:
    """The body of ``mldpm-mech`` (also callable from Python and tests)."""
    import ipc.schedule  # noqa: F401  (registers the [coupling] reader)
    from ipc.progress import Progress
    from ipc.runner import run_coupled, run_standalone
    from mldpm_case import CaseError, load, require

    from .solver import MechSolver

    if not mesh_path:
        import mesh_gen.params  # noqa: F401  (registers the [mesh] reader)
    # keys and ranges of every section this process uses, before any mesh work
    case = load(case_path, ("mech", "coupling") if mesh_path else ("mesh", "mech", "coupling"))
    require(case, "mech", "mldpm-mech")
    schedule = require(case, "coupling", "mldpm-mech")
    t0 = time.monotonic()
    if mesh_path:
        from mesh_gen.io import MeshFileError, read_mesh

        try:
            mesh = read_mesh(mesh_path)
        except MeshFileError as exc:  # damaged or foreign: the user's file, named
            raise CaseError(f"--mesh {mesh_path}: {exc}") from None
    else:
        from mesh_gen.cache import mesh_for_case

        mesh, cached = mesh_for_case(case)
        mesh_path = str(cached)
    _log.info(
        f"[mech] mesh {mesh_path}: {mesh.particles.n} particles, {mesh.tets.n} tets, "
        f"{mesh.facets.n} facets ({time.monotonic() - t0:.1f} s)"
    )
    out_dir = Path(out) if out else Path(case_path).with_suffix("").name + "-out"
    solver = MechSolver(
        case, mesh, out_dir, schedule=schedule, progress=Progress("mech", t_end=schedule.t_sim)
    )
    del mesh  # the solver keeps what it needs (StepMesh after initialize)
    _log.info(
        f"[mech] dt = {solver.dt:.4g} s (stable limit {solver.dt_stable:.4g} s, "
        f"mass scale {solver.settings.time.mass_scale:g}, added mass {solver.added_mass:.4g} kg)"
        f"; results in {out_dir}/mech.h5"
    )
    if coupled:
        result = run_coupled(solver, schedule, Path(coupled), "mech", resume_from=resume_from)
    else:
        result = run_standalone(solver, schedule)
    s = result.get("solver", {}) if isinstance(result, dict) else {}
    if s:
        _log.info(
            f"[mech] done: {s.get('steps')} steps to t = {s.get('t'):.4g} s in "
            f"{s.get('wall', 0.0):.1f} s ({s.get('facet_updates_per_s', 0.0):.3g} facet updates/s)"
            f"; energy: external {s.get('energy_external', 0.0):.4g} J, elastic "
            f"{s.get('energy_elastic', 0.0):.4g} J, dissipated "
            f"{s.get('energy_dissipated', 0.0):.4g} J, kinetic {s.get('energy_kinetic', 0.0):.4g}"
            f" J, damping {s.get('energy_damping', 0.0):.4g} J"
        )
    return result


@click.command(context_settings={"help_option_names": ["-h", "--help"]})
@click.argument("case", type=click.Path(dir_okay=False))
@click.option(
    "--mesh",
    "mesh_path",
    type=click.Path(dir_okay=False),
    default=None,
    help="mesh.h5 to use (default: build/cache from the case's [mesh]).",
)
@click.option(
    "--out",
    type=click.Path(file_okay=False),
    default=None,
    help="output directory for mech.h5 / mech.xdmf (default: CASE-out).",
)
@click.option(
    "--coupled",
    type=click.Path(file_okay=False),
    default=None,
    help="FIFO directory of a coupled run (set by mldpm-run).",
)
@click.option(
    "--resume-from",
    type=int,
    default=None,
    help="restart a coupled run from its checkpoint at this sync point (mldpm-run --resume).",
)
def main(case, mesh_path, out, coupled, resume_from):
    """Run the explicit LDPM of CASE (a TOML case file)."""
    from ipc.runner import main_guard

    sys.exit(main_guard(lambda: run(case, mesh_path, out, coupled, resume_from)))


if __name__ == "__main__":  # pragma: no cover
    main()
