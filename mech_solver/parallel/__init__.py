"""The explicit LDPM on MPI ranks (issue 15): partition, halo, distributed solver.

- :mod:`.partition` -- METIS (pymetis) or RCB particle partitions and their quality;
- :mod:`.halo` -- a rank's local numbering and the one ghost exchange per step;
- :mod:`.solver` -- :class:`~.solver.DistributedMechSolver`;
- :mod:`.cli` -- ``mpiexec -n N python3 -m mech_solver.parallel CASE [--mesh] [--out]``,
  and :func:`.cli.mpiexec_command`, the command line an orchestrator launches.

Needs the ``mpi`` extra (``pip install 'mldpm[mpi]'``: mpi4py, the mpich wheel, pymetis).
"""

from __future__ import annotations
