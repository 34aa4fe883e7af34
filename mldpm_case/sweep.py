"""``[sweep]``: variants of a case, each a full case document of its own.

::

    [sweep]
    mode = "product"                 # or "zip" (lists of equal length)
    "mesh.seed" = [1, 2, 3]          # dotted keys that exist in the case
    "biot.b" = [0.5, 1.0]

A sweep varies the document, so it lives with the document: each variant is the
case's own text (its comments kept, :func:`mldpm_case.writer.edit`) without
``[sweep]`` and with the listed keys set, read again like any case file.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from . import writer
from .config import register_section
from .document import Case, CaseError


@dataclass(frozen=True)
class Variant:
    #: the swept keys and their values in this variant
    values: Mapping[str, Any]
    #: the variant's case file text
    text: str


@dataclass(frozen=True)
class Sweep:
    mode: str
    variants: tuple[Variant, ...]


def _get_dotted(data: dict, dotted: str):
    node = data
    for part in dotted.split("."):
        if not isinstance(node, dict) or part not in node:
            raise KeyError(dotted)
        node = node[part]
    return node


def read_sweep(case: Case, sections: Mapping[str, Any] | None = None) -> Sweep:
    """The variants of ``case``'s ``[sweep]`` table (keys checked to exist)."""
    sec = case.section("sweep")
    how = sec.get_str("mode", "product", choices=("product", "zip"))
    keys = [k for k in sec.data if k != "mode"]
    if not keys:
        raise CaseError(f'{case.path}: [sweep] lists no keys; add e.g. "biot.b" = [0, 0.5]')
    lists = []
    for k in keys:
        v = sec.raw(k)
        if not isinstance(v, list) or not v:
            raise sec.error(k, f"must be a non-empty list of values, got {v!r}")
        try:
            _get_dotted(case.data, k)
        except KeyError:
            raise sec.error(
                k,
                f"the case has no key {k!r}; a sweep varies existing keys "
                "(write its default value in the case first)",
            ) from None
        lists.append(v)
    if how == "zip":
        if len({len(v) for v in lists}) != 1:
            raise sec.error("mode", "'zip' needs lists of equal length")
        combos = list(zip(*lists, strict=True))
    else:
        combos = list(itertools.product(*lists))
    # each variant is the case's own text, comments kept, with the swept keys set
    text = case.text or writer.dumps(case.data)
    out = []
    for combo in combos:
        values = dict(zip(keys, combo, strict=True))
        out.append(Variant(values=values, text=writer.edit(text, values, drop=("sweep",))))
    return Sweep(mode=how, variants=tuple(out))


register_section("sweep", read_sweep, "docs/case-format.md")
