"""Rigid-cell kinematics: facet displacement jumps, facet strains (Eq. 1), tet volumetric strain.

Each particle ``I`` carries six degrees of freedom, stored as one row of
``dof`` (n_particles, 6): translations ``u_I`` [m] in columns 0-2 and small
rotations ``theta_I`` [rad] in columns 3-5. The cell moves rigidly, so the
point ``x`` of cell ``I`` moves by ``u_I + theta_I x (x - x_I)``.

Facet ``k`` between particles ``I`` and ``J`` (``Facets.particles[k]``) with
centroid ``c`` has the displacement jump (mesh contract, ``mesh_gen/mesh.py``)::

    [[u]] = u_J + theta_J x (c - x_J) - u_I - theta_I x (c - x_I)

and the strains of Eq. 1 (Cusatis et al. 2011, Part I, Eq. 4)::

    e_N = n . [[u]] / ell,   e_M = m . [[u]] / ell,   e_L = l . [[u]] / ell

with ``n`` the unit edge direction I -> J (``Facets.normal``), ``m``, ``l = n x m``
the in-plane pair and ``ell`` the edge length. Positive ``e_N`` opens the facet.

Two volumetric measures of tet ``t`` come from the constant displacement
gradient ``H = sum_a u_a (x) grad N_a`` of the linear tetrahedron through its
four nodes:

* the linearised volumetric strain ``e_V = tr H = sum_a u_a . grad N_a``, which
  the flow coupling (Eq. 11, the storage ``b V de_V``) and the results use;
* the relative change of the current volume, ``(V - V0) / V0 = det(I + H) - 1
  = tr H + I_2(H) + det H`` (exact for the tet's four nodes; ``I_2`` the sum of
  the principal 2 x 2 minors), which the compaction law (Eq. 6) receives and
  divides by 3 (C2011's ``e_V = (V - V0) / (3 V0)``).

They differ at second order: a hydrostatic ``e`` per axis gives ``3 e`` and
``(1 + e)^3 - 1`` (-0.15 and -0.1426 at ``e = -0.05``).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from .config import NJIT_PARALLEL, NJIT_SERIAL


@njit(inline="always", **NJIT_SERIAL)
def _jump(dof, coords, i, j, cx, cy, cz):
    """Displacement jump [m] at the point (cx, cy, cz) between cells i and j."""
    rix = cx - coords[i, 0]
    riy = cy - coords[i, 1]
    riz = cz - coords[i, 2]
    rjx = cx - coords[j, 0]
    rjy = cy - coords[j, 1]
    rjz = cz - coords[j, 2]
    # theta x r for both cells
    ti0 = dof[i, 3]
    ti1 = dof[i, 4]
    ti2 = dof[i, 5]
    tj0 = dof[j, 3]
    tj1 = dof[j, 4]
    tj2 = dof[j, 5]
    jx = (dof[j, 0] + tj1 * rjz - tj2 * rjy) - (dof[i, 0] + ti1 * riz - ti2 * riy)
    jy = (dof[j, 1] + tj2 * rjx - tj0 * rjz) - (dof[i, 1] + ti2 * rix - ti0 * riz)
    jz = (dof[j, 2] + tj0 * rjy - tj1 * rjx) - (dof[i, 2] + ti0 * riy - ti1 * rix)
    return jx, jy, jz


@njit(**NJIT_PARALLEL)
def _facet_strains(dof, coords, facet_particles, centroid, normal, m, ell, out):
    """Strains (e_N, e_M, e_L) [-] of every facet into ``out`` (n_facets, 3)."""
    for k in prange(facet_particles.shape[0]):
        jx, jy, jz = _jump(
            dof,
            coords,
            facet_particles[k, 0],
            facet_particles[k, 1],
            centroid[k, 0],
            centroid[k, 1],
            centroid[k, 2],
        )
        nx, ny, nz = normal[k, 0], normal[k, 1], normal[k, 2]
        mx, my, mz = m[k, 0], m[k, 1], m[k, 2]
        lx = ny * mz - nz * my
        ly = nz * mx - nx * mz
        lz = nx * my - ny * mx
        inv = 1.0 / ell[k]
        out[k, 0] = (nx * jx + ny * jy + nz * jz) * inv
        out[k, 1] = (mx * jx + my * jy + mz * jz) * inv
        out[k, 2] = (lx * jx + ly * jy + lz * jz) * inv


@njit(**NJIT_PARALLEL)
def _tet_volumetric_strain(dof, tet_nodes, shape_gradients, out):
    """e_V [-] of every linear tet into ``out`` (n_tets,)."""
    for t in prange(tet_nodes.shape[0]):
        s = 0.0
        for a in range(4):
            p = tet_nodes[t, a]
            s += (
                dof[p, 0] * shape_gradients[t, 3 * a]
                + dof[p, 1] * shape_gradients[t, 3 * a + 1]
                + dof[p, 2] * shape_gradients[t, 3 * a + 2]
            )
        out[t] = s


@njit(inline="always", **NJIT_SERIAL)
def _tet_volume_change(dof, tet_nodes, shape_gradients, t):
    """(tr H, det(I + H) - 1) [-] of tet t: linearised strain and relative volume change."""
    h00 = h01 = h02 = h10 = h11 = h12 = h20 = h21 = h22 = 0.0
    for a in range(4):
        p = tet_nodes[t, a]
        gx = shape_gradients[t, 3 * a]
        gy = shape_gradients[t, 3 * a + 1]
        gz = shape_gradients[t, 3 * a + 2]
        ux = dof[p, 0]
        uy = dof[p, 1]
        uz = dof[p, 2]
        h00 += ux * gx
        h01 += ux * gy
        h02 += ux * gz
        h10 += uy * gx
        h11 += uy * gy
        h12 += uy * gz
        h20 += uz * gx
        h21 += uz * gy
        h22 += uz * gz
    trace = h00 + h11 + h22
    # det(I + H) - 1 = tr H + I_2(H) + det H, summed without the cancellation of det - 1
    minors = (h11 * h22 - h12 * h21) + (h00 * h22 - h02 * h20) + (h00 * h11 - h01 * h10)
    det = (
        h00 * (h11 * h22 - h12 * h21)
        - h01 * (h10 * h22 - h12 * h20)
        + h02 * (h10 * h21 - h11 * h20)
    )
    return trace, trace + minors + det


@njit(**NJIT_PARALLEL)
def _tet_volume_changes(dof, tet_nodes, shape_gradients, out):
    """(V - V0) / V0 [-] of every linear tet into ``out`` (n_tets,)."""
    for t in prange(tet_nodes.shape[0]):
        out[t] = _tet_volume_change(dof, tet_nodes, shape_gradients, t)[1]


def tet_shape_gradients(coords: np.ndarray, tet_nodes: np.ndarray) -> np.ndarray:
    """Gradients of the four linear shape functions of every tet.

    Parameters
    ----------
    coords : (n_particles, 3) node positions [m]
    tet_nodes : (n_tets, 4) node ids

    Returns
    -------
    (n_tets, 12) float64: ``grad N_a`` [1/m] of node ``a`` in columns ``3a:3a+3``.
    """
    x = coords[tet_nodes]  # (n_tets, 4, 3)
    edges = x[:, 1:, :] - x[:, :1, :]  # rows x_a - x_0, a = 1..3
    det = np.linalg.det(edges)
    if np.any(np.abs(det) <= 1e-300):
        raise ValueError("degenerate tet (zero volume) in the mesh")
    inv = np.linalg.inv(edges)  # columns are grad N_1..3
    g = np.empty((tet_nodes.shape[0], 4, 3))
    g[:, 1:, :] = np.transpose(inv, (0, 2, 1))
    g[:, 0, :] = -g[:, 1:, :].sum(axis=1)
    return np.ascontiguousarray(g.reshape(-1, 12))


def _as_dof(dof: np.ndarray, n: int) -> np.ndarray:
    dof = np.ascontiguousarray(dof, dtype=np.float64)
    if dof.shape != (n, 6):
        raise ValueError(f"dof must have shape ({n}, 6) (u, theta per particle), got {dof.shape}")
    return dof


def facet_strains(mesh, dof: np.ndarray) -> np.ndarray:
    """Facet strains of Eq. 1 for the particle motion ``dof``.

    Parameters
    ----------
    mesh : mesh_gen.mesh.Mesh
    dof : (n_particles, 6) translations [m] and small rotations [rad]

    Returns
    -------
    (n_facets, 3) float64: e_N, e_M, e_L [-].
    """
    p, f = mesh.particles, mesh.facets
    dof = _as_dof(dof, p.n)
    out = np.empty((f.n, 3))
    _facet_strains(dof, p.coords, f.particles, f.centroid, f.normal, f.m, f.edge_length, out)
    return out


def tet_volumetric_strain(
    mesh, dof: np.ndarray, shape_gradients: np.ndarray | None = None
) -> np.ndarray:
    """Linearised volumetric strain e_V = tr H [-] of every tet (linear tet through its four
    nodes; the flow coupling's measure, :func:`tet_volume_change` is the compaction law's).

    Parameters
    ----------
    mesh : mesh_gen.mesh.Mesh
    dof : (n_particles, 6) translations [m] and small rotations [rad] (rotations unused)
    shape_gradients : optional (n_tets, 12) from :func:`tet_shape_gradients`

    Returns
    -------
    (n_tets,) float64
    """
    return _per_tet(_tet_volumetric_strain, mesh, dof, shape_gradients)


def _per_tet(kernel, mesh, dof, shape_gradients) -> np.ndarray:
    """One value per tet from ``kernel(dof, tet_nodes, shape_gradients, out)``."""
    dof = _as_dof(dof, mesh.particles.n)
    if shape_gradients is None:
        shape_gradients = tet_shape_gradients(mesh.particles.coords, mesh.tets.nodes)
    out = np.empty(mesh.tets.n)
    kernel(dof, mesh.tets.nodes, shape_gradients, out)
    return out


def tet_volume_change(
    mesh, dof: np.ndarray, shape_gradients: np.ndarray | None = None
) -> np.ndarray:
    """Relative change of the current volume ``(V - V0) / V0`` [-] of every tet.

    The exact volume of the tet through the four displaced nodes (rotations
    unused); the compaction law's e_V is one third of it. Arguments as
    :func:`tet_volumetric_strain`; returns (n_tets,) float64.
    """
    return _per_tet(_tet_volume_changes, mesh, dof, shape_gradients)
