"""Naive numpy twins of the mechanical kinematics kernels (mech_solver.kinematics,
mech_solver.facet_forces), written for clarity, not speed: one facet at a time
with np.cross, so that an index or sign slip in the kernels shows up as a
mismatch.
"""

from __future__ import annotations

import numpy as np


def facet_jump(coords, facet_particles, centroid, dof):
    """[[u]] = u_J + theta_J x (c - x_J) - u_I - theta_I x (c - x_I), (n_facets, 3) [m]."""
    out = np.empty((facet_particles.shape[0], 3))
    for k, (i, j) in enumerate(facet_particles):
        c = centroid[k]
        ui = dof[i, :3] + np.cross(dof[i, 3:], c - coords[i])
        uj = dof[j, :3] + np.cross(dof[j, 3:], c - coords[j])
        out[k] = uj - ui
    return out


def facet_strains(coords, facet_particles, centroid, normal, m, l, ell, dof):
    """Eq. 1: (e_N, e_M, e_L) per facet [-]."""
    jump = facet_jump(coords, facet_particles, centroid, dof)
    return (
        np.stack(
            [
                np.einsum("ki,ki->k", normal, jump),
                np.einsum("ki,ki->k", m, jump),
                np.einsum("ki,ki->k", l, jump),
            ],
            axis=1,
        )
        / ell[:, None]
    )


def tet_volumetric_strain(coords, tet_nodes, dof):
    """Trace of the displacement gradient of the linear tet through its four nodes [-].

    Solves X G = U for the gradient with X the edge vectors and U the
    displacement differences (an independent route from the shape functions).
    """
    out = np.empty(tet_nodes.shape[0])
    for t, nodes in enumerate(tet_nodes):
        X = coords[nodes[1:]] - coords[nodes[0]]
        U = dof[nodes[1:], :3] - dof[nodes[0], :3]
        G = np.linalg.solve(X, U)  # G[i, j] = d u_j / d x_i
        out[t] = np.trace(G)
    return out


def elastic_particle_forces(
    coords,
    facet_particles,
    centroid,
    normal,
    m,
    l,
    ell,
    area,
    E_N,
    E_T,
    dof,
    pressure=None,
    biot=0.0,
):
    """Forces and moments on every particle from elastic facets (Eqs. 2, 8-10), (n_p, 6).

    Facet k applies +A t_total at its centroid to particle I and -A t_total to J,
    with t_total = t - b p n (p of tet k // 12).
    """
    e = facet_strains(coords, facet_particles, centroid, normal, m, l, ell, dof)
    f = np.zeros((coords.shape[0], 6))
    for k, (i, j) in enumerate(facet_particles):
        t = E_N * e[k, 0] * normal[k] + E_T * e[k, 1] * m[k] + E_T * e[k, 2] * l[k]
        if pressure is not None:
            t = t - biot * pressure[k // 12] * normal[k]
        F = area[k] * t
        c = centroid[k]
        f[i, :3] += F
        f[i, 3:] += np.cross(c - coords[i], F)
        f[j, :3] -= F
        f[j, 3:] -= np.cross(c - coords[j], F)
    return f
