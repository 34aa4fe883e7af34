"""Bad [mesh] input stops before any work with a message naming the key, and the
command writes no file.

Each case below is a single mistake a user makes (a negative or inverted size range,
millimetres for metres, a volume fraction that cannot be packed, an unknown
geometry or key); the test asserts the key (and where it helps, the fix) is named.
"""

import pytest
from click.testing import CliRunner

from mesh_gen import build_mesh
from mesh_gen.cli import main
from mesh_gen.params import read_mesh_params
from mldpm_case import Case, CaseError

GOOD = {
    "geometry": '"prism"',
    "seed": "1",
    "size": "[0.3, 0.12, 0.1]",
}
AGG = {"d_min": "0.02", "d_max": "0.04", "volume_fraction": "0.6"}


def text(mesh=None, agg=None, extra="", agg_extra=""):
    m = dict(GOOD, **(mesh or {}))
    a = dict(AGG, **(agg or {}))
    lines = ["[mesh]"] + [f"{k} = {v}" for k, v in m.items() if v is not None] + [extra]
    lines += ["[mesh.aggregates]"] + [f"{k} = {v}" for k, v in a.items() if v is not None]
    return "\n".join(lines + [agg_extra]) + "\n"


BAD = [
    ("negative d_min", dict(agg={"d_min": "-0.01"}), r"d_min: must be > 0"),
    (
        "inverted range",
        dict(agg={"d_min": "0.04", "d_max": "0.02"}),
        r"d_min: must be smaller than d_max",
    ),
    ("mm for m", dict(agg={"d_max": "20"}), r"d_max: .*mm vs m"),
    ("prism size in mm", dict(mesh={"size": "[300, 120, 100]"}), r"size: .*mm vs m"),
    ("unknown geometry", dict(mesh={"geometry": '"sphere"'}), r"geometry: must be one of"),
    ("unknown key", dict(extra="sed = 3"), r"\[mesh\] sed: unknown key; did you mean 'seed'"),
    ("unknown aggregate key", dict(agg_extra="nF = 0.5"), r"\[mesh.aggregates\] nF: unknown key"),
    ("cylinder key on a prism", dict(extra="thickness = 0.1"), r"thickness: unknown key"),
    ("volume fraction > 1", dict(agg={"volume_fraction": "1.5"}), r"volume_fraction: must be < 1"),
    (
        "unpackable fraction",
        dict(agg={"d_min": "0.002", "volume_fraction": "0.9"}),
        r"volume_fraction: .*beyond what can be packed",
    ),
    (
        "fraction and mix",
        dict(agg_extra="[mesh.aggregates.mix]\nc = 400\nw_c = 0.5"),
        r"either volume_fraction or",
    ),
    ("aggregate too big", dict(agg={"d_max": "0.09"}), r"d_max: .*does not fit"),
    ("missing seed", dict(mesh={"seed": None}), r"seed: missing"),
    (
        "inverted radii",
        dict(
            mesh={"geometry": '"hollow_cylinder"', "size": None},
            extra="inner_radius = 0.3\nouter_radius = 0.1\nthickness = 0.1",
        ),
        r"outer_radius: must be larger than inner_radius",
    ),
]


@pytest.mark.parametrize("label,kw,pattern", BAD, ids=[b[0] for b in BAD])
def test_bad_input_names_the_key(label, kw, pattern):
    with pytest.raises(CaseError, match=pattern):
        read_mesh_params(Case.from_text(text(**kw)))


def test_mix_design_errors_and_result():
    mix = "[mesh.aggregates.mix]\nc = 400\nw_c = 0.5\na_c = 4.5\n"
    p = read_mesh_params(Case.from_text(text(agg={"volume_fraction": None}, agg_extra=mix)))
    # v_a = 1 - 400/3150 - 200/1000 - 0.035 (Cusatis 2011, defaults rho_c, rho_w, v_air)
    assert p.volume_fraction == pytest.approx(1 - 400 / 3150 - 0.2 - 0.035, rel=1e-12)
    assert p.mix["concrete_density"] == pytest.approx(400 * (1 + 0.5 + 4.5))
    with pytest.raises(CaseError, match=r"mix\] c: .*plausible range"):
        read_mesh_params(
            Case.from_text(
                text(
                    agg={"volume_fraction": None},
                    agg_extra="[mesh.aggregates.mix]\nc = 0.4\nw_c = 0.5",
                )
            )
        )
    with pytest.raises(CaseError, match=r"mix\] rho_cc: unknown key; did you mean 'rho_c'"):
        read_mesh_params(
            Case.from_text(
                text(
                    agg={"volume_fraction": None},
                    agg_extra="[mesh.aggregates.mix]\nc = 400\nw_c = 0.5\nrho_cc = 3100",
                )
            )
        )


def test_packing_failure_is_a_case_error():
    """A fraction that passes the up-front bound but that random sequential addition
    cannot reach (measured: it jams near 0.26 here) fails naming the key."""
    c = Case.from_text(text(agg={"volume_fraction": "0.99"}, extra=""))
    with pytest.raises(CaseError, match=r"volume_fraction: only \d+ of \d+ aggregates"):
        build_mesh(c)


def test_cli_writes_no_file_on_error(tmp_path):
    case = tmp_path / "bad.toml"
    case.write_text(text(agg={"d_max": "20"}))
    out = tmp_path / "mesh.h5"
    res = CliRunner().invoke(main, [str(case), "-o", str(out)])
    assert res.exit_code == 2
    assert "d_max" in res.output and "mm vs m" in res.output
    assert not out.exists()
    assert list(tmp_path.iterdir()) == [case]


def test_cli_usage_errors(tmp_path):
    res = CliRunner().invoke(main, ["-o", str(tmp_path / "m.h5")])
    assert res.exit_code != 0 and "missing CASE" in res.output
    res = CliRunner().invoke(main, [str(tmp_path / "nope.toml"), "-o", str(tmp_path / "m.h5")])
    assert res.exit_code == 2 and "not found" in res.output
