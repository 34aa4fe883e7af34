"""Markdown tables of finished Terzaghi runs or sweeps (for docs/verification/terzaghi.md).

Usage::

    python benchmarks/terzaghi_report.py results/terzaghi_mode1 results/terzaghi_mode2 \
        results/paper_terzaghi

Each argument is a run folder (``errors.json``) or a sweep folder (``sweep.json``);
for a sweep, the errors are the mean over the variants that differ only in
``mesh.seed`` (``errors_mean.json``, written by ``coupler_cli.post.terzaghi``).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import h5py


def _runs(folder: Path) -> list[Path]:
    if (folder / "sweep.json").is_file():
        return [
            folder / r["dir"]
            for r in json.loads((folder / "sweep.json").read_text())
            if r.get("exit_code") == 0
        ]
    return [folder]


def _rows(times: list[dict], pick) -> list:
    """(fraction, p mean, p min, p max, u mean, u min, u max) per output time."""
    return [
        (t["fraction"], *pick(t["pressure_rel_l2"]), *pick(t["settlement_rel_err"])) for t in times
    ]


def _stats(v) -> tuple:
    return (v["mean"], v["min"], v["max"]) if isinstance(v, dict) else (v, v, v)


def _groups(folder: Path) -> list[tuple[str, int, dict]]:
    """[(label, mode, {reference: rows})], rows as :func:`_rows`; the references are
    "affine" and "measured" where the folder has both (``[post] constants``)."""
    if (folder / "errors_mean.json").is_file():
        out = []
        for key, g in json.loads((folder / "errors_mean.json").read_text()).items():
            refs = g.get("references") or {"affine": g["times"]}
            out.append(
                (
                    f"{folder.name} {key}".strip(),
                    g["mode"],
                    {r: _rows(t, _stats) for r, t in refs.items()},
                )
            )
        return out
    e = json.loads((folder / "errors.json").read_text())
    refs = (
        {r: v["times"] for r, v in e["references"].items()}
        if "references" in e
        else {"affine": e["times"]}
    )
    return [(folder.name, e["mode"], {r: _rows(t, _stats) for r, t in refs.items()})]


def _pct(x: float) -> str:
    return f"{100 * x:.1f}"


def _cell(row, i: int) -> str:
    m, lo, hi = row[i : i + 3]
    return f"{_pct(m)}" if lo == hi else f"{_pct(m)} ({_pct(lo)}-{_pct(hi)})"


def error_table(folders: list[Path]) -> str:
    """Pressure and settlement errors against the affine and, where written, the measured
    constants (docs/calibration.md)."""
    lines = [
        "| run | mode | t/t_sim | pressure rel. L2 [%]: affine | measured | top settlement "
        "rel. err. [%]: affine | measured |",
        "|---|---|---|---|---|---|---|",
    ]
    for f in folders:
        for label, mode, refs in _groups(f):
            aff, mea = refs["affine"], refs.get("measured")
            for j, ra in enumerate(aff):
                rm = mea[j] if mea else None
                lines.append(
                    f"| {label} | {mode} | 1/{round(1 / ra[0])} | {_cell(ra, 1)} | "
                    f"{_cell(rm, 1) if rm else '-'} | {_cell(ra, 4)} | "
                    f"{_cell(rm, 4) if rm else '-'} |"
                )
    return "\n".join(lines)


def cost_table(folders: list[Path]) -> str:
    lines = [
        "| run | particles | tets = flow tet points | facets | flow nodes | flow elements "
        "| mech steps | dt [s] | coupling steps | wall [s] | peak RSS [MB] (mech/flow) "
        "| waiting: mech / flow [%] |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for f in folders:
        for d in _runs(f):
            s = json.loads((d / "summary.json").read_text())
            c = s.get("counts", {})
            with h5py.File(d / "mech.h5", "r") as h:
                steps, dt = int(h.attrs.get("summary_steps", 0)), float(h.attrs.get("dt", 0))
            mem = (
                json.loads((d / "memory.json").read_text())
                if (d / "memory.json").is_file()
                else None
            )
            mem_s = (
                "-"
                if mem is None
                else (
                    f"{mem['peak_total_rss_bytes'] / 2**20:.0f} ("
                    f"{mem['peak_rss_bytes'].get('mech', 0) / 2**20:.0f}/"
                    f"{mem['peak_rss_bytes'].get('flow', 0) / 2**20:.0f})"
                )
            )
            pr = s.get("processes", {})
            ws = " / ".join(_pct(pr.get(r, {}).get("wait_share") or 0.0) for r in ("mech", "flow"))
            name = d.name if d == f else f"{f.name}/{d.name}"
            lines.append(
                f"| {name} | {c.get('particles')} | {c.get('tets')} | {c.get('facets')} "
                f"| {c.get('flow_nodes')} | {c.get('flow_elements')} | {steps} | {dt:.3g} "
                f"| {s.get('n_sync')} | {s.get('wall', 0):.0f} | {mem_s} | {ws} |"
            )
    return "\n".join(lines)


def report(folders) -> str:
    folders = [Path(f) for f in folders]
    return error_table(folders) + "\n\n" + cost_table(folders) + "\n"


if __name__ == "__main__":
    print(report(sys.argv[1:]))
