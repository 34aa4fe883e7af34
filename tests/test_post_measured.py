"""``[post] constants``: the option, and the references built from the lattice's measured
constants (issue 12, deliverable 1; docs/calibration.md, Measured constants in the
references).

The mesh is the CI resolution of the Terzaghi prism (20-40 mm, seed 1, ~180 particles),
built into a temporary cache. Tolerances:

- the two-coefficient mapping of :class:`coupler_cli.post.terzaghi.Reference` is algebra:
  its p0, consolidation coefficient and drained end states are checked against the
  closed forms written out here, to 1e-9 (round-off of a series summed to 1e-12);
- the supported column's H against the oedometer of :mod:`coupler_cli.calibrate.virtual`
  (other supports: frictionless platens, tangential motion free; other code path):
  within 1 % (measured 0.4 % on this mesh, 0.1 % at 10-20 mm), while both differ from
  the affine H by more than 0.2 % (measured 0.5 % / 0.9 %): a measured path that
  silently returned the affine constants fails;
- a synthetic run folder whose fields *are* the measured reference: its errors against
  the measured set are binning round-off (< 1e-9), against the affine set they are the
  modulus ratio (the settlement error equals |u_meas/u_aff - 1| to 1e-9).
"""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np
import pytest

from coupler_cli.calibrate import column as column_mod
from coupler_cli.calibrate.stiffness import lattice
from coupler_cli.calibrate.virtual import oedometer_moduli
from coupler_cli.post import cylinder
from coupler_cli.post import terzaghi as T
from mesh_gen.cache import mesh_for_case
from mldpm_case import CaseError, from_text

REPO = Path(__file__).resolve().parent.parent


def terzaghi_text(mode: int, constants: str | None = None) -> str:
    """The shipped case of ``mode`` at 20-40 mm, seed 1, no sweep, [post] constants set."""
    text = (REPO / "cases" / f"terzaghi_mode{mode}.toml").read_text()
    text = text.replace("d_min = 0.010", "d_min = 0.020").replace("d_max = 0.020", "d_max = 0.040")
    text = text[: text.index("[sweep]")]
    if constants is not None:
        text = text.replace("[post]\n", f'[post]\nconstants = "{constants}"\n')
    return text


def _with_post_key(path: Path, line: str) -> str:
    text = path.read_text()
    return text.replace("[post]\n", f"[post]\n{line}\n", 1)


@pytest.fixture(scope="module")
def ci(tmp_path_factory):
    """(case text per mode, the CI mesh, its path)."""
    import os

    cache = tmp_path_factory.mktemp("cache")
    old = os.environ.get("MLDPM_CACHE")
    os.environ["MLDPM_CACHE"] = str(cache)
    try:
        mesh, path = mesh_for_case(from_text(terzaghi_text(1), "ci.toml"))
    finally:
        if old is None:
            os.environ.pop("MLDPM_CACHE")
        else:
            os.environ["MLDPM_CACHE"] = old
    return mesh, path


# ------------------------------------------------------------------ the option
def test_option_is_read():
    for mode in (1, 2):
        assert T.read_setup(from_text(terzaghi_text(mode), "a.toml")).constants_source == "affine"
        s = T.read_setup(from_text(terzaghi_text(mode, "measured"), "m.toml"))
        assert s.constants_source == "measured"
    cyl = _with_post_key(REPO / "cases/hollow_cylinder.toml", 'constants = "measured"')
    assert from_text(cyl, "c.toml").post.setup["constants"] == "measured"
    assert (
        from_text((REPO / "cases/hollow_cylinder.toml").read_text(), "c.toml").post.setup[
            "constants"
        ]
        == "affine"
    )
    hf = _with_post_key(REPO / "cases/hydrofrac.toml", 'constants = "measured"')
    assert from_text(hf, "h.toml").post.setup["constants"] == "measured"


@pytest.mark.parametrize("case", ["terzaghi_mode1.toml", "hollow_cylinder.toml", "hydrofrac.toml"])
@pytest.mark.parametrize("value", ['"measure"', "1", '"Affine"'])
def test_bad_option_is_a_case_error_naming_the_key(case, value):
    text = _with_post_key(REPO / "cases" / case, f"constants = {value}")
    with pytest.raises(CaseError) as e:
        from_text(text, "bad.toml")
    msg = str(e.value)
    assert "bad.toml" in msg and "[post]" in msg and "constants" in msg
    assert "must be" in msg


# ------------------------------------------------------------------ the references
def _refs(mode: int, mesh, tmp: Path):
    case = from_text(terzaghi_text(mode, "measured"), "m.toml")
    s = T.read_setup(case)
    col = T.column(case, tmp, s.top, mesh)
    return case, s, col, T.references(case, s, tmp, mesh, col)


def test_measured_reference_is_the_columns_own(ci, tmp_path):
    mesh, _ = ci
    case, s, col, refs = _refs(1, mesh, tmp_path)
    aff, mea = refs["affine"], refs["measured"]
    m = mea.source
    H_aff, H, b_m, b = s.constants.oedometric_modulus, m["H"], m["b_m"], s.constants.b
    M, mob = s.constants.M_b, s.constants.mobility
    # the column against the oedometer (other supports, other code path)
    H_oedo = oedometer_moduli(mesh, lattice(mesh), case.mech.material.E0, case.mech.material.alpha)[
        2
    ]
    assert abs(H / H_oedo - 1.0) < 0.01
    assert abs(H / H_aff - 1.0) > 0.002 and abs(H_oedo / H_aff - 1.0) > 0.002
    assert 0.0 < b_m < b
    # the two-coefficient problem in closed form: p0, c, drained settlement
    t_star, L = s.load, col.L
    assert mea.norm(1, t_star) == pytest.approx(b * M * t_star / (H + b_m * b * M), rel=1e-12)
    assert mea.constants.consolidation_coefficient == pytest.approx(
        mob / (1.0 / M + b_m * b / H), rel=1e-12
    )
    kw = dict(mode=1, load=t_star, L=L, rise_time=0.0)
    late = 1e3 * 4 * L**2 / mea.constants.consolidation_coefficient
    assert float(mea.displacement(0.0, late, **kw)) == pytest.approx(t_star * L / H, rel=1e-9)
    assert float(
        mea.displacement(0.0, late, **kw) / aff.displacement(0.0, late, **kw)
    ) == pytest.approx(H_aff / H, rel=1e-9)
    # undrained: p0 in the interior right after the step
    early = 1e-6 * 4 * L**2 / mea.constants.consolidation_coefficient
    assert float(mea.pressure(0.5 * L, early, **kw)) == pytest.approx(mea.norm(1, t_star), rel=1e-9)
    # mode 2: the drained rise is b_m p* L / H (the storage's b does not enter it)
    _, s2, col2, refs2 = _refs(2, mesh, tmp_path)
    kw2 = dict(mode=2, load=s2.load, L=L, rise_time=0.0)
    assert float(refs2["measured"].displacement(0.0, late, **kw2)) == pytest.approx(
        -b_m * s2.load * L / H, rel=1e-9
    )
    assert float(refs2["measured"].pressure(0.5 * L, late, **kw2)) == pytest.approx(
        s2.load, rel=1e-9
    )


def test_measured_constants_are_cached_in_the_run_folder(ci, tmp_path, monkeypatch):
    mesh, _ = ci
    first = _refs(1, mesh, tmp_path)[3]["measured"].source
    assert (tmp_path / "constants_measured.json").is_file()

    def boom(*a, **k):
        raise AssertionError("recomputed although cached")

    monkeypatch.setattr(column_mod, "column_constants", boom)
    again = _refs(1, mesh, tmp_path)[3]["measured"].source
    assert again == first
    # another material is another key: recomputed (here: the patched function is called)
    text = terzaghi_text(1, "measured").replace("E0 = 2.15e10", "E0 = 3.0e10")
    case = from_text(text, "m.toml")
    s = T.read_setup(case)
    with pytest.raises(AssertionError, match="recomputed"):
        T.references(case, s, tmp_path, mesh, T.column(case, tmp_path, s.top, mesh))


# ------------------------------------------------------------------ a run folder
def _synthetic_run(d: Path, text: str, mesh, mesh_path: Path, ref: T.Reference, s, col):
    """A finished run folder whose pressures and displacements are ``ref`` exactly."""
    d.mkdir(parents=True)
    (d / "case.toml").write_text(text)
    (d / "summary.json").write_text(json.dumps({"mesh_path": str(mesh_path)}))
    tm = s.times()
    x = mesh.particles.coords
    tp = mesh.tets.tet_point
    kw = dict(mode=s.mode, load=s.load, L=col.L, rise_time=s.rise_time)
    z_u, z_p = col.depth(x), col.depth(tp)
    disp = np.stack([-np.outer(ref.displacement(z_u, t * s.k_time, **kw), col.normal) for t in tm])
    pres = np.stack([ref.pressure(z_p, t * s.k_time, **kw) for t in tm])
    with h5py.File(d / "mech.h5", "w") as h:
        h["time"] = tm
        h["mesh/coords"] = x
        h["mesh/tets"] = mesh.tets.nodes
        h["particles/displacement"] = disp
    with h5py.File(d / "flow.h5", "w") as h:
        h["frames/time"] = tm
        h["frames/flow_time"] = tm * s.k_time
        h["lattice/node_coords"] = tp
        h["frames/pressure"] = pres


@pytest.mark.slow  # a post-processed run per mode, about 1.2 s each
@pytest.mark.parametrize("mode", [1, 2])
def test_errors_json_holds_both_sets(ci, tmp_path, mode):
    mesh, mesh_path = ci
    text = terzaghi_text(mode, "measured")
    case, s, col, refs = _refs(mode, mesh, tmp_path)
    d = tmp_path / "run"
    _synthetic_run(d, text, mesh, mesh_path, refs["measured"], s, col)
    T.run(from_text(text, str(d / "case.toml")), d)
    e = json.loads((d / "errors.json").read_text())
    assert e["constants_used"] == "measured"
    assert set(e["references"]) == {"affine", "measured"}
    assert e["times"] == e["references"]["measured"]["times"]
    kw = dict(mode=mode, load=s.load, L=col.L, rise_time=s.rise_time)
    for tm, ta in zip(
        e["references"]["measured"]["times"], e["references"]["affine"]["times"], strict=True
    ):
        assert tm["pressure_rel_l2"] < 1e-9 and tm["settlement_rel_err"] < 1e-9
        t = tm["time_s"]
        ratio = float(
            refs["measured"].displacement(0.0, t, **kw) / refs["affine"].displacement(0.0, t, **kw)
        )
        assert abs(ratio - 1.0) > 2e-3  # the sets differ on this mesh
        assert ta["settlement_rel_err"] == pytest.approx(abs(ratio - 1.0), rel=1e-9)
    # the same folder as affine primary: the columns swap, the numbers stay
    aff_text = terzaghi_text(mode)
    (d / "case.toml").write_text(aff_text)
    T.run(from_text(aff_text, str(d / "case.toml")), d)
    e2 = json.loads((d / "errors.json").read_text())
    assert e2["constants_used"] == "affine"
    assert e2["times"] == e["references"]["affine"]["times"]
    assert e2["references"] == e["references"]


def test_cylinder_measured_constants(ci, tmp_path):
    """The cylinder's measured set is the kinematic test's isotropic E, nu and b_eff."""
    from coupler_cli.calibrate import measure

    mesh, mesh_path = ci
    cfg = {"E0": 2.15e10, "alpha": 0.3, "b": 0.5}
    (tmp_path / "summary.json").write_text(json.dumps({"mesh_path": str(mesh_path)}))
    case = from_text(terzaghi_text(1), "m.toml")
    c = cylinder.measured_constants(case, tmp_path, cfg)
    m = measure(mesh, 2.15e10, 0.3, 0.5, oedometer=False)
    assert c.E == pytest.approx(m.measured.E, rel=1e-12)
    assert c.nu == pytest.approx(m.measured.nu, rel=1e-12)
    assert c.b == pytest.approx(m.biot_effective, rel=1e-12)
    assert abs(c.E / cylinder.constants(cfg).E - 1.0) > 0.01
