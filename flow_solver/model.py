"""One backward-Euler step of the flow lattice: the model behind the Newton loop.

:class:`FlowModel` holds the lattice, the BC layout (its :class:`Pattern`),
the material scalars and the linear solver, and offers the sub-steps of a
time step::

    model.set_cracks(opening)            # crack volumes, cubic-law conductances
    step = model.step_inputs(...)        # old state, ramped mechanical inputs, dt
    result = model.newton(p, step)       # assemble + solve until converged
    model.commit(...)                    # (done by the caller: p_old <- p, ...)

Factorization / preconditioner reuse: the linear solver is set up again only
when the matrix changes: the "linear part" (dt, crack state) changed, or --
for the direct backend with the exact Jacobian -- the Jacobian values differ
from the factored ones (a compressible fluid makes them pressure dependent).
In the uncracked case with constant dt and an incompressible fluid
(``K_f = inf``) one factorization serves the whole run; Krylov backends keep
their preconditioner while the linear part is unchanged and always multiply
with the current Jacobian; the AMG backend keeps its hierarchy even across
changes of the linear part while CG still converges in at most
``linalg.REUSE_FACTOR`` times the iterations it took right after the set-up
plus ``linalg.REUSE_SLACK``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import linalg
from .assembly import (
    BOUNDARY_LAYER_UNCOUPLED,
    KernelParams,
    Pattern,
    StepInputs,
    assemble,
    build_pattern,
    crack_state,
)
from .geometry import FlowGeometry
from .newton import NewtonResult, NewtonSettings, newton


@dataclass(frozen=True)
class SolverSettings:
    #: "auto" | "direct" | "cg-jacobi" | "cg-amg"
    linear: str = "auto"
    #: "auto" | "exact" | "symmetric" (density derivatives dropped: Picard in rho)
    jacobian: str = "auto"
    cg_rtol: float = 1e-10
    cg_max_iter: int = 10_000
    newton: NewtonSettings = NewtonSettings()


def _diagonal_positions(pattern: Pattern, n_tets: int) -> np.ndarray:
    """(n_tets,) position in the CSR data of the diagonal entry of each tet node.

    Tet nodes are always unknowns and come first, so tet ``i`` is row ``i``."""
    ip, ind = pattern.indptr, pattern.indices
    rows = np.repeat(np.arange(ip.size - 1), np.diff(ip))
    at = np.flatnonzero(ind == rows)
    pos = np.full(ip.size - 1, -1, dtype=np.int64)
    pos[rows[at]] = at
    return np.ascontiguousarray(pos[:n_tets])


def strain_volume(geom: FlowGeometry, params: KernelParams) -> np.ndarray:
    """(n_nodes,) volume of the pyramids at each node whose storage takes the
    volumetric strain [m^3]: the tet volume, less its boundary-layer pyramids
    under ``[flow] boundary_layer = "uncoupled"``."""
    v = geom.node_volume
    if params.boundary_layer == BOUNDARY_LAYER_UNCOUPLED:
        bl = geom.one_sided
        np.subtract.at(v, geom.nodes[bl, 0], geom.volume[bl, 0])
    return v


class FlowModel:
    """Lattice + BC layout + material + linear solver.

    Parameters
    ----------
    geom
        The flow lattice.
    status
        (n_nodes,) FREE / DIRICHLET / CLOSED per node.
    params
        Material scalars.
    settings
        Linear and Newton solver settings.
    series_mode
        Cubic-law series weighting (``terms.cubic_law.SERIES_*``).
    flux_nodes, flux_area
        Boundary nodes with a prescribed inflow and their face areas A_0 [m^2].
    darcy_area
        (n_elements,) element area of the Darcy conductance [m^2]; default
        ``geom.area`` (projected, Eq. 17).
    """

    def __init__(
        self,
        geom: FlowGeometry,
        status: np.ndarray,
        params: KernelParams,
        settings: SolverSettings = SolverSettings(),
        series_mode: int = 0,
        flux_nodes: np.ndarray | None = None,
        flux_area: np.ndarray | None = None,
        darcy_area: np.ndarray | None = None,
    ):
        self.geom = geom
        self.darcy_area = (
            geom.area if darcy_area is None else np.ascontiguousarray(darcy_area, dtype=np.float64)
        )
        if self.darcy_area.shape != (geom.n_elements,):
            raise ValueError("darcy_area must have one entry per flow element")
        self.params = params
        self.settings = settings
        self.series_mode = series_mode
        self.pattern: Pattern = build_pattern(geom, status)
        self.backend = linalg.resolve_backend(settings.linear, self.pattern.n_free)
        self.linear = linalg.make_solver(
            self.backend, self.pattern.n_free, settings.cg_rtol, settings.cg_max_iter
        )
        jac = settings.jacobian
        if jac == "auto":
            jac = "symmetric" if self.linear.needs_symmetric else "exact"
        if jac == "exact" and self.linear.needs_symmetric and params.inv_K_f != 0.0:
            raise ValueError(
                f"linear = {self.backend!r} needs a symmetric matrix; use "
                'jacobian = "symmetric" or linear = "direct"'
            )
        self.symmetric = jac == "symmetric"
        self.flux_nodes = (
            np.zeros(0, dtype=np.int64)
            if flux_nodes is None
            else np.asarray(flux_nodes, dtype=np.int64)
        )
        self.flux_area = (
            np.zeros(0) if flux_area is None else np.asarray(flux_area, dtype=np.float64)
        )
        self.flux_rate = np.zeros(self.flux_nodes.size)  # inflow density [m/s]
        #: (n_tets,) fixed-stress storage beta V_i of each tet node [m^3/Pa]; None: off
        self.fixed_stress: np.ndarray | None = None
        self._diag_pos = _diagonal_positions(self.pattern, geom.n_tets)
        self._ws: dict | None = None
        self._version = 0  # bumped when the linear part of J changes
        self._setup_version = -1
        self._setup_data: np.ndarray | None = None
        self._dt = None

    # ------------------------------------------------------------- sub-steps
    def cracks(self, opening: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Crack volumes (n_elements, 2) [m^3] and conductances A kappa_c (n_elements,) [m^4]."""
        return crack_state(self.geom, opening, self.series_mode, self.params.boundary_layer)

    def matrix_changed(self) -> None:
        """Tell the model the linear part of the Jacobian changed (openings, dt)."""
        self._version += 1

    def evaluate(self, p: np.ndarray, step: StepInputs) -> dict:
        """Assemble residual (all nodes, incl. prescribed inflow), Jacobian, fluxes."""
        ws = assemble(
            self.geom,
            self.pattern,
            self.params,
            step,
            p,
            self.symmetric,
            self._ws,
            area=self.darcy_area,
        )
        self._ws = ws
        if self.flux_nodes.size:
            ws["residual"][self.flux_nodes] -= self.flux_rate * self.flux_area
            ws["magnitude"][self.flux_nodes] += np.abs(self.flux_rate * self.flux_area)
        if self.fixed_stress is not None and step.lagged_pressure_change is not None:
            self._add_fixed_stress(ws, p, step)
        return ws

    def set_fixed_stress(self, beta: np.ndarray | float) -> None:
        """Switch the fixed-stress storage ``beta V_i`` on (``beta`` [1/Pa], per tet or one)."""
        n = self.geom.n_tets
        beta = np.broadcast_to(np.asarray(beta, dtype=np.float64), (n,))
        self.fixed_stress = np.ascontiguousarray(beta * strain_volume(self.geom, self.params)[:n])
        self.matrix_changed()

    def _add_fixed_stress(self, ws: dict, p: np.ndarray, step: StepInputs) -> None:
        """The fixed-stress term ``beta V_i [(p_i - p_i^n) - (p_lag_i - p_lag_i^n)]``.

        It replaces the lagged strain's ``b dV e_v`` by what the strain would be
        had the mean total stress stayed at its lagged value (Kim et al. 2011):
        ``b de_v ~ b de_v,lag + (b^2/K_dr)(dp - dp_lag)``; see docs/coupling.md.
        """
        n = self.geom.n_tets
        c = self.fixed_stress
        stored = c * ((p[:n] - step.p_old[:n]) - step.lagged_pressure_change)
        inv_dt = 1.0 / step.dt
        ws["residual"][:n] += inv_dt * stored
        ws["magnitude"][:n] += inv_dt * np.abs(stored)
        ws["storage"][:n] += stored
        ws["data"][self._diag_pos] += inv_dt * c

    def newton(self, p: np.ndarray, step: StepInputs) -> NewtonResult:
        """Backward-Euler step: solve R(p) = 0 in place for the free nodes."""
        if step.dt != self._dt:
            self._dt = step.dt
            self.matrix_changed()
        free = self.pattern.free_nodes

        def evaluate(pp):
            ws = self.evaluate(pp, step)
            return ws["residual"][free], self.pattern.matrix(ws["data"])

        return newton(
            p,
            free,
            evaluate,
            self._prepare,
            self.linear.solve,
            self.settings.newton,
            magnitude=lambda: self._ws["magnitude"][free],
            storage_rate=lambda: self._ws["storage"][free] / step.dt,
        )

    def _prepare(self, J, k: int) -> None:
        lin = self.linear
        fresh = self._setup_version != self._version
        if not fresh and not lin.exact_after_set_operator:
            # direct backend: its factors are of the old values; refactor when they moved
            fresh = not np.array_equal(J.data, self._setup_data)
        if fresh and lin.setup_still_good(J):
            # costly preconditioner (AMG) of a slightly different matrix: keep it
            # while CG converges nearly as fast as right after its set-up
            lin.set_operator(J)
            self._setup_version = self._version
        elif fresh:
            lin.setup(J)
            self._setup_version = self._version
            if not lin.exact_after_set_operator:
                self._setup_data = J.data.copy()
        else:
            # Krylov: J's values live in the workspace and are only overwritten by the
            # next assembly, after this solve
            lin.set_operator(J)
