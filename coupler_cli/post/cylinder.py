"""Post-processing of the pressurised hollow cylinder (paper Sec. 5.2, Figs. 13-16).

One run (:func:`run`) writes into its folder:

- ``profiles.csv``: per output time and radial bin, the physical (flow) time,
  the bin's mid radius, and the pore pressure and the radial displacement
  (outward positive) averaged over angle and thickness in the bin
  (:func:`coupler_cli.analytical.bin_profile`; pressure over the flow nodes,
  displacement over the particles);
- ``errors.json``: at the last output time, the pressure against Eq. 37 and the
  radial displacement against the rederived steady poroelastic solution
  (:func:`coupler_cli.analytical.hollow_cylinder_steady`, plane strain, free
  outer surface, total bore pressure equal to the pore pressure), each
  analytical value binned from the same samples as the simulated one;
- ``cylinder_profile.png``: both profiles against the analytical curves.

A sweep (:func:`run_sweep`) groups its runs by (nu, b), averages the seeds and
writes ``cylinder_pressure.png`` (Fig. 13), ``cylinder_displacement_nu<nu>.png``
(Figs. 14-16), ``cylinder_errors.json`` and ``cylinder_errors.md``.

``[post]`` keys: ``benchmark = "hollow_cylinder"``, ``n_bins`` (radial bins,
default 10), ``constants`` (``"affine"``, default, or ``"measured"``: the primary
displacement reference; ``errors.json`` ``references`` holds both, the measured one
with the lattice's isotropic E, nu and its b_eff, :mod:`coupler_cli.post.measured`).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from mldpm_case import Case, CaseConfig, CaseError, as_config, load

from .. import analytical as an
from . import measured
from .measured import read_option
from .results import read_flow, read_mech, write_profiles

#: radial bins across the wall unless [post] n_bins says otherwise
N_BINS = 10
#: particles within this distance of r_i are the bore's [m]
BORE_TOL = 1.0e-3


# ------------------------------------------------------------------ case reading
def _load_on(mech, kind: str, set_name: str):
    """The ``[[mech.load]]`` of ``kind`` on ``set_name`` (a typed LoadSpec) or None."""
    for ld in mech.loads if mech is not None else ():
        if ld.kind == kind and ld.set == set_name:
            return ld
    return None


def _flow_bc(flow, set_name: str):
    """The pressure ``[[flow.bc]]`` on ``set_name`` (typed) or None."""
    for bc in flow.bcs if flow is not None else ():
        if bc.set == set_name and bc.kind == "pressure":
            return bc
    return None


def setup_from(
    case: Case, sections, benchmark: str = "hollow_cylinder", reject_unknown: bool = True
) -> dict:
    """What the comparison needs, from the typed sections: radii, bore loads, material,
    k_time, and ``[post] n_bins``.

    Radii come from ``[mesh]`` (a generated mesh) or are left ``None`` (a deck
    mesh: taken from the particle radii by :func:`_radii`).
    """
    sec = case.section("post")
    sec.get_str("benchmark")
    n_bins = sec.get_int("n_bins", N_BINS, min=2)
    source = read_option(sec)
    if reject_unknown:
        sec.reject_unknown()
    mesh, mech, flow = sections.get("mesh"), sections.get("mech"), sections.get("flow")
    load = _load_on(mech, "pressure", "inner")
    if load is None:
        raise CaseError(
            f"{case.path}: [post] benchmark {benchmark!r} needs a "
            '[[mech.load]] with kind = "pressure" on set "inner" (the bore load)'
        )
    mode = sections["mode"]
    bc = _flow_bc(flow, "inner")
    if mode != "mech" and bc is None:
        raise CaseError(
            f'{case.path}: [post]: needs a [[flow.bc]] of kind "pressure" on set '
            '"inner" (the bore pore pressure)'
        )
    generated = getattr(mesh, "geometry", "deck") in ("hollow_cylinder", "cylinder")
    p_m = float(load.value)
    p_i = float(bc.history.end) if bc is not None else p_m
    return {
        "r_i": mesh.dims[0] if generated else None,
        "r_o": mesh.dims[1] if generated else None,
        "thickness": mesh.dims[2] if generated else None,
        "p_m": p_m,
        "p_i": p_i,
        "E0": mech.material.E0,
        "alpha": mech.material.alpha,
        "b": sections["biot"] or 0.0,
        "mode": mode,
        "k_time": getattr(sections.get("coupling"), "k_time", 1.0),
        "d_min": mesh.d_min if generated else None,
        "n_bins": n_bins,
        "constants": source,
    }


def read(case: Case, sections) -> dict:
    """The ``[post]`` reader of ``benchmark = "hollow_cylinder"``."""
    return setup_from(case, sections)


def setup(case: Case | CaseConfig) -> dict:
    return as_config(case).post.setup


def validate(case: Case | CaseConfig) -> None:
    """``[post]`` keys, and the bore load the comparison needs."""
    setup(case)


def _radii(cfg: dict, r_particles: np.ndarray) -> tuple[float, float]:
    if cfg["r_i"] is not None and cfg["r_o"] is not None:
        return float(cfg["r_i"]), float(cfg["r_o"])
    return float(r_particles.min()), float(r_particles.max())


def constants(cfg: dict) -> an.PoroelasticConstants:
    """The affine constants E(E0, alpha), nu(alpha), b of the case."""
    # M_b does not enter the steady state; any positive value will do
    return an.PoroelasticConstants.from_ldpm(cfg["E0"], cfg["alpha"], cfg["b"], 1.0e10)


def measured_constants(case: CaseConfig, out_dir: Path, cfg: dict) -> an.PoroelasticConstants:
    """The lattice's own isotropic E, nu (kinematic test) and its effective Biot
    coefficient b_eff (free specimen) on the run's mesh, cached in ``out_dir``
    (:func:`coupler_cli.post.measured.isotropic`; docs/calibration.md)."""
    m = measured.isotropic(
        out_dir, measured.run_mesh(case, out_dir), cfg["E0"], cfg["alpha"], cfg["b"]
    )
    return an.PoroelasticConstants(E=m["E"], nu=m["nu"], b=m["b_eff"], M_b=1.0e10)


def reference_constants(run: CylinderRun) -> dict[str, an.PoroelasticConstants]:
    """{"affine": ..., "measured": ...}; the latter for a run with mechanics when
    :func:`coupler_cli.post.measured.wanted`."""
    refs = {"affine": constants(run.cfg)}
    if run.ur is not None and measured.wanted(run.cfg["constants"], run.dir):
        refs["measured"] = measured_constants(run.case, run.dir, run.cfg)
    return refs


# ------------------------------------------------------------------ fields
def radial(coords: np.ndarray, disp: np.ndarray | None = None):
    """Radius of each point and (with ``disp``) its radial displacement, outward positive."""
    r = np.hypot(coords[:, 0], coords[:, 1])
    if disp is None:
        return r
    with np.errstate(invalid="ignore", divide="ignore"):
        ur = (disp[..., 0] * coords[:, 0] + disp[..., 1] * coords[:, 1]) / r
    return r, ur


def _frame_of(times: np.ndarray, t: float) -> int | None:
    if times.size == 0:
        return None
    k = int(np.argmin(np.abs(times - t)))
    return k if abs(times[k] - t) <= 1e-9 * max(abs(t), 1e-30) + 1e-15 else None


class CylinderRun:
    """A finished cylinder run: radial samples at every mechanical output time."""

    def __init__(self, case: Case | CaseConfig, out_dir: Path, n_bins: int = N_BINS):
        case = as_config(case)
        self.case, self.dir, self.cfg = case, Path(out_dir), setup(case)
        self.mech = read_mech(self.dir) if (self.dir / "mech.h5").is_file() else None
        self.flow = read_flow(self.dir) if (self.dir / "flow.h5").is_file() else None
        self.r_n = radial(self.flow.node_coords) if self.flow is not None else None
        if self.mech is not None:
            self.r_p, self.ur = radial(self.mech.coords, self.mech.displacement)
            self.time = self.mech.time
        else:  # a flow-only run: pressure alone
            self.r_p, self.ur = None, None
            self.time = self.flow.time
        self.r_i, self.r_o = _radii(self.cfg, self.r_p if self.r_p is not None else self.r_n)
        self.edges = np.linspace(self.r_i, self.r_o, n_bins + 1)
        self.bore = self.r_p <= self.r_i + BORE_TOL if self.r_p is not None else None
        self.flow_time = self.time * self.cfg["k_time"]

    def pressure(self, k: int) -> np.ndarray | None:
        """Flow-node pressures at mech output ``k`` (None without a flow run)."""
        if self.flow is None:
            return None
        j = _frame_of(self.flow.time, self.time[k])
        return None if j is None else self.flow.pressure[j]

    def profile(self, k: int):
        """(centers, pressure or NaN, displacement) bin means at output ``k``."""
        c = 0.5 * (self.edges[:-1] + self.edges[1:])
        nan = np.full(c.size, np.nan)
        u = an.bin_profile(self.r_p, self.ur[k], self.edges)[1] if self.ur is not None else nan
        p = self.pressure(k)
        pb = an.bin_profile(self.r_n, p, self.edges)[1] if p is not None else nan
        return c, pb, u

    def bore_displacement(self, k: int) -> float:
        """Mean radial displacement of the bore particles at output ``k`` [m]."""
        return float(np.mean(self.ur[k][self.bore]))

    def write_profiles(self) -> Path:
        rows = []
        for k in range(self.time.size):
            c, p, u = self.profile(k)
            rows += [(self.flow_time[k], ci, pi, ui) for ci, pi, ui in zip(c, p, u, strict=True)]
        return write_profiles(self.dir / "profiles.csv", rows)


# ------------------------------------------------------------------ errors
def _rel_l2(sim: np.ndarray, ref: np.ndarray) -> float:
    ok = np.isfinite(sim) & np.isfinite(ref)
    return float(np.linalg.norm(sim[ok] - ref[ok]) / np.linalg.norm(ref[ok]))


def cylinder_errors(run: CylinderRun, refs: dict | None = None) -> dict:
    """Errors at the last output time against Eq. 37 and the steady poroelastic solution;
    the displacement against both constant sets (``references``), the primary one
    (``[post] constants``) also as ``displacement``, ``E_Pa``, ``nu``."""
    cfg, k = run.cfg, run.time.size - 1
    refs = reference_constants(run) if refs is None else refs
    primary = cfg["constants"] if cfg["constants"] in refs else "affine"
    cons = refs[primary]
    c, p_sim, u_sim = run.profile(k)
    out = {
        "benchmark": "hollow_cylinder",
        "mode": cfg["mode"],
        "time_s": float(run.flow_time[k]),
        "mech_time_s": float(run.time[k]),
        "b": cfg["b"],
        "alpha": cfg["alpha"],
        "nu": cons.nu,
        "E_Pa": cons.E,
        "r_i_m": run.r_i,
        "r_o_m": run.r_o,
        "p_i_Pa": cfg["p_i"],
        "p_m_Pa": cfg["p_m"],
        "bin_centers_m": c.tolist(),
        "constants_used": primary,
    }
    if run.ur is not None:
        out["references"] = {
            name: {
                "E_Pa": r.E,
                "nu": r.nu,
                "b": r.b,
                "displacement": _displacement_errors(run, r, c, u_sim, k),
            }
            for name, r in refs.items()
        }
        out["displacement"] = out["references"][primary]["displacement"]
    p = run.pressure(k)
    if p is not None:
        p_ref = an.bin_profile(
            run.r_n,
            an.hollow_cylinder_pressure(
                np.clip(run.r_n, run.r_i, run.r_o), r_i=run.r_i, r_o=run.r_o, p_i=cfg["p_i"]
            ),
            run.edges,
        )[1]
        out["pressure"] = {
            "analytical": "Eq. 37",
            "sim_Pa": p_sim.tolist(),
            "ref_Pa": p_ref.tolist(),
            "max_abs_error_over_p_i": float(np.nanmax(np.abs(p_sim - p_ref)) / cfg["p_i"]),
            "rel_l2": _rel_l2(p_sim, p_ref),
        }
    return out


def _displacement_errors(run: CylinderRun, cons, c, u_sim, k: int) -> dict:
    cfg = run.cfg
    sol_p = an.hollow_cylinder_steady(
        np.clip(run.r_p, run.r_i, run.r_o),
        cons,
        r_i=run.r_i,
        r_o=run.r_o,
        p_i=cfg["p_i"],
        p_m=cfg["p_m"],
    )
    u_ref = an.bin_profile(run.r_p, sol_p.displacement, run.edges)[1]
    rel_u = u_sim / u_ref - 1.0
    inner = c <= 0.5 * (run.r_i + run.r_o)
    out = {
        "analytical": "hollow_cylinder_steady (plane strain, free outer surface, p_m = p_i)",
        "sim_m": u_sim.tolist(),
        "ref_m": u_ref.tolist(),
        "rel_error": rel_u.tolist(),
        "inner_half_max_abs_rel": float(np.max(np.abs(rel_u[inner]))),
        "inner_half_rel_l2": _rel_l2(u_sim[inner], u_ref[inner]),
        "wall_max_abs_rel": float(np.max(np.abs(rel_u))),
        "wall_rel_l2": _rel_l2(u_sim, u_ref),
        "bore_sim_m": run.bore_displacement(k),
        "bore_ref_m": float(
            an.hollow_cylinder_steady(
                run.r_i, cons, r_i=run.r_i, r_o=run.r_o, p_i=cfg["p_i"], p_m=cfg["p_m"]
            ).displacement
        ),
    }
    # the references of other boundary conditions (what the paper's Eq. 38 stands for, and
    # a held outer surface), to show how far they are from the simulated setup
    alt = {}
    for name, plane, outer in (
        ("2d_plane_stress_free_outer_eq38", "2d", "free"),
        ("plane_strain_fixed_outer", "strain", "fixed"),
    ):
        ref = an.bin_profile(
            run.r_p,
            an.hollow_cylinder_steady(
                np.clip(run.r_p, run.r_i, run.r_o),
                cons,
                r_i=run.r_i,
                r_o=run.r_o,
                p_i=cfg["p_i"],
                p_m=cfg["p_m"],
                plane=plane,
                outer=outer,
            ).displacement,
            run.edges,
        )[1]
        with np.errstate(invalid="ignore", divide="ignore"):
            rel = u_sim / ref - 1.0
        alt[name] = {
            "ref_m": ref.tolist(),
            "inner_half_max_abs_rel": float(np.max(np.abs(rel[inner]))),
            "outer_bin_rel": float(rel[-1]),
        }
    out["other_references"] = alt
    if run.time.size > 1:
        u_prev = run.profile(k - 1)[2]
        out["change_from_previous_output_rel"] = float(
            np.max(np.abs(u_sim - u_prev)) / np.max(np.abs(u_sim))
        )
    return out


# ------------------------------------------------------------------ figures
def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _curve_r(r_i: float, r_o: float, n: int = 200) -> np.ndarray:
    return np.linspace(r_i, r_o, n)


def plot_run(run: CylinderRun, err: dict, path: Path, cons=None) -> Path:
    plt = _plt()
    cfg = run.cfg
    cons = constants(cfg) if cons is None else cons
    r = _curve_r(run.r_i, run.r_o)
    sol = an.hollow_cylinder_steady(
        r, cons, r_i=run.r_i, r_o=run.r_o, p_i=cfg["p_i"], p_m=cfg["p_m"]
    )
    c = np.asarray(err["bin_centers_m"])
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    if "pressure" in err:
        ax[0].plot(r / run.r_i, sol.pressure / cfg["p_i"], "k-", label="Eq. 37")
        ax[0].plot(
            c / run.r_i, np.asarray(err["pressure"]["sim_Pa"]) / cfg["p_i"], "o", label="M-LDPM"
        )
    ax[0].set(xlabel="r / r_i", ylabel="p / p_i", title=f"pressure, t = {err['time_s']:.3g} s")
    ax[0].legend()
    scale = run.r_i * cfg["p_i"] / cons.E
    ax[1].plot(r / run.r_i, sol.displacement / scale, "k-", label="steady poroelastic")
    if "displacement" in err:
        ax[1].plot(
            c / run.r_i, np.asarray(err["displacement"]["sim_m"]) / scale, "o", label="M-LDPM"
        )
    ax[1].set(
        xlabel="r / r_i",
        ylabel="(u / r_i) / (p_i / E)",
        title=f"b = {cfg['b']:g}, nu = {cons.nu:.3g}",
    )
    ax[1].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def run(case: Case | CaseConfig, out_dir: Path) -> list[Path]:
    """profiles.csv, errors.json and cylinder_profile.png of one finished run."""
    case = as_config(case)
    cr = CylinderRun(case, out_dir, setup(case)["n_bins"])
    made = [cr.write_profiles()]
    refs = reference_constants(cr)
    err = cylinder_errors(cr, refs)
    path = Path(out_dir) / "errors.json"
    path.write_text(json.dumps(err, indent=2) + "\n")
    made.append(path)
    made.append(
        plot_run(cr, err, Path(out_dir) / "cylinder_profile.png", refs[err["constants_used"]])
    )
    return made


# ------------------------------------------------------------------ sweep
def _variant_errors(out_dir: Path, results: list[dict]) -> list[dict]:
    """errors.json of each successful variant (recomputed when missing), with its folder."""
    rows = []
    for res in results:
        if res.get("exit_code") != 0:
            continue
        d = Path(out_dir) / res["dir"]
        f = d / "errors.json"
        if not f.is_file():
            run(load(d / "case.toml"), d)
        e = json.loads(f.read_text())
        e["dir"] = res["dir"]
        e["seed"] = getattr(load(d / "case.toml").mesh, "seed", None)
        summ = d / "summary.json"
        if summ.is_file():
            s = json.loads(summ.read_text())
            e["wall_s"] = s.get("wall")
            e["counts"] = s.get("counts")
            e["wait_share"] = {k: v.get("wait_share") for k, v in s.get("processes", {}).items()}
        rows.append(e)
    return rows


def _groups(rows: list[dict]) -> dict:
    g: dict = {}
    for e in rows:
        g.setdefault((round(e["nu"], 6), e["b"]), []).append(e)
    return dict(sorted(g.items()))


def _stats(vals) -> dict:
    v = np.asarray(vals, dtype=float)
    return {
        "mean": float(np.mean(v)),
        "min": float(np.min(v)),
        "max": float(np.max(v)),
        "n": int(v.size),
    }


def sweep_table(rows: list[dict]) -> list[dict]:
    """Per (nu, b): seed statistics of the error measures (runs with a displacement)."""
    rows = [e for e in rows if "displacement" in e]
    table = []
    for (nu, b), es in _groups(rows).items():
        t = {
            "nu": nu,
            "b": b,
            "seeds": sorted(e.get("seed") for e in es),
            "u_inner_half_max_abs_rel": _stats(
                [e["displacement"]["inner_half_max_abs_rel"] for e in es]
            ),
            "u_inner_half_rel_l2": _stats([e["displacement"]["inner_half_rel_l2"] for e in es]),
            "u_wall_max_abs_rel": _stats([e["displacement"]["wall_max_abs_rel"] for e in es]),
            "u_bore_rel": _stats(
                [e["displacement"]["bore_sim_m"] / e["displacement"]["bore_ref_m"] - 1 for e in es]
            ),
            "u_outer_bin_rel": _stats([e["displacement"]["rel_error"][-1] for e in es]),
        }
        if all("pressure" in e for e in es):
            t["p_max_abs_error_over_p_i"] = _stats(
                [e["pressure"]["max_abs_error_over_p_i"] for e in es]
            )
        walls = [e["wall_s"] for e in es if e.get("wall_s") is not None]
        if walls:
            t["wall_s"] = _stats(walls)
        table.append(t)
    return table


def _fmt_pct(s: dict) -> str:
    return f"{100 * s['mean']:.2f} ({100 * s['min']:.2f}..{100 * s['max']:.2f})"


def markdown_table(table: list[dict]) -> str:
    lines = [
        "| nu | b | seeds | p: max abs err / p_i [%] | u: inner-half max abs rel [%] | "
        "u: inner-half rel L2 [%] | u: whole-wall max abs rel [%] | u at r_o: rel [%] | wall [s] |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for t in table:
        p = _fmt_pct(t["p_max_abs_error_over_p_i"]) if "p_max_abs_error_over_p_i" in t else "-"
        w = f"{t['wall_s']['mean']:.0f}" if "wall_s" in t else "-"
        lines.append(
            f"| {t['nu']:g} | {t['b']:g} | {len(t['seeds'])} | {p} | "
            f"{_fmt_pct(t['u_inner_half_max_abs_rel'])} | {_fmt_pct(t['u_inner_half_rel_l2'])} | "
            f"{_fmt_pct(t['u_wall_max_abs_rel'])} | {_fmt_pct(t['u_outer_bin_rel'])} | {w} |"
        )
    return "\n".join(lines) + "\n\nmean over seeds (min..max)\n"


def runs_markdown(rows: list[dict], label) -> str:
    """One line per run: mesh counts, wall time and each process's share of waiting."""
    lines = [
        "| run | particles | tets | facets | flow nodes | flow elements | wall [s] | "
        "mech waiting [%] | flow waiting [%] |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for e in rows:
        c = e.get("counts") or {}
        w = e.get("wait_share") or {}

        def pct(role, w=w):
            return f"{100 * w[role]:.1f}" if w.get(role) is not None else "-"

        wall = f"{e['wall_s']:.1f}" if e.get("wall_s") is not None else "-"
        lines.append(
            f"| {label(e)} | {c.get('particles', '-')} | {c.get('tets', '-')} | "
            f"{c.get('facets', '-')} | {c.get('flow_nodes', '-')} | "
            f"{c.get('flow_elements', '-')} | {wall} | {pct('mech')} | {pct('flow')} |"
        )
    return "\n".join(lines) + "\n"


def plot_sweep_pressure(rows: list[dict], path: Path) -> Path | None:
    with_p = [e for e in rows if "pressure" in e]
    if not with_p:
        return None
    plt = _plt()
    e0 = with_p[0]
    r_i, r_o, p_i = e0["r_i_m"], e0["r_o_m"], e0["p_i_Pa"]
    r = _curve_r(r_i, r_o)
    fig, (ax, ax2) = plt.subplots(
        2, 1, figsize=(5.5, 6), sharex=True, gridspec_kw={"height_ratios": [2, 1]}
    )
    ax.plot(
        r / r_i,
        an.hollow_cylinder_pressure(r, r_i=r_i, r_o=r_o, p_i=p_i) / p_i,
        "k-",
        label="Eq. 37",
    )
    c = np.asarray(e0["bin_centers_m"]) / r_i
    ps = np.array([np.asarray(e["pressure"]["sim_Pa"]) / e["p_i_Pa"] for e in with_p])
    ax.errorbar(
        c,
        ps.mean(0),
        yerr=[ps.mean(0) - ps.min(0), ps.max(0) - ps.mean(0)],
        fmt="o",
        capsize=3,
        label=f"M-LDPM, mean of {len(with_p)} runs (min..max)",
    )
    ax.set(ylabel="p / p_i", title="steady radial pressure (Fig. 13)")
    ax.legend()
    err = 100.0 * np.array(
        [
            (np.asarray(e["pressure"]["sim_Pa"]) - np.asarray(e["pressure"]["ref_Pa"]))
            / e["p_i_Pa"]
            for e in with_p
        ]
    )
    ax2.errorbar(
        c,
        err.mean(0),
        yerr=[err.mean(0) - err.min(0), err.max(0) - err.mean(0)],
        fmt="o",
        capsize=3,
    )
    ax2.axhline(0.0, color="k", lw=0.8)
    for y in (-1.0, 1.0):
        ax2.axhline(y, color="0.6", ls=":", lw=1)
    ax2.set(xlabel="r / r_i", ylabel="(p - Eq. 37) / p_i [%]")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_sweep_displacement(rows: list[dict], nu: float, path: Path) -> Path | None:
    groups = {
        b: es
        for (n, b), es in _groups([e for e in rows if "displacement" in e]).items()
        if abs(n - nu) < 1e-6
    }
    if not groups:
        return None
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8.5, 4.5))
    for i, (b, es) in enumerate(sorted(groups.items())):
        e0 = es[0]
        r_i, r_o = e0["r_i_m"], e0["r_o_m"]
        cons = an.PoroelasticConstants(E=e0["E_Pa"], nu=e0["nu"], b=b, M_b=1e10)
        r = _curve_r(r_i, r_o)
        sol = an.hollow_cylinder_steady(
            r, cons, r_i=r_i, r_o=r_o, p_i=e0["p_i_Pa"], p_m=e0["p_m_Pa"]
        )
        color = f"C{i}"
        ax.plot(r / r_i, sol.u_bar_over_p_bar, "-", color=color, label=f"analytical, b = {b:g}")
        scale = r_i * e0["p_i_Pa"] / e0["E_Pa"]
        us = np.array([np.asarray(e["displacement"]["sim_m"]) / scale for e in es])
        m = us.mean(0)
        cb = np.asarray(e0["bin_centers_m"]) / r_i
        ax.errorbar(
            cb,
            m,
            yerr=[m - us.min(0), us.max(0) - m],
            fmt="o",
            color=color,
            capsize=3,
            label=f"M-LDPM, b = {b:g} ({len(es)} seeds)",
        )
        ref = np.mean([np.asarray(e["displacement"]["ref_m"]) / scale for e in es], axis=0)
        ax.plot(
            cb,
            ref,
            "x",
            color=color,
            ms=7,
            label="x: analytical, averaged as the simulation" if i == 0 else None,
        )
    ax.axvline(0.5 * (1 + r_o / r_i), color="0.7", ls=":", lw=1)
    ax.set(
        xlabel="r / r_i",
        ylabel="(u / r_i) / (p_i / E)",
        title=f"steady radial displacement, nu = {nu:g} (Figs. 14-16)",
    )
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def run_sweep(case: Case | CaseConfig, out_dir: Path, results: list[dict]) -> list[Path]:
    """Figures 13-16 and the error table over all variants of a sweep."""
    out_dir = Path(out_dir)
    rows = _variant_errors(out_dir, results)
    if not rows:
        return []
    table = sweep_table(rows)
    made = []
    p = out_dir / "cylinder_errors.json"
    p.write_text(json.dumps({"table": table, "runs": rows}, indent=2) + "\n")
    made.append(p)
    p = out_dir / "cylinder_errors.md"
    p.write_text(
        markdown_table(table)
        + "\n"
        + runs_markdown(rows, lambda e: f"nu = {e['nu']:.2g}, b = {e['b']:g}, seed {e.get('seed')}")
    )
    made.append(p)
    f = plot_sweep_pressure(rows, out_dir / "cylinder_pressure.png")
    if f:
        made.append(f)
    for nu in sorted({round(e["nu"], 6) for e in rows}):
        name = f"cylinder_displacement_nu{nu:g}.png"
        f = plot_sweep_displacement(rows, nu, out_dir / name)
        if f:
            made.append(f)
    return made


# ------------------------------------------------------------------ lattice diagnostic
def lattice_check(
    mesh_path,
    r_i: float | None = None,
    r_o: float | None = None,
    inner: str = "inner",
    outer: str = "outer",
    area: str = "projected",
):
    """Steady Darcy flow on a mesh's flow lattice alone, Dirichlet 1 on ``inner``, 0 on ``outer``.

    Assembles the conductances ``A / l`` of ``mesh.flow`` (``area = "projected"``: the
    lattice's ``A = |n.e| A0``; ``"face"``: the face area ``A0``) and solves for the
    steady pressure (unit mobility); no solver code is involved. Returns the total
    flow rate between the two sets and, for a hollow cylinder of radii ``r_i``, ``r_o``
    (given), the ratio to the exact
    ``2 pi d / ln(r_o/r_i)`` and the binned pressure error against Eq. 37 (a
    diagnostic of the discretisation behind docs/verification/cylinder.md).
    """
    import scipy.sparse as sp
    import scipy.sparse.linalg as spl

    from mesh_gen.io import read_mesh

    m = read_mesh(mesh_path)
    fl, nt = m.flow, m.tets.n
    cond = (fl.area if area == "projected" else fl.face_area) / fl.length
    i, j = fl.nodes[:, 0], fl.nodes[:, 1]
    n = fl.n_nodes
    K = sp.coo_matrix(
        (np.r_[cond, cond, -cond, -cond], (np.r_[i, j, i, j], np.r_[i, j, j, i])), shape=(n, n)
    ).tocsr()
    fixed, val = np.zeros(n, bool), np.zeros(n)
    for name, v in ((inner, 1.0), (outer, 0.0)):
        f = np.asarray(m.face_sets[name])
        fixed[nt + f], val[nt + f] = True, v
    free = ~fixed
    p = val.copy()
    p[free] = spl.spsolve(K[free][:, free].tocsc(), -(K[free][:, fixed] @ val[fixed]))
    q = float((K @ p)[fixed & (val > 0.5)].sum())
    out = {"flow_rate": q}
    X = fl.node_coords
    r = radial(X)
    if r_i is not None and r_o is not None:
        d = float(X[:, 2].max() - X[:, 2].min())
        out["flow_rate_over_exact"] = q / (2.0 * np.pi * d / np.log(r_o / r_i))
        edges = np.linspace(r_i, r_o, N_BINS + 1)
        ref = an.hollow_cylinder_pressure(np.clip(r, r_i, r_o), r_i=r_i, r_o=r_o, p_i=1.0)
        out["pressure_error_over_p_i"] = (
            an.bin_profile(r, p, edges)[1] - an.bin_profile(r, ref, edges)[1]
        ).tolist()
        out["bore_face_node_mean_radius_m"] = float(r[nt + np.asarray(m.face_sets[inner])].mean())
    return out
