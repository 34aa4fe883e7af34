"""Mechanical inputs (ramped over a coupling step) and the flow.h5 / XDMF outputs.

* Received fields (two-way runs): between two coupling times the flow side
  ramps openings and volumetric strains linearly from the previous received
  values to the latest over its substeps (paper Sec. 4.3.2, Fig. 6): with 4
  substeps the k-th sees k/4 of the change, exactly.
* Prescribed table (one-way runs): piecewise linear in flow time.
* Wrong shapes from the peer are refused.
* Outputs: every dataset of docs/flow-solver.md with its shape, one frame per
  output time, times in mech and flow time (k_time), and an XDMF that parses
  and points at them.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import h5py
import numpy as np
import pytest
from reference.flow_reference import material_toml

from flow_solver import FlowSolver
from flow_solver.synthetic import structured_lattice
from mldpm_case import Case

CASE = """
[coupling]
t_sim = 2.0
k_time = 1000.0
n_sync = 2
output_times = [0.0, 1.0, 2.0]
[flow]
{material}
[flow.time]
n_substeps = 4
[[flow.bc]]
set = "left"
kind = "pressure"
value = 1.0e6
[[flow.bc]]
set = "right"
kind = "flux"
value = 1e-9
{extra}
"""


def make(tmp_path=None, extra: str = ""):
    lat = structured_lattice(4, 2, 2, 0.02)
    case = Case.from_text(CASE.format(material=material_toml(b=0.5, kappa_0=1e-17), extra=extra))
    return lat.geometry, FlowSolver(case, lat.geometry, tmp_path)


def recording(solver):
    seen = []
    original = solver.substep

    def substep(t_next):
        seen.append((t_next,) + tuple(a.copy() for a in solver.inputs_at(t_next)))
        original(t_next)

    solver.substep = substep
    return seen


def test_received_fields_are_ramped_over_substeps():
    g, solver = make()
    solver.initialize()
    seen = recording(solver)
    o1 = np.linspace(0, 2e-5, g.n_facets)
    e1 = np.full(g.n_tets, 1e-4)
    solver.fields_in({"crack_opening_normal": o1, "volumetric_strain": e1})
    solver.advance_to(1.0)
    assert [s[0] for s in seen] == pytest.approx([250.0, 500.0, 750.0, 1000.0])
    for k, (_, o, e) in enumerate(seen, start=1):
        np.testing.assert_allclose(o, o1 * k / 4, rtol=1e-15, atol=0)
        np.testing.assert_allclose(e, e1 * k / 4, rtol=1e-15)
    # next coupling step ramps from o1 to o2
    seen.clear()
    o2 = 2 * o1
    solver.fields_in({"crack_opening_normal": o2, "volumetric_strain": e1})
    solver.advance_to(2.0)
    np.testing.assert_allclose(seen[1][1], o1 + (o2 - o1) * 2 / 4, rtol=1e-15)
    np.testing.assert_array_equal(solver.opening, o2)
    assert solver.vc.sum() > 0 and solver.kc.max() > 0


def test_prescribed_table_is_piecewise_linear():
    extra = (
        '[flow.mechanics.volumetric_strain]\nkind = "table"\n'
        "times = [0.0, 1000.0, 2000.0]\nvalues = [0.0, 1e-4, 0.0]\n"
    )
    g, solver = make(extra=extra)
    solver.initialize()
    seen = recording(solver)
    solver.advance_to(1.0)
    solver.advance_to(2.0)
    expected = [2.5e-5, 5e-5, 7.5e-5, 1e-4, 7.5e-5, 5e-5, 2.5e-5, 0.0]
    np.testing.assert_allclose([s[2][0] for s in seen], expected, rtol=1e-12, atol=1e-20)


def test_wrong_shapes_from_peer_are_refused():
    g, solver = make()
    solver.initialize()
    with pytest.raises(ValueError, match="crack_opening_normal"):
        solver.fields_in(
            {
                "crack_opening_normal": np.zeros(g.n_facets + 1),
                "volumetric_strain": np.zeros(g.n_tets),
            }
        )


def test_outputs(tmp_path):
    from ipc.runner import run_standalone

    g, solver = make(tmp_path)
    run_standalone(solver, solver.schedule)
    with h5py.File(tmp_path / "flow.h5", "r") as f:
        assert f.attrs["format"] == "mldpm-flow"
        assert "[flow.material]" in f.attrs["case_text"]
        np.testing.assert_allclose(f["frames/time"][...], [0.0, 1.0, 2.0])
        np.testing.assert_allclose(f["frames/flow_time"][...], [0.0, 1000.0, 2000.0])
        assert f["frames/pressure"].shape == (3, g.n_nodes)
        assert f["frames/element_flux"].shape == (3, g.n_elements)
        assert f["frames/element_permeability"].shape == (3, g.n_elements)
        assert f["lattice/node_coords"].shape == (g.n_nodes, 3)
        assert set(f["boundary_flux"]) == set(g.face_sets)
        for k in ("storage_change", "net_inflow", "content_change", "error", "tolerance"):
            assert f[f"mass/{k}"].shape == (3,)
        # prescribed inflow on the right is reported as negative outflow
        assert f["boundary_flux/right"][-1] == pytest.approx(-1e-9 * 2 * 2 * 0.02**2, rel=1e-6)
    root = ET.parse(tmp_path / "flow.xdmf").getroot()
    grids = root.findall(".//Grid[@GridType='Uniform']")
    assert len(grids) == 3
    assert "flow.h5:/frames/pressure" in ET.tostring(root, encoding="unicode")
