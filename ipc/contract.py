"""What a solver must offer to be coupled (the paper's Fig. 3, preCICE-style).

Both ``mech_solver`` and ``flow_solver`` provide one class implementing
:class:`CoupledSolver`. The coupling loop in :mod:`ipc.schedule` drives it,
either through an in-memory peer (unit tests) or through the FIFO channel
(real runs, one process per solver)::

    info = solver.initialize()                   # init sync point
    for t_next in schedule.sync_times[1:]:
        send(solver.fields_out()); solver.fields_in(receive())   # exchange
        solver.advance_to(t_next)                 # subcycles internally
        solver.write_output()                     # if an output time was passed
    solver.finalize()

Time: the coupling clock is the *mechanical* time ``t_m`` [s]. The flow solver
works in physical time ``t_f = k_time * t_m`` (paper Sec. 4.3.2) and converts
itself; every time passed through this contract is ``t_m``.

Exchanged fields (names are the wire names, all float64, C-contiguous):

* mech -> flow: ``crack_opening_normal`` (n_facets,) [m], normal crack opening
  delta_N of every facet (Eq. 5); ``volumetric_strain`` (n_tets,) [-], e_V of
  every tet; ``pressure_applied`` (n_tets,) [Pa], the pore pressure the
  mechanics applied when it produced them (the fixed-stress split's lagged
  pressure; the implicit scheme's convergence test).
* flow -> mech: ``pressure`` (n_tets,) [Pa], the pore pressure of every tet point
  (compression positive), which acts on all 12 facets of the tet (Eq. 8).

Subcycling: the flow side ramps the mechanical inputs linearly from the values
of the previous sync point to the received ones across its substeps; the
mechanical side holds the received pressures constant over the coupling step.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

MECH_TO_FLOW = ("crack_opening_normal", "volumetric_strain", "pressure_applied")
FLOW_TO_MECH = ("pressure",)


class CoupledSolver(Protocol):
    #: "mech" or "flow"
    role: str

    def initialize(self) -> dict:
        """Set up the run; return the init-sync info to compare with the peer.

        Keys: ``role``, ``mesh_fingerprint``, ``counts`` (dict of particles, tets,
        facets, flow_elements), ``k_time``, ``sync_times`` (list of t_m),
        ``scheme`` ("jacobi" | "gauss-seidel"), ``biot_coefficient``.
        """
        ...

    def fields_out(self) -> dict[str, np.ndarray]:
        """The fields this side sends at the current sync point."""
        ...

    def fields_in(self, fields: dict[str, np.ndarray]) -> None:
        """Take the peer's fields of the current sync point."""
        ...

    def advance_to(self, t_mech: float) -> None:
        """Advance from the current sync time to ``t_mech``, subcycling inside."""
        ...

    def write_output(self) -> None:
        """Write the output frames due at the current time (no-op if none)."""
        ...

    def finalize(self) -> dict:
        """Close files; return a short summary (steps, wall time, ...)."""
        ...
