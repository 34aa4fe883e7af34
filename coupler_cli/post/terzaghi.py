"""Terzaghi's consolidation (paper Sec. 5.1, Figs. 9-10): profiles, errors, figures.

A case opts in with::

    [post]
    benchmark = "terzaghi"
    mode = 1          # 1: traction t* on the drained top; 2: fluid pressure p* on the top
    top = "top"       # face set of the loaded, drained top (default "top")
    n_bins = 10       # depth bins over [0, L] (default 10)
    fractions = [0.0625, 0.125, 0.25, 0.5, 1.0]   # output times / t_sim (default)
    constants = "affine"   # or "measured": the primary reference (both are computed)

The load is taken from the typed case (:class:`mldpm_case.CaseConfig`, read by the
solvers' own section readers), so the reference always matches what was applied:
mode 1 from the ``[[mech.load]]`` on ``top`` (kind ``pressure`` or ``traction``;
history ``constant`` or ``ramp``, its ``rise_time`` in mech time times ``k_time``),
mode 2 from the ``[[flow.bc]]`` of kind ``pressure`` on ``top`` (``constant`` or a
``ramp`` from 0, its ``rise_time`` in flow time; a ramp without ``start`` starts at
``[flow.initial] p``, as in the solver). The
analytical reference is :mod:`coupler_cli.analytical` for that load history
(a linear ramp is superposed in closed form; a constant load is the step).

Outputs of :func:`run` (one run folder):

- ``profiles.csv``: per output time and depth bin, the cross-section averages of
  the tet-point pressures and of the particle displacements toward the base
  (settlement positive); ``coordinate_m`` is the bin centre's depth below the top,
  ``time_s`` the physical (flow) time;
- ``errors.json``: at each output time, the relative L2 error of the pressure
  profile (RMS over bins of simulated minus analytical, divided by ``p0`` in mode 1
  and by ``p*`` in mode 2), of the displacement profile (RMS divided by the
  analytical top displacement) and the relative error of the top settlement (mean
  over the top face's nodes); the analytical profile is averaged over the same
  samples and bins as the simulated one. ``times`` and ``constants`` are those of
  the primary reference (``[post] constants``); ``references`` holds both,
  ``"affine"`` (E(E0, alpha), nu(alpha), b) and ``"measured"`` (the supported
  column's own drained H and mechanical b_m, :func:`references`);
- ``terzaghi_profiles.png``: pressure and displacement profiles vs the analytical
  curves (paper Figs. 9-10).

:func:`run_sweep` groups the variants that differ only in ``mesh.seed`` and writes
``errors_mean.json`` (mean, min and max over the seeds) and
``terzaghi_mean_<group>.png`` (mean profile with the seed spread).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mldpm_case import Case, CaseConfig, CaseError, as_config, load

from ..analytical import (
    PoroelasticConstants,
    bin_profile,
    terzaghi_displacement,
    terzaghi_initial_pressure,
    terzaghi_pressure,
)
from . import measured
from .measured import read_option
from .results import read_flow, read_mech, read_profiles, write_profiles

#: the paper's output times, as fractions of t_sim (Figs. 9-10)
DEFAULT_FRACTIONS = (1 / 16, 1 / 8, 1 / 4, 1 / 2, 1.0)
FIGURE = "terzaghi_profiles.png"
ERRORS = "errors.json"
PROFILES = "profiles.csv"


# ------------------------------------------------------------------ the setup
@dataclass(frozen=True)
class Setup:
    """What the reference needs, read from the case."""

    mode: int
    top: str
    n_bins: int
    fractions: tuple
    #: t* (mode 1, compression positive) or p* (mode 2) [Pa]
    load: float
    #: load rise time [s, physical]; 0 for a step
    rise_time: float
    #: mode 1 only: "pressure" (value) or "traction" (vector, normal part taken on the mesh)
    load_kind: str
    traction: tuple
    k_time: float
    t_sim: float
    constants: PoroelasticConstants
    #: ``[post] constants``: the primary reference, "affine" or "measured"
    constants_source: str = "affine"

    @property
    def norm(self) -> float:
        """Pressure scale of the errors: p0 (mode 1) or p* (mode 2) [Pa]."""
        if self.mode == 1:
            return terzaghi_initial_pressure(self.constants, self.load)
        return self.load

    def times(self) -> np.ndarray:
        """The output times [s, mech time]."""
        return self.t_sim * np.asarray(self.fractions)


def _err(case, where: str, msg: str) -> CaseError:
    return CaseError(f"{case.path}: {where}: {msg}")


def _mech_load(case: Case, mech, top: str) -> tuple[str, float, tuple, float]:
    """(kind, value, vector, rise_time [mech s]) of the mechanical load on ``top``."""
    loads = [(i, ld) for i, ld in enumerate(mech.loads) if ld.set == top]
    if len(loads) != 1:
        raise _err(
            case,
            "[[mech.load]]",
            f"mode 1 needs exactly one load on set {top!r} "
            f'(kind = "pressure", value = t* [Pa]), found {len(loads)}',
        )
    i, load = loads[0]
    if load.kind not in ("pressure", "traction"):
        raise _err(
            case,
            f"[mech.load[{i}]] kind",
            f'the Terzaghi load must be "pressure" or "traction", got {load.kind!r}',
        )
    if load.history.kind not in ("constant", "ramp"):
        raise _err(
            case,
            f"[mech.load[{i}]] history",
            f"the analytical reference knows a step "
            f'("constant") or a linear "ramp", got {load.history.kind!r}',
        )
    return load.kind, load.value, tuple(float(x) for x in load.vector), load.history.rise_time


def _flow_bc(case: Case, flow, top: str) -> tuple[float, float]:
    """(value [Pa], ramp time [flow s]) of the pressure bc on ``top``, as the flow solver
    reads it (a ramp without ``start`` starts at ``[flow.initial] p``)."""
    bcs = [bc for bc in flow.bcs if bc.set == top and bc.kind == "pressure"]
    if len(bcs) != 1:
        raise _err(
            case,
            "[[flow.bc]]",
            f"Terzaghi needs one pressure bc on set {top!r} "
            f"(p = 0 in mode 1, p = p* in mode 2), found {len(bcs)}",
        )
    h = bcs[0].history
    where = bcs[0].key.removesuffix(" set")
    if h.kind == "constant":
        return h.end, 0.0
    if h.kind == "ramp" and h.start == 0.0:
        return h.end, h.rise_time
    raise _err(
        case,
        f"{where} history",
        "the analytical reference knows a constant "
        f"pressure or a ramp from start = 0 (this one starts at {h.start:g} Pa; a ramp "
        "without start begins at [flow.initial] p)",
    )


def read(case: Case, sections) -> Setup:
    """The ``[post]`` reader of ``benchmark = "terzaghi"``: ``[post]`` and the load, from
    the typed ``[coupling]``, ``[mech]``, ``[flow]`` (CaseError naming the key and the fix)."""
    sec = case.section("post")
    sec.get_str("benchmark")
    mode = sec.get_int("mode")
    if mode not in (1, 2):
        raise sec.error(
            "mode",
            f"must be 1 (traction t* on the top) or 2 (fluid pressure p* on the top), got {mode}",
        )
    top = sec.get_str("top", "top")
    n_bins = sec.get_int("n_bins", 10, min=2)
    fr = sec.get_list("fractions", list(DEFAULT_FRACTIONS))
    if (
        not fr
        or any(isinstance(f, bool) or not isinstance(f, (int, float)) or not 0 < f <= 1 for f in fr)
        or any(b <= a for a, b in zip(fr, fr[1:], strict=False))
    ):
        raise sec.error(
            "fractions", f"must be increasing numbers in (0, 1] (output times / t_sim), got {fr}"
        )
    source = read_option(sec)
    sec.reject_unknown()
    sched = sections.get("coupling")
    if sched is None:
        raise _err(case, "[coupling]", "missing; Terzaghi's output times are its output_times")
    for f in fr:
        t = f * sched.t_sim
        if not any(sched.same_time(t, o) for o in sched.output_times):
            raise _err(
                case,
                "[coupling] output_times",
                f"needs t_sim x {f:g} = {t:g} s for "
                f"[post] fractions; add it (output times are mech time)",
            )
    mech, flow = sections.get("mech"), sections.get("flow")
    if mech is None or flow is None or sections.get("biot") is None:
        raise _err(
            case,
            "[mech.material]/[flow.material]/[biot]",
            "Terzaghi needs E0, "
            "alpha ([mech.material]), b ([biot]), M_b, kappa_0 > 0, mu_f "
            "([flow.material])",
        )
    fm = flow.material
    const = PoroelasticConstants.from_ldpm(
        E0=mech.material.E0,
        alpha=mech.material.alpha,
        b=sections["biot"],
        M_b=fm.M_b,
        kappa_0=fm.kappa_0,
        mu_f=fm.mu_f,
    )
    if const.consolidation_coefficient <= 0.0:
        raise _err(case, "[flow.material] kappa_0", "must be > 0 for consolidation")
    p_top, t_ramp = _flow_bc(case, flow, top)
    kind, vec, rise = "pressure", (0.0, 0.0, 0.0), 0.0
    if mode == 1:
        kind, load, vec, rise_m = _mech_load(case, mech, top)
        rise = rise_m * sched.k_time
        if kind == "traction" and not any(vec):
            raise _err(case, "[[mech.load]] vector", "the traction on the top is zero")
        if kind == "pressure" and not load > 0.0:
            raise _err(case, "[[mech.load]] value", f"t* must be > 0 Pa (compression), got {load}")
        if p_top != 0.0:
            raise _err(
                case, "[[flow.bc]] value", f"mode 1 drains the top: p = 0 there, got {p_top:g} Pa"
            )
    else:
        load, rise = p_top, t_ramp
        if load == 0.0:
            raise _err(case, "[[flow.bc]] value", "mode 2 needs p* != 0 on the top")
        for i, ld in enumerate(mech.loads):
            if ld.set == top and (ld.value != 0.0 or any(ld.vector)):
                raise _err(
                    case,
                    f"[mech.load[{i}]]",
                    "mode 2 has zero traction on the top; remove the load or set its value to 0",
                )
    return Setup(
        mode=mode,
        top=top,
        n_bins=n_bins,
        fractions=tuple(float(f) for f in fr),
        load=float(load),
        rise_time=float(rise),
        load_kind=kind,
        traction=tuple(vec),
        k_time=sched.k_time,
        t_sim=sched.t_sim,
        constants=const,
        constants_source=source,
    )


def read_setup(case: Case | CaseConfig) -> Setup:
    """The :class:`Setup` of a case (read through :func:`mldpm_case.as_config`)."""
    return as_config(case).post.setup


def validate(case: Case | CaseConfig) -> None:
    read_setup(case)


# ------------------------------------------------------------------ geometry
@dataclass(frozen=True)
class Column:
    """The layer: outward normal of the top, its position, thickness, top nodes."""

    normal: np.ndarray
    offset: float
    L: float
    top_nodes: np.ndarray

    def depth(self, x: np.ndarray) -> np.ndarray:
        return np.clip(self.offset - x @ self.normal, 0.0, self.L)


def column(case: CaseConfig, out_dir: Path, top: str, mesh=None) -> Column:
    """The column of the run's mesh (``mesh``, else the one ``out_dir`` used)."""
    if mesh is None:
        mesh = measured.run_mesh(case, out_dir)
    if top not in mesh.face_sets:
        raise _err(
            case, "[post] top", f"no face set {top!r} in the mesh; it has {sorted(mesh.face_sets)}"
        )
    bf = mesh.boundary_faces
    faces = mesh.face_sets[top]
    n = (bf.normal[faces] * bf.area[faces, None]).sum(axis=0)
    n /= np.linalg.norm(n)
    nodes = np.unique(bf.nodes[faces])
    x = mesh.particles.coords
    offset = float(np.mean(x[nodes] @ n))
    L = float(np.max(offset - x @ n))
    return Column(normal=n, offset=offset, L=L, top_nodes=nodes)


# ------------------------------------------------------------------ one run
def _frames(times: np.ndarray, wanted: np.ndarray, t_sim: float, what: str) -> np.ndarray:
    idx = []
    for t in wanted:
        k = int(np.argmin(np.abs(times - t)))
        if abs(times[k] - t) > 1e-9 * t_sim:
            raise ValueError(
                f"{what} has no frame at t = {t:g} s (mech time); frames at "
                f"{np.round(times, 9).tolist()}"
            )
        idx.append(k)
    return np.array(idx)


# ------------------------------------------------------------------ the references
@dataclass(frozen=True)
class Reference:
    """One analytical reference: the 1-D solution of :mod:`coupler_cli.analytical` for
    ``constants``, its pressure times ``p_scale`` and its displacement times ``u_scale``.

    The 1-D problem with a mechanical Biot coefficient ``b_m`` (total stress
    ``H e - b_m p``) and a storage coefficient ``b_f`` (``zeta = b_f e + p / M_b``) is the
    one-coefficient problem with ``b = sqrt(b_m b_f)`` for ``q = p sqrt(b_m / b_f)``:
    mode 1 (p = 0 on the top) gives ``p = sqrt(b_f / b_m) p_ref`` and ``u = u_ref``,
    mode 2 (p = p* on the top) ``p = p_ref`` and ``u = sqrt(b_m / b_f) u_ref``; with
    ``b_m = b_f`` both scales are 1 (docs/calibration.md).
    """

    name: str
    constants: PoroelasticConstants
    p_scale: float = 1.0
    u_scale: float = 1.0
    #: what it was built from (for errors.json)
    source: dict | None = None

    def pressure(self, z, t, **kw) -> np.ndarray:
        return self.p_scale * terzaghi_pressure(z, t, self.constants, **kw)

    def displacement(self, z, t, **kw) -> np.ndarray:
        return self.u_scale * terzaghi_displacement(z, t, self.constants, **kw)

    def norm(self, mode: int, load: float) -> float:
        """p0 (mode 1) or p* (mode 2) of this reference [Pa]."""
        if mode == 1:
            return self.p_scale * terzaghi_initial_pressure(self.constants, load)
        return load

    def as_dict(self) -> dict:
        c = self.constants
        return {
            "E": c.E,
            "nu": c.nu,
            "b": c.b,
            "M_b": c.M_b,
            "mobility": c.mobility,
            "H": c.oedometric_modulus,
            "H_u": c.undrained_oedometric_modulus,
            "consolidation_coefficient": c.consolidation_coefficient,
            "loading_efficiency": c.loading_efficiency * self.p_scale,
            "p_scale": self.p_scale,
            "u_scale": self.u_scale,
            **({"measured": self.source} if self.source else {}),
        }


def measured_reference(s: Setup, H: float, b_m: float) -> Reference:
    """The reference for a column of drained modulus ``H`` [Pa] and mechanical Biot
    coefficient ``b_m``, the storage keeping the case's b (:class:`Reference`)."""
    a = s.constants
    b_f = a.b
    nu = a.nu  # the 1-D solution depends on H alone, not on nu
    E = H * (1.0 + nu) * (1.0 - 2.0 * nu) / (1.0 - nu)
    if b_f > 0.0 and b_m > 0.0:
        b, r = float(np.sqrt(b_m * b_f)), float(np.sqrt(b_f / b_m))
    else:
        b, r = 0.0, 1.0
    c = PoroelasticConstants(E=E, nu=nu, b=b, M_b=a.M_b, mobility=a.mobility)
    return Reference(
        "measured", c, p_scale=r if s.mode == 1 else 1.0, u_scale=1.0 / r if s.mode == 2 else 1.0
    )


def references(case: CaseConfig, s: Setup, out_dir: Path, mesh, col: Column) -> dict:
    """{"affine": ..., "measured": ...}: Table 1's constants, and the column's own drained
    H and b_m from the virtual tests with the case's supports on the run's mesh
    (:func:`coupler_cli.post.measured.column`, cached in ``out_dir``)."""
    mat = case.mech.material
    m = measured.column(out_dir, mesh, case.mech.bcs, s.top, col, mat.E0, mat.alpha, s.constants.b)
    ref = measured_reference(s, m["H"], m["b_m"])
    return {
        "affine": Reference("affine", s.constants),
        "measured": Reference(ref.name, ref.constants, ref.p_scale, ref.u_scale, m),
    }


def _rms(a: np.ndarray, b: np.ndarray) -> float:
    ok = np.isfinite(a) & np.isfinite(b)
    return float(np.sqrt(np.mean((a[ok] - b[ok]) ** 2)))


def evaluate(case: Case | CaseConfig, out_dir: Path) -> dict:
    """Profiles and errors of one finished run (arrays and numbers, SI), against both
    references; ``errors["times"]`` and the profiles' ``p_ana``, ``u_ana`` are those of
    the primary one (``[post] constants``)."""
    case = as_config(case)
    s = read_setup(case)
    out_dir = Path(out_dir)
    mesh = measured.run_mesh(case, out_dir)
    col = column(case, out_dir, s.top, mesh)
    refs = references(case, s, out_dir, mesh, col)
    primary = s.constants_source
    load = s.load
    if s.mode == 1 and s.load_kind == "traction":
        load = float(-np.dot(s.traction, col.normal))
    mech, flow = read_mech(out_dir), read_flow(out_dir)
    n_tets = mech.tets.shape[0]
    wanted = s.times()
    km = _frames(mech.time, wanted, s.t_sim, "mech.h5")
    kf = _frames(flow.time, wanted, s.t_sim, "flow.h5")
    t_phys = wanted * s.k_time
    edges = np.linspace(0.0, col.L, s.n_bins + 1)
    z_p = col.depth(flow.node_coords[:n_tets])
    z_u = col.depth(mech.coords)
    kw = dict(mode=s.mode, load=load, L=col.L, rise_time=s.rise_time)
    rows = []
    per_time = {name: [] for name in refs}
    prof = {"depth": None, "p_sim": [], "p_ana": [], "u_sim": [], "u_ana": []}
    for j, t in enumerate(t_phys):
        p = flow.pressure[kf[j], :n_tets]
        u = -(mech.displacement[km[j]] @ col.normal)
        u_top = float(np.mean(u[col.top_nodes]))
        for name, ref in refs.items():
            pa, ua = ref.pressure(z_p, t, **kw), ref.displacement(z_u, t, **kw)
            centers, pb, _ = bin_profile(z_p, np.stack([p, pa], axis=1), edges)
            _, ub, _ = bin_profile(z_u, np.stack([u, ua], axis=1), edges)
            u_top_ana = float(ref.displacement(0.0, t, **kw))
            per_time[name].append(
                {
                    "fraction": s.fractions[j],
                    "time_mech_s": float(wanted[j]),
                    "time_s": float(t),
                    "pressure_rel_l2": _rms(pb[:, 0], pb[:, 1]) / abs(ref.norm(s.mode, load)),
                    "displacement_rel_l2": _rms(ub[:, 0], ub[:, 1]) / abs(u_top_ana),
                    "settlement_m": u_top,
                    "settlement_analytical_m": u_top_ana,
                    "settlement_rel_err": abs(u_top - u_top_ana) / abs(u_top_ana),
                }
            )
            if name != primary:
                continue
            prof["depth"] = centers
            for key, v in (
                ("p_sim", pb[:, 0]),
                ("p_ana", pb[:, 1]),
                ("u_sim", ub[:, 0]),
                ("u_ana", ub[:, 1]),
            ):
                prof[key].append(v)
            for zc, pv, uv in zip(centers, pb[:, 0], ub[:, 0], strict=True):
                rows.append((t, zc, pv, uv))
    ref = refs[primary]
    errors = {
        "benchmark": "terzaghi",
        "mode": s.mode,
        "load_Pa": load,
        "pressure_norm_Pa": ref.norm(s.mode, load),
        "rise_time_s": s.rise_time,
        "L_m": col.L,
        "n_bins": s.n_bins,
        "k_time": s.k_time,
        "t_sim_mech_s": s.t_sim,
        "reference": "ramp" if s.rise_time > 0 else "step",
        "constants_used": primary,
        "constants": ref.as_dict(),
        "counts": _counts(out_dir),
        "times": per_time[primary],
        "references": {
            name: {
                "constants": r.as_dict(),
                "pressure_norm_Pa": r.norm(s.mode, load),
                "times": per_time[name],
            }
            for name, r in refs.items()
        },
    }
    prof = {k: (np.array(v) if k != "depth" else v) for k, v in prof.items()}
    return {
        "setup": s,
        "errors": errors,
        "rows": rows,
        "profiles": prof,
        "t_phys": t_phys,
        "column": col,
        "load": load,
        "reference": ref,
    }


def _counts(out_dir: Path) -> dict:
    summ = out_dir / "summary.json"
    if summ.is_file():
        d = json.loads(summ.read_text())
        return {**(d.get("counts") or {}), "wall_s": d.get("wall")}
    return {}


def run(case: Case | CaseConfig, out_dir: Path) -> list[Path]:
    out_dir = Path(out_dir)
    return _write_run(out_dir, evaluate(as_config(case), out_dir))


def _write_run(out_dir: Path, ev: dict) -> list[Path]:
    """``profiles.csv``, ``errors.json`` and the figure of one evaluated run."""
    made = [write_profiles(out_dir / PROFILES, ev["rows"])]
    (out_dir / ERRORS).write_text(json.dumps(ev["errors"], indent=2) + "\n")
    made.append(out_dir / ERRORS)
    made.append(plot_profiles(out_dir / FIGURE, ev))
    return made


# ------------------------------------------------------------------ figures
def _analytical_curves(ev: dict, n: int = 101):
    s, col = ev["setup"], ev["column"]
    z = np.linspace(0.0, col.L, n)
    kw = dict(mode=s.mode, load=ev["load"], L=col.L, rise_time=s.rise_time)
    ref = ev["reference"]
    p = [ref.pressure(z, t, **kw) for t in ev["t_phys"]]
    u = [ref.displacement(z, t, **kw) for t in ev["t_phys"]]
    return z / col.L, np.array(p), np.array(u)


def _title(s: Setup) -> str:
    what = "traction $t^*$" if s.mode == 1 else "fluid pressure $p^*$"
    ref = f"ramp $t_r$ = {s.rise_time / s.k_time:g} s mech" if s.rise_time > 0 else "step"
    return f"Terzaghi mode {s.mode} ({what}), reference: {ref}, {s.constants_source} constants"


def plot_profiles(path: Path, ev: dict, spread: tuple | None = None, label: str = "") -> Path:
    """Pressure and displacement vs chi = z/L at the output times, with the references.

    ``spread``: optional (p_min, p_max, u_min, u_max) arrays over seeds (error bars).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = ev["setup"]
    prof = ev["profiles"]
    chi_a, p_a, u_a = _analytical_curves(ev)
    chi = prof["depth"] / ev["column"].L
    norm = ev["errors"]["pressure_norm_Pa"]
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.4))
    colors = plt.cm.viridis(np.linspace(0.0, 0.9, len(s.fractions)))
    for j, f in enumerate(s.fractions):
        name = f"t = t_sim/{round(1 / f)}" if f < 1 else "t = t_sim"
        ax[0].plot(chi_a, p_a[j] / norm, color=colors[j], lw=1.2)
        ax[1].plot(chi_a, u_a[j] * 1e6, color=colors[j], lw=1.2)
        if spread is None:
            ax[0].plot(chi, prof["p_sim"][j] / norm, "o", color=colors[j], ms=4, label=name)
            ax[1].plot(chi, prof["u_sim"][j] * 1e6, "o", color=colors[j], ms=4, label=name)
        else:
            pl, ph, ul, uh = (a[j] for a in spread)
            pm, um = prof["p_sim"][j], prof["u_sim"][j]
            ax[0].errorbar(
                chi,
                pm / norm,
                yerr=[(pm - pl) / norm, (ph - pm) / norm],
                fmt="o",
                color=colors[j],
                ms=4,
                capsize=2,
                label=name,
            )
            ax[1].errorbar(
                chi,
                um * 1e6,
                yerr=[(um - ul) * 1e6, (uh - um) * 1e6],
                fmt="o",
                color=colors[j],
                ms=4,
                capsize=2,
                label=name,
            )
    ax[0].set_xlabel(r"$\chi = z/L$ (depth below the loaded top)")
    ax[0].set_ylabel(r"$p/p_0$" if s.mode == 1 else r"$p/p^*$")
    ax[1].set_xlabel(r"$\chi = z/L$")
    ax[1].set_ylabel(r"$u_z$ toward the base [$\mu$m]")
    ax[0].set_title("(a) pore pressure")
    ax[1].set_title("(b) displacement")
    for a in ax:
        a.grid(alpha=0.3)
        a.set_xlim(0.0, 1.0)
    ax[0].legend(fontsize=8, title="markers: M-LDPM; lines: analytical", title_fontsize=8)
    fig.suptitle(_title(s) + (f" - {label}" if label else ""), fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return Path(path)


# ------------------------------------------------------------------ sweeps
def _group_key(values: dict) -> str:
    rest = {k: v for k, v in values.items() if k != "mesh.seed"}
    return ",".join(f"{k}={v}" for k, v in rest.items())


def _seed_stats(evs: list[dict], ref: str) -> list[dict]:
    """Per output time, mean/min/max over the seeds of each error against ``ref``, and the
    error of the seed-mean top settlement (against the seed-mean reference settlement)."""
    table = []
    for j, f in enumerate(evs[0]["setup"].fractions):
        ts = [e["errors"]["references"][ref]["times"][j] for e in evs]
        row = {"fraction": f, "time_s": ts[0]["time_s"]}
        for name in ("pressure_rel_l2", "displacement_rel_l2", "settlement_rel_err"):
            v = np.array([t[name] for t in ts])
            row[name] = {"mean": float(v.mean()), "min": float(v.min()), "max": float(v.max())}
        st = np.mean([t["settlement_m"] for t in ts])
        sa = np.mean([t["settlement_analytical_m"] for t in ts])
        row["settlement_of_mean_rel_err"] = float(abs(st - sa) / abs(sa))
        table.append(row)
    return table


def _current(errors_json: Path) -> bool:
    try:
        return "references" in json.loads(errors_json.read_text())
    except (OSError, json.JSONDecodeError):
        return False


def run_sweep(case: Case | CaseConfig, out_dir: Path, results: list[dict]) -> list[Path]:
    """Mean of the seeds (with min/max) per group of variants differing only in mesh.seed;
    a variant's own outputs (:func:`run`) are written where missing or without both
    reference sets (written before ``references`` existed)."""
    out_dir = Path(out_dir)
    groups: dict[str, list[dict]] = {}
    for r in results:
        if r.get("exit_code", 0) == 0:
            groups.setdefault(_group_key(r.get("values", {})), []).append(r)
    made, summary = [], {}
    for gi, (key, members) in enumerate(groups.items()):
        evs = []
        for r in members:
            d = out_dir / r["dir"]
            ev = evaluate(load(d / "case.toml"), d)
            if not _current(d / ERRORS):
                _write_run(d, ev)
            evs.append(ev)
        ev0 = evs[0]
        stack = {k: np.array([e["profiles"][k] for e in evs]) for k in ("p_sim", "u_sim")}
        mean_prof = dict(ev0["profiles"])
        mean_prof["p_sim"] = stack["p_sim"].mean(axis=0)
        mean_prof["u_sim"] = stack["u_sim"].mean(axis=0)
        spread = (
            stack["p_sim"].min(axis=0),
            stack["p_sim"].max(axis=0),
            stack["u_sim"].min(axis=0),
            stack["u_sim"].max(axis=0),
        )
        primary = ev0["setup"].constants_source
        table = _seed_stats(evs, primary)
        norm = np.mean([abs(e["errors"]["pressure_norm_Pa"]) for e in evs])
        for j, row in enumerate(table):
            # the error of the seed-mean profile itself (primary reference)
            pa = np.mean([e["profiles"]["p_ana"][j] for e in evs], axis=0)
            row["pressure_rel_l2_of_mean"] = _rms(mean_prof["p_sim"][j], pa) / norm
        name = f"group{gi + 1}" if len(groups) > 1 else "all"
        summary[key or name] = {
            "seeds": [r["values"].get("mesh.seed") for r in members],
            "dirs": [r["dir"] for r in members],
            "mode": ev0["setup"].mode,
            "counts": [e["errors"]["counts"] for e in evs],
            "constants_used": primary,
            "times": table,
            "references": {ref: _seed_stats(evs, ref) for ref in ev0["errors"]["references"]},
        }
        fig = (
            out_dir / f"terzaghi_mean_mode{ev0['setup'].mode}"
            f"{'' if len(groups) == 1 else '_' + name}.png"
        )
        mean_ev = {**ev0, "profiles": mean_prof}
        label = (
            f"mean of {len(evs)} mesostructures (bars: min-max)"
            if len(evs) > 1
            else "one mesostructure"
        )
        made.append(plot_profiles(fig, mean_ev, spread if len(evs) > 1 else None, label))
    path = out_dir / "errors_mean.json"
    path.write_text(json.dumps(summary, indent=2) + "\n")
    made.insert(0, path)
    return made


def load_profiles(out_dir: Path) -> dict[str, np.ndarray]:
    """``profiles.csv`` of a run folder (for tests and reports)."""
    return read_profiles(Path(out_dir) / PROFILES)


__all__ = [
    "DEFAULT_FRACTIONS",
    "Setup",
    "read_setup",
    "validate",
    "column",
    "evaluate",
    "run",
    "run_sweep",
    "plot_profiles",
    "load_profiles",
]
