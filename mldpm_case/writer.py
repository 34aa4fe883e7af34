"""A small TOML writer for plain case data (sweep variants, imported decks, tests).

Only what case files hold: tables, arrays of tables, strings, bools, ints,
floats, and (nested) lists of those. ``tomllib.loads(dumps(d)) == d``.
"""

from __future__ import annotations

import math
import re

import numpy as np

_BARE = re.compile(r"^[A-Za-z0-9_-]+$")


def _key(k: str) -> str:
    return k if _BARE.match(k) else _str(k)


def _str(s: str) -> str:
    out = s.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n").replace("\t", "\\t")
    out = "".join(c if ord(c) >= 0x20 or c in "\\" else f"\\u{ord(c):04x}" for c in out)
    return f'"{out}"'


def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return _str(v)
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def _is_table_array(v) -> bool:
    return isinstance(v, list) and len(v) > 0 and all(isinstance(x, dict) for x in v)


def dumps(data: dict) -> str:
    lines: list[str] = []
    _table(data, [], lines)
    return "\n".join(lines).lstrip("\n") + "\n"


def _table(d: dict, path: list[str], lines: list[str]) -> None:
    scalars = {k: v for k, v in d.items() if not isinstance(v, dict) and not _is_table_array(v)}
    for k, v in scalars.items():
        lines.append(f"{_key(k)} = {_value(v)}")
    for k, v in d.items():
        if isinstance(v, dict):
            sub = path + [k]
            lines.append("")
            lines.append("[" + ".".join(_key(p) for p in sub) + "]")
            _table(v, sub, lines)
        elif _is_table_array(v):
            sub = path + [k]
            for item in v:
                lines.append("")
                lines.append("[[" + ".".join(_key(p) for p in sub) + "]]")
                _table(item, sub, lines)


def dumps_commented(doc: dict, header: str = "") -> str:
    """TOML of a case document whose tables may hold ``"#"``: comment lines (a string or a
    list) written under the table header; numbers, strings, booleans and flat lists."""
    out: list[str] = [header] if header else []

    def val(v) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, (int, np.integer)):
            return str(int(v))
        if isinstance(v, (float, np.floating)):
            r = repr(float(f"{float(v):.15g}"))  # drop the unit conversion's last-bit noise
            return r if ("." in r or "e" in r or "n" in r) else r + ".0"
        if isinstance(v, str):
            return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
        if isinstance(v, (list, tuple, np.ndarray)):
            items = [val(x) for x in v]
            if len(items) <= 8:
                return "[" + ", ".join(items) + "]"
            rows = [", ".join(items[i:i + 6]) for i in range(0, len(items), 6)]
            return "[\n    " + ",\n    ".join(rows) + ",\n]"
        raise TypeError(f"cannot write {type(v).__name__} to TOML")

    def emit(table: dict, prefix: str) -> None:
        scalars = {k: v for k, v in table.items() if not isinstance(v, dict)
                   and not (isinstance(v, list) and v and isinstance(v[0], dict))}
        comments = table.get("#", None)
        if prefix and (scalars or not any(isinstance(v, dict) for v in table.values())):
            out.append(f"\n[{prefix}]")
        if comments:
            out.extend(f"# {c}" for c in (comments if isinstance(comments, list) else [comments]))
        for k, v in scalars.items():
            if k != "#":
                out.append(f"{k} = {val(v)}")
        for k, v in table.items():
            if isinstance(v, dict):
                emit(v, f"{prefix}.{k}" if prefix else k)
        for k, v in table.items():
            if isinstance(v, list) and v and isinstance(v[0], dict):
                name = f"{prefix}.{k}" if prefix else k
                for item in v:
                    out.append(f"\n[[{name}]]")
                    for kk, vv in item.items():
                        if kk == "#":
                            out.append(f"# {vv}")
                        else:
                            out.append(f"{kk} = {val(vv)}")

    emit(doc, "")
    return "\n".join(out).lstrip("\n") + "\n"
