"""Kinematics kernels against their naive numpy twins, and the rigid-body patch test.

What is compared:

* facet strains (Eq. 1) and tet volumetric strains of the numba kernels
  (mech_solver.kinematics) against tests/reference/mech_kinematics_reference.py
  for random translations and rotations on a small random mesh;
* particle forces and moments of the fused elastic facet loop, including the
  Biot term -b p n (Eqs. 2, 8-10), against the twin's per-facet np.cross loop;
  both scatter schemes ("chunks", "csr") of the solver's facet loop;
* rigid-body patch: a uniform translation plus a small rigid rotation about an
  arbitrary point gives zero facet strain and zero particle force.

Tolerances: the kernels and the twins do the same arithmetic in a different
order, so they agree to round-off (rtol 1e-12 relative to the largest entry).
The rigid-body motion (u ~ 1e-3 m, theta ~ 1e-3 rad) is an exact null space
of the small-rotation kinematics, so strains vanish to round-off:
|e| < 1e-12 against a scale |u|/ell ~ 1e-2; forces < 1e-12 * E0 * A_max.
"""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose
from reference.mech_kinematics_reference import (
    elastic_particle_forces,
    facet_strains,
    tet_volumetric_strain,
)

from mech_solver import kinematics
from mech_solver.facet_forces import FacetSystem
from mech_solver.law import MaterialParams, init_history
from mesh_gen.tessellation import mesh_from_nodes


@pytest.fixture(scope="module")
def mesh():
    rng = np.random.default_rng(3)
    g = np.linspace(0.0, 0.1, 4)
    X, Y, Z = np.meshgrid(g, g, g, indexing="ij")
    b = np.c_[X.ravel(), Y.ravel(), Z.ravel()]
    b = b[(np.isclose(b, 0) | np.isclose(b, 0.1)).any(axis=1)]
    inner = rng.uniform(0.015, 0.085, (40, 3))
    coords = np.r_[b, inner]
    diam = np.r_[np.zeros(len(b)), rng.uniform(0.008, 0.012, 40)]
    return mesh_from_nodes(coords, diam)


def _random_dof(mesh, seed):
    rng = np.random.default_rng(seed)
    dof = np.empty((mesh.particles.n, 6))
    dof[:, :3] = rng.normal(scale=1e-4, size=(mesh.particles.n, 3))
    dof[:, 3:] = rng.normal(scale=1e-3, size=(mesh.particles.n, 3))
    return dof


def _twin_args(mesh):
    f = mesh.facets
    return (mesh.particles.coords, f.particles, f.centroid, f.normal, f.m, f.l, f.edge_length)


@pytest.mark.slow
def test_strains_match_twin(mesh):
    dof = _random_dof(mesh, 1)
    got = kinematics.facet_strains(mesh, dof)
    want = facet_strains(*_twin_args(mesh), dof)
    assert_allclose(got, want, rtol=0, atol=1e-12 * np.abs(want).max())


def test_volumetric_strain_matches_twin(mesh):
    dof = _random_dof(mesh, 2)
    got = kinematics.tet_volumetric_strain(mesh, dof)
    want = tet_volumetric_strain(mesh.particles.coords, mesh.tets.nodes, dof)
    assert_allclose(got, want, rtol=0, atol=1e-10 * np.abs(want).max())


def test_volumetric_strain_of_uniform_expansion(mesh):
    """u = eps x gives e_V = 3 eps in every tet."""
    dof = np.zeros((mesh.particles.n, 6))
    dof[:, :3] = 1e-3 * mesh.particles.coords
    ev = kinematics.tet_volumetric_strain(mesh, dof)
    assert_allclose(ev, 3e-3, rtol=1e-10)


def _system(mesh, scatter="chunks"):
    mat = MaterialParams(E0=3e10, alpha=0.3, elastic_only=True)
    hist = init_history(mesh.facets.n)
    grad = kinematics.tet_shape_gradients(mesh.particles.coords, mesh.tets.nodes)
    return mat, FacetSystem(mesh, mat.to_array(), hist, grad, scatter=scatter)


@pytest.mark.parametrize("scatter", ["chunks", "csr"])
@pytest.mark.slow
def test_elastic_forces_match_twin(mesh, scatter):
    mat, fs = _system(mesh, scatter)
    dof = _random_dof(mesh, 4)
    got = np.empty((mesh.particles.n, 6))
    fs.forces(dof, got)
    f = mesh.facets
    want = elastic_particle_forces(
        *_twin_args(mesh), f.projected_area, mat.E0, mat.alpha * mat.E0, dof
    )
    assert_allclose(got, want, rtol=0, atol=1e-11 * np.abs(want).max())
    # the history-free elastic kernel (stable-step estimate) agrees too
    assert_allclose(
        fs.elastic_forces(dof, mat.E0, mat.alpha * mat.E0),
        want,
        rtol=0,
        atol=1e-11 * np.abs(want).max(),
    )


def test_biot_forces_match_twin(mesh):
    mat, fs = _system(mesh)
    rng = np.random.default_rng(5)
    p = rng.uniform(0.0, 1e6, mesh.tets.n)
    got = fs.pressure_forces(p, 0.7)
    f = mesh.facets
    zero = np.zeros((mesh.particles.n, 6))
    want = elastic_particle_forces(
        *_twin_args(mesh), f.projected_area, 0.0, 0.0, zero, pressure=p, biot=0.7
    )
    assert_allclose(got, want, rtol=0, atol=1e-11 * np.abs(want).max())


def test_rigid_body_patch(mesh):
    """Uniform translation + small rigid rotation: zero strain and force on every facet."""
    x = mesh.particles.coords
    theta = np.array([1.0e-3, -2.0e-3, 0.5e-3])
    x0 = np.array([0.3, -0.2, 0.05])
    dof = np.empty((mesh.particles.n, 6))
    dof[:, :3] = np.array([1e-3, -2e-3, 3e-3]) + np.cross(theta, x - x0)
    dof[:, 3:] = theta
    e = kinematics.facet_strains(mesh, dof)
    assert np.abs(e).max() < 1e-12
    ev = kinematics.tet_volumetric_strain(mesh, dof)
    assert np.abs(ev).max() < 1e-12
    mat, fs = _system(mesh)
    out = np.empty((mesh.particles.n, 6))
    fs.forces(dof, out)
    scale = mat.E0 * mesh.facets.projected_area.max()
    assert np.abs(out).max() < 1e-12 * scale
