"""The memory budget per facet of each solver process, broken down (issue 15.3).

Each solver is built the way ``mldpm-mech`` / ``mldpm-flow`` build it (mesh read
from the file, solver constructed with an output folder, a few steps or one
implicit step taken so that the kernels, the writer and the linear solver have
allocated what a run holds), in its own process as in a coupled run. Then every
numpy array reachable from the solver object is found (views counted once, on
their base) and filed under what it is for::

    python benchmarks/memory_budget.py CASE [--mesh mesh.h5] [--steps 20] [--json FILE]

Printed per process: bytes per facet (mechanics) or per flow node (flow) and
the total per category, the arrays' sum beside the process's RSS growth over
the same phases (the rest is the interpreter, numba's compiled code, h5py and
allocator slack), and the peak RSS.
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

# path keywords -> category, first match wins (paths are attribute chains from the solver)
RULES = {
    "mech": [
        ("mesh.flow", "mesh: flow lattice (unused by the mechanics)"),
        ("mesh.", "mesh kept (particles, tets, node sets)"),
        ("history", "facet history (law state)"),
        ("facets._", "facet scratch (force slabs, CSR)"),
        ("facets.strain", "facet record (strains, tractions, openings for output/coupling)"),
        ("facets.traction", "facet record (strains, tractions, openings for output/coupling)"),
        ("facets.opening", "facet record (strains, tractions, openings for output/coupling)"),
        ("facets.volumetric", "facet record (strains, tractions, openings for output/coupling)"),
        ("facets.", "facet geometry (packed frames, areas, lengths, tet gradients, local pairs)"),
        ("state.", "kinematics (dof, velocity, force, energies)"),
        ("mass", "kinematics (dof, velocity, force, energies)"),
        ("writer", "output buffers"),
        ("", "loads, bcs and the rest"),
    ],
    "flow": [
        ("model.linear", "linear solver (AMG hierarchy / factor)"),
        ("model.pattern", "matrix pattern and assembly workspace"),
        ("model._ws", "matrix pattern and assembly workspace"),
        ("model._diag_pos", "matrix pattern and assembly workspace"),
        ("model._setup_data", "linear solver (AMG hierarchy / factor)"),
        ("geom", "flow geometry (volumes, areas, lengths, element-node maps)"),
        ("model.darcy_area", "flow geometry (volumes, areas, lengths, element-node maps)"),
        ("inputs_", "mechanics inputs (openings, strains: previous and latest)"),
        ("writer", "output buffers"),
        ("", "pressures, crack fields and the rest"),
    ],
}


def rss_bytes() -> int:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) * 1024
    return 0


def peak_bytes() -> int:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def arrays_of(root, name: str = "", depth: int = 0, seen=None, out=None):
    """(path, nbytes) of every ndarray reachable from ``root``; a view counts on its base."""
    if seen is None:
        seen, out = set(), []
    if depth > 8 or id(root) in seen:
        return out
    seen.add(id(root))
    if isinstance(root, np.ndarray):
        base = root
        while isinstance(base.base, np.ndarray):
            base = base.base
        if id(base) not in seen or base is root:
            seen.add(id(base))
            out.append((name, int(base.nbytes)))
        return out
    if isinstance(root, (str, bytes, int, float, bool, type(None), Path)):
        return out
    if isinstance(root, dict):
        items = [(str(k), v) for k, v in root.items()]
    elif isinstance(root, (list, tuple)):
        fields = getattr(root, "_fields", None)
        items = (
            list(zip(fields, root, strict=True))
            if fields
            else [(str(i), v) for i, v in enumerate(root)]
        )
    elif hasattr(root, "__dict__") or hasattr(root, "__slots__"):
        d = dict(getattr(root, "__dict__", {}))
        for s in getattr(type(root), "__slots__", ()):
            if hasattr(root, s):
                d[s] = getattr(root, s)
        if type(root).__module__.split(".")[0] not in (
            "mech_solver",
            "flow_solver",
            "mesh_gen",
            "ipc",
            "mldpm_case",
            "scipy",
            "pyamg",
        ):
            return out
        items = list(d.items())
        if type(root).__module__.startswith("scipy.sparse"):
            items = [(k, v) for k, v in items if isinstance(v, np.ndarray)]
    else:
        return out
    for k, v in items:
        arrays_of(v, f"{name}.{k}" if name else k, depth + 1, seen, out)
    return out


def categorise(role: str, arrays) -> dict[str, int]:
    cats: dict[str, int] = defaultdict(int)
    for path, nb in arrays:
        for key, cat in RULES[role]:
            if key in path:
                cats[cat] += nb
                break
    return dict(cats)


def _biggest(arrays, n=6):
    return sorted(arrays, key=lambda a: -a[1])[:n]


def _case(case_file: str, sections):
    import flow_solver.case  # noqa: F401  (the section readers register on import)
    import ipc.schedule  # noqa: F401
    import mech_solver.settings  # noqa: F401
    import mesh_gen.params  # noqa: F401
    from mldpm_case import load

    return load(case_file, sections)


def run_role(role: str, case_file: str, mesh_file: str, steps: int) -> dict:
    from mesh_gen.io import read_mesh

    rss0 = rss_bytes()
    case = _case(case_file, (role, "coupling"))
    mesh = read_mesh(mesh_file)
    rss_mesh = rss_bytes()
    out = tempfile.mkdtemp(prefix=f"mldpm-mem-{role}-")
    t0 = time.perf_counter()
    if role == "mech":
        from mech_solver.solver import MechSolver

        s = MechSolver(case, mesh, out_dir=out)
        s.initialize()
        s.advance_to(steps * s.dt)
        s.write_output()
        n = mesh.facets.n
    else:
        from flow_solver.solver import FlowSolver

        s = FlowSolver(case, mesh, out)
        s.initialize()
        s.advance_to(float(s.schedule.sync_times[1]))
        s.write_output()
        n = mesh.flow.n_nodes
    wall = time.perf_counter() - t0
    counts = {
        "particles": int(mesh.particles.n),
        "tets": int(mesh.tets.n),
        "facets": int(mesh.facets.n),
    }
    del mesh, case  # as the CLIs do once the solver is built
    gc.collect()
    rss_end = rss_bytes()
    arrays = arrays_of(s, "")
    total = sum(nb for _, nb in arrays)
    return {
        "role": role,
        "n": int(n),
        "unit": "facet" if role == "mech" else "flow node",
        "categories": categorise(role, arrays),
        "arrays_total": total,
        "rss_start": rss0,
        "rss_after_mesh_read": rss_mesh,
        "rss_end": rss_end,
        "peak_rss": peak_bytes(),
        "wall_s": wall,
        "biggest": _biggest(arrays),
        "mesh_counts": counts,
    }


def report(r: dict) -> str:
    n, u = r["n"], r["unit"]
    lines = [
        f"{r['role']}: {n:,} {u}s ({r['mesh_counts']['facets']:,} facets, "
        f"{r['mesh_counts']['tets']:,} tets); set-up and steps {r['wall_s']:.1f} s",
        f"  {'category':<72}{'MB':>9}{'B/' + u:>12}",
    ]
    for cat, nb in sorted(r["categories"].items(), key=lambda kv: -kv[1]):
        lines.append(f"  {cat:<72}{nb / 1e6:9.1f}{nb / n:12.0f}")
    t = r["arrays_total"]
    grow = r["rss_end"] - r["rss_start"]
    lines.append(f"  {'arrays held by the solver':<72}{t / 1e6:9.1f}{t / n:12.0f}")
    lines.append(
        f"  {'RSS growth (mesh read, set-up, steps, mesh released)':<72}{grow / 1e6:9.1f}"
        f"{grow / n:12.0f}"
    )
    lines.append(
        f"  {'peak RSS of the process':<72}{r['peak_rss'] / 1e6:9.1f}{r['peak_rss'] / n:12.0f}"
    )
    lines.append(
        "  largest arrays: " + ", ".join(f"{p} {nb / 1e6:.1f} MB" for p, nb in r["biggest"])
    )
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("case")
    ap.add_argument("--mesh", help="mesh.h5 (default: the case's mesh from the cache)")
    ap.add_argument("--steps", type=int, default=20, help="explicit steps of the mechanics")
    ap.add_argument("--role", choices=("mech", "flow"), help=argparse.SUPPRESS)
    ap.add_argument("--json", help="write the figures here")
    a = ap.parse_args(argv)
    if a.role:
        print(json.dumps(run_role(a.role, a.case, a.mesh, a.steps)))
        return 0
    mesh = a.mesh
    if mesh is None:
        from mesh_gen.cache import mesh_for_case

        _, mesh = mesh_for_case(_case(a.case, ("mesh",)))
    results = []
    for role in ("mech", "flow"):
        p = subprocess.run(
            [
                sys.executable,
                __file__,
                a.case,
                "--mesh",
                str(mesh),
                "--role",
                role,
                "--steps",
                str(a.steps),
            ],
            capture_output=True,
            text=True,
            env=dict(os.environ, OPENBLAS_NUM_THREADS="1"),
        )
        if p.returncode != 0:
            sys.stderr.write(p.stderr)
            return 1
        r = json.loads(p.stdout.strip().splitlines()[-1])
        results.append(r)
        print(report(r), flush=True)
    if a.json:
        Path(a.json).write_text(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
