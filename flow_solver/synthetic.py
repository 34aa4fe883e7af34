"""Structured flow lattices for tests and benchmarks (not LDPM meshes).

A box of ``nx * ny * nz`` cubic cells of edge ``h``: each cell is one interior
flow node at its centre (standing in for a tet point), neighbours are joined
by interior elements of length ``h`` through a square face ``h^2``, and every
boundary cell face carries a boundary-layer element of length ``h/2`` to a
boundary node at the face centre. Pyramid volumes are ``A l_i / 3`` as in the
paper, so each cell's six pyramids fill it exactly.

Crack facets: each element side gets two "facets", pieces of the two cell
mid-planes that contain the element direction, of area ``h^2 / 4`` and
intersection length ``h`` with the face; every (side, slot) is a distinct
facet id, so a facet is seen by one element side, as in an LDPM mesh. Opening
the facets of the plane with normal axis ``a`` in a layer of cells models a
planar crack through that layer (see :func:`crack_plane_facets`).

Face sets follow the prism's names: left/right (x = 0 / Lx), front/back
(y = 0 / Ly), bottom/top (z = 0 / Lz).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mesh_gen.mesh import FlowLattice

from .geometry import FlowGeometry

SET_NAMES = (("left", "right"), ("front", "back"), ("bottom", "top"))


@dataclass(frozen=True)
class StructuredLattice:
    geometry: FlowGeometry
    #: (nx, ny, nz) cells
    shape: tuple
    #: cell edge [m]
    h: float
    #: (n_facets,) owning cell of each synthetic facet
    facet_cell: np.ndarray
    #: (n_facets,) axis (0, 1, 2) of the mid-plane normal the facet lies in
    facet_plane: np.ndarray


def structured_lattice(
    nx: int, ny: int, nz: int, h: float, with_facets: bool = True
) -> StructuredLattice:
    """A structured flow lattice of ``nx*ny*nz`` cells of edge ``h`` [m]."""
    shape = (nx, ny, nz)
    n_cells = nx * ny * nz
    idx = np.arange(n_cells).reshape(shape)
    centers = (
        np.stack(
            np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij"), axis=-1
        ).reshape(-1, 3)
        + 0.5
    ) * h
    src, dst, axes = [], [], []
    for ax in range(3):
        sl0 = [slice(None)] * 3
        sl1 = [slice(None)] * 3
        sl0[ax] = slice(0, shape[ax] - 1)
        sl1[ax] = slice(1, shape[ax])
        a = idx[tuple(sl0)].ravel()
        src.append(a)
        dst.append(idx[tuple(sl1)].ravel())
        axes.append(np.full(a.size, ax))
    src = np.concatenate(src)
    dst = np.concatenate(dst)
    iax = np.concatenate(axes)
    n_int = src.size
    # boundary faces: per axis, low side then high side
    bcell, bax, bsign, face_sets = [], [], [], {}
    nf = 0
    for ax in range(3):
        for side, name in enumerate(SET_NAMES[ax]):
            sl = [slice(None)] * 3
            sl[ax] = 0 if side == 0 else shape[ax] - 1
            cells = idx[tuple(sl)].ravel()
            bcell.append(cells)
            bax.append(np.full(cells.size, ax))
            bsign.append(np.full(cells.size, -1.0 if side == 0 else 1.0))
            face_sets[name] = np.arange(nf, nf + cells.size)
            nf += cells.size
    bcell = np.concatenate(bcell)
    bax = np.concatenate(bax)
    bsign = np.concatenate(bsign)
    bcoords = centers[bcell].copy()
    bcoords[np.arange(nf), bax] += 0.5 * h * bsign
    node_coords = np.concatenate([centers, bcoords])
    nodes = np.concatenate([np.stack([src, dst], 1), np.stack([bcell, n_cells + np.arange(nf)], 1)])
    ne = nodes.shape[0]
    elem_ax = np.concatenate([iax, bax])
    direction = np.zeros((ne, 3))
    direction[np.arange(ne), elem_ax] = np.concatenate([np.ones(n_int), bsign])
    length = np.concatenate([np.full(n_int, h), np.full(nf, 0.5 * h)])
    half = np.zeros((ne, 2))
    half[:n_int] = 0.5 * h
    half[n_int:, 0] = 0.5 * h
    area = np.full(ne, h * h)
    volume = area[:, None] * half / 3.0
    facets = np.full((ne, 2, 3), -1, dtype=np.int64)
    flen = np.zeros((ne, 2, 3))
    facet_cell = np.zeros(0, dtype=np.int64)
    facet_plane = np.zeros(0, dtype=np.int64)
    facet_area = np.zeros(0)
    if with_facets:
        side_cell = np.stack([nodes[:, 0], np.where(np.arange(ne) < n_int, nodes[:, 1], -1)], 1)
        has = side_cell >= 0
        n_sides = int(has.sum())
        ids = np.full((ne, 2), -1, dtype=np.int64)
        ids[has] = np.arange(n_sides)
        planes = np.stack([(elem_ax + 1) % 3, (elem_ax + 2) % 3], 1)  # planes containing e
        facet_cell = np.repeat(side_cell[has], 2)
        facet_plane = np.repeat(planes[:, None, :], 2, axis=1)[has].ravel()
        for slot in range(2):
            facets[:, :, slot] = np.where(has, 2 * ids + slot, -1)
            flen[:, :, slot] = np.where(has, h, 0.0)
        facet_area = np.full(2 * n_sides, 0.25 * h * h)
    lat = FlowLattice(
        node_coords=node_coords,
        nodes=nodes,
        boundary_face=np.concatenate([np.full(n_int, -1), np.arange(nf)]),
        face_area=area,
        face_normal=direction.copy(),
        direction=direction,
        length=length,
        area=area,
        half_length=half,
        volume=volume,
        facets=facets,
        facet_length=flen,
    )
    # cell centres are the cells' circumcentres and every element is normal to its
    # face, so the circumcentre distance of conductance_area = "orthogonal" is l
    geom = FlowGeometry.from_lattice(
        lat, n_cells, facet_area, face_sets, orthogonal_length=length.copy()
    )
    return StructuredLattice(geom, shape, h, facet_cell, facet_plane)


def crack_plane_facets(lat: StructuredLattice, axis: int, layer: int) -> np.ndarray:
    """Facet ids of the mid-planes with normal ``axis`` in cell layer ``layer`` along it."""
    nx, ny, nz = lat.shape
    cell_layer = np.unravel_index(lat.facet_cell, lat.shape)[axis]
    return np.flatnonzero((lat.facet_plane == axis) & (cell_layer == layer))
