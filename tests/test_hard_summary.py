"""summary.json tells the truth about runs that end before the solvers start (issue 13.1).

A case error found while meshing, a MemoryError or a Ctrl-C during mesh generation
used to leave ``"exit_code": 0, "status": "ok"`` in summary.json: the mesh step's early
return or exception left the code at EXIT_OK for the ``finally`` that writes it. Each
test runs :func:`coupler_cli.cli.run_case` in-process on the fake solvers with the mesh
step replaced by one that fails, and reads the summary back.
"""

import json
import sys
from pathlib import Path

import pytest
from reference.cases import prism_mesh_toml

from coupler_cli import cli
from ipc.errors import EXIT_CASE, EXIT_FAILED, EXIT_INTERRUPT, EXIT_NAMES
from mldpm_case import Case, CaseError

HERE = Path(__file__).resolve().parent
MODULES = {"mech": "fake_solvers.mech", "flow": "fake_solvers.flow"}
CASE = """
[case]
name = "hard"
[coupling]
t_sim = 2.0
n_sync = 4
[fake]
""" + prism_mesh_toml((0.05, 0.05, 0.1), seed=1, d_min=0.007, d_max=0.014)


@pytest.fixture(autouse=True)
def _fakes_importable(monkeypatch):
    monkeypatch.syspath_prepend(str(HERE))


def _failing_mesh(exc):
    def mesh_for_case(case, *args, **kwargs):
        raise exc

    return mesh_for_case


@pytest.mark.parametrize(
    "exc, code",
    [
        (CaseError("[mesh] d_min: placement got stuck"), EXIT_CASE),
        (MemoryError(), EXIT_FAILED),
        (KeyboardInterrupt(), EXIT_INTERRUPT),
    ],
    ids=["case-error", "memory-error", "ctrl-c"],
)
def test_mesh_phase_failure_is_not_ok_in_summary(tmp_path, monkeypatch, capsys, exc, code):
    import mesh_gen.cache

    monkeypatch.setattr(mesh_gen.cache, "mesh_for_case", _failing_mesh(exc))
    out = tmp_path / "out"
    rc = cli.run_case(Case.from_text(CASE, str(tmp_path / "hard.toml")), out, MODULES)
    assert rc == code
    summary = json.loads((out / "summary.json").read_text())
    assert summary["exit_code"] == code
    assert summary["status"] == EXIT_NAMES[code] != "ok"
    assert summary["error"]
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert f"(exit {code})" in err
    assert not (out / cli.LOCK_NAME).exists()


def test_a_bug_while_meshing_is_raised_and_recorded(tmp_path, monkeypatch):
    """A bug keeps its traceback, but the summary still says the run failed."""
    import mesh_gen.cache

    monkeypatch.setattr(
        mesh_gen.cache, "mesh_for_case", _failing_mesh(RuntimeError("a bug in the generator"))
    )
    out = tmp_path / "out"
    with pytest.raises(RuntimeError):
        cli.run_case(Case.from_text(CASE, str(tmp_path / "hard.toml")), out, MODULES)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["exit_code"] == EXIT_FAILED and summary["status"] != "ok"
    assert "a bug in the generator" in summary["error"]


def test_mesh_phase_failure_through_main_has_no_traceback(tmp_path, monkeypatch, capsys):
    """The command itself: exit code as in the summary, a message, no traceback."""
    import mesh_gen.cache

    monkeypatch.setattr(mesh_gen.cache, "mesh_for_case", _failing_mesh(MemoryError()))
    case = tmp_path / "hard.toml"
    case.write_text(CASE)
    out = tmp_path / "out"
    monkeypatch.setattr(
        sys,
        "argv",
        [
            "mldpm-run",
            str(case),
            "--out",
            str(out),
            "--mech-module",
            MODULES["mech"],
            "--flow-module",
            MODULES["flow"],
        ],
    )
    with pytest.raises(SystemExit) as ex:
        cli.main()
    assert ex.value.code == EXIT_FAILED
    assert json.loads((out / "summary.json").read_text())["exit_code"] == EXIT_FAILED
    assert "out of memory" in capsys.readouterr().err
