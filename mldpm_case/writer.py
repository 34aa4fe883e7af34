"""TOML text of case documents, through tomlkit (a kept, comment-preserving library).

- :func:`dumps`: plain data (tables, arrays of tables, numbers, strings, booleans,
  lists) as TOML; ``tomllib.loads(dumps(d)) == d``;
- :func:`edit`: a case's own text with some dotted keys set and some tables removed,
  its comments and layout kept (the variants of a ``[sweep]``);
- :func:`dumps_commented`: a new document whose tables carry ``"#"`` entries as
  comment lines (the case file of an imported deck, :mod:`mldpm_case.deck`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import tomlkit
from tomlkit.items import Table

from .plain import plain as _plain


def dumps(data: Mapping[str, Any]) -> str:
    """``data`` as TOML text."""
    text = tomlkit.dumps(_plain(data))
    return text if text.endswith("\n") else text + "\n"


def edit(text: str, values: Mapping[str, Any], drop: tuple[str, ...] = ()) -> str:
    """``text`` with each dotted key of ``values`` set (the key must exist) and the
    top-level tables in ``drop`` removed; every comment is kept."""
    doc = tomlkit.parse(text)
    for name in drop:
        if name in doc:
            del doc[name]
    for dotted, value in values.items():
        *parents, last = dotted.split(".")
        node = doc
        for part in parents:
            node = node[part]
        node[last] = _plain(value)
    return tomlkit.dumps(doc)


def _number(v):
    """A deck value for the case: the unit conversion's last-bit noise dropped (15 digits)."""
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        return float(f"{float(v):.15g}")
    if isinstance(v, (list, tuple, np.ndarray)):
        return [_number(x) for x in v]
    return v


def _comments(table: Table, notes) -> None:
    for c in notes if isinstance(notes, list) else [notes]:
        table.add(tomlkit.comment(str(c)))


def _value(v):
    v = _number(v)
    if isinstance(v, list) and len(v) > 8:
        arr = tomlkit.array()
        arr.extend(v)
        return arr.multiline(True)
    return v


def _fill(table, data: Mapping[str, Any]) -> None:
    """Scalars and comments first, then sub-tables, then arrays of tables (TOML's order)."""
    if "#" in data and data["#"]:
        _comments(table, data["#"])
    for k, v in data.items():
        if k == "#" or isinstance(v, Mapping) or _is_table_array(v):
            continue
        table.add(k, _value(v))
    for k, v in data.items():
        if k != "#" and isinstance(v, Mapping):
            sub = tomlkit.table(is_super_table=not _has_scalars(v))
            _fill(sub, v)
            table.add(k, sub)
    for k, v in data.items():
        if k != "#" and _is_table_array(v):
            aot = tomlkit.aot()
            for item in v:
                t = tomlkit.table()
                _fill(t, item)
                aot.append(t)
            table.add(k, aot)


def _is_table_array(v) -> bool:
    return isinstance(v, list) and len(v) > 0 and all(isinstance(x, Mapping) for x in v)


def _has_scalars(d: Mapping[str, Any]) -> bool:
    return any(k == "#" or not (isinstance(v, Mapping) or _is_table_array(v)) for k, v in d.items())


def dumps_commented(doc: Mapping[str, Any], header: str = "") -> str:
    """TOML of a case document whose tables may hold ``"#"``: comment lines (a string or a
    list) written under the table header; numbers to 15 significant digits."""
    out = tomlkit.document()
    for line in header.splitlines():
        out.add(tomlkit.comment(line.removeprefix("#").strip()))
    _fill(out, doc)
    text = tomlkit.dumps(out)
    return text if text.endswith("\n") else text + "\n"
