"""mypy on the packages may only get better: no error beyond the baseline.

``tests/type_baseline.txt`` lists the errors mypy (``[tool.mypy]`` of pyproject.toml)
reported on the packages when the check was added, one a line as
``path: error: message  [code]`` (no line number, so that edits above an error do not
move it). The test runs mypy and fails on any error that is not in the baseline (as
many times as the baseline has it), printing the counts; an error fixed leaves the
baseline with a line to spare, which ``--update`` drops. The baseline only shrinks:
``--update`` refuses to add a line.

    python3 tests/test_type_baseline.py            # the check (pre-commit runs this)
    python3 tests/test_type_baseline.py --update   # after fixing errors: shrink the file
"""

from __future__ import annotations

import re
import sys
from collections import Counter
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
BASELINE = REPO / "tests" / "type_baseline.txt"
_LINE = re.compile(r"^(?P<path>[^:\s]+\.py):\d+(?::\d+)?: error: (?P<text>.*)$")


def mypy_errors() -> Counter:
    """Each error of ``mypy`` (the pyproject configuration, run in the repository) as
    ``path: error: text``, counted."""
    from mypy import api

    out, err, status = api.run(
        [
            "--config-file",
            str(REPO / "pyproject.toml"),
            "--no-error-summary",
            "--hide-error-context",
            "--no-pretty",
            "--cache-dir",
            str(REPO / ".mypy_cache"),
        ]
    )
    if status not in (0, 1) or err.strip():
        raise RuntimeError(f"mypy did not run (exit {status}): {err.strip() or out[-2000:]}")
    found: Counter = Counter()
    for line in out.splitlines():
        m = _LINE.match(line)
        if m:
            found[f"{m['path']}: error: {m['text']}"] += 1
    return found


def baseline() -> Counter:
    """The baseline's lines, counted (blank lines and ``#`` comments skipped)."""
    return Counter(
        line
        for line in BASELINE.read_text().splitlines()
        if line.strip() and not line.startswith("#")
    )


def compare(found: Counter, known: Counter) -> tuple[list[str], int]:
    """The errors beyond the baseline (each as often as it exceeds it), and how many
    baseline lines are fixed."""
    new = sorted((found - known).elements())
    return new, sum((known - found).values())


def _report(found: Counter, known: Counter) -> str:
    new, fixed = compare(found, known)
    lines = [
        f"mypy: {sum(found.values())} errors (baseline {sum(known.values())}); "
        f"{len(new)} new, {fixed} fixed"
    ]
    lines += [f"  new: {e}" for e in new]
    if fixed:
        lines.append(
            "  fixed errors: shrink the baseline with "
            "`python3 tests/test_type_baseline.py --update`"
        )
    return "\n".join(lines)


def test_compare_names_a_new_error_and_counts_a_fixed_one():
    """The bookkeeping alone (no mypy run): a second copy of a known error is new, a
    baseline line no longer reported is fixed."""
    known = Counter({"a.py: error: x  [misc]": 1, "b.py: error: y  [misc]": 1})
    found = Counter({"a.py: error: x  [misc]": 2})
    assert compare(found, known) == (["a.py: error: x  [misc]"], 1)
    assert compare(known, known) == ([], 0)


@pytest.mark.slow
def test_no_type_error_beyond_the_baseline():
    found, known = mypy_errors(), baseline()
    print(_report(found, known))
    new, _ = compare(found, known)
    assert not new, _report(found, known)


def main(argv: list[str]) -> int:
    found, known = mypy_errors(), baseline()
    print(_report(found, known))
    new, _ = compare(found, known)
    if new:
        return 1
    if "--update" in argv:
        header = [line for line in BASELINE.read_text().splitlines() if line.startswith("#")]
        body = sorted((found & known).elements())
        BASELINE.write_text("\n".join(header + body) + "\n")
        print(f"wrote {BASELINE.relative_to(REPO)}: {len(body)} errors")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
