"""Uncracked storage of one side of a flow element (paper Eq. 11).

The increment of fluid content is ``zeta = b e_v + p / M_b`` (Biot); the fluid
volume (at reference density) stored in the pyramid ``V_i`` changes at the rate
``(b de_v/dt + dp/dt / M_b) V_i`` [m^3/s]. Backward Euler over a step of
``dt`` stores ``V_i [b (e_v^{n+1} - e_v^n) + (p^{n+1} - p^n) / M_b]`` [m^3],
which is the exact change of the state function ``V_i zeta``, so the discrete
scheme conserves fluid mass to solver tolerance.

With ``[flow] crack_storage = "once"`` the strain term loses the crack's
opening, :func:`crack_strain_overlap` (docs/flow-solver.md).
"""

from __future__ import annotations

from dataclasses import dataclass

from numba import njit

from ..config import NJIT


@dataclass(frozen=True)
class StorageParams:
    """Poroelastic storage constants (the paper's Table 1)."""

    #: Biot coefficient b [-]
    b: float
    #: Biot modulus M_b [Pa]
    M_b: float


@njit(**NJIT)
def uncracked_capacity(volume, inv_M_b):
    """d(stored volume)/dp of the uncracked pyramid, V_i / M_b [m^3/Pa] (Eq. 11)."""
    return volume * inv_M_b


@njit(**NJIT)
def uncracked_strain_storage(volume, b, e_v_new, e_v_old):
    """Fluid volume drawn in by the solid's volumetric strain, b V_i de_v [m^3] (Eq. 11).

    Volumetric strain is tension positive: an expanding solid (de_v > 0)
    makes room for fluid, which enters the pyramid (or its pressure drops).
    """
    return b * volume * (e_v_new - e_v_old)


@njit(**NJIT)
def fluid_content(volume, b, e_v, p, p_0, inv_M_b):
    """Uncracked fluid content V_i zeta = V_i [b e_v + (p - p_0) / M_b] [m^3] (Eq. 11)."""
    return volume * (b * e_v + (p - p_0) * inv_M_b)


@njit(**NJIT)
def crack_strain_overlap(b, crack_volume_new, crack_volume_old):
    """The part of ``b V_i de_v`` that is a crack opening, b (V_c^{n+1} - V_c^n) [m^3].

    The tet's volumetric strain comes from the particle displacements, so it
    holds the volume of the cracks that open inside the tet; the storage
    ``b V_i de_v + r dV_c`` (Eqs. 11, 13) counts that volume twice.
    ``[flow] crack_storage = "once"`` subtracts this term from the strain term,
    storing ``b (V_i de_v - dV_c) + r dV_c``.
    """
    return b * (crack_volume_new - crack_volume_old)
