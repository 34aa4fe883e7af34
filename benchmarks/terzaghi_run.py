"""Run a Terzaghi case through ``mldpm-run`` and record the peak memory of the coupled run.

Usage (heavy: take the shared lock)::

    flock /tmp/mldpm-heavy.lock python benchmarks/terzaghi_run.py cases/terzaghi_mode1.toml \
        --out results/terzaghi_mode1 --sweep

Samples every 0.2 s the resident set size of the ``mldpm-run`` process tree
(/proc, Linux) and writes ``memory.json`` into each run folder: the peak of the
sum over the processes (orchestrator + mech + flow) and the peak of each role.
Then prints the table of ``benchmarks/terzaghi_report.py``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import click

PAGE = os.sysconf("SC_PAGE_SIZE")


def _children() -> dict[int, list[int]]:
    kids: dict[int, list[int]] = {}
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            ppid = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
        except (OSError, IndexError, ValueError):
            continue
        kids.setdefault(ppid, []).append(int(d.name))
    return kids


def _tree(pid: int) -> list[int]:
    kids, out, todo = _children(), [], [pid]
    while todo:
        p = todo.pop()
        out.append(p)
        todo.extend(kids.get(p, []))
    return out


def _rss(pid: int) -> tuple[int, str]:
    try:
        rss = int(Path(f"/proc/{pid}/statm").read_text().split()[1]) * PAGE
        cmd = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except (OSError, ValueError, IndexError):
        return 0, ""
    return rss, cmd


def _role(cmd: str) -> str:
    if "-m mech_solver" in cmd:
        return "mech"
    if "-m flow_solver" in cmd:
        return "flow"
    return "run"


def _current_dir(out: Path, sweep: bool) -> Path | None:
    if not sweep:
        return out
    dirs = (
        [d for d in out.iterdir() if d.is_dir() and (d / "case.toml").is_file()]
        if out.is_dir()
        else []
    )
    return max(dirs, key=lambda d: d.stat().st_mtime) if dirs else None


@click.command()
@click.argument("case_file", type=click.Path(exists=True, dir_okay=False))
@click.option("--out", required=True, type=click.Path(file_okay=False))
@click.option("--sweep", is_flag=True)
def main(case_file, out, sweep):
    out = Path(out)
    cmd = [sys.executable, "-m", "coupler_cli", case_file, "--out", str(out)] + (
        ["--sweep"] if sweep else []
    )
    proc = subprocess.Popen(cmd, env=dict(os.environ, OPENBLAS_NUM_THREADS="1"))
    peaks: dict[Path, dict] = {}
    while proc.poll() is None:
        time.sleep(0.2)
        d = _current_dir(out, sweep)
        if d is None:
            continue
        total, roles = 0, {}
        for pid in _tree(proc.pid):
            rss, c = _rss(pid)
            total += rss
            r = _role(c)
            roles[r] = roles.get(r, 0) + rss
        pk = peaks.setdefault(d, {"peak_total_rss_bytes": 0, "peak_rss_bytes": {}})
        pk["peak_total_rss_bytes"] = max(pk["peak_total_rss_bytes"], total)
        for r, v in roles.items():
            pk["peak_rss_bytes"][r] = max(pk["peak_rss_bytes"].get(r, 0), v)
    for d, pk in peaks.items():
        if d.is_dir():
            (d / "memory.json").write_text(json.dumps(pk, indent=2) + "\n")
    if proc.returncode == 0:
        from terzaghi_report import report

        click.echo(report([out]))
    sys.exit(proc.returncode)


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    main()
