"""``mldpm-calibrate fit --ft --GF``: sigma_t and l_t from virtual direct tension tests.

One fit through the command (module fixture): a 0.06 m cube of 10-20 mm aggregates for
the elastic part (E = 30 GPa, nu = 0.18), then sigma_t, l_t for ft = 3 MPa,
GF = 80 J/m^2 on the tension specimen of the same grading (seed 1, 0.07 x 0.07 x
0.1 m, about 170 particles), each test a few seconds.

What is checked, and why the bounds are what they are:

* The fit meets its targets on its seed: ft within 1 % and GF within 10 %. ft is
  matched by the scaling ft ~ sigma_t to the fit's 0.5 %; GF follows l_t through
  Brent's method, but on a specimen 3.5 aggregates across GF(l_t) jumps by 10-40 %
  where the crack pattern changes (a late-breaking ligament: measured 76.4 and
  87.5 J/m^2 at l_t = 0.16591 and 0.16643 m), and the root can sit on such a jump; the
  fit returns the test with ft matched and GF closest (measured here: 10 tests,
  ft -0.12 %, GF -4.5 %; docs/calibration.md).
* The written case reproduces the fit: the same virtual test re-run with the
  sigma_t, l_t read back from the edited case gives the fit's own ft and GF
  (rtol 1e-9: the explicit run is deterministic), so the fitted values, not a guess,
  are what lands in the file.
* Impossible or incomplete targets stop with a message naming the option, before
  any tension test runs.
"""

from __future__ import annotations

import json
from dataclasses import replace

import pytest
from click.testing import CliRunner

from coupler_cli.calibrate.cli import main
from coupler_cli.calibrate.tension import Specimen, tension_test
from mech_solver.law import MaterialParams
from mldpm_case import from_text

#: long runs (seconds to minutes each here): outside the fast tier, pytest -m "not slow"
pytestmark = pytest.mark.slow

CASE = """
[mesh]
geometry = "prism"
seed = 1
size = [0.06, 0.06, 0.06]
aggregates = {{ d_min = 0.010, d_max = 0.020, volume_fraction = 0.56 }}

[mech.material]            # the law
rho_s = 2460.0
E0 = 4.0e10                # [Pa] a guess
alpha = 0.25
sigma_t = 4.0e6
l_t = 0.1
{r_st}

[mech.time]
mass_damping = 1.0
"""
FT, GF = 3.0e6, 80.0


def _case(tmp_path, r_st="r_st = 2.7"):
    p = tmp_path / "case.toml"
    p.write_text(CASE.format(r_st=r_st))
    return p


@pytest.fixture(scope="module")
def fitted(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("strength")
    case = _case(tmp)
    out, js = tmp / "out.toml", tmp / "out.json"
    res = CliRunner().invoke(
        main,
        [
            "fit",
            str(case),
            "--E",
            "30e9",
            "--nu",
            "0.18",
            "--ft",
            str(FT),
            "--GF",
            str(GF),
            "-o",
            str(out),
            "--json",
            str(js),
        ],
    )
    assert res.exit_code == 0, res.output
    return res.output, json.loads(js.read_text()), out.read_text()


def test_fit_meets_the_targets_on_its_seed(fitted):
    output, data, _ = fitted
    s = data["strength"]
    assert abs(s["ft"] / FT - 1.0) <= 0.01, s
    assert abs(s["GF"] / GF - 1.0) <= 0.10, s
    assert s["residual"]["ft_rel"] == pytest.approx(s["ft"] / FT - 1.0, abs=1e-12)
    # progress: one line per virtual test, and the result printed
    assert output.count("fit: test ") == len(s["evaluations"]) >= 2
    assert "fitted sigma_t" in output and "residual: ft" in output
    # quasi-static: kinetic energy small against the work at the peak
    assert s["kinetic_ratio"] < 0.01


def test_the_written_case_reproduces_the_fit(fitted):
    _, data, text = fitted
    s = data["strength"]
    mat = from_text(text, "out.toml", ("mech",)).mech.material
    assert mat.sigma_t == s["sigma_t"] and mat.l_t == s["l_t"] and mat.r_st == 2.7
    assert mat.E0 == data["fit"]["E0"] and mat.alpha == data["fit"]["alpha"]
    spec = Specimen(0.010, 0.020, 0.5, 0.56, 1.1, s["seed"])
    r = tension_test(spec, replace(mat, elastic_only=False))
    assert r.ft == pytest.approx(s["ft"], rel=1e-9)
    assert r.GF == pytest.approx(s["GF"], rel=1e-9)
    assert isinstance(mat, MaterialParams)


@pytest.mark.parametrize(
    "args, option",
    [
        (["--ft", "3e6"], "--GF"),
        (["--GF", "80"], "--ft"),
        (["--ft", "3e6", "--GF", "0"], "--GF"),
        (["--ft", "-1", "--GF", "80"], "--ft"),
        (["--ft", "1e9", "--GF", "80"], "--ft"),  # 3 % of E: not a strength
        (["--ft", "3e6", "--GF", "1e7"], "--GF"),  # l_t ~ 4e4 m: beyond any specimen
        (["--ft", "3e6", "--GF", "1e-4"], "--GF"),  # l_t ~ 1e-7 m: below the aggregates
        (["--ft", "3e6", "--GF", "80", "--specimen", "1,1"], "--specimen"),
    ],
)
def test_impossible_targets_are_clean_errors(tmp_path, args, option):
    case = _case(tmp_path)
    res = CliRunner().invoke(
        main,
        ["fit", str(case), "--E", "30e9", "--nu", "0.18", *args, "-o", str(tmp_path / "o.toml")],
    )
    assert res.exit_code == 2, res.output
    assert option in res.output
    assert "fit: test" not in res.output  # no tension test was run
    assert not (tmp_path / "o.toml").exists()


def test_missing_r_st_is_named(tmp_path):
    """An elastic case (as the Terzaghi ones) may lack r_st; the tension test needs it."""
    case = _case(tmp_path, r_st="elastic_only = true")
    res = CliRunner().invoke(
        main, ["fit", str(case), "--E", "30e9", "--nu", "0.18", "--ft", "3e6", "--GF", "80"]
    )
    assert res.exit_code == 2, res.output
    assert "r_st" in res.output and "--r-st" in res.output
