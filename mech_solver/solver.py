"""The explicit LDPM solver, seen by the coupler through ``ipc.contract.CoupledSolver``.

:class:`MechSolver` owns the mesh arrays, the facet loop
(:class:`~mech_solver.facet_forces.FacetSystem`), the state
(:class:`~mech_solver.integrator.MechState`) and the results writer. One
explicit step reads as::

    half_kick -> drift -> impose_displacements -> facet_forces -> external_forces
    -> half_kick_end -> impose_velocities -> account_energy

and runs as three numba passes plus two small serial kernels; blocks of steps
run in one compiled call (:meth:`MechSolver.run_steps`,
:func:`mech_solver.integrator._run_block`), so no Python runs between steps
inside a block.

``advance_to(t)`` subcycles equal steps no larger than the stable step, the
pressures held constant (paper Sec. 4.3.2); the last substep records the
facet fields that ``fields_out`` and ``write_output`` hand on.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from ipc.version import git_commit, package_version
from mldpm_case import Case, CaseConfig, as_config, require

from . import integrator as it
from .facet_forces import FacetSystem
from .kinematics import tet_shape_gradients
from .law import init_history
from .law.kernel import H_TL, H_TM, H_TN, H_WORK
from .loads import bc_dofs, load_basis
from .mass import critical_time_step, lumped_mass, omega_max_squared
from .output import MechWriter, damage_indicator
from .settings import (
    History,
    MechSettings,
    check_against_mesh,
    check_time_step,
    load_pressure_file,
)


def validate_case(case: CaseConfig | Case, mesh=None) -> MechSettings:
    """Validate ``[mech]`` fully before any step; return the settings.

    Without a mesh: keys, types, ranges, material. With a mesh also the set
    names, the pressure file length and the time step against the stable
    limit (which needs the mass and stiffness of the mesh).

    Raises
    ------
    mldpm_case.CaseError
        Naming the file, the key and the fix.
    """
    case = as_config(case, ("mech",))
    settings = require(case, "mech", "the mechanics solver")
    if mesh is not None:
        check_against_mesh(case, settings, mesh)
        StableStep(mesh, settings).check(case)
    return settings


class StableStep:
    """The stable explicit step of a mesh for a material (see :mod:`mech_solver.mass`)."""

    def __init__(self, mesh, settings: MechSettings, facets: FacetSystem | None = None):
        mat = settings.material
        self.mass = lumped_mass(mesh.particles, mat.rho_s, settings.time.mass_scale)
        if facets is None:
            grad = tet_shape_gradients(mesh.particles.coords, mesh.tets.nodes)
            facets = FacetSystem(mesh, mat.to_array(), init_history(mesh.facets.n), grad)
        # the stiffest normal tangent the law can reach: E0, or the compaction
        # unloading modulus k_d E0 / hardening moduli H_c E0 if a case sets them above E0
        E_N = mat.E0 * max(1.0, mat.k_d, mat.H_c0, mat.H_c1)
        E_T = mat.alpha * mat.E0
        self.omega2 = omega_max_squared(lambda x: -facets.elastic_forces(x, E_N, E_T), self.mass)
        self.dt_stable = critical_time_step(self.omega2, settings.time.mass_damping)
        self.settings = settings

    def check(self, case: CaseConfig) -> float:
        return check_time_step(case, self.settings, self.dt_stable)


class StepMesh:
    """What :class:`MechSolver` keeps of the mesh once the writer has its geometry.

    The facet arrays the loop needs are packed in :class:`FacetSystem` (frames, areas,
    lengths: ``geom``), so after ``initialize`` the mesh's own facet arrays (vertices,
    centroids, frames: about 230 B per facet) and the flow lattice (about 40 B per
    facet) are only the reader's copy; dropping them is what
    ``benchmarks/memory_budget.py`` measures. Kept: the particles and tets (shared with
    the loop), the node sets, the counts and the fingerprint.
    """

    class _Counts:
        def __init__(self, n: int, n_nodes: int = 0, n_elements: int = 0):
            self.n, self.n_nodes, self.n_elements = n, n_nodes, n_elements

    def __init__(self, mesh):
        self.particles = mesh.particles
        self.tets = mesh.tets
        self.facets = self._Counts(mesh.facets.n)
        flow = mesh.flow  # a stand-in mesh (benchmarks) may carry only the element count
        self.flow = self._Counts(0, getattr(flow, "n_nodes", 0), flow.n_elements)
        self.node_sets = mesh.node_sets
        self.fingerprint = mesh.fingerprint

    @classmethod
    def of(cls, mesh) -> StepMesh:
        return mesh if isinstance(mesh, cls) else cls(mesh)


class InstabilityError(RuntimeError):
    """The explicit integration blew up (non-finite or exploding kinetic energy)."""


class MechSolver:
    """Explicit LDPM (paper Sec. 3.1) implementing ``ipc.contract.CoupledSolver``.

    Parameters
    ----------
    case : mldpm_case.CaseConfig (a parsed :class:`mldpm_case.Case` is read into one)
    mesh : mesh_gen.mesh.Mesh
    out_dir : where ``mech.h5`` / ``mech.xdmf`` go (None: no files)
    schedule : ipc.schedule.Schedule, optional (read from ``[coupling]`` if absent)
    progress : ipc.progress.Progress-like with ``update(step=, t=, **numbers)``, optional
    """

    role = "mech"

    def __init__(
        self,
        case: CaseConfig | Case,
        mesh,
        out_dir: str | Path | None = None,
        schedule=None,
        progress=None,
    ):
        import ipc.schedule  # noqa: F401  (registers the [coupling] reader)

        self.case = case = as_config(case, ("mech", "coupling"))
        self.mesh = mesh
        self.settings = s = require(case, "mech", "the mechanics solver")
        check_against_mesh(case, s, mesh)
        if schedule is None:
            schedule = case.coupling
        self.schedule = schedule
        self.out_dir = Path(out_dir) if out_dir is not None else None
        self.progress = progress
        mat = s.material
        self.material = mat
        self.params = mat.to_array()
        self.history = init_history(mesh.facets.n, mat)
        grad = tet_shape_gradients(mesh.particles.coords, mesh.tets.nodes)
        self.facets = FacetSystem(mesh, self.params, self.history, grad, scatter=s.scatter)
        stable = StableStep(mesh, s, self.facets)
        self.dt_stable = stable.dt_stable
        self.dt = stable.check(case)
        self.mass = stable.mass
        self.inv_mass = 1.0 / self.mass
        base_mass = self.mass[:, 0].sum() / s.time.mass_scale
        self.added_mass = float(self.mass[:, 0].sum() - base_mass)
        self.c = s.time.mass_damping
        # boundary conditions and loads
        self.bc_dof, self.bc_of = bc_dofs(mesh, s.bcs)
        self._bc_sets = [mesh.node_sets[b.set] for b in s.bcs]
        n = mesh.particles.n
        bases = [load_basis(mesh, ld) for ld in s.loads]
        self._histories: list[History] = [ld.history for ld in s.loads]
        self.pressure = np.zeros(mesh.tets.n)
        self._pressure_unit = np.zeros(mesh.tets.n)
        self._pressure_history = History(np.array([0.0]), np.array([0.0]))
        if s.pressure is not None:
            if s.pressure.file is not None:
                self._pressure_unit = load_pressure_file(s.pressure.file)
            else:
                self._pressure_unit = np.full(mesh.tets.n, s.pressure.value)
            self._pressure_history = s.pressure.history
        # the Biot forces are the last basis row; its weight is the pressure history
        bases.append(self.facets.pressure_forces(self._pressure_unit, mat.b))
        #: implicit windows: the received pressures are the proposal for the end of the
        #: next window, held over it from its start (set by ipc.schemes.ImplicitSerial)
        self.hold_next_window_pressure = False
        self._pressure_target: np.ndarray | None = None
        self._basis = np.ascontiguousarray(np.stack(bases))
        self._weights = np.zeros(len(bases))
        self._energy = np.zeros(4)
        self.state = it.MechState.zeros(n)
        self.writer: MechWriter | None = None
        self._wall0 = None
        self._last_output_t = None
        self._n_frames = 0

    # ================================================================ contract
    def initialize(self) -> dict:
        """Open the results, evaluate the state at t = 0; return the init-sync info."""
        self._wall0 = time.monotonic()
        st = self.state
        self.external_forces(0.0, st.f_ext)
        self.facets.forces(st.u, st.f_int, record=True)
        it._sum_forces(st.f_int, st.f_ext, np.zeros_like(st.f), st.f)
        if self.out_dir is not None:
            attrs = self._output_attrs()
            self.writer = MechWriter(
                self.out_dir,
                self.mesh,
                attrs,
                [b.name for b in self.settings.bcs],
                facets=self.settings.output.facets,
                xdmf=self.settings.output.xdmf,
            )
        self.mesh = StepMesh.of(self.mesh)  # the writer has the geometry: keep what a step needs
        return self._init_info()

    def _output_attrs(self) -> dict:
        """The run's attributes stored in ``mech.h5`` (case, mesh, version, time step)."""
        return {
            "case_text": self.case.text,
            "case_path": self.case.path,
            "mesh_fingerprint": self.mesh.fingerprint,
            "version": package_version(),
            "git_commit": git_commit(),
            "dt": self.dt,
            "dt_stable": self.dt_stable,
            "mass_scale": self.settings.time.mass_scale,
            "added_mass": self.added_mass,
            "mass_damping": self.c,
            "material": repr(self.material.as_dict()),
        }

    def _init_info(self) -> dict:
        """What the mechanics tells its peer at the init sync point."""
        sch = self.schedule
        return {
            "role": self.role,
            "mesh_fingerprint": self.mesh.fingerprint,
            "counts": {
                "particles": self.mesh.particles.n,
                "tets": self.mesh.tets.n,
                "facets": self.mesh.facets.n,
                "flow_elements": self.mesh.flow.n_elements,
            },
            "k_time": sch.k_time if sch is not None else 1.0,
            "sync_times": sch.sync_times.tolist() if sch is not None else [],
            "scheme": sch.scheme if sch is not None else "jacobi",
            "biot_coefficient": self.material.b,
            # isotropic expansion strains every facet equally, so the lattice's drained
            # bulk modulus is exactly E0/3 (docs/coupling.md); beta = b^2 / K_dr
            "drained_bulk_modulus": self.material.E0 / 3.0,
        }

    def fields_out(self) -> dict[str, np.ndarray]:
        """Normal crack openings max(delta_N, 0) (n_facets,) [m], e_V (n_tets,) [-] and
        the pore pressures applied now (n_tets,) [Pa] (what these strains answer to,
        the lagged pressure of the fixed-stress split).

        Compaction closure (delta_N < 0 in compression) is not a crack the
        fluid can fill, so it is sent as zero opening.
        """
        return {
            "crack_opening_normal": np.ascontiguousarray(
                np.maximum(self.facets.opening[:, 0], 0.0)
            ),
            "volumetric_strain": self.facets.volumetric_strain.copy(),
            "pressure_applied": np.ascontiguousarray(self.current_pressure()),
        }

    def fields_in(self, fields: dict[str, np.ndarray]) -> None:
        """Take the peer's tet pressures [Pa], held constant over the next coupling step."""
        p = np.ascontiguousarray(fields["pressure"], dtype=np.float64)
        if p.shape != (self.mesh.tets.n,):
            raise ValueError(f"pressure must have shape ({self.mesh.tets.n},), got {p.shape}")
        if not np.all(np.isfinite(p)):
            raise ValueError("received non-finite pressures")
        if self.hold_next_window_pressure:
            self._pressure_target = p.copy()  # applied when the next window starts
            return
        self._set_pressure(p)

    def _set_pressure(self, p: np.ndarray) -> None:
        """Hold the tet pressures ``p`` [Pa] from now on (the Biot row of the basis)."""
        self._pressure_unit = np.ascontiguousarray(p)
        self._pressure_history = History.constant()
        self.facets.pressure_forces(self._pressure_unit, self.material.b, self._basis[-1])

    def advance_to(self, t_mech: float) -> None:
        """Subcycle equal explicit steps (each <= dt) from the current time to ``t_mech``.

        The steps run in compiled blocks that end on multiples of
        ``check_every``; between blocks the run is checked for stability and
        progress is reported.
        """
        st = self.state
        span = t_mech - st.t
        if span <= 0.0:
            return
        if self._pressure_target is not None:
            # the implicit window's proposal is held from the window's start: the
            # pore-pressure stiffness is then taken at the window's end (backward Euler);
            # a ramp from the start pressure is unstable once windows are a few steps
            # long (docs/coupling.md, "Pressures in an implicit window")
            self._set_pressure(self._pressure_target)
            self._pressure_target = None
        n = max(1, math.ceil(span / self.dt * (1.0 - 1e-12)))
        dt = span / n
        check = self.settings.time.check_every
        w0 = time.monotonic()
        t0, done = st.t, 0
        while done < n:
            m = min(check - st.step % check, n - done)
            self.run_steps(m, dt, record=(done + m == n), t_start=t0 + done * dt)
            done += m
            self.check_stability()
            if self.progress is not None:
                e = st.energies
                wall = time.monotonic() - w0
                self.progress.update(
                    step=st.step,
                    t=st.t,
                    ke_over_external=e.kinetic / max(abs(e.external), 1e-300),
                    steps_per_s=done / max(wall, 1e-9),
                )
        st.t = t_mech  # exact sync time (no round-off drift)

    def write_output(self) -> None:
        """Write a frame of the current state (once per time)."""
        if self.writer is None or self._last_output_t == self.state.t:
            return
        self._last_output_t = self.state.t
        self.update_elastic_energy()
        fs = self.facets
        dmg = damage_indicator(fs.strain, fs.traction, self.material.E0, self.material.alpha)
        self.writer.write_frame(
            self.state.t,
            self.state.step,
            self.state.u,
            fs.strain,
            fs.traction,
            fs.opening,
            dmg,
            fs.volumetric_strain,
            self.current_pressure(),
            self.reactions(),
            self.state.energies.as_dict(),
        )
        self._n_frames += 1

    def _summary(self) -> dict:
        """The end-of-run figures (energies updated first); the distributed solver adds its own."""
        wall = time.monotonic() - self._wall0 if self._wall0 is not None else 0.0
        self.update_elastic_energy()
        st = self.state
        return {
            "role": self.role,
            "steps": st.step,
            "t": st.t,
            "dt": self.dt,
            "dt_stable": self.dt_stable,
            "wall": wall,
            "frames": self._n_frames,
            "facet_updates_per_s": st.step * self.mesh.facets.n / max(wall, 1e-9),
            "added_mass": self.added_mass,
            **{f"energy_{k}": v for k, v in st.energies.as_dict().items()},
        }

    def finalize(self) -> dict:
        """Close the results; a short summary."""
        summary = self._summary()
        if self.writer is not None:
            self.writer.close(summary)
            self.writer = None
        return summary

    # ================================================================ checkpoint
    _STATE_ARRAYS = ("u", "v", "du", "f", "f_int", "f_ext", "f_biot", "reaction")
    _FACET_ARRAYS = ("history", "strain", "traction", "opening", "volumetric_strain")

    def save_state(self) -> dict:
        """The whole state at the current sync point, as plain arrays (copies)."""
        st = self.state
        out = {f"state_{k}": getattr(st, k).copy() for k in self._STATE_ARRAYS}
        out.update({f"facets_{k}": getattr(self.facets, k).copy() for k in self._FACET_ARRAYS})
        out.update(self._save_clock_and_pressure())
        return out

    def _save_clock_and_pressure(self) -> dict:
        """Time, step, energies and the held pressures (the same on every MPI rank)."""
        st = self.state
        e = st.energies
        out = {
            "scalars": np.array(
                [st.t, st.step, e.external, e.internal, e.damping, e.kinetic, e.elastic]
            ),
            "pressure_unit": self._pressure_unit.copy(),
            "pressure_history": np.stack(
                [self._pressure_history.times, self._pressure_history.values]
            ),
        }
        if self._pressure_target is not None:
            out["pressure_target"] = self._pressure_target.copy()
        return out

    def load_state(self, saved: dict) -> None:
        """Go back to a state of :meth:`save_state` (arrays copied in place)."""
        st = self.state
        for k in self._STATE_ARRAYS:
            np.copyto(getattr(st, k), saved[f"state_{k}"])
        for k in self._FACET_ARRAYS:
            np.copyto(getattr(self.facets, k), saved[f"facets_{k}"])
        self._load_clock_and_pressure(saved)

    def _load_clock_and_pressure(self, saved: dict) -> None:
        """Restore what :meth:`_save_clock_and_pressure` saved (the Biot row recomputed)."""
        st = self.state
        sc = np.asarray(saved["scalars"])
        st.t, st.step = float(sc[0]), int(sc[1])
        e = st.energies
        e.external, e.internal, e.damping, e.kinetic, e.elastic = (float(x) for x in sc[2:])
        ph = np.asarray(saved["pressure_history"])
        self._set_pressure(np.array(saved["pressure_unit"]))
        self._pressure_history = History(ph[0].copy(), ph[1].copy())
        self._pressure_target = (
            np.array(saved["pressure_target"]) if "pressure_target" in saved else None
        )

    # ================================================================ the step
    def step(self, dt: float, record: bool = False) -> None:
        """One central-difference step of length ``dt`` (see :mod:`mech_solver.integrator`)."""
        self.run_steps(1, dt, record)

    def _tabulate(self, n: int, dt: float, t_start: float | None):
        """The step end times, the bc displacements ``g_u``, velocities ``g_v`` (n, n_bcs) and the load
        multipliers ``w`` (n, n_loads + 1, the last the held pressure's) at the ends of
        the next ``n`` steps of ``dt`` from ``t_start`` (default the state's time)."""
        t0 = self.state.t if t_start is None else t_start
        times = t0 + dt * np.arange(1, n + 1)
        g_u = np.empty((n, len(self.settings.bcs)))
        g_v = np.empty_like(g_u)
        for ib, b in enumerate(self.settings.bcs):
            g_u[:, ib], g_v[:, ib] = b.prescribed_at(times)
        w = np.empty((n, self._basis.shape[0]))
        for k, h in enumerate(self._histories):
            w[:, k] = h.value_at(times)
        w[:, -1] = self._pressure_history.value_at(times)
        return times, g_u, g_v, w

    def run_steps(
        self, n: int, dt: float, record: bool = False, t_start: float | None = None
    ) -> None:
        """``n`` steps of length ``dt`` in one compiled call (:func:`integrator._run_block`).

        Each step: half kick + drift (particles), prescribed displacements,
        the facet loop (strain -> law -> force slabs), sum of slabs and loads
        with the second half kick and the energy terms (particles), prescribed
        velocities with the reactions. The bc values and load multipliers of
        every step are tabulated here first (vectorised over the steps).
        With ``record`` the facet fields of the last step are kept.
        """
        st = self.state
        times, g_u, g_v, w = self._tabulate(n, dt, t_start)
        fs = self.facets
        en = self._energy
        e = st.energies
        en[:] = (0.0, 0.0, 0.0, e.kinetic)
        facets, scratch, rec = fs.kernel_arrays()
        it.run_block(
            n,
            dt,
            self.c,
            it.Dynamics(
                st.u, st.v, st.du, st.f, st.f_int, st.f_ext, st.reaction, self.mass, self.inv_mass
            ),
            it.Supports(self.bc_dof, self.bc_of, g_u, g_v),
            it.Loads(w, self._basis),
            facets,
            scratch,
            fs.scatter == "csr",
            record,
            rec,
            en,
        )
        e.internal += en[0]
        e.external += en[1]
        e.damping += en[2]
        e.kinetic = en[3]
        st.t = float(times[-1])
        st.step += n

    def load_weights(self, t: float) -> np.ndarray:
        """Multipliers of the load bases at time t: h_k(t) for each load, h_p(t) for Biot."""
        w = self._weights
        for k, h in enumerate(self._histories):
            w[k] = h.value(t)
        w[-1] = self._pressure_history.value(t)
        return w

    def external_forces(self, t: float, out: np.ndarray) -> None:
        """Loads and Biot forces at time t: sum_k h_k(t) F_k + h_p(t) F_biot."""
        it._combine(self.load_weights(t), self._basis, out)

    def check_stability(self) -> None:
        """Stop with a clear message if the integration diverges."""
        e = self.state.energies
        bound = 2.0 * (abs(e.external) + abs(e.internal)) + 1e-12
        if not math.isfinite(e.kinetic) or not np.isfinite(self.state.u).all() or e.kinetic > bound:
            raise InstabilityError(
                f"explicit integration unstable at t={self.state.t:g} s, step {self.state.step}: "
                f"kinetic energy {e.kinetic:g} J vs work {e.external:g} J; dt={self.dt:g} s, "
                f"estimated stable limit {self.dt_stable:g} s; lower [mech.time] dt or "
                f"safety_factor"
            )

    # ================================================================ queries
    def current_pressure(self) -> np.ndarray:
        """Pore pressure acting on each tet now [Pa]."""
        return self._pressure_unit * self._pressure_history.value(self.state.t)

    def reactions(self) -> dict[str, np.ndarray]:
        """Support force and moment (6,) on each bc's node set [N, N m]."""
        R = self.state.reaction
        return {
            b.name: R[ids].sum(axis=0)
            for b, ids in zip(self.settings.bcs, self._bc_sets, strict=True)
        }

    def update_elastic_energy(self) -> None:
        """Recoverable facet energy sum A ell (t_N^2/E0 + t_T^2/E_T)/2 from the history."""
        h = self.history
        g = self.facets.geom
        vol = g[:, 9] * g[:, 10]
        E0, ET = self.material.E0, self.material.alpha * self.material.E0
        dens = 0.5 * (h[:, H_TN] ** 2 / E0 + (h[:, H_TM] ** 2 + h[:, H_TL] ** 2) / ET)
        self.state.energies.elastic = float(vol @ dens)
        self.facet_work = float(vol @ h[:, H_WORK])
