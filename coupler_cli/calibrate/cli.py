"""``mldpm-calibrate``: the lattice's measured elastic constants, and a fit of E0 and alpha.

    mldpm-calibrate measure CASE [--mesh mesh.h5] [--json FILE]
    mldpm-calibrate fit CASE --E 30e9 --nu 0.18 [--mesh mesh.h5] [-o FILE] [--json FILE]

Both read the case's ``[mesh]`` (mesh from the cache, built if absent, or ``--mesh``)
and ``[mech.material]`` (E0, alpha, b; the rest of the law is not used: the tests are
elastic). Exit codes: 0 done, 2 bad input (case, options), 1 anything else.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import click

from ipc.progress import say
from mldpm_case import CaseError, from_text, load, require

from .fit import edit_material, fit_elastic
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
    out = [f"mesh {mesh.fingerprint[:12] or '-'}: {mesh.particles.n} particles, "
           f"{mesh.facets.n} facets; E0 = {m.E0 / G:g} GPa, alpha = {m.alpha:g}, b = {m.b:g}",
           f"  {'':<12}{'':<7}{'affine':>12}{'measured':>12}{'ratio':>10}   (nu: difference)"]
    out += [_row("E", "[GPa]", a.E, c.E, G), _row("nu", "[-]", a.nu, c.nu, ratio=False),
            _row("K", "[GPa]", a.K, c.K, G), _row("G", "[GPa]", a.G, c.G, G),
            _row("H", "[GPa]", a.H, c.H, G)]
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
    out.append(f"  (uniform boundary motion on the surface nodes, interior relaxed; 'oedo': "
               f"rigid frictionless platens and rollers, rotations held; b_eff = K e_V / p of a free specimen; "
               f"{m.seconds:.2f} s)")
    return "\n".join(out)


def _write_json(path: str | None, payload: dict) -> None:
    if path is None:
        return
    Path(path).write_text(json.dumps(payload, indent=1) + "\n")
    _say(f"wrote {path}")


def _mesh_info(mesh) -> dict:
    return {"fingerprint": mesh.fingerprint, "particles": mesh.particles.n,
            "facets": mesh.facets.n, "tets": mesh.tets.n}


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
def main() -> None:
    """The LDPM lattice's own elastic constants (drained virtual tests) and their calibration."""


def _run(fn):
    try:
        return fn()
    except (CaseError, ValueError, FileNotFoundError) as exc:
        click.echo(f"error: {exc}", err=True)
        sys.exit(2)


@main.command("measure")
@click.argument("case_file", metavar="CASE", type=click.Path(dir_okay=False))
@click.option("--mesh", "mesh_file", type=click.Path(dir_okay=False, exists=True), default=None,
              help="Use this mesh.h5 instead of the case's (cached) mesh.")
@click.option("--json", "json_file", type=click.Path(dir_okay=False), default=None,
              help="Also write the results as JSON.")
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
@click.option("--mesh", "mesh_file", type=click.Path(dir_okay=False, exists=True), default=None,
              help="Use this mesh.h5 instead of the case's (cached) mesh.")
@click.option("-o", "--case-out", type=click.Path(dir_okay=False), default=None,
              help="Write the case with the fitted E0, alpha here "
                   "(default: CASE's name + '_calibrated.toml' in the current folder).")
@click.option("--json", "json_file", type=click.Path(dir_okay=False), default=None,
              help="Also write the fit and the measured constants as JSON.")
def fit_cmd(case_file: str, E_target: float, nu_target: float, mesh_file: str | None,
            case_out: str | None, json_file: str | None) -> None:
    """Fit E0 and alpha of CASE to a macroscopic E [Pa] and nu on its mesostructure."""
    def go():
        case, mat, mesh = _load(case_file, mesh_file)
        t0 = time.perf_counter()
        lat = lattice(mesh)
        r = fit_elastic(mesh, E_target, nu_target, lat=lat, progress=_say)
        seconds = time.perf_counter() - t0
        res = r.residual
        click.echo(f"fitted E0 = {r.E0:.6g} Pa, alpha = {r.alpha:.6g} "
                   f"(case: E0 = {mat.E0:.6g} Pa, alpha = {mat.alpha:g}); "
                   f"{len(r.evaluations)} evaluations, {seconds:.2f} s")
        click.echo(f"residual: E {100 * res['E_rel']:+.2e} %, nu {res['nu_abs']:+.2e}")
        m = measure(mesh, r.E0, r.alpha, mat.b, lat=lat)
        click.echo(format_table(m, mesh))
        note = (f"E0, alpha fitted by mldpm-calibrate fit --E {E_target:g} --nu {nu_target:g} "
                f"on mesh {mesh.fingerprint[:12]} (was E0 = {mat.E0:g}, alpha = {mat.alpha:g})")
        text = edit_material(case.text, {"E0": r.E0, "alpha": r.alpha}, note)
        out = Path(case_out) if case_out else Path(Path(case_file).stem + "_calibrated.toml")
        check = from_text(text, str(out), ("mech",)).mech.material
        if abs(check.E0 / r.E0 - 1.0) > 1e-12 or abs(check.alpha / r.alpha - 1.0) > 1e-12:
            raise RuntimeError("the edited case does not read back the fitted values")
        out.write_text(text)
        _say(f"wrote {out}")
        _write_json(json_file, {"case": case.path, "mesh": _mesh_info(mesh),
                                "fit": {"E0": r.E0, "alpha": r.alpha, "E": r.E, "nu": r.nu,
                                        "E_target": E_target, "nu_target": nu_target,
                                        "residual": res, "evaluations": r.evaluations,
                                        "seconds": seconds},
                                **m.as_dict()})
    _run(go)
