"""Newton's method on the backward-Euler residual (paper Eqs. 24-27).

The nonlinear solver owns the loop; the model supplies two hooks:
``evaluate(p) -> (R, J)`` (residual of the unknowns and the Jacobian as CSR,
Eqs. 25-26) and ``prepare(J, k)`` (hand ``J`` to the linear solver, refreshing
its factorization or preconditioner when the model says so).

Convergence test, checked after every update ``p <- p + dp``::

    ||R_k||_2 <= min(rtol ||R_0||_2, mass_rtol ||S_k||_2) + atol   (residual), or
    ||dp_k||_inf <= ptol * p_scale  and  ||R_k||_2 > ||R_{k-1}||_2 / 2
                                              (stagnation at round-off)

``S_k`` is the storage of the step per unknown divided by dt (hook
``storage_rate``; without it the mass term is dropped). ``atol = FLOOR *
||m_0||_2`` with ``m_i`` the sum of the absolute values of the terms summed into
``R_i`` (hook ``magnitude``; without it ``FLOOR * p_scale * ||diag J_0||_2``),
``FLOOR = 1e-14``, about 50 machine epsilons, and ``p_scale = max(||p||_inf, 1
Pa)``. At ``k = 0`` a residual already below ``atol`` needs no iteration.
Defaults ``rtol = 1e-8``, ``mass_rtol = 1e-6``, ``ptol = 1e-10`` (``[flow.solver]
newton_rtol, newton_mass_rtol, newton_ptol``).

The increment test alone is not mass-safe -- next to an open crack a pressure
increment of 1e-10 p still carries a flux error of 1e-5 of a prescribed
inflow -- so it only ends a loop whose residual stopped falling.

Why these scales (tests/test_flow_mass.py, tests/test_flow_crack_growth.py):
a pressure-sized floor (1e-10 p on every node) let steps whose only source is
small pass unsolved (4e-5 of the stored volume); the floor ``p ||diag J||``
did the same once mm cracks made ``diag J`` huge while the pressure across
them is uniform (no iteration at all; mass error 1.7e-2); and ``rtol ||R_0||``
alone is no mass scale when a step opens cracks, since R_0 is then the new
conductances at the old pressures, ~1e5 times the storage rate (5e-3 on the
test prism with cg-amg, 5.5e-2 on the hydrofrac runs).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

#: round-off floor of the residual, relative to p_scale * ||diag J||_2 [-]
FLOOR = 1e-14


class NewtonDivergence(RuntimeError):
    """Newton did not converge within the allowed iterations."""


@dataclass(frozen=True)
class NewtonSettings:
    #: relative residual tolerance [-]
    rtol: float = 1e-8
    #: relative increment tolerance [-]
    ptol: float = 1e-10
    #: iteration cap
    max_iter: int = 25
    #: residual relative to the step's storage rate (the mass test) [-]
    mass_rtol: float = 1e-6


@dataclass
class NewtonResult:
    converged: bool
    iterations: int
    #: ||R_k||_2 for k = 0..iterations [m^3/s]
    residuals: list = field(default_factory=list)
    #: ||dp_k||_inf for k = 1..iterations [Pa]
    increments: list = field(default_factory=list)
    #: the residual the test accepted: rtol ||R_0||_2 + atol, or the residual at
    #: which it stalled if that is larger [m^3/s]
    target: float = 0.0


def newton(
    p: np.ndarray,
    free: np.ndarray,
    evaluate: Callable,
    prepare: Callable,
    solve: Callable,
    settings: NewtonSettings,
    magnitude: Callable | None = None,
    storage_rate: Callable | None = None,
) -> NewtonResult:
    """Solve R(p) = 0 for the entries ``p[free]`` in place.

    Parameters
    ----------
    p
        (n_nodes,) pressures [Pa]; fixed entries hold their Dirichlet values.
    free
        (n_free,) indices of the unknowns in ``p``.
    evaluate
        ``evaluate(p) -> (R, J)``: R (n_free,) [m^3/s], J (n_free, n_free) CSR.
    prepare
        ``prepare(J, k)``: give J to the linear solver before iteration k's solve.
    solve
        ``solve(rhs, atol) -> dp`` with the prepared operator; a Krylov solver may
        stop at ``||J dp - rhs||_2 <= atol`` (a tenth of the residual target).
    magnitude
        ``magnitude() -> (n_free,)``: per unknown, the sum of the absolute values
        of the terms of its residual at the last ``evaluate`` [m^3/s]; the floor
        is then ``FLOOR * ||magnitude||_2``. Without it, ``FLOOR * p_scale *
        ||diag J_0||_2`` (a bound that assumes pressure differences of order p).
    storage_rate
        ``storage_rate() -> (n_free,)``: the storage terms / dt of each residual at
        the last ``evaluate`` [m^3/s]. With it the residual must also satisfy
        ``||R_k||_2 <= mass_rtol ||storage_rate_k||_2 + atol`` (the mass test), so that
        what is left is small against the fluid the step stores and not only
        against ``R_0``.
    """
    res = NewtonResult(False, 0)
    R, J = evaluate(p)
    r = float(np.linalg.norm(R))
    res.residuals.append(r)
    p_scale = max(float(np.max(np.abs(p))) if p.size else 0.0, 1.0)
    if magnitude is not None:
        atol = FLOOR * float(np.linalg.norm(magnitude()))
    else:
        atol = FLOOR * p_scale * float(np.linalg.norm(J.diagonal()))
    r0 = r
    res.target = atol
    if r <= atol or R.size == 0:
        res.converged = True
        return res
    target_0 = settings.rtol * r0 + atol

    def current_target():
        if storage_rate is None:
            return target_0
        return min(target_0, settings.mass_rtol * float(np.linalg.norm(storage_rate())) + atol)

    target = current_target()
    res.target = target
    for k in range(1, settings.max_iter + 1):
        prepare(J, k)
        # inexact Newton: a Krylov solve need not beat a tenth of the target (nor
        # 1e-11 of the current residual when the mass test asks for more than R_0 does)
        dp = solve(-R, 0.1 * max(target, 1e-10 * r))
        p[free] += dp
        inc = float(np.max(np.abs(dp))) if dp.size else 0.0
        res.increments.append(inc)
        R, J = evaluate(p)
        r = float(np.linalg.norm(R))
        res.residuals.append(r)
        res.iterations = k
        if not np.isfinite(r):
            break
        target = current_target()
        p_scale = max(float(np.max(np.abs(p))), 1.0)
        stalled = inc <= settings.ptol * p_scale and r > 0.5 * res.residuals[-2]
        if r <= target or stalled:
            res.converged = True
            # what the test let through: the target, or the residual it stalled at
            res.target = max(target, r)
            return res
    return res
    return res
