"""Fluid mass balance while cracks open from 0 to 1 mm (the hydrofrac drift, issue 4).

An LDPM prism (0.2 x 0.1 x 0.1 m, d_min = 20 mm), Table 1 fluid and rock
(kappa_0 = 1.97e-20 m^2, b = 1), pore pressure ramped to 24 MPa on ``left``
over half the run, 0 on ``right``; a third of the facets open, so open-crack
conductances are ~1e13 times the rock's. 8 coupling steps x 3 substeps, flow
alone. Two ways Newton's test let mass through, one case each:

* ``grow_then_hold`` (openings 0 at T/4 -> 1 mm at T/2, then held; direct
  solver): once the openings stopped, the first residual of each step (4e-13
  m^3/s, a slow matrix transient) was below the old round-off floor ``1e-14 p
  ||diag J||`` (8e-13, the mm-crack conductances times the full pressure), so
  Newton did no iteration, the pressures froze and each step committed 1e-7
  m^3 (1.7e-3 of the stored volume) of net flux no storage balanced.
  Relative imbalance before 1.7e-2, after 7.7e-7.
* ``grow_throughout`` (0 at T/4 -> 0.33 mm at T/2 -> 1 mm at T), with the
  direct solver and with ``cg-amg`` (symmetric Jacobian, i.e. Picard in the
  density, so Newton stops near its target rather than far below): the test
  ``||R|| <= rtol ||R_0||`` is relative to the first residual, which the new
  crack conductances at the old pressures make ~1e5 times the step's storage
  rate; what it lets through was 8 times the stored volume (the reported
  bound). Before: 6.8e-7 (direct, quadratic convergence overshoots) and 5.1e-3
  (cg-amg); after 7.0e-7 and 7.3e-7.

The fix: the floor is built from the magnitudes of the terms summed in each
residual, and Newton also requires ``||R|| <= mass_rtol ||storage/dt|| +
floor`` (``mass_rtol = 1e-6``). Asserted: relative imbalance < 1e-5 (14x above
the largest measured, 500x below the cg-amg figure before) and a reported bound
below 1e-3 of the stored volume (measured 5.5e-5..3.7e-4; 8.2..220 before),
which the imbalance must respect. The remaining imbalance is round-off: the
pressures' last bit over the open-crack conductances, eps p A kappa_c/(mu l) ~
2e-16 x 2.4e7 Pa x 1e-7 m^3/(Pa s) per open element, times dt = 1.7e4 s. The
stored content is the state function's change to 1e-12 (the discrete product
rule of crack storage, Eq. 13), which the fix does not touch.
"""

from __future__ import annotations

import numpy as np
import pytest
from reference.flow_reference import material_toml, prism_mesh_toml, run_flow

from mesh_gen.build import build_mesh
from mldpm_case import Case

MESH = prism_mesh_toml(size=(0.2, 0.1, 0.1), d_min=0.02)
T = 4.0e5
P_IN = 24.0e6
D_MAX = 1e-3


@pytest.fixture(scope="module", params=["grow_then_hold", "grow_throughout", "grow_throughout_cg"])
def solver(request, tmp_path_factory):
    mesh = build_mesh(Case.from_text(MESH))
    where = tmp_path_factory.mktemp("crack_growth") / "cracked.npy"
    np.save(where, np.arange(0, mesh.facets.n, 3))
    text = (
        MESH
        + f"""
[coupling]
t_sim = {T}
n_sync = 8
n_output = 8
[flow]
{material_toml(b=1.0)}
[flow.time]
n_substeps = 3
[flow.solver]
linear = "{"cg-amg" if request.param.endswith("_cg") else "direct"}"
[[flow.bc]]
set = "left"
kind = "pressure"
history = "ramp"
value = {P_IN}
rise_time = {T / 2}
[[flow.bc]]
set = "right"
kind = "pressure"
value = 0.0
[flow.mechanics.crack_opening_normal]
kind = "table"
times = [0.0, {T / 4}, {T / 2}, {T}]
values = [0.0, 0.0, {D_MAX if request.param == "grow_then_hold" else D_MAX / 3}, {D_MAX}]
where = "{where}"
"""
    )
    return run_flow(text, mesh)


def test_mass_balance_with_mm_cracks(solver):
    mb = solver.mass_balance()
    stored = abs(mb["storage_change"])
    rel = abs(mb["storage_change"] - mb["net_inflow"]) / stored
    print(
        f"stored {stored:.4e} m^3, relative imbalance {rel:.2e}, bound "
        f"{mb['tolerance'] / stored:.2e}, Newton max {solver.newton_max}, total {solver.newton_total}"
    )
    assert solver.kc.max() / (1.97e-20 * solver.geom.area.max()) > 1e10  # mm cracks are open
    assert rel < 1e-5
    assert mb["tolerance"] < 1e-3 * stored
    assert abs(mb["storage_change"] - mb["net_inflow"]) <= mb["tolerance"]
    assert mb["content_change"] == pytest.approx(mb["storage_change"], rel=1e-12)


@pytest.mark.parametrize("source", ["strain", "cracks"])
def test_sealed_dilation_gives_the_undrained_suction(tmp_path, source):
    """Negative pressures are the mass balance of a fast dilation, not a solver error.

    The hydrofrac runs show pressures down to -0.53 p_i (b = 1, seed 1, one
    output just after failure) while the solid swings by volumetric strains of
    1e-4..4e-3 per output. A sealed prism (all faces impervious, Table 1, b = 1)
    whose tets dilate by de_v = 2e-4 in one step must end at the undrained
    pressure p = -b M_b de_v = -12.3 MPa (uniform, so no flux: exact up to
    round-off, rtol 1e-9); one whose third of the facets open by 1 um draws the
    fluid for them from the pores, the content sum V [p/M_b] + r(p) V_c staying
    0 (to 1e-12 of the crack volume) with the pressure below 0.
    """
    de, d = (2e-4, 0.0) if source == "strain" else (0.0, 1e-6)
    where = tmp_path / "cracked.npy"
    mesh = build_mesh(Case.from_text(MESH))
    np.save(where, np.arange(0, mesh.facets.n, 3))
    text = (
        MESH
        + f"""
[coupling]
t_sim = 1.0
n_sync = 1
[flow]
{material_toml(b=1.0)}
[flow.mechanics.volumetric_strain]
kind = "table"
times = [0.0, 1.0]
values = [0.0, {de}]
[flow.mechanics.crack_opening_normal]
kind = "table"
times = [0.0, 1.0]
values = [0.0, {d}]
where = "{where}"
"""
    )
    solver = run_flow(text, mesh)
    p = solver.p[: solver.geom.n_tets]
    print(f"{source}: p {p.min():.4e} .. {p.max():.4e} Pa")
    if source == "strain":
        np.testing.assert_allclose(p, -1.0 * 6.1728e10 * de, rtol=1e-9)
    else:
        assert p.max() < 0.0
        mb = solver.mass_balance()
        assert abs(mb["content_change"]) < 1e-12 * solver.vc.sum()
        assert abs(mb["storage_change"]) < 1e-12 * solver.vc.sum()
