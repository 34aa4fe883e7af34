"""Strong scaling of the distributed explicit LDPM (issue 15): step time, halo, partition.

    python3 benchmarks/mech_mpi_scaling.py [--ranks 1,2] [--size 0.15,0.15,0.3]
        [--steps 200] [--repeat 3] [--law elastic|fracture] [--json out.json]
    python3 benchmarks/mech_mpi_scaling.py --surface [--size ...] [--parts 2,4,...]

The first form builds (or reuses from the mesh cache) a prism of 6-12 mm
aggregates, runs ``--steps`` explicit steps under ``mpiexec -n N`` for each N
(one numba thread per rank) and, for reference, the serial ``MechSolver`` at
1 and 2 numba threads. Per run: seconds per step (best of ``--repeat``
blocks), M facet-updates/s, the halo's bytes per step and the time a rank
waited for it (the part the interior facets did not hide), the partition
quality (METIS and RCB), one gathered ``write_output`` (rank 0 writes
``mech.h5``) and an MPI ping-pong (latency of 8 B, bandwidth of 4 MB) between
ranks 0 and 1. The load (``uptime``) is printed before each run.

``--law elastic`` is uniaxial compression inside the elastic range (the
complete law on its elastic fast path); ``--law fracture`` a tension run
taken past the peak before the timed steps (softening facets).

The second form (``--surface``) partitions a mesh with METIS into each of
``--parts`` and prints facets, ghosts and redundant tets per part: the
surface-to-volume of the partition that docs/scaling.md extrapolates with.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(REPO), str(REPO / "tests")]
from reference.cases import fixed, mech_bcs_toml, prism_mesh_toml, pulled  # noqa: E402
from test_mech_mpi import CONCRETE  # noqa: E402


def case_text(size, law: str) -> str:
    """The prism of tests/test_mech_mpi.py's ``fracture`` case at ``size`` [m]: compressed
    within the elastic range (``elastic``) or pulled past the peak (``fracture``)."""
    u, rise = (-2e-5 * size[2], 1e-3) if law == "elastic" else (4e-4 * size[2], 2e-3)
    return (
        prism_mesh_toml(size, seed=1, d_min=0.006, d_max=0.012)
        + CONCRETE
        + mech_bcs_toml(fixed("bottom"), pulled("top", "uz", u, rise_time=rise))
        + f"[coupling]\nt_sim = {rise}\nn_sync = 1\n"
    )


def _uptime() -> str:
    return Path("/proc/loadavg").read_text().split(" ")[0]


def worker(args) -> None:
    """Under mpiexec: one distributed run; rank 0 prints a JSON line."""
    import numba
    import numpy as np
    from mpi4py import MPI

    from mech_solver.parallel.cli import load_mesh
    from mech_solver.parallel.partition import partition_particles, partition_quality
    from mech_solver.parallel.solver import DistributedMechSolver
    from mldpm_case import Case

    comm = MPI.COMM_WORLD
    rank, size = comm.Get_rank(), comm.Get_size()
    numba.set_num_threads(1)
    case = Case.from_text(case_text(args.size, args.law), "scaling.toml")
    mesh, _ = load_mesh(comm, case, None)
    res = {
        "ranks": size,
        "facets": mesh.facets.n,
        "tets": mesh.tets.n,
        "particles": mesh.particles.n,
        "law": args.law,
    }
    if rank == 0 and size > 1:
        for method in ("metis", "rcb"):
            w0 = time.perf_counter()
            parts = partition_particles(mesh.particles.coords, mesh.tets.nodes, size, method)
            q = partition_quality(parts, mesh.tets.nodes, mesh.facets.particles)
            q["seconds"] = time.perf_counter() - w0
            res[f"partition_{method}"] = q
    out_dir = Path(args.tmp) / f"out{size}"
    s = DistributedMechSolver(case, mesh, out_dir, comm=comm)
    s.initialize()
    dt = s.dt
    if args.law == "fracture":  # past the peak: a third of the ramp
        n_pre = int(0.35 * 2e-3 / dt)
        s.run_steps(n_pre, dt)
        res["pre_steps"] = n_pre
    else:
        s.run_steps(5, dt)
    best = None
    waits = []
    for _ in range(args.repeat):
        s.halo.wait_seconds = 0.0
        comm.Barrier()
        w0 = time.perf_counter()
        s.run_steps(args.steps, dt)
        comm.Barrier()
        w = (time.perf_counter() - w0) / args.steps
        waits.append(comm.allreduce(s.halo.wait_seconds / args.steps, op=MPI.MAX))
        best = w if best is None else min(best, w)
    res["s_per_step"] = best
    res["halo_wait_per_step_max"] = min(waits)
    res["mfu_per_s"] = mesh.facets.n / best / 1e6
    res["halo_bytes_per_step"] = comm.allgather(s.halo.bytes_per_step)
    res["computed_tets"] = comm.allgather(int(s.layout.tets_g.size))
    res["ghosts"] = comm.allgather(int(s.layout.ghost_g.size))
    comm.Barrier()
    w0 = time.perf_counter()
    s.write_output()
    comm.Barrier()
    res["output_seconds"] = time.perf_counter() - w0
    s.finalize()
    if size >= 2:  # ping-pong rank 0 <-> 1
        for nbytes in (8, 4 << 20):
            buf = np.zeros(nbytes // 8)
            reps = 200 if nbytes == 8 else 20
            comm.Barrier()
            w0 = time.perf_counter()
            for _ in range(reps):
                if rank == 0:
                    comm.Send(buf, dest=1)
                    comm.Recv(buf, source=1)
                elif rank == 1:
                    comm.Recv(buf, source=0)
                    comm.Send(buf, dest=0)
            half = (time.perf_counter() - w0) / reps / 2
            res[f"pingpong_{nbytes}B_s"] = half
    if rank == 0:
        print("RESULT " + json.dumps(res), flush=True)


def serial(args) -> None:
    """One serial MechSolver run at NUMBA_NUM_THREADS threads: s/step."""
    import numba

    from mech_solver.solver import MechSolver
    from mesh_gen.cache import mesh_for_case
    from mldpm_case import Case

    case = Case.from_text(case_text(args.size, args.law), "scaling.toml")
    mesh, _ = mesh_for_case(case)
    s = MechSolver(case, mesh, None)
    s.initialize()
    dt = s.dt
    if args.law == "fracture":
        s.run_steps(int(0.35 * 2e-3 / dt), dt)
    else:
        s.run_steps(5, dt)
    best = None
    for _ in range(args.repeat):
        w0 = time.perf_counter()
        s.run_steps(args.steps, dt)
        w = (time.perf_counter() - w0) / args.steps
        best = w if best is None else min(best, w)
    print(
        "RESULT "
        + json.dumps(
            {
                "serial_threads": numba.get_num_threads(),
                "s_per_step": best,
                "facets": mesh.facets.n,
                "mfu_per_s": mesh.facets.n / best / 1e6,
            }
        ),
        flush=True,
    )


def surface(args) -> None:
    """Ghosts and redundant tets of METIS partitions of one mesh into each of --parts."""
    from mech_solver.parallel.partition import partition_particles, partition_quality
    from mesh_gen.cache import mesh_for_case
    from mldpm_case import Case

    case = Case.from_text(
        case_text(args.size, "elastic")
        .replace("d_min = 0.006", f"d_min = {args.d_min}")
        .replace("d_max = 0.012", f"d_max = {2 * args.d_min}"),
        "surface.toml",
    )
    w0 = time.perf_counter()
    mesh, _ = mesh_for_case(case)
    print(
        f"mesh {mesh.particles.n} particles, {mesh.tets.n} tets, {mesh.facets.n} facets "
        f"({time.perf_counter() - w0:.1f} s)",
        flush=True,
    )
    for n in args.parts:
        w0 = time.perf_counter()
        parts = partition_particles(mesh.particles.coords, mesh.tets.nodes, n, "metis")
        q = partition_quality(parts, mesh.tets.nodes, mesh.facets.particles)
        q.pop("owned_particles")
        comp = q.pop("computed_tets")
        gh = q.pop("ghosts")
        nb = q.pop("neighbours")
        q.update(
            seconds=time.perf_counter() - w0,
            tets_per_part=mesh.tets.n / n,
            ghosts_mean=sum(gh) / n,
            ghosts_max=max(gh),
            computed_max=max(comp),
            computed_mean=sum(comp) / n,
            neighbours_mean=sum(nb) / n,
            neighbours_max=max(nb),
        )
        print("RESULT " + json.dumps(q), flush=True)


def model(args) -> None:
    """The scaling model of docs/scaling.md, fitted to the --surface lines in ``args.model``.

    T(P) = t_f 12 n (1 + rho(n)) imb + t_o + max(0, m a + 48 g(n) / beta - t_f 12 n_int)
    with n = N_tets / P tets per rank, rho(n) = c_r n^-k_r redundant tets per owned tet,
    g(n) = c_g n^k_g ghosts, m neighbours (messages), imb = max / mean computed tets,
    n_int = n (1 - rho(n)) interior tets (the work that hides the exchange).
    """
    import numpy as np

    rows = [
        json.loads(ln[7:])
        for ln in Path(args.model).read_text().splitlines()
        if ln.startswith("RESULT ")
    ]
    # imbalance (max / mean computed tets) interpolated in log n over every partition
    n_all = np.array([r["tets_per_part"] for r in rows])[::-1]
    imb_all = np.array([r["computed_max"] / r["computed_mean"] for r in rows])[::-1]
    rows = [r for r in rows if r["n_parts"] >= 16]  # 3-D parts, not slabs
    n = np.array([r["tets_per_part"] for r in rows])
    rho = np.array([r["computed_mean"] / r["tets_per_part"] - 1.0 for r in rows])
    g = np.array([r["ghosts_mean"] for r in rows])
    kr, cr = np.polyfit(np.log(n), np.log(rho), 1)
    kg, cg = np.polyfit(np.log(n), np.log(g), 1)
    m = max(r["neighbours_mean"] for r in rows)
    print(
        f"fit over {len(rows)} partitions ({n.min():.0f}..{n.max():.0f} tets per part): "
        f"rho(n) = {np.exp(cr):.3g} n^{kr:.3f}, g(n) = {np.exp(cg):.3g} n^{kg:.3f}, "
        f"imbalance {imb_all.min():.3f}..{imb_all.max():.3f}, neighbours {m:.1f}"
    )
    tf, to, a, beta = args.t_facet, args.t_step, args.latency, args.bandwidth

    def step(n_t):
        r = np.exp(cr) * n_t**kr
        imb = float(np.interp(np.log(n_t), np.log(n_all), imb_all))
        comm = m * a + 48.0 * np.exp(cg) * n_t**kg / beta
        work = tf * 12.0 * n_t * (1.0 + r) * imb
        hidden = tf * 12.0 * n_t * max(0.0, 1.0 - r)
        return work + to + max(0.0, comm - hidden), work, comm, r

    n_tets = args.facets / 12.0
    t1 = tf * args.facets + to
    print(
        f"strong scaling, {args.facets:.3g} facets; t_f = {tf * 1e9:.0f} ns, t_o = "
        f"{to * 1e6:.0f} us, latency {a * 1e6:.2f} us, {beta / 1e9:.2f} GB/s per rank; "
        f"T(1) = {t1 * 1e3:.1f} ms/step"
    )
    print("   P  tets/rank  rho   comm_us  T_ms   speedup  efficiency  h/1e5 steps")
    for P in (1, 2, 8, 32, 128, 256, 512, 1024):
        if P == 1:
            T, c, r = t1, 0.0, 0.0
        else:
            T, _, c, r = step(n_tets / P)
        print(
            f"{P:5d} {n_tets / P:9.0f} {r:5.2f} {c * 1e6:8.1f} {T * 1e3:7.3f} {t1 / T:8.1f} "
            f"{t1 / T / P:10.2f} {T * 1e5 / 3600:8.2f}"
        )
    print("weak scaling (tets per rank fixed): efficiency T(1 rank) / T(P ranks)")
    for n_t in (1000, 5000, 20000):
        T, _, c, r = step(float(n_t))
        t1w = tf * 12.0 * n_t + to
        print(
            f"  {n_t:6d} tets/rank ({12 * n_t} facets): T = {T * 1e3:.3f} ms, rho {r:.2f}, "
            f"comm {c * 1e6:.1f} us, efficiency {t1w / T:.2f} at any P >= 16 "
            f"(1024 ranks: {1024 * 12 * n_t / 1e6:.0f} M facets)"
        )


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--ranks", default="1,2")
    ap.add_argument("--size", default="0.15,0.15,0.3")
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--law", default="elastic", choices=["elastic", "fracture"])
    ap.add_argument("--json", default=None)
    ap.add_argument("--no-serial", action="store_true")
    ap.add_argument("--surface", action="store_true")
    ap.add_argument("--parts", default="2,4,8,16,32,64")
    ap.add_argument("--d-min", type=float, default=0.006)
    ap.add_argument(
        "--model",
        default=None,
        help="fit docs/scaling.md's model to this --surface output and print the predictions",
    )
    ap.add_argument("--facets", type=float, default=5e6)
    ap.add_argument("--t-facet", type=float, default=120e-9, help="compute per facet [s]")
    ap.add_argument("--t-step", type=float, default=2e-4, help="fixed cost per step [s]")
    ap.add_argument("--latency", type=float, default=1.5e-6, help="per message [s]")
    ap.add_argument("--bandwidth", type=float, default=0.2e9, help="per rank [B/s]")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--serial", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--tmp", default="/tmp/mech_mpi_scaling")
    args = ap.parse_args()
    args.size = [float(x) for x in args.size.split(",")]
    args.parts = [int(x) for x in args.parts.split(",")]
    if args.worker:
        return worker(args)
    if args.serial:
        return serial(args)
    if args.surface:
        return surface(args)
    if args.model:
        return model(args)
    from mech_solver.parallel.cli import mpiexec_command

    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", PYTHONPATH=str(REPO))
    base = [
        "--size",
        ",".join(map(str, args.size)),
        "--steps",
        str(args.steps),
        "--repeat",
        str(args.repeat),
        "--law",
        args.law,
        "--tmp",
        args.tmp,
    ]
    results = []
    runs = [("mpi", int(n)) for n in args.ranks.split(",")]
    if not args.no_serial:
        runs += [("serial", 1), ("serial", 2)]
    for kind, n in runs:
        if kind == "mpi":
            cmd = mpiexec_command(n, "x")[:3] + [sys.executable, __file__, "--worker", *base]
            e = dict(env, NUMBA_NUM_THREADS="1")
        else:
            cmd = [sys.executable, __file__, "--serial", *base]
            e = dict(env, NUMBA_NUM_THREADS=str(n))
        load = _uptime()
        r = subprocess.run(cmd, env=e, capture_output=True, text=True, timeout=3600)
        lines = [ln for ln in r.stdout.splitlines() if ln.startswith("RESULT ")]
        if r.returncode != 0 or not lines:
            print(r.stdout[-2000:], r.stderr[-4000:])
            raise SystemExit(f"{kind} {n} failed")
        res = json.loads(lines[-1][7:])
        res.update(kind=kind, n=n, load_before=load, load_after=_uptime())
        results.append(res)
        print(json.dumps(res), flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
