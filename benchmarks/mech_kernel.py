"""Facet-updates per second of the complete explicit step (strains + full law + forces + integration).

Times ``MechSolver.advance_to`` (compiled blocks of ``check_every`` steps, as in a
run) -- half kick and drift, the fused facet kernel with the
complete Cusatis law (``mech_solver.law.facet_update``, not ``elastic_only``), the
race-free scatter of forces and moments, loads, second half kick and energy -- and
prints steps x facets / s for meshes of about 20k, 200k and 2M facets on 1 and 2
threads, next to a STREAM-like triad bandwidth and the bytes one facet update must
move, so the fraction of the bandwidth bound is visible. It also times the
Terzaghi prism of the paper (0.5 x 0.1 x 0.1 m, 10-20 mm aggregates, ~68k facets,
the mesh of ``[mesh]`` in docs/case-mesh.md) in steps/s, the figure that decides
whether the coupled benchmark's ~100k explicit steps fit in minutes.

Meshes: one random LDPM mesh (``mesh_gen.tessellation.mesh_from_nodes``) of ~29k
facets; the bigger sizes replicate it as disjoint blocks with renumbered
particles, which keeps the connectivity and memory access pattern of a real mesh.

States (the law's cost depends on the regime each facet is in):

* ``elastic``: a stretch along x to 0.5 x the tensile limit strain sigma_t / E0
  with 1.5 x as much lateral compression: every facet on the law's elastic fast
  path, as in most of a specimen before its peak;
* ``fracturing``: the same to 1.15 x the limit: about a fifth of the facets
  leave the elastic domain (fracture, friction), as in a specimen near its peak;
* ``heavy``: 2 x the limit: about three quarters of the facets softening, the
  worst case for the law.

The prestrained lattice is released without supports, so it vibrates and more
facets go inelastic during the timed steps: each row prints the share of facets
off the law's elastic fast path at the start and at the end of the timing.
Each figure times at least 30 steps (6e7 facet-updates; 2M facets: 30 steps,
it was 9-10, too few for a figure that repeats) and is the best of ``--reps``
repetitions from the same prestrain; every repetition's rate is printed, with
the process CPU time over the wall time of the best one (below the thread
count when the threads waited for a core: another job on the machine) and
the load average. The last printed line is one JSON object with all figures.

Usage (under the shared lock, it takes a few minutes)::

    flock /tmp/mldpm-heavy.lock python benchmarks/mech_kernel.py \
        [--sizes 20000,200000,2000000] [--states elastic,fracturing,heavy] [--schemes chunks] \
        [--steps N] [--reps R]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from types import SimpleNamespace

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")  # as mldpm-mech (mech_solver/cli.py)
sys.path[:0] = [
    os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", d) for d in ("", "tests")
]

import numba  # noqa: E402
import numpy as np  # noqa: E402
from numba import njit, prange  # noqa: E402
from reference.cases import prism_mesh_toml  # noqa: E402

from mech_solver.facet_forces import N_GEOM  # noqa: E402
from mech_solver.law import N_HISTORY  # noqa: E402
from mech_solver.law.kernel import H_EN_MAX, H_EN_MIN, H_ET2_MAX  # noqa: E402
from mech_solver.law.params import P_ALPHA, P_EPS_C0, P_EPS_LB2  # noqa: E402
from mech_solver.solver import MechSolver  # noqa: E402
from mesh_gen.tessellation import mesh_from_nodes  # noqa: E402
from mldpm_case import Case  # noqa: E402

E0 = 4.648e10
SIGMA_T = 4.648e6
CASE = f"""
[mech.material]
rho_s = 2460.0
E0 = {E0}
alpha = 0.5455
sigma_t = {SIGMA_T}
l_t = 0.2
r_st = 4.1
[mech.time]
safety_factor = 0.8
[mech.output]
facets = false
xdmf = false
[mech]
scatter = "{{scatter}}"
"""

TERZAGHI_MESH = prism_mesh_toml(
    (0.5, 0.1, 0.1), seed=1, d_min=0.010, d_max=0.020, volume_fraction=0.56, n_F=0.5
)

#: stretch along x as a multiple of the tensile limit strain sigma_t / E0
STATES = {"elastic": 0.5, "fracturing": 1.15, "heavy": 2.0}


def base_mesh(n_inner: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    L = 0.1 * (n_inner / 250.0) ** (1.0 / 3.0)
    g = np.linspace(0.0, L, 6)
    X, Y, Z = np.meshgrid(g, g, g, indexing="ij")
    b = np.c_[X.ravel(), Y.ravel(), Z.ravel()]
    b = b[(np.isclose(b, 0) | np.isclose(b, L)).any(axis=1)]
    inner = rng.uniform(0.03 * L, 0.97 * L, (n_inner, 3))
    coords = np.r_[b, inner]
    diam = np.r_[np.zeros(len(b)), np.full(n_inner, 0.6 * L / n_inner ** (1 / 3))]
    return mesh_from_nodes(coords, diam)


def replicate(m, copies: int):
    """Disjoint copies of mesh m side by side (duck-typed Mesh for MechSolver)."""
    p, t, f = m.particles, m.tets, m.facets
    npart = p.n
    span = p.coords.max(axis=0) - p.coords.min(axis=0)
    shift = np.arange(copies)[:, None] * np.array([1.1 * span[0], 0.0, 0.0])

    def rep(a):
        return np.ascontiguousarray(np.concatenate([a] * copies))

    coords = np.concatenate([p.coords + s for s in shift])
    offs = np.arange(copies) * npart
    particles = SimpleNamespace(
        coords=coords,
        n=npart * copies,
        diameter=rep(p.diameter),
        cell_volume=rep(p.cell_volume),
        cell_second_moment=rep(p.cell_second_moment),
        cell_centroid_offset=rep(p.cell_centroid_offset),
    )
    tets = SimpleNamespace(
        nodes=np.concatenate([t.nodes + o for o in offs]), n=t.n * copies, volume=rep(t.volume)
    )
    centroid = np.concatenate([f.centroid + s for s in shift])
    facets = SimpleNamespace(
        particles=np.concatenate([f.particles + o for o in offs]),
        tet=np.arange(f.n * copies) // 12,
        centroid=centroid,
        normal=rep(f.normal),
        m=rep(f.m),
        l=rep(f.l),
        projected_area=rep(f.projected_area),
        edge_length=rep(f.edge_length),
        n=f.n * copies,
    )
    return SimpleNamespace(
        particles=particles,
        tets=tets,
        facets=facets,
        node_sets={},
        face_sets={},
        flow=SimpleNamespace(n_elements=0),
        fingerprint="benchmark",
        boundary_faces=None,
    )


@njit(parallel=True, cache=True)
def _triad(a, b, c, s):
    for i in prange(a.shape[0]):
        a[i] = b[i] + s * c[i]


def triad_bandwidth(n: int = 20_000_000, reps: int = 5) -> float:
    """STREAM triad a = b + s c on all threads: bytes/s counting 3 x 8 bytes per element."""
    a = np.zeros(n)
    b = np.ones(n)
    c = np.ones(n)
    _triad(a, b, c, 3.0)
    best = np.inf
    for _ in range(reps):
        t0 = time.perf_counter()
        _triad(a, b, c, 3.0)
        best = min(best, time.perf_counter() - t0)
    return 24.0 * n / best


def bytes_per_facet_update(scatter: str) -> float:
    """Compulsory memory traffic of one facet update [B].

    Geometry row N_GEOM x 8, local edge code 1, history read + write 2 x N_HISTORY x 8,
    tet nodes and shape gradients (4 x 8 + 12 x 8) / 12 per facet; "csr" adds the
    particle ids 2 x 8, the per-facet force written and read back (2 x 24), the
    centroid re-read (24) and the CSR entries (2 x 8). Particle motion, coordinates
    and force slabs are ~1/60 of the facet data and cache-resident: not counted.
    """
    b = N_GEOM * 8 + 1 + 2 * N_HISTORY * 8 + (4 * 8 + 12 * 8) / 12.0
    if scatter == "csr":
        b += 16 + 2 * 24 + 24 + 16
    return b


def prestrain(solver, stretch: float):
    """Stretch x to ``stretch`` x sigma_t/E0, compress z by 1.5 x as much, add noise."""
    x = solver.mesh.particles.coords
    u = solver.state.u
    u[:] = 0.0
    e = stretch * SIGMA_T / E0
    rng = np.random.default_rng(1)
    u[:, 0] = e * (x[:, 0] - x[:, 0].mean())
    u[:, 2] = -1.5 * e * (x[:, 2] - x[:, 2].mean())
    u[:, :3] += rng.normal(
        scale=0.002 * e * np.ptp(x[:, 0]) / max(1, len(x)) ** (1 / 3), size=(u.shape[0], 3)
    )


def inelastic_fraction(solver) -> float:
    """Share of facets whose history has left the law's elastic fast path."""
    h, p = solver.history, solver.params
    eps2 = h[:, H_EN_MAX] ** 2 + p[P_ALPHA] * h[:, H_ET2_MAX]
    return float(np.mean((eps2 > p[P_EPS_LB2]) | (h[:, H_EN_MIN] < -p[P_EPS_C0])))


def reset(solver, stretch: float) -> None:
    st = solver.state
    solver.history[:] = 0.0
    for a in (st.v, st.f, st.f_int, st.f_ext, st.reaction):
        a[:] = 0.0
    prestrain(solver, stretch)


def time_steps(solver, threads: int, steps: int, stretch: float, reps: int = 3) -> dict:
    """Best of ``reps`` timings of ``steps`` steps from the prestrained state.

    Also keeps every repetition's rate (their spread says how repeatable the
    figure is), the process CPU time of the best one (on a shared machine
    ``threads x wall - cpu`` is the time the threads waited for a core) and
    the 1-minute load average at the end.
    """
    numba.set_num_threads(threads)
    dt = solver.dt
    best = np.inf
    cpu = np.inf
    nf = solver.mesh.facets.n
    rates = []
    for _ in range(reps):
        reset(solver, stretch)
        solver.step(dt)  # warm-up (compilation is cached)
        start = inelastic_fraction(solver)
        t_end = solver.state.t + steps * dt
        c0 = time.process_time()
        t0 = time.perf_counter()
        solver.advance_to(t_end)  # as in a run: blocks of check_every steps
        wall = time.perf_counter() - t0
        rates.append(steps * nf / wall)
        if wall < best:
            best = wall
            cpu = time.process_time() - c0
    return {
        "facets": nf,
        "particles": solver.mesh.particles.n,
        "threads": threads,
        "steps": steps,
        "seconds": best,
        "facet_updates_per_s": steps * nf / best,
        "rates_per_rep": rates,
        "cpu_seconds": cpu,
        "load_average": os.getloadavg()[0],
        "steps_per_s": steps / best,
        "inelastic_fraction_start": start,
        "inelastic_fraction": inelastic_fraction(solver),
    }


def make_solver(mesh, scatter: str):
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    solver = MechSolver(Case.from_text(CASE.format(scatter=scatter)), mesh, None)
    solver.initialize()
    return solver


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default="20000,200000,2000000")
    ap.add_argument(
        "--steps",
        type=int,
        default=0,
        help="steps per timing (default: 6e7 facet-updates, at least 30 steps)",
    )
    ap.add_argument("--reps", type=int, default=3, help="repetitions per figure (best is kept)")
    ap.add_argument("--schemes", default="chunks")
    ap.add_argument("--states", default="elastic,fracturing,heavy")
    ap.add_argument("--no-terzaghi", action="store_true")
    a = ap.parse_args()
    sizes = [int(s) for s in a.sizes.split(",") if s]
    schemes = a.schemes.split(",")
    states = a.states.split(",")
    threads_all = sorted({1, min(2, numba.config.NUMBA_NUM_THREADS)})
    load = os.getloadavg()[0]
    print(
        f"numba {numba.__version__}, threading layer {numba.config.THREADING_LAYER}, "
        f"{numba.config.NUMBA_NUM_THREADS} threads, OMP_WAIT_POLICY "
        f"{os.environ.get('OMP_WAIT_POLICY')}; load average {load:.2f} at start"
    )
    bw = triad_bandwidth()
    print(f"STREAM-like triad ({threads_all[-1]} threads): {bw / 1e9:.2f} GB/s")
    results = []

    def report(r, scatter, state):
        bpf = bytes_per_facet_update(scatter)
        r.update(
            scatter=scatter,
            state=state,
            bytes_per_facet_update=bpf,
            bandwidth_bound_updates_per_s=bw / bpf,
            fraction_of_bound=r["facet_updates_per_s"] / (bw / bpf),
        )
        results.append(r)
        spread = "/".join(f"{x / 1e6:.1f}" for x in r["rates_per_rep"])
        print(
            f"{r.get('mesh', 'blocks'):9s} {r['facets']:>9d} facets  {scatter:6s} {state:10s} "
            f"{r['threads']} thr: {r['facet_updates_per_s'] / 1e6:7.2f} M facet-updates/s "
            f"{r['steps_per_s']:8.1f} steps/s ({r['steps']} steps, {r['seconds']:.2f} s; "
            f"{bpf:.0f} B/update, {100 * r['fraction_of_bound']:.0f}% of the triad bound; "
            f"{100 * r['inelastic_fraction_start']:.0f}% -> {100 * r['inelastic_fraction']:.0f}% "
            f"facets inelastic; reps {spread}; cpu/wall {r['cpu_seconds'] / r['seconds']:.2f}; "
            f"load {r['load_average']:.1f})",
            flush=True,
        )

    if not a.no_terzaghi:
        from mesh_gen.build import build_mesh

        mesh = build_mesh(Case.from_text(TERZAGHI_MESH))
        steps = a.steps or 400
        for scatter in schemes:
            solver = make_solver(mesh, scatter)
            for state in states:
                for threads in threads_all:
                    r = time_steps(solver, threads, steps, STATES[state], a.reps)
                    r["mesh"] = "terzaghi"
                    r["terzaghi_100k_steps_s"] = 1e5 / r["steps_per_s"]
                    report(r, scatter, state)
    base = base_mesh(300) if sizes else None
    for size in sizes:
        mesh = replicate(base, max(1, round(size / base.facets.n)))
        steps = a.steps or max(30, int(6e7 / mesh.facets.n))
        for scatter in schemes:
            solver = make_solver(mesh, scatter)
            for state in states:
                for threads in threads_all:
                    report(
                        time_steps(solver, threads, steps, STATES[state], a.reps), scatter, state
                    )
            del solver
    speedups = {}
    for r2 in results:
        if r2["threads"] != 2:
            continue
        for r1 in results:
            if (
                r1["threads"] == 1
                and r1["facets"] == r2["facets"]
                and r1["scatter"] == r2["scatter"]
                and r1["state"] == r2["state"]
            ):
                speedups[f"{r2['facets']}_{r2['scatter']}_{r2['state']}"] = (
                    r2["facet_updates_per_s"] / r1["facet_updates_per_s"]
                )
    print(
        json.dumps(
            {
                "benchmark": "mech_kernel",
                "triad_bandwidth_Bps": bw,
                "omp_wait_policy": os.environ.get("OMP_WAIT_POLICY"),
                "load_average_at_start": load,
                "speedup_2_threads": speedups,
                "results": results,
            }
        )
    )


if __name__ == "__main__":
    main()
