"""Every shipped case file is valid: it loads, and every package accepts its section.

What it checks: each ``cases/*.toml`` (and each variant of its ``[sweep]``) passes
``mldpm-run``'s whole-case validation (``coupler_cli.cli.validate``), the same check
that runs before any work. A case that a user copies from ``cases/`` must never stop
on its own keys. Reduced runs of the cases, with physical checks, live in the
benchmark tests (``test_verify_*.py``) and ``test_run_coupled.py``.

Cases on the paper's decks need the decks folder (``$MLDPM_DECKS``, default
``../shared/external/mldpm-abaqus-benchmarks``); they are skipped, saying so, where
it is absent.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from coupler_cli.cli import DEFAULT_MODULES, sweep_variants, validate
from mldpm_case import Case

CASES = sorted((Path(__file__).resolve().parents[1] / "cases").glob("*.toml"))


def _decks_folder() -> Path:
    from mesh_gen.params import decks_dir

    return Path(decks_dir())


def test_cases_are_shipped():
    names = {p.name for p in CASES}
    assert "demo.toml" in names, f"cases/demo.toml missing; have {sorted(names)}"


@pytest.mark.parametrize("path", CASES, ids=[p.stem for p in CASES])
def test_case_validates(path):
    case = Case.load(path)
    if "deck" in case.data.get("mesh", {}) and not _decks_folder().is_dir():
        pytest.skip(f"{path.name} needs the paper's decks at {_decks_folder()} (absent here)")
    validate(case, DEFAULT_MODULES)
    if case.has("sweep"):
        variants = sweep_variants(case)
        assert variants, f"{path.name}: [sweep] gives no variant"
        for _values, vcase in variants:
            validate(vcase, DEFAULT_MODULES)
