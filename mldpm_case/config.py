"""The typed, frozen configuration of a case and the registry of section readers.

The case package parses the TOML once (:class:`~mldpm_case.document.Case`), refuses
old spellings, reads the shared tables itself (``[case]``, ``[biot]``) and asks the
reader each package registered for its section::

    # in flow_solver/case.py
    register_section("flow", read_flow)        # read_flow(case, config_so_far) -> FlowConfig

    # anywhere
    cfg = mldpm_case.load("cases/demo.toml")  # CaseConfig
    cfg.flow.material.kappa_0, cfg.mech.loads[0].history.rise_time, cfg.biot

A reader is called with the document and a dict of the sections read so far (in
:data:`ORDER`), so that ``[post]`` consumes the typed ``mech``/``flow``/``coupling``
objects instead of re-reading their tables. The resulting :class:`CaseConfig` is what
crosses package boundaries; the document stays inside the case package and the
section readers.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

from .document import Case, CaseError
from .spelling import check_spellings

#: run modes of ``[case] mode``
MODES = ("two-way", "mech", "flow")
#: sections in reading order (a reader sees the ones before it)
ORDER = ("coupling", "sweep", "mesh", "mech", "flow", "post", "parallel")
#: the tables the case package reads itself
OWN = ("case", "biot")

Reader = Callable[[Case, Mapping[str, Any]], Any]


@dataclass(frozen=True)
class SectionReader:
    name: str
    read: Reader
    #: where the keys are documented (for messages)
    doc: str = ""


_READERS: dict[str, SectionReader] = {}


def register_section(name: str, read: Reader, doc: str = "") -> None:
    """Register ``read(case, sections_so_far) -> object`` as the reader of ``[name]``.

    Called once at import by the owning package; registering another function for
    the same name is an error (two owners of one section)."""
    old = _READERS.get(name)
    if (
        old is not None
        and old.read is not read
        and (old.read.__module__, old.read.__qualname__) != (read.__module__, read.__qualname__)
    ):
        raise RuntimeError(
            f"[{name}] already has a reader ({old.read.__module__}."
            f"{old.read.__qualname__}); one section, one owner"
        )
    _READERS[name] = SectionReader(name, read, doc)


def registered() -> tuple[str, ...]:
    return tuple(_READERS)


@dataclass(frozen=True)
class CaseConfig:
    """One case, read and checked: the only form in which a case crosses packages."""

    #: the case file (for messages) and its text (recorded with the results)
    path: str
    text: str
    #: ``[case]``: name (the results folder), description, run mode
    name: str
    description: str
    mode: str
    #: ``[biot] b``: the Biot coefficient [-], shared by both solvers (None: not given)
    biot: float | None
    #: the typed sections (None where the case has none or it was not read)
    mesh: Any = None
    mech: Any = None
    flow: Any = None
    coupling: Any = None
    post: Any = None
    sweep: Any = None
    #: ``[parallel]``: MPI ranks of the mechanics (``mech_solver.parallel.settings``)
    parallel: Any = None
    #: other registered sections (e.g. a test solver's own table), read-only
    extra: Mapping[str, Any] = field(default_factory=lambda: MappingProxyType({}))

    def section(self, name: str) -> Any:
        if name in ORDER:
            return getattr(self, name)
        return self.extra.get(name)

    def has(self, name: str) -> bool:
        return self.section(name) is not None

    @property
    def folder(self) -> Path | None:
        """The case file's folder (None for an in-memory case)."""
        return None if self.path == "<string>" else Path(self.path).parent


def read_common(case: Case) -> dict:
    """``[case]`` (name, description, mode) and ``[biot]`` (b), read by the case package."""
    sec = case.section("case", required=False)
    name = sec.get_str("name", Path(case.path).stem if case.path != "<string>" else "case")
    # the default results folder is results/<name>: one plain folder name, never a path
    if (
        name in ("", ".", "..")
        or any(c in name for c in "/\\")
        or any(ord(c) < 32 or ord(c) == 127 for c in name)
    ):
        raise sec.error(
            "name",
            f"must be a plain folder name (no '/', '..', control "
            f"characters), got {name!r}; use --out for another place",
        )
    description = sec.get_str("description", "")
    mode = sec.get_str("mode", "two-way", choices=MODES)
    sec.reject_unknown()
    bsec = case.section("biot", required=False)
    biot = bsec.get_float("b", None, min=0.0, max=1.0)
    bsec.reject_unknown()
    return {"name": name, "description": description, "mode": mode, "biot": biot}


def biot_of(case: Case, required_by: str = "") -> float | None:
    """``[biot] b`` [-]; with ``required_by``, a missing value is an error naming who needs it."""
    sec = case.section("biot", required=False)
    b = sec.get_float("b", None, min=0.0, max=1.0)
    if b is None and required_by:
        raise CaseError(
            f"{case.path}: [biot] b: missing; {required_by} needs the Biot "
            "coefficient: add [biot] b = ... (one value, shared by both solvers)"
        )
    return b


def read_config(case: Case, sections: tuple[str, ...] | None = None) -> CaseConfig:
    """Read ``case`` into a :class:`CaseConfig`.

    ``sections`` names the sections to read (default: every section the document
    has); each needs a registered reader, else the error names the package to import.
    A table no reader owns is refused (a typo of a section name must not pass)."""
    check_spellings(case)
    common = read_common(case)
    # a known section given as a non-table (``coupling = 0``) is read too: its reader
    # refuses it naming the key, instead of the section going missing
    present = [k for k in case.data if k not in OWN and (k in ORDER or k in _READERS)]
    wanted = present if sections is None else [s for s in sections if s in present]
    done: dict[str, Any] = dict(common)
    order = [s for s in ORDER if s in wanted] + [s for s in wanted if s not in ORDER]
    for name in order:
        reader = _READERS.get(name)
        if reader is None:
            raise CaseError(
                f"{case.path}: [{name}]: no reader registered for this section "
                f"(registered: {', '.join(_READERS) or 'none'}); import the "
                "package that owns it before reading the case"
            )
        done[name] = reader.read(case, MappingProxyType(done))
    extra = {k: v for k, v in done.items() if k not in ORDER and k not in common}
    from . import writer

    return CaseConfig(
        path=case.path,
        text=case.text or writer.dumps(case.data),
        **common,
        **{k: done.get(k) for k in ORDER},
        extra=MappingProxyType(extra),
    )


def load(path: str | Path, sections: tuple[str, ...] | None = None) -> CaseConfig:
    """Parse and read the case file at ``path`` (see :func:`read_config`)."""
    return read_config(Case.load(path), sections)


def from_text(
    text: str, path: str = "<string>", sections: tuple[str, ...] | None = None
) -> CaseConfig:
    """Parse and read a case given as TOML text (see :func:`read_config`)."""
    return read_config(Case.from_text(text, path), sections)


def as_config(case: Case | CaseConfig, sections: tuple[str, ...] | None = None) -> CaseConfig:
    """``case`` as a :class:`CaseConfig`: returned as is, or a parsed document read once
    (``sections`` as in :func:`read_config`). The entry point of every package's
    public API, so that in-memory documents (tests, benchmarks) take the same path."""
    if isinstance(case, CaseConfig):
        return case
    return read_config(case, sections)


def require(cfg: CaseConfig, name: str, who: str) -> Any:
    """``cfg``'s section ``name``, or a CaseError saying ``who`` needs it."""
    sec = cfg.section(name)
    if sec is None:
        raise CaseError(
            f"{cfg.path}: missing section [{name}]; {who} needs it: add it "
            "(see docs/case-format.md)"
        )
    return sec
