"""Fluid mass conservation: storage change = time-integrated net boundary inflow.

An LDPM prism (0.2 x 0.1 x 0.1 m, d_min = 20 mm) with everything that moves
fluid: a ramped Dirichlet pressure on ``left``, a prescribed inflow flux on
``right``, b = 0.6 with a volumetric strain that grows in time (table), and --
in the cracked runs -- normal openings on a third of the facets growing from 0
to 30 um (table, via ``where``) so that crack volumes, crack storage (Eq. 13)
and cubic-law conductances change every step. Both variants (two-sided C_i,
S_i and the volume-averaged one). Table 1 fluid (slightly compressible).

Checked at every output time from flow.h5 (``/mass``): ``storage_change``
(the sum of every step's element storage terms) equals ``net_inflow`` (the
time integral, step by step, of the boundary-layer fluxes over all named
faces) to solver tolerance, i.e. within ``/mass/tolerance`` = sum over steps of
``dt sqrt(n) target``, the most Newton's test lets through. The target is the
smaller of ``rtol ||R_0|| + atol`` and the mass test ``mass_rtol ||storage/dt||
+ atol`` (mass_rtol = 1e-6): the bound is 9.5e-7 (uncracked) and 6e-7
(cracked) of the stored volume here (measured imbalance 2.9e-11 and 1.1e-9;
asserted: imbalance <= bound < 1e-5 of the stored volume). Without the mass
test R_0, dominated by the ramped Dirichlet jump far above the storage rate,
set the bound at 6e-5 and 3.5e-3 (imbalance 2e-7 and 3.4e-5). With ``newton_rtol = 1e-13``
the imbalance must be below 1e-9 of the stored volume, uncracked and cracked
(measured 3.7e-13 and 2.0e-11; 3.2e-10 and 1.1e-9 with the earlier floor
``1e-14 p ||diag J||``, which the open cracks' conductances, 1e6 times the
rock's, made dominate the bound; now the floor is 1e-14 of the summed term
magnitudes and round-off ends the loop by stagnation). For the full variant the
change of the fluid-content state function ``sum V_i [b e_v + p/M_b] + r(p)
V_c`` equals ``storage_change`` to 1e-12: the discrete product rule of crack
storage (docs/flow-solver.md) makes the scheme conservative. The prescribed
flux enters as given: inflow through ``right`` = q * area to the Newton
tolerance (asserted 1e-4 at the default tolerances, 2.3e-5 before the mass
test; 1e-9 with rtol 1e-13).
"""

from __future__ import annotations

import numpy as np
import pytest
from reference.flow_reference import material_toml, prism_mesh_toml, run_flow

from flow_solver.output import read_frames
from mesh_gen.build import build_mesh
from mldpm_case import Case

MESH = prism_mesh_toml(size=(0.2, 0.1, 0.1), d_min=0.02)
Q_IN = 2e-9  # [m/s]
T_END = 4e5


def case_text(variant: str, cracks: str, rtol: float = 1e-8) -> str:
    return (
        MESH
        + f"""
[coupling]
t_sim = {T_END}
n_sync = 8
n_output = 4
[flow]
variant = "{variant}"
{material_toml(b=0.6, kappa_0=1e-18)}
[flow.time]
n_substeps = 3
[flow.solver]
newton_rtol = {rtol}
newton_ptol = {min(rtol, 1e-10)}
[[flow.bc]]
set = "left"
kind = "pressure"
history = "ramp"
value = 2.0e6
rise_time = {T_END / 2}
[[flow.bc]]
set = "right"
kind = "flux"
value = {Q_IN}
[flow.mechanics.volumetric_strain]
kind = "table"
times = [0.0, {T_END}]
values = [0.0, 2e-5]
{cracks}
"""
    )


@pytest.fixture(scope="module")
def mesh():
    return build_mesh(Case.from_text(MESH))


@pytest.fixture(scope="module")
def crack_where(mesh, tmp_path_factory):
    path = tmp_path_factory.mktemp("mass") / "cracked.npy"
    np.save(path, np.arange(0, mesh.facets.n, 3))
    return path


def cracks_toml(cracked: bool, where) -> str:
    if not cracked:
        return ""
    return (
        f'[flow.mechanics.crack_opening_normal]\nkind = "table"\n'
        f'times = [0.0, {T_END}]\nvalues = [0.0, 3e-5]\nwhere = "{where}"\n'
    )


@pytest.mark.parametrize("variant", ["full", "averaged"])
@pytest.mark.parametrize("cracked", [False, True])
def test_storage_change_equals_net_inflow(mesh, crack_where, tmp_path, variant, cracked):
    solver = run_flow(case_text(variant, cracks_toml(cracked, crack_where)), mesh, tmp_path)
    f = read_frames(tmp_path / "flow.h5")
    m = f["mass"]
    scale = np.abs(m["storage_change"]).max()
    imbalance = np.abs(m["storage_change"] - m["net_inflow"])
    print(
        f"{variant}, cracked={cracked}: stored {m['storage_change']} m^3, relative imbalance "
        f"{imbalance / scale}, Newton bound {m['tolerance'] / scale}"
    )
    assert scale > 0 and np.all(imbalance <= m["tolerance"])
    assert np.all(m["tolerance"] < 1e-5 * scale)
    if variant == "full":
        np.testing.assert_allclose(
            m["content_change"], m["storage_change"], rtol=1e-12, atol=1e-12 * scale
        )
    if cracked:
        assert solver.vc.sum() > 0 and solver.kc.max() > 0
        assert f["frames"]["element_permeability"][-1].max() > 1e-18 * 10
    area = solver.geom.face_area[solver.geom.set_elements("right")].sum()
    np.testing.assert_allclose(-f["boundary_flux"]["right"], Q_IN * area, rtol=1e-4)


@pytest.mark.parametrize("cracked", [False, True])
def test_tight_newton_conserves_to_round_off(mesh, crack_where, cracked):
    solver = run_flow(case_text("full", cracks_toml(cracked, crack_where), rtol=1e-13), mesh)
    mb = solver.mass_balance()
    rel = abs(mb["storage_change"] - mb["net_inflow"]) / abs(mb["storage_change"])
    print(
        f"cracked={cracked}, newton_rtol 1e-13: relative imbalance {rel:.2e}, "
        f"bound {mb['tolerance'] / abs(mb['storage_change']):.2e}"
    )
    assert abs(mb["storage_change"] - mb["net_inflow"]) <= mb["tolerance"]
    assert rel < 1e-9
    area = solver.geom.face_area[solver.geom.set_elements("right")].sum()
    assert -solver.boundary_fluxes()["right"] == pytest.approx(Q_IN * area, rel=1e-9)
