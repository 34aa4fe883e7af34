"""The explicit LDPM on MPI ranks: :class:`DistributedMechSolver`.

Every rank reads the case and the whole mesh and sets up the serial
:class:`~mech_solver.solver.MechSolver` (material, loads, bcs, the stable
step: the same numbers on every rank), then keeps only its part
(:class:`~mech_solver.parallel.halo.LocalLayout`) and drops the global facet
arrays. One explicit step on a rank, the same sub-steps as
:func:`mech_solver.integrator._run_block`::

    kick_drift (owned) -> impose_displacement (owned)
    -> Halo.start (Isend owned kinematics, Irecv ghosts)
    -> facet forces of the interior tets (no ghost needed) while the messages fly
    -> Halo.finish -> facet forces of the boundary tets
    -> gather per owned particle (CSR, global facet order) -> finish_step
    -> impose_velocity_energy

The kernels are the serial solver's, called on the per-rank flat arrays, and
``[mech] scatter`` chooses between two of them as in the serial solver:

* ``"chunks"`` (default): ``_facet_forces_chunks`` with one slab for the
  interior tets and one for the boundary tets, summed in ``_finish_step``.
  A particle's force is then grouped by the partition, so runs on different
  numbers of ranks agree to round-off (measured 1e-14 of the motion);
* ``"csr"``: ``_facet_forces_store`` + ``_gather_csr``, each particle's facets
  in global facet order: the motion does not depend on the number of ranks,
  bit for bit, and equals the serial ``csr`` run's; 2.2 x slower per facet at
  one thread (the serial csr scheme's own cost, benchmarks/mech_mpi_scaling.py).

The other particle kernels are ``_kick_drift``, ``_impose_displacement``,
``_finish_step``, ``_impose_velocity_energy``. The energy terms are per-rank
partial sums added once per block of steps with one ``Allreduce``.
The facet fields of an output (strain, traction, opening) are read from the
history (the law stores the step's strains and tractions there) and the tets'
e_V from the displacements, so no extra recording pass is run.

Output: one ``mech.h5`` through :class:`~mech_solver.output.MechWriter` on rank
0, every frame gathered there (``comm.gather`` of the owned rows).

Checkpoints, two kinds:

* the implicit scheme's window checkpoint (``save_state`` at a window start,
  ``load_state`` before each further iteration): kept *per rank* in memory,
  each rank its own kinematics (owned and ghost), the histories of the facets
  it computes, the clock and held pressures. A window start then costs one
  local copy and no message, as in the serial solver, and the restored ranks
  are bit-identical to where they were;
* the restart checkpoint on disk (``[coupling] checkpoint_every``,
  ``mldpm-run --resume``): ``restart_state`` *gathers* the whole state on rank
  0 in the serial solver's layout, which ``ipc.runner`` writes as one file per
  sync point. So ``ipc.checkpoint`` and its atomic write and newest-common
  logic stay as they are, and a checkpoint resumes on any number of ranks
  (serial included); the price is one gather per checkpoint (every few windows),
  and on resume rank 0 broadcasts the whole state once.
"""

from __future__ import annotations

import math
import time

import numpy as np

from .. import integrator as it
from ..facet_forces import (
    _facet_forces_chunks,
    _facet_forces_store,
    _gather_csr,
    _pressure_forces_chunks,
)
from ..law.kernel import H_TL, H_TM, H_TN, H_WORK
from ..output import MechWriter, damage_indicator
from ..solver import InstabilityError, MechSolver
from .halo import Halo, LocalLayout, ghost_pairs
from .partition import partition_particles, partition_quality


def _world():
    from mpi4py import MPI

    return MPI.COMM_WORLD


class DistributedMechSolver(MechSolver):
    """:class:`MechSolver` with its particles partitioned over the ranks of ``comm``.

    Parameters as :class:`MechSolver`, plus ``comm`` (default COMM_WORLD),
    ``method`` of :func:`~mech_solver.parallel.partition.partition_particles`
    ("metis" or "rcb") and ``parts`` (a given partition, for tests).
    Results (``mech.h5``) are written by rank 0 only; the progress object, if
    any, is used on rank 0 only.
    """

    def __init__(
        self,
        case,
        mesh,
        out_dir=None,
        schedule=None,
        progress=None,
        comm=None,
        method: str = "metis",
        parts: np.ndarray | None = None,
    ):
        comm = _world() if comm is None else comm
        self.comm = comm
        self.rank, self.size = comm.Get_rank(), comm.Get_size()
        self._has_output = out_dir is not None  # the same on every rank: collective
        super().__init__(
            case,
            mesh,
            out_dir if self.rank == 0 else None,
            schedule,
            progress if self.rank == 0 else None,
        )
        self._out_dir_root = self.out_dir
        tn, fp = mesh.tets.nodes, mesh.facets.particles
        w0 = time.perf_counter()
        if parts is None:
            parts = partition_particles(mesh.particles.coords, tn, self.size, method)
        parts = np.asarray(parts, dtype=np.int32)
        if parts.shape != (mesh.particles.n,) or parts.max() >= self.size or parts.min() < 0:
            raise ValueError(
                f"partition must give each of {mesh.particles.n} particles a rank "
                f"in 0..{self.size - 1}"
            )
        self.parts = parts
        self.partition_seconds = time.perf_counter() - w0
        self.layout = L = LocalLayout.build(parts, tn, fp, self.rank, ghost_pairs(parts, tn))
        self._localize(L)
        self.halo = Halo(comm, L)
        self._quality = None
        #: the window checkpoint of :meth:`save_state`: (token, this rank's copies)
        self._snapshot: tuple[int, dict] | None = None
        self._snapshot_id = 0

    # ----------------------------------------------------------------- set-up
    def _localize(self, L: LocalLayout) -> None:
        """Copy this rank's rows out of the serial set-up and drop the global facet arrays."""
        fs = self.facets
        n_own = L.n_own
        local_g = np.concatenate([L.owned_g, L.ghost_g])
        self.coords = np.ascontiguousarray(fs.coords[local_g])
        self.geom = np.ascontiguousarray(fs.geom[L.facets_g])
        self.tet_grad = np.ascontiguousarray(fs.tet_grad[L.tets_g])
        self.hist = np.ascontiguousarray(self.history[L.facets_g])
        self.scatter = self.settings.scatter
        self.facet_local = np.ascontiguousarray(fs.facet_local[L.facets_g])
        csr = self.scatter == "csr"
        self.force = np.zeros((L.facets_g.size if csr else 0, 3))
        self._acc1 = np.zeros((1, n_own, 6))
        self._acc2 = np.zeros((2, L.n_local if not csr else 0, 6))
        self._slabs = self._acc1 if csr else self._acc2
        self._no_rec = (np.zeros((0, 3)), np.zeros(0))
        self._acc_p = np.zeros((1, L.n_local, 6))
        self.mass = np.ascontiguousarray(self.mass[L.owned_g])
        self.inv_mass = np.ascontiguousarray(self.inv_mass[L.owned_g])
        self._basis = np.ascontiguousarray(self._basis[:, L.owned_g])
        g2l = np.full(self.mesh.particles.n, -1, dtype=np.int64)
        g2l[L.owned_g] = np.arange(n_own)
        p_of = self.bc_dof // 6
        keep = g2l[p_of] >= 0
        self.bc_dof = np.ascontiguousarray(6 * g2l[p_of[keep]] + self.bc_dof[keep] % 6)
        self.bc_of = np.ascontiguousarray(self.bc_of[keep])
        self._bc_sets = [g2l[ids][g2l[ids] >= 0] for ids in self._bc_sets]
        self._u_all = np.zeros((L.n_local, 6))
        st = it.MechState.zeros(n_own)
        st.u = self._u_all[:n_own]
        self.state = st
        self._rec_facets = np.repeat(L.tet_owned, 12)
        self._vol_owned = (self.geom[:, 9] * self.geom[:, 10])[self._rec_facets]
        # the global facet arrays are not used any more
        self.facets = None
        self.history = None

    def quality(self) -> dict:
        """Partition quality (:func:`partition_quality`) plus this rank's halo size."""
        if self._quality is None:
            q = partition_quality(self.parts, self.mesh.tets.nodes, self.mesh.facets.particles)
            q["halo_bytes_per_step"] = self.comm.allgather(self.halo.bytes_per_step)
            q["partition_seconds"] = self.partition_seconds
            self._quality = q
        return self._quality

    # ----------------------------------------------------------------- step
    def _facet_forces(self) -> None:
        """Facet loop of this rank with the ghost exchange overlapped (module doc)."""
        L = self.layout
        u = self._u_all
        ni = L.n_interior
        self.halo.start(u)
        if self.scatter != "csr":
            k = 12 * ni
            r3, r1 = self._no_rec
            _facet_forces_chunks(
                u,
                self.coords,
                self.facet_local[:k],
                self.geom[:k],
                L.tet_nodes[:ni],
                self.tet_grad[:ni],
                self.params,
                self.hist[:k],
                self._acc2[0:1],
                False,
                r3,
                r3,
                r3,
                r1,
            )
            self.halo.finish(u)
            _facet_forces_chunks(
                u,
                self.coords,
                self.facet_local[k:],
                self.geom[k:],
                L.tet_nodes[ni:],
                self.tet_grad[ni:],
                self.params,
                self.hist[k:],
                self._acc2[1:2],
                False,
                r3,
                r3,
                r3,
                r1,
            )
            return
        if ni:
            _facet_forces_store(
                u,
                self.coords,
                L.facet_particles[: 12 * ni],
                self.geom[: 12 * ni],
                L.tet_nodes[:ni],
                self.tet_grad[:ni],
                self.params,
                self.hist[: 12 * ni],
                self.force[: 12 * ni],
            )
        self.halo.finish(u)
        if ni < L.tets_g.size:
            k = 12 * ni
            _facet_forces_store(
                u,
                self.coords,
                L.facet_particles[k:],
                self.geom[k:],
                L.tet_nodes[ni:],
                self.tet_grad[ni:],
                self.params,
                self.hist[k:],
                self.force[k:],
            )
        _gather_csr(self.force, self.geom, self.coords, L.csr_ptr, L.csr_entries, self._acc1[0])

    def run_steps(
        self, n: int, dt: float, record: bool = False, t_start: float | None = None
    ) -> None:
        """``n`` steps of length ``dt`` (the sub-steps of the module doc, one Python loop
        iteration each); the energy terms are reduced once at the end."""
        st = self.state
        times, g_u, g_v, w = self._tabulate(n, dt, t_start)
        u, v, du, f = st.u, st.v, st.du, st.f
        wi = we = wd = 0.0
        ke = 0.0
        for k in range(n):
            it._kick_drift(u, v, du, f, self.inv_mass, self.c, dt)
            it._impose_displacement(u, v, du, self.bc_dof, self.bc_of, g_u[k], dt)
            self._facet_forces()
            a, b, c_, e = it._finish_step(
                self._slabs,
                w[k],
                self._basis,
                st.f_int,
                st.f_ext,
                f,
                v,
                du,
                self.mass,
                self.inv_mass,
                self.c,
                dt,
            )
            wr, dke = it._impose_velocity_energy(
                v, f, self.mass, du, self.bc_dof, self.bc_of, g_v[k], dt, st.reaction
            )
            wi += a
            we += b + wr
            wd += c_
            ke = e + dke
        tot = self._allreduce(np.array([wi, we, wd, ke]))
        en = st.energies
        en.internal += tot[0]
        en.external += tot[1]
        en.damping += tot[2]
        en.kinetic = tot[3]
        st.t = float(times[-1])
        st.step += n

    def _allreduce(self, x: np.ndarray) -> np.ndarray:
        from mpi4py import MPI

        out = np.empty_like(x)
        self.comm.Allreduce(x, out, op=MPI.SUM)
        return out

    def check_stability(self) -> None:
        """The serial check, decided together (every rank raises, or none)."""
        bad_u = not np.isfinite(self.state.u).all()
        if self.comm.allreduce(int(bad_u)) == 0:
            e = self.state.energies
            bound = 2.0 * (abs(e.external) + abs(e.internal)) + 1e-12
            if math.isfinite(e.kinetic) and e.kinetic <= bound:
                return
        super().check_stability()
        raise InstabilityError(
            f"explicit integration unstable at t={self.state.t:g} s "
            f"(non-finite displacements on some rank)"
        )

    # ----------------------------------------------------------------- contract
    def initialize(self) -> dict:
        """Evaluate the state at t = 0 on every rank; rank 0 opens ``mech.h5``."""
        self._wall0 = time.monotonic()
        st = self.state
        it._combine(self.load_weights(0.0), self._basis, st.f_ext)
        self._facet_forces()
        np.copyto(st.f_int, self._slabs[:, : self.layout.n_own].sum(axis=0))
        it._sum_forces(st.f_int, st.f_ext, np.zeros_like(st.f), st.f)
        info = {**self._init_info(), "ranks": self.size}
        if self.rank == 0 and self._out_dir_root is not None:
            attrs = {**self._output_attrs(), "mpi_ranks": self.size}
            self.writer = MechWriter(
                self._out_dir_root,
                self.mesh,
                attrs,
                [b.name for b in self.settings.bcs],
                facets=self.settings.output.facets,
                xdmf=self.settings.output.xdmf,
            )
        return info

    def _set_pressure(self, p: np.ndarray) -> None:
        """Hold the tet pressures ``p`` [Pa] (the Biot row of the owned particles)."""
        from ..settings import History

        self._pressure_unit = np.ascontiguousarray(p)
        self._pressure_history = History.constant()
        L = self.layout
        _pressure_forces_chunks(
            self.coords,
            L.facet_particles,
            self.geom,
            np.ascontiguousarray(self._pressure_unit[L.tets_g]),
            float(self.material.b),
            self._acc_p,
        )
        self._basis[-1] = self._acc_p[0, : L.n_own]

    # ----------------------------------------------------------------- gathers
    def local_fields(self) -> dict:
        """This rank's recorded facets' strain, traction, opening and tets' e_V now."""
        h = self.hist[self._rec_facets]
        g = self.geom[self._rec_facets]
        strain = h[:, 0:3]
        traction = h[:, 3:6]
        ell = g[:, 10]
        inv_E0 = 1.0 / self.material.E0
        inv_ET = 1.0 / (self.material.alpha * self.material.E0)
        opening = np.stack(
            [
                ell * (strain[:, 0] - traction[:, 0] * inv_E0),
                ell * (strain[:, 1] - traction[:, 1] * inv_ET),
                ell * (strain[:, 2] - traction[:, 2] * inv_ET),
            ],
            axis=1,
        )
        L = self.layout
        tets = L.tet_owned
        tn = L.tet_nodes[tets]
        gr = self.tet_grad[tets]
        u = self._u_all
        ev = np.zeros(tn.shape[0])
        for a in range(4):  # the arithmetic of facet_forces._tet_ev
            p = tn[:, a]
            ev += u[p, 0] * gr[:, 3 * a] + u[p, 1] * gr[:, 3 * a + 1] + u[p, 2] * gr[:, 3 * a + 2]
        return {"strain": strain, "traction": traction, "opening": opening, "ev": ev}

    def gather_fields(self) -> dict | None:
        """Global u, facet fields, e_V on rank 0 (None elsewhere)."""
        L = self.layout
        loc = self.local_fields()
        fac_g = L.facets_g[self._rec_facets]
        tet_g = L.tets_g[L.tet_owned]
        parts = self.comm.gather(
            (
                L.owned_g,
                self.state.u,
                fac_g,
                loc["strain"],
                loc["traction"],
                loc["opening"],
                tet_g,
                loc["ev"],
            ),
            root=0,
        )
        if self.rank != 0:
            return None
        m = self.mesh
        out = {
            "u": np.empty((m.particles.n, 6)),
            "strain": np.empty((m.facets.n, 3)),
            "traction": np.empty((m.facets.n, 3)),
            "opening": np.empty((m.facets.n, 3)),
            "ev": np.empty(m.tets.n),
        }
        for pid, u, fid, s, t, o, tid, ev in parts:
            out["u"][pid] = u
            out["strain"][fid] = s
            out["traction"][fid] = t
            out["opening"][fid] = o
            out["ev"][tid] = ev
        return out

    def gather_displacements(self) -> np.ndarray | None:
        """(n_particles, 6) displacements on rank 0 (None elsewhere)."""
        parts = self.comm.gather((self.layout.owned_g, self.state.u), root=0)
        if self.rank != 0:
            return None
        u = np.empty((self.mesh.particles.n, 6))
        for pid, x in parts:
            u[pid] = x
        return u

    def gather_history(self) -> np.ndarray | None:
        """(n_facets, N_HISTORY) facet histories on rank 0 (None elsewhere)."""
        L = self.layout
        parts = self.comm.gather(
            (L.facets_g[self._rec_facets], self.hist[self._rec_facets]), root=0
        )
        if self.rank != 0:
            return None
        h = np.empty((self.mesh.facets.n, self.hist.shape[1]))
        for fid, x in parts:
            h[fid] = x
        return h

    def reactions(self) -> dict[str, np.ndarray]:
        """Support force and moment (6,) per bc, summed over the ranks (on every rank)."""
        R = self.state.reaction
        loc = np.array([R[ids].sum(axis=0) for ids in self._bc_sets]).reshape(-1, 6)
        tot = self._allreduce(np.ascontiguousarray(loc))
        return {b.name: tot[i] for i, b in enumerate(self.settings.bcs)}

    def fields_out(self) -> dict[str, np.ndarray] | None:
        """The serial fields_out, gathered on rank 0 (None elsewhere)."""
        g = self.gather_fields()
        if g is None:
            return None
        return {
            "crack_opening_normal": np.ascontiguousarray(np.maximum(g["opening"][:, 0], 0.0)),
            "volumetric_strain": g["ev"],
            "pressure_applied": np.ascontiguousarray(self.current_pressure()),
        }

    def fields_in(self, fields: dict[str, np.ndarray]) -> None:
        """The serial fields_in; every rank must be given the pressures (in a coupled run
        :class:`~mech_solver.parallel.coupled.Leader` broadcasts them with the call)."""
        super().fields_in(fields)

    def write_output(self) -> None:
        """Gather a frame on rank 0 and write it (once per time); collective."""
        if not self._has_output:
            return
        if self._last_output_t == self.state.t:
            return
        t0 = time.perf_counter()
        self._last_output_t = self.state.t
        self.update_elastic_energy()
        reac = self.reactions()
        g = self.gather_fields()
        if self.rank == 0 and self.writer is not None:
            assert g is not None  # rank 0 holds the gathered fields
            dmg = damage_indicator(
                g["strain"], g["traction"], self.material.E0, self.material.alpha
            )
            self.writer.write_frame(
                self.state.t,
                self.state.step,
                g["u"],
                g["strain"],
                g["traction"],
                g["opening"],
                dmg,
                g["ev"],
                self.current_pressure(),
                reac,
                self.state.energies.as_dict(),
            )
        self._n_frames += 1
        self.output_seconds = getattr(self, "output_seconds", 0.0) + time.perf_counter() - t0

    def update_elastic_energy(self) -> None:
        """Recoverable facet energy and the facets' own work, reduced over the ranks."""
        h = self.hist[self._rec_facets]
        E0, ET = self.material.E0, self.material.alpha * self.material.E0
        dens = 0.5 * (h[:, H_TN] ** 2 / E0 + (h[:, H_TM] ** 2 + h[:, H_TL] ** 2) / ET)
        tot = self._allreduce(np.array([self._vol_owned @ dens, self._vol_owned @ h[:, H_WORK]]))
        self.state.energies.elastic = float(tot[0])
        self.facet_work = float(tot[1])

    def finalize(self) -> dict:
        """Close the results on rank 0; the summary (with halo figures) on every rank."""
        waits = self.comm.allgather(self.halo.wait_seconds)
        summary = {
            **self._summary(),
            "ranks": self.size,
            "halo_bytes_per_step": self.comm.allreduce(self.halo.bytes_per_step),
            "halo_wait_max_s": max(waits),
            "output_seconds": getattr(self, "output_seconds", 0.0),
        }
        if self.writer is not None:
            self.writer.close(summary)
            self.writer = None
        return summary

    # ----------------------------------------------------------------- checkpoints
    def save_state(self) -> dict:
        """The window checkpoint of the implicit scheme, kept in memory on every rank.

        Each rank copies its own rows (owned and ghost kinematics, the histories of
        the facets it computes, the clock and held pressures); nothing is sent, so
        a window start costs one local copy, as in the serial solver. Returns a
        token, the same on every rank, that :meth:`load_state` takes back (in a
        coupled run rank 0 hands it to the scheme and the other ranks get it with
        the ``load_state`` call: a few bytes, not the state)."""
        self._snapshot_id += 1
        st = self.state
        snap = {f"state_{k}": getattr(st, k).copy() for k in self._STATE_ARRAYS[1:]}
        snap["u_local"] = self._u_all.copy()  # owned rows (= state.u) and ghosts
        snap["hist_local"] = self.hist.copy()
        snap.update(self._save_clock_and_pressure())
        self._snapshot = (self._snapshot_id, snap)
        return {"rank_snapshot": np.array(self._snapshot_id)}

    def restart_state(self) -> dict | None:
        """The whole state gathered on rank 0, for the restart checkpoint on disk; collective.

        The keys and shapes are :meth:`MechSolver.save_state`'s (global particle and
        facet order), so one file per sync point serves a resume on any number of
        ranks, serial included, and ``ipc.checkpoint`` stays as it is. None on the
        other ranks."""
        g = self.gather_fields()
        h = self.gather_history()
        st = self.state
        dyn = self.comm.gather(
            (self.layout.owned_g, np.stack([getattr(st, k) for k in self._STATE_ARRAYS[1:]])),
            root=0,
        )
        if self.rank != 0:
            return None
        assert g is not None  # rank 0 holds the gathered fields
        rows = np.empty((len(self._STATE_ARRAYS) - 1, self.mesh.particles.n, 6))
        for pid, x in dyn:
            rows[:, pid] = x
        out = {"state_u": g["u"]}
        out.update({f"state_{k}": rows[i] for i, k in enumerate(self._STATE_ARRAYS[1:])})
        out.update(
            facets_history=h,
            facets_strain=g["strain"],
            facets_traction=g["traction"],
            facets_opening=g["opening"],
            facets_volumetric_strain=g["ev"],
        )
        out.update(self._save_clock_and_pressure())
        return out

    def load_state(self, saved: dict) -> None:
        """Go back to :meth:`save_state`'s token (this rank's copy in memory), or take
        this rank's rows of a whole state in the serial layout (:meth:`restart_state`
        or a serial run's checkpoint, read from disk by ``mldpm-run --resume``)."""
        st = self.state
        if "rank_snapshot" in saved:
            token = int(np.asarray(saved["rank_snapshot"]))
            if self._snapshot is None or self._snapshot[0] != token:
                raise ValueError(
                    f"rank {self.rank}: no window checkpoint {token} in memory "
                    f"(the last saved is "
                    f"{self._snapshot[0] if self._snapshot else None})"
                )
            snap = self._snapshot[1]
            np.copyto(self._u_all, snap["u_local"])
            np.copyto(self.hist, snap["hist_local"])
            for k in self._STATE_ARRAYS[1:]:
                np.copyto(getattr(st, k), snap[f"state_{k}"])
            self._load_clock_and_pressure(snap)
            return
        L = self.layout
        u = np.asarray(saved["state_u"])
        h = np.asarray(saved["facets_history"])
        if u.shape != (self.mesh.particles.n, 6) or h.shape[0] != self.mesh.facets.n:
            raise ValueError(
                f"the checkpoint holds {u.shape[0]} particles and {h.shape[0]} "
                f"facets, the mesh {self.mesh.particles.n} and "
                f"{self.mesh.facets.n}: it is another mesh's"
            )
        np.copyto(self._u_all, u[np.concatenate([L.owned_g, L.ghost_g])])
        np.copyto(self.hist, h[L.facets_g])
        for k in self._STATE_ARRAYS[1:]:
            np.copyto(getattr(st, k), np.asarray(saved[f"state_{k}"])[L.owned_g])
        self._load_clock_and_pressure(saved)
