"""Specimen shapes: volume, distance to the surface, boundary nodes, named sets.

Each domain knows

* its exact volume [m^3];
* a numba-friendly description (``kind``, ``params``) used by the placement kernel
  to compute the distance from a point to the surface (:func:`surface_distance`);
* how to put zero-size boundary nodes on its vertices, edges and surfaces at a
  given spacing, so that the tetrahedralization conforms to the surface; surface
  nodes get a small in-plane jitter (they stay exactly on the surface) so that no
  four of them are co-circular, which would let Delaunay make flat tets;
* which nodes belong to which named surface, and which tets of the convex hull
  are outside the domain (the hole of a hollow cylinder).

Set names: prism ``left`` (x=0), ``right`` (x=Lx), ``front`` (y=0), ``back`` (y=Ly),
``bottom`` (z=0), ``top`` (z=Lz); cylinders ``inner`` (r=r_i, hollow only), ``outer``
(r=r_o), ``bottom`` (z=0), ``top`` (z=thickness). The cylinder axis is z through
the origin.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

PRISM, HOLLOW_CYLINDER, CYLINDER = 0, 1, 2
#: in-plane jitter of surface nodes, as a fraction of their spacing [-]
JITTER = 0.15


@njit(cache=True)
def surface_distance(kind: int, params: np.ndarray, x: float, y: float, z: float) -> float:
    """Distance [m] from an inside point to the domain surface (negative outside)."""
    if kind == PRISM:
        d = min(x, params[0] - x)
        d = min(d, min(y, params[1] - y))
        return min(d, min(z, params[2] - z))
    r = np.sqrt(x * x + y * y)
    d = min(z, params[2] - z)
    d = min(d, params[1] - r)
    if kind == HOLLOW_CYLINDER:
        d = min(d, r - params[0])
    return d


def _segment_interior(p0, p1, spacing):
    """Points strictly inside segment p0-p1, about ``spacing`` apart."""
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    n = max(1, int(round(np.linalg.norm(p1 - p0) / spacing)))
    s = np.arange(1, n)[:, None] / n
    return p0 + s * (p1 - p0)


def _rect_interior(origin, u, v, lu, lv, spacing, rng):
    """Jittered grid strictly inside the rectangle origin + [0,lu] u + [0,lv] v."""
    nu = max(1, int(round(lu / spacing)))
    nv = max(1, int(round(lv / spacing)))
    hu, hv = lu / nu, lv / nv
    i, j = np.meshgrid(np.arange(1, nu), np.arange(1, nv), indexing="ij")
    a = i.ravel() * hu + rng.uniform(-JITTER, JITTER, i.size) * hu
    b = j.ravel() * hv + rng.uniform(-JITTER, JITTER, j.size) * hv
    return np.asarray(origin, float) + a[:, None] * u + b[:, None] * v


@dataclass(frozen=True)
class Prism:
    """Box [0, Lx] x [0, Ly] x [0, Lz] [m]."""

    size: tuple[float, float, float]

    kind = PRISM

    @property
    def params(self) -> np.ndarray:
        return np.array(self.size, dtype=float)

    @property
    def volume(self) -> float:
        return float(np.prod(self.size))

    @property
    def bbox(self) -> tuple[np.ndarray, np.ndarray]:
        return np.zeros(3), np.array(self.size, float)

    @property
    def set_names(self) -> tuple[str, ...]:
        return ("left", "right", "front", "back", "bottom", "top")

    def boundary_nodes(self, spacing: float, rng: np.random.Generator) -> np.ndarray:
        L = np.array(self.size, float)
        corners = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)], float) * L
        pts = [corners]
        eye = np.eye(3)
        for ax in range(3):  # the 4 edges parallel to axis ax
            o1, o2 = [a for a in range(3) if a != ax]
            for s1 in (0.0, L[o1]):
                for s2 in (0.0, L[o2]):
                    p0 = np.zeros(3)
                    p0[o1], p0[o2] = s1, s2
                    pts.append(_segment_interior(p0, p0 + L[ax] * eye[ax], spacing))
        for ax in range(3):  # the 2 faces normal to axis ax
            o1, o2 = [a for a in range(3) if a != ax]
            for s in (0.0, L[ax]):
                origin = s * eye[ax]
                pts.append(_rect_interior(origin, eye[o1], eye[o2], L[o1], L[o2], spacing, rng))
        return np.concatenate(pts)

    def node_sets(self, coords: np.ndarray) -> dict[str, np.ndarray]:
        L = np.array(self.size, float)
        tol = 1e-9 * L.max()
        out = {}
        for ax, (lo, hi) in enumerate((("left", "right"), ("front", "back"), ("bottom", "top"))):
            out[lo] = np.nonzero(np.abs(coords[:, ax]) <= tol)[0]
            out[hi] = np.nonzero(np.abs(coords[:, ax] - L[ax]) <= tol)[0]
        return {k: out[k] for k in self.set_names}

    def keep_tets(self, centroids: np.ndarray) -> np.ndarray:
        return np.ones(centroids.shape[0], dtype=bool)

    def polygonal_volume_error(self, spacing: float) -> float:
        """Bound on |mesh volume - exact volume| [m^3]: 0, the box is polyhedral."""
        return 0.0


@dataclass(frozen=True)
class HollowCylinder:
    """Annulus r_i <= r <= r_o, 0 <= z <= thickness [m]; r_i = 0 gives a full cylinder."""

    inner_radius: float
    outer_radius: float
    thickness: float

    @property
    def kind(self) -> int:
        return HOLLOW_CYLINDER if self.inner_radius > 0.0 else CYLINDER

    @property
    def params(self) -> np.ndarray:
        return np.array([self.inner_radius, self.outer_radius, self.thickness], dtype=float)

    @property
    def volume(self) -> float:
        return float(np.pi * (self.outer_radius**2 - self.inner_radius**2) * self.thickness)

    @property
    def bbox(self) -> tuple[np.ndarray, np.ndarray]:
        ro = self.outer_radius
        return np.array([-ro, -ro, 0.0]), np.array([ro, ro, self.thickness])

    @property
    def set_names(self) -> tuple[str, ...]:
        if self.kind == HOLLOW_CYLINDER:
            return ("inner", "outer", "bottom", "top")
        return ("outer", "bottom", "top")

    def n_around(self, radius: float, spacing: float) -> int:
        return max(8, int(round(2.0 * np.pi * radius / spacing)))

    def _ring(self, radius, n, z, rng, jitter_z):
        phase = rng.uniform(0.0, 2.0 * np.pi)
        th = phase + 2.0 * np.pi * (np.arange(n) + rng.uniform(-JITTER, JITTER, n)) / n
        zz = np.full(n, z) + (rng.uniform(-JITTER, JITTER, n) * jitter_z if jitter_z else 0.0)
        return np.stack([radius * np.cos(th), radius * np.sin(th), zz], axis=1)

    def boundary_nodes(self, spacing: float, rng: np.random.Generator) -> np.ndarray:
        ri, ro, t = self.inner_radius, self.outer_radius, self.thickness
        nz = max(1, int(round(t / spacing)))
        hz = t / nz
        pts = []
        walls = [ro] + ([ri] if self.kind == HOLLOW_CYLINDER else [])
        for radius in walls:  # cylindrical walls, rings from bottom to top
            n = self.n_around(radius, spacing)
            for k in range(nz + 1):
                jz = hz if 0 < k < nz else 0.0
                pts.append(self._ring(radius, n, k * hz, rng, jz))
        # bottom and top: concentric rings strictly between the walls
        nr = max(1, int(round((ro - ri) / spacing)))
        for z in (0.0, t):
            if self.kind == CYLINDER:
                pts.append(np.array([[0.0, 0.0, z]]))
            for k in range(1, nr):
                radius = ri + k * (ro - ri) / nr
                pts.append(
                    self._ring(
                        radius, max(3, int(round(2 * np.pi * radius / spacing))), z, rng, 0.0
                    )
                )
        return np.concatenate(pts)

    def node_sets(self, coords: np.ndarray) -> dict[str, np.ndarray]:
        tol = 1e-9 * self.outer_radius
        r = np.hypot(coords[:, 0], coords[:, 1])
        out = {
            "outer": np.nonzero(np.abs(r - self.outer_radius) <= tol)[0],
            "bottom": np.nonzero(np.abs(coords[:, 2]) <= tol)[0],
            "top": np.nonzero(np.abs(coords[:, 2] - self.thickness) <= tol)[0],
        }
        if self.kind == HOLLOW_CYLINDER:
            out["inner"] = np.nonzero(np.abs(r - self.inner_radius) <= tol)[0]
        return {k: out[k] for k in self.set_names}

    def keep_tets(self, centroids: np.ndarray) -> np.ndarray:
        """Delaunay fills the convex hull; the tets of the hole have their centroid
        at r < r_i (a tet whose nodes lie on the inner wall is inside the chords)."""
        if self.kind != HOLLOW_CYLINDER:
            return np.ones(centroids.shape[0], dtype=bool)
        return np.hypot(centroids[:, 0], centroids[:, 1]) >= self.inner_radius

    def polygonal_volume_error(self, spacing: float) -> float:
        """Bound on |mesh volume - exact volume| [m^3] from replacing each circular
        wall by chords: thickness x (circle area - inscribed polygon area), with the
        polygon of the wall's node count widened by the node jitter."""
        err = 0.0
        walls = [self.outer_radius] + ([self.inner_radius] if self.kind == HOLLOW_CYLINDER else [])
        for radius in walls:
            n = self.n_around(radius, spacing)
            half = np.pi / n * (1.0 + 2.0 * JITTER)  # widest half-angle between neighbours
            segment = 0.5 * radius**2 * (2.0 * half - np.sin(2.0 * half))
            err += n * segment * self.thickness
        return float(err)
