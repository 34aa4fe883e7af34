"""Seconds per backward-Euler step of the flow lattice, by size and linear solver.

For structured dual lattices (flow_solver.synthetic) of about 10k, 100k and 1M
flow nodes, and for each linear solver (``direct``, ``cg-jacobi``,
``cg-amg``; ``auto`` is reported as the choice it resolves to), this times:

* ``assembly``  -- one residual + Jacobian assembly (numba element loop);
* ``cracks``    -- crack volumes and cubic-law conductances of all elements;
* ``setup``     -- factorization (direct) or preconditioner set-up (CG; for
  ``cg-amg`` a refresh of the hierarchy, a build with ``--amg-refresh off``);
* ``solve``     -- one linear solve (to cg_rtol = 1e-10) of the first Newton
  system of a step whose Dirichlet values moved by 1 %;
* ``step``      -- a whole backward-Euler step (``FlowSolver.substep``:
  Newton with assemblies, solves, commit, boundary fluxes) without changing
  openings, after a first step has set the solver up (the steady state of a
  run); ``step_crack_opens`` -- the step whose planar crack across the middle
  opens (0 -> 2 um: a new set-up), and ``step_cracked`` -- best of the next
  ``--repeat`` steps, the crack widening 2 um each (new cubic-law
  conductances and crack storage; ``cg-amg`` refreshes its hierarchy, or
  builds it from scratch with ``--amg-refresh off``: the before/after of
  docs/linear-solvers.md); ``cracked_setups`` counts their set-ups.

``--solvers`` may include ``petsc`` (flow_solver/petsc.py, needs petsc4py).

The problem is the paper's Terzaghi flow (Table 1: kappa_0 = 1.97e-20 m^2,
mu_f = 8.9e-4 Pa s, M_b = 6.1728e10 Pa, K_f = 2.15e9 Pa, b = 0), cells of
h = 10 mm (d_min of the paper's prism), p = 1 MPa on ``left``, 0 on ``right``,
dt = 13,500 s (the paper's t_f = 864,000 s over 64 flow steps), which makes
c dt / h^2 = 184: a diffusion-dominated step, the hard case for Jacobi-CG.
The slightly compressible fluid makes Newton take two iterations per step.

The direct solver is skipped above ``--direct-max`` (20k) unknowns (its fill on a
3-D lattice: about 50 s and 1.5 GB at 100k). Run under the shared lock:
``flock /tmp/mldpm-heavy.lock python benchmarks/flow_step.py``.
Last printed line: one JSON object with all figures.

A second table does the same on an LDPM mesh (``--ldpm-dmin``, default 7 mm:
the Terzaghi prism of the paper at about 15k tets), whose irregular element
conductances are what the solver meets in practice: seconds per step of the
Terzaghi flow (b = 0, p = 1 MPa on left) for each solver, and the lattice's
apparent permeability (steady flow between left and right over the continuum
value; docs/flow-solver.md).

Usage: python benchmarks/flow_step.py [--sizes 20,45,98] [--solvers direct,cg-jacobi,cg-amg,petsc]
       [--amg-refresh on,off] [--ldpm-dmin 0.007]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

import numpy as np  # noqa: E402

from flow_solver import linalg  # noqa: E402
from flow_solver.assembly import StepInputs  # noqa: E402
from flow_solver.solver import FlowSolver  # noqa: E402
from flow_solver.synthetic import crack_plane_facets, structured_lattice  # noqa: E402
from mldpm_case import Case  # noqa: E402

H = 0.01
DT = 13_500.0
CASE = """
[coupling]
t_sim = 1.0
[biot]
b = 0.0                         # Biot coefficient [-], shared by [mech] and [flow]

[flow]
[flow.material]
rho_f = 1000.0
mu_f = 8.9e-4
K_f = 2.15e9
kappa_0 = 1.97e-20
M_b = 6.1728e10
[flow.solver]
linear = "{linear}"
[[flow.bc]]
set = "left"
kind = "pressure"
value = 1.0e6
[[flow.bc]]
set = "right"
kind = "pressure"
value = 0.0
"""


def best(fn, repeat: int) -> float:
    """Least wall time of ``repeat`` calls [s]."""
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return min(out)


def measure(n: int, linear: str, repeat: int, amg_refresh: bool = True) -> dict:
    lat = structured_lattice(n, n, n, H)
    g = lat.geometry
    case = Case.from_text(CASE.format(linear=linear))
    solver = FlowSolver(case, g, None)
    solver.initialize()
    model = solver.model
    if hasattr(model.linear, "refresh"):
        model.linear.refresh = amg_refresh
    crack = crack_plane_facets(lat, 0, n // 2)
    openings = {"delta": 0.0}

    def inputs_at(_t):
        o = np.zeros(g.n_facets)
        o[crack] = openings["delta"]
        return o, np.zeros(g.n_tets)

    solver.inputs_at = inputs_at
    t = {"now": 0.0}

    def step():
        t["now"] += DT
        solver.substep(t["now"])

    step()  # compiles, sets the solver up
    row = {
        "n_cells": n,
        "nodes": g.n_nodes,
        "elements": g.n_elements,
        "unknowns": model.pattern.n_free,
        "linear": model.backend,
    }
    if hasattr(model.linear, "refresh"):
        row["linear"] += "" if amg_refresh else "/build"
    row["step"] = best(step, repeat)
    row["newton"] = solver.last_newton.iterations
    row["cg_iterations"] = model.linear.last_iterations

    def cracked_step():
        openings["delta"] += 2e-6
        step()

    before = model.linear.stats()
    times = []
    for _ in range(repeat + 1):  # the first opens the crack (0 -> 2 um): a new set-up
        t0 = time.perf_counter()
        cracked_step()
        times.append(time.perf_counter() - t0)
    after = model.linear.stats()
    row["step_crack_opens"] = times[0]
    row["step_cracked"] = min(times[1:])
    row["newton_cracked"] = solver.last_newton.iterations
    row["cracked_setups"] = {
        k: after[k] - before[k] for k in ("setups", "builds", "refreshes") if k in after
    }
    row["cracks"] = best(lambda: model.cracks(inputs_at(0)[0]), repeat)
    # a representative Newton system: the first one of a step from the current state
    p_old = solver.p.copy()
    stepin = StepInputs(
        p_old=p_old,
        ev_old=solver.ev,
        ev_new=solver.ev,
        vc_old=solver.vc,
        vc_new=solver.vc,
        crack_cond=solver.kc,
        dt=DT,
    )
    p = p_old.copy()
    p[model.pattern.status == 1] *= 1.01  # Dirichlet values move
    row["assembly"] = best(lambda: model.evaluate(p, stepin), repeat)
    J = model.pattern.matrix(model._ws["data"])
    rhs = -model._ws["residual"][model.pattern.free_nodes].copy()
    lin = model.linear
    row["setup"] = best(lambda: lin.setup(J), repeat)
    row["solve"] = best(lambda: lin.solve(rhs), repeat)
    row["cg_iterations_solve"] = lin.last_iterations
    return row


LDPM_CASE = """
[mesh]
geometry = "prism"
seed = 1
size = [0.5, 0.1, 0.1]
[mesh.aggregates]
d_min = {d}
d_max = {d2}
n_F = 0.5
volume_fraction = 0.56
[coupling]
t_sim = {t_sim}
n_sync = {n}
[biot]
b = 0.0                         # Biot coefficient [-], shared by [mech] and [flow]

[flow]
conductance_area = "{area}"
[flow.material]
rho_f = 1000.0
mu_f = 8.9e-4
K_f = {K_f}
kappa_0 = 1.97e-20
M_b = 6.1728e10
[flow.solver]
linear = "{linear}"
[[flow.bc]]
set = "left"
kind = "pressure"
value = 1.0e6
{extra}
"""


def ldpm(d_min: float, solvers: list[str], n_steps: int = 5, area: str = "projected") -> dict:
    """Seconds per Terzaghi step on an LDPM prism, per solver; apparent permeability.

    ``area``: the case's ``[flow] conductance_area`` (docs/case-flow.md)."""
    from ipc.runner import run_standalone
    from ipc.schedule import Schedule
    from mesh_gen.build import build_mesh

    def solver_for(linear, t_sim, n, K_f="2.15e9", extra=""):
        case = Case.from_text(
            LDPM_CASE.format(
                d=d_min,
                d2=2 * d_min,
                t_sim=t_sim,
                n=n,
                K_f=K_f,
                linear=linear,
                extra=extra,
                area=area,
            )
        )
        return FlowSolver(case, mesh, None), Schedule.from_case(case)

    mesh = build_mesh(
        Case.from_text(
            LDPM_CASE.format(
                d=d_min, d2=2 * d_min, t_sim=1, n=1, K_f=1, linear="auto", extra="", area=area
            )
        )
    )
    out = {
        "d_min": d_min,
        "conductance_area": area,
        "tets": mesh.tets.n,
        "nodes": mesh.flow.n_nodes,
    }
    right = '[[flow.bc]]\nset = "right"\nkind = "pressure"\nvalue = 0.0\n'
    s, sch = solver_for("auto", 1e15, 1, K_f="inf", extra=right)
    run_standalone(s, sch)
    out["kappa_app"] = s.boundary_fluxes()["right"] / (1.97e-20 / 8.9e-4 * 1e6 / 0.5 * 0.01)
    for lin in solvers:
        s, sch = solver_for(lin, n_steps * 7300.0, n_steps)
        t0 = time.perf_counter()
        run_standalone(s, sch)
        st = s.model.linear.stats()
        out[lin] = {
            "step": (time.perf_counter() - t0) / n_steps,
            "cg_iterations_per_solve": st["iterations"] / max(st["solves"], 1),
            "setups": st["setups"],
            "newton": s.newton_total / n_steps,
        }
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="20,45,98", help="cells per edge (nodes ~ n^3 + 6 n^2)")
    ap.add_argument("--solvers", default="direct,cg-jacobi,cg-amg")
    ap.add_argument(
        "--direct-max",
        type=int,
        default=20_000,
        help="skip the direct solver above this many unknowns",
    )
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument(
        "--amg-refresh",
        default="on",
        help="cg-amg set-up of a changed matrix: 'on' (Galerkin refresh of the "
        "kept hierarchy), 'off' (built from scratch), or 'on,off'",
    )
    ap.add_argument(
        "--ldpm-dmin",
        type=float,
        default=0.007,
        help="d_min [m] of the LDPM prism of the second table (0: skip)",
    )
    ap.add_argument(
        "--ldpm-areas",
        default="projected,orthogonal",
        help="[flow] conductance_area values of the LDPM table",
    )
    args = ap.parse_args()
    sizes = [int(s) for s in args.sizes.split(",")]
    solvers = [s for s in args.solvers.split(",") if s]
    if linalg.pyamg is None and "cg-amg" in solvers:
        print("pyamg not installed: skipping cg-amg")
        solvers.remove("cg-amg")
    rows = []
    cols = (
        "nodes",
        "linear",
        "assembly",
        "cracks",
        "setup",
        "solve",
        "step",
        "step_crack_opens",
        "step_cracked",
        "newton",
        "cg_iterations",
    )
    print(" ".join(f"{c:>12s}" for c in cols))
    for n in sizes:
        for s in solvers:
            if s == "direct" and n**3 > args.direct_max:
                continue
            modes = [m == "on" for m in args.amg_refresh.split(",")] if s == "cg-amg" else [True]
            for refresh in modes:
                row = measure(n, s, args.repeat, refresh)
                rows.append(row)
                print(
                    " ".join(
                        f"{row[c]:>12.4g}" if isinstance(row[c], float) else f"{row[c]:>12}"
                        for c in cols
                    ),
                    flush=True,
                )
        auto = linalg.resolve_backend("auto", n**3)
        print(f"  auto at {n**3} unknowns -> {auto}")
    lrows = []
    for area in (a for a in args.ldpm_areas.split(",") if a and args.ldpm_dmin > 0):
        lrow = ldpm(args.ldpm_dmin, solvers, area=area)
        lrows.append(lrow)
        print(
            f"LDPM prism d_min = {lrow['d_min']} m, conductance_area = {area!r}: "
            f"{lrow['tets']} tets, {lrow['nodes']} flow nodes, apparent permeability "
            f"{lrow['kappa_app']:.4f} kappa_0"
        )
        for s in solvers:
            r = lrow[s]
            print(
                f"  {s:>10s}: {r['step']:.4f} s/step, {r['newton']:.1f} Newton/step, "
                f"{r['cg_iterations_per_solve']:.0f} CG it/solve, {r['setups']} set-ups"
            )
    print(
        json.dumps(
            {
                "benchmark": "flow_step",
                "h": H,
                "dt": DT,
                "rows": rows,
                "ldpm": lrows,
                "auto": {str(n**3): linalg.resolve_backend("auto", n**3) for n in sizes},
            }
        )
    )


if __name__ == "__main__":
    main()
