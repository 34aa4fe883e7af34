"""Coupled Terzaghi over refinements of the exchange interval and the damping, per scheme.

Runs ``cases/terzaghi_mode{1,2}.toml`` (optionally coarsened to the CI mesh,
20-40 mm aggregates) through ``mldpm-run`` for every combination of coupling
scheme, ``n_sync`` and ``mass_damping`` factor asked for, and prints one row per
run: the worst relative L2 pressure error over the output times (against
Terzaghi, ``errors.json``), the worst settlement error, the final settlement,
iterations per window, wall time and whether the run ended.

    python benchmarks/coupling_convergence.py --mode 1 --mesh ci \\
        --schemes jacobi,gs-fs,implicit --n-sync 50,199,796 --damping 1

``--schemes`` entries: ``jacobi``, ``gs`` (plain explicit), ``jacobi-fs``,
``gs-fs`` (fixed-stress), ``implicit`` (IQN-ILS), ``implicit-fs``,
``implicit-aitken``, ``implicit-constant``. ``--damping`` multiplies the case's
``mass_damping`` (1.6e4 1/s = critical, 2 omega_1, for the column's fundamental
mode, so 0.5 .. 4 spans 0.5x .. 4x critical); with several factors the script also
prints how much each run's binned pressure profiles (every output time, as a
fraction of the normalising pressure p0 or p*) and final top settlement differ from
the factor-1 run's. ``--json FILE`` also writes the rows.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
# the repository before this folder: benchmarks/mesh_gen.py would shadow the mesh_gen package
sys.path.insert(0, str(REPO))

SCHEMES = {
    "jacobi": 'scheme = "jacobi"',
    "gs": 'scheme = "gauss-seidel"',
    "jacobi-fs": 'scheme = "jacobi"\nstabilization = "fixed-stress"',
    "gs-fs": 'scheme = "gauss-seidel"\nstabilization = "fixed-stress"',
    "implicit": 'scheme = "implicit"\nacceleration = "iqn-ils"',
    "implicit-fs": 'scheme = "implicit"\nacceleration = "iqn-ils"\nstabilization = "fixed-stress"',
    "implicit-aitken": 'scheme = "implicit"\nacceleration = "aitken"',
    "implicit-constant": 'scheme = "implicit"\nacceleration = "constant"',
}


def scale_key(text: str, key: str, factor: float) -> str:
    """Multiply every ``key = <number>`` line of a case text by ``factor``."""

    def repl(m):
        return f"{m.group(1)}{float(m.group(2)) * factor:.6g}"

    out, n = re.subn(rf"(?m)^({re.escape(key)}\s*=\s*)([0-9.eE+-]+)", repl, text)
    if not n:
        raise SystemExit(f"--scale: no line '{key} = <number>' in the case")
    return out


def case_text(
    mode: int,
    mesh: str,
    scheme: str,
    n_sync: int,
    damping: float,
    extra: str = "",
    scale: dict | None = None,
) -> str:
    text = (REPO / "cases" / f"terzaghi_mode{mode}.toml").read_text()
    if "[sweep]" in text:
        text = text[: text.index("[sweep]")]
    if mesh == "ci":
        text = text.replace("d_min = 0.010", "d_min = 0.020").replace(
            "d_max = 0.020", "d_max = 0.040"
        )
    # drop the case's own coupling order / stabilization / iteration keys
    text = re.sub(
        r"(?m)^(scheme|stabilization|acceleration|tol|max_iterations|relaxation"
        r"|reuse|on_max_iterations|n_sync)\s*=.*$\n",
        "",
        text,
    )
    text = text.replace(
        "[coupling]\n", f"[coupling]\n{SCHEMES[scheme]}\nn_sync = {n_sync}\n{extra}", 1
    )
    c = float(re.search(r"(?m)^mass_damping\s*=\s*([0-9.eE+-]+)", text).group(1))
    text = re.sub(r"(?m)^mass_damping\s*=.*$", f"mass_damping = {c * damping:.6g}", text)
    for key, factor in (scale or {}).items():
        text = scale_mech_time(text, factor) if key == "mech_time" else scale_key(text, key, factor)
    return text


def scale_mech_time(text: str, factor: float) -> str:
    """The paper's time scaling refined: ``factor`` x more mechanical time for the same
    physical problem (t_sim, rise_time and output_times x factor, k_time / factor), so
    the explicit mechanics runs ``factor`` x more steps per window and its
    quasi-static lag c / omega^2 shrinks ``factor`` x against the flow's time."""
    for key in ("t_sim", "rise_time"):
        text = scale_key(text, key, factor)
    text = scale_key(text, "k_time", 1.0 / factor)

    def repl(m):
        vals = [float(v) * factor for v in m.group(2).split(",")]
        return m.group(1) + ", ".join(f"{v:.9g}" for v in vals) + "]"

    text, n = re.subn(r"(?m)^(output_times\s*=\s*\[)([^\]]*)\]", repl, text)
    if not n:
        raise SystemExit("--scale mech_time: no 'output_times = [...]' line in the case")
    return text


def run_one(
    tmp: Path,
    mode: int,
    mesh: str,
    scheme: str,
    n_sync: int,
    damping: float,
    extra: str = "",
    timeout: float = 3600,
    scale: dict | None = None,
) -> dict:
    tag = "".join(f"-{k}x{v:g}" for k, v in (scale or {}).items())
    name = f"m{mode}-{mesh}-{scheme}-n{n_sync}-d{damping:g}{tag}"
    case = tmp / f"{name}.toml"
    case.write_text(case_text(mode, mesh, scheme, n_sync, damping, extra, scale))
    out = tmp / name
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    env.setdefault("MLDPM_CACHE", str(tmp / "cache"))
    t0 = time.monotonic()
    proc = subprocess.run(
        [sys.executable, "-m", "coupler_cli", str(case), "--out", str(out)],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    wall = time.monotonic() - t0
    row = {
        "mode": mode,
        "mesh": mesh,
        "scheme": scheme,
        "n_sync": n_sync,
        "damping": damping,
        "exit_code": proc.returncode,
        "wall": wall,
        "dir": str(out),
    }
    err_file = out / "errors.json"
    if proc.returncode == 0 and err_file.exists():
        err = json.loads(err_file.read_text())
        row["p_err"] = max(t["pressure_rel_l2"] for t in err["times"])
        row["u_err"] = max(t["settlement_rel_err"] for t in err["times"])
        row["p_err_times"] = [t["pressure_rel_l2"] for t in err["times"]]
        row["settlement"] = [t.get("settlement_sim") for t in err["times"]]
        summ = json.loads((out / "summary.json").read_text())
        procs = summ.get("processes", {})
        row["coupling"] = procs.get("flow", {}).get("coupling") or {}
        row["wait_share"] = summ.get("wait_share") or {}
        row["checkpoints"] = {
            r: procs.get(r, {}).get("checkpoints") or {} for r in ("mech", "flow")
        }
    else:
        row["error"] = (proc.stderr or "")[-400:]
    return row


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--mode", type=int, default=1)
    ap.add_argument("--mesh", default="ci", choices=("ci", "case"))
    ap.add_argument("--schemes", default="jacobi,gs-fs,implicit")
    ap.add_argument("--n-sync", default="50,199,796")
    ap.add_argument("--damping", default="1")
    ap.add_argument("--json")
    ap.add_argument("--keep", help="run in this folder and keep the results")
    ap.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="an extra [coupling] line for every run (e.g. tol=1e-5)",
    )
    ap.add_argument(
        "--scale",
        action="append",
        default=[],
        metavar="KEY=F1,F2",
        help="multiply the case's KEY by each factor (e.g. M_b=1,4,16: the "
        "coupling gain b^2 M_b / H grows with M_b); one row per factor; "
        "mech_time=F: F x more mechanical time for the same physical run",
    )
    a = ap.parse_args(argv)
    scales = [{}]
    for item in a.scale:
        key, facs = item.split("=")
        scales = [{**s0, key: float(f)} for s0 in scales for f in facs.split(",")]
    extra = "".join(f"{kv.split('=', 1)[0]} = {kv.split('=', 1)[1]}\n" for kv in a.set)
    rows = []
    with tempfile.TemporaryDirectory() as td:
        tmp = Path(a.keep or td)
        tmp.mkdir(parents=True, exist_ok=True)
        print(
            f"{'scheme':18s} {'n_sync':>6s} {'damp':>5s} {'p_err':>8s} {'u_err':>8s} "
            f"{'it/win':>6s} {'wall':>7s}  status",
            flush=True,
        )
        for scheme, sc in ((x, y) for x in a.schemes.split(",") for y in scales):
            for d in (float(x) for x in a.damping.split(",")):
                for n in (int(x) for x in a.n_sync.split(",")):
                    r = run_one(tmp, a.mode, a.mesh, scheme, n, d, extra, scale=sc)
                    r["scale"] = sc
                    rows.append(r)
                    it = r.get("coupling", {}).get("iterations_mean", float("nan"))
                    status = "ok" if "p_err" in r else f"FAILED ({r['exit_code']})"
                    tag = " ".join(f"{k}x{v:g}" for k, v in sc.items())
                    print(
                        f"{scheme:18s} {n:6d} {d:5g} {r.get('p_err', float('nan')):8.4f} "
                        f"{r.get('u_err', float('nan')):8.4f} {it:6.2f} {r['wall']:7.1f}  "
                        f"{status} {tag}",
                        flush=True,
                    )
        damping_table(rows)
        cost_table(rows)
    if a.json:
        Path(a.json).write_text(json.dumps(rows, indent=1))
    return 0


def cost_table(rows: list[dict]) -> None:
    """Wall, passes per window, waiting shares and restart-checkpoint cost of each run."""
    ok = [r for r in rows if "p_err" in r]
    if not ok:
        return
    print(
        "cost per run (wait share: time blocked at sync points / loop wall; checkpoints: "
        "count, seconds in all, MB each, mech | flow):"
    )
    for r in ok:
        c = r.get("coupling", {})
        w = r.get("wait_share", {})
        ck = r.get("checkpoints", {})

        def cks(role, ck=ck):
            x = ck.get(role) or {}
            return (
                f"{x.get('count', 0)} x, {x.get('seconds', 0.0):.3f} s, "
                f"{x.get('bytes_each', 0) / 1e6:.2f} MB"
            )

        print(
            f"  {r['scheme']:18s} n_sync {r['n_sync']:5d}: wall {r['wall']:7.1f} s, it/win "
            f"{c.get('iterations_mean', 1.0):.2f} (max {c.get('iterations_max', 1)}), wait "
            f"mech {100 * w.get('mech', float('nan')):.1f} % flow "
            f"{100 * w.get('flow', float('nan')):.1f} %; checkpoints {cks('mech')} | {cks('flow')}",
            flush=True,
        )


def damping_table(rows: list[dict]) -> None:
    """Differences of the profiles against the damping-factor-1 run of the same setup."""
    from coupler_cli.post.results import read_profiles

    groups: dict = {}
    for r in rows:
        if "p_err" in r:
            key = (r["mode"], r["scheme"], r["n_sync"], json.dumps(r.get("scale", {})))
            groups.setdefault(key, {})[r["damping"]] = r
    for key, by_d in groups.items():
        if len(by_d) < 2 or 1.0 not in by_d:
            continue
        ref = read_profiles(Path(by_d[1.0]["dir"]) / "profiles.csv")
        norm = json.loads((Path(by_d[1.0]["dir"]) / "errors.json").read_text()).get(
            "pressure_norm_Pa"
        )
        norm = norm or float(np.max(np.abs(ref["pressure_Pa"])))
        last = ref["time_s"] == ref["time_s"].max()
        top = last & (ref["coordinate_m"] == ref["coordinate_m"][last].min())
        print(
            f"damping independence, mode {key[0]}, {key[1]}, n_sync {key[2]} "
            f"(against damping x1; pressure / {norm:.4g} Pa, final top displacement):"
        )
        for d, r in sorted(by_d.items()):
            got = read_profiles(Path(r["dir"]) / "profiles.csv")
            diff = np.abs(got["pressure_Pa"] - ref["pressure_Pa"]) / norm
            per_t = [float(diff[ref["time_s"] == t].max()) for t in np.unique(ref["time_s"])]
            du = float(
                abs(got["displacement_m"][top][0] - ref["displacement_m"][top][0])
                / abs(ref["displacement_m"][top][0])
            )
            print(
                f"  x{d:<5g} max |dp| = {100 * max(per_t):6.3f} % (per output time: "
                + ", ".join(f"{100 * x:.2f}" for x in per_t)
                + f"), final settlement change {100 * du:6.3f} %",
                flush=True,
            )


if __name__ == "__main__":
    sys.exit(main())
