"""The ``[flow]`` section of a case file, validated (keys in docs/case-flow.md).

:func:`validate_case` reads and checks everything the flow solver needs before
any step: materials (signs and plausible unit scales), time stepping, the
linear/Newton solver, boundary conditions (known face sets, histories) and the
prescribed mechanical inputs (file lengths). Errors are
:class:`mldpm_case.CaseError` naming the file, the key and the fix.

Without a mesh, face-set names are checked against the sets the ``[mesh]``
geometry makes (prism: left/right/front/back/bottom/top; cylinders:
inner/outer/bottom/top) and file lengths are checked later; with a mesh
(``validate_case(case, mesh)``, done by :class:`flow_solver.solver.FlowSolver`
before the first step) both are checked against the mesh itself.

All times inside ``[flow]`` are physical (flow) time ``t_f = k_time * t_m`` [s].
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mldpm_case import (
    Case,
    CaseConfig,
    CaseError,
    History,
    Section,
    as_config,
    biot_of,
    register_section,
    registered,
    require,
)
from mldpm_case.history import read_table, read_value_history

from .assembly import BOUNDARY_LAYERS, CRACK_STORAGES
from .linalg import BACKENDS, pyamg
from .newton import NewtonSettings
from .terms.cubic_law import SERIES_MODES

GEOMETRY_SETS = {
    "prism": ("left", "right", "front", "back", "bottom", "top"),
    "hollow_cylinder": ("inner", "outer", "bottom", "top"),
    "cylinder": ("outer", "bottom", "top"),
}
BC_TYPES = ("pressure", "flux")
INPUT_TYPES = ("zero", "constant", "table", "file")
JACOBIANS = ("auto", "exact", "symmetric")
CONDUCTANCE_AREAS = ("projected", "face", "orthogonal")

PRESSURE_TYPICAL = (1e-6, 1e10)  # [Pa]
FLUX_TYPICAL = (1e-20, 1e2)  # [m/s]


@dataclass(frozen=True)
class Material:
    """``[flow.material]``, the paper's Table 1 symbols (SI)."""

    #: reference fluid density rho_f0 [kg/m^3]
    rho_f: float
    #: dynamic viscosity mu_f [Pa s]
    mu_f: float
    #: fluid bulk modulus K_f [Pa] (inf: incompressible)
    K_f: float
    #: intrinsic permeability kappa_0 [m^2]
    kappa_0: float
    #: Biot modulus M_b [Pa] (inf: no uncracked storage)
    M_b: float
    #: Biot coefficient b [-]
    b: float
    #: reference pressure p_0 [Pa]
    p_0: float = 0.0


@dataclass(frozen=True)
class BoundaryCondition:
    """One ``[[flow.bc]]``: pressure [Pa] or inflow flux density [m/s] on a face set."""

    set: str
    kind: str
    history: History
    key: str = ""


@dataclass(frozen=True)
class PrescribedField:
    """A prescribed mechanical input of a one-way run (``[flow.mechanics.<name>]``)."""

    name: str
    kind: str = "zero"
    #: constant value or table values [m] or [-]
    history: History | None = None
    #: per-entry base field loaded from a file (kind "file")
    path: Path | None = None
    dataset: str = ""
    #: entries the value applies to (None: all); a file of indices
    where: Path | None = None
    key: str = ""


@dataclass(frozen=True)
class FlowConfig:
    material: Material
    #: "full" (two-sided C_i, S_i) or "averaged" (C_bar, S_bar)
    variant: str = "full"
    #: cubic-law series weighting, "lengths" or "paper"
    crack_series: str = "lengths"
    #: element area of the Darcy conductance kappa_0 A / (mu_f l): "projected"
    #: (A = |n.e| A_0, paper Eq. 17) or "face" (A_0; a diagnostic)
    conductance_area: str = "projected"
    #: boundary-layer elements: "coupled" (strain and crack terms, default) or
    #: "uncoupled" (none, as the original element UEL_FLM.for)
    boundary_layer: str = "coupled"
    #: crack storage: "added" (b V de_v + dV_c, default) or "once" (b (V de_v - dV_c) + dV_c)
    crack_storage: str = "added"
    p_init: float = 0.0
    #: flow time step [s] or None (then n_substeps per coupling step)
    dt: float | None = None
    n_substeps: int = 1
    linear: str = "auto"
    jacobian: str = "auto"
    cg_rtol: float = 1e-10
    cg_max_iter: int = 10_000
    newton: NewtonSettings = NewtonSettings()
    bcs: tuple = ()
    opening: PrescribedField = field(
        default_factory=lambda: PrescribedField("crack_opening_normal")
    )
    strain: PrescribedField = field(default_factory=lambda: PrescribedField("volumetric_strain"))


def _float_or_inf(sec: Section, key: str, typical: tuple, unit: str) -> float:
    v = sec.raw(key)
    if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isinf(v) and v > 0:
        return math.inf
    return sec.get_float(key, min_exclusive=0.0, typical=typical, unit=unit)


def read_material(sec: Section, b: float) -> Material:
    """``[flow.material]``; ``b`` is the case's ``[biot] b``."""
    m = Material(
        rho_f=sec.get_float("rho_f", min_exclusive=0.0, typical=(1.0, 1e5), unit="kg/m^3"),
        mu_f=sec.get_float("mu_f", min_exclusive=0.0, typical=(1e-7, 1e4), unit="Pa s"),
        K_f=_float_or_inf(sec, "K_f", (1e2, 1e13), "Pa"),
        kappa_0=sec.get_float("kappa_0", min=0.0, typical=(1e-26, 1e-5), unit="m^2"),
        M_b=_float_or_inf(sec, "M_b", (1e2, 1e14), "Pa"),
        b=b,
        p_0=sec.get_float("p_0", 0.0, typical=PRESSURE_TYPICAL, unit="Pa"),
    )
    sec.reject_unknown()
    return m


def read_bcs(case: Case, p_init: float) -> tuple:
    bcs = []
    for sec in case.sections("flow.bc"):
        name = sec.get_str("set")
        kind = sec.get_str("kind", choices=BC_TYPES)
        if kind == "pressure":
            hist = read_value_history(sec, "Pa", PRESSURE_TYPICAL, default_start=p_init)
        else:
            hist = read_value_history(sec, "m/s", FLUX_TYPICAL)
        sec.reject_unknown()
        bcs.append(BoundaryCondition(name, kind, hist, key=f"[{sec.name}] set"))
    return tuple(bcs)


def read_prescribed(sec: Section, name: str, unit: str, typical: tuple) -> PrescribedField:
    kind = sec.get_str("kind", "zero", choices=INPUT_TYPES)
    where = sec.get_path("where") if sec.has("where") else None
    key = f"[{sec.name}]"
    if kind == "zero":
        out = PrescribedField(name, "zero", key=key)
    elif kind == "constant":
        hist = History.constant(sec.get_float("value", typical=typical, unit=unit))
        out = PrescribedField(name, kind, history=hist, where=where, key=key)
    elif kind == "table":
        out = PrescribedField(
            name, kind, history=read_table(sec, unit, typical), where=where, key=key
        )
    else:
        path = sec.get_path("path")
        if path.suffix not in (".npy", ".h5", ".hdf5"):
            raise sec.error("path", f"must be a .npy or .h5 file, got {path.name!r}")
        if not path.is_file():
            raise sec.error("path", f"file {path} not found")
        dataset = sec.get_str("dataset", "") if path.suffix != ".npy" else ""
        if path.suffix != ".npy" and not dataset:
            raise sec.error("dataset", "name the HDF5 dataset holding the field")
        scale = None
        if sec.has("times"):
            scale = read_table(sec, "", None, value_key="scale")
        out = PrescribedField(
            name, "file", history=scale, path=path, dataset=dataset, where=where, key=key
        )
    sec.reject_unknown()
    if where is not None and not where.is_file():
        raise sec.error("where", f"file {where} not found")
    return out


def load_array(path: Path, dataset: str = "") -> np.ndarray:
    if path.suffix == ".npy":
        return np.load(path, allow_pickle=False)
    import h5py

    with h5py.File(path, "r") as f:
        if dataset not in f:
            raise KeyError(dataset)
        return np.asarray(f[dataset])


def check_prescribed_sizes(case: CaseConfig, pf: PrescribedField, n: int, what: str) -> None:
    """File length checks against the mesh (``n`` facets or tets)."""
    if pf.kind == "file":
        try:
            arr = load_array(pf.path, pf.dataset)
        except KeyError:
            raise CaseError(
                f"{case.path}: {pf.key} dataset: {pf.dataset!r} not in {pf.path}"
            ) from None
        except (OSError, ValueError) as exc:
            raise CaseError(f"{case.path}: {pf.key} path: cannot read {pf.path}: {exc}") from None
        if arr.ndim != 1 or arr.shape[0] != n:
            raise CaseError(
                f"{case.path}: {pf.key} path: {pf.path.name} holds shape "
                f"{arr.shape}, the mesh needs ({n},) (one value per {what})"
            )
        if not np.all(np.isfinite(arr)):
            raise CaseError(f"{case.path}: {pf.key} path: {pf.path.name} has non-finite values")
    if pf.where is not None:
        try:
            idx = np.load(pf.where, allow_pickle=False)
        except (OSError, ValueError) as exc:
            raise CaseError(f"{case.path}: {pf.key} where: cannot read {pf.where}: {exc}") from None
        if idx.dtype == np.bool_:
            if idx.shape != (n,):
                raise CaseError(
                    f"{case.path}: {pf.key} where: mask of shape {idx.shape}, the mesh needs ({n},)"
                )
        elif (
            not np.issubdtype(idx.dtype, np.integer)
            or idx.ndim != 1
            or (idx.size and (idx.min() < 0 or idx.max() >= n))
        ):
            raise CaseError(
                f"{case.path}: {pf.key} where: must be a bool mask or 1-D "
                f"{what} indices in [0, {n})"
            )


def _counts(mesh) -> tuple[int, int]:
    """(n_facets, n_tets) of a Mesh or a FlowGeometry."""
    if hasattr(mesh, "facets") and hasattr(mesh.facets, "n"):
        return mesh.facets.n, mesh.tets.n
    return mesh.n_facets, mesh.n_tets


def read_flow(case: Case, geometry: str | None = None) -> FlowConfig:
    """Read and check ``[flow]`` without the mesh; ``geometry`` (the ``[mesh]``
    geometry, if known) names the face sets the bcs may use.

    Raises
    ------
    mldpm_case.CaseError
        Naming the file, the key and the fix, before any step.
    """
    top = case.section("flow")
    variant = top.get_str("variant", "full", choices=("full", "averaged"))
    series = top.get_str("crack_series", "lengths", choices=tuple(SERIES_MODES))
    cond_area = top.get_str("conductance_area", "projected", choices=CONDUCTANCE_AREAS)
    boundary_layer = top.get_str("boundary_layer", "coupled", choices=tuple(BOUNDARY_LAYERS))
    crack_storage = top.get_str("crack_storage", "added", choices=tuple(CRACK_STORAGES))
    mat = read_material(
        top.subsection("material", required=True),
        biot_of(case, required_by="the flow solver (storage, Eq. 21)"),
    )
    ini = top.subsection("initial")
    p_init = ini.get_float("p", mat.p_0, typical=PRESSURE_TYPICAL, unit="Pa")
    ini.reject_unknown()

    tsec = top.subsection("time")
    if tsec.has("dt") and tsec.has("n_substeps"):
        raise tsec.error("n_substeps", "give either dt or n_substeps, not both")
    dt = (
        tsec.get_float("dt", min_exclusive=0.0, typical=(1e-12, 1e13), unit="s")
        if tsec.has("dt")
        else None
    )
    n_sub = tsec.get_int("n_substeps", 1, min=1)
    tsec.reject_unknown()

    ssec = top.subsection("solver")
    linear = ssec.get_str("linear", "auto", choices=("auto",) + BACKENDS)
    if linear == "cg-amg" and pyamg is None:
        raise ssec.error(
            "linear", '"cg-amg" needs the pyamg package; install it or use "cg-jacobi"'
        )
    jacobian = ssec.get_str("jacobian", "auto", choices=JACOBIANS)
    if jacobian == "exact" and linear.startswith("cg") and not math.isinf(mat.K_f):
        raise ssec.error(
            "jacobian",
            f'"exact" is not symmetric for a compressible fluid '
            f'and {linear!r} needs a symmetric matrix; use "symmetric" or '
            'linear = "direct"',
        )
    newton = NewtonSettings(
        rtol=ssec.get_float("newton_rtol", 1e-8, min_exclusive=0.0, max=1e-2),
        ptol=ssec.get_float("newton_ptol", 1e-10, min_exclusive=0.0, max=1e-2),
        max_iter=ssec.get_int("newton_max_iter", 25, min=1),
        mass_rtol=ssec.get_float("newton_mass_rtol", 1e-6, min_exclusive=0.0, max=1e-2),
    )
    cg_rtol = ssec.get_float("cg_rtol", 1e-10, min_exclusive=0.0, max=1e-3)
    cg_max = ssec.get_int("cg_max_iter", 10_000, min=1)
    ssec.reject_unknown()

    bcs = read_bcs(case, p_init)
    msec = top.subsection("mechanics")
    opening = read_prescribed(
        msec.subsection("crack_opening_normal"), "crack_opening_normal", "m", (1e-12, 1.0)
    )
    strain = read_prescribed(
        msec.subsection("volumetric_strain"), "volumetric_strain", "", (1e-12, 1.0)
    )
    msec.reject_unknown()
    top.reject_unknown(allowed_extra=("bc",))

    known = GEOMETRY_SETS.get(geometry, ()) if geometry else ()
    for bc in bcs:
        if known and bc.set not in known:
            raise CaseError(
                f"{case.path}: {bc.key}: face set {bc.set!r} does not exist in "
                f"a {geometry} mesh; known sets: {', '.join(known)}"
            )
    return FlowConfig(
        material=mat,
        variant=variant,
        crack_series=series,
        conductance_area=cond_area,
        boundary_layer=boundary_layer,
        crack_storage=crack_storage,
        p_init=p_init,
        dt=dt,
        n_substeps=n_sub,
        linear=linear,
        jacobian=jacobian,
        cg_rtol=cg_rtol,
        cg_max_iter=cg_max,
        newton=newton,
        bcs=bcs,
        opening=opening,
        strain=strain,
    )


def _read_section(case: Case, sections) -> FlowConfig:
    mesh = sections.get("mesh")
    return read_flow(case, getattr(mesh, "geometry", None))


register_section("flow", _read_section, "docs/case-flow.md")


def validate_case(case: CaseConfig | Case, mesh=None) -> FlowConfig:
    """``[flow]`` of ``case``; with ``mesh`` also its set names and file lengths.

    Raises
    ------
    mldpm_case.CaseError
        Naming the file, the key and the fix, before any step.
    """
    # a parsed document: with [mesh] known, its geometry names the face sets
    cfg = as_config(case, ("mesh", "flow") if "mesh" in registered() else ("flow",))
    flow: FlowConfig = require(cfg, "flow", "the flow solver")
    if mesh is not None:
        known = tuple(mesh.face_sets)
        for bc in flow.bcs:
            if bc.set not in known:
                raise CaseError(
                    f"{cfg.path}: {bc.key}: face set {bc.set!r} does not exist in "
                    f"the mesh; known sets: {', '.join(known)}"
                )
        n_facets, n_tets = _counts(mesh)
        check_prescribed_sizes(cfg, flow.opening, n_facets, "facet")
        check_prescribed_sizes(cfg, flow.strain, n_tets, "tet")
    return flow
