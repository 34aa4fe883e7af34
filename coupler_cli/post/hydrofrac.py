"""Post-processing of the hydraulic fracturing of the hollow cylinder (paper Sec. 5.3).

One run (:func:`run`) writes into its folder:

- ``profiles.csv``: per output time and radial bin, the physical (flow) time,
  the bin's mid radius, the pore pressure and the radial displacement averaged
  over angle and thickness (NaN for the field a one-way run does not compute);
- ``bore_curve.csv``: per output time, the applied bore pressure and the mean
  radial displacement of the bore particles (paper Fig. 17);
- ``errors.json``: the failure ("peak") bore pressure and how it was found;
- ``hydrofrac_curve.png`` and ``hydrofrac_maps.png`` (crack openings and
  pressure in a mid-height slice at three moments).

The bore pressure is raised steadily, so the pressure-displacement curve has no
maximum of its own: the solid's failure shows as the bore displacement running
away. The failure ("peak") pressure is where the tangent compliance
``du/dp`` first exceeds ``TANGENT`` times the elastic compliance of the first
outputs; the pressure at which the secant compliance ``u/p`` has grown by
``RUNAWAY`` is reported too (:func:`peak_pressure`).

A sweep (:func:`run_sweep`) averages the seeds of each b:
``hydrofrac_pressure_displacement.png`` (Fig. 17: mean curve of the seeds and
their spread), ``hydrofrac_peaks.json`` / ``.md`` (failure pressure per b: mean,
min, max over seeds), ``hydrofrac_cracks_b<b>.png`` and
``hydrofrac_pressure_b<b>.png`` (Figs. 18-21, seed 1) for b = 0 and 1. The
pressure maps of the uncoupled b = 0 run come from a flow-only variant of the
sweep (mode "flow", b = 0), when there is one.

``[post]`` keys: ``benchmark = "hydrofrac"``, ``n_bins`` (default 10),
``tangent`` (default :data:`TANGENT`), ``runaway`` (default :data:`RUNAWAY`),
``slice`` (half-thickness of the mid-height slice as a fraction of the specimen thickness, default 0.15),
``constants`` (``"affine"``, default, or ``"measured"``: the E of the p_i / E axes is then
the lattice's own isotropic E on the run's mesh; both are written, ``E_Pa_affine`` and
``E_Pa_measured``; :mod:`coupler_cli.post.measured`).
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from mldpm_case import Case, CaseConfig, as_config, load

from .. import analytical as an
from . import measured
from .cylinder import (
    BORE_TOL,
    N_BINS,
    _load_on,
    _plt,
    _stats,
    radial,
    runs_markdown,
    setup,
    setup_from,
)
from .measured import read_option
from .results import read_flow, read_mech, write_profiles

#: tangent compliance du/dp, in units of the elastic one, that marks the runaway [-]
TANGENT = 5.0
#: relative growth of the secant compliance reported as a second measure [-]
RUNAWAY = 0.5
#: outputs used for the elastic compliance (after the first, which may be ~0)
N_ELASTIC = 3
#: default half-thickness of the mid-height slice / specimen thickness [-]
SLICE = 0.15


def read(case: Case, sections) -> dict:
    """The ``[post]`` reader of ``benchmark = "hydrofrac"``: the cylinder's setup (bore
    loads, radii, material) plus the peak criteria and the slice of the maps."""
    base = setup_from(case, sections, "hydrofrac", reject_unknown=False)
    sec = case.section("post")
    sec.get_str("benchmark")
    sec.get_int("n_bins", N_BINS, min=2)
    crit = {
        "runaway": sec.get_float("runaway", RUNAWAY, min_exclusive=0.0, max=100.0),
        "tangent": sec.get_float("tangent", TANGENT, min_exclusive=1.0, max=1e3),
    }
    slab = sec.get_float("slice", SLICE, min_exclusive=0.0, max=0.5)
    read_option(sec)  # [post] constants, kept in base["constants"]
    sec.reject_unknown()
    bore = _load_on(sections.get("mech"), "pressure", "inner")
    return {**base, "crit": crit, "slice": slab, "bore_load": bore}


def _post(case: CaseConfig):
    cfg = case.post.setup
    return None, cfg["n_bins"], cfg["crit"], cfg["slice"]


def validate(case: Case | CaseConfig) -> None:
    as_config(case)


def _bore_history(case: CaseConfig):
    """The bore load (its multiplier h(t) in mech time) of the [[mech.load]] on "inner"."""
    return case.post.setup["bore_load"]


class HydrofracRun:
    """A finished hydrofrac run (two-way, mech-only or flow-only)."""

    def __init__(self, case: Case | CaseConfig, out_dir: Path, n_bins: int = N_BINS):
        case = as_config(case)
        self.case, self.dir, self.cfg = case, Path(out_dir), setup(case)
        self.mech = read_mech(self.dir) if (self.dir / "mech.h5").is_file() else None
        self.flow = read_flow(self.dir) if (self.dir / "flow.h5").is_file() else None
        self.thickness = self.cfg["thickness"] or None
        if self.mech is not None:
            self.time = self.mech.time
            self.r_p, self.ur = radial(self.mech.coords, self.mech.displacement)
        else:
            self.time = self.flow.time
            self.r_p = self.ur = None
        self.r_n = radial(self.flow.node_coords) if self.flow is not None else None
        r_all = self.r_p if self.r_p is not None else self.r_n
        self.r_i = float(self.cfg["r_i"] or r_all.min())
        self.r_o = float(self.cfg["r_o"] or r_all.max())
        self.edges = np.linspace(self.r_i, self.r_o, n_bins + 1)
        load = _bore_history(case)
        self.p_bore = np.array([load.value * load.history.value(t) for t in self.time])
        self.flow_time = self.time * self.cfg["k_time"]
        if self.thickness is None:
            z = (self.mech.coords if self.mech is not None else self.flow.node_coords)[:, 2]
            self.thickness = float(z.max() - z.min())

    def bore_displacement(self) -> np.ndarray | None:
        if self.ur is None:
            return None
        bore = self.r_p <= self.r_i + BORE_TOL
        return self.ur[:, bore].mean(axis=1)

    def _flow_frame(self, k: int) -> int | None:
        if self.flow is None:
            return None
        j = int(np.argmin(np.abs(self.flow.time - self.time[k])))
        return j if abs(self.flow.time[j] - self.time[k]) <= 1e-9 * self.time[k] + 1e-15 else None

    def write_profiles(self) -> Path:
        rows = []
        nan = np.full(self.edges.size - 1, np.nan)
        for k in range(self.time.size):
            c = 0.5 * (self.edges[:-1] + self.edges[1:])
            u = an.bin_profile(self.r_p, self.ur[k], self.edges)[1] if self.ur is not None else nan
            j = self._flow_frame(k)
            p = (
                an.bin_profile(self.r_n, self.flow.pressure[j], self.edges)[1]
                if j is not None
                else nan
            )
            rows += [(self.flow_time[k], *v) for v in zip(c, p, u, strict=True)]
        return write_profiles(self.dir / "profiles.csv", rows)

    def write_curve(self) -> Path:
        path = self.dir / "bore_curve.csv"
        u = self.bore_displacement()
        with path.open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(("time_s", "mech_time_s", "bore_pressure_Pa", "bore_displacement_m"))
            for k in range(self.time.size):
                w.writerow(
                    [
                        f"{v:.10g}"
                        for v in (
                            self.flow_time[k],
                            self.time[k],
                            self.p_bore[k],
                            np.nan if u is None else u[k],
                        )
                    ]
                )
        return path


def peak_pressure(
    p: np.ndarray, u: np.ndarray, runaway: float = RUNAWAY, tangent: float = TANGENT
) -> dict:
    """Failure bore pressure of a pressure-controlled curve ``(p_k, u_k)``.

    The elastic secant compliance ``C_e`` is the median of ``u/p`` over the
    first :data:`N_ELASTIC` outputs with ``p > 0``. Failure ("peak") is the
    start of the first output interval over which the tangent compliance
    ``du/dp`` exceeds ``tangent x C_e`` (the tangent stiffness has fallen below
    ``1/tangent`` of the elastic one: the bore displacement runs away), or a
    non-finite displacement. Also reported: the pressure at the last output
    before the secant compliance ``u/p`` exceeds ``(1 + runaway) C_e``. When the
    curve never runs away, the last output is returned with ``ran_away`` False.
    """
    p = np.asarray(p, dtype=float)
    u = np.asarray(u, dtype=float)
    pos = np.flatnonzero(p > 0.0)
    if pos.size < N_ELASTIC + 1:
        raise ValueError("need more outputs with a positive bore pressure to find failure")
    c_e = float(np.median(u[pos[:N_ELASTIC]] / p[pos[:N_ELASTIC]]))
    first = pos[N_ELASTIC - 1]
    with np.errstate(invalid="ignore", divide="ignore"):
        slope = np.diff(u) / np.diff(p)  # slope[k]: outputs k -> k+1
    bad_t = ~np.isfinite(slope) | (np.nan_to_num(slope, nan=np.inf) > tangent * c_e)
    bad_t[:first] = False
    hits = np.flatnonzero(bad_t)
    failed = hits.size > 0
    k = int(hits[0]) if failed else int(p.size - 1)
    ratio = np.full_like(p, np.nan)
    ratio[pos] = u[pos] / (p[pos] * c_e)
    bad_s = ~np.isfinite(u) | (np.nan_to_num(ratio, nan=0.0) > 1.0 + runaway)
    bad_s[: first + 1] = False
    hs = np.flatnonzero(bad_s)
    ks = int(hs[0] - 1) if hs.size else None
    fin = np.flatnonzero(np.isfinite(ratio))
    return {
        "index": k,
        "pressure_Pa": float(p[k]),
        "displacement_m": float(u[k]),
        "elastic_compliance_m_per_Pa": c_e,
        "ran_away": bool(failed),
        "criterion": f"start of the first output interval with du/dp > {tangent:g} x elastic u/p",
        "secant_index": ks,
        "secant_pressure_Pa": float(p[ks]) if ks is not None else None,
        "secant_criterion": f"last output before u/p > (1 + {runaway:g}) x elastic u/p",
        "last_output_compliance_ratio": float(ratio[fin[-1]]) if fin.size else None,
        "max_pressure_Pa": float(p[fin[-1]]) if fin.size else None,
    }


def moments(peak: dict, u: np.ndarray) -> list[int]:
    """Three output indices for the maps: before, at and after failure."""
    k = peak["index"]
    p_idx = np.arange(u.size)
    pre = int(round(0.6 * k)) if k > 0 else 0
    after = p_idx[(p_idx > k) & (np.nan_to_num(u, nan=np.inf) >= 3.0 * peak["displacement_m"])]
    post = int(after[0]) if after.size else int(u.size - 1)
    return [pre, k, max(post, min(k + 1, u.size - 1))]


def errors(hr: HydrofracRun, crit: dict) -> dict:
    cfg = hr.cfg
    E_aff = an.macroscopic_elastic_constants(cfg["E0"], cfg["alpha"])[0]
    # the only use of the elastic constants here is the normalisation p_i / E (Fig. 17);
    # with [post] constants = "measured" it is the lattice's own isotropic E
    E = {"affine": E_aff}
    if cfg["constants"] == "measured":
        E["measured"] = measured.isotropic(
            hr.dir, measured.run_mesh(hr.case, hr.dir), cfg["E0"], cfg["alpha"], cfg["b"]
        )["E"]
    out = {
        "benchmark": "hydrofrac",
        "b": cfg["b"],
        "mode": cfg["mode"],
        "r_i_m": hr.r_i,
        "E_Pa": E[cfg["constants"]],
        "constants_used": cfg["constants"],
        **{f"E_Pa_{k}": v for k, v in E.items()},
        "times_s": hr.flow_time.tolist(),
        "mech_times_s": hr.time.tolist(),
        "bore_pressure_Pa": hr.p_bore.tolist(),
    }
    u = hr.bore_displacement()
    if u is not None:
        pk = peak_pressure(hr.p_bore, u, **crit)
        out.update(peak=pk, moments=moments(pk, u), bore_displacement_m=u.tolist())
    return out


# ------------------------------------------------------------------ figures
def _slice_mask(z: np.ndarray, thickness: float, slab: float) -> np.ndarray:
    return np.abs(z - 0.5 * thickness) <= slab * thickness


def crack_map(ax, hr: HydrofracRun, k: int, slab: float, vmax: float | None = None):
    """Normal crack opening of the facets in the mid-height slice at output ``k``."""
    import h5py
    from matplotlib.colors import LogNorm

    with h5py.File(hr.dir / "mech.h5", "r") as h:
        if "facets/crack_opening" not in h:
            return None
        w = np.maximum(h["facets/crack_opening"][k, :, 0], 0.0)
        xc = h["mesh/facet_centroid"][...]
    m = _slice_mask(xc[:, 2], hr.thickness, slab) & (w > 1e-7)
    order = np.argsort(w[m])
    x, y, ww = xc[m, 0][order], xc[m, 1][order], w[m][order] * 1e6
    hi = vmax or (max(float(ww.max()), 1.0) if ww.size else 1.0)
    ax.add_patch(_annulus(hr.r_i, hr.r_o))
    sc = ax.scatter(
        x,
        y,
        c=np.clip(ww, 0.1, hi),
        s=2,
        cmap="inferno_r",
        norm=LogNorm(vmin=0.1, vmax=max(hi, 0.2)),
        linewidths=0,
    )
    _frame(ax, hr)
    return sc


def pressure_map(ax, hr: HydrofracRun, k_time: float, slab: float, p_ref: float):
    """Pore pressure / p_ref of the flow nodes in the mid-height slice at mech time ``k_time``."""
    j = int(np.argmin(np.abs(hr.flow.time - k_time)))
    X = hr.flow.node_coords
    m = _slice_mask(X[:, 2], hr.thickness, slab)
    import matplotlib.tri as mtri

    tri = mtri.Triangulation(X[m, 0], X[m, 1])
    xc, yc = X[m, 0][tri.triangles].mean(1), X[m, 1][tri.triangles].mean(1)
    tri.set_mask(np.hypot(xc, yc) < hr.r_i)
    levels = np.linspace(0.0, 1.0, 21)
    sc = ax.tricontourf(
        tri, hr.flow.pressure[j, m] / p_ref, levels=levels, cmap="viridis", extend="both"
    )
    _frame(ax, hr)
    return sc


def _annulus(r_i, r_o):
    from matplotlib.patches import Annulus

    return Annulus((0.0, 0.0), r_o, r_o - r_i, facecolor="0.95", edgecolor="0.6", lw=0.5)


def _frame(ax, hr):
    ax.set_aspect("equal")
    lim = 1.05 * hr.r_o
    ax.set(xlim=(-lim, lim), ylim=(-lim, lim), xticks=[], yticks=[])


def plot_curve(err: dict, path: Path) -> Path:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(5.5, 4))
    E, r_i = err["E_Pa"], err["r_i_m"]
    u = np.asarray(err["bore_displacement_m"]) / r_i
    p = np.asarray(err["bore_pressure_Pa"]) / E
    ax.plot(u, p, "o-", ms=3, label=f"b = {err['b']:g}")
    pk = err["peak"]
    ax.plot(
        pk["displacement_m"] / r_i,
        pk["pressure_Pa"] / E,
        "ks",
        mfc="none",
        ms=9,
        label=f"failure: {pk['pressure_Pa'] / 1e6:.2f} MPa",
    )
    ax.set(xlabel="u(r_i) / r_i", ylabel="p_i / E", title="bore pressure vs bore displacement")
    ax.set_xlim(0.0, min(float(np.nanmax(u)), 4.0 * pk["displacement_m"] / r_i))
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_maps(hr: HydrofracRun, err: dict, slab: float, path: Path, flow_run=None) -> Path | None:
    """Crack openings (top) and pressures (bottom) at the three moments of ``err``."""
    if "moments" not in err:
        return None
    fr = flow_run if flow_run is not None else (hr if hr.flow is not None else None)
    plt = _plt()
    rows = 2 if fr is not None else 1
    fig, axes = plt.subplots(rows, 3, figsize=(11, 3.3 * rows + 0.4), squeeze=False)
    last_c = last_p = None
    for col, k in enumerate(err["moments"]):
        title = f"p_i = {hr.p_bore[k] / 1e6:.2f} MPa, u/r_i = {err['bore_displacement_m'][k] / hr.r_i:.2e}"
        sc = crack_map(axes[0, col], hr, k, slab)
        last_c = sc or last_c
        axes[0, col].set_title(title, fontsize=9)
        if fr is not None:
            last_p = pressure_map(axes[1, col], fr, hr.time[k], slab, max(hr.p_bore[k], 1.0))
    if last_c is not None:
        fig.colorbar(last_c, ax=axes[0, :].tolist(), label="normal crack opening [um]", shrink=0.8)
    if last_p is not None:
        fig.colorbar(last_p, ax=axes[1, :].tolist(), label="p / p_i", shrink=0.8)
    fig.suptitle(f"b = {hr.cfg['b']:g}: mid-height slice (|z - d/2| <= {slab:g} d)", fontsize=10)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def run(case: Case | CaseConfig, out_dir: Path) -> list[Path]:
    case = as_config(case)
    _, n_bins, crit, slab = _post(case)
    hr = HydrofracRun(case, out_dir, n_bins)
    made = [hr.write_profiles(), hr.write_curve()]
    err = errors(hr, crit)
    p = Path(out_dir) / "errors.json"
    p.write_text(json.dumps(err, indent=2) + "\n")
    made.append(p)
    if "peak" in err:
        made.append(plot_curve(err, Path(out_dir) / "hydrofrac_curve.png"))
        m = plot_maps(hr, err, slab, Path(out_dir) / "hydrofrac_maps.png")
        if m:
            made.append(m)
    return made


# ------------------------------------------------------------------ sweep
def _load_variants(out_dir: Path, results: list[dict]) -> list[dict]:
    rows = []
    for res in results:
        d = Path(out_dir) / res["dir"]
        if res.get("exit_code") != 0 and not _has_frames(d):
            continue
        case = load(d / "case.toml")
        if not (d / "errors.json").is_file():
            run(case, d)
        e = json.loads((d / "errors.json").read_text())
        e.update(
            dir=res["dir"],
            seed=getattr(case.mesh, "seed", None),
            case=case,
            exit_code=res.get("exit_code"),
        )
        s = d / "summary.json"
        if s.is_file():
            sj = json.loads(s.read_text())
            e["wall_s"] = sj.get("wall")
            e["counts"] = sj.get("counts")
            e["wait_share"] = {k: v.get("wait_share") for k, v in sj.get("processes", {}).items()}
        rows.append(e)
    return rows


def _has_frames(d: Path) -> bool:
    """A run that stopped early (the paper's runs end at the solver's divergence) still
    counts when it wrote enough outputs to find failure."""
    import h5py

    try:
        with h5py.File(d / "mech.h5", "r") as h:
            return h["time"].shape[0] > N_ELASTIC + 1
    except (OSError, KeyError):
        return False


def peak_table(rows: list[dict]) -> list[dict]:
    table = []
    for b in sorted({e["b"] for e in rows if "peak" in e}):
        es = [e for e in rows if e["b"] == b and "peak" in e]
        t = {
            "b": b,
            "mode": es[0]["mode"],
            "seeds": [e["seed"] for e in es],
            "peak_Pa": _stats([e["peak"]["pressure_Pa"] for e in es]),
            "peak_per_seed_Pa": [e["peak"]["pressure_Pa"] for e in es],
            "peak_std_Pa": float(np.std([e["peak"]["pressure_Pa"] for e in es])),
            "ran_away": [e["peak"]["ran_away"] for e in es],
            "secant_per_seed_Pa": [e["peak"].get("secant_pressure_Pa") for e in es],
            "u_at_peak_m": _stats([e["peak"]["displacement_m"] for e in es]),
        }
        walls = [e["wall_s"] for e in es if e.get("wall_s") is not None]
        if walls:
            t["wall_s"] = _stats(walls)
        table.append(t)
    return table


def peak_markdown(table: list[dict]) -> str:
    lines = [
        "| b | run | seeds | failure bore pressure, mean [MPa] | min..max [MPa] | std [MPa] | "
        "per seed [MPa] | ran away | u(r_i) at failure [um] | secant +50 % per seed [MPa] | "
        "wall per run [s] |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]

    def mpa(v):
        return f"{v / 1e6:.2f}" if v is not None else "-"

    for t in table:
        s = t["peak_Pa"]
        per = ", ".join(mpa(v) for v in t["peak_per_seed_Pa"])
        sec = ", ".join(mpa(v) for v in t.get("secant_per_seed_Pa", []))
        ran = ", ".join("yes" if r else "no" for r in t["ran_away"])
        w = f"{t['wall_s']['mean']:.0f}" if "wall_s" in t else "-"
        lines.append(
            f"| {t['b']:g} | {t['mode']} | {len(t['seeds'])} | {s['mean'] / 1e6:.2f} | "
            f"{s['min'] / 1e6:.2f}..{s['max'] / 1e6:.2f} | {t['peak_std_Pa'] / 1e6:.2f} | {per} | "
            f"{ran} | {t['u_at_peak_m']['mean'] * 1e6:.1f} | {sec} | {w} |"
        )
    return "\n".join(lines) + "\n"


def plot_sweep_curves(rows: list[dict], path: Path) -> Path | None:
    """Fig. 17: p_i/E vs u(r_i)/r_i, mean of the seeds per b with the min..max band."""
    with_u = [e for e in rows if "peak" in e]
    if not with_u:
        return None
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    x_max = 0.0
    for i, b in enumerate(sorted({e["b"] for e in with_u})):
        es = [e for e in with_u if e["b"] == b]
        E, r_i = es[0]["E_Pa"], es[0]["r_i_m"]
        n = min(len(e["bore_displacement_m"]) for e in es)
        U = np.array([e["bore_displacement_m"][:n] for e in es]) / r_i
        p = np.asarray(es[0]["bore_pressure_Pa"][:n]) / E
        color = f"C{i}"
        ax.plot(U.mean(0), p, "-", color=color, label=f"b = {b:g}: mean of {len(es)} seeds")
        ax.fill_betweenx(p, U.min(0), U.max(0), color=color, alpha=0.25, lw=0)
        pk = np.array(
            [[e["peak"]["displacement_m"] / r_i, e["peak"]["pressure_Pa"] / E] for e in es]
        )
        ax.errorbar(
            pk[:, 0].mean(),
            pk[:, 1].mean(),
            yerr=[[pk[:, 1].mean() - pk[:, 1].min()], [pk[:, 1].max() - pk[:, 1].mean()]],
            fmt="o",
            color=color,
            mfc="none",
            ms=9,
            capsize=4,
        )
        x_max = max(x_max, 3.0 * float(pk[:, 0].max()))
    ax.set_xlim(0.0, x_max)
    ax.set(
        xlabel="u(r_i) / r_i",
        ylabel="p_i / E",
        title="hydraulic fracturing: bore pressure vs bore displacement (Fig. 17)",
    )
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _map_pair(out_dir: Path, rows: list[dict], b: float, slab: float, n_bins: int):
    """Crack and pressure figures of seed 1 (or the lowest seed) of b."""
    es = sorted((e for e in rows if e["b"] == b and "peak" in e), key=lambda e: e["seed"] or 0)
    if not es:
        return []
    e = es[0]
    hr = HydrofracRun(e["case"], out_dir / e["dir"], n_bins)
    fr = hr if hr.flow is not None else None
    if fr is None:
        comp = [f for f in rows if f["mode"] == "flow" and f["b"] == b and f["seed"] == e["seed"]]
        if comp:
            fr = HydrofracRun(comp[0]["case"], out_dir / comp[0]["dir"], n_bins)
    plt = _plt()
    made = []
    tag = f"{b:g}".replace(".", "p")
    for kind in ("cracks", "pressure"):
        if kind == "pressure" and fr is None:
            continue
        fig, axes = plt.subplots(1, 3, figsize=(11, 3.6))
        sc = None
        for col, k in enumerate(e["moments"]):
            if kind == "cracks":
                sc = crack_map(axes[col], hr, k, slab) or sc
            else:
                sc = pressure_map(axes[col], fr, hr.time[k], slab, max(hr.p_bore[k], 1.0))
            axes[col].set_title(
                f"p_i = {hr.p_bore[k] / 1e6:.2f} MPa, "
                f"u/r_i = {e['bore_displacement_m'][k] / hr.r_i:.2e}",
                fontsize=9,
            )
        if sc is not None:
            fig.colorbar(
                sc,
                ax=axes.tolist(),
                shrink=0.8,
                label="normal crack opening [um]" if kind == "cracks" else "p / p_i",
            )
        what = "crack openings" if kind == "cracks" else "pore pressure"
        src = "" if kind == "cracks" or fr is hr else " (flow-only companion run)"
        fig.suptitle(f"b = {b:g}, seed {e['seed']}: {what}, mid-height slice{src}", fontsize=10)
        path = out_dir / f"hydrofrac_{kind}_b{tag}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        made.append(path)
    return made


def run_sweep(case: Case | CaseConfig, out_dir: Path, results: list[dict]) -> list[Path]:
    case = as_config(case)
    out_dir = Path(out_dir)
    _, n_bins, _, slab = _post(case)
    rows = _load_variants(out_dir, results)
    if not rows:
        return []
    table = peak_table(rows)
    made = []
    p = out_dir / "hydrofrac_peaks.json"
    p.write_text(
        json.dumps(
            {"table": table, "runs": [{k: v for k, v in e.items() if k != "case"} for e in rows]},
            indent=2,
        )
        + "\n"
    )
    made.append(p)
    p = out_dir / "hydrofrac_peaks.md"
    p.write_text(
        peak_markdown(table)
        + "\n"
        + runs_markdown(rows, lambda e: f"b = {e['b']:g} ({e['mode']}), seed {e.get('seed')}")
    )
    made.append(p)
    f = plot_sweep_curves(rows, out_dir / "hydrofrac_pressure_displacement.png")
    if f:
        made.append(f)
    bs = sorted({e["b"] for e in rows if "peak" in e})
    for b in {bs[0], bs[-1]} if bs else ():
        made += _map_pair(out_dir, rows, b, slab, n_bins)
    return made
