"""``[mech]`` validation before any step, loads on named sets, and ``mldpm-mech`` end to end.

* Bad input (issue 3, "Show"): a missing material parameter, a negative
  modulus, an unknown set name and a time step above the stable limit each
  stop with an ``mldpm_case.CaseError`` naming the file and the key, raised
  before any step (``mldpm-mech`` leaves no mech.h5 behind); ``force_dt``
  lets an over-limit step through, on the user's word.
* Surface pressure through the boundary triangles' tributary thirds: the
  resultant of a pressure p on a face of area A is exactly -p A n_out
  (rtol 1e-12, the areas are summed exactly); body force: rho g V.
* Stable step checked during the run: a forced dt 1.3 x above the estimate
  blows up within 2000 steps and the periodic check (every ``check_every``
  steps: finite state, kinetic energy bounded by twice the work done) stops
  it with InstabilityError naming dt; 0.95 x the estimate runs the same 2000
  undamped steps with energy conserved to 1%.
* ``mldpm-mech case.toml --mesh M --out D``: writes the datasets of the
  documented mech.h5 layout (docs/mech-solver.md), an XDMF, the summary
  line; the coupler's reader (time, mesh/coords, mesh/tets,
  particles/displacement) finds what it needs.
"""

from __future__ import annotations

import h5py
import numpy as np
import pytest
from reference.cases import prism_mesh_toml

from mech_solver import validate_case
from mech_solver.cli import run
from mech_solver.loads import load_basis
from mech_solver.settings import read_settings
from mech_solver.solver import InstabilityError, MechSolver
from mesh_gen.build import build_mesh
from mesh_gen.io import write_mesh
from mldpm_case import Case, CaseError

MESH = prism_mesh_toml((0.05, 0.05, 0.05), seed=5, d_min=0.008, d_max=0.014, volume_fraction=0.45)

GOOD = """
[mech.material]
rho_s = 2400.0
E0 = 3.0e10
alpha = 0.3
sigma_t = 4.0e6
l_t = 0.12
r_st = 2.7
[[mech.bc]]
name = "base"
set = "bottom"
components = ["uz"]
[[mech.load]]
kind = "pressure"
set = "top"
value = 1.0e5
history = "ramp"
rise_time = 1.0e-5
[coupling]
t_sim = 2.0e-5
n_sync = 2
n_output = 2
"""


@pytest.fixture(scope="module")
def mesh():
    return build_mesh(Case.from_text(MESH))


def _case(text, path="case.toml"):
    return Case.from_text(MESH + text, path)


@pytest.mark.parametrize(
    "edit, key",
    [
        (("E0 = 3.0e10\n", ""), "E0"),  # missing material parameter
        (("sigma_t = 4.0e6\n", ""), "sigma_t"),  # fracture parameter missing
        (("E0 = 3.0e10", "E0 = -3.0e10"), "E0"),  # negative modulus
        (("alpha = 0.3", "alpha = -0.3"), "alpha"),
        (("rise_time = 1.0e-5", "rise_time = 1.0e-5\nmagnitude = 2"), "magnitude"),  # unknown key
    ],
)
def test_bad_material_or_key_names_the_key(edit, key):
    text = GOOD.replace(*edit)
    with pytest.raises(CaseError) as exc:
        read_settings(_case(text, "bad.toml"))
    msg = str(exc.value)
    assert "bad.toml" in msg and key in msg, msg


@pytest.mark.parametrize(
    "edit, key, what",
    [
        (('set = "bottom"', 'set = "bottm"'), "[mech.bc[0]] set", "bottm"),
        (('set = "top"', 'set = "lid"'), "[mech.load[0]] set", "lid"),
    ],
)
def test_unknown_set_name(mesh, edit, key, what):
    with pytest.raises(CaseError) as exc:
        validate_case(_case(GOOD.replace(*edit), "bad.toml"), mesh)
    msg = str(exc.value)
    assert "bad.toml" in msg and key in msg and what in msg and "bottom" in msg, msg


def test_dt_above_stable_limit_refused_unless_forced(mesh):
    settings = validate_case(_case(GOOD), mesh)
    assert settings.time.dt is None
    stable = MechSolver(_case(GOOD), mesh).dt_stable
    over = GOOD + f"[mech.time]\ndt = {1.5 * stable:.6e}\n"
    with pytest.raises(CaseError) as exc:
        MechSolver(_case(over, "fast.toml"), mesh)
    msg = str(exc.value)
    assert "fast.toml" in msg and "[mech.time] dt" in msg and "force_dt" in msg, msg
    s = MechSolver(_case(over + "force_dt = true\n"), mesh)
    assert s.dt == pytest.approx(1.5 * stable)


def test_forced_unstable_dt_is_caught_during_the_run(mesh):
    """A forced dt 1.3 x above the limit diverges; the periodic check stops it by name."""
    base = MechSolver(_case(GOOD), mesh)
    limit = base.dt_stable
    text = GOOD + f"[mech.time]\ndt = {1.3 * limit:.6e}\nforce_dt = true\ncheck_every = 20\n"
    s = MechSolver(_case(text), mesh)
    s.initialize()
    s.state.u[:, :3] = np.random.default_rng(0).normal(scale=1e-9, size=(mesh.particles.n, 3))
    with pytest.raises(InstabilityError, match="dt="):
        s.advance_to(2000 * s.dt)
    ok = MechSolver(_case(GOOD + "[mech.time]\nsafety_factor = 0.95\n"), mesh)
    ok.initialize()
    ok.state.u[:, :3] = np.random.default_rng(0).normal(scale=1e-9, size=(mesh.particles.n, 3))
    ok.advance_to(2000 * ok.dt)
    e = ok.state.energies  # bounded: energy conserved to 1%
    assert np.isfinite(ok.state.u).all() and e.kinetic <= e.external
    assert abs(e.kinetic + e.internal - e.external) < 0.01 * e.external


def test_cli_bad_case_writes_nothing(mesh, tmp_path):
    mpath = write_mesh(mesh, tmp_path / "mesh.h5")
    case = tmp_path / "bad.toml"
    case.write_text(MESH + GOOD.replace('set = "bottom"', 'set = "nowhere"'))
    with pytest.raises(CaseError, match="nowhere"):
        run(str(case), str(mpath), str(tmp_path / "out"), None)
    assert not (tmp_path / "out" / "mech.h5").exists()


def test_pressure_and_body_force_resultants(mesh):
    s = read_settings(
        _case(
            GOOD
            + """
[[mech.load]]
kind = "body"
vector = [0.0, 0.0, -23544.0]
[[mech.load]]
kind = "traction"
set = "right"
vector = [0.0, 2.0e4, 0.0]
"""
        )
    )
    p, body, trac = (load_basis(mesh, ld) for ld in s.loads)
    area = 0.05 * 0.05
    assert np.allclose(p[:, :3].sum(axis=0), [0.0, 0.0, -1.0e5 * area], rtol=0, atol=1e-9)
    top = mesh.node_sets["top"]
    assert np.abs(p[np.setdiff1d(np.arange(mesh.particles.n), top)]).max() == 0.0
    vol = mesh.particles.cell_volume.sum()
    assert body[:, 2].sum() == pytest.approx(-23544.0 * vol, rel=1e-12)
    assert trac[:, 1].sum() == pytest.approx(2.0e4 * area, rel=1e-12)


def test_cli_standalone_run_and_results_layout(mesh, tmp_path, capfd):
    mpath = write_mesh(mesh, tmp_path / "mesh.h5")
    case = tmp_path / "case.toml"
    case.write_text(MESH + GOOD)
    out = tmp_path / "out"
    result = run(str(case), str(mpath), str(out), None)
    err = capfd.readouterr().err
    assert "[mech] done:" in err and "facet updates/s" in err and "energy: external" in err
    assert result["solver"]["steps"] > 0
    with h5py.File(out / "mech.h5") as h5:
        n_p, n_t, n_f = mesh.particles.n, mesh.tets.n, mesh.facets.n
        assert h5["time"][:].tolist() == pytest.approx([1.0e-5, 2.0e-5])
        shapes = {
            "mesh/coords": (n_p, 3),
            "mesh/tets": (n_t, 4),
            "particles/displacement": (2, n_p, 3),
            "particles/rotation": (2, n_p, 3),
            "facets/strain": (2, n_f, 3),
            "facets/traction": (2, n_f, 3),
            "facets/crack_opening": (2, n_f, 3),
            "facets/damage": (2, n_f),
            "tets/volumetric_strain": (2, n_t),
            "tets/pressure": (2, n_t),
            "reactions/base": (2, 6),
            "energy/external": (2,),
            "energy/kinetic": (2,),
        }
        for name, shape in shapes.items():
            assert h5[name].shape == shape, name
        # the top is pushed down; the base carries the load upwards once it arrives
        assert h5["particles/displacement"][-1, mesh.node_sets["top"], 2].mean() < 0.0
        assert (
            h5.attrs["dt"] <= h5.attrs["dt_stable"] and "[mech.material]" in h5.attrs["case_text"]
        )
        assert h5.attrs["summary_steps"] == result["solver"]["steps"]
    xdmf = (out / "mech.xdmf").read_text()
    assert xdmf.count('<Grid Name="frame') == 2 and "mech.h5:/particles/displacement" in xdmf


@pytest.mark.parametrize(
    "hist",
    [
        'history = "constant"',
        'history = "ramp"\nrise_time = 2.0',
        'history = "table"\ntimes = [0.5, 1.0, 3.0]\nvalues = [1.0, -2.0, 4.0]',
    ],
)
def test_history_tables_match_scalar_evaluation(hist):
    """The per-block tables (value_at, rate_at, integral_at) equal the scalar rules exactly."""
    from mldpm_case.history import read_multiplier as read_history

    case = Case.from_text(f"[mech.load]\n{hist}\n")
    h = read_history(case.section("mech").subsection("load"))
    t = np.linspace(-1.0, 5.0, 601)
    for vec, one in ((h.value_at, h.value), (h.rate_at, h.rate), (h.integral_at, h.integral)):
        assert np.array_equal(vec(t), [one(x) for x in t]) or np.allclose(
            vec(t), [one(x) for x in t], rtol=0, atol=1e-14
        )
