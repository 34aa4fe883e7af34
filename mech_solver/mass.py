"""Lumped particle masses and the stable explicit time step.

Mass (Eqs. 9-10): each rigid cell ``I`` of volume ``V_I`` and second moment
``S_I = int (x - x_I)(x - x_I)^T dV`` about its node (``Particles``) has the
exact rigid-body mass matrix about the node::

    [ rho V 1          -rho V [a]x ]      a = cell centroid - node
    [ rho V [a]x        rho (tr S 1 - S) ]

We lump it to its diagonal: translational mass ``m = rho_s V`` on the three
translations and ``J_ii = rho_s (tr S - S_ii)`` on the three rotations, i.e.
the inertia about the node *including* the parallel-axis part of the offset
``a`` (``S`` is taken about the node), but without the translation-rotation
coupling ``rho V [a]x`` and without the products of inertia. This is the
diagonal mass an explicit code needs (constrained components stay
independent, the half kick is a multiply); Abaqus/Explicit user elements,
which the paper used, also carry a diagonal lumped mass. The kinetic energy
reported is ``sum 1/2 M_ii v_i^2`` with this same mass, so the energy balance
is exact for the integrated system.

Mass scaling: an optional uniform factor ``s >= 1`` on all masses and
inertias (quasi-static runs); it raises the stable step by ``sqrt(s)`` and is
reported as added mass.

Stable step: for the undamped central-difference scheme ``dt <= 2 / omega_max``
with ``omega_max^2`` the largest eigenvalue of ``M^-1 K`` of the elastic
lattice (Eq. 2 stiffness, the largest the law ever reaches: softening,
unloading and friction are softer; the solver raises the normal modulus to
``max(1, k_d, H_c0, H_c1) E0`` when a case sets a compaction modulus above
E0). We compute it with Lanczos (ARPACK) on
``M^-1/2 K M^-1/2`` applied through the elastic force kernel, with a power
iteration fallback. With mass-proportional damping ``c`` [1/s], the limit is
``(2 / omega_max)(sqrt(1 + xi^2) - xi)`` with ``xi = c / (2 omega_max)``.
"""

from __future__ import annotations

import numpy as np


def lumped_mass(particles, rho_s: float, mass_scale: float = 1.0) -> np.ndarray:
    """Diagonal mass of every particle's six dofs.

    Parameters
    ----------
    particles : mesh_gen.mesh.Particles
    rho_s : solid density [kg/m^3]
    mass_scale : uniform mass-scaling factor [-], >= 1

    Returns
    -------
    (n_particles, 6) float64: m [kg] (x3) then J_xx, J_yy, J_zz [kg m^2] about the node.
    """
    if mass_scale < 1.0:
        raise ValueError(f"mass_scale must be >= 1, got {mass_scale}")
    vol = particles.cell_volume
    S = particles.cell_second_moment
    trS = np.trace(S, axis1=1, axis2=2)
    m = np.empty((particles.n, 6))
    m[:, 0:3] = (rho_s * vol)[:, None]
    diagS = np.diagonal(S, axis1=1, axis2=2)
    m[:, 3:6] = rho_s * (trS[:, None] - diagS)
    m *= mass_scale
    bad = np.flatnonzero(~(m > 0.0).all(axis=1))
    if bad.size:
        raise ValueError(
            f"{bad.size} particle(s) have zero or negative mass/inertia (e.g. particle {bad[0]}: "
            f"cell_volume={vol[bad[0]]:g} m^3); the mesh has empty cells"
        )
    return m


def omega_max_squared(apply_K, mass: np.ndarray, rng_seed: int = 0, tol: float = 1e-4) -> float:
    """Largest eigenvalue of M^-1 K [1/s^2] for a linear force operator.

    Parameters
    ----------
    apply_K : callable (n_particles, 6) -> (n_particles, 6), x -> K x (minus the elastic force)
    mass : (n_particles, 6) diagonal mass
    """
    n = mass.size
    s = 1.0 / np.sqrt(mass.reshape(-1))

    def op(y):
        return s * apply_K((s * y).reshape(mass.shape)).reshape(-1)

    try:
        from scipy.sparse.linalg import ArpackNoConvergence, LinearOperator, eigsh

        A = LinearOperator((n, n), matvec=op, dtype=np.float64)
        v0 = np.random.default_rng(rng_seed).standard_normal(n)
        try:
            lam = eigsh(
                A,
                k=1,
                which="LA",
                tol=tol,
                v0=v0,
                ncv=min(n, 24),
                maxiter=max(300, n),
                return_eigenvectors=False,
            )
            return float(lam[0])
        except ArpackNoConvergence as exc:
            if len(exc.eigenvalues):
                return float(np.max(exc.eigenvalues)) * 1.05
    except ImportError:  # pragma: no cover - scipy is a dependency
        pass
    # power iteration fallback (Rayleigh quotient, approaches from below: pad by 5%)
    x = np.random.default_rng(rng_seed).standard_normal(n)
    x /= np.linalg.norm(x)
    lam = 0.0
    for _ in range(200):
        y = op(x)
        lam = float(x @ y)
        ny = np.linalg.norm(y)
        if ny == 0.0:
            break
        x = y / ny
    return lam * 1.05


def critical_time_step(omega2: float, mass_damping: float = 0.0) -> float:
    """Central-difference stability limit [s] for omega_max^2 [1/s^2] and damping c [1/s]."""
    if omega2 <= 0.0:
        return np.inf
    w = np.sqrt(omega2)
    xi = mass_damping / (2.0 * w)
    return float(2.0 / w * (np.sqrt(1.0 + xi * xi) - xi))
