"""The explicit solver end to end on a small random prism: elastic constants, energy, Biot.

Mesh: a 0.06 x 0.06 x 0.12 m prism, aggregates 6-12 mm (480 nodes, 2157 tets,
25,884 facets), built once per module (~0.2 s).

* Elastic constants (paper Sec. 3.1, DESIGN.md): uniaxial compression between
  frictionless platens (bottom uz = 0, top uz prescribed, lateral faces free)
  in the elastic range (e_z = -2e-5), relaxed quasi-statically with
  mass-proportional damping. The stress is the top reaction over the section
  (uniform in uniaxial stress by equilibrium of any cross-section); the
  strains are the least-squares affine fit of the 228 aggregates'
  displacements (the surface nodes are left out: the layer of zero-size
  surface nodes is more compliant, which lowers the nominal delta / Lz
  modulus by a further ~4% on a specimen only 5 d_max wide). Expected
  E = E0 (2 + 3a)/(4 + a), nu = (1 - a)/(4 + a), the affine (uniform-strain)
  estimate. Tolerance: 5% on E, 0.02 absolute on nu. Measured here: E 2.3-2.5%
  below the estimate for both a, nu within 0.01: the lattice relaxes
  non-affinely (the LDPM facets are not perpendicular to their edges, so even
  for a = 1 a uniform strain is not an exact equilibrium of every cell), and
  228 aggregates leave ~1% fabric anisotropy ((3/V) sum A l n n deviates from
  the identity by up to 1.3%). A wrong modulus, a sign slip in the scatter or
  a missing moment would fail it.
* Energy balance: an undamped elastic run under a ramped top pressure;
  external work = elastic + kinetic to 1% (the trapezoidal work of a
  second-order scheme errs by O(dt^2), far below).
* One-way Biot: a free body under a uniform prescribed pressure p (ramped,
  damped) expands with e_V = b p / K, K = E / (3 (1 - 2 nu)) = E0 / 3 for every
  alpha; the uniform strain b p / E0 makes t_total = t - b p n vanish on every
  facet, so the relaxed state is exact up to the relaxation residual; same
  tolerance as the elastic test (5%), and in practice far inside it.
"""

from __future__ import annotations

import h5py
import numpy as np
import pytest
from reference.cases import prism_mesh_toml

from mech_solver.solver import MechSolver
from mesh_gen.build import build_mesh
from mldpm_case import Case

MESH = prism_mesh_toml((0.06, 0.06, 0.12), seed=3, d_min=0.006, d_max=0.012)

MATERIAL = """
[biot]
b = {b}                         # Biot coefficient [-], shared by [mech] and [flow]

[mech.material]
rho_s = 2400.0
E0 = 3.0e10
alpha = {alpha}
sigma_t = 4.0e6
l_t = 0.12
r_st = 2.7
"""


@pytest.fixture(scope="module")
def mesh():
    return build_mesh(Case.from_text(MESH))


def _case(body: str, alpha: float = 0.3, b: float = 0.0) -> Case:
    return Case.from_text(MESH + MATERIAL.format(alpha=alpha, b=b) + body)


def _run(case, mesh, t_end, n_sync=1, out_dir=None):
    s = MechSolver(case, mesh, out_dir)
    s.initialize()
    for k in range(1, n_sync + 1):
        s.advance_to(t_end * k / n_sync)
        s.write_output()
    s.update_elastic_energy()
    return s


COMPRESSION = """
[mech.time]
mass_damping = 6.0e4
[[mech.bc]]
name = "bottom"
set = "bottom"
components = ["uz"]
[[mech.bc]]
name = "top"
set = "top"
components = ["uz"]
kind = "displacement"
value = -2.4e-6
history = "ramp"
rise_time = 2.0e-4
"""


def _interior_gradient(mesh, u):
    """Least-squares affine fit du_j/dx_i over the aggregates (no surface nodes)."""
    inner = mesh.particles.diameter > 0.0
    x = mesh.particles.coords[inner]
    A = np.c_[x, np.ones(len(x))]
    return np.linalg.lstsq(A, u[inner, :3], rcond=None)[0][:3]


@pytest.mark.parametrize("alpha", [0.3, 1.0])
def test_elastic_constants_uniaxial_compression(mesh, alpha):
    s = _run(_case(COMPRESSION, alpha), mesh, 4.0e-4)
    Lx, Ly = 0.06, 0.06
    sigma = s.reactions()["top"][2] / (Lx * Ly)  # support force on the top: < 0
    G = _interior_gradient(mesh, s.state.u)
    e_z = G[2, 2]
    assert -2.2e-5 < e_z < -1.8e-5  # nominal -2e-5: elastic range
    E = sigma / e_z
    nu_x, nu_y = -G[0, 0] / e_z, -G[1, 1] / e_z
    E_want = s.material.E0 * (2 + 3 * alpha) / (4 + alpha)
    nu_want = (1 - alpha) / (4 + alpha)
    assert s.state.energies.kinetic < 1e-3 * s.state.energies.elastic, "not relaxed"
    assert abs(E / E_want - 1.0) < 0.05, (E, E_want)
    assert abs(nu_x - nu_want) < 0.02 and abs(nu_y - nu_want) < 0.02, (nu_x, nu_y, nu_want)
    # the bottom carries the same load (static equilibrium)
    assert s.reactions()["bottom"][2] == pytest.approx(-sigma * Lx * Ly, rel=1e-2)
    # the nominal modulus (platen displacement / height) is softer: the surface layer
    E_nominal = sigma / (-2.4e-6 / 0.12)
    assert 0.88 * E_want < E_nominal < E


def test_facet_fabric_is_nearly_isotropic(mesh):
    """(3/V) sum A ell n n = I for an isotropic lattice; this small mesh deviates by < 2%."""
    f = mesh.facets
    w = f.projected_area * f.edge_length
    assert w.sum() / 3.0 == pytest.approx(0.06 * 0.06 * 0.12, rel=1e-12)  # sum A ell / 3 = V
    fabric = np.einsum("k,ki,kj->ij", w, f.normal, f.normal) / (w.sum() / 3.0)
    assert np.abs(fabric - np.eye(3)).max() < 0.02


ENERGY = """
[mech.time]
safety_factor = 0.5
[[mech.bc]]
set = "bottom"
components = ["all"]
[[mech.load]]
kind = "pressure"
set = "top"
value = 1.0e6
history = "ramp"
rise_time = 3.0e-5
"""


def test_energy_balance_undamped_elastic(mesh, tmp_path):
    s = _run(_case(ENERGY), mesh, 6.0e-5, n_sync=3, out_dir=tmp_path)
    e = s.state.energies
    assert e.damping == 0.0
    assert e.kinetic > 0.05 * e.external  # a dynamic run, not a static one
    assert abs(e.elastic + e.kinetic - e.external) < 0.01 * e.external, e.as_dict()
    # the facet law's own work record agrees with the integrator's internal work
    assert s.facet_work == pytest.approx(e.internal, rel=1e-2)
    s.finalize()
    with h5py.File(tmp_path / "mech.h5") as h5:
        ext = h5["energy/external"][:]
        assert ext.shape == (3,) and np.all(np.diff(ext) > 0)
        bal = h5["energy/elastic"][:] + h5["energy/kinetic"][:]
        assert np.allclose(bal, ext, rtol=0.01)


BIOT = """
[mech.time]
mass_damping = 6.0e4
[mech.pressure]
value = 2.0e6
history = "ramp"
rise_time = 2.0e-4
"""


@pytest.mark.parametrize("alpha", [0.3])
def test_one_way_biot_free_expansion(mesh, alpha):
    b, p = 0.8, 2.0e6
    s = _run(_case(BIOT, alpha, b), mesh, 4.0e-4)
    E0 = s.material.E0
    E = E0 * (2 + 3 * alpha) / (4 + alpha)
    nu = (1 - alpha) / (4 + alpha)
    K = E / (3 * (1 - 2 * nu))
    want = b * p / K
    s.facets.forces(s.state.u, np.empty_like(s.state.u), record=True)
    ev = s.facets.volumetric_strain
    vol = mesh.tets.volume
    mean_ev = float(vol @ ev / vol.sum())
    assert abs(mean_ev / want - 1.0) < 0.05, (mean_ev, want)
    # and from the faces: the box grows by b p / (3 K) in each direction
    u = s.state.u
    for lo, hi, ax, L in (
        ("left", "right", 0, 0.06),
        ("front", "back", 1, 0.06),
        ("bottom", "top", 2, 0.12),
    ):
        e = (u[mesh.node_sets[hi], ax].mean() - u[mesh.node_sets[lo], ax].mean()) / L
        assert abs(e / (want / 3) - 1.0) < 0.05, (lo, hi, e, want / 3)


def test_scatter_schemes_agree_through_the_step_driver(mesh):
    """ "chunks" and "csr" runs of the same case agree to round-off (1e-9 of the motion)."""
    runs = [
        _run(_case(COMPRESSION + f'[mech]\nscatter = "{sc}"\n'), mesh, 5.0e-5)
        for sc in ("chunks", "csr")
    ]
    a, b = (r.state.u for r in runs)
    assert np.abs(a - b).max() <= 1e-9 * np.abs(a).max()
    assert runs[1].state.energies.external == pytest.approx(
        runs[0].state.energies.external, rel=1e-9
    )


def test_initialized_solver_releases_the_mesh_facet_arrays(tmp_path):
    """Once the writer has the geometry, the solver holds none of the mesh's own facet
    or flow arrays (their data is packed in FacetSystem): dropped by the CLI's ``del
    mesh``, they are freed (benchmarks/memory_budget.py: 550 -> 286 B per facet)."""
    import gc
    import weakref

    mesh = build_mesh(Case.from_text(MESH))  # its own: the module's fixture stays referenced
    solver = MechSolver(_case(COMPRESSION), mesh, tmp_path)
    refs = [
        weakref.ref(a)
        for a in (
            mesh.facets.vertices,
            mesh.facets.centroid,
            mesh.facets.normal,
            mesh.flow.face_area,
        )
    ]
    n_facets, fp = mesh.facets.n, mesh.fingerprint
    del mesh
    info = solver.initialize()
    gc.collect()
    assert [r() is None for r in refs] == [True] * 4
    assert info["counts"]["facets"] == n_facets and info["mesh_fingerprint"] == fp
    solver.advance_to(5 * solver.dt)
    solver.write_output()
    solver.finalize()
