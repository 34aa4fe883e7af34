"""Time and outcome of ``mldpm-calibrate measure`` and ``fit`` on the Terzaghi prism.

For each seed of the case: build (or reuse) the mesh, run the virtual tests with the
case's E0, alpha, b (the measured table), then fit E0 and alpha on the first seed so
that the relaxed lattice has the target E, nu (default: the affine E(E0, alpha),
nu(alpha) of the case, i.e. the constants the analytical references assume) and check
the fitted pair on the other seeds. Prints one table per seed and, last, one JSON line.

    python benchmarks/calibrate_terzaghi.py [CASE] [--ci] [--seeds 1,2,3] [--E E --nu NU]

``--ci`` uses the CI resolution (d_min 20 mm, d_max 40 mm).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

# run as a script: the repository, not this folder (benchmarks/mesh_gen.py), on the path
sys.path[:] = [q for q in sys.path if Path(q or ".").resolve() != Path(__file__).resolve().parent]
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from coupler_cli.calibrate import affine_constants, fit_elastic, lattice, measure  # noqa: E402
from coupler_cli.calibrate.cli import format_table  # noqa: E402
from mech_solver.settings import read_settings  # noqa: E402
from mesh_gen.cache import mesh_for_case  # noqa: E402
from mldpm_case import Case  # noqa: E402


def case_text(path: str, seed: int, ci: bool) -> str:
    text = Path(path).read_text()
    lines = []
    for ln in text.splitlines(keepends=True):
        key = ln.split("=")[0].strip()
        if key == "seed":
            ln = f"seed = {seed}\n"
        elif ci and key == "d_min":
            ln = "d_min = 0.020\n"
        elif ci and key == "d_max":
            ln = "d_max = 0.040\n"
        lines.append(ln)
    return "".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("case", nargs="?", default="cases/terzaghi_mode1.toml")
    ap.add_argument("--ci", action="store_true")
    ap.add_argument("--seeds", default="1,2,3")
    ap.add_argument("--E", type=float, default=None)
    ap.add_argument("--nu", type=float, default=None)
    a = ap.parse_args()
    seeds = [int(s) for s in a.seeds.split(",")]
    out: dict = {"case": a.case, "ci": a.ci, "seeds": {}}
    meshes = {}
    for seed in seeds:
        case = Case.from_text(case_text(a.case, seed, a.ci), a.case)
        mat = read_settings(case).material
        t0 = time.perf_counter()
        mesh, _ = mesh_for_case(case)
        t_mesh = time.perf_counter() - t0
        t0 = time.perf_counter()
        lat = lattice(mesh)
        m = measure(mesh, mat.E0, mat.alpha, mat.b, lat=lat)
        t_measure = time.perf_counter() - t0
        meshes[seed] = (mesh, lat)
        print(f"seed {seed}: mesh {t_mesh:.1f} s, measure {t_measure:.2f} s")
        print(format_table(m, mesh), flush=True)
        out["seeds"][seed] = {
            "measure_s": t_measure,
            "particles": mesh.particles.n,
            "facets": mesh.facets.n,
            **m.as_dict(),
        }
    aff = affine_constants(mat.E0, mat.alpha)
    E_t = a.E if a.E is not None else aff.E
    nu_t = a.nu if a.nu is not None else aff.nu
    mesh, lat = meshes[seeds[0]]
    t0 = time.perf_counter()
    r = fit_elastic(mesh, E_t, nu_t, lat=lat, progress=print)
    t_fit = time.perf_counter() - t0
    print(
        f"fit on seed {seeds[0]} to E = {E_t:.6g} Pa, nu = {nu_t:.5f}: E0 = {r.E0:.6g} Pa "
        f"({r.E0 / mat.E0:.4f} x the case's), alpha = {r.alpha:.5f}; "
        f"{len(r.evaluations)} evaluations, {t_fit:.2f} s"
    )
    checks = {}
    for seed in seeds:
        mesh, lat = meshes[seed]
        c = measure(mesh, r.E0, r.alpha, 0.0, lat=lat, biot=False, oedometer=False).measured
        checks[seed] = {"E_rel": c.E / E_t - 1.0, "nu_rel": c.nu / nu_t - 1.0}
        print(
            f"  seed {seed}: E {100 * checks[seed]['E_rel']:+.2f} %, "
            f"nu {100 * checks[seed]['nu_rel']:+.2f} %"
        )
    out["fit"] = {
        "seed": seeds[0],
        "E_target": E_t,
        "nu_target": nu_t,
        "E0": r.E0,
        "alpha": r.alpha,
        "evaluations": len(r.evaluations),
        "seconds": t_fit,
        "checks": checks,
    }
    print(json.dumps(out))


if __name__ == "__main__":
    main()
