"""``mldpm-run --sweep``: every variant of the case's ``[sweep]`` table, validated before
any runs, each run into ``OUT/<key=value,...>/``; ``sweep.json`` records their exit
codes and ``sweep_case.toml`` the sweep's own case (for ``mldpm-post``)."""

from __future__ import annotations

import json
import logging
from pathlib import Path

from ipc.errors import (
    EXIT_CASE,
    EXIT_INTERRUPT,
    EXIT_OK,
)
from mldpm_case import Case, CaseConfig, CaseError, read_sweep
from mldpm_case.config import read_common

from . import post as _post
from .run import DEFAULT_MODULES, run_case, validate

_log = logging.getLogger(__name__)


def sweep_variants(case: Case | CaseConfig) -> list[tuple[dict, Case]]:
    """[(values, variant document)] of the case's ``[sweep]`` table
    (:func:`mldpm_case.read_sweep`)."""
    doc = case if isinstance(case, Case) else Case.from_text(case.text, case.path)
    return [(dict(v.values), Case.from_text(v.text, doc.path)) for v in read_sweep(doc).variants]


def _variant_name(values: dict) -> str:
    s = ",".join(f"{k}={v}" for k, v in values.items())
    return "".join(c if c.isalnum() or c in "._=,-+" else "_" for c in s)


def run_sweep(
    case: Case,
    out: Path,
    modules: dict | None = None,
    extra_pythonpath=(),
    mech_ranks: int | None = None,
) -> int:
    try:
        read_common(case)
        variants = sweep_variants(case)
    except CaseError as exc:
        _log.error(f"error: {exc}")
        return EXIT_CASE
    out.mkdir(parents=True, exist_ok=True)
    # validate all variants before running any
    cases = []
    for values, variant in variants:
        sub = out / _variant_name(values)
        sub.mkdir(parents=True, exist_ok=True)
        text = variant.text
        path = sub / "case.toml"
        path.write_text(text)
        try:
            vcase = validate(
                Case.from_text(text, str(path)), {**DEFAULT_MODULES, **(modules or {})}, mech_ranks
            ).case
        except CaseError as exc:
            _log.error(f"error: variant {values}: {exc}")
            return EXIT_CASE
        cases.append((values, sub, vcase))
    _log.info(f"mldpm-run: sweep of {len(cases)} variants into {out}")
    # the sweep's own case, for mldpm-post (also after a partial sweep)
    (out / "sweep_case.toml").write_text(case.text)
    results, worst = [], EXIT_OK
    for i, (values, sub, vcase) in enumerate(cases):
        _log.info(f"--- variant {i + 1}/{len(cases)}: {values}")
        code = run_case(vcase, sub, modules, extra_pythonpath, mech_ranks=mech_ranks)
        results.append({"values": values, "dir": sub.name, "exit_code": code})
        (out / "sweep.json").write_text(json.dumps(results, indent=2) + "\n")
        if code == EXIT_INTERRUPT:
            return code
        worst = worst or code
    done = [r for r in results if r["exit_code"] == EXIT_OK]
    if done and case.has("post"):
        if len(done) < len(results):
            _log.info(
                f"post: {len(results) - len(done)} of {len(results)} variants failed; "
                "post-processing the others"
            )
        try:
            for p in _post.run_sweep(case, out, done):
                _log.info(f"post: {p}")
        except Exception as exc:  # a failed plot must not hide finished runs
            _log.info(
                f"post: failed ({type(exc).__name__}: {exc}); the runs' results are intact; "
                f"retry with: mldpm-post {out}"
            )
    return worst
