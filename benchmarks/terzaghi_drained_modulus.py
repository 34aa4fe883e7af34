"""The drained stiffness of a Terzaghi column, and a coupled run against it.

Part 1: mechanics alone on the mesh of a Terzaghi mode-1 case (``[case] mode =
"mech"``, b = 0, the case's supports, load and damping, run to 4 ms of
mechanical time: static), the top settlement (mean of the top nodes, as the
post-processor) over the continuum ``t* L / H`` of the LDPM's E(E0, alpha),
nu(alpha). That ratio is the column's own drained softening ``f``.

Part 2 (with RUN_DIR, a finished coupled mode-1 run of the same case): its top
settlement at the output times against the analytical solution with Table 1's
E0 and with ``E0 / f``, i.e. with the column's measured drained modulus. What
is left with ``E0 / f`` is the consolidation itself (flow, coupling), with the
LDPM's elastic calibration taken out (docs/verification/terzaghi.md, deck mesh).

    python benchmarks/terzaghi_drained_modulus.py cases/paper_terzaghi.toml [RUN_DIR]
"""

from __future__ import annotations

import copy
import dataclasses
import json
import sys
from pathlib import Path

# run as a script: the repository, not this folder (benchmarks/mesh_gen.py), on the path
sys.path[:] = [q for q in sys.path if Path(q or ".").resolve() != Path(__file__).resolve().parent]
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from coupler_cli.analytical import terzaghi_settlement  # noqa: E402
from coupler_cli.post.terzaghi import Setup, read_setup  # noqa: E402
from mech_solver.solver import MechSolver  # noqa: E402
from mesh_gen.cache import mesh_for_case  # noqa: E402
from mldpm_case import Case  # noqa: E402
from mldpm_case import writer as tomlwrite  # noqa: E402

T_STATIC = 4.0e-3  # [s, mech time]: the load ramp (1 ms) + ~3 settling times of the damping


def drained_factor(path: str) -> tuple[float, Setup]:
    """(f, the case's Terzaghi set-up as the post-processor reads it)."""
    full = Case.load(path)
    setup = read_setup(full)
    if setup.mode != 1:
        raise SystemExit(f"{path}: [post] mode = {setup.mode}; this needs a mode-1 case")
    data = copy.deepcopy(full.data)
    data.pop("sweep", None)
    data.pop("post", None)
    data.setdefault("case", {})["mode"] = "mech"
    data["biot"]["b"] = 0.0
    data["coupling"].update(t_sim=T_STATIC, n_sync=4)
    data["coupling"].pop("output_times", None)
    case = Case.from_text(tomlwrite.dumps(data), path)
    mesh, _ = mesh_for_case(case)
    t_star = setup.load
    top = mesh.node_sets[setup.top]
    x = mesh.particles.coords
    L = float(x[:, 2].max() - x[:, 2].min())
    s = MechSolver(case, mesh)
    s.initialize()
    u = []
    for t in (0.75 * T_STATIC, T_STATIC):
        s.advance_to(t)
        u.append(-float(s.state.u[top, 2].mean()))
    H = setup.constants.oedometric_modulus
    f = u[-1] / (t_star * L / H)
    print(
        f"{path}: mechanics alone, drained settlement {u[-1] * 1e6:.3f} um "
        f"(change over the last ms {abs(u[1] / u[0] - 1):.1e}), t* L / H = "
        f"{t_star * L / H * 1e6:.3f} um: f = {f:.4f}"
    )
    return f, setup


def against_run(run_dir: str, f: float, setup: Setup) -> None:
    e = json.loads((Path(run_dir) / "errors.json").read_text())
    c0 = setup.constants  # E(E0, alpha) scales with E0 at fixed nu(alpha)
    for label, c in (
        ("E0 (Table 1)", c0),
        (f"E0 / {f:.4f} (measured)", dataclasses.replace(c0, E=c0.E / f)),
    ):
        errs = []
        for t in e["times"]:
            ref = float(
                terzaghi_settlement(
                    t["time_s"], c, mode=1, load=setup.load, L=e["L_m"], rise_time=setup.rise_time
                )
            )
            errs.append(100.0 * (t["settlement_m"] / ref - 1.0))
        print(
            f"{run_dir}: settlement error vs the reference with {label}: "
            + ", ".join(f"{x:+.2f}" for x in errs)
            + " % at t/t_sim = "
            + ", ".join(f"{t['fraction']:g}" for t in e["times"])
        )


if __name__ == "__main__":
    f, setup = drained_factor(sys.argv[1])
    if len(sys.argv) > 2:
        against_run(sys.argv[2], f, setup)
    print(json.dumps({"drained_softening": f}))
