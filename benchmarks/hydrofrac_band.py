"""The hydrofrac runs of a sweep folder: failure pressure, pore-pressure band, coupling effort.

For each run folder under ``SWEEP_DIR`` (``mldpm-run cases/hydrofrac.toml --sweep --out
SWEEP_DIR``) with an ``errors.json`` (and a ``flow.h5`` unless it ran the mechanics alone), prints: b, seed, the failure
bore pressure of the ``[post]`` hook (``errors.json`` ``peak``: start of the first
output interval with du/dp > 5 x elastic), the minimum and maximum over every tet
and output of the tet pore pressure over that output's bore pressure, before the
failure output and from it on, the coupling passes per window (mean / max), the
windows that ended at ``max_iterations``, and the wall time; then the failure
pressures per b over the seeds (mean, min..max) and whether b = 0 > 0.5 > 1 holds
on every seed.

    python3 benchmarks/hydrofrac_band.py SWEEP_DIR [--json FILE]

The bore pressure of an output is the case's ramp at that output's time (the
``[[flow.bc]]`` on ``inner``); the pressures are the flow's tet nodes (the
boundary-face nodes carry the Dirichlet values themselves and are left out).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import tomllib
from cylinder_strong_coupling import _tet_pressure as tet_pressures


def bore_pressure(case: dict, t: np.ndarray) -> np.ndarray:
    """The bore pressure [Pa] at mech times ``t``: the inner [[flow.bc]] ramp."""
    (bc,) = [b for b in case["flow"]["bc"] if b["set"] == "inner"]
    k_time = case["coupling"]["k_time"]
    return bc["value"] * np.clip(t * k_time / bc["rise_time"], 0.0, 1.0)


def one_run(run: Path) -> dict | None:
    if not (run / "errors.json").exists():
        return None
    case = tomllib.loads((run / "case.toml").read_text())
    e = json.loads((run / "errors.json").read_text())
    s = json.loads((run / "summary.json").read_text())
    if (run / "flow.h5").exists():
        t, p = tet_pressures(run)
    else:  # mechanics alone (b = 0): no pore pressures
        t, p = np.zeros(0), np.zeros((0, 0))
    pb = bore_pressure(case, t)
    pk = e.get("peak") or {}
    pf = pk.get("pressure_Pa")
    with np.errstate(invalid="ignore", divide="ignore"):
        frac = p / pb[:, None]
    live = pb > 0
    before = live & (pb < pf - 1.0) if pf is not None else live
    after = live & ~before
    cp = s.get("processes", {}).get("flow", {}).get("coupling") or {}

    def band(mask):
        if not mask.any():
            return None
        return [float(np.nanmin(frac[mask])), float(np.nanmax(frac[mask]))]

    return {
        "run": run.name,
        "b": float(case["biot"]["b"]),
        "seed": int(case["mesh"]["seed"]),
        "mode": case["case"]["mode"],
        "failure_pressure_Pa": pf,
        "ran_away": pk.get("ran_away"),
        "band_before": band(before),
        "band_after": band(after),
        "outputs_before": int(before.sum()),
        "iterations_mean": cp.get("iterations_mean"),
        "iterations_max": cp.get("iterations_max"),
        "windows_not_converged": cp.get("windows_not_converged"),
        "windows": cp.get("windows"),
        "wall_s": s.get("wall"),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("sweep_dir", type=Path)
    ap.add_argument("--json")
    a = ap.parse_args(argv)
    rows = [r for d in sorted(a.sweep_dir.iterdir()) if d.is_dir() and (r := one_run(d))]
    rows = [r for r in rows if r["mode"] != "flow"]
    if not rows:
        print(f"{a.sweep_dir}: no run folder with flow.h5 and errors.json", file=sys.stderr)
        return 1

    def pct(x):
        return "-" if x is None else f"{100 * x[0]:+.2f} .. {100 * x[1]:.2f}"

    print(
        f"{'b':>4s} {'seed':>4s} {'failure [MPa]':>13s} {'p/p_b before failure [%]':>27s} "
        f"{'from failure on [%]':>22s} {'it/win':>10s} {'not conv.':>9s} {'wall [s]':>8s}"
    )
    for r in sorted(rows, key=lambda r: (r["b"], r["seed"])):
        pf = r["failure_pressure_Pa"]
        it = (
            f"{r['iterations_mean']:.2f}/{r['iterations_max']}"
            if r["iterations_mean"] is not None
            else "1"
        )
        nc = r["windows_not_converged"]
        ncs = "-" if nc is None else f"{nc}/{r['windows']}"
        print(
            f"{r['b']:4.1f} {r['seed']:4d} {'-' if pf is None else f'{pf / 1e6:.2f}':>13s} "
            f"{pct(r['band_before']):>27s} {pct(r['band_after']):>22s} {it:>10s} "
            f"{ncs:>9s} "
            f"{r['wall_s']:8.1f}"
        )
    by_b: dict[float, dict[int, float]] = {}
    for r in rows:
        if r["failure_pressure_Pa"] is not None:
            by_b.setdefault(r["b"], {})[r["seed"]] = r["failure_pressure_Pa"] / 1e6
    print("failure bore pressure per b over the seeds [MPa]:")
    for b, per in sorted(by_b.items()):
        v = np.array(list(per.values()))
        print(
            f"  b = {b:.1f}: mean {v.mean():.2f}, {v.min():.2f} .. {v.max():.2f} ({len(v)} seeds)"
        )
    seeds = sorted({r["seed"] for r in rows})
    bs = sorted(by_b)
    order = all(
        all(s in by_b[b] for b in bs)
        and all(by_b[b0][s] > by_b[b1][s] for b0, b1 in zip(bs, bs[1:], strict=False))
        for s in seeds
    )
    print(f"ordering {' > '.join(f'b={b:g}' for b in bs)} on every seed: {order}")
    if a.json:
        Path(a.json).write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
