"""The LDPM mesh as both solvers see it: particles, tets, facets, the dual flow lattice.

This module is the contract between ``mesh_gen`` (which builds and writes the mesh)
and the two solvers (which only read it, through :func:`mesh_gen.io.read_mesh`).
Every array is C-contiguous; connectivity is ``int64``, fields are ``float64``;
all quantities are SI.

Geometry conventions (Cusatis et al. 2011, Part I; the paper's Fig. 1-2):

* Particle ``I`` sits at ``Particles.coords[I]``; boundary nodes have diameter 0.
* Facet ``k`` lies between particles ``I = Facets.particles[k, 0]`` and
  ``J = Facets.particles[k, 1]`` on the edge ``I-J`` of tet ``Facets.tet[k]``.
  ``Facets.normal[k]`` is the unit vector along the edge from ``I`` to ``J``: the
  normal of the facet projected orthogonal to the edge, which is the normal LDPM's
  strains and tractions use (Eq. 1, Eqs. 9-10 with the projected area).
  ``Facets.plane_normal[k]`` is the true normal of the facet triangle, oriented so
  that ``dot(plane_normal, normal) > 0``.
* A facet's displacement jump is ``u_J + theta_J x (c - x_J) - u_I - theta_I x (c - x_I)``
  with ``c`` its centroid: positive ``e_N`` opens the facet.
* Tet ``t`` has flow node ``t`` at its tet point. Boundary flow nodes (one per
  boundary tet face, at the foot of the perpendicular from the tet point onto the
  face plane) are numbered ``n_tets + f`` for boundary face ``f``.
* Flow element ``e`` joins flow nodes ``FlowLattice.nodes[e, 0] -> nodes[e, 1]``.
  Interior elements join two tets across a shared face; boundary-layer elements
  (``FlowLattice.boundary_face[e] >= 0``) join a tet's node to the boundary node
  of one of its boundary faces and have ``V2 = 0`` and no side-2 facets (-1).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Any, ClassVar

import numpy as np

INDEX = np.int64
REAL = np.float64
#: 2: every dataset carries the sha256 of its dtype, shape and bytes (mesh_gen.io)
MESH_FORMAT_VERSION = 2


def _fix(obj) -> None:
    """Make every array field of a dataclass C-contiguous with the project dtypes."""
    for f in fields(obj):
        v = getattr(obj, f.name)
        if isinstance(v, np.ndarray):
            dt = (
                INDEX
                if np.issubdtype(v.dtype, np.integer)
                else (np.bool_ if v.dtype == np.bool_ else REAL)
            )
            object.__setattr__(obj, f.name, np.ascontiguousarray(v, dtype=dt))


class _Table:
    """Base of the mesh's tables of arrays: on creation every array field is made
    C-contiguous with the project dtypes (:func:`_fix`); ``n`` is the length of the first
    field (the table's rows)."""

    #: set on each subclass by ``@dataclass`` (declared for the type checker)
    __dataclass_fields__: ClassVar[dict[str, Any]]

    def __post_init__(self) -> None:
        _fix(self)

    @property
    def n(self) -> int:
        return getattr(self, fields(self)[0].name).shape[0]


@dataclass(frozen=True)
class Particles(_Table):
    #: (n_particles, 3) node positions [m]
    coords: np.ndarray
    #: (n_particles,) aggregate diameters [m]; 0 for boundary nodes
    diameter: np.ndarray
    #: (n_particles,) volume of the particle's polyhedral cell [m^3]
    cell_volume: np.ndarray
    #: (n_particles, 3) cell centroid minus node position [m]
    cell_centroid_offset: np.ndarray
    #: (n_particles, 3, 3) second moment of the cell about the node,
    #: integral of (x - x_I)(x - x_I)^T dV [m^5]; times density gives
    #: the inertia tensor J = rho (tr(S) 1 - S)
    cell_second_moment: np.ndarray


@dataclass(frozen=True)
class Tets(_Table):
    #: (n_tets, 4) particle ids, positively oriented (positive volume)
    nodes: np.ndarray
    #: (n_tets,) volume [m^3]
    volume: np.ndarray
    #: (n_tets, 3) tet point (the flow node of the tet) [m]
    tet_point: np.ndarray


@dataclass(frozen=True)
class Facets(_Table):
    """Twelve facets per tet; facet ``12 t + j`` belongs to tet ``t``."""

    #: (n_facets, 2) particle ids I, J of the facet's edge
    particles: np.ndarray
    #: (n_facets,) owning tet
    tet: np.ndarray
    #: (n_facets, 3, 3) vertices: tet point, edge point, face point [m]
    vertices: np.ndarray
    #: (n_facets, 3) centroid [m]
    centroid: np.ndarray
    #: (n_facets,) true area of the facet triangle [m^2]
    area: np.ndarray
    #: (n_facets,) area projected orthogonal to the edge [m^2] (A in Eqs. 9-10)
    projected_area: np.ndarray
    #: (n_facets, 3) unit vector along the edge I -> J [-] (n in Eq. 1)
    normal: np.ndarray
    #: (n_facets, 3) first in-plane unit vector, orthogonal to normal [-]
    m: np.ndarray
    #: (n_facets, 3) second in-plane unit vector, l = n x m [-]
    l: np.ndarray
    #: (n_facets, 3) unit normal of the facet triangle, dot with normal > 0 [-]
    plane_normal: np.ndarray
    #: (n_facets,) edge length |x_J - x_I| [m] (ell in Eq. 1)
    edge_length: np.ndarray


@dataclass(frozen=True)
class BoundaryFaces(_Table):
    """Tet faces on the domain boundary (the surface triangles)."""

    #: (n_bfaces, 3) particle ids of the triangle
    nodes: np.ndarray
    #: (n_bfaces,) the tet the face belongs to
    tet: np.ndarray
    #: (n_bfaces,) triangle area [m^2]
    area: np.ndarray
    #: (n_bfaces, 3) outward unit normal [-]
    normal: np.ndarray
    #: (n_bfaces, 3) triangle centroid [m]
    centroid: np.ndarray


@dataclass(frozen=True)
class FlowLattice:
    """The dual flow lattice (paper Sec. 3.1, Fig. 2; Yin et al. 2023)."""

    #: (n_flow_nodes, 3) node positions: tet points, then boundary nodes [m]
    node_coords: np.ndarray
    #: (n_elements, 2) flow node ids, element direction e points 0 -> 1
    nodes: np.ndarray
    #: (n_elements,) boundary face id for boundary-layer elements, -1 inside
    boundary_face: np.ndarray
    #: (n_elements,) area of the shared triangular face A0 [m^2]
    face_area: np.ndarray
    #: (n_elements, 3) unit normal n of the shared face, dot(n, e) >= 0 [-]
    face_normal: np.ndarray
    #: (n_elements, 3) unit direction e from node 0 to node 1 [-]
    direction: np.ndarray
    #: (n_elements,) element length l = |N2 - N1| [m]
    length: np.ndarray
    #: (n_elements,) projected area A = |n . e| A0 [m^2]
    area: np.ndarray
    #: (n_elements, 2) lengths l1, l2 from each node to the shared face along e [m]
    half_length: np.ndarray
    #: (n_elements, 2) volumes V1, V2 = A l_i / 3 [m^3]
    volume: np.ndarray
    #: (n_elements, 2, 3) the three sub-parallel facets on each side; -1 if none
    facets: np.ndarray
    #: (n_elements, 2, 3) lengths l_fj of those facets' intersections with A0 [m]
    facet_length: np.ndarray

    def __post_init__(self) -> None:
        _fix(self)

    @property
    def n_nodes(self) -> int:
        return self.node_coords.shape[0]

    @property
    def n_elements(self) -> int:
        return self.nodes.shape[0]

    @property
    def g(self) -> np.ndarray:
        """(n_elements, 2) length proportions g_i = l_i / l [-]."""
        return self.half_length / self.length[:, None]


@dataclass(frozen=True)
class Mesh:
    particles: Particles
    tets: Tets
    facets: Facets
    boundary_faces: BoundaryFaces
    flow: FlowLattice
    #: named particle sets (e.g. "bottom"): sorted particle ids
    node_sets: dict[str, np.ndarray] = field(default_factory=dict)
    #: named boundary-face sets (e.g. "top"): sorted boundary face ids
    face_sets: dict[str, np.ndarray] = field(default_factory=dict)
    #: how the mesh was made (the [mesh] case section, the seed, ...)
    metadata: dict = field(default_factory=dict)
    #: content fingerprint (hex sha256 of the arrays), set by mesh_gen
    fingerprint: str = ""

    @property
    def counts(self) -> dict[str, int]:
        return {
            "particles": self.particles.n,
            "tets": self.tets.n,
            "facets": self.facets.n,
            "boundary_faces": self.boundary_faces.n,
            "flow_nodes": self.flow.n_nodes,
            "flow_elements": self.flow.n_elements,
        }
