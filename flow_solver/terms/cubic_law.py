"""Crack permeability by the cubic (Poiseuille) law, two sides in series (Eqs. 14-15).

Each side ``i`` of a flow element carries a channel flow through its three
sub-parallel facets: a facet whose intersection with the face ``A_0`` has
length ``l_fj`` and whose normal opening is ``delta_Nj`` passes
``l_fj delta_Nj^3 / (12 mu) * grad p``; the side's crack conductance is
``I_ci = sum_j l_fj <delta_Nj^i>^3`` [m^4]. The two sides lie in series over
the lengths ``l_1 = g_1 l`` and ``l_2 = g_2 l``, so

    A kappa_c = 1/12 (g_1 / I_c1 + g_2 / I_c2)^-1 = I_c1 I_c2 / (12 (g_1 I_c2 + g_2 I_c1))   [m^4].

The paper prints Eq. 15 with the weights swapped (``g_2 / I_c1 + g_1 / I_c2``);
a resistance in series is proportional to its own length, so ``"lengths"``
(above) is the default and ``"paper"`` the printed form; both agree when the
two sides are cracked alike.

Zero-opening limits are exact: a side with ``I_ci = 0`` blocks the crack path,
``kappa_c = 0``, without a division by zero. A boundary-layer element has no
side 2 (``g_2 = 0``): its crack path is side 1 alone, ``A kappa_c = I_c1 /
(12 g_1)``.
"""

from __future__ import annotations

from numba import njit

from ..config import NJIT

#: series weighting of the two sides
SERIES_LENGTHS = 0
SERIES_PAPER = 1
SERIES_MODES = {"lengths": SERIES_LENGTHS, "paper": SERIES_PAPER}


@njit(**NJIT)
def side_conductance(facet_length_1, facet_length_2, facet_length_3, open_1, open_2, open_3):
    """I_ci = sum_j l_fj <delta_Nj>^3 [m^4] over the side's three facets (Eq. 15).

    Openings must already be the positive parts (see ``crack_storage.positive_opening``).
    """
    return facet_length_1 * open_1**3 + facet_length_2 * open_2**3 + facet_length_3 * open_3**3


@njit(**NJIT)
def crack_conductance_area(I_c1, I_c2, g_1, g_2, one_sided, series_mode):
    """A kappa_c [m^4]: the crack part of the element's permeability times its area (Eq. 15).

    Parameters
    ----------
    I_c1, I_c2 : float
        Side conductances sum_j l_fj delta_Nj^3 [m^4].
    g_1, g_2 : float
        Length proportions l_i / l [-].
    one_sided : bool
        A boundary-layer element (no side 2).
    series_mode : int
        ``SERIES_LENGTHS`` (resistance of side i proportional to g_i) or
        ``SERIES_PAPER`` (Eq. 15 as printed).

    Returns
    -------
    float
        A kappa_c [m^4]; 0 when either side is closed.
    """
    if one_sided:
        if I_c1 <= 0.0 or g_1 <= 0.0:
            return 0.0
        return I_c1 / (12.0 * g_1)
    if I_c1 <= 0.0 or I_c2 <= 0.0:
        return 0.0
    if series_mode == SERIES_PAPER:
        w_1, w_2 = g_2, g_1
    else:
        w_1, w_2 = g_1, g_2
    return I_c1 * I_c2 / (12.0 * (w_1 * I_c2 + w_2 * I_c1))


@njit(**NJIT)
def crack_permeability(I_c1, I_c2, g_1, g_2, area, one_sided, series_mode):
    """kappa_c [m^2] of Eq. 15 (0 for a zero projected area)."""
    if area <= 0.0:
        return 0.0
    return crack_conductance_area(I_c1, I_c2, g_1, g_2, one_sided, series_mode) / area
