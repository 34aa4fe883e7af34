"""The flow lattice as the solver uses it: per-element geometry in flat arrays.

Built once from a :class:`mesh_gen.mesh.Mesh` (or from a bare
:class:`~mesh_gen.mesh.FlowLattice` plus the facet areas, for synthetic
lattices). Nothing here is re-derived from the solid geometry: the numbers are
the mesh contract's (``FlowLattice`` fields, ``Facets.area``).

Node numbering is the mesh's: flow node ``t < n_tets`` is the tet point of tet
``t``; node ``n_tets + f`` is the boundary node of boundary face ``f``.

One number is derived here from the solid geometry, for ``[flow]
conductance_area = "orthogonal"`` only: :func:`orthogonal_lengths`, the
distance between the circumcentres of the two tets along the face normal.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mesh_gen.mesh import FlowLattice


@dataclass(frozen=True)
class FlowGeometry:
    """Flat per-element arrays for the kernels (all SI)."""

    #: number of flow nodes (tet points, then boundary nodes)
    n_nodes: int
    #: number of tets = number of interior flow nodes
    n_tets: int
    #: number of LDPM facets (length of the crack-opening field)
    n_facets: int
    #: (n_elements, 2) node ids, direction 0 -> 1
    nodes: np.ndarray
    #: (n_elements,) projected area A [m^2]
    area: np.ndarray
    #: (n_elements,) face area A_0 [m^2]
    face_area: np.ndarray
    #: (n_elements,) length l [m]
    length: np.ndarray
    #: (n_elements, 2) length proportions g_i = l_i / l [-]
    g: np.ndarray
    #: (n_elements, 2) pyramid volumes V_i [m^3]
    volume: np.ndarray
    #: (n_elements,) boundary face id of boundary-layer elements, -1 inside
    boundary_face: np.ndarray
    #: (n_elements, 2, 3) sub-parallel facets per side, -1 if none
    facets: np.ndarray
    #: (n_elements, 2, 3) their intersection lengths with A_0 [m]
    facet_length: np.ndarray
    #: (n_facets,) facet areas A_f [m^2]
    facet_area: np.ndarray
    #: (n_nodes, 3) node positions [m]
    node_coords: np.ndarray
    #: named boundary-face sets -> sorted boundary face ids
    face_sets: dict = field(default_factory=dict)
    #: (n_elements,) circumcentre distance along n [m] (:func:`orthogonal_lengths`);
    #: None for a lattice built without its tets
    orthogonal_length: np.ndarray | None = None

    @property
    def n_elements(self) -> int:
        return int(self.nodes.shape[0])

    @property
    def one_sided(self) -> np.ndarray:
        """(n_elements,) bool: boundary-layer elements."""
        return self.boundary_face >= 0

    @property
    def node_volume(self) -> np.ndarray:
        """(n_nodes,) sum of the element pyramids at each node [m^3] (the tet volume)."""
        v = np.zeros(self.n_nodes)
        np.add.at(v, self.nodes[:, 0], self.volume[:, 0])
        np.add.at(v, self.nodes[:, 1], self.volume[:, 1])
        return v

    def set_nodes(self, name: str) -> np.ndarray:
        """Boundary flow nodes of a named face set (sorted)."""
        return np.asarray(self.face_sets[name], dtype=np.int64) + self.n_tets

    def set_elements(self, name: str) -> np.ndarray:
        """Boundary-layer elements of a named face set."""
        faces = np.asarray(self.face_sets[name], dtype=np.int64)
        mask = np.zeros(self.n_nodes - self.n_tets, dtype=bool)
        mask[faces] = True
        bf = self.boundary_face
        return np.flatnonzero((bf >= 0) & mask[np.maximum(bf, 0)])

    @classmethod
    def from_lattice(
        cls,
        lattice: FlowLattice,
        n_tets: int,
        facet_area: np.ndarray,
        face_sets: dict | None = None,
        orthogonal_length: np.ndarray | None = None,
    ) -> FlowGeometry:
        """Flatten a ``FlowLattice``; ``facet_area`` is ``Facets.area`` (n_facets,) [m^2]."""
        fa = np.ascontiguousarray(facet_area, dtype=np.float64)
        facets = lattice.facets
        if facets.size and facets.max() >= fa.size:
            raise ValueError("FlowLattice.facets refers past the facet array")
        length = lattice.length
        if np.any(length <= 0.0):
            raise ValueError("flow elements of zero length in the lattice")
        return cls(
            n_nodes=lattice.n_nodes,
            n_tets=int(n_tets),
            n_facets=int(fa.size),
            nodes=lattice.nodes,
            area=lattice.area,
            face_area=lattice.face_area,
            length=length,
            g=np.ascontiguousarray(lattice.half_length / length[:, None]),
            volume=lattice.volume,
            boundary_face=lattice.boundary_face,
            facets=lattice.facets,
            facet_length=lattice.facet_length,
            facet_area=fa,
            node_coords=lattice.node_coords,
            face_sets={k: np.asarray(v, dtype=np.int64) for k, v in (face_sets or {}).items()},
            orthogonal_length=orthogonal_length,
        )

    @classmethod
    def from_mesh(cls, mesh) -> FlowGeometry:
        """From a :class:`mesh_gen.mesh.Mesh` (the normal path)."""
        return cls.from_lattice(
            mesh.flow,
            mesh.tets.n,
            mesh.facets.area,
            mesh.face_sets,
            orthogonal_length=orthogonal_lengths(mesh),
        )


#: floor of the circumcentre distance, as a fraction of the tet-point length l
ORTHOGONAL_FLOOR = 0.02


def circumcentres(x: np.ndarray) -> np.ndarray:
    """(n, 3) circumcentres of tets with vertex coordinates ``x`` (n, 4, 3) [m]."""
    a = x[:, 0]
    edges = x[:, 1:] - a[:, None, :]
    rhs = 0.5 * np.einsum("nij,nij->ni", edges, edges)
    return a + np.linalg.solve(edges, rhs[..., None])[..., 0]


def orthogonal_lengths(mesh, floor: float = ORTHOGONAL_FLOOR) -> np.ndarray:
    """(n_elements,) distance along the face normal between circumcentres [m].

    In a Delaunay tetrahedralisation the circumcentres of two tets sharing a
    face lie on the line through the face normal to it (the Voronoi edge dual
    to the face), so ``kappa_0 A_0 / (mu_f d)`` with ``d = (c_2 - c_1).n`` is a
    two-point flux that is exact for any linear pressure field (the discrete
    Gauss identity ``sum_f A_0 n (x) d = V I`` per tet). Boundary-layer
    elements: ``d = (x_f - c_1).n`` with ``x_f`` the face centroid and ``n``
    the outward normal. A circumcentre may lie outside its tet, even beyond a
    boundary face (``d <= 0``), and a non-Delaunay pair (a deck's tets) has
    ``d < 0``; ``d`` is floored at ``floor * l`` (``l`` the tet-point length),
    which keeps every conductance positive (an M-matrix) at the price of
    exactness on those few elements.
    """
    fl = mesh.flow
    cc = circumcentres(mesh.particles.coords[mesh.tets.nodes])
    inner = fl.boundary_face < 0
    n0, n1 = fl.nodes[:, 0], fl.nodes[:, 1]
    d = np.empty(fl.length.shape)
    d[inner] = np.einsum("ni,ni->n", cc[n1[inner]] - cc[n0[inner]], fl.face_normal[inner])
    bf = fl.boundary_face[~inner]
    d[~inner] = np.einsum(
        "ni,ni->n", mesh.boundary_faces.centroid[bf] - cc[n0[~inner]], fl.face_normal[~inner]
    )
    return np.maximum(d, floor * fl.length)
