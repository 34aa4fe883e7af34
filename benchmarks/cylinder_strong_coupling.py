"""Strong coupling on the hollow cylinder: implicit vs the paper's explicit Jacobi.

``--benchmark cylinder`` (default): the b = 1, nu = 0.2 variant of
``cases/hollow_cylinder.toml`` (coupling gain ``b^2 M_b / H`` = 1.99, the
strongest of the family) with a *transient* ``k_time``: the run spans
``--span`` (default 0.1 .. 10) consolidation times of the wall,
``t_c = r_o^2 / c`` with

    c = (kappa_0 / mu_f) / S,   S = 1/M_b + b^2 / H,   H = K + 4G/3

(``H`` the drained constrained modulus of the macroscopic E, nu of the LDPM,
``coupler_cli.analytical.PoroelasticConstants.consolidation_coefficient``),
``k_time = span_hi t_c / t_sim``, and ``--n-output`` output times spaced
geometrically from ``span_lo t_c`` to ``span_hi t_c`` (physical time). The bore
loads rise over ``--rise`` (mech time), before the first output.

``--benchmark hydrofrac``: the b = 1 variant of ``cases/hydrofrac.toml``, the
shipped ramp rate stopped at ``--p-end`` (t_sim, loads, n_sync, n_output scaled).

Each ``--schemes`` entry (``jacobi``, ``implicit`` = IQN-ILS, ``implicit-fs``,
``implicit-aitken``, ``implicit-aitken-fs``, ``implicit-constant``, ``gs-fs``,
``jacobi-fs``) is run through ``mldpm-run``, one at a time; printed per run:
status, min and max over every output and tet of the pore pressure over the
bore pressure of that output (hydrofrac: outputs before the failure output, and
after it), the final state's errors of the case's ``[post]`` (``errors.json``),
the coupling iterations per window (``summary.json``) and the wall time.

    python3 benchmarks/cylinder_strong_coupling.py --mesh ci --schemes jacobi,implicit
    python3 benchmarks/cylinder_strong_coupling.py --benchmark hydrofrac --mesh ci

``--mesh ci``: 30-60 mm aggregates (about 1,800 particles), ``case``: the
shipped 20-40 mm. ``--json FILE`` writes the rows; the last line printed is one
JSON object with all rows.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import h5py
import numpy as np
import tomllib

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from coupler_cli import analytical as an  # noqa: E402
from coupler_cli.cli import sweep_variants  # noqa: E402
from ipc.schedule import IMPLICIT_KEYS  # noqa: E402
from mldpm_case import Case  # noqa: E402
from mldpm_case import writer as tomlwrite  # noqa: E402

#: [coupling] keys of each scheme entry
SCHEMES = {
    "jacobi": {"scheme": "jacobi"},
    "jacobi-fs": {"scheme": "jacobi", "stabilization": "fixed-stress"},
    "gs-fs": {"scheme": "gauss-seidel", "stabilization": "fixed-stress"},
    "implicit": {"scheme": "implicit", "acceleration": "iqn-ils"},
    "implicit-fs": {
        "scheme": "implicit",
        "acceleration": "iqn-ils",
        "stabilization": "fixed-stress",
    },
    "implicit-aitken": {"scheme": "implicit", "acceleration": "aitken"},
    "implicit-aitken-fs": {
        "scheme": "implicit",
        "acceleration": "aitken",
        "stabilization": "fixed-stress",
    },
    "implicit-constant": {"scheme": "implicit", "acceleration": "constant"},
    # cylinder: the shipped steady timing (k_time = 1e11, Jacobi) on the same mesh, the
    # reference the steady targets of docs/verification/cylinder.md were measured with
    "steady": {},
}
MESHES = {"ci": (0.030, 0.060), "case": None}


def variant(name: str, **values) -> dict:
    """The data of the ``[sweep]`` variant of ``cases/<name>.toml`` with these values
    (floats compared to 1e-9)."""
    for vals, vcase in sweep_variants(Case.load(REPO / "cases" / f"{name}.toml")):
        if all(
            math.isclose(vals[k], v, rel_tol=1e-9, abs_tol=1e-12)
            if isinstance(v, float)
            else vals[k] == v
            for k, v in values.items()
        ):
            return vcase.data
    raise SystemExit(f"{name}: no [sweep] variant with {values}")


def constants(data: dict) -> an.PoroelasticConstants:
    m, f = data["mech"]["material"], data["flow"]["material"]
    return an.PoroelasticConstants.from_ldpm(
        m["E0"], m["alpha"], data["biot"]["b"], f["M_b"], f["kappa_0"], f["mu_f"]
    )


def consolidation_time(data: dict) -> tuple[float, float]:
    """(c [m^2/s], t_c = r_o^2 / c [s])."""
    c = constants(data).consolidation_coefficient
    return c, data["mesh"]["outer_radius"] ** 2 / c


def _set_scheme(data: dict, scheme: str, extra: dict) -> None:
    cp = data["coupling"]
    # the entry replaces the case's own scheme and window settings
    for k in ("scheme", "stabilization", *IMPLICIT_KEYS):
        cp.pop(k, None)
    cp.update(SCHEMES[scheme])
    cp.update(extra)


def _bore(data: dict) -> tuple[dict, dict]:
    ld = next(x for x in data["mech"]["load"] if x["set"] == "inner")
    bc = next(x for x in data["flow"]["bc"] if x["set"] == "inner")
    return ld, bc


def cylinder_case(a, scheme: str) -> tuple[dict, dict]:
    """The transient b = 1, nu = 0.2 cylinder; (case data, timing info)."""
    data = variant(
        "hollow_cylinder",
        **{"biot.b": 1.0, "mech.material.alpha": an.alpha_from_poisson(0.2), "mesh.seed": a.seed},
    )
    if MESHES[a.mesh]:
        data["mesh"]["aggregates"].update(d_min=MESHES[a.mesh][0], d_max=MESHES[a.mesh][1])
    c, t_c = consolidation_time(data)
    if scheme == "steady":
        data["case"]["name"] = "cyl_strong_steady"
        cp = data["coupling"]
        return data, {
            "c_m2_s": c,
            "t_c_s": t_c,
            "k_time": cp["k_time"],
            "t_sim": cp["t_sim"],
            "window_over_t_c": cp["t_sim"] / cp["n_sync"] * cp["k_time"] / t_c,
        }
    lo, hi = a.span
    k_time = hi * t_c / a.t_sim
    out_flow = np.geomspace(lo, hi, a.n_output) * t_c
    out_mech = out_flow / k_time
    out_mech[-1] = a.t_sim
    if a.rise > out_mech[0] * (1 + 1e-9):
        raise SystemExit(f"--rise {a.rise:g} s ends after the first output ({out_mech[0]:g} s)")
    ld, bc = _bore(data)
    ld["rise_time"] = a.rise
    bc["rise_time"] = a.rise * k_time
    sync = np.linspace(0.0, a.t_sim, a.n_sync + 1)[1:]
    cp = data["coupling"]
    cp.pop("n_sync", None)
    cp.pop("n_output", None)
    cp.update(
        t_sim=a.t_sim,
        k_time=k_time,
        sync_times=[float(t) for t in sync],
        output_times=[float(t) for t in out_mech],
    )
    _set_scheme(data, scheme, a.extra)
    data["case"]["name"] = f"cyl_strong_{scheme}"
    info = {
        "c_m2_s": c,
        "t_c_s": t_c,
        "k_time": k_time,
        "t_sim": a.t_sim,
        "output_flow_times_over_t_c": (out_mech * k_time / t_c).tolist(),
        "rise_over_t_c": a.rise * k_time / t_c,
        "coupling_gain_b2Mb_over_H": constants(data).b ** 2
        * constants(data).M_b
        / constants(data).oedometric_modulus,
        "window_over_t_c": a.t_sim / a.n_sync * k_time / t_c,
    }
    return data, info


def hydrofrac_case(a, scheme: str) -> tuple[dict, dict]:
    """hydrofrac b (default 1), the shipped ramp rate stopped at ``--p-end``."""
    data = variant("hydrofrac", **{"biot.b": a.b, "mesh.seed": a.seed})
    if MESHES[a.mesh]:
        data["mesh"]["aggregates"].update(d_min=MESHES[a.mesh][0], d_max=MESHES[a.mesh][1])
    ld, bc = _bore(data)
    f = a.p_end / ld["value"]
    cp = data["coupling"]
    cp.update(
        t_sim=cp["t_sim"] * f,
        n_sync=round(cp["n_sync"] * f * a.sync_factor),
        n_output=round(cp["n_output"] * f),
    )
    ld.update(value=a.p_end, rise_time=ld["rise_time"] * f)
    bc.update(value=a.p_end, rise_time=bc["rise_time"] * f)
    if data["case"]["mode"] == "two-way":
        _set_scheme(data, scheme, a.extra)
    data["case"]["name"] = f"hf_strong_{scheme}"
    c, t_c = consolidation_time(data)
    info = {
        "c_m2_s": c,
        "t_c_s": t_c,
        "k_time": cp["k_time"],
        "t_sim": cp["t_sim"],
        "run_over_t_c": cp["t_sim"] * cp["k_time"] / t_c,
        "n_sync": cp["n_sync"],
    }
    return data, info


def _tet_pressure(out: Path) -> tuple[np.ndarray, np.ndarray]:
    """(mech output times, (n_out, n_tets) tet pore pressures) of flow.h5."""
    with h5py.File(out / "flow.h5", "r") as h:
        # nodes: the tets, then one per boundary face (docs/flow-solver.md)
        n_tets = h["lattice/node_coords"].shape[0] - int(np.max(h["lattice/boundary_face"])) - 1
        return h["frames/time"][...], h["frames/pressure"][:, :n_tets]


def run_one(tmp: Path, a, scheme: str) -> dict:
    make = cylinder_case if a.benchmark == "cylinder" else hydrofrac_case
    data, info = make(a, scheme)
    name = data["case"]["name"]
    case = tmp / f"{name}.toml"
    case.write_text(tomlwrite.dumps(data))
    out = tmp / name
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    env.setdefault("MLDPM_CACHE", str(tmp / "cache"))
    t0 = time.monotonic()
    proc = subprocess.run(
        [sys.executable, "-m", "coupler_cli", str(case), "--out", str(out)],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=a.timeout,
    )
    row = {
        "benchmark": a.benchmark,
        "scheme": scheme,
        "mesh": a.mesh,
        "seed": a.seed,
        "exit_code": proc.returncode,
        "wall": time.monotonic() - t0,
        "dir": str(out),
        **info,
    }
    summ = out / "summary.json"
    if summ.exists():
        s = json.loads(summ.read_text())
        row["status"] = s.get("status")
        procs = s.get("processes", {})
        row["coupling"] = procs.get("flow", {}).get("coupling") or {}
        row["wall_solvers"] = s.get("wall")
        row["wait_share"] = s.get("wait_share") or {}
        row["checkpoints"] = {
            r: procs.get(r, {}).get("checkpoints") or {} for r in ("mech", "flow")
        }
        if s.get("error"):
            row["error"] = s["error"]
    if proc.returncode != 0:
        row["stderr_tail"] = proc.stderr[-1500:]
    if (out / "flow.h5").exists():
        t, p = _tet_pressure(out)
        ld, bc = _bore(data)
        hist = np.clip(t / ld["rise_time"], 0.0, 1.0)
        p_bore = bc["value"] * hist
        row["outputs"] = int(t.size)
        row["bore_pressure_Pa"] = p_bore.tolist()
        with np.errstate(invalid="ignore", divide="ignore"):
            frac = p / p_bore[:, None]
        row["p_min_over_bore"] = np.nanmin(frac, axis=1).tolist()
        row["p_max_over_bore"] = np.nanmax(frac, axis=1).tolist()
        row["p_nonfinite"] = int(np.sum(~np.isfinite(p)))
    err = out / "errors.json"
    if err.exists():
        e = json.loads(err.read_text())
        if a.benchmark == "cylinder":
            row["p_err"] = e.get("pressure", {}).get("max_abs_error_over_p_i")
            d = e.get("displacement", {})
            row["u_inner_half"] = d.get("inner_half_max_abs_rel")
            row["u_wall"] = d.get("wall_max_abs_rel")
            row["u_change_last"] = d.get("change_from_previous_output_rel")
            row["final_flow_time_over_t_c"] = e.get("time_s", float("nan")) / info["t_c_s"]
        else:
            row["peak"] = e.get("peak")
    return row


def _fmt(x, f="{:.4f}"):
    return "-" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f.format(x)


def print_cost(r: dict) -> None:
    """Waiting shares and restart-checkpoint cost of a run (summary.json)."""
    w = r.get("wait_share") or {}
    if not w:
        return
    parts = []
    for role in ("mech", "flow"):
        c = (r.get("checkpoints") or {}).get(role) or {}
        parts.append(
            f"{role}: wait {100 * w.get(role, float('nan')):.1f} %, checkpoints "
            f"{c.get('count', 0)} x in {c.get('seconds', 0.0):.3f} s, "
            f"{c.get('bytes_each', 0) / 1e6:.2f} MB each"
        )
    print("   " + "; ".join(parts), flush=True)


def print_row(r: dict) -> None:
    cp = r.get("coupling", {})
    it = f"{cp['iterations_mean']:.2f}/{cp['iterations_max']}" if cp.get("iterations_mean") else "-"
    lo, hi = r.get("p_min_over_bore"), r.get("p_max_over_bore")
    if r["benchmark"] == "cylinder":
        rng = f"{100 * min(lo):+.2f}..{100 * max(hi):.2f}" if lo else "-"
        print(
            f"{r['scheme']:18s} {r.get('status', '?'):8s} {r.get('outputs', 0):3d} {rng:>18s} "
            f"{_fmt(r.get('p_err'), '{:.2%}'):>7s} {_fmt(r.get('u_inner_half'), '{:.2%}'):>7s} "
            f"{_fmt(r.get('u_wall'), '{:.2%}'):>7s} {it:>9s} {r['wall']:7.1f}",
            flush=True,
        )
    else:
        pk = r.get("peak") or {}
        pf = pk.get("pressure_Pa")
        pb = np.asarray(r.get("bore_pressure_Pa") or [])
        before = pb < pf - 1.0 if pf is not None else np.ones(pb.size, bool)
        before &= pb > 0
        lo, hi = np.asarray(lo or []), np.asarray(hi or [])
        b = f"{100 * lo[before].min():+.2f}..{100 * hi[before].max():.2f}" if before.any() else "-"
        after = ~before & (pb > 0)
        af = (
            f"{100 * lo[after].min():+.1f}..{100 * hi[after].max():.1f}"
            if after.any() and lo.size
            else "-"
        )
        print(
            f"{r['scheme']:18s} {r.get('status', '?'):8s} {len(pb):3d} {b:>17s} {af:>17s} "
            f"{_fmt(pf and pf / 1e6, '{:.2f}'):>6s} {str(pk.get('ran_away', '-')):>5s} "
            f"{it:>9s} {r['wall']:7.1f}",
            flush=True,
        )


def options(argv=None) -> argparse.Namespace:
    """The parsed command line (``options([])``: the defaults), with ``extra`` the
    ``--set`` keys as a dict."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--benchmark", default="cylinder", choices=("cylinder", "hydrofrac"))
    ap.add_argument("--mesh", default="ci", choices=tuple(MESHES))
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--schemes", default="jacobi,implicit,implicit-fs,implicit-aitken")
    ap.add_argument("--t-sim", type=float, default=4.0e-3, help="cylinder: t_sim [s, mech]")
    ap.add_argument(
        "--span",
        type=float,
        nargs=2,
        default=(0.1, 10.0),
        help="cylinder: first and last output in consolidation times",
    )
    ap.add_argument("--n-output", type=int, default=9, help="cylinder: outputs")
    ap.add_argument("--n-sync", type=int, default=40, help="cylinder: equal windows")
    ap.add_argument(
        "--rise", type=float, default=4.0e-5, help="cylinder: rise time of the bore loads [s, mech]"
    )
    ap.add_argument("--b", type=float, default=1.0, help="hydrofrac: Biot coefficient")
    ap.add_argument("--p-end", type=float, default=12.0e6, help="hydrofrac: last bore pressure")
    ap.add_argument(
        "--sync-factor", type=float, default=1.0, help="hydrofrac: multiply the case's n_sync"
    )
    ap.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="extra [coupling] key (TOML value), e.g. tol=1e-4",
    )
    ap.add_argument("--timeout", type=float, default=1800.0)
    ap.add_argument("--keep", help="run in this folder and keep the results")
    ap.add_argument("--per-output", action="store_true", help="print min..max per output")
    ap.add_argument("--json")
    a = ap.parse_args(argv)
    a.extra = {k: v for s in a.set for k, v in tomllib.loads(s).items()}
    return a


def main(argv=None) -> int:
    a = options(argv)
    for s in a.schemes.split(","):
        if s not in SCHEMES:
            raise SystemExit(f"unknown scheme {s!r}; one of {', '.join(SCHEMES)}")
    rows = []
    with tempfile.TemporaryDirectory() as td:
        tmp = Path(a.keep or td)
        tmp.mkdir(parents=True, exist_ok=True)
        make = cylinder_case if a.benchmark == "cylinder" else hydrofrac_case
        _, info = make(a, a.schemes.split(",")[0])
        print(
            " ".join(
                f"{k} = {v:.4g}" if isinstance(v, float) else f"{k} = {v}"
                for k, v in info.items()
                if not isinstance(v, list)
            )
        )
        if "output_flow_times_over_t_c" in info:
            print(
                "outputs / t_c: " + " ".join(f"{x:.3g}" for x in info["output_flow_times_over_t_c"])
            )
        if a.benchmark == "cylinder":
            print(
                f"{'scheme':18s} {'status':8s} {'out':>3s} {'p/p_i min..max %':>18s} "
                f"{'p err':>7s} {'u inner':>7s} {'u wall':>7s} {'it mean/max':>9s} {'wall':>7s}"
            )
        else:
            print(
                f"{'scheme':18s} {'status':8s} {'out':>3s} {'before fail %':>17s} "
                f"{'after fail %':>17s} {'p_f':>6s} {'ran':>5s} {'it mean/max':>9s} "
                f"{'wall':>7s}"
            )
        for scheme in a.schemes.split(","):
            r = run_one(tmp, a, scheme)
            rows.append(r)
            print_row(r)
            print_cost(r)
            if a.per_output and r.get("p_min_over_bore"):
                print(
                    "   per output, p/p_i min..max %: "
                    + ", ".join(
                        f"{100 * x:+.2f}..{100 * y:.2f}"
                        for x, y in zip(r["p_min_over_bore"], r["p_max_over_bore"], strict=True)
                    ),
                    flush=True,
                )
            if r["exit_code"] != 0:
                print(
                    "   "
                    + r.get("error", "")
                    + " | "
                    + r.get("stderr_tail", "")[-600:].replace("\n", "\n   "),
                    flush=True,
                )
    if a.json:
        Path(a.json).write_text(json.dumps(rows, indent=1))
    print(json.dumps(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
