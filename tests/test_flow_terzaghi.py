"""Uncoupled 1-D diffusion in the Terzaghi prism against the series solution.

The paper's prism (0.5 x 0.1 x 0.1 m, Sec. 5.1) with b = 0 (no mechanics),
p = p* on ``left`` (x = 0), impervious elsewhere, p = 0 at t = 0: the pressure
is ``p* F_1(x/L, tau)`` (Eqs. 32, 35; coupler_cli.analytical.terzaghi_F1) with
``tau = c t / (4 L^2)`` and diffusivity ``c = kappa_0 M_b / mu_f`` (storage
1/M_b only). Errors are RMS over the tet points of ``(p - p_exact)/p*`` at
tau = 0.025, 0.05, 0.1, 0.2; the maximum over these times is reported.

* Structured lattice of the prism (cells of h = 0.1/m, m = 1, 2, 4; a dual
  lattice whose elements are normal to their faces, where the flow element of
  Eqs. 17-21 is exact for a linear field), dt ~ h^2, incompressible fluid so
  the problem is the linear one of the series: the error must fall with the
  fitted rate >= 1.8 (second order expected; measured 3.74e-2, 1.02e-2,
  2.56e-3: rate 1.94).
* LDPM meshes of the prism (mesh_gen, d_min = 20, 14, 10 mm, d_max = 2 d_min,
  the paper's Table 1 fluid, K_f = 2.15 GPa). On these lattices, whose elements
  join tet points across faces they are not normal to, the conductance
  ``kappa_0 A / (mu_f l)`` of Eq. 21 makes an apparent permeability below
  kappa_0: measured by a steady run between left and right it is 0.94, 0.93,
  0.91 kappa_0 (d_min = 20, 14, 10 mm). Against the series with the nominal c
  the error is therefore 2-3 % and does not fall with refinement (asserted
  < 4 %); against the series with the lattice's own apparent diffusivity
  ``kappa_app M_b / mu_f`` it falls (measured 1.47e-2, 5.3e-3, 3.9e-3; rate
  in d_min about 1.9 -- asserted: decreasing, < 0.6 % on the finest, rate >= 1).
* The same LDPM meshes with ``[flow] conductance_area = "orthogonal"`` (the
  circumcentre-distance two-point flux, exact for linear fields; flow_solver.geometry):
  against the series with the nominal c the error falls with refinement
  (measured 1.57e-2, 9.3e-3, 6.5e-3: rate 1.27 in d_min -- asserted: decreasing,
  < 1 % on the finest, rate >= 1), where Eq. 21's stays at 2-3 %.
"""

from __future__ import annotations

import numpy as np
import pytest
from reference.flow_reference import TABLE1, material_toml, pressure_bcs, prism_mesh_toml, run_flow

from coupler_cli.analytical import terzaghi_F1
from flow_solver.synthetic import structured_lattice
from mesh_gen.build import build_mesh
from mldpm_case import Case

#: long runs (seconds to minutes each here): outside the fast tier, pytest -m "not slow"
pytestmark = pytest.mark.slow

L = 0.5
P_STAR = 1.0e6
C_NOMINAL = TABLE1["kappa_0"] * TABLE1["M_b"] / TABLE1["mu_f"]
T_REF = 4 * L * L / C_NOMINAL  # flow time of tau = 1 [s]
TAUS = np.array([0.025, 0.05, 0.1, 0.2])


def terzaghi_case(n_steps: int, material: str, mesh: str = "") -> str:
    return (
        mesh
        + f"""
[coupling]
t_sim = {0.2 * T_REF}
n_sync = {n_steps}
output_times = {[float(v) for v in TAUS * T_REF]}
[flow]
{material}
[[flow.bc]]
set = "left"
kind = "pressure"
value = {P_STAR}
"""
    )


def profile_errors(solver, frames, scale: float = 1.0) -> np.ndarray:
    """RMS of (p - p* F_1) / p* over the tet points at each of TAUS."""
    g = solver.geom
    chi = g.node_coords[: g.n_tets, 0] / L
    return np.array(
        [
            np.sqrt(np.mean((p[: g.n_tets] / P_STAR - terzaghi_F1(chi, tau * scale)) ** 2))
            for p, tau in zip(frames, TAUS, strict=True)
        ]
    )


def run_recording(text: str, mesh):
    """Run, returning the solver and its pressures at the output times."""
    frames = []
    from flow_solver.solver import FlowSolver

    class Recorder(FlowSolver):
        def write_output(self):
            if self.t_mech > 0.0:
                frames.append(self.p.copy())

    from ipc.runner import run_standalone
    from ipc.schedule import Schedule

    case = Case.from_text(text)
    schedule = Schedule.from_case(case)
    solver = Recorder(case, mesh, None, schedule)
    run_standalone(solver, schedule)
    assert len(frames) == TAUS.size
    return solver, frames


def fitted_rate(h, err) -> float:
    return float(np.polyfit(np.log(h), np.log(err), 1)[0])


def test_structured_prism_converges_second_order():
    hs, errs = [], []
    for m in (1, 2, 4):
        lat = structured_lattice(5 * m, m, m, 0.1 / m)
        solver, frames = run_recording(
            terzaghi_case(20 * m * m, material_toml(K_f=float("inf"))), lat.geometry
        )
        hs.append(0.1 / m)
        errs.append(profile_errors(solver, frames).max())
    rate = fitted_rate(hs, errs)
    print(f"structured prism: h = {hs}, max RMS error = {np.round(errs, 6)}, rate {rate:.2f}")
    assert np.all(np.diff(errs) < 0)
    assert rate >= 1.8
    assert errs[-1] < 3e-3


def apparent_permeability(d_min: float, mesh) -> float:
    """kappa_app / kappa_0 from the steady flow between left (p*) and right (0)."""
    text = (
        prism_mesh_toml(d_min=d_min)
        + f"""
[coupling]
t_sim = 1e15
[flow]
{material_toml(K_f=float("inf"))}
{pressure_bcs({"left": P_STAR, "right": 0.0})}
"""
    )
    solver = run_flow(text, mesh)
    q = solver.boundary_fluxes()
    q_exact = TABLE1["kappa_0"] / TABLE1["mu_f"] * P_STAR / L * 0.1 * 0.1
    assert q["left"] == pytest.approx(-q["right"], rel=1e-8)  # steady: in = out
    return q["right"] / q_exact


D_MINS = (0.02, 0.014, 0.01)


@pytest.fixture(scope="module")
def ldpm_meshes():
    return {d: build_mesh(Case.from_text(prism_mesh_toml(d_min=d))) for d in D_MINS}


@pytest.fixture(scope="module")
def ldpm_runs(ldpm_meshes):
    out = []
    for d in D_MINS:
        mesh = ldpm_meshes[d]
        k_app = apparent_permeability(d, mesh)
        solver, frames = run_recording(
            terzaghi_case(int(round(160 * 0.02 / d)), material_toml(), prism_mesh_toml(d_min=d)),
            mesh,
        )
        out.append(
            (d, k_app, profile_errors(solver, frames), profile_errors(solver, frames, scale=k_app))
        )
    for d, k, e_nom, e_app in out:
        print(
            f"d_min {d}: kappa_app/kappa_0 = {k:.4f}; RMS error vs nominal c "
            f"{np.round(e_nom, 4)}, vs apparent c {np.round(e_app, 4)}"
        )
    return out


def test_ldpm_prism_matches_series(ldpm_runs):
    for _d, k_app, e_nom, _ in ldpm_runs:
        assert 0.85 < k_app < 1.0
        assert e_nom.max() < 0.04


def test_ldpm_prism_error_falls_with_refinement(ldpm_runs):
    d = np.array([r[0] for r in ldpm_runs])
    err = np.array([r[3].max() for r in ldpm_runs])
    rate = fitted_rate(d, err)
    print(f"LDPM prism, apparent diffusivity: max RMS error {np.round(err, 5)}, rate {rate:.2f}")
    assert np.all(np.diff(err) < 0)
    assert err[-1] < 0.006
    assert rate >= 1.0


def test_ldpm_prism_orthogonal_flux_converges_to_nominal(ldpm_meshes):
    err = []
    for d in D_MINS:
        text = terzaghi_case(
            int(round(160 * 0.02 / d)),
            'conductance_area = "orthogonal"\n' + material_toml(),
            prism_mesh_toml(d_min=d),
        )
        solver, frames = run_recording(text, ldpm_meshes[d])
        err.append(profile_errors(solver, frames).max())
    err = np.array(err)
    rate = fitted_rate(np.array(D_MINS), err)
    print(
        f"LDPM prism, orthogonal flux, nominal c: max RMS error {np.round(err, 5)}, rate {rate:.2f}"
    )
    assert np.all(np.diff(err) < 0)
    assert err[-1] < 0.01
    assert rate >= 1.0
