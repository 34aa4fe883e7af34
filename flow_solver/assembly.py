"""Assembly of the element residuals and Jacobians (Eqs. 19-27) into CSR.

Sub-steps, each testable alone:

* :func:`build_pattern` -- once per BC layout: which nodes are unknowns,
  which elements take part, the CSR pattern of the Jacobian and, for every
  element, the positions of its four entries in ``csr.data`` (the triplets
  ``(rows, cols)`` are made once; only the values are refilled).
* :func:`crack_state` -- when openings change: crack volumes V_ci (Eq. 13)
  and crack conductances A kappa_c (Eq. 15) of every element.
* :func:`assemble` -- every Newton iteration: residual ``R`` (Eq. 25 in
  backward-Euler form), Jacobian values (Eq. 26) and element fluxes, one numba
  loop over the elements.

The backward-Euler residual of node ``i`` (volumes at reference density)::

    R_i = sum_e [ storage_i^e / dt + (+/-) Q_e ] - (prescribed inflow)

with, for the element side ``i`` ("full" two-sided variant, Eqs. 20, 22)::

    storage_i = V_i C_i (p_i - p_i^n) + V_i S_i dt
    V_i C_i   = V_i / M_b + V_ci^n / K_f
    V_i S_i dt = b V_i (e_vi - e_vi^n) + r(p_i) (V_ci - V_ci^n)

and ``Q_e = r_bar (kappa_0 A + A kappa_c) / (mu_f l) (p_1 - p_2)`` (Eqs. 14,
18, 21). The "averaged" variant replaces C_i, S_i by the volume averages
``C_bar = g_1 C_1 + g_2 C_2`` and ``S_bar = g_1 S_1 + g_2 S_2`` on both sides
(the paper's remark after Eq. 23).

Two options of ``[flow]`` change terms inside this kernel (both off by default,
docs/flow-solver.md#options-of-the-original-element):

* ``boundary_layer = "uncoupled"`` (:data:`BOUNDARY_LAYER_UNCOUPLED`): a
  boundary-layer element (tet point to boundary face) carries no volumetric
  strain and no crack term: its ``b V_1 (e_v1 - e_v1^n)``, ``V_c1`` (so its
  ``V_c/K_f`` and ``r dV_c``) and ``A kappa_c`` are zero, as the original
  element (UEL_FLM.for) does for its boundary-layer elements (elemflag 2, 3);
* ``crack_storage = "once"`` (:data:`CRACK_STORAGE_ONCE`): the crack volume is
  counted once, ``b (V_i de_vi - dV_ci) + r dV_ci`` instead of
  ``b V_i de_vi + r dV_ci`` (the tet's volumetric strain already holds the
  crack's opening).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import scipy.sparse as sp
from numba import njit

from .config import NJIT
from .geometry import FlowGeometry
from .terms.crack_storage import crack_capacity, crack_opening_storage, positive_opening
from .terms.cubic_law import crack_conductance_area, side_conductance
from .terms.density import face_relative_density, relative_density
from .terms.permeability import conductance
from .terms.storage import crack_strain_overlap, uncracked_capacity, uncracked_strain_storage

VARIANT_FULL = 0
VARIANT_AVERAGED = 1
VARIANTS = {"full": VARIANT_FULL, "averaged": VARIANT_AVERAGED}

#: boundary-layer elements keep the strain and crack terms (default)
BOUNDARY_LAYER_COUPLED = 0
#: boundary-layer elements carry no strain and no crack term (UEL_FLM.for, elemflag 2, 3)
BOUNDARY_LAYER_UNCOUPLED = 1
BOUNDARY_LAYERS = {"coupled": BOUNDARY_LAYER_COUPLED, "uncoupled": BOUNDARY_LAYER_UNCOUPLED}
#: storage b V de_v + r dV_c (default, paper Eqs. 11 + 13)
CRACK_STORAGE_ADDED = 0
#: storage b (V de_v - dV_c) + r dV_c: the crack volume counted once
CRACK_STORAGE_ONCE = 1
CRACK_STORAGES = {"added": CRACK_STORAGE_ADDED, "once": CRACK_STORAGE_ONCE}

#: node status codes
FREE = 0
DIRICHLET = 1
CLOSED = 2  # boundary node of an impervious face: not an unknown, no flux


@dataclass(frozen=True)
class Pattern:
    """Unknowns and the sparsity of the Jacobian, fixed for a BC layout."""

    #: (n_nodes,) FREE / DIRICHLET / CLOSED
    status: np.ndarray
    #: (n_free,) node ids of the unknowns
    free_nodes: np.ndarray
    #: (n_elements,) element carries flux (not attached to a CLOSED node); an
    #: inactive element still contributes the storage of its tet-side pyramid
    active: np.ndarray
    #: (n_elements, 4) positions of (11, 12, 21, 22) in ``data``; -1 if dropped
    pos: np.ndarray
    #: CSR structure of the (n_free, n_free) Jacobian
    indptr: np.ndarray
    indices: np.ndarray

    @property
    def n_free(self) -> int:
        return int(self.free_nodes.size)

    @property
    def nnz(self) -> int:
        return int(self.indices.size)

    def matrix(self, data: np.ndarray) -> sp.csr_matrix:
        """The Jacobian as CSR, sharing ``data`` (no copy)."""
        n = self.n_free
        return sp.csr_matrix((data, self.indices, self.indptr), shape=(n, n), copy=False)


def build_pattern(geom: FlowGeometry, status: np.ndarray) -> Pattern:
    """Unknowns, active elements and the CSR pattern with per-element positions.

    Parameters
    ----------
    geom
        The flow lattice.
    status
        (n_nodes,) FREE, DIRICHLET or CLOSED per node; interior nodes must be FREE.
    """
    status = np.ascontiguousarray(status, dtype=np.int64)
    if status.shape != (geom.n_nodes,):
        raise ValueError("status must have one entry per flow node")
    if np.any(status[: geom.n_tets] != FREE):
        raise ValueError("interior (tet) flow nodes must be unknowns")
    free_nodes = np.flatnonzero(status == FREE)
    fidx = np.full(geom.n_nodes, -1, dtype=np.int64)
    fidx[free_nodes] = np.arange(free_nodes.size)
    a, c = geom.nodes[:, 0], geom.nodes[:, 1]
    active = (status[a] != CLOSED) & (status[c] != CLOSED)
    ra, rc = fidx[a], fidx[c]
    rows = np.stack([ra, ra, rc, rc], 1)
    cols = np.stack([ra, rc, ra, rc], 1)
    # an element on an impervious face carries no flux but still stores (its V_1)
    diag = np.array([True, False, False, True])
    keep = (rows >= 0) & (cols >= 0) & (active[:, None] | diag[None, :])
    n = free_nodes.size
    # the diagonal is always present (storage, or the Dirichlet-free rows of flux nodes)
    key_all = np.concatenate([(rows[keep] * n + cols[keep]), np.arange(n) * (n + 1)])
    uniq, inv = np.unique(key_all, return_inverse=True)
    pos = np.full((geom.n_elements, 4), -1, dtype=np.int64)
    pos[keep] = inv[: int(keep.sum())]
    r_u = uniq // n
    indptr = np.zeros(n + 1, dtype=np.int64)
    np.add.at(indptr, r_u + 1, 1)
    indptr = np.cumsum(indptr)
    indices = np.ascontiguousarray(uniq % n, dtype=np.int64)
    # int32 indices where they fit keep scipy from copying on every product
    itype = np.int32 if max(indices.size, n) < 2**31 - 1 else np.int64
    return Pattern(
        status=status,
        free_nodes=free_nodes,
        active=active,
        pos=pos,
        indptr=indptr.astype(itype),
        indices=indices.astype(itype),
    )


# --------------------------------------------------------------------- cracks
@njit(**NJIT)
def _crack_state(
    facets,
    facet_length,
    facet_area,
    opening,
    g,
    one_sided,
    series_mode,
    boundary_layer,
    crack_volume,
    crack_cond,
):
    ne = facets.shape[0]
    for e in range(ne):
        if boundary_layer == 1 and one_sided[e]:
            # the original element's boundary layer: no crack volume, no crack flow
            crack_volume[e, 0] = 0.0
            crack_volume[e, 1] = 0.0
            crack_cond[e] = 0.0
            continue
        ic = np.zeros(2)
        for s in range(2):
            vc = 0.0
            d = np.zeros(3)
            for j in range(3):
                f = facets[e, s, j]
                if f >= 0:
                    d[j] = positive_opening(opening[f])
                    vc += facet_area[f] * d[j]
            crack_volume[e, s] = vc
            ic[s] = side_conductance(
                facet_length[e, s, 0],
                facet_length[e, s, 1],
                facet_length[e, s, 2],
                d[0],
                d[1],
                d[2],
            )
        crack_cond[e] = crack_conductance_area(
            ic[0], ic[1], g[e, 0], g[e, 1], one_sided[e], series_mode
        )


def crack_state(
    geom: FlowGeometry,
    opening: np.ndarray,
    series_mode: int = 0,
    boundary_layer: int = BOUNDARY_LAYER_COUPLED,
) -> tuple[np.ndarray, np.ndarray]:
    """Crack volumes and conductances of every element for given facet openings.

    Parameters
    ----------
    geom
        The flow lattice.
    opening
        (n_facets,) normal crack openings delta_N [m]; negative = closed.
    series_mode
        :data:`flow_solver.terms.cubic_law.SERIES_LENGTHS` or ``SERIES_PAPER``.
    boundary_layer
        :data:`BOUNDARY_LAYER_UNCOUPLED`: boundary-layer elements get V_c = 0 and
        A kappa_c = 0 whatever their facets open.

    Returns
    -------
    crack_volume : (n_elements, 2) V_ci [m^3] (Eq. 13)
    crack_conductance : (n_elements,) A kappa_c [m^4] (Eq. 15)
    """
    opening = np.ascontiguousarray(opening, dtype=np.float64)
    if opening.shape != (geom.n_facets,):
        raise ValueError(f"opening must have shape ({geom.n_facets},), got {opening.shape}")
    vc = np.zeros((geom.n_elements, 2))
    kc = np.zeros(geom.n_elements)
    _crack_state(
        geom.facets,
        geom.facet_length,
        geom.facet_area,
        opening,
        geom.g,
        geom.one_sided,
        int(series_mode),
        int(boundary_layer),
        vc,
        kc,
    )
    return vc, kc


# ----------------------------------------------------------------- residual
class LatticeArrays(NamedTuple):
    """The flow lattice and the Jacobian pattern as :func:`_assemble` reads them.

    Attributes
    ----------
    nodes : (n_elements, 2) int64
        Flow nodes 1, 2 of each element; node ids below ``n_tets`` are tet points.
    active : (n_elements,) bool
        The element carries flux (:attr:`Pattern.active`).
    pos : (n_elements, 4) int64
        Positions of its (11, 12, 21, 22) Jacobian entries in ``data``; -1 if dropped.
    area : (n_elements,) float64
        Area of the Darcy conductance [m^2] (Eq. 17).
    length : (n_elements,) float64
        Distance between the element's nodes [m].
    g : (n_elements, 2) float64
        Volume fractions g_1, g_2 of the element's two sides [-].
    volume : (n_elements, 2) float64
        Volumes V_1, V_2 of the two tet-side pyramids [m^3].
    n_tets : int
        Number of tet points (nodes with a volumetric strain).
    """

    nodes: np.ndarray
    active: np.ndarray
    pos: np.ndarray
    area: np.ndarray
    length: np.ndarray
    g: np.ndarray
    volume: np.ndarray
    n_tets: int


class StepArrays(NamedTuple):
    """The start-of-step state and the mechanical inputs of one backward-Euler step.

    Attributes
    ----------
    vc_old, vc_new : (n_elements, 2) float64
        Crack volumes V_ci at the start and end of the step [m^3] (Eq. 13).
    crack_cond : (n_elements,) float64
        Crack conductances A kappa_c at the end of the step [m^4] (Eq. 15).
    p_old : (n_nodes,) float64
        Pressures at the start of the step [Pa].
    ev_old, ev_new : (n_tets,) float64
        Volumetric strains at the start and end of the step [-].
    """

    vc_old: np.ndarray
    vc_new: np.ndarray
    crack_cond: np.ndarray
    p_old: np.ndarray
    ev_old: np.ndarray
    ev_new: np.ndarray


class Outputs(NamedTuple):
    """What :func:`_assemble` overwrites (see :func:`assemble` for the meaning).

    Attributes
    ----------
    residual : (n_nodes,) float64 [m^3/s]
    data : (nnz,) float64
        Jacobian values in the pattern's order [m^3/(Pa s)].
    flux : (n_elements,) float64
        Volume rate node 1 -> node 2 [m^3/s].
    storage : (n_nodes,) float64
        Fluid stored over the step [m^3].
    magnitude : (n_nodes,) float64
        Sum of the absolute values of the terms of each residual entry [m^3/s].
    """

    residual: np.ndarray
    data: np.ndarray
    flux: np.ndarray
    storage: np.ndarray
    magnitude: np.ndarray


@njit(**NJIT)
def _assemble(lat, step, params, inv_dt, symmetric, p, out):
    """Residual, Jacobian values, fluxes and storage of every element (Eqs. 19-27).

    Parameters
    ----------
    lat : LatticeArrays
    step : StepArrays
    params : KernelParams
    inv_dt : float
        1 / dt [1/s].
    symmetric : bool
        Drop the density derivatives from the Jacobian (Picard in density).
    p : (n_nodes,) float64
        Pressures [Pa].
    out : Outputs
        Overwritten.
    """
    nodes = lat.nodes
    active = lat.active
    pos = lat.pos
    area = lat.area
    length = lat.length
    g = lat.g
    volume = lat.volume
    n_tets = lat.n_tets
    vc_old = step.vc_old
    vc_new = step.vc_new
    crack_cond = step.crack_cond
    p_old = step.p_old
    ev_old = step.ev_old
    ev_new = step.ev_new
    b = params.b
    inv_M_b = params.inv_M_b
    inv_K_f = params.inv_K_f
    kappa_0 = params.kappa_0
    inv_mu_f = params.inv_mu_f
    p_0 = params.p_0
    variant = params.variant
    bl_uncoupled = params.boundary_layer == BOUNDARY_LAYER_UNCOUPLED
    crack_once = params.crack_storage == CRACK_STORAGE_ONCE
    residual = out.residual
    data = out.data
    flux = out.flux
    storage = out.storage
    magnitude = out.magnitude
    residual[:] = 0.0
    data[:] = 0.0
    storage[:] = 0.0
    magnitude[:] = 0.0
    ne = nodes.shape[0]
    for e in range(ne):
        n1 = nodes[e, 0]
        n2 = nodes[e, 1]
        g1 = g[e, 0]
        g2 = g[e, 1]
        V1 = volume[e, 0]
        V2 = volume[e, 1]
        p1 = p[n1]
        p2 = p[n2]
        r1 = relative_density(p1, p_0, inv_K_f)
        r2 = relative_density(p2, p_0, inv_K_f)
        dp1 = p1 - p_old[n1]
        dp2 = p2 - p_old[n2]
        dvc1 = vc_new[e, 0] - vc_old[e, 0]
        dvc2 = vc_new[e, 1] - vc_old[e, 1]
        dev1 = ev_new[n1] - ev_old[n1]
        strain1 = uncracked_strain_storage(V1, b, ev_new[n1], ev_old[n1])
        dev2 = 0.0
        if n2 < n_tets:
            dev2 = ev_new[n2] - ev_old[n2]
        elif bl_uncoupled:
            # boundary-layer element (node 2 on a boundary face): no strain term
            dev1 = 0.0
            strain1 = 0.0
        # ---- storage (Eqs. 11, 13, 20, 22)
        j11 = 0.0
        j12 = 0.0
        j21 = 0.0
        j22 = 0.0
        if variant == 0:
            s1 = (
                (uncracked_capacity(V1, inv_M_b) + crack_capacity(vc_old[e, 0], inv_K_f)) * dp1
                + strain1
                + crack_opening_storage(r1, vc_new[e, 0], vc_old[e, 0])
            )
            s2 = (
                (uncracked_capacity(V2, inv_M_b) + crack_capacity(vc_old[e, 1], inv_K_f)) * dp2
                + b * V2 * dev2
                + crack_opening_storage(r2, vc_new[e, 1], vc_old[e, 1])
            )
            if crack_once:
                s1 -= crack_strain_overlap(b, vc_new[e, 0], vc_old[e, 0])
                s2 -= crack_strain_overlap(b, vc_new[e, 1], vc_old[e, 1])
            j11 = inv_dt * (uncracked_capacity(V1, inv_M_b) + crack_capacity(vc_new[e, 0], inv_K_f))
            j22 = inv_dt * (uncracked_capacity(V2, inv_M_b) + crack_capacity(vc_new[e, 1], inv_K_f))
        else:
            # volume averages over the element (per unit volume)
            c_bar = inv_M_b
            s_bar = 0.0
            ds1 = 0.0
            ds2 = 0.0
            if V1 > 0.0:
                c_bar += g1 * crack_capacity(vc_old[e, 0], inv_K_f) / V1
                bdev1 = b * dev1
                if crack_once:
                    bdev1 -= crack_strain_overlap(b, vc_new[e, 0], vc_old[e, 0]) / V1
                s_bar += g1 * (bdev1 + r1 * dvc1 / V1)
                ds1 = g1 * dvc1 * inv_K_f / V1
            if V2 > 0.0:
                c_bar += g2 * crack_capacity(vc_old[e, 1], inv_K_f) / V2
                bdev2 = b * dev2
                if crack_once:
                    bdev2 -= crack_strain_overlap(b, vc_new[e, 1], vc_old[e, 1]) / V2
                s_bar += g2 * (bdev2 + r2 * dvc2 / V2)
                ds2 = g2 * dvc2 * inv_K_f / V2
            s1 = V1 * (c_bar * dp1 + s_bar)
            s2 = V2 * (c_bar * dp2 + s_bar)
            j11 = inv_dt * V1 * (c_bar + ds1)
            j22 = inv_dt * V2 * (c_bar + ds2)
            if not symmetric:
                j12 = inv_dt * V1 * ds2
                j21 = inv_dt * V2 * ds1
        storage[n1] += s1
        if active[e]:
            storage[n2] += s2
        if not active[e]:
            # impervious boundary face: storage of the tet's pyramid only
            flux[e] = 0.0
            residual[n1] += inv_dt * s1
            magnitude[n1] += inv_dt * abs(s1)
            k = pos[e, 0]
            if k >= 0:
                data[k] += j11
            continue
        # ---- flux (Eqs. 12, 14, 17, 18, 21)
        r_bar = face_relative_density(r1, r2, g1, g2)
        k_lin = conductance(1.0, kappa_0, crack_cond[e], area[e], length[e], inv_mu_f)
        q = r_bar * k_lin * (p1 - p2)
        flux[e] = q
        residual[n1] += inv_dt * s1 + q
        residual[n2] += inv_dt * s2 - q
        magnitude[n1] += inv_dt * abs(s1) + abs(q)
        magnitude[n2] += inv_dt * abs(s2) + abs(q)
        dq1 = k_lin * r_bar
        dq2 = -k_lin * r_bar
        if not symmetric:
            dq1 += k_lin * g2 * inv_K_f * (p1 - p2)
            dq2 += k_lin * g1 * inv_K_f * (p1 - p2)
        j11 += dq1
        j12 += dq2
        j21 -= dq1
        j22 -= dq2
        k = pos[e, 0]
        if k >= 0:
            data[k] += j11
        k = pos[e, 1]
        if k >= 0:
            data[k] += j12
        k = pos[e, 2]
        if k >= 0:
            data[k] += j21
        k = pos[e, 3]
        if k >= 0:
            data[k] += j22


@dataclass
class StepInputs:
    """What one backward-Euler step needs besides the pressures."""

    #: (n_nodes,) pressures at the start of the step [Pa]
    p_old: np.ndarray
    #: (n_tets,) volumetric strains at the start and end of the step [-]
    ev_old: np.ndarray
    ev_new: np.ndarray
    #: (n_elements, 2) crack volumes at the start and end of the step [m^3]
    vc_old: np.ndarray
    vc_new: np.ndarray
    #: (n_elements,) crack conductances A kappa_c at the end of the step [m^4]
    crack_cond: np.ndarray
    #: step [s] (physical time)
    dt: float
    #: (n_tets,) fixed-stress split: change over the step of the pressures the
    #: mechanics' strains answer to, ``p_lag_new - p_lag_old`` [Pa]; None: no split
    lagged_pressure_change: np.ndarray | None = None


class KernelParams(NamedTuple):
    """Material scalars in the form the kernel takes (passed to numba as they are).

    Attributes
    ----------
    b : float
        Biot coefficient [-].
    inv_M_b : float
        1 / Biot modulus [1/Pa] (0 for an incompressible solid phase).
    inv_K_f : float
        1 / fluid bulk modulus [1/Pa] (0 for an incompressible fluid).
    kappa_0 : float
        Intrinsic permeability [m^2].
    inv_mu_f : float
        1 / fluid viscosity [1/(Pa s)].
    p_0 : float
        Reference pressure of the fluid density [Pa].
    variant : int
        :data:`VARIANT_FULL` or :data:`VARIANT_AVERAGED`.
    boundary_layer : int
        :data:`BOUNDARY_LAYER_COUPLED` or :data:`BOUNDARY_LAYER_UNCOUPLED`.
    crack_storage : int
        :data:`CRACK_STORAGE_ADDED` or :data:`CRACK_STORAGE_ONCE`.
    """

    b: float
    inv_M_b: float
    inv_K_f: float
    kappa_0: float
    inv_mu_f: float
    p_0: float
    variant: int = VARIANT_FULL
    boundary_layer: int = BOUNDARY_LAYER_COUPLED
    crack_storage: int = CRACK_STORAGE_ADDED


def assemble(
    geom: FlowGeometry,
    pattern: Pattern,
    params: KernelParams,
    step: StepInputs,
    p: np.ndarray,
    symmetric: bool,
    out: dict | None = None,
    area: np.ndarray | None = None,
) -> dict:
    """Residual, Jacobian values, element fluxes and node storage at pressures ``p``.

    Returns a dict with ``residual`` (n_nodes,) [m^3/s], ``data`` (nnz,) Jacobian
    values [m^3/(Pa s)] in the pattern's order, ``flux`` (n_elements,) volume
    rate node 1 -> node 2 [m^3/s], ``storage`` (n_nodes,) fluid stored over the
    step [m^3], ``magnitude`` (n_nodes,) the sum of the absolute values of the terms
    summed into each residual entry [m^3/s] (what its round-off scales with).
    ``out`` (a previous return value) is reused to avoid allocation. ``area``
    (n_elements,) [m^2] is the element area of the Darcy conductance
    ``kappa_0 A / (mu_f l)``; default ``geom.area``, the projected area of Eq. 17.
    """
    if out is None:
        out = {
            "residual": np.zeros(geom.n_nodes),
            "data": np.zeros(pattern.nnz),
            "flux": np.zeros(geom.n_elements),
            "storage": np.zeros(geom.n_nodes),
            "magnitude": np.zeros(geom.n_nodes),
        }
    if p.shape != (geom.n_nodes,) or step.ev_new.shape != (geom.n_tets,):
        raise ValueError("pressure or strain arrays of the wrong length")
    if area is None:
        area = geom.area
    _assemble(
        LatticeArrays(
            geom.nodes,
            pattern.active,
            pattern.pos,
            area,
            geom.length,
            geom.g,
            geom.volume,
            int(geom.n_tets),
        ),
        StepArrays(step.vc_old, step.vc_new, step.crack_cond, step.p_old, step.ev_old, step.ev_new),
        params,
        1.0 / step.dt,
        bool(symmetric),
        p,
        Outputs(out["residual"], out["data"], out["flux"], out["storage"], out["magnitude"]),
    )
    return out
