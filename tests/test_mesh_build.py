"""build_mesh on the shipped geometries: volumes, named sets, packing, reproducibility.

* Prism: the sum of tet volumes equals Lx Ly Lz to round-off (rtol 1e-12; the box is
  polyhedral, so only summation error remains); every boundary face is in exactly
  one of the six sets, with the set's outward normal to 1e-12.
* Hollow and full cylinder: the mesh volume is within the chordal bound
  ``MeshParams.domain.polygonal_volume_error`` of the exact volume (the walls are
  approximated by chords between wall nodes); no tet has its centroid in the hole;
  the face sets have the normals of their surfaces (radial to 0.1: a chord
  triangle's normal tilts by at most about half the angular node spacing).
* Packing: no two aggregates closer than delta (r_i + r_j) (no overlap), every
  aggregate at least r + h inside the surface; the sizes follow the Fuller number
  distribution (KS test, p > 0.01 for a fixed seed; a wrong exponent fails it).
* The same seed gives the same fingerprint; another seed another one.
* The Terzaghi prism at d = 10..20 mm meshes in well under a minute (asserted 30 s,
  measured ~1 s; the margin is for a loaded shared machine).
"""

import time

import numpy as np
import pytest
from reference.cases import prism_mesh_toml
from scipy.spatial import cKDTree
from scipy.stats import kstest

from mesh_gen import build_mesh
from mesh_gen.params import read_mesh_params
from mesh_gen.sieve import number_cdf
from mldpm_case import Case


def case(geometry: str, seed: int = 1, d=(0.02, 0.04), vf=0.6, extra: str = "") -> Case:
    dims = {
        "prism": "size = [0.3, 0.12, 0.1]",
        "hollow_cylinder": "inner_radius = 0.08\nouter_radius = 0.3\nthickness = 0.1",
        "cylinder": "radius = 0.15\nthickness = 0.12",
    }[geometry]
    return Case.from_text(f"""
[mesh]
geometry = "{geometry}"
seed = {seed}
{dims}
{extra}
[mesh.aggregates]
d_min = {d[0]}
d_max = {d[1]}
volume_fraction = {vf}
""")


@pytest.fixture(scope="module")
def prism():
    return build_mesh(case("prism"))


@pytest.fixture(scope="module")
def hollow():
    return build_mesh(case("hollow_cylinder"))


@pytest.fixture(scope="module")
def cylinder():
    return build_mesh(case("cylinder"))


def test_prism_volume_round_off(prism):
    np.testing.assert_allclose(prism.tets.volume.sum(), 0.3 * 0.12 * 0.1, rtol=1e-12)


def test_prism_sets(prism):
    x = prism.particles.coords
    expect = {
        "left": (0, 0.0, -1),
        "right": (0, 0.3, 1),
        "front": (1, 0.0, -1),
        "back": (1, 0.12, 1),
        "bottom": (2, 0.0, -1),
        "top": (2, 0.1, 1),
    }
    assert set(prism.node_sets) == set(expect) == set(prism.face_sets)
    count = np.zeros(prism.boundary_faces.n, dtype=int)
    for name, (ax, value, sign) in expect.items():
        ids = prism.node_sets[name]
        np.testing.assert_allclose(x[ids, ax], value, atol=1e-15)
        assert np.all(prism.particles.diameter[ids] == 0.0)  # only boundary nodes
        # every node on that plane is in the set
        on_plane = np.nonzero(np.abs(x[:, ax] - value) < 1e-12)[0]
        np.testing.assert_array_equal(ids, on_plane)
        faces = prism.face_sets[name]
        count[faces] += 1
        normal = np.zeros(3)
        normal[ax] = sign
        np.testing.assert_allclose(
            prism.boundary_faces.normal[faces],
            normal[None, :].repeat(faces.size, axis=0),
            atol=1e-12,
        )
        area = {0: 0.12 * 0.1, 1: 0.3 * 0.1, 2: 0.3 * 0.12}[ax]
        np.testing.assert_allclose(prism.boundary_faces.area[faces].sum(), area, rtol=1e-12)
    np.testing.assert_array_equal(count, 1)
    assert prism.metadata["unassigned_boundary_faces"] == 0


def _check_packing(mesh, c):
    params = read_mesh_params(c)
    agg = mesh.particles.diameter > 0.0
    x, r = mesh.particles.coords[agg], 0.5 * mesh.particles.diameter[agg]
    assert agg.sum() == mesh.metadata["n_aggregates"]
    pairs = cKDTree(x).query_pairs(2 * params.min_distance_factor * r.max(), output_type="ndarray")
    dist = np.linalg.norm(x[pairs[:, 0]] - x[pairs[:, 1]], axis=1)
    need = params.min_distance_factor * (r[pairs[:, 0]] + r[pairs[:, 1]])
    assert np.all(dist >= need * (1 - 1e-12))
    return x, r, params


def test_no_overlap_and_inside_prism(prism):
    c = case("prism")
    x, r, p = _check_packing(prism, c)
    lo = np.minimum(x, np.array([0.3, 0.12, 0.1]) - x).min(axis=1)
    assert np.all(lo >= r + p.surface_offset - 1e-12)


def test_no_overlap_and_inside_hollow_cylinder(hollow):
    c = case("hollow_cylinder")
    x, r, p = _check_packing(hollow, c)
    rad = np.hypot(x[:, 0], x[:, 1])
    gap = np.minimum.reduce([rad - 0.08, 0.3 - rad, x[:, 2], 0.1 - x[:, 2]])
    assert np.all(gap >= r + p.surface_offset - 1e-12)


def test_no_overlap_and_inside_cylinder(cylinder):
    c = case("cylinder")
    x, r, p = _check_packing(cylinder, c)
    rad = np.hypot(x[:, 0], x[:, 1])
    gap = np.minimum.reduce([0.15 - rad, x[:, 2], 0.12 - x[:, 2]])
    assert np.all(gap >= r + p.surface_offset - 1e-12)


@pytest.mark.parametrize("which", ["hollow", "cylinder"])
def test_cylinder_volume_within_chordal_bound(which, request):
    mesh = request.getfixturevalue(which)
    exact = mesh.metadata["domain_volume"]
    bound = mesh.metadata["volume_error_bound"]
    assert 0.0 < bound < 0.05 * exact  # coarse walls: ~24 nodes around
    assert abs(mesh.tets.volume.sum() - exact) <= bound
    np.testing.assert_allclose(mesh.particles.cell_volume.sum(), mesh.tets.volume.sum(), rtol=1e-12)
    assert mesh.metadata["unassigned_boundary_faces"] == 0


def test_hollow_cylinder_hole_and_sets(hollow):
    x = hollow.particles.coords
    cent = x[hollow.tets.nodes].mean(axis=1)
    assert np.hypot(cent[:, 0], cent[:, 1]).min() >= 0.08
    assert hollow.metadata["removed_outside_tets"] > 0
    assert set(hollow.face_sets) == {"inner", "outer", "bottom", "top"}
    b = hollow.boundary_faces
    for name, rad in (("inner", 0.08), ("outer", 0.3)):
        ids = hollow.node_sets[name]
        np.testing.assert_allclose(np.hypot(x[ids, 0], x[ids, 1]), rad, rtol=1e-12)
        f = hollow.face_sets[name]
        radial = b.centroid[f, :2] / np.linalg.norm(b.centroid[f, :2], axis=1)[:, None]
        outward = np.einsum("ni,ni->n", b.normal[f, :2], radial)
        sign = -1.0 if name == "inner" else 1.0
        assert np.all(sign * outward > 0.9)
    for name, nz in (("bottom", -1.0), ("top", 1.0)):
        np.testing.assert_allclose(b.normal[hollow.face_sets[name], 2], nz, atol=1e-12)


def test_fuller_sizes_ks():
    """Sizes from a large volume follow the Fuller number distribution; a sample from
    another exponent is rejected by the same test (the test can fail)."""
    from mesh_gen.sieve import sample_diameters

    d = sample_diameters(np.random.default_rng(5), 0.02, 0.004, 0.016, 0.5)
    assert d.size > 5000
    assert kstest(d, lambda s: number_cdf(s, 0.004, 0.016, 0.5)).pvalue > 0.01
    wrong = sample_diameters(np.random.default_rng(5), 0.02, 0.004, 0.016, 1.5)
    assert kstest(wrong, lambda s: number_cdf(s, 0.004, 0.016, 0.5)).pvalue < 1e-6


def test_placed_sizes_follow_fuller(prism):
    d = prism.particles.diameter[prism.particles.diameter > 0]
    assert d.min() >= 0.02 and d.max() <= 0.04
    assert kstest(d, lambda s: number_cdf(s, 0.02, 0.04, 0.5)).pvalue > 0.01
    # placed volume = (1 - F(d0)) v_a V, less than one largest particle
    v = np.sum(np.pi / 6 * d**3)
    target = (1 - 0.5**0.5) * 0.6 * 0.3 * 0.12 * 0.1
    assert target - np.pi / 6 * 0.04**3 <= v <= target


def test_seed_fingerprint(prism):
    again = build_mesh(case("prism"))
    assert again.fingerprint == prism.fingerprint
    np.testing.assert_array_equal(again.particles.coords, prism.particles.coords)
    other = build_mesh(case("prism", seed=2))
    assert other.fingerprint != prism.fingerprint
    assert len(prism.fingerprint) == 64


def test_terzaghi_prism_speed():
    c = Case.from_text(
        prism_mesh_toml((0.1, 0.1, 0.5), seed=1, d_min=0.01, d_max=0.02, volume_fraction=0.56)
    )
    t0 = time.perf_counter()
    mesh = build_mesh(c)
    seconds = time.perf_counter() - t0
    assert 500 < mesh.metadata["n_aggregates"] < 800  # the paper's deck: 627
    assert seconds < 30.0
    np.testing.assert_allclose(mesh.tets.volume.sum(), 0.005, rtol=1e-12)
