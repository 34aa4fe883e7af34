"""The real solvers' side of the implicit coupling: checkpoints and the fixed-stress term.

* Checkpoint: ``save_state`` / ``load_state`` of :class:`MechSolver` (fracturing
  law, damage history, held window pressures) and of :class:`FlowSolver` (peer inputs,
  cracks) must make a repeated window *bit-identical* to the first pass: the
  implicit scheme's iterations would otherwise converge to a state that no
  single pass produces. Asserted with ``atol = 0``.
* Fixed-stress: on a closed lattice (no flux anywhere) with no strain change, the
  storage equation of every tet node reduces to
  ``(1/M_b + beta) dp = beta dp_lag``, so a uniform change ``dp_lag`` of the
  mechanics' applied pressure must move the pressure by
  ``dp = beta dp_lag / (1/M_b + beta)`` everywhere (incompressible fluid, so no
  crack or density term enters); Newton's tolerance (1e-10) bounds the error.
  Without the split (beta = 0) the pressure must not move at all.
"""

from __future__ import annotations

import numpy as np
import pytest
from reference.flow_reference import material_toml, prism_mesh_toml
from test_mech_solver import COMPRESSION, MESH, _case

from flow_solver.solver import FlowSolver
from mech_solver.solver import MechSolver
from mesh_gen.build import build_mesh
from mldpm_case import Case


@pytest.fixture(scope="module")
def mech_mesh():
    return build_mesh(Case.from_text(MESH))


def test_mech_window_repeats_bit_identically(mech_mesh):
    # 10x the compression of the elastic test: the law fractures/compacts
    case = _case(COMPRESSION.replace("-2.4e-6", "-2.4e-5"), b=0.5)
    s = MechSolver(case, mech_mesh, None)
    s.initialize()
    rng = np.random.default_rng(0)
    s.hold_next_window_pressure = True
    s.fields_in({"pressure": rng.uniform(0, 1e6, mech_mesh.tets.n)})
    s.advance_to(1e-4)
    saved = s.save_state()
    target = rng.uniform(0, 1e6, mech_mesh.tets.n)
    passes = []
    for _ in range(2):
        s.fields_in({"pressure": target})
        s.advance_to(2e-4)
        passes.append((s.fields_out(), s.state.u.copy(), s.history.copy()))
        s.load_state(saved)
    (f1, u1, h1), (f2, u2, h2) = passes
    assert np.abs(f1["crack_opening_normal"]).max() > 0.0  # the law did fracture
    for k in f1:
        np.testing.assert_array_equal(f1[k], f2[k])
    np.testing.assert_array_equal(u1, u2)
    np.testing.assert_array_equal(h1, h2)
    np.testing.assert_allclose(f1["pressure_applied"], target, rtol=1e-12)


FLOW_MESH = prism_mesh_toml(size=(0.1, 0.1, 0.2), d_min=0.02)


def flow_case(p_init=1e6):
    return Case.from_text(
        FLOW_MESH
        + f"""
[coupling]
t_sim = 1.0
n_sync = 2
[flow.initial]
p = {p_init}
{material_toml(b=0.5, K_f=float("inf"))}
[flow.time]
n_substeps = 2
[flow.solver]
newton_rtol = 1e-12
"""
    )


@pytest.fixture(scope="module")
def flow_mesh():
    return build_mesh(Case.from_text(FLOW_MESH))


def _peer_fields(mesh, rng, pa):
    return {
        "crack_opening_normal": rng.uniform(0, 2e-5, mesh.facets.n),
        "volumetric_strain": rng.uniform(-1e-4, 1e-4, mesh.tets.n),
        "pressure_applied": pa,
    }


def test_flow_window_repeats_bit_identically(flow_mesh):
    s = FlowSolver(flow_case(), flow_mesh, None)
    s.initialize()
    s.set_fixed_stress(1e-10)
    rng = np.random.default_rng(1)
    n = flow_mesh.tets.n
    s.fields_in(_peer_fields(flow_mesh, rng, np.full(n, 1e6)))
    s.advance_to(0.5)
    saved = s.save_state()
    fields = _peer_fields(flow_mesh, rng, rng.uniform(0.9e6, 1.1e6, n))
    out = []
    for _ in range(2):
        s.fields_in(fields)
        s.advance_to(1.0)
        out.append((s.fields_out()["pressure"].copy(), s.flux.copy(), s.storage_change))
        s.load_state(saved)
    np.testing.assert_array_equal(out[0][0], out[1][0])
    np.testing.assert_array_equal(out[0][1], out[1][1])
    assert out[0][2] == out[1][2]


@pytest.mark.parametrize("beta", [0.0, 1e-10, 3e-11])
def test_fixed_stress_storage_closed_form(flow_mesh, beta):
    p0, dp_lag = 1e6, 2e5
    s = FlowSolver(flow_case(p0), flow_mesh, None)
    s.initialize()
    if beta:
        s.set_fixed_stress(beta)
    n = flow_mesh.tets.n
    zero = {"crack_opening_normal": np.zeros(flow_mesh.facets.n), "volumetric_strain": np.zeros(n)}
    s.fields_in({**zero, "pressure_applied": np.full(n, p0)})
    s.advance_to(0.5)
    s.fields_in({**zero, "pressure_applied": np.full(n, p0 + dp_lag)})
    s.advance_to(1.0)
    inv_M = 1.0 / s.cfg.material.M_b
    want = p0 + beta * dp_lag / (inv_M + beta)
    np.testing.assert_allclose(s.p[:n], want, rtol=1e-9)
