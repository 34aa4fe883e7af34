"""The flow solver as one coupled process: :class:`FlowSolver` (role ``"flow"``).

Implements :class:`ipc.contract.CoupledSolver`. A coupling step
``advance_to(t_m)`` integrates in physical time ``t_f = k_time * t_m`` with the
solver's own substeps (``[flow.time] dt`` [s, flow time] or ``n_substeps`` per
coupling step); each substep reads like the method::

    opening, strain = inputs.at(t_next)         # ramped / prescribed mechanics
    cracks(opening)                             # V_c, A kappa_c (Eqs. 13, 15)
    impose_dirichlet(t_next)
    newton(p, step)                             # backward Euler, Eqs. 24-27
    commit()                                    # old <- new, mass balance

Outputs (``write_output``) go to ``OUT/flow.h5`` and ``OUT/flow.xdmf``.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from ipc.progress import Progress
from ipc.schedule import Schedule
from mldpm_case import Case, CaseConfig, CaseError, as_config, require

from .assembly import (
    BOUNDARY_LAYER_UNCOUPLED,
    BOUNDARY_LAYERS,
    CLOSED,
    CRACK_STORAGE_ONCE,
    CRACK_STORAGES,
    DIRICHLET,
    FREE,
    VARIANTS,
    KernelParams,
    StepInputs,
)
from .case import FlowConfig, validate_case
from .geometry import FlowGeometry
from .mechanics import CaseInputs, PeerInputs
from .model import FlowModel, SolverSettings
from .newton import NewtonDivergence
from .output import FlowWriter
from .terms.cubic_law import SERIES_MODES


def fluid_content(
    geom: FlowGeometry, params: KernelParams, p: np.ndarray, ev: np.ndarray, vc: np.ndarray
) -> float:
    """Total fluid (volume at reference density) relative to the reference state [m^3].

    ``sum_e sum_i V_i [b e_v + (p_i - p_0)/M_b] + r(p_i) V_ci`` (Eqs. 11, 13): the
    state function whose change the full variant's backward-Euler step
    reproduces exactly. With ``[flow] boundary_layer = "uncoupled"`` the
    boundary-layer pyramids hold no ``b e_v`` (and ``vc`` is zero there); with
    ``crack_storage = "once"`` each crack holds ``(r(p_i) - b) V_ci``.
    """
    n1, n2 = geom.nodes[:, 0], geom.nodes[:, 1]
    ev_node = np.zeros(geom.n_nodes)
    ev_node[: geom.n_tets] = ev
    total = 0.0
    b_crack = params.b if params.crack_storage == CRACK_STORAGE_ONCE else 0.0
    for side, nn in ((0, n1), (1, n2)):
        V = geom.volume[:, side]
        r = 1.0 + (p[nn] - params.p_0) * params.inv_K_f
        ev_side = ev_node[nn]
        if side == 0 and params.boundary_layer == BOUNDARY_LAYER_UNCOUPLED:
            ev_side = np.where(geom.one_sided, 0.0, ev_side)
        total += float(np.sum(V * (params.b * ev_side + (p[nn] - params.p_0) * params.inv_M_b)))
        total += float(np.sum((r - b_crack) * vc[:, side]))
    return total


class FlowSolver:
    """The implicit Flow Lattice Model behind the coupling contract.

    Parameters
    ----------
    case
        The case; ``[flow]`` is validated against the mesh here, before any step.
    mesh
        A :class:`mesh_gen.mesh.Mesh`, or a :class:`FlowGeometry` (synthetic lattices).
    out_dir
        Where flow.h5 / flow.xdmf go; None writes nothing.
    schedule
        The coupling schedule (default: from ``[coupling]``).
    """

    role = "flow"

    def __init__(
        self,
        case: CaseConfig | Case,
        mesh,
        out_dir: str | Path | None,
        schedule: Schedule | None = None,
    ):
        self.case = case = as_config(case, ("flow", "coupling"))
        self.cfg: FlowConfig = validate_case(case, mesh)
        self.schedule = (
            schedule if schedule is not None else require(case, "coupling", "the flow solver")
        )
        if isinstance(mesh, FlowGeometry):
            self.geom = mesh
            self.fingerprint = "synthetic"
        else:
            self.geom = FlowGeometry.from_mesh(mesh)
            self.fingerprint = mesh.fingerprint
        self.out_dir = Path(out_dir) if out_dir is not None else None
        g = self.geom
        m = self.cfg.material
        self.params = KernelParams(
            b=m.b,
            inv_M_b=0.0 if math.isinf(m.M_b) else 1.0 / m.M_b,
            inv_K_f=0.0 if math.isinf(m.K_f) else 1.0 / m.K_f,
            kappa_0=m.kappa_0,
            inv_mu_f=1.0 / m.mu_f,
            p_0=m.p_0,
            variant=VARIANTS[self.cfg.variant],
            boundary_layer=BOUNDARY_LAYERS[self.cfg.boundary_layer],
            crack_storage=CRACK_STORAGES[self.cfg.crack_storage],
        )
        # ---- BC layout: later [[flow.bc]] entries win on shared faces
        status = np.full(g.n_nodes, CLOSED, dtype=np.int64)
        status[: g.n_tets] = FREE
        self._bc_of_node = np.full(g.n_nodes, -1, dtype=np.int64)
        for i, bc in enumerate(self.cfg.bcs):
            nodes = g.set_nodes(bc.set)
            status[nodes] = DIRICHLET if bc.kind == "pressure" else FREE
            self._bc_of_node[nodes] = i
        self._dir_nodes = [
            np.flatnonzero((self._bc_of_node == i) & (status == DIRICHLET))
            for i in range(len(self.cfg.bcs))
        ]
        flux_nodes = np.flatnonzero((self._bc_of_node >= 0) & (status == FREE))
        face_area = np.zeros(g.n_nodes)
        bl = g.boundary_face >= 0
        face_area[g.nodes[bl, 1]] = g.face_area[bl]
        settings = SolverSettings(
            linear=self.cfg.linear,
            jacobian=self.cfg.jacobian,
            cg_rtol=self.cfg.cg_rtol,
            cg_max_iter=self.cfg.cg_max_iter,
            newton=self.cfg.newton,
        )
        self.model = FlowModel(
            g,
            status,
            self.params,
            settings,
            series_mode=SERIES_MODES[self.cfg.crack_series],
            flux_nodes=flux_nodes,
            flux_area=face_area[flux_nodes],
            darcy_area=self._darcy_area(),
        )
        self._flux_bc = self._bc_of_node[flux_nodes]
        self._set_elements = {name: g.set_elements(name) for name in g.face_sets}
        # ---- state
        self.inputs_case = CaseInputs(self.cfg.opening, self.cfg.strain, g.n_facets, g.n_tets)
        self.inputs_peer = PeerInputs(g.n_facets, g.n_tets)
        self._peer = False
        self.t_mech = 0.0
        self.t_flow = 0.0
        self.n_steps = 0
        self.newton_total = 0
        self.newton_max = 0
        self.p = np.full(g.n_nodes, self.cfg.p_init)
        self.opening = np.zeros(g.n_facets)
        self.ev = np.zeros(g.n_tets)
        self.vc = np.zeros((g.n_elements, 2))
        self.kc = np.zeros(g.n_elements)
        self.flux = np.zeros(g.n_elements)
        self.storage_change = 0.0
        self.net_inflow = 0.0
        self.mass_tolerance = 0.0
        self.content0 = 0.0
        self.last_newton = None
        #: (n_tets,) pressures the mechanics' current strains answer to (fixed-stress) [Pa]
        self.p_lagged = np.full(g.n_tets, self.cfg.p_init)
        #: fixed-stress beta = b^2 / K_dr [1/Pa]; 0: off
        self.fixed_stress_beta = 0.0
        #: max |p| at the end of the last (up to 20) coupling steps, to tell a run-away
        #: coupling from a hard flow step when Newton fails [Pa]
        self._window_p_max: list[float] = []
        self.writer: FlowWriter | None = None
        self.progress = Progress("flow", t_end=self.schedule.t_sim)
        self._wall0 = time.monotonic()
        self._initialized = False

    # ------------------------------------------------------------ contract
    def initialize(self) -> dict:
        """Initial state at t = 0 (mechanical inputs of the case at t_f = 0)."""
        g = self.geom
        if not self._peer:
            self.opening, self.ev = self.inputs_case.at(0.0)
        self.vc, self.kc = self.model.cracks(self.opening)
        self._impose_dirichlet(0.0)
        self._impervious_pressures()
        self.content0 = fluid_content(g, self.params, self.p, self.ev, self.vc)
        if self.out_dir is not None:
            self.writer = FlowWriter(
                self.out_dir,
                g,
                list(g.face_sets),
                {
                    "case_text": self.case.text,
                    "case_path": str(self.case.path),
                    "mesh_fingerprint": self.fingerprint,
                    "variant": self.cfg.variant,
                    "linear": self.model.backend,
                    "k_time": self.schedule.k_time,
                },
            )
        self._initialized = True
        return {
            "role": self.role,
            "mesh_fingerprint": self.fingerprint,
            "counts": {
                "tets": g.n_tets,
                "facets": g.n_facets,
                "flow_elements": g.n_elements,
                "flow_nodes": g.n_nodes,
            },
            "k_time": self.schedule.k_time,
            "sync_times": self.schedule.sync_times.tolist(),
            "scheme": self.schedule.scheme,
            "biot_coefficient": self.cfg.material.b,
            "biot_modulus": self.cfg.material.M_b,
        }

    def fields_out(self) -> dict[str, np.ndarray]:
        """Tet-point pressures (n_tets,) [Pa], compression positive."""
        return {"pressure": np.ascontiguousarray(self.p[: self.geom.n_tets])}

    def fields_in(self, fields: dict[str, np.ndarray]) -> None:
        """Take ``crack_opening_normal`` (n_facets,) [m] and ``volumetric_strain`` (n_tets,)."""
        if not fields:
            return
        g = self.geom
        o = np.asarray(fields.get("crack_opening_normal", np.zeros(g.n_facets)), dtype=np.float64)
        e = np.asarray(fields.get("volumetric_strain", np.zeros(g.n_tets)), dtype=np.float64)
        pa = fields.get("pressure_applied")
        if o.shape != (g.n_facets,) or e.shape != (g.n_tets,):
            raise ValueError(
                f"fields_in: crack_opening_normal {o.shape} / volumetric_strain "
                f"{e.shape}, expected ({g.n_facets},) / ({g.n_tets},)"
            )
        if pa is not None and np.shape(pa) != (g.n_tets,):
            raise ValueError(f"fields_in: pressure_applied {np.shape(pa)}, expected ({g.n_tets},)")
        if not self._peer:
            # first exchange: ramp from the current state
            self.inputs_peer.prev = (self.opening.copy(), self.ev.copy())
            if pa is not None:
                self.inputs_peer.applied_prev = np.array(pa, dtype=np.float64)
                self.p_lagged = np.array(pa, dtype=np.float64)
        self._peer = True
        self.inputs_peer.receive(o, e, pa)

    def advance_to(self, t_mech: float) -> None:
        """Substep from the current time to ``t_mech`` (mech time) in flow time."""
        t_end = self.schedule.k_time * t_mech
        span = t_end - self.t_flow
        if span <= 0.0:
            self.t_mech = t_mech
            return
        if self.cfg.dt is not None:
            n = max(1, int(math.ceil(span / self.cfg.dt * (1.0 - 1e-12))))
        else:
            n = self.cfg.n_substeps
        if self._peer:
            self.inputs_peer.begin_step(self.t_flow, t_end)
        t0 = self.t_flow
        for i in range(1, n + 1):
            t_next = t_end if i == n else t0 + span * i / n
            self.substep(t_next)
            self.progress.update(
                step=self.n_steps,
                t=self.t_flow / self.schedule.k_time,
                newton=self.last_newton.iterations,
                mass_err=self._mass_error(),
            )
        if self._peer:
            self.inputs_peer.end_step()
        self._window_p_max = (self._window_p_max + [float(np.max(np.abs(self.p)))])[-20:]
        self.t_mech = t_mech

    def set_fixed_stress(self, beta: float) -> None:
        """Carry the fixed-stress storage ``beta (p - p_lagged)`` per tet (beta [1/Pa])."""
        if not (beta > 0.0 and math.isfinite(beta)):
            raise ValueError(f"fixed-stress beta must be finite and > 0, got {beta!r}")
        self.fixed_stress_beta = float(beta)
        self.model.set_fixed_stress(beta)

    # ------------------------------------------------------------ checkpoint
    _STATE = ("p", "opening", "ev", "vc", "kc", "flux", "p_lagged")
    _SCALARS = (
        "t_mech",
        "t_flow",
        "n_steps",
        "newton_total",
        "newton_max",
        "storage_change",
        "net_inflow",
        "mass_tolerance",
        "content0",
    )

    def save_state(self) -> dict:
        """The whole state at the current sync point, as plain arrays (copies)."""
        st = {k: np.array(getattr(self, k)) for k in self._STATE}
        st["scalars"] = np.array([float(getattr(self, k)) for k in self._SCALARS])
        st["peer"] = np.array([1.0 if self._peer else 0.0])
        for k, v in self.inputs_peer.state().items():
            st[f"inputs_{k}"] = np.array(v)
        return st

    def load_state(self, st: dict) -> None:
        """Go back to a state of :meth:`save_state`."""
        for k in self._STATE:
            setattr(self, k, np.array(st[k]))
        for k, v in zip(self._SCALARS, np.asarray(st["scalars"]), strict=True):
            setattr(self, k, int(v) if k in ("n_steps", "newton_total", "newton_max") else float(v))
        self._peer = bool(np.asarray(st["peer"])[0])
        self.inputs_peer.load_state(
            {k[len("inputs_") :]: v for k, v in st.items() if k.startswith("inputs_")}
        )
        self.model.matrix_changed()

    def _darcy_area(self) -> np.ndarray:
        """(n_elements,) area of the Darcy conductance ``kappa_0 area / (mu_f l)`` [m^2].

        ``"projected"``: ``A = |n.e| A_0`` (Eq. 17); ``"face"``: ``A_0``;
        ``"orthogonal"``: ``A_0 l / d`` (``d`` the circumcentre distance), i.e.
        the conductance ``kappa_0 A_0 / (mu_f d)``.
        """
        g = self.geom
        kind = self.cfg.conductance_area
        if kind == "face":
            return g.face_area
        if kind == "orthogonal":
            if g.orthogonal_length is None:
                raise CaseError(
                    f'{self.case.path}: [flow] conductance_area = "orthogonal" '
                    "needs the mesh's tets (a lattice without them was given); "
                    'use "projected"'
                )
            return g.face_area * g.length / g.orthogonal_length
        return g.area

    def write_output(self) -> None:
        """Write a frame if the current time is an output time (or on explicit call)."""
        if self.writer is None:
            return
        sched = self.schedule
        if sched.output_times.size and not any(
            sched.same_time(self.t_mech, t) for t in sched.output_times
        ):
            if not (self.t_mech == 0.0 and sched.is_output(0)):
                return
        self.write_frame()

    def write_frame(self) -> None:
        area = self.geom.area if self.cfg.conductance_area == "projected" else self.geom.face_area
        perm = self.cfg.material.kappa_0 + np.divide(
            self.kc, area, out=np.zeros_like(self.kc), where=area > 0
        )
        self.writer.write_frame(
            self.t_mech,
            self.t_flow,
            self.n_steps,
            self.p,
            self.flux,
            perm,
            self.boundary_fluxes(),
            self.mass_balance(),
        )

    def finalize(self) -> dict:
        summary = {
            "role": self.role,
            "steps": self.n_steps,
            "newton_iterations": self.newton_total,
            "newton_max": self.newton_max,
            "t_flow": self.t_flow,
            "wall": time.monotonic() - self._wall0,
            "linear": self.model.backend,
            "mass_error": self._mass_error(),
            **{f"linear_{k}": v for k, v in self.model.linear.stats().items() if k != "backend"},
        }
        if self.writer is not None:
            self.writer.close(summary)
            self.writer = None
        return summary

    # ------------------------------------------------------------ sub-steps
    def inputs_at(self, t_flow: float) -> tuple[np.ndarray, np.ndarray]:
        return self.inputs_peer.at(t_flow) if self._peer else self.inputs_case.at(t_flow)

    def substep(self, t_next: float) -> None:
        """One backward-Euler step from ``self.t_flow`` to ``t_next`` [s, flow time]."""
        dt = t_next - self.t_flow
        opening, ev = self.inputs_at(t_next)
        if np.array_equal(opening, self.opening):
            vc, kc = self.vc, self.kc
        else:
            vc, kc = self.model.cracks(opening)
            if not np.array_equal(kc, self.kc) or not np.array_equal(vc, self.vc):
                self.model.matrix_changed()
        p_lag = None
        if self.fixed_stress_beta > 0.0 and self._peer:
            p_lag = self.inputs_peer.applied_at(t_next)
        step = StepInputs(
            p_old=self.p.copy(),
            ev_old=self.ev,
            ev_new=ev,
            vc_old=self.vc,
            vc_new=vc,
            crack_cond=kc,
            dt=dt,
            lagged_pressure_change=None if p_lag is None else p_lag - self.p_lagged,
        )
        self._impose_dirichlet(t_next)
        self._flux_rates(t_next)
        res = self.model.newton(self.p, step)
        if not res.converged:
            hint = "use a smaller [flow.time] dt or raise [flow.solver] newton_max_iter"
            past = self._window_p_max
            p_max = float(np.max(np.abs(self.p))) if self.p.size else 0.0
            if self._peer and len(past) >= 4 and p_max > 3.0 * max(past[: len(past) // 2]):
                # the residual stalls at round-off of a pressure field that ran away over
                # the last windows: the staggered coupling is unstable, not the flow step
                hint = (
                    f"max |p| grew from {max(past[: len(past) // 2]):.3g} Pa to {p_max:.3g}"
                    f" Pa over the last {len(past)} coupling steps: the coupling is "
                    'unstable; use [coupling] scheme = "implicit" (docs/coupling.md), '
                    "or fewer exchanges"
                )
            raise NewtonDivergence(
                f"flow: Newton did not converge at t_f = {t_next:g} s in {res.iterations} "
                f"iterations (residuals {', '.join(f'{r:.2e}' for r in res.residuals[-4:])}); "
                + hint
            )
        self.last_newton = res
        ws = self.model._ws
        # ---- commit
        self.flux = ws["flux"].copy()
        self.storage_change += float(ws["storage"].sum())
        self.net_inflow -= dt * sum(self.boundary_fluxes().values())
        # what Newton's test lets through: |sum R| <= sqrt(n) ||R||_2 <= sqrt(n) target
        self.mass_tolerance += dt * math.sqrt(self.model.pattern.n_free) * res.target
        self.opening, self.ev, self.vc, self.kc = opening, ev, vc, kc
        if p_lag is not None:
            self.p_lagged = p_lag
        self.t_flow = t_next
        self.n_steps += 1
        self.newton_total += res.iterations
        self.newton_max = max(self.newton_max, res.iterations)
        self._impervious_pressures()

    def _impose_dirichlet(self, t_flow: float) -> None:
        for bc, nodes in zip(self.cfg.bcs, self._dir_nodes, strict=True):
            if nodes.size:
                self.p[nodes] = bc.history(t_flow)

    def _flux_rates(self, t_flow: float) -> None:
        if self._flux_bc.size:
            vals = np.array([bc.history(t_flow) for bc in self.cfg.bcs])
            self.model.flux_rate = vals[self._flux_bc]

    def _impervious_pressures(self) -> None:
        """Boundary nodes of impervious faces carry no flux: show their tet's pressure."""
        g = self.geom
        closed = self.model.pattern.status == CLOSED
        bl = (g.boundary_face >= 0) & closed[g.nodes[:, 1]]
        self.p[g.nodes[bl, 1]] = self.p[g.nodes[bl, 0]]

    # ------------------------------------------------------------ reports
    def boundary_fluxes(self) -> dict[str, float]:
        """Outward volume rate through each named face set [m^3/s] (Riemann sum)."""
        return {name: float(self.flux[els].sum()) for name, els in self._set_elements.items()}

    def mass_balance(self) -> dict[str, float]:
        content = fluid_content(self.geom, self.params, self.p, self.ev, self.vc) - self.content0
        return {
            "storage_change": self.storage_change,
            "net_inflow": self.net_inflow,
            "content_change": content,
            "error": self._mass_error(),
            "tolerance": self.mass_tolerance,
        }

    def _mass_error(self) -> float:
        scale = max(abs(self.net_inflow), abs(self.storage_change))
        if scale == 0.0:
            return 0.0
        return abs(self.storage_change - self.net_inflow) / scale
