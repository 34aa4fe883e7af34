"""``[parallel]``: how many MPI ranks the mechanics of ``mldpm-run`` runs on.

::

    [parallel]
    mech_ranks = 2          # MPI ranks of the explicit LDPM (default 1: the serial solver)
    partition = "metis"     # "metis" (pymetis, the default) or "rcb"

``mldpm-run CASE --mech-ranks N`` overrides ``mech_ranks``. With one rank the
run is the serial ``python -m mech_solver`` (unchanged); with more it is
``mpiexec -n N python -m mech_solver.parallel`` (:func:`.cli.mpiexec_command`).
Importing this module needs neither mpi4py nor pymetis: a case can be read and
checked on a machine without the ``mpi`` extra; :func:`check_available` says
what is missing before a run would start.
"""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass

from mldpm_case import Case, CaseError, register_section

#: partitioners of :func:`mech_solver.parallel.partition.partition_particles`
PARTITIONERS = ("metis", "rcb")
#: the most ranks a case may ask for (a larger count is a slip, not a machine)
MAX_RANKS = 65536


@dataclass(frozen=True)
class ParallelSettings:
    #: MPI ranks of the explicit mechanics [-] (1: the serial solver)
    mech_ranks: int = 1
    #: particle partitioner, one of :data:`PARTITIONERS`
    partition: str = "metis"


def _read_section(case: Case, sections) -> ParallelSettings:
    sec = case.section("parallel")
    out = ParallelSettings(
        mech_ranks=sec.get_int("mech_ranks", ParallelSettings.mech_ranks, min=1, max=MAX_RANKS),
        partition=sec.get_str("partition", ParallelSettings.partition, choices=PARTITIONERS),
    )
    sec.reject_unknown()
    return out


def check_available(n_ranks: int, partition: str, where: str) -> None:
    """CaseError naming ``where`` (the key or option) if ``n_ranks > 1`` cannot run here."""
    if n_ranks <= 1:
        return
    need = ["mpi4py"] + (["pymetis"] if partition == "metis" else [])
    missing = [m for m in need if importlib.util.find_spec(m) is None]
    if missing:
        raise CaseError(
            f"{where} = {n_ranks}: the distributed mechanics needs "
            f"{', '.join(missing)}, not installed here; install the mpi extra "
            "(pip install 'mldpm[mpi]') or run with one rank"
        )


register_section("parallel", _read_section, "docs/case-coupling.md")
