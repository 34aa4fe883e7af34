"""Independent check of the Terzaghi references used by the benchmark (both modes, ramp load).

Solves ``S p_t = (kappa_0/mu_f) p_zz + (b/H) t*'(t)`` (mode 1, p = 0 on the top) and
``S p_t = (kappa_0/mu_f) p_zz`` with ``p(0, t) = p* r(t)`` (mode 2) by Crank-Nicolson
on 400 cells, integrates ``u(z) = -int_z^L (b p + sigma_zz)/H dz'`` and prints the
largest difference from :mod:`coupler_cli.analytical` at the five output times of
``cases/terzaghi_mode*.toml`` (Table 1, ramp over 1.728e4 s). Measured: pressure
<= 1.4e-6 p*, displacement <= 3e-7 of the top value (docs/verification/terzaghi.md).

    python benchmarks/terzaghi_fd_check.py
"""

from __future__ import annotations

import sys
from pathlib import Path

# run as a script: the repository, not this folder (benchmarks/mesh_gen.py), on the path
sys.path[:] = [q for q in sys.path if Path(q or ".").resolve() != Path(__file__).resolve().parent]
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from coupler_cli.analytical import PoroelasticConstants, terzaghi_displacement, terzaghi_pressure  # noqa: E402

c = PoroelasticConstants.from_ldpm(2.15e10, 0.3, 0.5, 6.1728e10, 1.97e-20, 8.9e-4)
L, N, LOAD, T_R, T = 0.5, 400, 1.0e6, 17280.0, 8.64e5
z = np.linspace(0.0, L, N + 1)
dz = z[1] - z[0]
H, b, S, mob = c.oedometric_modulus, c.b, c.uniaxial_storage, c.mobility


def ramp(t: float) -> float:
    return min(t / T_R, 1.0)


def solve(mode: int, dt: float = 200.0) -> dict[float, np.ndarray]:
    A = np.zeros((N + 1, N + 1))
    for i in range(1, N):
        A[i, i - 1] = A[i, i + 1] = mob / dz**2
        A[i, i] = -2.0 * mob / dz**2
    A[N, N - 1], A[N, N] = 2.0 * mob / dz**2, -2.0 * mob / dz**2  # impervious base
    lhs = S * np.eye(N + 1) - 0.5 * dt * A
    rhs_m = S * np.eye(N + 1) + 0.5 * dt * A
    lhs[0] = 0.0
    lhs[0, 0] = 1.0
    p, t, out = np.zeros(N + 1), 0.0, {}
    times = [T / 16, T / 8, T / 4, T / 2, T]
    while t < T - 1e-6:
        rhs = rhs_m @ p
        if mode == 1:
            rhs += (b / H) * LOAD * (ramp(t + dt) - ramp(t))
        rhs[0] = 0.0 if mode == 1 else LOAD * ramp(t + dt)
        p = np.linalg.solve(lhs, rhs)
        t += dt
        for tt in times:
            if abs(t - tt) < dt / 2:
                out[tt] = p.copy()
    return out


if __name__ == "__main__":
    for mode in (1, 2):
        for tt, p in solve(mode).items():
            pa = terzaghi_pressure(z, tt, c, mode=mode, load=LOAD, L=L, rise_time=T_R)
            sig = -LOAD * ramp(tt) if mode == 1 else 0.0
            e = (b * p + sig) / H
            u = -np.array([np.trapezoid(e[i:], z[i:]) for i in range(N + 1)])
            ua = terzaghi_displacement(z, tt, c, mode=mode, load=LOAD, L=L, rise_time=T_R)
            print(
                f"mode {mode} t = {tt:9.0f} s: max|p - p_ref| / load = "
                f"{np.abs(p - pa).max() / LOAD:.1e}, max|u - u_ref| / |u_ref(0)| = "
                f"{np.abs(u - ua).max() / abs(ua[0]):.1e}"
            )
