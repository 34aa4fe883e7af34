"""The elastic lattice as a sparse matrix: facet strains ``e = B d``, stiffness ``K = B^T W B``.

For the drained virtual tests of :mod:`coupler_cli.calibrate.virtual` the facet law is
its elastic part (Eq. 2: ``t_N = E0 e_N``, ``t_M = E_T e_M``, ``t_L = E_T e_L``,
``E_T = alpha E0``), and every test is a linear problem: a quasi-static damped
explicit run would only approach the solution that one sparse solve gives exactly.

Eq. 1 row by row (mesh contract, ``docs/mech-solver.md``): with
``[[u]] = u_J + theta_J x r_J - u_I - theta_I x r_I``, ``r_X = c - x_X``, and
``a . (theta x r) = theta . (r x a)``, the strain along the unit vector ``a``
(``n``, ``m`` or ``l = n x m``) is

    e_a = (a . u_J + (r_J x a) . theta_J - a . u_I - (r_I x a) . theta_I) / ell

so each facet gives three rows of 12 entries of the (3 n_facets, 6 n_particles)
strain matrix ``B`` (dof ``6 p + c``: ``ux uy uz rx ry rz`` of particle ``p``). The
elastic energy is ``sum_k A ell e . D e / 2`` with ``D = diag(E0, E_T, E_T)``
(``docs/mech-solver.md``, Energy), hence ``K = B^T diag(A ell D) B`` and the
internal force ``-K d``, which is what
:meth:`mech_solver.facet_forces.FacetSystem.elastic_forces` returns for the same
moduli (``tests/test_calibrate_measure.py`` checks both to round-off).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp


@dataclass(frozen=True)
class Lattice:
    """The elastic lattice of a mesh: strain operator and facet weights."""

    #: (3 n_facets, 6 n_particles) CSR: facet strains (e_N, e_M, e_L of facet k in rows
    #: 3k..3k+2) from the dofs [-/m, -/rad]
    B: sp.csr_matrix
    #: (n_facets, 3) facet frames n, m, l [-] (n along the edge I -> J)
    frame: np.ndarray
    #: (n_facets,) projected area times edge length A ell [m^3]; sum / 3 = volume
    weight: np.ndarray
    #: (n_facets,) edge length ell [m]
    edge_length: np.ndarray
    #: (n_particles, 3) node positions [m]
    coords: np.ndarray

    @property
    def n_dofs(self) -> int:
        return self.B.shape[1]

    @property
    def volume(self) -> float:
        """The lattice's volume ``sum A ell / 3`` [m^3] (the specimen's, mesh contract)."""
        return float(self.weight.sum() / 3.0)

    def stiffness(self, E0: float, alpha: float) -> sp.csc_matrix:
        """K = B^T diag(A ell D) B [N/m, N, N m], (6 n_p, 6 n_p) CSC, symmetric."""
        w = self.weight[:, None] * np.array([E0, alpha * E0, alpha * E0])
        return (self.B.T @ sp.diags(w.ravel()) @ self.B).tocsc()

    def tractions(self, dof: np.ndarray, E0: float, alpha: float) -> np.ndarray:
        """(n_facets, 3) elastic tractions t_N, t_M, t_L [Pa] of the dofs (n_p, 6)."""
        e = (self.B @ np.ravel(dof)).reshape(-1, 3)
        return e * np.array([E0, alpha * E0, alpha * E0])

    def mean_stress(self, dof: np.ndarray, E0: float, alpha: float) -> np.ndarray:
        """Volume-average stress (1/V) sum_k A ell n_k (x) t_k [Pa], (3, 3), symmetrised.

        ``t_k = t_N n + t_M m + t_L l`` is the facet's traction vector. For a lattice in
        equilibrium under forces at its boundary this equals (1/V) sum_b x_b (x) f_b
        over the support reactions (the virtual work of an affine motion), so it is the
        stress a testing machine would read; the skew part balances the reaction moments
        and is dropped.
        """
        t = self.tractions(dof, E0, alpha)
        tvec = np.einsum("ka,kaj->kj", t, self.frame)
        s = np.einsum("k,ki,kj->ij", self.weight, self.frame[:, 0], tvec) / self.volume
        return 0.5 * (s + s.T)


def lattice(mesh) -> Lattice:
    """The :class:`Lattice` of a ``mesh_gen.mesh.Mesh`` (vectorised, no loop over facets)."""
    f = mesh.facets
    x = mesh.particles.coords
    nf = f.n
    frame = np.stack([f.normal, f.m, np.cross(f.normal, f.m)], axis=1)  # (nf, 3, 3)
    I, J = f.particles[:, 0], f.particles[:, 1]
    rI = f.centroid - x[I]
    rJ = f.centroid - x[J]
    inv = (1.0 / f.edge_length)[:, None, None]
    # (nf, 3 rows a, 12 entries): u_I, theta_I, u_J, theta_J
    vals = (
        np.concatenate(
            [-frame, -np.cross(rI[:, None, :], frame), frame, np.cross(rJ[:, None, :], frame)],
            axis=2,
        )
        * inv
    )
    cols = np.concatenate(
        [6 * I[:, None] + np.arange(6), 6 * J[:, None] + np.arange(6)], axis=1
    )  # (nf, 12)
    cols = np.broadcast_to(cols[:, None, :], (nf, 3, 12))
    rows = np.broadcast_to(np.arange(3 * nf).reshape(nf, 3, 1), (nf, 3, 12))
    B = sp.csr_matrix((vals.ravel(), (rows.ravel(), cols.ravel())), shape=(3 * nf, 6 * x.shape[0]))
    return Lattice(
        B=B,
        frame=np.ascontiguousarray(frame),
        weight=f.projected_area * f.edge_length,
        edge_length=f.edge_length,
        coords=x,
    )
