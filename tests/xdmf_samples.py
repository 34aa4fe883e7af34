"""Every kind of ``.xdmf`` the project writes, made small and fast (for the reader tests).

``write_samples(d)`` writes into ``d``:

* ``mesh/mesh.xdmf`` -- the mesh export (``mldpm-mesh --xdmf``) of test_mech_case's prism;
* ``mech/mech.xdmf`` -- a standalone ``mldpm-mech`` run of that prism, 3 output frames;
* ``flow/flow.xdmf`` -- a standalone flow run on a 4x2x2 structured lattice, 3 frames.

and returns ``{name: path}``. Run as a script (``python3 tests/xdmf_samples.py DIR``)
it writes them for ``tests/paraview/check_xdmf.py``.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from reference.flow_reference import material_toml  # noqa: E402
from test_flow_inputs import CASE as FLOW_CASE  # noqa: E402
from test_mech_case import GOOD, MESH  # noqa: E402

from flow_solver import FlowSolver  # noqa: E402
from flow_solver.synthetic import structured_lattice  # noqa: E402
from ipc.runner import run_standalone  # noqa: E402
from mech_solver.cli import run as run_mech  # noqa: E402
from mesh_gen.build import build_mesh  # noqa: E402
from mesh_gen.io import write_mesh  # noqa: E402
from mesh_gen.xdmf import write_xdmf  # noqa: E402
from mldpm_case import Case  # noqa: E402

MECH_CASE = MESH + GOOD.replace("t_sim = 2.0e-5", "t_sim = 1.5e-5").replace(
    "n_sync = 2\nn_output = 2", "n_sync = 3\nn_output = 3"
)


def write_samples(root: str | Path) -> dict[str, Path]:
    root = Path(root)
    for sub in ("mesh", "mech", "flow"):
        (root / sub).mkdir(parents=True, exist_ok=True)
    mesh = build_mesh(Case.from_text(MECH_CASE))
    mesh_h5 = write_mesh(mesh, root / "mesh" / "mesh.h5")
    out = {"mesh": write_xdmf(mesh, root / "mesh" / "mesh.xdmf")}
    case = root / "mech" / "case.toml"
    case.write_text(MECH_CASE)
    run_mech(str(case), str(mesh_h5), str(root / "mech"), None)
    out["mech"] = root / "mech" / "mech.xdmf"
    lat = structured_lattice(4, 2, 2, 0.02)
    fcase = Case.from_text(FLOW_CASE.format(material=material_toml(b=0.5, kappa_0=1e-17), extra=""))
    solver = FlowSolver(fcase, lat.geometry, root / "flow")
    run_standalone(solver, solver.schedule)
    out["flow"] = root / "flow" / "flow.xdmf"
    return out


if __name__ == "__main__":
    for k, v in write_samples(sys.argv[1]).items():
        print(k, v)
