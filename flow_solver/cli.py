"""``mldpm-flow CASE [--mesh PATH] [--out DIR] [--coupled FIFO_DIR]``.

Standalone (one-way: the mechanical inputs come from ``[flow.mechanics]``) or,
with ``--coupled``, the flow side of a two-way run over the FIFOs in
FIFO_DIR (made by ``mldpm-run``). The case is validated before the mesh is
read and again against the mesh before the first step. Exit codes are those
of :mod:`ipc.errors` (3: invalid case, 1: solver failure, ...).
"""

from __future__ import annotations

import json
import logging
import os
import sys
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import click  # noqa: E402

from ipc import log  # noqa: E402
from ipc.errors import EXIT_OK, exit_code_for  # noqa: E402
from mldpm_case import CaseError  # noqa: E402

_log = logging.getLogger(__name__)


def run(
    case_file: str,
    mesh_path: str | None,
    out: str | None,
    coupled: str | None,
    resume_from: int | None = None,
) -> int:
    import ipc.schedule  # noqa: F401  (registers the [coupling] reader)
    from ipc.runner import run_coupled, run_standalone
    from mldpm_case import load, require

    from .solver import FlowSolver

    try:
        if not mesh_path:
            import mesh_gen.params  # noqa: F401  (registers the [mesh] reader)
        case = load(case_file, ("flow", "coupling") if mesh_path else ("mesh", "flow", "coupling"))
        require(case, "flow", "mldpm-flow")
        schedule = require(case, "coupling", "mldpm-flow")
        if mesh_path:
            from mesh_gen.io import MeshFileError, read_mesh

            try:
                mesh = read_mesh(mesh_path)
            except MeshFileError as exc:
                raise CaseError(f"--mesh {mesh_path}: {exc}") from None
        else:
            from mesh_gen.cache import mesh_for_case

            mesh, _ = mesh_for_case(case)
        out_dir = Path(out) if out else Path("out") / Path(case_file).stem
        solver = FlowSolver(case, mesh, out_dir, schedule)
        _log.info(
            f"[flow] {mesh.flow.n_nodes} flow nodes, {mesh.flow.n_elements} elements, "
            f"{solver.model.pattern.n_free} unknowns, linear solver {solver.model.backend}, "
            f"variant {solver.cfg.variant}; output {out_dir}"
        )
        del mesh  # the solver holds its geometry; the LDPM facets are not needed here
        if coupled:
            summary = run_coupled(solver, schedule, Path(coupled), "flow", resume_from=resume_from)
        else:
            summary = run_standalone(solver, schedule)
    except CaseError as exc:
        _log.error(f"[flow] error: {exc}")
        return exit_code_for(exc)
    except KeyboardInterrupt as exc:
        _log.info("[flow] interrupted")
        return exit_code_for(exc)
    except Exception as exc:  # the message matters more than the traceback
        _log.error(f"[flow] failed: {type(exc).__name__}: {exc}")
        return exit_code_for(exc)
    s = summary.get("solver", {})
    _log.info(
        f"[flow] done: {s.get('steps')} steps, {s.get('newton_iterations')} Newton iterations "
        f"(max {s.get('newton_max')} per step), mass-balance error {s.get('mass_error', 0):.2e}, "
        f"wall {summary.get('wall', 0):.2f} s"
    )
    (out_dir / "flow_summary.json").write_text(json.dumps(summary, indent=2, default=str))
    return EXIT_OK


@click.command(context_settings={"help_option_names": ["-h", "--help"]})
@click.argument("case_file", type=click.Path(dir_okay=False))
@click.option(
    "--mesh",
    "mesh_path",
    type=click.Path(dir_okay=False),
    default=None,
    help="mesh.h5 to use (default: build or reuse the cached mesh of [mesh])",
)
@click.option(
    "--out",
    type=click.Path(file_okay=False),
    default=None,
    help="output folder (default: out/<case name>)",
)
@click.option(
    "--coupled",
    type=click.Path(file_okay=False),
    default=None,
    help="FIFO folder of a two-way run (set by mldpm-run)",
)
@click.option(
    "--resume-from",
    type=int,
    default=None,
    help="restart a coupled run from its checkpoint at this sync point (mldpm-run --resume)",
)
def main(case_file, mesh_path, out, coupled, resume_from):
    """Run the Flow Lattice Model of CASE (TOML, SI units)."""
    log.setup()
    sys.exit(run(case_file, mesh_path, out, coupled, resume_from))


if __name__ == "__main__":  # pragma: no cover
    main()
