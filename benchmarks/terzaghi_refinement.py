"""Refinement of the coupled Terzaghi runs (issue 12, deliverable 5).

The shipped implicit cases (``cases/terzaghi_mode1.toml``, ``terzaghi_mode2.toml``) at
``d_min`` = 20, 14, 10, 7 mm (``d_max = 2 d_min``), each resolution a ``mldpm-run
--sweep`` over the seeds into ``OUT/mode<m>_d<dd>_s<seeds>/``, each sweep under the
shared lock and niced. Then the table: seed means of the errors against the affine and
the measured constants (``errors.json`` holds both sets, ``coupler_cli.post.terzaghi``)
at every output time, and the fitted rate ``err ~ d_min^r`` (least squares in log-log
over the resolutions).

    python benchmarks/terzaghi_refinement.py run [--out results/refinement] \
        [--dmin 20 14 10 7] [--seeds 1 2 3] [--finest-seeds 1] [--modes 1 2] [--deck]
    python benchmarks/terzaghi_refinement.py report [--out results/refinement] [--json F]

``run`` skips a sweep whose ``sweep.json`` lists every seed finished; ``report`` reads
every finished run under ``OUT`` (re-post-processes a run whose ``errors.json`` lacks the
measured set) and prints markdown tables.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np

# run as a script: the repository, not this folder (benchmarks/mesh_gen.py), on the path
ROOT = Path(__file__).resolve().parent.parent
sys.path[:] = [q for q in sys.path if Path(q or ".").resolve() != Path(__file__).resolve().parent]
sys.path.insert(0, str(ROOT))

from mldpm_case import writer  # noqa: E402

CASES = {1: ROOT / "cases/terzaghi_mode1.toml", 2: ROOT / "cases/terzaghi_mode2.toml"}
LOCK = "/tmp/mldpm-heavy.lock"
#: the error measures of errors.json, with their table headings
MEASURES = (("pressure_rel_l2", "p"), ("settlement_rel_err", "u_top"))


def variant_text(mode: int, d_min_mm: float, seeds: list[int]) -> str:
    """The shipped case of ``mode`` at d_min (d_max = 2 d_min), swept over ``seeds``."""
    d = d_min_mm / 1000.0
    text = writer.edit(
        CASES[mode].read_text(),
        {"mesh.aggregates.d_min": d, "mesh.aggregates.d_max": 2.0 * d},
        drop=("sweep",),
    )
    return text.rstrip() + '\n\n[sweep]\n"mesh.seed" = [' + ", ".join(map(str, seeds)) + "]\n"


def folder(out: Path, mode: int, d_min_mm: float, seeds: list[int]) -> Path:
    return out / f"mode{mode}_d{d_min_mm:02g}_s{''.join(map(str, seeds))}"


def _done(sweep_dir: Path, n: int) -> bool:
    f = sweep_dir / "sweep.json"
    if not f.is_file():
        return False
    rs = json.loads(f.read_text())
    return len(rs) == n and all(r.get("exit_code") == 0 for r in rs)


def _sweep(case_file: Path, out: Path, env: dict) -> int:
    cmd = [sys.executable, "-m", "coupler_cli", str(case_file), "--sweep", "--out", str(out)]
    print(f"[refinement] {' '.join(cmd)}", flush=True)
    code = subprocess.call(cmd, env=env, cwd=ROOT)
    print(f"[refinement] {out.name}: exit {code}", flush=True)
    return code


def run(
    out: Path,
    dmins: list[float],
    seeds: list[int],
    finest_seeds: list[int],
    modes: list[int],
    deck: bool,
    lock: bool,
) -> int:
    """The sweeps, in the order of ``dmins`` (the smallest gets ``finest_seeds``); with
    ``lock``, each resolution (both modes) is one turn of the shared lock, niced."""
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", MPLBACKEND="Agg")
    if lock:
        worst = 0
        groups = ([["--deck-only"]] if deck else []) + [["--dmin", f"{d:g}"] for d in dmins]
        for g in groups:
            cmd = [
                "flock",
                LOCK,
                "nice",
                "-n",
                "5",
                sys.executable,
                __file__,
                "run",
                "--no-lock",
                "--out",
                str(out),
                "--seeds",
                *map(str, seeds),
                "--finest-seeds",
                *map(str, finest_seeds),
                "--finest",
                f"{min(dmins):g}",
                "--modes",
                *map(str, modes),
                *g,
            ]
            print(f"[refinement] {' '.join(cmd)}", flush=True)
            worst = worst or subprocess.call(cmd, env=env, cwd=ROOT)
        return worst
    worst = 0
    if deck and not _done(out / "paper_terzaghi", 2):
        worst = _sweep(ROOT / "cases/paper_terzaghi.toml", out / "paper_terzaghi", env)
    for d in dmins:
        ss = finest_seeds if d == FINEST[0] else seeds
        for m in modes:
            sd = folder(out, m, d, ss)
            if _done(sd, len(ss)):
                print(f"[refinement] {sd.name}: done, skipped", flush=True)
                continue
            sd.mkdir(parents=True, exist_ok=True)
            case = sd / "refinement_case.toml"
            case.write_text(variant_text(m, d, ss))
            worst = worst or _sweep(case, sd, env)
    return worst


#: the finest d_min of the whole table [mm] (set from --finest or min(--dmin))
FINEST = [7.0]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("what", choices=("run", "report"))
    ap.add_argument("--out", default=str(ROOT / "results/refinement"))
    ap.add_argument("--dmin", type=float, nargs="+", default=[20, 14, 10, 7])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--finest-seeds", type=int, nargs="+", default=[1])
    ap.add_argument("--modes", type=int, nargs="+", default=[1, 2])
    ap.add_argument(
        "--finest",
        type=float,
        default=None,
        help="d_min [mm] that gets --finest-seeds (default: the smallest --dmin)",
    )
    ap.add_argument(
        "--deck",
        action="store_true",
        help="also cases/paper_terzaghi.toml (the deck mesh, modes 1 and 2) first",
    )
    ap.add_argument("--deck-only", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--no-lock", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    out = Path(a.out)
    if a.what == "run":
        FINEST[0] = a.finest if a.finest is not None else min(a.dmin)
        dmins = [] if a.deck_only else a.dmin
        sys.exit(
            run(out, dmins, a.seeds, a.finest_seeds, a.modes, a.deck or a.deck_only, not a.no_lock)
        )
    print(report(out, a.json))


def _runs(sweep_dir: Path) -> list[Path]:
    f = sweep_dir / "sweep.json"
    if not f.is_file():
        return []
    return [sweep_dir / r["dir"] for r in json.loads(f.read_text()) if r.get("exit_code") == 0]


def _errors(d: Path) -> dict:
    """errors.json of a run folder, post-processed again when it lacks both sets."""
    f = d / "errors.json"
    e = json.loads(f.read_text()) if f.is_file() else {}
    if "references" not in e:
        from coupler_cli.post import terzaghi
        from mldpm_case import load

        terzaghi.run(load(d / "case.toml"), d)
        e = json.loads(f.read_text())
    return e


def collect(out: Path) -> dict:
    """{(mode, d_min_mm): [errors.json of each finished seed]} under ``out``: the sweeps of
    :func:`run`, then folders named ``..._prior`` (runs of the same cases made before,
    copied in) for the seeds :func:`run` has not made."""
    found: dict = {}
    seen = set()
    dirs = sorted(out.glob("mode*_d*_s*"), key=lambda p: (p.name.endswith("_prior"), p.name))
    for sd in dirs:
        m = re.fullmatch(r"mode(\d)_d([\d.]+)_s\d+(_prior)?", sd.name)
        if m is None:
            continue
        key = (int(m.group(1)), float(m.group(2)))
        for d in _runs(sd):
            seed = json.loads((sd / "sweep.json").read_text())
            seed = next(r["values"].get("mesh.seed") for r in seed if r["dir"] == d.name)
            if (key, seed) in seen:
                continue
            seen.add((key, seed))
            e = _errors(d)
            e["dir"] = str(d)
            found.setdefault(key, []).append(e)
    return found


def rate(d: np.ndarray, err: np.ndarray) -> float:
    """Least-squares slope r of log(err) = r log(d) + c [-] (nan with < 2 points)."""
    ok = np.isfinite(err) & (err > 0)
    if ok.sum() < 2:
        return float("nan")
    return float(np.polyfit(np.log(d[ok]), np.log(err[ok]), 1)[0])


def table(found: dict) -> dict:
    """Seed means per (mode, reference, measure, output), the resolutions and the rates."""
    res: dict = {}
    for (mode, dmm), es in sorted(found.items()):
        row = res.setdefault(mode, {}).setdefault(dmm, {})
        row["seeds"] = len(es)
        row["particles"] = [e.get("counts", {}).get("particles") for e in es]
        row["facets"] = [e.get("counts", {}).get("facets") for e in es]
        row["wall_s"] = [e.get("counts", {}).get("wall_s") for e in es]
        row["fractions"] = [t["fraction"] for t in es[0]["times"]]
        for ref in ("affine", "measured"):
            for key, _ in MEASURES:
                v = np.array([[t[key] for t in e["references"][ref]["times"]] for e in es])
                row[f"{ref}:{key}"] = {
                    "mean": v.mean(axis=0).tolist(),
                    "min": v.min(axis=0).tolist(),
                    "max": v.max(axis=0).tolist(),
                }
    for mode, rows in res.items():
        ds = np.array(sorted(rows, reverse=True))
        rates = {}
        for ref in ("affine", "measured"):
            for key, _ in MEASURES:
                e = np.array([rows[d][f"{ref}:{key}"]["mean"] for d in ds])
                rates[f"{ref}:{key}"] = [rate(ds, e[:, j]) for j in range(e.shape[1])]
        res[mode] = {"rows": {f"{d:g}": rows[d] for d in ds}, "rates": rates}
    return res


def markdown(res: dict) -> str:
    out = []
    for mode, r in sorted(res.items()):
        rows = r["rows"]
        fr = next(iter(rows.values()))["fractions"]
        head = " | ".join(f"t_sim/{round(1 / f)}" if f < 1 else "t_sim" for f in fr)
        for key, label in MEASURES:
            out.append(f"Mode {mode}, {label} error [%], seed mean, affine / measured constants:")
            out.append("")
            out.append(f"| d_min [mm] | seeds | particles | facets | {head} |")
            out.append("|---|---|---|---|" + "---|" * len(fr))
            for d, row in rows.items():
                a, m = row[f"affine:{key}"]["mean"], row[f"measured:{key}"]["mean"]
                cells = " | ".join(
                    f"{100 * x:.2f} / {100 * y:.2f}" for x, y in zip(a, m, strict=True)
                )
                np_, nf = row["particles"], row["facets"]
                out.append(f"| {d} | {row['seeds']} | {_span(np_)} | {_span(nf)} | {cells} |")
            ra, rm = r["rates"][f"affine:{key}"], r["rates"][f"measured:{key}"]
            cells = " | ".join(f"{x:+.2f} / {y:+.2f}" for x, y in zip(ra, rm, strict=True))
            out.append(f"| rate r (err ~ d_min^r) | | | | {cells} |")
            out.append("")
    return "\n".join(out)


def _span(v: list) -> str:
    v = [x for x in v if x is not None]
    if not v:
        return "-"
    return f"{min(v)}" if min(v) == max(v) else f"{min(v)}-{max(v)}"


def report(out: Path, json_file: str | None = None) -> str:
    res = table(collect(out))
    if json_file:
        Path(json_file).write_text(json.dumps({str(k): v for k, v in res.items()}, indent=1) + "\n")
    return markdown(res)


if __name__ == "__main__":
    main()
