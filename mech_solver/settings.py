"""The ``[mech]`` section of a case file, validated (keys in docs/case-mech.md).

:func:`validate_case` reads every key of ``[mech]`` and its sub-tables, refuses
unknown keys, and, given the mesh, checks set names against it and the time
step against the stable limit -- all before any step runs. Every error is an
:class:`mldpm_case.CaseError` that names the file, the key and the fix.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mldpm_case import (
    Case,
    CaseConfig,
    CaseError,
    History,
    Section,
    biot_of,
    register_section,
)
from mldpm_case.history import read_multiplier

from .law import MaterialParams

#: dof components by name: translations u*, rotations r*
COMPONENTS = {"ux": 0, "uy": 1, "uz": 2, "rx": 3, "ry": 4, "rz": 5}
#: shorthands in ``components``
COMPONENT_GROUPS = {
    "u": ("ux", "uy", "uz"),
    "r": ("rx", "ry", "rz"),
    "all": ("ux", "uy", "uz", "rx", "ry", "rz"),
}
BC_KINDS = ("fixed", "displacement", "velocity")
LOAD_KINDS = ("pressure", "traction", "body")
SCATTERS = ("chunks", "csr")


@dataclass(frozen=True)
class BCSpec:
    """One ``[[mech.bc]]``: prescribed motion of some components of a node set."""

    name: str
    set: str
    #: component ids 0..5 (ux uy uz rx ry rz)
    components: tuple[int, ...]
    kind: str
    #: displacement [m, rad] or velocity [m/s, rad/s] times the history; 0 for "fixed"
    value: float
    history: History

    def prescribed_at(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(u, v) of the constrained components at each of the times ``t``."""
        t = np.asarray(t, dtype=float)
        if self.kind == "fixed":
            return np.zeros_like(t), np.zeros_like(t)
        h = self.history
        if self.kind == "displacement":
            return self.value * h.value_at(t), self.value * h.rate_at(t)
        return self.value * h.integral_at(t), self.value * h.value_at(t)

    def prescribed(self, t: float) -> tuple[float, float]:
        """(u, v) of the constrained components at time t."""
        if self.kind == "fixed":
            return 0.0, 0.0
        if self.kind == "displacement":
            return self.value * self.history.value(t), self.value * self.history.rate(t)
        return self.value * self.history.integral(t), self.value * self.history.value(t)


@dataclass(frozen=True)
class LoadSpec:
    """One ``[[mech.load]]``: surface pressure/traction on a face set, or body force."""

    name: str
    kind: str
    #: face set (pressure, traction) or node set (body; "" = all particles)
    set: str
    #: pressure [Pa] (kind "pressure"), else unused
    value: float
    #: traction [Pa] or body force density [N/m^3], (3,)
    vector: np.ndarray
    history: History


@dataclass(frozen=True)
class PressureSpec:
    """``[mech.pressure]``: prescribed pore pressure p(t) per tet [Pa] (one-way Biot)."""

    #: uniform value [Pa] (used when ``file`` is None)
    value: float
    #: per-tet values file (.npy or text, n_tets values) or None
    file: Path | None
    history: History


@dataclass(frozen=True)
class TimeSpec:
    #: user time step [s] or None (then safety_factor * stable estimate)
    dt: float | None
    #: fraction of the stable step used when dt is not given [-]
    safety_factor: float
    #: allow a dt above the estimated stable limit
    force_dt: bool
    #: mass-proportional damping coefficient c [1/s] (force -c M v)
    mass_damping: float
    #: uniform mass scaling factor [-] (>= 1)
    mass_scale: float
    #: steps between checks of finiteness and energy growth
    check_every: int


@dataclass(frozen=True)
class OutputSpec:
    #: write per-facet fields (strains, tractions, openings, damage)
    facets: bool
    #: write mech.xdmf next to mech.h5
    xdmf: bool


@dataclass(frozen=True)
class MechSettings:
    material: MaterialParams
    time: TimeSpec
    bcs: tuple[BCSpec, ...]
    loads: tuple[LoadSpec, ...]
    pressure: PressureSpec | None
    output: OutputSpec
    scatter: str = "chunks"
    extra: dict = field(default_factory=dict)


def _vector(sec: Section, key: str, unit: str) -> np.ndarray:
    v = sec.get_list(key, length=3)
    for x in v:
        if isinstance(x, bool) or not isinstance(x, (int, float)):
            raise sec.error(key, f"entries must be numbers in {unit}, got {x!r}")
    return np.asarray(v, dtype=float)


def _components(sec: Section) -> tuple[int, ...]:
    raw = sec.raw("components")
    if isinstance(raw, str):
        raw = [raw]
    if not isinstance(raw, list) or not raw:
        raise sec.error("components", 'must be a non-empty list such as ["ux", "uz"]')
    comps: list[int] = []
    for c in raw:
        if not isinstance(c, str):  # a list or table is unhashable: name it, do not crash
            raise sec.error("components", f'entries must be names such as "ux", got {c!r}')
        for n in COMPONENT_GROUPS.get(c, (c,)):
            if n not in COMPONENTS:
                raise sec.error(
                    "components", f"unknown component {n!r}; use ux uy uz rx ry rz (or u, r, all)"
                )
            if COMPONENTS[n] not in comps:
                comps.append(COMPONENTS[n])
    return tuple(sorted(comps))


def _read_bc(sec: Section, i: int) -> BCSpec:
    set_name = sec.get_str("set")
    comps = _components(sec)
    kind = sec.get_str("kind", "fixed", choices=BC_KINDS)
    if kind == "fixed":
        value, hist = 0.0, History.constant()
        for k in ("value", "history", "rise_time", "start", "times", "values"):
            if sec.has(k):
                raise sec.error(
                    k,
                    'a fixed bc takes no value or history; use kind = "displacement" or "velocity"',
                )
    else:
        unit = "m or rad" if kind == "displacement" else "m/s or rad/s"
        value = sec.get_float(
            "value", unit=unit, typical=(1e-12, 10.0) if kind == "displacement" else (1e-12, 1e3)
        )
        hist = read_multiplier(sec)
    name = sec.get_str("name", f"bc{i}_{set_name}")
    sec.reject_unknown()
    return BCSpec(name=name, set=set_name, components=comps, kind=kind, value=value, history=hist)


def _read_load(sec: Section, i: int) -> LoadSpec:
    kind = sec.get_str("kind", choices=LOAD_KINDS)
    value = 0.0
    vector = np.zeros(3)
    if kind == "pressure":
        set_name = sec.get_str("set")
        value = sec.get_float("value", typical=(1e-3, 1e11), unit="Pa")
    elif kind == "traction":
        set_name = sec.get_str("set")
        vector = _vector(sec, "vector", "Pa")
    else:
        set_name = sec.get_str("set", "")
        vector = _vector(sec, "vector", "N/m^3")
    hist = read_multiplier(sec)
    name = sec.get_str("name", f"load{i}_{kind}_{set_name or 'all'}")
    sec.reject_unknown()
    return LoadSpec(name=name, kind=kind, set=set_name, value=value, vector=vector, history=hist)


def _read_pressure(sec: Section) -> PressureSpec:
    has_v, has_f = sec.has("value"), sec.has("file")
    if has_v == has_f:
        raise sec.error("value", "give either value (uniform p [Pa]) or file (per-tet values)")
    value = sec.get_float("value", 0.0, typical=(1e-3, 1e11), unit="Pa") if has_v else 0.0
    file = sec.get_path("file") if has_f else None
    if file is not None and not file.is_file():
        raise sec.error("file", f"{file} not found")
    hist = read_multiplier(sec)
    sec.reject_unknown()
    return PressureSpec(value=value, file=file, history=hist)


def read_settings(case: Case) -> MechSettings:
    """Read and check ``[mech]`` without the mesh (keys, types, ranges)."""
    top = case.section("mech")
    mat_sec = top.subsection("material", required=True)
    try:
        material = MaterialParams.from_section(mat_sec, b=biot_of(case) or 0.0)
    except ValueError as exc:
        if isinstance(exc, CaseError):
            raise
        raise CaseError(f"{case.path}: [mech.material]: {exc}") from None

    ts = top.subsection("time")
    dt = ts.get_float("dt", None, min_exclusive=0.0, typical=(1e-12, 1.0), unit="s")
    time = TimeSpec(
        dt=dt,
        safety_factor=ts.get_float("safety_factor", 0.8, min_exclusive=0.0, max=1.0),
        force_dt=ts.get_bool("force_dt", False),
        mass_damping=ts.get_float("mass_damping", 0.0, min=0.0, typical=(1e-3, 1e9), unit="1/s"),
        mass_scale=ts.get_float("mass_scale", 1.0, min=1.0, max=1e12),
        check_every=ts.get_int("check_every", 100, min=1),
    )
    ts.reject_unknown()

    bcs = tuple(_read_bc(s, i) for i, s in enumerate(case.sections("mech.bc")))
    loads = tuple(_read_load(s, i) for i, s in enumerate(case.sections("mech.load")))
    top.raw("bc", None)
    top.raw("load", None)
    names = [b.name for b in bcs]
    if len(set(names)) != len(names):
        raise CaseError(f"{case.path}: [[mech.bc]] name: names must be unique, got {names}")
    pressure = None
    if top.has("pressure"):
        pressure = _read_pressure(top.subsection("pressure"))
    os_ = top.subsection("output")
    output = OutputSpec(facets=os_.get_bool("facets", True), xdmf=os_.get_bool("xdmf", True))
    os_.reject_unknown()
    scatter = top.get_str("scatter", "chunks", choices=SCATTERS)
    top.reject_unknown()
    return MechSettings(
        material=material,
        time=time,
        bcs=bcs,
        loads=loads,
        pressure=pressure,
        output=output,
        scatter=scatter,
    )


def _read_section(case: Case, sections) -> MechSettings:
    return read_settings(case)


register_section("mech", _read_section, "docs/case-mech.md")


def check_against_mesh(case: CaseConfig, settings: MechSettings, mesh) -> None:
    """Set names of bcs and loads exist in the mesh; a pressure file has one value per tet."""
    node_sets = sorted(mesh.node_sets)
    face_sets = sorted(mesh.face_sets)
    for i, b in enumerate(settings.bcs):
        if b.set not in mesh.node_sets:
            raise CaseError(
                f"{case.path}: [mech.bc[{i}]] set: unknown node set {b.set!r}; "
                f"the mesh has {node_sets}"
            )
    for i, ld in enumerate(settings.loads):
        if ld.kind == "body":
            if ld.set and ld.set not in mesh.node_sets:
                raise CaseError(
                    f"{case.path}: [mech.load[{i}]] set: unknown node set "
                    f"{ld.set!r}; the mesh has {node_sets}"
                )
        elif ld.set not in mesh.face_sets:
            raise CaseError(
                f"{case.path}: [mech.load[{i}]] set: unknown face set {ld.set!r}; "
                f"the mesh has {face_sets}"
            )
    if settings.pressure is not None and settings.pressure.file is not None:
        p = load_pressure_file(settings.pressure.file)
        if p.shape != (mesh.tets.n,):
            raise CaseError(
                f"{case.path}: [mech.pressure] file: {settings.pressure.file} has "
                f"{p.size} values, the mesh has {mesh.tets.n} tets"
            )


def load_pressure_file(path: Path) -> np.ndarray:
    """Per-tet pressures [Pa] from a .npy or whitespace text file."""
    if path.suffix == ".npy":
        return np.asarray(np.load(path), dtype=float).ravel()
    return np.loadtxt(path, dtype=float).ravel()


def check_time_step(case: CaseConfig, settings: MechSettings, dt_stable: float) -> float:
    """The step to use [s]: the user's if at most the stable limit (or forced), else refuse."""
    ts = settings.time
    if ts.dt is None:
        return ts.safety_factor * dt_stable
    if ts.dt > dt_stable and not ts.force_dt:
        raise CaseError(
            f"{case.path}: [mech.time] dt: {ts.dt:g} s is above the estimated stable limit "
            f"{dt_stable:g} s of this mesh; use dt <= {ts.safety_factor * dt_stable:.3g} s, "
            f"remove dt to use {ts.safety_factor:g} x the limit, raise mass_scale, or set "
            f"force_dt = true"
        )
    return ts.dt


# [parallel] (the MPI ranks of the mechanics) is readable wherever [mech] is
from .parallel import settings as _parallel_settings  # noqa: E402,F401
