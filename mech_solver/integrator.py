"""Central-difference (velocity-Verlet) integration of Eqs. 9-10, as named sub-steps.

One explicit step from ``t_n`` to ``t_n+1 = t_n + dt`` (see
:meth:`mech_solver.solver.MechSolver.step`, which reads as this list)::

    half_kick      v_n+1/2 = v_n + dt/2 (f_n / M - c v_n)
    drift          du = dt v_n+1/2;  u_n+1 = u_n + du
    (constraints)  prescribed components: u_n+1 = g(t_n+1), v_n+1/2 = du / dt
    facet_forces   f_n+1 = f_int(u_n+1) + f_ext(t_n+1) + f_biot
    half_kick_end  v_n+1 = (v_n+1/2 + dt/2 f_n+1 / M) / (1 + c dt/2)
    (constraints)  prescribed components: v_n+1 = g'(t_n+1), reaction R_n+1
    energy         work increments by the trapezoidal rule on du

With ``c`` = 0 this is the standard second-order central-difference scheme.
The damping force ``-c M v`` (mass-proportional, ``c`` [1/s]) is treated
explicitly in the first half kick and implicitly in the second, which together
give the classic central-difference update
``v_n+1/2 = ((1 - c dt/2) v_n-1/2 + dt f_n / M) / (1 + c dt/2)``.

All arrays are (n_particles, 6): three translations [m] and three rotations
[rad] per particle; forces [N] and moments [N m] likewise; ``inv_mass`` the
reciprocal of the lumped diagonal mass (:mod:`mech_solver.mass`).

The sub-steps run as three numba passes per step: :func:`_kick_drift`
(half_kick + drift), the facet loop (``FacetSystem.slabs``) and
:func:`_finish_step` (sum of the facet-force slabs and the loads,
half_kick_end, energy); the constraints are two small kernels over the
prescribed dofs only; :func:`_run_block` runs many steps in one compiled call.
Only the facet loop is parallel: particles are ~60 times fewer than facets, so
the particle passes cost < 1% of a step serially, and one parallel region per
step keeps the threads' fork/join cost (and their exposure to a busy machine)
at one per step.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numba import njit, prange

from .config import NJIT_PARALLEL, NJIT_SERIAL
from .facet_forces import (
    FacetArrays,
    FacetRecord,
    FacetScratch,
    _facet_forces_chunks,
    _facet_forces_store,
    _gather_csr,
)


class Dynamics(NamedTuple):
    """The particle arrays a block of steps advances, as passed to numba.

    Attributes
    ----------
    u : (n_particles, 6) float64
        Displacements [m] and rotations [rad].
    v : (n_particles, 6) float64
        Velocities [m/s, rad/s].
    du : (n_particles, 6) float64
        Increment of the last step [m, rad].
    f : (n_particles, 6) float64
        Total force and moment [N, N m].
    f_int : (n_particles, 6) float64
        Facet (internal) forces [N, N m].
    f_ext : (n_particles, 6) float64
        Loads incl. Biot [N, N m].
    reaction : (n_particles, 6) float64
        Support reactions at the prescribed dofs, zero elsewhere [N, N m].
    mass : (n_particles, 6) float64
        Lumped diagonal mass [kg, kg m^2].
    inv_mass : (n_particles, 6) float64
        Its reciprocal [1/kg, 1/(kg m^2)].
    """

    u: np.ndarray
    v: np.ndarray
    du: np.ndarray
    f: np.ndarray
    f_int: np.ndarray
    f_ext: np.ndarray
    reaction: np.ndarray
    mass: np.ndarray
    inv_mass: np.ndarray


class Supports(NamedTuple):
    """Prescribed dofs and their values over a block of ``n`` steps.

    Attributes
    ----------
    dof : (n_prescribed,) int64
        Flat index ``6 p + d`` of each prescribed component.
    bc_of : (n_prescribed,) int64
        Which boundary condition prescribes it.
    g_u : (n, n_bc) float64
        Prescribed displacement [m or rad] of each bc at each step's end.
    g_v : (n, n_bc) float64
        Prescribed velocity [m/s or rad/s] of each bc at each step's end.
    """

    dof: np.ndarray
    bc_of: np.ndarray
    g_u: np.ndarray
    g_v: np.ndarray


class Loads(NamedTuple):
    """External loads over a block of ``n`` steps: f_ext = sum_k weights[k] basis[k].

    Attributes
    ----------
    weights : (n, n_loads) float64
        Multiplier h_k(t) of each load basis at each step's end [-].
    basis : (n_loads, n_particles, 6) float64
        Force and moment of each load at unit multiplier [N, N m] (the last
        row: the Biot forces of the unit pressure field).
    """

    weights: np.ndarray
    basis: np.ndarray


@njit(**NJIT_SERIAL)
def _kick_drift(u, v, du, f, inv_mass, c, dt):
    """half_kick then drift, fused: one pass over the particles (serial, see the module doc)."""
    h = 0.5 * dt
    for p in range(v.shape[0]):
        for d in range(6):
            w = v[p, d] + h * (f[p, d] * inv_mass[p, d] - c * v[p, d])
            v[p, d] = w
            x = dt * w
            du[p, d] = x
            u[p, d] += x


@njit(**NJIT_SERIAL)
def _finish_step(slabs, weights, basis, f_int, f_ext, f, v, du, mass, inv_mass, c, dt):
    """The particle half of a step after the facet loop, fused into one pass.

    f_int = sum of the facet-force slabs; f_ext = sum_k weights[k] basis[k]
    (both overwritten, their previous values enter the trapezoidal work);
    f = f_int + f_ext; second half kick; and the step's energy terms: returns
    (dW_internal, dW_loads, dW_damping, kinetic energy) before the prescribed
    velocities are imposed (:func:`_impose_velocity_energy` corrects them).
    """
    h = 0.5 * dt
    s = 1.0 / (1.0 + c * h)
    n_slabs = slabs.shape[0]
    n_loads = weights.shape[0]
    inv_dt = 1.0 / dt
    wi = 0.0
    we = 0.0
    wd = 0.0
    ke = 0.0
    for p in range(f.shape[0]):
        for d in range(6):
            fi = 0.0
            for q in range(n_slabs):
                fi += slabs[q, p, d]
            fe = 0.0
            for q in range(n_loads):
                fe += weights[q] * basis[q, p, d]
            x = du[p, d]
            wi -= 0.5 * x * (f_int[p, d] + fi)
            we += 0.5 * x * (f_ext[p, d] + fe)
            vh = x * inv_dt
            wd += c * mass[p, d] * vh * vh * dt
            f_int[p, d] = fi
            f_ext[p, d] = fe
            ft = fi + fe
            f[p, d] = ft
            w = (v[p, d] + h * ft * inv_mass[p, d]) * s
            v[p, d] = w
            ke += 0.5 * mass[p, d] * w * w
    return wi, we, wd, ke


@njit(**NJIT_SERIAL)
def _impose_displacement(u, v, du, dof, bc_of, g_u, dt):
    """Prescribed components: u = g_u[bc], du = u - u_old, v_half = du / dt."""
    uf = u.reshape(-1)
    vf = v.reshape(-1)
    duf = du.reshape(-1)
    for q in range(dof.shape[0]):
        i = dof[q]
        old = uf[i] - duf[i]
        new = g_u[bc_of[q]]
        uf[i] = new
        duf[i] = new - old
        vf[i] = (new - old) / dt


@njit(**NJIT_SERIAL)
def _impose_velocity_energy(v, f, mass, du, dof, bc_of, g_v, dt, reaction):
    """Prescribed components take v = g_v[bc]; returns (reaction work, kinetic correction) [J].

    The reaction R (the force the support adds so that the dof follows g) is
    set at the prescribed dofs only (``reaction`` holds the previous step's
    values there); its work over the step is trapezoidal on du like the other
    forces. The kinetic energy of :func:`_finish_step` used
    the free velocity there; the correction replaces it by g_v.
    """
    vf = v.reshape(-1)
    ff = f.reshape(-1)
    mf = mass.reshape(-1)
    duf = du.reshape(-1)
    rf = reaction.reshape(-1)
    wr = 0.0
    dke = 0.0
    for q in range(dof.shape[0]):
        i = dof[q]
        gv = g_v[bc_of[q]]
        r = mf[i] * (gv - duf[i] / dt) * (2.0 / dt) - ff[i]
        wr += 0.5 * duf[i] * (rf[i] + r)
        rf[i] = r
        dke += 0.5 * mf[i] * (gv * gv - vf[i] * vf[i])
        vf[i] = gv
    return wr, dke


@njit(**NJIT_SERIAL)
def _run_block(n, dt, c, dyn, sup, loads, facets, scratch, csr, record_last, rec, energy):
    """``n`` explicit steps in compiled code: no Python between the passes of a step.

    Parameters
    ----------
    n : int
        Steps to take.
    dt : float
        Step [s].
    c : float
        Mass-proportional damping [1/s].
    dyn : Dynamics
        Particle state and mass, advanced in place.
    sup : Supports
        Prescribed dofs; ``g_u[k]``, ``g_v[k]`` are step k's values.
    loads : Loads
        ``weights[k]`` are step k's load multipliers.
    facets : FacetArrays
        The facet loop's mesh arrays, parameters and history (history updated in place).
    scratch : FacetScratch
        Work arrays of the scatter scheme.
    csr : bool
        Scatter scheme (False: per-chunk slabs; True: per-facet forces + CSR gather).
    record_last : bool
        Record the facet fields at the last step into ``rec``.
    rec : FacetRecord
        Strain, traction, opening (n_facets, 3) and e_V (n_tets,) of the recorded step.
    energy : (4,) float64
        Internal, external, damping work added; kinetic energy set [J].
    """
    u = dyn.u
    v = dyn.v
    du = dyn.du
    f = dyn.f
    mass = dyn.mass
    inv_mass = dyn.inv_mass
    fa = facets
    sc = scratch
    for k in range(n):
        _kick_drift(u, v, du, f, inv_mass, c, dt)
        _impose_displacement(u, v, du, sup.dof, sup.bc_of, sup.g_u[k], dt)
        record = record_last and k == n - 1
        if csr and not record:
            _facet_forces_store(
                u,
                fa.coords,
                fa.facet_particles,
                fa.geom,
                fa.tet_nodes,
                fa.tet_grad,
                fa.params,
                fa.history,
                sc.force,
            )
            _gather_csr(sc.force, fa.geom, fa.coords, sc.ptr, sc.entries, sc.acc1[0])
            slabs = sc.acc1
        else:
            _facet_forces_chunks(
                u,
                fa.coords,
                fa.facet_local,
                fa.geom,
                fa.tet_nodes,
                fa.tet_grad,
                fa.params,
                fa.history,
                sc.acc,
                record,
                rec.strain,
                rec.traction,
                rec.opening,
                rec.volumetric_strain,
            )
            slabs = sc.acc
        wi, we, wd, ke = _finish_step(
            slabs,
            loads.weights[k],
            loads.basis,
            dyn.f_int,
            dyn.f_ext,
            f,
            v,
            du,
            mass,
            inv_mass,
            c,
            dt,
        )
        wr, dke = _impose_velocity_energy(
            v, f, mass, du, sup.dof, sup.bc_of, sup.g_v[k], dt, dyn.reaction
        )
        energy[0] += wi
        energy[1] += we + wr
        energy[2] += wd
        energy[3] = ke + dke


def run_block(
    n: int,
    dt: float,
    c: float,
    dyn: Dynamics,
    sup: Supports,
    loads: Loads,
    facets: FacetArrays,
    scratch: FacetScratch,
    csr: bool,
    record_last: bool,
    rec: FacetRecord,
    energy: np.ndarray,
) -> None:
    """Checked entry to :func:`_run_block` (same arguments): shapes of the step tables."""
    n_p = dyn.u.shape[0]
    if sup.g_u.shape[0] < n or sup.g_v.shape != sup.g_u.shape or loads.weights.shape[0] < n:
        raise ValueError(
            f"bc and load tables must have >= {n} rows, got {sup.g_u.shape}, "
            f"{sup.g_v.shape}, {loads.weights.shape}"
        )
    if loads.basis.shape[1:] != (n_p, 6) or loads.weights.shape[1] != loads.basis.shape[0]:
        raise ValueError(
            f"load basis {loads.basis.shape} does not match weights "
            f"{loads.weights.shape} and {n_p} particles"
        )
    if energy.shape != (4,):
        raise ValueError(f"energy must have shape (4,), got {energy.shape}")
    _run_block(n, dt, c, dyn, sup, loads, facets, scratch, csr, record_last, rec, energy)


@njit(**NJIT_PARALLEL)
def _sum_forces(f_int, f_ext, f_biot, f):
    for p in prange(f.shape[0]):
        for d in range(6):
            f[p, d] = f_int[p, d] + f_ext[p, d] + f_biot[p, d]


@njit(**NJIT_PARALLEL)
def _kinetic_energy(v, mass):
    e = 0.0
    for p in prange(v.shape[0]):
        for d in range(6):
            e += 0.5 * mass[p, d] * v[p, d] * v[p, d]
    return e


@njit(**NJIT_PARALLEL)
def _combine(weights, basis, out):
    """out = sum_k weights[k] basis[k] for (n_loads, n_particles, 6) basis."""
    for p in prange(out.shape[0]):
        for d in range(6):
            s = 0.0
            for k in range(weights.shape[0]):
                s += weights[k] * basis[k, p, d]
            out[p, d] = s


def _zeros(n):
    return np.zeros((n, 6))


@dataclass
class Energies:
    """Running energy balance of the run [J] (all since t = 0)."""

    #: work of loads, Biot forces and support reactions
    external: float = 0.0
    #: work of the facet forces (stored + dissipated)
    internal: float = 0.0
    #: work dissipated by mass-proportional damping
    damping: float = 0.0
    #: current kinetic energy
    kinetic: float = 0.0
    #: recoverable (elastic) facet energy at the last record
    elastic: float = 0.0

    @property
    def dissipated(self) -> float:
        """Internal work not stored elastically (fracture, compaction, friction) [J]."""
        return self.internal - self.elastic

    def as_dict(self) -> dict:
        return {
            "external": self.external,
            "internal": self.internal,
            "elastic": self.elastic,
            "dissipated": self.dissipated,
            "kinetic": self.kinetic,
            "damping": self.damping,
        }


@dataclass
class MechState:
    """Everything that changes during a run (one value per particle dof)."""

    #: (n_particles, 6) displacements [m] and rotations [rad]
    u: np.ndarray
    #: (n_particles, 6) velocities [m/s, rad/s]
    v: np.ndarray
    #: (n_particles, 6) last step's displacement increment
    du: np.ndarray
    #: (n_particles, 6) total force on each dof at the current time [N, N m]
    f: np.ndarray
    #: (n_particles, 6) facet (internal) forces
    f_int: np.ndarray
    #: (n_particles, 6) load forces incl. Biot
    f_ext: np.ndarray
    #: (n_particles, 6) Biot forces of the current pressure field (Eq. 8)
    f_biot: np.ndarray
    #: (n_particles, 6) support reactions at prescribed dofs (zero elsewhere)
    reaction: np.ndarray
    #: current time [s, mech time]
    t: float = 0.0
    #: steps taken
    step: int = 0
    energies: Energies = field(default_factory=Energies)

    @classmethod
    def zeros(cls, n_particles: int) -> MechState:
        z = _zeros
        return cls(
            u=z(n_particles),
            v=z(n_particles),
            du=z(n_particles),
            f=z(n_particles),
            f_int=z(n_particles),
            f_ext=z(n_particles),
            f_biot=z(n_particles),
            reaction=z(n_particles),
        )
