"""Micro-benchmark of the LDPM facet law alone (mech_solver.law), facet-updates per second.

Runs the law kernel over flat arrays of facets (default 2M, numba ``prange``)
on 1 thread and on 2 threads, for facet states that exercise each branch of
the law, and for a "specimen" mix:

* ``elastic``     never left the elastic domain (the fast path, Eq. 2),
* ``softening``   tension beyond the peak, loading on the boundary (Eqs. 3-4, full path),
* ``unloading``   damaged in tension, now unloading inside the boundary (bounded shortcut),
* ``compaction``  beyond sigma_c0 in compression (Eq. 6),
* ``friction``    compressed and sheared beyond the cohesion (Eq. 7 / C2011 friction),
* ``specimen``    85 % elastic, 5 % softening, 5 % unloading, 2.5 % compaction,
                  2.5 % friction, shuffled (a fracturing specimen).

Each repetition moves every strain a little along its own direction, so the
history really evolves (loading states keep loading, unloading ones keep
unloading). The rate is the best of ``--reps`` repetitions, by wall clock and,
for robustness on a shared machine, also by process CPU time (1 thread only).
Memory moved per update: strains 24 + e_V 8 + ell 8 + history 2 x 8 N_HISTORY
+ outputs 48 bytes. The last line is one JSON object with all figures.

    OPENBLAS_NUM_THREADS=1 flock /tmp/mldpm-heavy.lock python benchmarks/mech_law.py [--facets N] [--reps R]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

import numba  # noqa: E402
import numpy as np  # noqa: E402

from mech_solver.law import N_HISTORY, MaterialParams, init_history  # noqa: E402
from mech_solver.law.kernel import N_OUT, _update_facets  # noqa: E402

MIXES = ("elastic", "softening", "unloading", "compaction", "friction", "specimen")
SPECIMEN = {
    "elastic": 0.85,
    "softening": 0.05,
    "unloading": 0.05,
    "compaction": 0.025,
    "friction": 0.025,
}


def kind_state(kind: str, n: int, P: MaterialParams, rng) -> tuple[np.ndarray, np.ndarray]:
    """Strains (n, 3) of one regime and their per-repetition increments (n, 3)."""
    e0 = P.sigma_t / P.E0
    ec0 = P.sigma_c0 / P.E0
    s = rng.normal(scale=0.1 * e0, size=(n, 3))
    d = np.zeros((n, 3))
    if kind == "elastic":
        d[:] = rng.normal(scale=1e-3 * e0, size=(n, 3))
    elif kind in ("softening", "unloading"):
        s[:, 0] = np.abs(s[:, 0]) + 3.0 * e0
        d[:, 0] = (1.0 if kind == "softening" else -1.0) * 1e-3 * e0
    elif kind == "compaction":
        s[:, 0] = -np.abs(s[:, 0]) - 2.0 * ec0
        d[:, 0] = -1e-3 * ec0
    elif kind == "friction":
        s[:, 0] = -0.5 * ec0
        s[:, 1] = 1.5 * P.r_st * P.sigma_t / (P.alpha * P.E0)
        d[:, 1] = 1e-3 * e0
    else:
        raise ValueError(kind)
    return s, d


def make_state(mix: str, n: int, P: MaterialParams, seed: int = 0):
    rng = np.random.default_rng(seed)
    if mix == "specimen":
        counts = {k: int(round(f * n)) for k, f in SPECIMEN.items()}
        counts["elastic"] += n - sum(counts.values())
        parts = [kind_state(k, c, P, rng) for k, c in counts.items()]
        strain = np.concatenate([p[0] for p in parts])
        step = np.concatenate([p[1] for p in parts])
        order = rng.permutation(n)
        strain, step = strain[order], step[order]
    else:
        strain, step = kind_state(mix, n, P, rng)
    eV = 3.0 * strain[:, 0]
    ell = rng.uniform(0.05, 0.2, size=n) * P.l_t
    return np.ascontiguousarray(strain), np.ascontiguousarray(step), eV, ell


def time_mix(mix, n, P, p, reps, threads):
    numba.set_num_threads(threads)
    strain, step, eV, ell = make_state(mix, n, P)
    hist = init_history(n, P)
    out = np.empty((n, N_OUT))
    _update_facets(strain, eV, ell, p, hist, out)  # compile / warm up, sets the history
    wall = cpu = np.inf
    for _ in range(reps):
        strain += step
        t0, c0 = time.perf_counter(), time.process_time()
        _update_facets(strain, eV, ell, p, hist, out)
        wall = min(wall, time.perf_counter() - t0)
        cpu = min(cpu, time.process_time() - c0)
    return n / wall, n / cpu


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--facets", type=int, default=2_000_000)
    ap.add_argument("--reps", type=int, default=10)
    ap.add_argument("--mixes", default=",".join(MIXES))
    args = ap.parse_args()
    P = MaterialParams(
        sigma_t=4.0e6,
        l_t=0.12,
        r_st=2.7,
        alpha=0.25,
        E0=4.0e10,
        sigma_c0=3.0e7,
        mu_inf=0.05,
        sigma_N0=6.0e7,
    )
    p = P.to_array()
    bytes_per_update = 24 + 8 + 8 + 2 * 8 * N_HISTORY + 8 * N_OUT
    threads = sorted({1, min(2, numba.config.NUMBA_NUM_THREADS)})
    results = {}
    for mix in args.mixes.split(","):
        results[mix] = {}
        for th in threads:
            wall_rate, cpu_rate = time_mix(mix, args.facets, P, p, args.reps, th)
            results[mix][str(th)] = wall_rate
            if th == 1:
                results[mix]["1_cpu"] = cpu_rate
            print(
                f"{mix:10s} threads={th}: {wall_rate / 1e6:7.1f} M facet-updates/s"
                + (f" (by CPU time {cpu_rate / 1e6:.1f})" if th == 1 else "")
                + f", {wall_rate * bytes_per_update / 1e9:.1f} GB/s moved",
                flush=True,
            )
    print(
        json.dumps(
            {
                "benchmark": "mech_law",
                "facets": args.facets,
                "reps": args.reps,
                "n_history": N_HISTORY,
                "bytes_per_update": bytes_per_update,
                "facet_updates_per_s": results,
            }
        )
    )


if __name__ == "__main__":
    main()
