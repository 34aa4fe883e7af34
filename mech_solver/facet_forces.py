"""The facet loop of one explicit step: strains (Eq. 1) -> facet law (Eqs. 2-7) -> forces (Eqs. 9-10).

One fused kernel visits every tet, computes its relative volume change
(V - V0)/V0 from its four displaced nodes (the compaction law's measure; the
linearised trace e_V is recorded for the flow, :mod:`mech_solver.kinematics`),
then its twelve facets: the displacement jump at the facet centroid,
the strains e_N, e_M, e_L, the law (:func:`mech_solver.law.kernel.facet_law`, which
updates the facet's history row in place), and the facet force ``A t`` with its
moments about both particles.

Sign convention (virtual work ``A ell t . de = A t . d[[u]]``, with
``[[u]] = u_J + theta_J x r_J - u_I - theta_I x r_I`` and ``r_X = c - x_X``): the
force that facet ``k`` applies to particle ``I`` is ``+A t`` with moment
``r_I x A t``, and to particle ``J`` it is ``-A t`` with moment ``-r_J x A t``
(Eqs. 9-10, the sum over the facets of each cell). The Biot part ``-b p n`` of
the total traction (Eq. 8) is linear in the pressure and constant over a
coupling step, so it is assembled separately by :func:`_pressure_forces`.

Race-free scatter to particles under ``prange``. Two schemes, chosen by
measurement (``benchmarks/mech_kernel.py``):

* ``"chunks"`` (default): the tets are cut into ``n_chunks`` contiguous ranges;
  each range adds its facets' forces into its own slab of a
  (n_chunks, n_particles, 6) accumulator, and a second kernel sums the slabs.
  Particles are ~70 times fewer than facets, so the slabs are small.
* ``"csr"``: each facet writes its force vector to a (n_facets, 3) array; a
  gather over a particle -> facet CSR index then adds forces and moments.

The lean per-facet layout read by the kernels is one (n_facets, 12) float64
row per facet (:data:`GEOM_COLUMNS`): n, m, centroid, projected area, edge
length and its inverse (the strains of Eq. 1 without a division per facet);
l = n x m is recomputed (mesh contract).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit, prange

from .config import NJIT_PARALLEL, NJIT_SERIAL
from .kinematics import _jump, _tet_volume_change
from .law.kernel import facet_law

#: columns of the packed per-facet geometry row
GEOM_COLUMNS = (
    "nx",
    "ny",
    "nz",
    "mx",
    "my",
    "mz",
    "cx",
    "cy",
    "cz",
    "projected_area",
    "edge_length",
    "inv_edge_length",
)
N_GEOM = len(GEOM_COLUMNS)


def pack_facet_geometry(facets) -> np.ndarray:
    """The (n_facets, 12) row layout of :data:`GEOM_COLUMNS` from ``mesh.facets``."""
    g = np.empty((facets.n, N_GEOM))
    g[:, 0:3] = facets.normal
    g[:, 3:6] = facets.m
    g[:, 6:9] = facets.centroid
    g[:, 9] = facets.projected_area
    g[:, 10] = facets.edge_length
    g[:, 11] = 1.0 / facets.edge_length
    return g


@njit(inline="always", **NJIT_SERIAL)
def _add_pair(a, i, j, cx, cy, cz, coords, fx, fy, fz):
    """Add force (fx, fy, fz) at the centroid to particle i and its opposite to j."""
    rix = cx - coords[i, 0]
    riy = cy - coords[i, 1]
    riz = cz - coords[i, 2]
    rjx = cx - coords[j, 0]
    rjy = cy - coords[j, 1]
    rjz = cz - coords[j, 2]
    a[i, 0] += fx
    a[i, 1] += fy
    a[i, 2] += fz
    a[i, 3] += riy * fz - riz * fy
    a[i, 4] += riz * fx - rix * fz
    a[i, 5] += rix * fy - riy * fx
    a[j, 0] -= fx
    a[j, 1] -= fy
    a[j, 2] -= fz
    a[j, 3] -= rjy * fz - rjz * fy
    a[j, 4] -= rjz * fx - rjx * fz
    a[j, 5] -= rjx * fy - rjy * fx


@njit(inline="always", **NJIT_SERIAL)
def _strains(dof, coords, i, j, g, k):
    """Strains and frame of facet k: (eN, eM, eL, n, m, l, c, A, ell) flattened."""
    cx = g[k, 6]
    cy = g[k, 7]
    cz = g[k, 8]
    jx, jy, jz = _jump(dof, coords, i, j, cx, cy, cz)
    eN, eM, eL, nx, ny, nz, mx, my, mz, lx, ly, lz, ell = _frame_strains(g, k, jx, jy, jz)
    return eN, eM, eL, nx, ny, nz, mx, my, mz, lx, ly, lz, cx, cy, cz, ell


@njit(inline="always", **NJIT_SERIAL)
def _frame_strains(g, k, jx, jy, jz):
    """Facet k's frame (n, m, l = n x m) and strains (Eq. 1) from its jump (jx, jy, jz)."""
    nx = g[k, 0]
    ny = g[k, 1]
    nz = g[k, 2]
    mx = g[k, 3]
    my = g[k, 4]
    mz = g[k, 5]
    lx = ny * mz - nz * my
    ly = nz * mx - nx * mz
    lz = nx * my - ny * mx
    ell = g[k, 10]
    inv = g[k, 11]
    eN = (nx * jx + ny * jy + nz * jz) * inv
    eM = (mx * jx + my * jy + mz * jz) * inv
    eL = (lx * jx + ly * jy + lz * jz) * inv
    return eN, eM, eL, nx, ny, nz, mx, my, mz, lx, ly, lz, ell


@njit(**NJIT_PARALLEL)
def _facet_forces_chunks(
    dof,
    coords,
    facet_local,
    geom,
    tet_nodes,
    tet_grad,
    params,
    history,
    acc,
    record,
    rec_strain,
    rec_traction,
    rec_opening,
    rec_ev,
):
    """Fused strain -> law -> force loop over tets; forces into per-chunk slabs ``acc``.

    A tet's 12 facets join only its 4 nodes, so the nodes' motion is read once
    per tet and the facets' forces are summed per node in a small local table
    before one scatter of 4 x 6 values into the chunk's slab. With
    ``w_a = u_a - theta_a x x_a`` the jump at centroid ``c`` is
    ``(w_J - w_I) + (theta_J - theta_I) x c``, and the moment of the facet force
    F about node ``a`` is summed as ``c x F`` and corrected once per tet by
    ``- x_a x F_a`` (F_a the node's force sum).

    facet_local : (n_facets,) int8, 4 li + lj with li, lj the positions of the
        facet's particles I, J in its tet's node list.
    acc : (n_chunks, n_particles, 6) overwritten; sum over axis 0 with :func:`_sum_chunks`.
    record : when true, also write strains, tractions, openings (n_facets, 3) and e_V (n_tets,).
    """
    n_chunks = acc.shape[0]
    n_tets = tet_nodes.shape[0]
    for c in prange(n_chunks):
        a = acc[c]
        a[:, :] = 0.0
        loc = np.empty((4, 12))  # w (3), theta (3), force sum (3), sum of c x F (3)
        t0 = (n_tets * c) // n_chunks
        t1 = (n_tets * (c + 1)) // n_chunks
        for t in range(t0, t1):
            # the flow's linearised e_V (recorded) and the law's current-volume dV/V0
            ev, dv = _tet_volume_change(dof, tet_nodes, tet_grad, t)
            for q in range(4):
                p = tet_nodes[t, q]
                ux = dof[p, 0]
                uy = dof[p, 1]
                uz = dof[p, 2]
                tx = dof[p, 3]
                ty = dof[p, 4]
                tz = dof[p, 5]
                x = coords[p, 0]
                y = coords[p, 1]
                z = coords[p, 2]
                loc[q, 0] = ux - (ty * z - tz * y)
                loc[q, 1] = uy - (tz * x - tx * z)
                loc[q, 2] = uz - (tx * y - ty * x)
                loc[q, 3] = tx
                loc[q, 4] = ty
                loc[q, 5] = tz
                for d in range(6, 12):
                    loc[q, d] = 0.0
            if record:
                rec_ev[t] = ev
            for q in range(12):
                k = 12 * t + q
                li = facet_local[k] >> 2
                lj = facet_local[k] & 3
                cx = geom[k, 6]
                cy = geom[k, 7]
                cz = geom[k, 8]
                dtx = loc[lj, 3] - loc[li, 3]
                dty = loc[lj, 4] - loc[li, 4]
                dtz = loc[lj, 5] - loc[li, 5]
                jx = loc[lj, 0] - loc[li, 0] + dty * cz - dtz * cy
                jy = loc[lj, 1] - loc[li, 1] + dtz * cx - dtx * cz
                jz = loc[lj, 2] - loc[li, 2] + dtx * cy - dty * cx
                (eN, eM, eL, nx, ny, nz, mx, my, mz, lx, ly, lz, ell) = _frame_strains(
                    geom, k, jx, jy, jz
                )
                tN, tM, tL, dN, dM, dL = facet_law(eN, eM, eL, dv, ell, params, history, k)
                A = geom[k, 9]
                fx = A * (tN * nx + tM * mx + tL * lx)
                fy = A * (tN * ny + tM * my + tL * ly)
                fz = A * (tN * nz + tM * mz + tL * lz)
                mcx = cy * fz - cz * fy
                mcy = cz * fx - cx * fz
                mcz = cx * fy - cy * fx
                loc[li, 6] += fx
                loc[li, 7] += fy
                loc[li, 8] += fz
                loc[li, 9] += mcx
                loc[li, 10] += mcy
                loc[li, 11] += mcz
                loc[lj, 6] -= fx
                loc[lj, 7] -= fy
                loc[lj, 8] -= fz
                loc[lj, 9] -= mcx
                loc[lj, 10] -= mcy
                loc[lj, 11] -= mcz
                if record:
                    rec_strain[k, 0] = eN
                    rec_strain[k, 1] = eM
                    rec_strain[k, 2] = eL
                    rec_traction[k, 0] = tN
                    rec_traction[k, 1] = tM
                    rec_traction[k, 2] = tL
                    rec_opening[k, 0] = dN
                    rec_opening[k, 1] = dM
                    rec_opening[k, 2] = dL
            for q in range(4):
                p = tet_nodes[t, q]
                x = coords[p, 0]
                y = coords[p, 1]
                z = coords[p, 2]
                Fx = loc[q, 6]
                Fy = loc[q, 7]
                Fz = loc[q, 8]
                a[p, 0] += Fx
                a[p, 1] += Fy
                a[p, 2] += Fz
                a[p, 3] += loc[q, 9] - (y * Fz - z * Fy)
                a[p, 4] += loc[q, 10] - (z * Fx - x * Fz)
                a[p, 5] += loc[q, 11] - (x * Fy - y * Fx)


def facet_local_pairs(facet_particles: np.ndarray, tet_nodes: np.ndarray) -> np.ndarray:
    """``4 li + lj`` per facet (int8): positions of its particles I, J in its tet's nodes."""
    nodes = tet_nodes[np.arange(facet_particles.shape[0]) // 12]
    hit_i = nodes == facet_particles[:, 0:1]
    hit_j = nodes == facet_particles[:, 1:2]
    if not (hit_i.any(axis=1).all() and hit_j.any(axis=1).all()):
        raise ValueError("mesh contract: the particles of facet 12 t + j must be nodes of tet t")
    return (4 * hit_i.argmax(axis=1) + hit_j.argmax(axis=1)).astype(np.int8)


@njit(**NJIT_PARALLEL)
def _sum_chunks(acc, f):
    """f[p] = sum_c acc[c, p] for (n_chunks, n_particles, 6) slabs."""
    n_chunks = acc.shape[0]
    for p in prange(acc.shape[1]):
        for d in range(6):
            s = 0.0
            for c in range(n_chunks):
                s += acc[c, p, d]
            f[p, d] = s


@njit(**NJIT_PARALLEL)
def _facet_forces_store(
    dof, coords, facet_particles, geom, tet_nodes, tet_grad, params, history, force
):
    """The same fused loop, writing each facet's force ``A t`` to ``force`` (n_facets, 3)."""
    n_tets = tet_nodes.shape[0]
    for t in prange(n_tets):
        dv = _tet_volume_change(dof, tet_nodes, tet_grad, t)[1]
        for q in range(12):
            k = 12 * t + q
            i = facet_particles[k, 0]
            j = facet_particles[k, 1]
            (eN, eM, eL, nx, ny, nz, mx, my, mz, lx, ly, lz, cx, cy, cz, ell) = _strains(
                dof, coords, i, j, geom, k
            )
            tN, tM, tL, _, _, _ = facet_law(eN, eM, eL, dv, ell, params, history, k)
            A = geom[k, 9]
            force[k, 0] = A * (tN * nx + tM * mx + tL * lx)
            force[k, 1] = A * (tN * ny + tM * my + tL * ly)
            force[k, 2] = A * (tN * nz + tM * mz + tL * lz)


@njit(**NJIT_PARALLEL)
def _gather_csr(force, geom, coords, ptr, entries, f):
    """Particle forces and moments from per-facet forces via the CSR index.

    entries[ptr[p]:ptr[p+1]] hold 2 k + side for the facets k of particle p
    (side 0: p is I, force +F; side 1: p is J, force -F).
    """
    for p in prange(ptr.shape[0] - 1):
        s0 = 0.0
        s1 = 0.0
        s2 = 0.0
        s3 = 0.0
        s4 = 0.0
        s5 = 0.0
        xp = coords[p, 0]
        yp = coords[p, 1]
        zp = coords[p, 2]
        for e in range(ptr[p], ptr[p + 1]):
            k = entries[e] >> 1
            sg = 1.0 - 2.0 * (entries[e] & 1)
            fx = sg * force[k, 0]
            fy = sg * force[k, 1]
            fz = sg * force[k, 2]
            rx = geom[k, 6] - xp
            ry = geom[k, 7] - yp
            rz = geom[k, 8] - zp
            s0 += fx
            s1 += fy
            s2 += fz
            s3 += ry * fz - rz * fy
            s4 += rz * fx - rx * fz
            s5 += rx * fy - ry * fx
        f[p, 0] = s0
        f[p, 1] = s1
        f[p, 2] = s2
        f[p, 3] = s3
        f[p, 4] = s4
        f[p, 5] = s5


def particle_facet_csr(facet_particles: np.ndarray, n_particles: int):
    """CSR index particle -> (facet, side) for :func:`_gather_csr`.

    Returns
    -------
    ptr : (n_particles + 1,) int64
    entries : (2 n_facets,) int64, ``2 k + side``
    """
    nf = facet_particles.shape[0]
    owner = facet_particles.reshape(-1)  # facet k side s at 2k + s
    order = np.argsort(owner, kind="stable")
    counts = np.bincount(owner, minlength=n_particles)
    ptr = np.zeros(n_particles + 1, dtype=np.int64)
    np.cumsum(counts, out=ptr[1:])
    entries = np.arange(2 * nf, dtype=np.int64)[order]
    return ptr, np.ascontiguousarray(entries)


@njit(**NJIT_PARALLEL)
def _elastic_forces_chunks(dof, coords, facet_particles, geom, E_N, E_T, acc):
    """Linear elastic facet forces (Eq. 2 only, no history) into per-chunk slabs.

    Used for the stable-step estimate (power iteration on M^-1 K).
    """
    n_chunks = acc.shape[0]
    nf = facet_particles.shape[0]
    for c in prange(n_chunks):
        a = acc[c]
        a[:, :] = 0.0
        k0 = (nf * c) // n_chunks
        k1 = (nf * (c + 1)) // n_chunks
        for k in range(k0, k1):
            i = facet_particles[k, 0]
            j = facet_particles[k, 1]
            (eN, eM, eL, nx, ny, nz, mx, my, mz, lx, ly, lz, cx, cy, cz, ell) = _strains(
                dof, coords, i, j, geom, k
            )
            A = geom[k, 9]
            tN = E_N * eN
            tM = E_T * eM
            tL = E_T * eL
            fx = A * (tN * nx + tM * mx + tL * lx)
            fy = A * (tN * ny + tM * my + tL * ly)
            fz = A * (tN * nz + tM * mz + tL * lz)
            _add_pair(a, i, j, cx, cy, cz, coords, fx, fy, fz)


@njit(**NJIT_PARALLEL)
def _pressure_forces_chunks(coords, facet_particles, geom, pressure, biot, acc):
    """Forces of the Biot term -b p n of Eq. 8 (p of the facet's tet, facet k in tet k // 12)."""
    n_chunks = acc.shape[0]
    nf = facet_particles.shape[0]
    for c in prange(n_chunks):
        a = acc[c]
        a[:, :] = 0.0
        k0 = (nf * c) // n_chunks
        k1 = (nf * (c + 1)) // n_chunks
        for k in range(k0, k1):
            s = -biot * pressure[k // 12] * geom[k, 9]
            _add_pair(
                a,
                facet_particles[k, 0],
                facet_particles[k, 1],
                geom[k, 6],
                geom[k, 7],
                geom[k, 8],
                coords,
                s * geom[k, 0],
                s * geom[k, 1],
                s * geom[k, 2],
            )


class FacetArrays(NamedTuple):
    """The mesh side of the facet loop, as the step driver passes it to numba.

    Attributes
    ----------
    coords : (n_particles, 3) float64
        Particle (node) positions [m].
    facet_local : (n_facets,) int8
        ``4 li + lj``: positions of facet k's particles I, J in its tet's node list.
    facet_particles : (n_facets, 2) int64
        Particles I, J of each facet.
    geom : (n_facets, 12) float64
        Packed facet rows (:data:`GEOM_COLUMNS`): normal n, direction m [-],
        centroid [m], projected area [m^2], edge length [m] and its inverse [1/m].
    tet_nodes : (n_tets, 4) int64
        Nodes of each tet; facets ``12 t .. 12 t + 11`` belong to tet t.
    tet_grad : (n_tets, 12) float64
        Shape-function gradients of each tet's 4 nodes [1/m] (H = sum u (x) grad N).
    params : (N_PARAMS,) float64
        ``MaterialParams.to_array()`` (units per entry: :mod:`mech_solver.law.params`).
    history : (n_facets, N_HISTORY) float64
        The law's history (:mod:`mech_solver.law.kernel`), updated in place.
    """

    coords: np.ndarray
    facet_local: np.ndarray
    facet_particles: np.ndarray
    geom: np.ndarray
    tet_nodes: np.ndarray
    tet_grad: np.ndarray
    params: np.ndarray
    history: np.ndarray


class FacetScratch(NamedTuple):
    """Work arrays of the two scatter schemes (module docstring).

    Attributes
    ----------
    acc : (n_chunks, n_particles, 6) float64
        Per-chunk force slabs of the "chunks" scheme [N, N m].
    force : (n_facets, 3) float64 ("csr"; else (0, 3))
        Per-facet force ``A t`` [N].
    ptr : (n_particles + 1,) int64 ("csr"; else (1,))
        CSR row pointer particle -> facet entries (:func:`particle_facet_csr`).
    entries : (2 n_facets,) int64 ("csr"; else (0,))
        ``2 k + side`` per particle's facet.
    acc1 : (1, n_particles, 6) float64 ("csr"; else (1, 0, 6))
        The gathered forces and moments as a single slab [N, N m].
    """

    acc: np.ndarray
    force: np.ndarray
    ptr: np.ndarray
    entries: np.ndarray
    acc1: np.ndarray


class FacetRecord(NamedTuple):
    """Facet fields written by a recording step (``record=True``).

    Attributes
    ----------
    strain : (n_facets, 3) float64
        e_N, e_M, e_L [-] (Eq. 1).
    traction : (n_facets, 3) float64
        Solid tractions t_N, t_M, t_L [Pa] (Eqs. 2-7).
    opening : (n_facets, 3) float64
        Crack openings delta_N, delta_M, delta_L [m] (Eq. 5).
    volumetric_strain : (n_tets,) float64
        Linearised volumetric strain tr H of each tet [-] (what the flow receives).
    """

    strain: np.ndarray
    traction: np.ndarray
    opening: np.ndarray
    volumetric_strain: np.ndarray


SCATTER_SCHEMES = ("chunks", "csr")


class FacetSystem:
    """The facet loop of a mesh, with its lean layout and scratch arrays allocated once.

    Parameters
    ----------
    mesh : mesh_gen.mesh.Mesh
    params : (N_PARAMS,) float64, ``MaterialParams.to_array()``
    history : (n_facets, N_HISTORY) float64, updated in place by :meth:`forces`
    shape_gradients : (n_tets, 12) float64 from :func:`kinematics.tet_shape_gradients`
    scatter : "chunks" or "csr" (see the module docstring)
    n_chunks : slabs of the "chunks" scheme; default 2x the numba threads
    """

    def __init__(
        self,
        mesh,
        params,
        history,
        shape_gradients,
        scatter: str = "chunks",
        n_chunks: int | None = None,
    ):
        import numba

        f = mesh.facets
        if f.n != 12 * mesh.tets.n or not np.array_equal(f.tet, np.arange(f.n) // 12):
            raise ValueError("mesh contract: facet 12 t + j must belong to tet t")
        if scatter not in SCATTER_SCHEMES:
            raise ValueError(f"scatter must be one of {SCATTER_SCHEMES}, got {scatter!r}")
        if np.any(f.edge_length <= 0.0):
            raise ValueError("mesh has facets with zero edge length")
        if history.shape[0] != f.n or not history.flags.c_contiguous:
            raise ValueError("history must be C-contiguous with one row per facet")
        self.n_particles = mesh.particles.n
        self.n_facets = f.n
        self.n_tets = mesh.tets.n
        self.coords = mesh.particles.coords
        self.facet_particles = f.particles
        self.tet_nodes = mesh.tets.nodes
        self.geom = pack_facet_geometry(f)
        self.facet_local = facet_local_pairs(f.particles, mesh.tets.nodes)
        self.tet_grad = np.ascontiguousarray(shape_gradients, dtype=np.float64)
        self.params = np.ascontiguousarray(params, dtype=np.float64)
        self.history = history
        self.scatter = scatter
        if n_chunks is None:
            n_chunks = 2 * numba.get_num_threads()
        self.n_chunks = max(1, min(int(n_chunks), max(self.n_tets, 1)))
        self._acc = np.zeros((self.n_chunks, self.n_particles, 6))
        if scatter == "csr":
            self._ptr, self._entries = particle_facet_csr(f.particles, self.n_particles)
            self._force = np.zeros((f.n, 3))
            self._acc1 = np.zeros((1, self.n_particles, 6))
        else:  # typed placeholders for the step driver's csr branch
            self._ptr = np.zeros(1, dtype=np.int64)
            self._entries = np.zeros(0, dtype=np.int64)
            self._force = np.zeros((0, 3))
            self._acc1 = np.zeros((1, 0, 6))
        #: filled by forces(record=True): strains, tractions (solid), openings, e_V
        self.strain = np.zeros((f.n, 3))
        self.traction = np.zeros((f.n, 3))
        self.opening = np.zeros((f.n, 3))
        self.volumetric_strain = np.zeros(self.n_tets)

    # ------------------------------------------------------------------
    def kernel_arrays(self) -> tuple[FacetArrays, FacetScratch, FacetRecord]:
        """This loop's arrays grouped as the step driver takes them (no copies)."""
        return (
            FacetArrays(
                self.coords,
                self.facet_local,
                self.facet_particles,
                self.geom,
                self.tet_nodes,
                self.tet_grad,
                self.params,
                self.history,
            ),
            FacetScratch(self._acc, self._force, self._ptr, self._entries, self._acc1),
            FacetRecord(self.strain, self.traction, self.opening, self.volumetric_strain),
        )

    def slabs(self, dof: np.ndarray, record: bool = False) -> np.ndarray:
        """Run the fused facet loop; return force slabs whose sum over axis 0 is the force.

        (n_slabs, n_particles, 6) [N, N m], owned by this object and
        overwritten by the next call. The integrator sums the slabs inside its
        own particle pass (:func:`mech_solver.integrator._finish_step`), which
        saves a pass over the particles per step. Advances every facet's
        history to the strains of ``dof``; with ``record`` also fills
        :attr:`strain`, :attr:`traction`, :attr:`opening`,
        :attr:`volumetric_strain`.
        """
        if self.scatter == "chunks" or record:
            _facet_forces_chunks(
                dof,
                self.coords,
                self.facet_local,
                self.geom,
                self.tet_nodes,
                self.tet_grad,
                self.params,
                self.history,
                self._acc,
                record,
                self.strain,
                self.traction,
                self.opening,
                self.volumetric_strain,
            )
            return self._acc
        _facet_forces_store(
            dof,
            self.coords,
            self.facet_particles,
            self.geom,
            self.tet_nodes,
            self.tet_grad,
            self.params,
            self.history,
            self._force,
        )
        _gather_csr(self._force, self.geom, self.coords, self._ptr, self._entries, self._acc1[0])
        return self._acc1

    def forces(self, dof: np.ndarray, out: np.ndarray, record: bool = False) -> None:
        """Facet forces and moments on every particle (Eqs. 1-7, 9-10, solid part) into ``out``.

        Same as :meth:`slabs`, summed.
        """
        _sum_chunks(self.slabs(dof, record), out)

    def elastic_forces(
        self, dof: np.ndarray, E_N: float, E_T: float, out: np.ndarray | None = None
    ) -> np.ndarray:
        """Linear elastic facet forces (Eq. 2, no history) [N, N m]."""
        if out is None:
            out = np.empty((self.n_particles, 6))
        _elastic_forces_chunks(
            np.ascontiguousarray(dof, dtype=np.float64),
            self.coords,
            self.facet_particles,
            self.geom,
            E_N,
            E_T,
            self._acc,
        )
        _sum_chunks(self._acc, out)
        return out

    def pressure_forces(
        self, pressure: np.ndarray, biot: float, out: np.ndarray | None = None
    ) -> np.ndarray:
        """Forces and moments of the Biot term -b p n A (Eq. 8) for tet pressures [Pa]."""
        pressure = np.ascontiguousarray(pressure, dtype=np.float64)
        if pressure.shape != (self.n_tets,):
            raise ValueError(f"pressure must have shape ({self.n_tets},), got {pressure.shape}")
        if out is None:
            out = np.empty((self.n_particles, 6))
        _pressure_forces_chunks(
            self.coords, self.facet_particles, self.geom, pressure, float(biot), self._acc
        )
        _sum_chunks(self._acc, out)
        return out
