"""``mldpm-run CASE [--out DIR] [--sweep] [--check] [--resume DIR]``: the command line.

One run is :mod:`coupler_cli.run` (validate, mesh, launch, watch, collect), the
process supervision :mod:`coupler_cli.supervisor`, the sweep :mod:`coupler_cli.sweep`;
their public names are importable from here as well.
"""

from __future__ import annotations

import logging
import sys
from pathlib import Path

import click

from ipc import log
from ipc.errors import EXIT_CASE, EXIT_FAILED, EXIT_OK
from mldpm_case import Case, CaseError
from mldpm_case.config import read_common

from . import post as _post  # noqa: F401  (mldpm-post's package, as before)
from .run import (  # noqa: F401  (the public API of mldpm-run, importable from here)
    DEFAULT_MODULES,
    ROLES,
    Plan,
    check_plan,
    read_case_section,
    resume_point,
    run_case,
    validate,
)
from .supervisor import (  # noqa: F401
    FIFO_PREFIX,
    GRACE,
    LOCK_NAME,
    SELF_EXIT,
    Child,
    Display,
    claim_out_dir,
    clean_stale_fifo_dirs,
    restrict_umask,
    write_atomic,
)
from .sweep import run_sweep, sweep_variants  # noqa: F401

_log = logging.getLogger(__name__)


# ---------------------------------------------------------------------- CLI
@click.command(context_settings={"help_option_names": ["-h", "--help"]})
@click.argument("case_file", metavar="CASE", type=click.Path(dir_okay=False))
@click.option(
    "--out",
    "out",
    type=click.Path(file_okay=False),
    default=None,
    help="Results folder (default: results/<case name>).",
)
@click.option("--sweep", is_flag=True, help="Run every variant of the case's [sweep] table.")
@click.option("--mech-module", default=DEFAULT_MODULES["mech"], hidden=True)
@click.option("--flow-module", default=DEFAULT_MODULES["flow"], hidden=True)
@click.option("--pythonpath", multiple=True, hidden=True)
@click.option(
    "--resume",
    "resume_dir",
    type=click.Path(file_okay=False),
    default=None,
    help="Continue the run in this folder from its last checkpoint ([coupling] checkpoint_every).",
)
@click.option(
    "--mech-ranks",
    type=int,
    default=None,
    metavar="N",
    help="Run the mechanics on N MPI ranks (mpiexec -n N; overrides [parallel] "
    "mech_ranks; default 1, the serial solver). Needs the mpi extra.",
)
@click.option(
    "--check",
    "check_only",
    is_flag=True,
    help="Validate everything and print the plan and its estimated size and cost; "
    "run nothing (exit code as a run that would fail: 3 for a bad case).",
)
def main(
    case_file, out, sweep, mech_module, flow_module, pythonpath, resume_dir, mech_ranks, check_only
):
    """Run a coupled (or one-way) M-LDPM case: validate, mesh, launch both solvers."""
    log.setup()
    for p in pythonpath:
        if p not in sys.path:
            sys.path.insert(0, p)
    restrict_umask()
    try:
        case = Case.load(case_file)
    except CaseError as exc:
        _log.error(f"error: {exc}")
        sys.exit(EXIT_CASE)
    if check_only:
        modules = {"mech": mech_module, "flow": flow_module}
        try:
            variants = sweep_variants(case) if sweep and case.has("sweep") else [({}, None)]
            for values, variant in variants:
                vcase = case
                if variant is not None:
                    vcase = variant
                    _log.info(f"variant {values}:")
                for line in check_plan(validate(vcase, modules, mech_ranks)):
                    _log.info(("  " if values else "") + line)
        except CaseError as exc:
            _log.error(f"error: {exc}")
            sys.exit(EXIT_CASE)
        _log.info("mldpm-run --check: the case is valid; nothing was run")
        sys.exit(EXIT_OK)
    if resume_dir is not None:
        if sweep or (out is not None and Path(out) != Path(resume_dir)):
            _log.error(
                "error: --resume RUN_DIR is the results folder; do not combine it with "
                "--sweep or another --out"
            )
            sys.exit(EXIT_CASE)
        out = resume_dir
    if out is None:
        try:
            name = read_common(case)["name"]
        except CaseError as exc:
            _log.error(f"error: {exc}")
            sys.exit(EXIT_CASE)
        out = Path("results") / name
    modules = {"mech": mech_module, "flow": flow_module}
    try:
        if sweep:
            code = run_sweep(case, Path(out), modules, pythonpath, mech_ranks=mech_ranks)
        else:
            code = run_case(
                case,
                Path(out),
                modules,
                pythonpath,
                resume=resume_dir is not None,
                mech_ranks=mech_ranks,
            )
    except OSError as exc:  # a full disk outside what run_case reports itself
        _log.error(f"error: {exc.filename or out}: {exc.strerror or exc}")
        code = EXIT_FAILED
    sys.exit(code)


if __name__ == "__main__":
    main()
