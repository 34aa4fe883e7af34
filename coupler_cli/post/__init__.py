"""Post-processing of benchmark runs: ``profiles.csv``, figures, error tables.

A case opts in with a ``[post]`` section naming its benchmark::

    [post]
    benchmark = "terzaghi"      # or "hollow_cylinder", "hydrofrac"

Each benchmark is a module of this package with three functions:

- ``read(case, sections)``: the ``[post]`` reader: check ``[post]`` and take what the
  benchmark needs from the typed sections read before it (``sections["mech"]``...);
  raise :class:`mldpm_case.CaseError`;
- ``run(case, out_dir) -> list[Path]``: after one successful run, write
  ``profiles.csv``, figures and ``errors.json`` into ``out_dir``;
- ``run_sweep(case, out_dir, results) -> list[Path]``: after a sweep
  (``results`` as in ``sweep.json``), the figures and tables over all variants.

``mldpm-run`` calls them; ``mldpm-post DIR`` regenerates them from a finished
run or sweep folder (one command per case).
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import click

import flow_solver.case  # noqa: F401  (the section readers this one consumes)
import ipc.schedule  # noqa: F401
import mech_solver.settings  # noqa: F401
import mesh_gen.params  # noqa: F401
from mldpm_case import Case, CaseConfig, CaseError, as_config, load, register_section

from . import cylinder, hydrofrac, terzaghi

#: benchmark name -> module of this package
BENCHMARKS = {
    "terzaghi": terzaghi,
    "hollow_cylinder": cylinder,
    "hydrofrac": hydrofrac,
}


@dataclass(frozen=True)
class PostConfig:
    """``[post]``: the benchmark and what its reference needs (its module's ``Setup``)."""

    benchmark: str
    setup: Any


def _module(name: str):
    return BENCHMARKS[name]


def _read_section(case: Case, sections) -> PostConfig:
    """The ``[post]`` reader: the benchmark module reads its keys and takes the load
    and material from the typed sections read before it."""
    name = case.section("post").get_str("benchmark", choices=tuple(BENCHMARKS))
    return PostConfig(name, _module(name).read(case, sections))


register_section("post", _read_section, "coupler_cli/post/__init__.py")


def validate(case: Case | CaseConfig) -> None:
    """Check ``[post]``; a case without one has nothing to check."""
    as_config(case)


def run(case: Case | CaseConfig, out_dir: Path) -> list[Path]:
    """Post-process one finished run in ``out_dir``; [] if the case has no ``[post]``."""
    case = as_config(case)
    if case.post is None:
        return []
    return list(_module(case.post.benchmark).run(case, Path(out_dir)))


def run_sweep(case: Case | CaseConfig, out_dir: Path, results: list[dict]) -> list[Path]:
    """Post-process a finished sweep in ``out_dir``; [] if the case has no ``[post]``."""
    case = as_config(case)
    if case.post is None:
        return []
    return list(_module(case.post.benchmark).run_sweep(case, Path(out_dir), results))


@click.command(context_settings={"help_option_names": ["-h", "--help"]})
@click.argument("run_dir", type=click.Path(exists=True, file_okay=False))
def main(run_dir):
    """Regenerate profiles.csv, figures and error tables of a finished run or sweep."""
    d = Path(run_dir)
    try:
        if (d / "sweep.json").is_file():
            # the variants that finished (a partial sweep is post-processed as far as it got)
            results = [
                r for r in json.loads((d / "sweep.json").read_text()) if r.get("exit_code") == 0
            ]
            case = load(d / "sweep_case.toml")
            made = run_sweep(case, d, results)
        else:
            case = load(d / "case.toml")
            made = run(case, d)
    except CaseError as exc:
        click.echo(f"mldpm-post: error: {exc}", err=True)
        sys.exit(2)
    if not made:
        click.echo(f"mldpm-post: {d}: the case has no [post] section; nothing to do", err=True)
        sys.exit(1)
    for p in made:
        click.echo(str(p))
