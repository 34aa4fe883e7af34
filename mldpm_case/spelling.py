"""Old spellings of the case schema, refused with an error that names the new one.

One concept has one spelling in every section (docs/case-format.md, "One spelling
per concept"): a boundary condition's or prescribed field's type is ``kind``; a
ramp is ``history = "ramp"`` with ``rise_time`` (and, for a value, ``start``); the
Biot coefficient is given once, as ``[biot] b``, and both solvers use it.
"""

from __future__ import annotations

from .document import Case, CaseError

#: (tables the key may sit in, old key, the fix)
RENAMED = (
    (("flow.bc",), "type", "renamed: write kind = {value!r} (one spelling with [[mech.bc]])"),
    (
        ("flow.mechanics.crack_opening_normal", "flow.mechanics.volumetric_strain"),
        "type",
        "renamed: write kind = {value!r}",
    ),
    (
        (
            "flow.bc",
            "flow.mechanics.crack_opening_normal",
            "flow.mechanics.volumetric_strain",
            "mech.bc",
            "mech.load",
            "mech.pressure",
        ),
        "t_ramp",
        "renamed: write rise_time = {value!r} (one ramp vocabulary in [mech] and [flow])",
    ),
    (
        ("mech.material", "flow.material"),
        "b",
        "moved: the Biot coefficient is given once, shared by both solvers; write it as "
        "[biot] b = {value!r} and remove it here",
    ),
)


def _tables(case: Case, dotted: str) -> list[tuple[str, dict]]:
    """(name for messages, table) of ``dotted``, a table or an array of tables."""
    node = case.data
    for part in dotted.split("."):
        if not isinstance(node, dict) or part not in node:
            return []
        node = node[part]
    if isinstance(node, dict):
        return [(dotted, node)]
    if isinstance(node, list):
        return [(f"{dotted}[{i}]", t) for i, t in enumerate(node) if isinstance(t, dict)]
    return []


def check_spellings(case: Case) -> None:
    """Refuse every old spelling in ``case``, naming the table, the key and the new form."""
    for tables, old, fix in RENAMED:
        for dotted in tables:
            for name, table in _tables(case, dotted):
                if old in table:
                    raise CaseError(f"{case.path}: [{name}] {old}: " + fix.format(value=table[old]))
