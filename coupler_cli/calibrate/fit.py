"""Fit the mesoscale E0 and alpha to a macroscopic E and nu on a case's mesostructure.

The relaxed lattice is linear in E0 at fixed alpha, and its Poisson's ratio depends on
alpha alone, so the fit is one root and one division:

1. ``nu(alpha) = nu_target`` by Brent's method (:func:`scipy.optimize.brentq`) on the
   measured isotropic ``nu`` of the kinematic virtual tests
   (:func:`coupler_cli.calibrate.virtual.kinematic_stiffness`), bracketed from the
   affine inverse ``alpha = (1 - 4 nu)/(1 + nu)``;
2. ``E0 = E_target / E(alpha, E0 = 1)``.

Each evaluation is one assembly of ``K`` and one sparse factorisation (about 0.1 s on
the 20-40 mm Terzaghi prism, 1.3 s on the 10-20 mm one). Strength (sigma_t, l_t from a
virtual tension test) is not fitted here.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass, field

from scipy.optimize import brentq

from .stiffness import Lattice, lattice
from .virtual import Constants, constants_from_stiffness, kinematic_stiffness

#: alpha range searched [-] (MaterialParams accepts 0 < alpha <= 10)
ALPHA_RANGE = (1.0e-3, 10.0)


@dataclass(frozen=True)
class FitResult:
    E0: float
    alpha: float
    #: the lattice's measured E [Pa] and nu [-] at the fitted E0, alpha
    E: float
    nu: float
    E_target: float
    nu_target: float
    #: (alpha, nu) of every evaluation, in order
    evaluations: list = field(default_factory=list)

    @property
    def residual(self) -> dict:
        """Relative error of E and absolute error of nu at the fitted parameters."""
        return {"E_rel": self.E / self.E_target - 1.0, "nu_abs": self.nu - self.nu_target}


def fit_elastic(mesh, E_target: float, nu_target: float, lat: Lattice | None = None,
                progress: Callable[[str], None] | None = None, xtol: float = 1.0e-6
                ) -> FitResult:
    """E0 [Pa] and alpha [-] whose relaxed lattice has ``E_target`` [Pa], ``nu_target`` [-]."""
    if not E_target > 0.0:
        raise ValueError(f"E must be > 0 Pa, got {E_target!r}")
    if not -1.0 < nu_target < 0.25:
        raise ValueError(f"nu must be in (-1, 0.25) for an LDPM lattice (alpha > 0), "
                         f"got {nu_target!r}")
    if lat is None:
        lat = lattice(mesh)
    evaluations: list[tuple[float, float]] = []
    seen: dict[float, Constants] = {}    # brentq asks for its bracket's ends again

    def constants(alpha: float) -> Constants:
        if alpha not in seen:
            seen[alpha] = constants_from_stiffness(kinematic_stiffness(mesh, lat, 1.0, alpha)[0])
        return seen[alpha]

    def nu_of(alpha: float) -> float:
        fresh = alpha not in seen
        c = constants(alpha)
        if not fresh:
            return c.nu - nu_target
        evaluations.append((alpha, c.nu))
        if progress:
            progress(f"fit: evaluation {len(evaluations)}: alpha = {alpha:.6f} -> nu = "
                     f"{c.nu:.5f} (target {nu_target:.5f})")
        return c.nu - nu_target

    lo, hi = ALPHA_RANGE
    a0 = min(max((1.0 - 4.0 * nu_target) / (1.0 + nu_target), 2.0 * lo), hi / 2.0)
    g0 = nu_of(a0)
    # nu falls with alpha: step away from the affine guess until the sign changes
    a1, g1 = a0, g0
    while g0 * g1 > 0.0:
        a_next = min(a1 * 1.3 + 0.01, hi) if g1 > 0.0 else max(a1 / 1.3, lo)
        if a_next == a1:
            raise ValueError(f"no alpha in {ALPHA_RANGE} gives nu = {nu_target} on this mesh "
                             f"(nu = {g1 + nu_target:.4f} at alpha = {a1:g})")
        a1, g1 = a_next, nu_of(a_next)
    alpha = brentq(nu_of, min(a0, a1), max(a0, a1), xtol=xtol, rtol=1e-10)
    c1 = constants(alpha)
    E0 = E_target / c1.E
    return FitResult(E0=E0, alpha=alpha, E=c1.E * E0, nu=c1.nu, E_target=E_target,
                     nu_target=nu_target, evaluations=evaluations)


_HEADER = re.compile(r"^\s*\[\s*([A-Za-z0-9_.\"-]+)\s*\]\s*(#.*)?$")


def edit_material(text: str, values: dict[str, float], note: str) -> str:
    """The case text with ``[mech.material]`` keys set to ``values``, comments kept.

    Each ``key = value`` line of the table keeps its indentation and trailing
    comment; a key the table lacks is added at its end. ``note`` becomes a comment
    line above the table header.
    """
    lines = text.splitlines(keepends=True)
    start = next((i for i, ln in enumerate(lines)
                  if (m := _HEADER.match(ln)) and m.group(1) == "mech.material"), None)
    if start is None:
        raise ValueError("the case has no [mech.material] table")
    end = next((i for i in range(start + 1, len(lines))
                if lines[i].lstrip().startswith("[")), len(lines))
    todo = dict(values)
    for i in range(start + 1, end):
        for key in list(todo):
            m = re.match(rf"^(\s*){re.escape(key)}(\s*=\s*)([^#\n]*?)([ \t]*)(#.*)?(\n?)$", lines[i])
            if m:
                comment = f"{m.group(4) or '  '}{m.group(5)}" if m.group(5) else ""
                lines[i] = f"{m.group(1)}{key}{m.group(2)}{float(todo.pop(key))!r}{comment}{m.group(6)}"
    insert = end
    while insert > start + 1 and not lines[insert - 1].strip():
        insert -= 1
    lines[insert:insert] = [f"{k} = {float(v)!r}\n" for k, v in todo.items()]
    lines.insert(start, f"# {note}\n")
    return "".join(lines)
