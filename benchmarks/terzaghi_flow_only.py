"""The flow lattice alone on a Terzaghi mesh: diffusion of p* from the top, no mechanics.

Part 2 (steady state): p* on the top, p = 0 on the base, long enough to be steady; the
flux through the column against kappa_0 A p* / (mu_f L) gives the lattice's effective
conductivity along the column, overall and from the slope of the interior pressures.

Runs the flow solver in-process on the mesh of a Terzaghi case (``[case] mode =
"flow"``, volumetric strain held at zero, p* = 1 MPa ramped over the case's rise time
on the top), and compares the binned tet-point pressures with the analytical
solution for storage 1/M_b alone (b = 0: c = kappa_0 M_b / mu_f). This isolates the
FLM's spatial discretisation from the coupling (docs/verification/terzaghi.md).

    python benchmarks/terzaghi_flow_only.py cases/terzaghi_mode1.toml
"""

from __future__ import annotations

import sys
from pathlib import Path

# run as a script: the repository, not this folder (benchmarks/mesh_gen.py), on the path
sys.path[:] = [q for q in sys.path if Path(q or ".").resolve() != Path(__file__).resolve().parent]
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import copy  # noqa: E402

import numpy as np  # noqa: E402

from coupler_cli.analytical import PoroelasticConstants, bin_profile, terzaghi_pressure  # noqa: E402
from flow_solver.solver import FlowSolver  # noqa: E402
from ipc.schedule import Schedule  # noqa: E402
from mesh_gen.cache import mesh_for_case  # noqa: E402
from mldpm_case import Case  # noqa: E402
from mldpm_case import writer as tomlwrite  # noqa: E402

P_STAR, T_RAMP = 1.0e6, 17280.0


def _flow_case(path: str, bcs: list[dict], coupling: dict | None = None) -> Case:
    """The case at ``path`` as a flow-only run with the given [[flow.bc]] (and [coupling])."""
    data = copy.deepcopy(Case.load(path).data)
    data.pop("sweep", None)
    data.setdefault("case", {})["mode"] = "flow"
    data["flow"]["bc"] = bcs
    if coupling:
        data["coupling"].update(coupling)
        data["coupling"].pop("output_times", None)
    return Case.from_text(tomlwrite.dumps(data), path)


def main(path: str) -> None:
    case = _flow_case(
        path,
        [
            {
                "set": "top",
                "kind": "pressure",
                "value": P_STAR,
                "history": "ramp",
                "rise_time": T_RAMP,
            }
        ],
    )
    mesh, _ = mesh_for_case(case)
    sch = Schedule.from_case(case)
    fs = FlowSolver(case, mesh, None, sch)
    fs.initialize()
    m = fs.cfg.material
    c = PoroelasticConstants(E=1.0, nu=0.0, b=0.0, M_b=m.M_b, mobility=m.kappa_0 / m.mu_f)
    nt = mesh.tets.n
    z = mesh.particles.coords[:, 2].max() - fs.geom.node_coords[:nt, 2]
    edges = np.linspace(0.0, 0.5, 11)
    print(
        f"{path}: {mesh.particles.n} particles, {nt} tets; c = kappa_0 M_b / mu_f = "
        f"{c.consolidation_coefficient:.4e} m^2/s"
    )
    for k in range(1, sch.n_steps + 1):
        fs.advance_to(sch.time(k))
        if sch.is_output(k):
            tf = sch.time(k) * sch.k_time
            pa = terzaghi_pressure(
                np.clip(z, 0, 0.5), tf, c, mode=2, load=P_STAR, L=0.5, rise_time=T_RAMP
            )
            _, pb, _ = bin_profile(z, np.stack([fs.p[:nt], pa], 1), edges)
            err = np.sqrt(np.mean((pb[:, 0] - pb[:, 1]) ** 2)) / P_STAR
            print(
                f"t/t_sim = {sch.time(k) / sch.t_sim:.4f}: rel. L2 {100 * err:.1f}%, base bin "
                f"p/p* = {pb[-1, 0] / P_STAR:.3f} (analytical {pb[-1, 1] / P_STAR:.3f})"
            )


def steady(path: str) -> None:
    case = _flow_case(
        path,
        [
            {"set": "top", "kind": "pressure", "value": P_STAR},
            {"set": "bottom", "kind": "pressure", "value": 0.0},
        ],
        {"t_sim": 1.0, "n_sync": 20},
    )
    mesh, _ = mesh_for_case(case)
    sch = Schedule.from_case(case)
    fs = FlowSolver(case, mesh, None, sch)
    fs.initialize()
    for k in range(1, sch.n_steps + 1):
        fs.advance_to(sch.time(k))
    m = fs.cfg.material
    x = mesh.particles.coords
    L = float(x[:, 2].max() - x[:, 2].min())
    area = float((x[:, 0].max() - x[:, 0].min()) * (x[:, 1].max() - x[:, 1].min()))
    q_ref = m.kappa_0 / m.mu_f * area * P_STAR / L
    q = abs(fs.boundary_fluxes()["bottom"])
    nt = mesh.tets.n
    z = fs.geom.node_coords[:nt, 2]
    sel = (z > 0.2 * L) & (z < 0.8 * L)
    slope = np.polyfit(z[sel], fs.p[:nt][sel], 1)[0]
    print(
        f"steady: flux / (kappa_0 A p*/(mu_f L)) = {q / q_ref:.3f}; interior conductivity "
        f"/ kappa_0 = {q / (q_ref * slope / (P_STAR / L)):.3f}"
    )


if __name__ == "__main__":
    main(sys.argv[1])
    steady(sys.argv[1])
