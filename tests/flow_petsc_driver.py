"""The flow benchmark's problem (benchmarks/flow_step.py) run by any linear backend.

A structured lattice of ``n^3`` cells (h = 10 mm), the paper's Terzaghi flow
(p = 1 MPa on ``left``, 0 on ``right``, dt = 13,500 s, compressible fluid), a
few steps with closed cracks, then a few whose planar crack across the middle
widens by 2 um a step (new conductances: the preconditioner is set up again).
Used in-process by tests/test_flow_petsc.py and, for the distributed solve,
under ``mpiexec -n 2 python tests/flow_petsc_driver.py --out p.npy``: every rank
runs the flow, the PETSc matrix is split by rows; rank 0 writes the pressures.
"""

from __future__ import annotations

import argparse
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:0] = [os.path.join(HERE, ".."), os.path.join(HERE, "..", "benchmarks")]

import numpy as np  # noqa: E402

from flow_solver.solver import FlowSolver  # noqa: E402
from flow_solver.synthetic import crack_plane_facets, structured_lattice  # noqa: E402
from mldpm_case import Case  # noqa: E402


def run(linear: str, n: int = 16, steps: int = 3, cracked_steps: int = 3):
    """(pressures of all nodes after the last step, the linear solver's stats)."""
    import flow_step  # the benchmark's case text and constants

    lat = structured_lattice(n, n, n, flow_step.H)
    g = lat.geometry
    solver = FlowSolver(Case.from_text(flow_step.CASE.format(linear=linear)), g, None)
    solver.initialize()
    crack = crack_plane_facets(lat, 0, n // 2)
    delta = [0.0]

    def inputs_at(_t):
        opening = np.zeros(g.n_facets)
        opening[crack] = delta[0]
        return opening, np.zeros(g.n_tets)

    solver.inputs_at = inputs_at
    t = 0.0
    for k in range(steps + cracked_steps):
        if k >= steps:
            delta[0] += 2e-6
        t += flow_step.DT
        solver.substep(t)
    return solver.p.copy(), solver.model.linear.stats()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--linear", default="petsc")
    ap.add_argument("--n", type=int, default=16)
    ap.add_argument("--out", required=True, help=".npy file of the pressures (rank 0)")
    args = ap.parse_args()
    p, stats = run(args.linear, args.n)
    rank = 0
    if args.linear == "petsc":
        from petsc4py import PETSc  # already loaded by the backend

        rank = PETSc.COMM_WORLD.getRank()
    if rank == 0:
        np.save(args.out, p)
        print(stats, flush=True)


if __name__ == "__main__":
    main()
