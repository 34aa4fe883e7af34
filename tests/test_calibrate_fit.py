"""``mldpm-calibrate fit``: E0 and alpha for a target E and nu, fitted on one seed, checked on two.

Meshes: the 0.06 x 0.06 x 0.12 m, 6-12 mm prism of ``tests/test_mech_solver.py``
with seeds 3 (fit), 4 and 5 (check), built once per module.

* On the fitting seed the fit is a root and a division, so the measured E and nu at
  the fitted parameters meet the targets to the root's tolerance (asserted 1e-6
  relative; issue 12 asks 1 %).
* On the other seeds (same sieve curve, other placements) the same E0, alpha give E
  and nu within 2 % (issue 12; measured 0.5 % and 0.4 % on seed 4, 0.15 % and 0.3 % on
  seed 5): that is the mesostructure's scatter at 480 nodes.
* The affine guess alone misses the target by the lattice's relaxation (> 2 % on E),
  so the check above could fail.
* The edited case keeps the file's other lines and comments and reads back the fitted
  values; the command writes it and the JSON.
"""

from __future__ import annotations

import json

import pytest
from click.testing import CliRunner
from test_mech_solver import MESH as MESH_SEED_3  # the 6-12 mm prism

from coupler_cli.calibrate import fit_elastic, measure
from coupler_cli.calibrate.cli import main
from coupler_cli.calibrate.fit import edit_material
from mech_solver.settings import read_settings
from mesh_gen.build import build_mesh
from mldpm_case import Case

MESH = MESH_SEED_3.replace("seed = 3", "seed = {seed}")

MATERIAL = """
[mech.material]            # the law
rho_s = 2400.0
E0 = 4.0e10                # [Pa] a guess
alpha = 0.25
elastic_only = true

[mech.time]
mass_damping = 1.0
"""
E_T, NU_T = 30.0e9, 0.18


@pytest.fixture(scope="module")
def meshes():
    return {s: build_mesh(Case.from_text(MESH.format(seed=s))) for s in (3, 4, 5)}


@pytest.fixture(scope="module")
def fitted(meshes):
    notes = []
    return fit_elastic(meshes[3], E_T, NU_T, progress=notes.append), notes


@pytest.mark.slow
def test_fit_meets_the_targets_on_its_seed(meshes, fitted):
    r, notes = fitted
    assert len(notes) == len(r.evaluations) and len(notes) <= 10
    m = measure(meshes[3], r.E0, r.alpha, 0.0, biot=False, oedometer=False)
    assert m.measured.E == pytest.approx(E_T, rel=1e-6)
    assert m.measured.nu == pytest.approx(NU_T, rel=1e-6)
    assert abs(r.residual["E_rel"]) < 1e-9 and abs(r.residual["nu_abs"]) < 1e-6


@pytest.mark.parametrize("seed", [4, 5])
def test_fit_transfers_to_other_seeds(meshes, fitted, seed):
    r, _ = fitted
    m = measure(meshes[seed], r.E0, r.alpha, 0.0, biot=False, oedometer=False)
    assert m.measured.E == pytest.approx(E_T, rel=0.02)
    assert m.measured.nu == pytest.approx(NU_T, rel=0.02)


def test_affine_guess_misses(meshes):
    from coupler_cli.analytical import alpha_from_poisson, macroscopic_elastic_constants

    alpha = alpha_from_poisson(NU_T)
    E0 = E_T / macroscopic_elastic_constants(1.0, alpha)[0]
    m = measure(meshes[3], E0, alpha, 0.0, biot=False, oedometer=False)
    assert m.measured.E < 0.98 * E_T


def test_edit_material_keeps_the_rest():
    text = MESH.format(seed=3) + MATERIAL
    new = edit_material(text, {"E0": 3.3e10, "alpha": 0.2, "l_t": 0.1}, "fitted")
    assert "E0 = 33000000000.0                # [Pa] a guess" in new
    assert "# fitted\n[mech.material]            # the law\n" in new
    assert (
        new.replace("E0 = 33000000000.0", "E0 = 4.0e10")
        .replace("alpha = 0.2", "alpha = 0.25")
        .replace("# fitted\n", "")
        .replace("l_t = 0.1\n", "")
        == text
    )
    mat = read_settings(Case.from_text(new)).material
    assert (mat.E0, mat.alpha, mat.l_t) == (3.3e10, 0.2, 0.1)
    with pytest.raises(ValueError, match="mech.material"):
        edit_material(MESH, {"E0": 1.0}, "x")


@pytest.mark.slow
def test_cli_fit_writes_case_and_json(tmp_path, monkeypatch):
    monkeypatch.setenv("MLDPM_CACHE", str(tmp_path / "cache"))
    case = tmp_path / "c.toml"
    case.write_text(MESH.format(seed=3) + MATERIAL)
    out = tmp_path / "fitted.toml"
    res = CliRunner().invoke(
        main,
        [
            "fit",
            str(case),
            "--E",
            "30e9",
            "--nu",
            "0.18",
            "-o",
            str(out),
            "--json",
            str(tmp_path / "f.json"),
        ],
    )
    assert res.exit_code == 0, res.output
    assert "fitted E0" in res.output and "evaluation 1" in res.output
    mat = read_settings(Case.load(out)).material
    data = json.loads((tmp_path / "f.json").read_text())
    assert data["fit"]["E0"] == pytest.approx(mat.E0, rel=1e-12)
    assert data["measured"]["E"] == pytest.approx(30e9, rel=1e-6)
    res = CliRunner().invoke(main, ["fit", str(case), "--E", "30e9", "--nu", "0.3"])
    assert res.exit_code == 2 and "nu" in res.output
