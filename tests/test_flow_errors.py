"""Bad ``[flow]`` input stops before any step with a message naming file and key.

Each case is refused by :class:`flow_solver.FlowSolver` at construction (the
case is validated against the mesh there), so no step runs and no output file
is made: asserted by the output folder not existing afterwards. The CLI path
(``mldpm-flow CASE --mesh MESH``) returns exit code 3 (ipc.errors.EXIT_CASE)
with the same message on stderr; its good path shows progress (step, Newton
iterations, mass-balance error), the end summary and writes the files.
"""

from __future__ import annotations

import numpy as np
import pytest
from reference.flow_reference import material_toml, prism_mesh_toml

from flow_solver import FlowSolver, validate_case
from flow_solver.synthetic import structured_lattice
from ipc.errors import EXIT_CASE
from mldpm_case import Case, CaseError

BASE = """
[coupling]
t_sim = 1.0
[flow]
{material}
[[flow.bc]]
set = "{set}"
kind = "pressure"
value = 1.0e6
{extra}
"""


def text(material: str | None = None, set_name: str = "left", extra: str = "") -> str:
    return BASE.format(material=material or material_toml(), set=set_name, extra=extra)


@pytest.fixture(scope="module")
def geom():
    return structured_lattice(3, 2, 2, 0.02).geometry


def refuse(case_text: str, mesh, tmp_path, *words) -> str:
    out = tmp_path / "out"
    with pytest.raises(CaseError) as err:
        FlowSolver(Case.from_text(case_text, path="case.toml"), mesh, out)
    msg = str(err.value)
    print(msg)
    assert msg.startswith("case.toml: ")
    for w in words:
        assert w in msg
    assert not out.exists()
    return msg


@pytest.mark.parametrize("key,value", [("kappa_0", -1e-18), ("mu_f", -8.9e-4), ("mu_f", 0.0)])
def test_negative_permeability_or_viscosity(geom, tmp_path, key, value):
    refuse(text(material_toml(**{key: value})), geom, tmp_path, f"[flow.material] {key}")


def test_unit_scale_mistake_is_named(geom, tmp_path):
    # viscosity in mPa s (0.89) is plausible; permeability in darcy-ish numbers is not
    refuse(
        text(material_toml(kappa_0=2.0)), geom, tmp_path, "[flow.material] kappa_0", "unit scale"
    )


def test_unknown_dirichlet_set(geom, tmp_path):
    refuse(
        text(set_name="inlet"),
        geom,
        tmp_path,
        "[flow.bc[0]] set",
        "'inlet'",
        "known sets: left, right",
    )


def test_unknown_set_caught_without_mesh():
    case = Case.from_text(prism_mesh_toml() + text(set_name="inner"), path="case.toml")
    with pytest.raises(
        CaseError,
        match=r"\[flow.bc\[0\]\] set: face set 'inner' does not exist in "
        r"a prism mesh; known sets: left",
    ):
        validate_case(case)


def test_opening_file_of_wrong_length(geom, tmp_path):
    path = tmp_path / "opening.npy"
    np.save(path, np.zeros(geom.n_facets - 1))
    extra = f'[flow.mechanics.crack_opening_normal]\nkind = "file"\npath = "{path}"\n'
    refuse(
        text(extra=extra),
        geom,
        tmp_path,
        "[flow.mechanics.crack_opening_normal] path",
        f"({geom.n_facets - 1},)",
        f"({geom.n_facets},)",
        "one value per facet",
    )


def test_strain_file_missing(geom, tmp_path):
    extra = f'[flow.mechanics.volumetric_strain]\nkind = "file"\npath = "{tmp_path / "nope.npy"}"\n'
    refuse(
        text(extra=extra), geom, tmp_path, "[flow.mechanics.volumetric_strain] path", "not found"
    )


MESH_TEXT = prism_mesh_toml(size=(0.1, 0.05, 0.05), d_min=0.01)


@pytest.fixture(scope="module")
def mesh_file(tmp_path_factory):
    from mesh_gen.build import build_mesh
    from mesh_gen.io import write_mesh

    mesh = build_mesh(Case.from_text(MESH_TEXT))
    return mesh, write_mesh(mesh, tmp_path_factory.mktemp("mesh") / "mesh.h5")


def test_cli_standalone_run(mesh_file, tmp_path, capsys):
    """The good path of the same command: progress, end summary, files."""
    from flow_solver.cli import run

    case_file = tmp_path / "case.toml"
    case_file.write_text(MESH_TEXT + text().replace("t_sim = 1.0", "t_sim = 1e5\nn_sync = 4"))
    out = tmp_path / "out"
    code = run(str(case_file), str(mesh_file[1]), str(out), None)
    err = capsys.readouterr().err
    print(err)
    assert code == 0
    assert "newton=" in err and "mass_err=" in err
    assert "[flow] done: 4 steps" in err and "mass-balance error" in err
    assert (out / "flow.h5").exists() and (out / "flow.xdmf").exists()
    assert (out / "flow_summary.json").exists()


def test_cli_exits_3_before_any_step(mesh_file, tmp_path, capsys):
    from flow_solver.cli import run

    mesh, mesh_path = mesh_file
    mesh_text = MESH_TEXT
    path = tmp_path / "opening.npy"
    np.save(path, np.zeros(mesh.facets.n + 5))
    case_file = tmp_path / "case.toml"
    case_file.write_text(
        mesh_text
        + text(extra=f'[flow.mechanics.crack_opening_normal]\nkind = "file"\npath = "{path}"\n')
    )
    out = tmp_path / "out"
    code = run(str(case_file), str(mesh_path), str(out), None)
    err = capsys.readouterr().err
    print(err)
    assert code == EXIT_CASE
    assert "[flow] error:" in err and "[flow.mechanics.crack_opening_normal] path" in err
    assert not (out / "flow.h5").exists()
