"""Time and outcome of ``mldpm-calibrate fit --ft --GF``, and the tension test's rate check.

1. The command itself on a case (default ``cases/terzaghi_mode1.toml``, r_st = 2.7):
   E, nu fitted on the case's mesh, sigma_t, l_t on the tension specimen of its grading
   with the case's seed, re-tested on two other seeds (``--check-seeds``).
2. The quasi-static check at the fitted parameters on the fitting seed: the same test
   with the top velocity reaching the peak strain over 20, 40 (the default) and 80
   wave transits: ft, GF, kinetic energy over work at the peak, top-bottom reaction
   difference at the peak, time.

Prints the command's output and, last, one JSON line. Heavy (minutes): run it under
the shared lock.

    python benchmarks/calibrate_strength.py [CASE] [--E 30e9 --nu 0.18 --ft 3e6 --GF 80]
    python benchmarks/calibrate_strength.py CASE --tension-only [--seed N] [--transits 40]

``--tension-only``: one virtual tension test (seconds) with CASE's own ``[mech.material]``
(e.g. a case written by the fit) on its grading, one JSON line.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

# run as a script: the repository, not this folder (benchmarks/mesh_gen.py), on the path
sys.path[:] = [q for q in sys.path if Path(q or ".").resolve() != Path(__file__).resolve().parent]
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from click.testing import CliRunner  # noqa: E402

from coupler_cli.calibrate.cli import main as calibrate  # noqa: E402
from coupler_cli.calibrate.tension import specimen_of, tension_test  # noqa: E402
from mldpm_case import from_text  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "case",
        nargs="?",
        default=str(Path(__file__).resolve().parent.parent / "cases" / "terzaghi_mode1.toml"),
    )
    ap.add_argument("--E", default="30e9")
    ap.add_argument("--nu", default="0.18")
    ap.add_argument("--ft", default="3e6")
    ap.add_argument("--GF", default="80")
    ap.add_argument("--r-st", default="2.7")
    ap.add_argument("--check-seeds", default="2,3")
    ap.add_argument("--tension-only", action="store_true")
    ap.add_argument("--seed", type=int, default=None)
    ap.add_argument("--transits", type=float, default=40.0)
    a = ap.parse_args()
    if a.tension_only:
        one_test(a.case, a.seed, a.transits)
        return
    with tempfile.TemporaryDirectory() as tmp:
        out, js = Path(tmp) / "fitted.toml", Path(tmp) / "fit.json"
        t0 = time.perf_counter()
        res = CliRunner().invoke(
            calibrate,
            [
                "fit",
                a.case,
                "--E",
                a.E,
                "--nu",
                a.nu,
                "--ft",
                a.ft,
                "--GF",
                a.GF,
                "--r-st",
                a.r_st,
                "--check-seeds",
                a.check_seeds,
                "-o",
                str(out),
                "--json",
                str(js),
            ],
        )
        wall = time.perf_counter() - t0
        print(res.output)
        if res.exit_code != 0:
            raise SystemExit(f"mldpm-calibrate fit failed ({res.exit_code})")
        data = json.loads(js.read_text())
        import mech_solver.settings  # noqa: F401  (registers [mech])
        import mesh_gen.params  # noqa: F401  (registers [mesh])

        cfg = from_text(out.read_text(), str(out), ("mesh", "mech"))
    s = data["strength"]
    spec = specimen_of(cfg.mesh, s["seed"])
    mat = replace(cfg.mech.material, elastic_only=False)
    rates = []
    for transits in (20.0, 40.0, 80.0):
        r = tension_test(spec, mat, transits=transits)
        rates.append(
            {
                "transits": transits,
                "ft": r.ft,
                "GF": r.GF,
                "kinetic_ratio": r.kinetic_ratio,
                "dynamic_ratio": r.dynamic_ratio,
                "steps": r.steps,
                "seconds": r.seconds,
            }
        )
        print(
            f"transits {transits:4g}: ft = {r.ft:.5g} Pa, GF = {r.GF:.4g} J/m^2, kinetic/work "
            f"at peak {r.kinetic_ratio:.2e}, (top - bottom)/bottom {r.dynamic_ratio:+.4f}, "
            f"{r.steps} steps, {r.seconds:.1f} s"
        )
    print(
        json.dumps(
            {
                "case": a.case,
                "wall": wall,
                "fit": data["fit"]["seconds"],
                "strength": {
                    k: s[k]
                    for k in (
                        "sigma_t",
                        "l_t",
                        "ft",
                        "GF",
                        "residual",
                        "seconds",
                        "test_seconds",
                        "checks",
                        "kinetic_ratio",
                        "dynamic_ratio",
                    )
                },
                "tests": len(s["evaluations"]),
                "rates": rates,
            }
        )
    )


def one_test(path: str, seed: int | None, transits: float) -> None:
    import mech_solver.settings  # noqa: F401  (registers [mech])
    import mesh_gen.params  # noqa: F401  (registers [mesh])
    from mldpm_case import load

    cfg = load(path, ("mesh", "mech"))
    seed = cfg.mesh.seed if seed is None else seed
    mat = replace(cfg.mech.material, elastic_only=False)
    r = tension_test(specimen_of(cfg.mesh, seed), mat, transits=transits)
    print(
        json.dumps(
            {
                "case": path,
                "seed": seed,
                "transits": transits,
                "sigma_t": mat.sigma_t,
                "l_t": mat.l_t,
                "E0": mat.E0,
                "alpha": mat.alpha,
                "ft": r.ft,
                "GF": r.GF,
                "kinetic_ratio": r.kinetic_ratio,
                "dynamic_ratio": r.dynamic_ratio,
                "residual_force": r.residual_force,
                "steps": r.steps,
                "particles": r.particles,
                "facets": r.facets,
                "seconds": r.seconds,
            }
        )
    )


if __name__ == "__main__":
    main()
