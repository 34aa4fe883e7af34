"""Naive twin of the flow element kernels (flow_solver.assembly), plain Python.

Written from the paper's matrix form (Eqs. 19-25), element by element:
``f = M (p - p^n)/dt + K p + S`` with ``M = V diag(g_1 C_1, g_2 C_2)``,
``K = A xi / l [[1, -1], [-1, 1]]``, ``S = V (g_1 S_1, g_2 S_2)``,
``C_i = 1/M_b + V_ci^n / (K_f V_i)``, ``S_i = b de_vi/dt + rho_i dV_ci/dt / (rho_0 V_i)``,
``xi = rho_bar (kappa_0 + kappa_c) / (rho_0 mu_f)``, ``kappa_c`` by Eq. 15 with
side lengths weighting the series (docs/flow-solver.md). The Jacobian is taken
by central finite differences of the residual, not from formulas, so it checks
the kernel's hand-derived derivatives independently.
"""

from __future__ import annotations

import numpy as np


def crack_state(geom, opening, series="lengths"):
    ne = geom.n_elements
    vc = np.zeros((ne, 2))
    kc = np.zeros(ne)
    for e in range(ne):
        I = [0.0, 0.0]
        for s in range(2):
            for j in range(3):
                f = geom.facets[e, s, j]
                if f < 0:
                    continue
                d = max(opening[f], 0.0)
                vc[e, s] += geom.facet_area[f] * d
                I[s] += geom.facet_length[e, s, j] * d**3
        g1, g2 = geom.g[e]
        if geom.boundary_face[e] >= 0:
            kc[e] = I[0] / (12.0 * g1) if I[0] > 0 else 0.0  # A kappa_c
        elif I[0] > 0 and I[1] > 0:
            w1, w2 = (g1, g2) if series == "lengths" else (g2, g1)
            kc[e] = 1.0 / (12.0 * (w1 / I[0] + w2 / I[1]))
    return vc, kc


def residual(geom, active, mat, p, p_old, ev_old, ev_new, vc_old, vc_new, kc, dt, variant="full"):
    """Residual per node [m^3/s]; ``mat`` has b, M_b, K_f, kappa_0, mu_f, p_0."""
    R = np.zeros(geom.n_nodes)
    inv_Kf = 0.0 if np.isinf(mat["K_f"]) else 1.0 / mat["K_f"]

    def rho(x):
        return 1.0 + (x - mat["p_0"]) * inv_Kf

    for e in range(geom.n_elements):
        n = geom.nodes[e]
        g = geom.g[e]
        Vi = geom.volume[e]
        V = Vi.sum()
        C = np.zeros(2)
        S = np.zeros(2)
        for i in range(2):
            if Vi[i] <= 0:
                continue
            dev = ev_new[n[i]] - ev_old[n[i]]
            C[i] = 1.0 / mat["M_b"] + vc_old[e, i] * inv_Kf / Vi[i]
            S[i] = (mat["b"] * dev + rho(p[n[i]]) * (vc_new[e, i] - vc_old[e, i]) / Vi[i]) / dt
        if variant == "averaged":
            C[:] = g @ C
            S[:] = g @ S
        Mdiag = V * g * C
        Svec = V * g * S
        f = Mdiag * (p[n] - p_old[n]) / dt + Svec
        if active[e]:
            rbar = g[1] * rho(p[n[0]]) + g[0] * rho(p[n[1]])
            A, length = geom.area[e], geom.length[e]
            xiA = rbar * (mat["kappa_0"] * A + kc[e]) / mat["mu_f"]
            q = xiA / length * (p[n[0]] - p[n[1]])
            f = f + np.array([q, -q])
        else:
            f[1] = 0.0
        R[n[0]] += f[0]
        R[n[1]] += f[1]
    return R


def jacobian_fd(fun, p, free, h_rel=1e-6):
    """Dense Jacobian dR[free]/dp[free] by central differences."""
    J = np.zeros((free.size, free.size))
    for k, i in enumerate(free):
        h = h_rel * max(abs(p[i]), 1.0)
        pp = p.copy()
        pm = p.copy()
        pp[i] += h
        pm[i] -= h
        J[:, k] = (fun(pp)[free] - fun(pm)[free]) / (2 * h)
    return J


# ------------------------------------------------------------------ run helpers
#: the paper's Table 1 fluid and rock (Terzaghi), [flow.material] keys
TABLE1 = dict(rho_f=1000.0, mu_f=8.9e-4, K_f=2.15e9, kappa_0=1.97e-20, M_b=6.1728e10, b=0.0)


def material_toml(**over) -> str:
    """``[biot] b`` and the ``[flow.material]`` lines of TABLE1 with overrides
    (``K_f=inf`` allowed)."""
    mat = {**TABLE1, **over}
    b = mat.pop("b")
    return f"[biot]\nb = {float(b)!r}\n[flow.material]\n" + "".join(
        f"{k} = {'inf' if v == float('inf') else repr(float(v))}\n" for k, v in mat.items()
    )


def pressure_bcs(values: dict) -> str:
    """``[[flow.bc]]`` tables of constant Dirichlet pressures, ``{set name: p [Pa]}``."""
    return "".join(
        f'[[flow.bc]]\nset = "{name}"\nkind = "pressure"\nvalue = {float(v)!r}\n'
        for name, v in values.items()
    )


def prism_mesh_toml(size=(0.5, 0.1, 0.1), d_min=0.01, seed=1) -> str:
    """``[mesh]`` of a prism with aggregates d_min..2 d_min (Fuller 0.5, v_a 0.56)."""
    return (
        f'[mesh]\ngeometry = "prism"\nseed = {seed}\nsize = {list(size)}\n'
        f"[mesh.aggregates]\nd_min = {d_min}\nd_max = {2 * d_min}\nn_F = 0.5\n"
        "volume_fraction = 0.56\n"
    )


def run_flow(text: str, mesh, out_dir=None):
    """Validate, run standalone over [coupling], return the finished FlowSolver."""
    from flow_solver.solver import FlowSolver
    from ipc.runner import run_standalone
    from ipc.schedule import Schedule
    from mldpm_case import Case

    case = Case.from_text(text)
    schedule = Schedule.from_case(case)
    solver = FlowSolver(case, mesh, out_dir, schedule)
    solver.summary = run_standalone(solver, schedule)
    return solver


def small_lattice():
    """The 3 x 2 x 2 structured lattice of the kernel tests and its pattern: ``top``
    Dirichlet, ``left`` a flux face (unknowns), the other faces impervious."""
    from flow_solver.assembly import CLOSED, DIRICHLET, FREE, build_pattern
    from flow_solver.synthetic import structured_lattice

    g = structured_lattice(3, 2, 2, 0.05).geometry
    status = np.full(g.n_nodes, CLOSED)
    status[: g.n_tets] = FREE
    status[g.set_nodes("top")] = DIRICHLET
    status[g.set_nodes("left")] = FREE  # flux-type boundary nodes are unknowns
    return g, build_pattern(g, status)


def kernel_params(mat: dict, variant: str, **options):
    """``flow_solver.assembly.KernelParams`` of the material dict ``mat``."""
    from flow_solver.assembly import VARIANTS, KernelParams

    return KernelParams(
        b=mat["b"],
        inv_M_b=1 / mat["M_b"],
        inv_K_f=1 / mat["K_f"],
        kappa_0=mat["kappa_0"],
        inv_mu_f=1 / mat["mu_f"],
        p_0=mat["p_0"],
        variant=VARIANTS[variant],
        **options,
    )


def assert_kernel_matches(out, pattern, fun, p):
    """The kernel's residual ``out`` against the twin residual ``fun(p)`` on the free
    nodes, rtol 1e-12 (the same sums in another order), and its Jacobian against
    central differences of ``fun``, 1e-6 of the largest entry (FD truncation)."""
    from numpy.testing import assert_allclose

    R_ref = fun(p)
    free = pattern.free_nodes
    assert_allclose(
        out["residual"][free], R_ref[free], rtol=1e-12, atol=1e-12 * np.abs(R_ref).max()
    )
    J = pattern.matrix(out["data"]).toarray()
    J_fd = jacobian_fd(fun, p, free)
    assert_allclose(J, J_fd, rtol=0, atol=1e-6 * np.abs(J_fd).max())
