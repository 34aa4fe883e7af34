"""The case model (issue 14.1): one package owns the schema, one typed configuration.

What is checked, and why:

- every shipped case is read into a :class:`mldpm_case.CaseConfig` by the section
  readers the packages register, and round-trips: the document written by our TOML
  writer reads back into a configuration equal field by field (arrays exactly), so
  the typed object carries everything the file says and nothing depends on its layout;
- the old drift: a flow pressure ramp without ``start`` begins at ``[flow.initial] p``
  in the solver *and* in the Terzaghi post-processor (which used to assume 0), and the
  ramp has one vocabulary (``rise_time``) in ``[mech]`` and ``[flow]``: the reference's
  rise time is the solver's History's, exactly;
- every old spelling is refused with an error naming the file, the table and the new
  spelling (``type`` -> ``kind``, ``t_ramp`` -> ``rise_time``, a per-solver ``b`` ->
  ``[biot] b``), and :mod:`mldpm_case.migrate` rewrites them;
- no package outside :mod:`mldpm_case` reads a case's raw tables (``.data``): grep.
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pytest
import tomllib

import coupler_cli.post  # noqa: F401  (registers [post] and, through it, every reader)
from mesh_gen.params import decks_dir
from mldpm_case import CaseConfig, CaseError, History, from_text, load, registered
from mldpm_case import writer as tomlwrite
from mldpm_case.document import Case
from mldpm_case.migrate import migrate_text

REPO = Path(__file__).resolve().parent.parent
CASES = sorted((REPO / "cases").glob("*.toml"))


def same(a, b, where: str = "config") -> None:
    """``a`` equals ``b`` field by field (dataclasses, mappings, sequences; arrays exactly)."""
    if dataclasses.is_dataclass(a) and not isinstance(a, type):
        assert type(a) is type(b), where
        for f in dataclasses.fields(a):
            same(getattr(a, f.name), getattr(b, f.name), f"{where}.{f.name}")
    elif isinstance(a, np.ndarray):
        assert isinstance(b, np.ndarray) and np.array_equal(a, b), where
    elif isinstance(a, Mapping):
        assert isinstance(b, Mapping) and list(a) == list(b), where
        for k in a:
            same(a[k], b[k], f"{where}[{k!r}]")
    elif isinstance(a, list | tuple):
        assert type(a) is type(b) and len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            same(x, y, f"{where}[{i}]")
    elif isinstance(a, float) and math.isnan(a):
        assert isinstance(b, float) and math.isnan(b), where
    else:
        assert a == b, f"{where}: {a!r} != {b!r}"


def _needs_decks(case: Case) -> bool:
    return case.has("mesh.deck") and not decks_dir().is_dir()


@pytest.mark.parametrize("path", CASES, ids=[p.stem for p in CASES])
def test_shipped_case_reads_and_round_trips(path):
    doc = Case.load(path)
    if _needs_decks(doc):
        pytest.skip(f"{path.name} needs the paper's decks at {decks_dir()}")
    cfg = load(path)
    assert isinstance(cfg, CaseConfig) and dataclasses.is_dataclass(cfg)
    for name in ("coupling", "mesh", "mech", "flow", "post"):
        assert cfg.section(name) is not None, f"{path.name}: [{name}] not read"
    assert cfg.biot is not None and cfg.mech.material.b == cfg.flow.material.b == cfg.biot
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.mode = "mech"  # type: ignore[misc]
    again = from_text(tomlwrite.dumps(doc.data), str(path))
    skip = ("text", "sweep")  # texts: the writer's layout, not the file's
    same(
        {f.name: getattr(cfg, f.name) for f in dataclasses.fields(cfg) if f.name not in skip},
        {f.name: getattr(again, f.name) for f in dataclasses.fields(again) if f.name not in skip},
    )
    if cfg.sweep is not None:
        same(
            [(v.values, tomllib.loads(v.text)) for v in cfg.sweep.variants],
            [(v.values, tomllib.loads(v.text)) for v in again.sweep.variants],
            "sweep",
        )


def test_every_section_has_a_registered_reader():
    assert {"coupling", "sweep", "mesh", "mech", "flow", "post"} <= set(registered())


# ------------------------------------------------------------------ the drift cases
def _mode2(edit=lambda s: s) -> str:
    text = (REPO / "cases" / "terzaghi_mode2.toml").read_text()
    return edit(text.split("\n[sweep]")[0])


def _bc_top(cfg: CaseConfig):
    (bc,) = [b for b in cfg.flow.bcs if b.set == "top"]
    return bc


def test_ramp_without_start_begins_at_p_init_in_solver_and_post():
    """A ramp with no ``start`` and ``[flow.initial] p`` = 0.1 MPa starts at 0.1 MPa for the
    flow solver; the post-processor sees the same History and refuses it (its reference
    is a ramp from 0) instead of assuming 0, as it did before the case model."""
    text = _mode2(lambda s: s.replace("[flow.time]", "[flow.initial]\np = 1.0e5\n\n[flow.time]"))
    doc = Case.from_text(text, "drift.toml")
    from flow_solver.case import read_flow

    hist = read_flow(doc).bcs[0].history
    assert hist.kind == "ramp" and hist.value(0.0) == 1.0e5 and hist.value(17280.0) == 1.0e6
    with pytest.raises(CaseError, match=r"\[flow.bc\[0\]\] history: .*starts at 100000 Pa"):
        from_text(text, "drift.toml")
    ok = from_text(
        text.replace("rise_time = 17280.0", "rise_time = 17280.0\nstart = 0.0"), "drift.toml"
    )
    bc = _bc_top(ok)
    assert bc.history.value(0.0) == 0.0 and ok.flow.p_init == 1.0e5
    assert ok.post.setup.rise_time == bc.history.rise_time == 17280.0
    assert ok.post.setup.load == bc.history.end == 1.0e6


def test_one_ramp_vocabulary_in_mech_and_flow():
    """``rise_time`` in both sections, one History type; the Terzaghi reference takes
    the mech ramp times k_time (mode 1) and the flow ramp itself (mode 2)."""
    m1 = load(REPO / "cases" / "terzaghi_mode1.toml")
    (ld,) = [x for x in m1.mech.loads if x.set == "top"]
    assert isinstance(ld.history, History) and ld.history.kind == "ramp"
    assert ld.history.value(0.5e-3) == 0.5 and ld.history.value(1.0) == 1.0  # multiplier
    assert m1.post.setup.rise_time == ld.history.rise_time * m1.coupling.k_time
    m2 = from_text(_mode2(), "m2.toml")
    h = _bc_top(m2).history
    assert type(h) is type(ld.history) and h.kind == "ramp"
    assert h.value(8640.0) == pytest.approx(0.5e6, rel=1e-15)  # a value [Pa]
    assert m2.post.setup.rise_time == h.rise_time


# ------------------------------------------------------------------ old spellings
@pytest.mark.parametrize(
    "old,new,words",
    [
        (
            'kind = "pressure"\nvalue = 1.0e6',
            'type = "pressure"\nvalue = 1.0e6',
            (r"\[flow.bc\[0\]\] type", "kind = 'pressure'"),
        ),
        ("rise_time = 17280.0", "t_ramp = 17280.0", (r"\[flow.bc\[0\]\] t_ramp", "rise_time")),
        ("rho_f = ", "b = 0.5\nrho_f = ", (r"\[flow.material\] b", r"\[biot\] b = 0.5")),
        ("rho_s = ", "b = 0.5\nrho_s = ", (r"\[mech.material\] b", r"\[biot\] b = 0.5")),
    ],
)
def test_old_spelling_names_the_new_one(old, new, words):
    text = _mode2(lambda s: s.replace(old, new, 1))
    assert text != _mode2()
    with pytest.raises(CaseError) as err:
        from_text(text, "old.toml")
    msg = str(err.value)
    assert msg.startswith("old.toml: "), msg
    for w in words:
        assert re.search(w, msg), (w, msg)


def test_mech_t_ramp_is_refused_too():
    text = (REPO / "cases" / "terzaghi_mode1.toml").read_text().split("\n[sweep]")[0]
    with pytest.raises(CaseError, match=r"\[mech.load\[0\]\] t_ramp: renamed: write rise_time"):
        from_text(text.replace("rise_time = 1.0e-3", "t_ramp = 1.0e-3"), "old.toml")


def test_migrate_rewrites_the_old_spellings():
    """The pre-14 form of a case migrates to a document that reads as the shipped one."""
    old = _mode2(
        lambda s: (
            re.sub(r"\[biot\]\nb = 0.5[^\n]*\n", "", s)
            .replace("rho_s = ", "b = 0.5\nrho_s = ")
            .replace("rho_f = ", "b = 0.5\nrho_f = ")
            .replace('kind = "pressure"', 'type = "pressure"')
            .replace("rise_time = 17280.0", "t_ramp = 17280.0")
        )
    )
    new, notes = migrate_text(old)
    assert len(notes) == 4, notes
    same(from_text(new, "m.toml").flow, from_text(_mode2(), "m.toml").flow)
    assert from_text(new, "m.toml").biot == 0.5


# ------------------------------------------------------------------ no raw reads
RAW = re.compile(
    r"\b(case|vcase|doc|sec|section|top)\.data\b|\.data\.get\(|"
    r"\[\"(mesh|mech|flow|coupling|post|case)\"\]\["
)


def test_no_raw_reads_of_case_tables_outside_the_case_package():
    """Solvers, mesh, post-processing and the orchestrator read the typed configuration
    (or, in a section reader, the checked :class:`mldpm_case.Section` API), never the
    parsed TOML dictionaries. Benchmarks and tests may edit documents."""
    hits = []
    for pkg in ("coupler_cli", "mech_solver", "flow_solver", "ipc", "mesh_gen"):
        for p in sorted((REPO / pkg).rglob("*.py")):
            for i, line in enumerate(p.read_text().splitlines(), 1):
                if RAW.search(line.split("#", 1)[0]):
                    hits.append(f"{p.relative_to(REPO)}:{i}: {line.strip()}")
    assert not hits, "\n".join(hits)
