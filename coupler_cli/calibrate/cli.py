"""``mldpm-calibrate``: the lattice's measured elastic constants, and a fit of E0 and alpha.

    mldpm-calibrate measure CASE [--mesh mesh.h5] [--json FILE]
    mldpm-calibrate fit CASE --E 30e9 --nu 0.18 [--ft 3e6 --GF 80 [--r-st 2.7]
                             [--seed N] [--check-seeds 2,3]] [--mesh mesh.h5] [-o FILE] [--json FILE]

Both read the case's ``[mesh]`` (mesh from the cache, built if absent, or ``--mesh``)
and ``[mech.material]`` (E0, alpha, b; the elastic tests do not use the rest of the
law). With ``--ft`` and ``--GF`` the fit also finds sigma_t and l_t from virtual direct
tension tests (:mod:`.tension`) on a small prism of the case's aggregate grading, with
the case's full law (its r_st, n_t, ... or ``--r-st``). Exit codes: 0 done, 2 bad input
(case, options), 1 anything else.
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import replace
from pathlib import Path

import click

from ipc.progress import say
from mldpm_case import Case, CaseError, from_text, load, require

from .fit import check_strength_targets, edit_material, fit_elastic, fit_strength
from .stiffness import lattice
from .virtual import Measurement, measure

_say = say


def _load(case_file: str, mesh_file: str | None):
    import mech_solver.settings  # noqa: F401  (registers the [mech] reader)
    import mesh_gen.params  # noqa: F401  (registers the [mesh] reader)

    case = load(case_file, ("mech",) if mesh_file is not None else ("mesh", "mech"))
    material = require(case, "mech", "mldpm-calibrate").material
    if mesh_file is not None:
        from mesh_gen.io import read_mesh

        mesh = read_mesh(mesh_file)
    else:
        from mesh_gen.cache import mesh_for_case

        mesh, _ = mesh_for_case(case, progress=_say)
    return case, material, mesh


def _row(name: str, unit: str, affine, measured, scale: float = 1.0, ratio: bool = True) -> str:
    a = "" if affine is None else f"{affine / scale:12.5g}"
    if ratio and affine:
        r = f"{measured / affine:10.4f}"
    elif affine is not None:
        r = f"{measured - affine:+10.4f}"
    else:
        r = ""
    return f"  {name:<12}{unit:<7}{a:>12}{measured / scale:12.5g}{r}"


def format_table(m: Measurement, mesh) -> str:
    """The measured constants beside the affine estimate, one quantity per line."""
    a, c = m.affine, m.measured
    G = 1.0e9
    out = [
        f"mesh {mesh.fingerprint[:12] or '-'}: {mesh.particles.n} particles, "
        f"{mesh.facets.n} facets; E0 = {m.E0 / G:g} GPa, alpha = {m.alpha:g}, b = {m.b:g}",
        f"  {'':<12}{'':<7}{'affine':>12}{'measured':>12}{'ratio':>10}   (nu: difference)",
    ]
    out += [
        _row("E", "[GPa]", a.E, c.E, G),
        _row("nu", "[-]", a.nu, c.nu, ratio=False),
        _row("K", "[GPa]", a.K, c.K, G),
        _row("G", "[GPa]", a.G, c.G, G),
        _row("H", "[GPa]", a.H, c.H, G),
    ]
    for i, ax in enumerate("xyz"):
        out.append(_row(f"H_{ax}", "[GPa]", a.H, c.H_axis[i], G))
    if m.oedometer is not None:
        for i, ax in enumerate("xyz"):
            out.append(_row(f"H_{ax} oedo", "[GPa]", a.H, m.oedometer[i], G))
    for i, ax in enumerate("xyz"):
        out.append(_row(f"E_{ax}", "[GPa]", a.E, c.E_axis[i], G))
    for i, ax in enumerate("xyz"):
        out.append(_row(f"nu_{ax}", "[-]", a.nu, c.nu_axis[i], ratio=False))
    for i, pl in enumerate(("yz", "xz", "xy")):
        out.append(_row(f"G_{pl}", "[GPa]", a.G, c.G_axis[i], G))
    if m.b > 0.0:
        out.append(_row("b_eff", "[-]", m.b, m.biot_effective))
    out.append(
        f"  (uniform boundary motion on the surface nodes, interior relaxed; 'oedo': "
        f"rigid frictionless platens and rollers, rotations held; b_eff = K e_V / p of a free specimen; "
        f"{m.seconds:.2f} s)"
    )
    return "\n".join(out)


def _write_json(path: str | None, payload: dict) -> None:
    if path is None:
        return
    Path(path).write_text(json.dumps(payload, indent=1) + "\n")
    _say(f"wrote {path}")


def _mesh_info(mesh) -> dict:
    return {
        "fingerprint": mesh.fingerprint,
        "particles": mesh.particles.n,
        "facets": mesh.facets.n,
        "tets": mesh.tets.n,
    }


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
def main() -> None:
    """The LDPM lattice's own elastic constants (drained virtual tests) and their calibration."""


def _run(fn):
    try:
        return fn()
    except click.UsageError:
        raise
    except (CaseError, ValueError, FileNotFoundError) as exc:
        click.echo(f"error: {exc}", err=True)
        sys.exit(2)


#: both commands' --mesh
_mesh_option = click.option(
    "--mesh",
    "mesh_file",
    type=click.Path(dir_okay=False, exists=True),
    default=None,
    help="Use this mesh.h5 instead of the case's (cached) mesh.",
)


@main.command("measure")
@click.argument("case_file", metavar="CASE", type=click.Path(dir_okay=False))
@_mesh_option
@click.option(
    "--json",
    "json_file",
    type=click.Path(dir_okay=False),
    default=None,
    help="Also write the results as JSON.",
)
def measure_cmd(case_file: str, mesh_file: str | None, json_file: str | None) -> None:
    """Virtual tests on CASE's mesh: H, K, G, E, nu (per axis) and the effective Biot b."""

    def go():
        case, mat, mesh = _load(case_file, mesh_file)
        m = measure(mesh, mat.E0, mat.alpha, mat.b)
        click.echo(format_table(m, mesh))
        _write_json(json_file, {"case": case.path, "mesh": _mesh_info(mesh), **m.as_dict()})

    _run(go)


@main.command("fit")
@click.argument("case_file", metavar="CASE", type=click.Path(dir_okay=False))
@click.option("--E", "E_target", type=float, required=True, help="Target Young's modulus [Pa].")
@click.option("--nu", "nu_target", type=float, required=True, help="Target Poisson's ratio [-].")
@click.option(
    "--ft",
    "ft_target",
    type=float,
    default=None,
    help="Target tensile strength [Pa] (peak nominal stress of a direct tension test).",
)
@click.option(
    "--GF",
    "GF_target",
    type=float,
    default=None,
    help="Target fracture energy [J/m^2] (dissipation per ligament area).",
)
@click.option(
    "--r-st",
    "r_st",
    type=float,
    default=None,
    help="Shear-to-tensile strength ratio for the tension tests "
    "(default: the case's [mech.material] r_st).",
)
@click.option(
    "--seed",
    "strength_seed",
    type=int,
    default=None,
    help="Seed of the tension specimen (default: the case's [mesh] seed).",
)
@click.option(
    "--specimen",
    "specimen",
    default="3.5,5",
    help="Tension specimen cross-section side and height in units of d_max (default 3.5,5).",
)
@click.option(
    "--check-seeds",
    default="",
    help="Comma-separated seeds on which to re-run the tension test at the fit.",
)
@_mesh_option
@click.option(
    "-o",
    "--case-out",
    type=click.Path(dir_okay=False),
    default=None,
    help="Write the case with the fitted E0, alpha here "
    "(default: CASE's name + '_calibrated.toml' in the current folder).",
)
@click.option(
    "--json",
    "json_file",
    type=click.Path(dir_okay=False),
    default=None,
    help="Also write the fit and the measured constants as JSON.",
)
def fit_cmd(
    case_file: str,
    E_target: float,
    nu_target: float,
    ft_target: float | None,
    GF_target: float | None,
    r_st: float | None,
    strength_seed: int | None,
    specimen: str,
    check_seeds: str,
    mesh_file: str | None,
    case_out: str | None,
    json_file: str | None,
) -> None:
    """Fit E0 and alpha (and sigma_t, l_t) of CASE to a macroscopic E [Pa] and nu (and ft
    [Pa], GF [J/m^2]) on its mesostructure."""

    def go():
        strength = _strength_options(ft_target, GF_target, E_target, r_st, check_seeds, specimen)
        case, mat, mesh = _load(case_file, mesh_file)
        if strength is not None:
            strength["r_st"] = _r_st(case, r_st)
        t0 = time.perf_counter()
        lat = lattice(mesh)
        r = fit_elastic(mesh, E_target, nu_target, lat=lat, progress=_say)
        seconds = time.perf_counter() - t0
        res = r.residual
        click.echo(
            f"fitted E0 = {r.E0:.6g} Pa, alpha = {r.alpha:.6g} "
            f"(case: E0 = {mat.E0:.6g} Pa, alpha = {mat.alpha:g}); "
            f"{len(r.evaluations)} evaluations, {seconds:.2f} s"
        )
        click.echo(f"residual: E {100 * res['E_rel']:+.2e} %, nu {res['nu_abs']:+.2e}")
        m = measure(mesh, r.E0, r.alpha, mat.b, lat=lat)
        click.echo(format_table(m, mesh))
        values = {"E0": r.E0, "alpha": r.alpha}
        note = (
            f"E0, alpha fitted by mldpm-calibrate fit --E {E_target:g} --nu {nu_target:g} "
            f"on mesh {mesh.fingerprint[:12]} (was E0 = {mat.E0:g}, alpha = {mat.alpha:g})"
        )
        strength_json = None
        if strength is not None:
            material = replace(
                mat, E0=r.E0, alpha=r.alpha, r_st=strength["r_st"], elastic_only=False
            )
            strength_json = _fit_strength(case, material, strength, strength_seed)
            values.update(
                sigma_t=strength_json["sigma_t"], l_t=strength_json["l_t"], r_st=strength["r_st"]
            )
            note += (
                f"; sigma_t, l_t fitted to --ft {ft_target:g} --GF {GF_target:g} by virtual "
                f"direct tension (seed {strength_json['seed']})"
            )
            if mat.elastic_only:
                _say(
                    "note: the case is elastic_only = true; the fitted strength is written "
                    "but the law uses it only with elastic_only = false"
                )
        text = edit_material(case.text, values, note)
        out = Path(case_out) if case_out else Path(Path(case_file).stem + "_calibrated.toml")
        check = from_text(text, str(out), ("mech",)).mech.material
        if any(abs(getattr(check, k) / v - 1.0) > 1e-12 for k, v in values.items()):
            raise RuntimeError("the edited case does not read back the fitted values")
        out.write_text(text)
        _say(f"wrote {out}")
        payload = {
            "case": case.path,
            "mesh": _mesh_info(mesh),
            "fit": {
                "E0": r.E0,
                "alpha": r.alpha,
                "E": r.E,
                "nu": r.nu,
                "E_target": E_target,
                "nu_target": nu_target,
                "residual": res,
                "evaluations": r.evaluations,
                "seconds": seconds,
            },
        }
        if strength_json is not None:
            payload["strength"] = strength_json
        _write_json(json_file, {**payload, **m.as_dict()})

    _run(go)


def _int_list(option: str, text: str, kind=int) -> list:
    try:
        return [kind(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise click.UsageError(f"{option} must be comma-separated numbers, got {text!r}") from None


def _strength_options(
    ft: float | None,
    GF: float | None,
    E: float,
    r_st: float | None,
    check_seeds: str,
    specimen: str,
) -> dict | None:
    """The strength targets, checked before any work (None: elastic fit only)."""
    if ft is None and GF is None:
        for name, v in (("--r-st", r_st), ("--check-seeds", check_seeds or None)):
            if v is not None:
                raise click.UsageError(f"{name} is for the strength fit; give --ft and --GF too")
        return None
    if ft is None or GF is None:
        raise click.UsageError(
            f"{'--ft' if ft is None else '--GF'} missing: the strength fit "
            "needs both --ft [Pa] and --GF [J/m^2]"
        )
    check_strength_targets(ft, GF, E)
    if r_st is not None and not r_st > 0.0:
        raise click.UsageError(f"--r-st must be > 0, got {r_st!r}")
    size = _int_list("--specimen", specimen, float)
    if len(size) != 2 or not all(2.0 <= v <= 20.0 for v in size):
        raise click.UsageError(
            f"--specimen takes two sizes in units of d_max, each in "
            f"2..20 (a specimen a few aggregates across), got {specimen!r}"
        )
    return {
        "ft": ft,
        "GF": GF,
        "check_seeds": _int_list("--check-seeds", check_seeds),
        "specimen": size,
    }


def _r_st(case, r_st: float | None) -> float:
    """--r-st, else the case's own [mech.material] r_st (a default would be a guess)."""
    if r_st is not None:
        return r_st
    material = Case.from_text(case.text, case.path).section("mech.material")
    given = material.raw("r_st") if material.has("r_st") else None
    if given is None:
        raise CaseError(
            f"{case.path}: [mech.material] has no r_st, which the tension test "
            "needs (shear-to-tensile strength ratio, Table 3: 4.1); add it or "
            "pass --r-st"
        )
    return float(given)


def _fit_strength(case, material, strength: dict, seed: int | None) -> dict:
    """Fit sigma_t, l_t on one seed, re-test on the check seeds; print and return the record."""
    from .tension import specimen_of, tension_test

    seed = getattr(case.mesh, "seed", 1) if seed is None else seed  # a deck mesh: no seed
    spec = specimen_of(case.mesh, seed, *strength["specimen"])
    t0 = time.perf_counter()
    f = fit_strength(spec, material, strength["ft"], strength["GF"], progress=_say)
    seconds = time.perf_counter() - t0
    c, res = f.check, f.residual
    click.echo(
        f"fitted sigma_t = {f.sigma_t:.6g} Pa, l_t = {f.l_t:.6g} m (r_st = "
        f"{material.r_st:g}); {len(f.evaluations)} tension tests, {seconds:.1f} s "
        f"(one test {c.seconds:.1f} s, {c.steps} steps, {c.particles} particles, "
        f"{c.facets} facets; seed {seed}, {spec.size[0]:.3g} x {spec.size[1]:.3g} x "
        f"{spec.size[2]:.3g} m)"
    )
    click.echo(
        f"residual: ft {100 * res['ft_rel']:+.2f} %, GF {100 * res['GF_rel']:+.2f} %; "
        f"quasi-static: kinetic/work at peak {c.kinetic_ratio:.3f}, (top - bottom)/bottom "
        f"reaction at peak {c.dynamic_ratio:+.3f}"
    )
    checks = []
    fitted = replace(material, sigma_t=f.sigma_t, l_t=f.l_t)
    for s in strength["check_seeds"]:
        t = tension_test(replace(spec, seed=s), fitted)
        checks.append(
            {
                "seed": s,
                "ft": t.ft,
                "GF": t.GF,
                "seconds": t.seconds,
                "ft_rel": t.ft / strength["ft"] - 1.0,
                "GF_rel": t.GF / strength["GF"] - 1.0,
            }
        )
        click.echo(
            f"check seed {s}: ft = {t.ft:.5g} Pa ({100 * checks[-1]['ft_rel']:+.2f} %), "
            f"GF = {t.GF:.4g} J/m^2 ({100 * checks[-1]['GF_rel']:+.2f} %); {t.seconds:.1f} s"
        )
    return {
        "sigma_t": f.sigma_t,
        "l_t": f.l_t,
        "r_st": material.r_st,
        "seed": seed,
        "specimen": list(spec.size),
        "ft_target": strength["ft"],
        "GF_target": strength["GF"],
        "ft": c.ft,
        "GF": c.GF,
        "residual": res,
        "seconds": seconds,
        "test_seconds": c.seconds,
        "kinetic_ratio": c.kinetic_ratio,
        "dynamic_ratio": c.dynamic_ratio,
        "evaluations": f.evaluations,
        "checks": checks,
    }
