"""Rewrite a case file's old spellings into the current ones, keeping its comments.

``python -m mldpm_case.migrate CASE.toml [...]`` rewrites in place and prints what
changed; the renames are those of :mod:`mldpm_case.spelling`:

- ``[[flow.bc]] type`` and ``[flow.mechanics.*] type`` -> ``kind``;
- ``t_ramp`` -> ``rise_time``;
- ``[mech.material] b`` and ``[flow.material] b`` -> one ``[biot] b`` (placed before
  the first ``[mech...]``/``[flow...]`` table); sweep keys ``"mech.material.b"`` /
  ``"flow.material.b"`` -> ``"biot.b"``.

Line based: it handles the layout the shipped cases use (one key per line).
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

_HEADER = re.compile(r"^\s*\[\[?\s*([A-Za-z0-9_.\-]+)\s*\]\]?")
_KEY = re.compile(r"^(\s*)([A-Za-z0-9_\-]+|\"[^\"]+\")(\s*=\s*)(.*)$")


def _value_of(rest: str) -> str:
    """The value text of ``key = value  # comment`` (comment dropped)."""
    return rest.split("#", 1)[0].strip()


def migrate_text(text: str) -> tuple[str, list[str]]:
    """(new text, one line per change)."""
    lines = text.splitlines(keepends=True)
    out: list[str] = []
    notes: list[str] = []
    table = ""
    biot: list[str] = []
    first_solver_table = None
    sweep_b_seen = False
    skipping = 0  # open brackets of a dropped multi-line array
    for ln in lines:
        if skipping:
            skipping += ln.split("#", 1)[0].count("[") - ln.split("#", 1)[0].count("]")
            continue
        h = _HEADER.match(ln)
        if h and not ln.lstrip().startswith("#"):
            table = h.group(1)
            if first_solver_table is None and table.split(".")[0] in ("mech", "flow"):
                first_solver_table = len(out)
            out.append(ln)
            continue
        m = _KEY.match(ln)
        if not m:
            out.append(ln)
            continue
        ind, key, eq, rest = m.groups()
        if key == "type" and (table == "flow.bc" or table.startswith("flow.mechanics.")):
            out.append(f"{ind}kind{eq}{rest}\n" if ln.endswith("\n") else f"{ind}kind{eq}{rest}")
            notes.append(f"[{table}] type -> kind")
            continue
        if key == "t_ramp":
            # keep a trailing comment in its column: the new key is 3 characters longer
            rest = re.sub(r"^(\S+)( {4,})#", lambda m: m.group(1) + m.group(2)[3:] + "#", rest)
            new = f"{ind}rise_time{eq}{rest}"
            out.append(new + ("\n" if ln.endswith("\n") else ""))
            notes.append(f"[{table}] t_ramp -> rise_time")
            continue
        if key == "b" and table in ("mech.material", "flow.material"):
            biot.append(_value_of(rest))
            notes.append(f"[{table}] b -> [biot] b")
            continue
        if table == "sweep" and key in ('"mech.material.b"', '"flow.material.b"'):
            if sweep_b_seen:
                notes.append(f'[sweep] {key} dropped (one "biot.b")')
                v = _value_of(rest)
                skipping = v.count("[") - v.count("]")
                continue
            sweep_b_seen = True
            out.append(f'{ind}"biot.b"{eq}{rest}' + ("\n" if ln.endswith("\n") else ""))
            notes.append(f'[sweep] {key} -> "biot.b"')
            continue
        out.append(ln)
    if biot:
        values = sorted(set(biot))
        if len(values) > 1:
            raise ValueError(
                f"the Biot coefficient differs between [mech.material] and "
                f"[flow.material] ({' vs '.join(values)}); give one value"
            )
        block = [
            "[biot]\n",
            f"b = {values[0]}                         # Biot coefficient [-], "
            "shared by [mech] and [flow]\n",
            "\n",
        ]
        at = first_solver_table if first_solver_table is not None else len(out)
        while at > 0 and out[at - 1].lstrip().startswith("#"):  # above the table's comment
            at -= 1
        out[at:at] = block
    return "".join(out), notes


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if not args:
        print(__doc__.strip().splitlines()[0], file=sys.stderr)
        return 2
    for name in args:
        p = Path(name)
        new, notes = migrate_text(p.read_text())
        if notes:
            p.write_text(new)
        print(f"{p}: {len(notes)} change(s)" + "".join(f"\n  {n}" for n in notes))
    return 0


if __name__ == "__main__":
    sys.exit(main())
