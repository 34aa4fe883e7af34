"""Fit the mesoscale E0 and alpha to a macroscopic E and nu on a case's mesostructure.

The relaxed lattice is linear in E0 at fixed alpha, and its Poisson's ratio depends on
alpha alone, so the fit is one root and one division:

1. ``nu(alpha) = nu_target`` by Brent's method (:func:`scipy.optimize.brentq`) on the
   measured isotropic ``nu`` of the kinematic virtual tests
   (:func:`coupler_cli.calibrate.virtual.kinematic_stiffness`), bracketed from the
   affine inverse ``alpha = (1 - 4 nu)/(1 + nu)``;
2. ``E0 = E_target / E(alpha, E0 = 1)``.

Each evaluation is one assembly of ``K`` and one sparse factorisation (about 0.1 s on
the 20-40 mm Terzaghi prism, 1.3 s on the 10-20 mm one).

Strength (:func:`fit_strength`): sigma_t and l_t whose virtual direct tension test
(:mod:`coupler_cli.calibrate.tension`, explicit solver, full law) gives a target
``ft`` (peak nominal stress) and ``GF`` (dissipation per ligament area). Quasi-statically
the law is homogeneous in the strengths at fixed l_t (stresses scale with sigma_t,
openings too), so ``ft = sigma_t f(l_t)`` and ``GF = G_t g(l_t)``,
``G_t = l_t sigma_t^2 / (2 E0)``, and the brittleness ``GF / ft^2`` depends on l_t alone:

1. ``GF/ft^2 (l_t) = GF_target / ft_target^2`` by Brent's method on ``log`` of the ratio,
   each evaluation at ``sigma_t = ft_target / f`` with the last measured ``f``, bracketed
   by stepping from the scaling estimate ``l_t = 2 E0 GF / (g sigma_t^2)``;
2. ``sigma_t = ft_target / f(l_t)``, checked by one more test and corrected by the same
   scaling while ``ft`` is off by more than ``ft_rtol``.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from dataclasses import dataclass, field, replace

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


def fit_elastic(
    mesh,
    E_target: float,
    nu_target: float,
    lat: Lattice | None = None,
    progress: Callable[[str], None] | None = None,
    xtol: float = 1.0e-6,
) -> FitResult:
    """E0 [Pa] and alpha [-] whose relaxed lattice has ``E_target`` [Pa], ``nu_target`` [-]."""
    if not E_target > 0.0:
        raise ValueError(f"E must be > 0 Pa, got {E_target!r}")
    if not -1.0 < nu_target < 0.25:
        raise ValueError(
            f"nu must be in (-1, 0.25) for an LDPM lattice (alpha > 0), got {nu_target!r}"
        )
    if lat is None:
        lat = lattice(mesh)
    evaluations: list[tuple[float, float]] = []
    seen: dict[float, Constants] = {}  # brentq asks for its bracket's ends again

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
            progress(
                f"fit: evaluation {len(evaluations)}: alpha = {alpha:.6f} -> nu = "
                f"{c.nu:.5f} (target {nu_target:.5f})"
            )
        return c.nu - nu_target

    lo, hi = ALPHA_RANGE
    a0 = min(max((1.0 - 4.0 * nu_target) / (1.0 + nu_target), 2.0 * lo), hi / 2.0)
    g0 = nu_of(a0)
    # nu falls with alpha: step away from the affine guess until the sign changes
    a1, g1 = a0, g0
    while g0 * g1 > 0.0:
        a_next = min(a1 * 1.3 + 0.01, hi) if g1 > 0.0 else max(a1 / 1.3, lo)
        if a_next == a1:
            raise ValueError(
                f"no alpha in {ALPHA_RANGE} gives nu = {nu_target} on this mesh "
                f"(nu = {g1 + nu_target:.4f} at alpha = {a1:g})"
            )
        a1, g1 = a_next, nu_of(a_next)
    alpha = brentq(nu_of, min(a0, a1), max(a0, a1), xtol=xtol, rtol=1e-10)
    c1 = constants(alpha)
    E0 = E_target / c1.E
    return FitResult(
        E0=E0,
        alpha=alpha,
        E=c1.E * E0,
        nu=c1.nu,
        E_target=E_target,
        nu_target=nu_target,
        evaluations=evaluations,
    )


#: first guesses of ft / sigma_t and GF / G_t (measured on the 10-20 mm grading: 0.86, 3.5)
FT_RATIO_GUESS = 0.86
GF_RATIO_GUESS = 3.5
#: l_t searched, in units of the specimen's d_min (below) and of its height (above)
L_T_MIN_DMIN = 0.5
L_T_MAX_HEIGHT = 100.0
#: a test is a result only if its force fell to this fraction of its peak
SEPARATED_FIT = 0.02
#: a test's ft counts as matched within this relative error
FT_MATCH = 5.0e-3


@dataclass(frozen=True)
class StrengthFit:
    """sigma_t [Pa], l_t [m], the test run with them, the targets (ft [Pa], GF [J/m^2])
    and every test run: (sigma_t, l_t, ft, GF, seconds) in order."""

    sigma_t: float
    l_t: float
    check: object
    targets: tuple[float, float]
    evaluations: list = field(default_factory=list)

    @property
    def residual(self) -> dict:
        """Relative errors of ft and GF at the fitted parameters."""
        ft, GF = self.targets
        return {"ft_rel": self.check.ft / ft - 1.0, "GF_rel": self.check.GF / GF - 1.0}


def check_strength_targets(ft: float, GF: float, E: float) -> None:
    """Clean errors for targets no tension test can reach, before any run."""
    if not ft > 0.0:
        raise ValueError(f"--ft must be > 0 Pa, got {ft!r}")
    if not GF > 0.0:
        raise ValueError(f"--GF must be > 0 J/m^2, got {GF!r}")
    if ft >= 1.0e-2 * E:
        raise ValueError(
            f"--ft {ft:g} Pa is >= 1 % of --E {E:g} Pa (a peak strain above 1 %): "
            "not a quasi-brittle strength; check the units (Pa)"
        )


def fit_strength(
    spec,
    material,
    ft_target: float,
    GF_target: float,
    progress: Callable[[str], None] | None = None,
    l_t_rtol: float = 5.0e-3,
    ft_rtol: float = 2.0e-3,
    transits: float | None = None,
    mesh=None,
) -> StrengthFit:
    """sigma_t [Pa] and l_t [m] whose tension test on ``spec`` gives ``ft_target`` [Pa]
    and ``GF_target`` [J/m^2]; ``material`` (MaterialParams) supplies E0, alpha and the rest
    of the law."""
    from .tension import TRANSITS, build_specimen_mesh, tension_test

    E0 = material.E0
    if transits is None:
        transits = TRANSITS
    l_lo = L_T_MIN_DMIN * spec.d_min
    l_hi = L_T_MAX_HEIGHT * spec.size[2]
    sigma0 = ft_target / FT_RATIO_GUESS
    l0 = 2.0 * E0 * GF_target / (GF_RATIO_GUESS * sigma0**2)
    if not l_lo <= l0 <= l_hi:
        raise ValueError(
            f"--GF {GF_target:g} J/m^2 with --ft {ft_target:g} Pa asks for l_t ~ {l0:.3g} m "
            f"(2 E0 GF / (g sigma_t^2) with E0 = {E0:.4g} Pa, ft/sigma_t ~ {FT_RATIO_GUESS}, "
            f"GF/G_t ~ {GF_RATIO_GUESS}), outside {l_lo:.3g}..{l_hi:.3g} m "
            f"({L_T_MIN_DMIN} d_min to {L_T_MAX_HEIGHT} specimen heights); "
            + ("lower --GF or raise --ft" if l0 > l_hi else "raise --GF or lower --ft")
        )
    if mesh is None:
        mesh = build_specimen_mesh(spec, material)
    evaluations: list[tuple[float, float, float, float, float]] = []
    state: dict = {"f": FT_RATIO_GUESS, "last": None}
    results: dict = {}

    def test(sigma_t: float, l_t: float):
        key = (sigma_t, l_t)
        if key not in results:
            # a test that did not separate within MAX_STRETCH reports a GF below its own
            # (too ductile): still the right direction for the search, never a result
            r = tension_test(
                spec, replace(material, sigma_t=sigma_t, l_t=l_t), mesh, transits=transits
            )
            results[key] = r
            state["f"] = r.ft / sigma_t
            state["last"] = r
            evaluations.append((sigma_t, l_t, r.ft, r.GF, r.seconds))
            if progress:
                progress(
                    f"fit: test {len(evaluations)}: sigma_t = {sigma_t:.5g} Pa, "
                    f"l_t = {l_t:.5g} m -> ft = {r.ft:.5g} Pa, GF = {r.GF:.4g} J/m^2 "
                    f"(targets {ft_target:.5g}, {GF_target:.4g}; {r.seconds:.1f} s)"
                )
        return results[key]

    target = math.log(GF_target / ft_target**2)

    known: dict[float, float] = {}  # brentq asks for its bracket's ends again

    def brittleness(l_t: float) -> float:
        if l_t not in known:
            r = test(ft_target / state["f"], l_t)
            known[l_t] = math.log(r.GF / r.ft**2) - target
        return known[l_t]

    b, gb = l0, brittleness(l0)
    a, ga = b, gb
    while ga * gb > 0.0:  # step from the estimate until the sign changes
        a, ga = b, gb
        b_next = min(b * 1.6, l_hi) if gb < 0.0 else max(b / 1.6, l_lo)
        if b_next == b:
            r = state["last"]
            raise ValueError(
                f"no l_t in {l_lo:.3g}..{l_hi:.3g} m gives GF/ft^2 = "
                f"{GF_target / ft_target**2:.4g} m^3/J on this mesostructure (reached "
                f"{r.GF / r.ft**2:.4g} at l_t = {b:.3g} m); "
                + ("lower --GF or raise --ft" if gb < 0.0 else "raise --GF or lower --ft")
            )
        b, gb = b_next, brittleness(b_next)
    l_t = brentq(brittleness, min(a, b), max(a, b), rtol=l_t_rtol, xtol=1e-12 * l_hi)
    sigma_t = ft_target / state["f"]
    for _ in range(4):
        r = test(sigma_t, l_t)
        if abs(r.ft / ft_target - 1.0) <= ft_rtol:
            break
        sigma_t *= ft_target / r.ft

    # GF(l_t) jumps where the crack pattern changes, and Brent's root may sit on a jump:
    # the result is the test, of all run, with the smallest GF error among those whose ft
    # is within FT_MATCH (ft is matched by the scaling), else the smallest larger error
    def miss(key):
        q = results[key]
        e_ft, e_GF = abs(q.ft / ft_target - 1.0), abs(q.GF / GF_target - 1.0)
        return (e_ft > FT_MATCH, max(e_ft, e_GF) if e_ft > FT_MATCH else e_GF)

    done = [k for k in results if results[k].residual_force <= SEPARATED_FIT]
    if not done:
        raise ValueError(
            f"no virtual tension test separated (force <= {SEPARATED_FIT:.0%} of "
            f"its peak); the targets are too ductile for this specimen: lower --GF"
        )
    sigma_t, l_t = min(done, key=miss)
    return StrengthFit(
        sigma_t=sigma_t,
        l_t=l_t,
        check=results[(sigma_t, l_t)],
        targets=(ft_target, GF_target),
        evaluations=evaluations,
    )


_HEADER = re.compile(r"^\s*\[\s*([A-Za-z0-9_.\"-]+)\s*\]\s*(#.*)?$")


def edit_material(text: str, values: dict[str, float], note: str) -> str:
    """The case text with ``[mech.material]`` keys set to ``values``, comments kept.

    Each ``key = value`` line of the table keeps its indentation and trailing
    comment; a key the table lacks is added at its end. ``note`` becomes a comment
    line above the table header.
    """
    lines = text.splitlines(keepends=True)
    start = next(
        (
            i
            for i, ln in enumerate(lines)
            if (m := _HEADER.match(ln)) and m.group(1) == "mech.material"
        ),
        None,
    )
    if start is None:
        raise ValueError("the case has no [mech.material] table")
    end = next(
        (i for i in range(start + 1, len(lines)) if lines[i].lstrip().startswith("[")), len(lines)
    )
    todo = dict(values)
    for i in range(start + 1, end):
        for key in list(todo):
            m = re.match(
                rf"^(\s*){re.escape(key)}(\s*=\s*)([^#\n]*?)([ \t]*)(#.*)?(\n?)$", lines[i]
            )
            if m:
                comment = f"{m.group(4) or '  '}{m.group(5)}" if m.group(5) else ""
                lines[i] = (
                    f"{m.group(1)}{key}{m.group(2)}{float(todo.pop(key))!r}{comment}{m.group(6)}"
                )
    insert = end
    while insert > start + 1 and not lines[insert - 1].strip():
        insert -= 1
    lines[insert:insert] = [f"{k} = {float(v)!r}\n" for k, v in todo.items()]
    lines.insert(start, f"# {note}\n")
    return "".join(lines)
