"""Results of the flow solver: ``OUT/flow.h5`` (frames, flushed) and ``OUT/flow.xdmf``.

Layout of ``flow.h5``::

    /                       attrs: format = "mldpm-flow", format_version, version
                            (package), git_commit, case_text, case_path,
                            mesh_fingerprint, variant, linear backend
    /lattice/node_coords    (n_nodes, 3) flow node positions [m]
    /lattice/elements       (n_elements, 2) node ids, direction 0 -> 1
    /lattice/boundary_face  (n_elements,) boundary face id, -1 inside
    /frames/time            (n_frames,) mech time t_m [s]
    /frames/flow_time       (n_frames,) physical time t_f = k_time t_m [s]
    /frames/step            (n_frames,) flow substeps done
    /frames/pressure        (n_frames, n_nodes) node pressures [Pa]
    /frames/element_flux    (n_frames, n_elements) volume rate node 0 -> 1 [m^3/s]
    /frames/element_permeability (n_frames, n_elements) kappa_0 + kappa_c [m^2]
    /boundary_flux/<set>    (n_frames,) outward volume rate through each face set [m^3/s]
    /mass/storage_change    (n_frames,) fluid stored since t = 0 (sum of step storage) [m^3]
    /mass/net_inflow        (n_frames,) time-integrated net boundary inflow [m^3]
    /mass/content_change    (n_frames,) change of the fluid-content state function [m^3]
    /mass/error             (n_frames,) |storage_change - net_inflow| / scale [-]
    /mass/tolerance         (n_frames,) bound on |storage_change - net_inflow| that
                            Newton's convergence test allows, sum dt sqrt(n) target [m^3]

Volumes are at the reference density (mass / rho_0). Every frame is flushed,
so a crashed run leaves a readable file. ``flow.xdmf`` shows the flow nodes as
points carrying ``p`` over time; it is written by :mod:`mesh_gen.xdmf` (the one
XDMF writer) over virtual views of each frame in ``flow.vis.h5`` (nothing copied),
and opens in ParaView's legacy and Xdmf3 readers alike.
"""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np

from ipc.version import git_commit, package_version
from mesh_gen.xdmf import Series, TimeSeries

FORMAT_VERSION = 1
MASS_KEYS = ("storage_change", "net_inflow", "content_change", "error", "tolerance")


class FlowWriter:
    """Appends frames to flow.h5 and rewrites flow.xdmf."""

    def __init__(self, out_dir: Path, geom, set_names, attrs: dict):
        self.out_dir = Path(out_dir)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self.path = self.out_dir / "flow.h5"
        self.xdmf = self.out_dir / "flow.xdmf"
        self.n_nodes = geom.n_nodes
        self.n_el = geom.n_elements
        self.set_names = list(set_names)
        self.times: list[float] = []
        self._xdmf: TimeSeries | None = None
        self.h5 = h5py.File(self.path, "w")
        a = self.h5.attrs
        a["format"] = "mldpm-flow"
        a["format_version"] = FORMAT_VERSION
        a["version"] = package_version()
        a["git_commit"] = git_commit()
        for k, v in attrs.items():
            a[k] = v
        lat = self.h5.create_group("lattice")
        lat["node_coords"] = geom.node_coords
        lat["elements"] = geom.nodes
        lat["boundary_face"] = geom.boundary_face
        fr = self.h5.create_group("frames")
        for name in ("time", "flow_time"):
            fr.create_dataset(name, (0,), maxshape=(None,), dtype="f8")
        fr.create_dataset("step", (0,), maxshape=(None,), dtype="i8")
        for name, n in (
            ("pressure", self.n_nodes),
            ("element_flux", self.n_el),
            ("element_permeability", self.n_el),
        ):
            fr.create_dataset(
                name, (0, n), maxshape=(None, n), dtype="f8", chunks=(1, n), compression=None
            )
        bf = self.h5.create_group("boundary_flux")
        for s in self.set_names:
            bf.create_dataset(s, (0,), maxshape=(None,), dtype="f8")
        ms = self.h5.create_group("mass")
        for name in MASS_KEYS:
            ms.create_dataset(name, (0,), maxshape=(None,), dtype="f8")
        self.h5.flush()

    @staticmethod
    def _append(ds, value) -> None:
        n = ds.shape[0]
        ds.resize(n + 1, axis=0)
        ds[n] = value

    def write_frame(
        self,
        t_mech: float,
        t_flow: float,
        step: int,
        pressure,
        flux,
        permeability,
        boundary_flux: dict,
        mass: dict,
    ) -> None:
        fr = self.h5["frames"]
        self._append(fr["time"], t_mech)
        self._append(fr["flow_time"], t_flow)
        self._append(fr["step"], step)
        self._append(fr["pressure"], pressure)
        self._append(fr["element_flux"], flux)
        self._append(fr["element_permeability"], permeability)
        for s in self.set_names:
            self._append(self.h5["boundary_flux"][s], boundary_flux.get(s, 0.0))
        for k in MASS_KEYS:
            self._append(self.h5["mass"][k], mass[k])
        self.h5.flush()
        self.times.append(t_mech)
        self._write_xdmf()

    def resume_frames(self, old_path: Path, n_frames: int) -> None:
        """Take the first ``n_frames`` frames of an earlier ``flow.h5`` (a resumed run)."""
        from ipc.checkpoint import carry_frames

        carry_frames(Path(old_path), self.h5, n_frames)
        self.times = [float(t) for t in self.h5["frames/time"][:]]
        if self.times:
            self._write_xdmf()

    def _write_xdmf(self) -> None:
        """flow.xdmf (+ flow.vis.h5) for every frame so far, by :mod:`mesh_gen.xdmf`."""
        if self._xdmf is None:
            n = self.n_nodes
            self._xdmf = TimeSeries(
                self.xdmf,
                self.path,
                [
                    Series(
                        "flow",
                        "flow_",
                        "Polyvertex",
                        n,
                        "/lattice/node_coords",
                        n,
                        nodes_per_element=1,
                        fields=(("p", "/frames/pressure", (n,), "Node"),),
                    )
                ],
            )
        if len(self._xdmf.times) + 1 == len(self.times):
            self._xdmf.add_frame(self.times[-1])
        else:
            self._xdmf.rebuild(self.times)

    def close(self, summary: dict | None = None) -> None:
        if self.h5 is None:
            return
        if summary:
            for k, v in summary.items():
                if isinstance(v, (int, float, str, np.integer, np.floating)):
                    self.h5.attrs["summary_" + k] = v
        self.h5.close()
        self.h5 = None


def read_frames(path: str | Path) -> dict:
    """All frames of a flow.h5 as numpy arrays (for tests and post-processing)."""
    out: dict = {}
    with h5py.File(path, "r") as f:
        out["attrs"] = dict(f.attrs)
        for g in ("lattice", "frames", "mass", "boundary_flux"):
            out[g] = {k: np.asarray(v) for k, v in f[g].items()}
    return out
