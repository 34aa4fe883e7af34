"""Results of the mechanical solver: ``OUT/mech.h5`` (+ ``mech.xdmf`` for ParaView).

Layout (all SI; frame axis first, grown by one per output time and flushed
after each frame, so a killed run keeps every frame it wrote)::

    /                     attrs: case_text, case_path, mesh_fingerprint, version,
                                 git_commit, dt, dt_stable, mass_scale, added_mass
    /mesh/coords          (n_particles, 3) node positions [m]
    /mesh/tets            (n_tets, 4) node ids
    /mesh/facet_centroid  (n_facets, 3) [m]
    /mesh/facet_points    (3 n_facets, 3) facet f's tet, edge, face point in rows
                          3f..3f+2 [m]                      ([mech.output] facets)
    /mesh/facet_triangles (n_facets, 3) rows of facet_points per facet ([mech.output] facets)
    /time                 (n_frames,) mech time [s]
    /step                 (n_frames,) explicit steps taken
    /particles/displacement (n_frames, n_particles, 3) [m]
    /particles/rotation     (n_frames, n_particles, 3) [rad]
    /facets/strain          (n_frames, n_facets, 3) e_N, e_M, e_L [-]        ([mech.output] facets)
    /facets/traction        (n_frames, n_facets, 3) t_N, t_M, t_L, solid part [Pa]
    /facets/crack_opening   (n_frames, n_facets, 3) delta_N, delta_M, delta_L [m] (Eq. 5)
    /facets/damage          (n_frames, n_facets) 1 - t_eff / (E0 e_eff), clipped to [0, 1] [-]
    /tets/volumetric_strain (n_frames, n_tets) [-]
    /tets/pressure          (n_frames, n_tets) pore pressure acting (Eq. 8) [Pa]
    /reactions/<bc name>    (n_frames, 6) support force [N] and moment [N m] on the set
    /energy/<name>          (n_frames,) external, internal, elastic, dissipated,
                            kinetic, damping [J]

``mech.xdmf`` (rewritten after each frame by :mod:`mesh_gen.xdmf`, the one XDMF
writer) holds two temporal collections over these datasets: ``mech``, the
particles with displacement and rotation, and ``facets``, the facet triangles
with strain, traction, crack_opening and damage per cell. Each frame of a field
is a virtual dataset in ``mech.vis.h5`` mapping that frame of mech.h5 (nothing
copied), which ParaView's legacy and Xdmf3 readers all read.

The damage indicator is the loss of secant stiffness in the effective
strain/stress of Eqs. 3-4, ``e_eff = sqrt(e_N^2 + alpha (e_M^2 + e_L^2))``,
``t_eff = sqrt(t_N^2 + (t_M^2 + t_L^2) / alpha)``; 0 for an intact facet.
"""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np

from mesh_gen.xdmf import Series, TimeSeries

FACET_VECTORS = ("strain", "traction", "crack_opening")
ENERGY_NAMES = ("external", "internal", "elastic", "dissipated", "kinetic", "damping")


def damage_indicator(
    strain: np.ndarray, traction: np.ndarray, E0: float, alpha: float
) -> np.ndarray:
    """1 - t_eff / (E0 e_eff) per facet, in [0, 1]; 0 where e_eff is zero [-]."""
    e = np.sqrt(strain[:, 0] ** 2 + alpha * (strain[:, 1] ** 2 + strain[:, 2] ** 2))
    t = np.sqrt(traction[:, 0] ** 2 + (traction[:, 1] ** 2 + traction[:, 2] ** 2) / alpha)
    d = np.zeros_like(e)
    nz = e > 1e-300
    d[nz] = 1.0 - t[nz] / (E0 * e[nz])
    return np.clip(d, 0.0, 1.0)


class MechWriter:
    """Incremental writer of ``mech.h5`` (one frame per output time)."""

    def __init__(
        self,
        out_dir: str | Path,
        mesh,
        attrs: dict,
        bc_names: list[str],
        facets: bool = True,
        xdmf: bool = True,
    ):
        self.dir = Path(out_dir)
        self.dir.mkdir(parents=True, exist_ok=True)
        self.path = self.dir / "mech.h5"
        self.facets = facets
        self.xdmf = xdmf
        self.n_p, self.n_t, self.n_f = mesh.particles.n, mesh.tets.n, mesh.facets.n
        self.bc_names = list(bc_names)
        self.times: list[float] = []
        self._xdmf: TimeSeries | None = None
        self.h5 = h5py.File(self.path, "w")
        for k, v in attrs.items():
            self.h5.attrs[k] = v
        g = self.h5.create_group("mesh")
        g["coords"] = mesh.particles.coords
        g["tets"] = mesh.tets.nodes
        g["facet_centroid"] = mesh.facets.centroid
        if facets:
            # the facet triangles for mech.xdmf: (tet, edge, face) point of facet f
            # are rows 3f, 3f + 1, 3f + 2
            g["facet_points"] = mesh.facets.vertices.reshape(-1, 3)
            g["facet_triangles"] = np.arange(3 * self.n_f, dtype=np.int64).reshape(-1, 3)
        self._ds: dict[str, h5py.Dataset] = {}
        self._make("time", ())
        self._make("step", (), dtype=np.int64)
        self._make("particles/displacement", (self.n_p, 3))
        self._make("particles/rotation", (self.n_p, 3))
        if facets:
            for name in FACET_VECTORS:
                self._make(f"facets/{name}", (self.n_f, 3))
            self._make("facets/damage", (self.n_f,))
        self._make("tets/volumetric_strain", (self.n_t,))
        self._make("tets/pressure", (self.n_t,))
        for name in self.bc_names:
            self._make(f"reactions/{name}", (6,))
        for name in ENERGY_NAMES:
            self._make(f"energy/{name}", ())
        self.h5.flush()

    def _make(self, name, shape, dtype=np.float64):
        chunks = (1, *shape) if shape else (256,)
        self._ds[name] = self.h5.create_dataset(
            name, shape=(0, *shape), maxshape=(None, *shape), dtype=dtype, chunks=chunks
        )

    def _append(self, name, value):
        ds = self._ds[name]
        n = ds.shape[0]
        ds.resize(n + 1, axis=0)
        ds[n] = value

    def write_frame(
        self,
        t: float,
        step: int,
        u: np.ndarray,
        strain,
        traction,
        opening,
        damage,
        volumetric_strain,
        pressure,
        reactions: dict,
        energies: dict,
    ) -> None:
        """Append one frame and flush (and rewrite the XDMF)."""
        self._append("time", t)
        self._append("step", step)
        self._append("particles/displacement", u[:, 0:3])
        self._append("particles/rotation", u[:, 3:6])
        if self.facets:
            self._append("facets/strain", strain)
            self._append("facets/traction", traction)
            self._append("facets/crack_opening", opening)
            self._append("facets/damage", damage)
        self._append("tets/volumetric_strain", volumetric_strain)
        self._append("tets/pressure", pressure)
        for name in self.bc_names:
            self._append(f"reactions/{name}", reactions[name])
        for name in ENERGY_NAMES:
            self._append(f"energy/{name}", energies[name])
        self.h5.flush()
        self.times.append(float(t))
        if self.xdmf:
            if self._xdmf is None:
                self._xdmf = self._series()
            self._xdmf.add_frame(float(t))

    def resume_frames(self, old_path: Path, n_frames: int) -> None:
        """Take the first ``n_frames`` frames of an earlier ``mech.h5`` (a resumed run)."""
        from ipc.checkpoint import carry_frames

        carry_frames(Path(old_path), self.h5, n_frames)
        self.times = [float(t) for t in self.h5["time"][:]]
        if self.xdmf and self.times:
            self.write_xdmf()

    def _series(self) -> TimeSeries:
        n, nf = self.n_p, self.n_f
        series = [
            Series(
                "mech",
                "frame",
                "Polyvertex",
                n,
                "/mesh/coords",
                n,
                nodes_per_element=1,
                fields=(
                    ("displacement", "/particles/displacement", (n, 3), "Node"),
                    ("rotation", "/particles/rotation", (n, 3), "Node"),
                ),
            )
        ]
        if self.facets:
            series.append(
                Series(
                    "facets",
                    "facets",
                    "Triangle",
                    nf,
                    "/mesh/facet_points",
                    3 * nf,
                    connectivity=("/mesh/facet_triangles", (nf, 3), np.dtype(np.int64)),
                    fields=tuple((f, f"/facets/{f}", (nf, 3), "Cell") for f in FACET_VECTORS)
                    + (("damage", "/facets/damage", (nf,), "Cell"),),
                )
            )
        return TimeSeries(self.dir / "mech.xdmf", self.path, series)

    def write_xdmf(self) -> None:
        """mech.xdmf (+ mech.vis.h5) for every frame written so far, nothing copied.

        ``mech``: the particles as points with displacement and rotation;
        ``facets`` (with ``[mech.output] facets``): the facet triangles with
        strain, traction, crack_opening (vectors) and damage (scalar) per cell.
        Each frame's attribute is a virtual dataset of mech.vis.h5 mapping that
        frame of the frame-first dataset (:class:`mesh_gen.xdmf.TimeSeries`).
        """
        if self._xdmf is None:
            self._xdmf = self._series()
        self._xdmf.rebuild(self.times)

    def close(self, summary: dict | None = None) -> None:
        if self.h5 is None:
            return
        if summary:
            for k, v in summary.items():
                if isinstance(v, (int, float, str)):
                    self.h5.attrs[f"summary_{k}"] = v
        self.h5.close()
        self.h5 = None
