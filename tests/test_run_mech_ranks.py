"""``mldpm-run --mech-ranks N`` / ``[parallel]`` and the checkpoints of the distributed
mechanics (issue 15).

* ``[parallel]`` is read by its registered reader; a bad value is a case error naming
  the key (or the ``--mech-ranks`` option) before any work; ``mldpm-run`` builds the
  ``mpiexec -n N`` command for the mechanics only when N > 1 (one rank: the serial
  command, unchanged).
* The window checkpoint of the implicit scheme on 2 ranks (``save_state`` kept in
  memory on every rank, ``load_state`` of its token): a window repeated from it is
  *bit-identical* to its first pass (``atol = 0``: each rank restores exactly the
  arrays it steps, so anything but equality is a missing piece of state), on the
  fracturing compression of ``test_coupling_state``. The restart state
  (``restart_state``, gathered on rank 0) has the serial solver's keys and shapes;
  a fresh 2-rank solver loaded from it continues bit-identically, and the serial
  solver loaded from it continues to round-off (1e-9 of the largest value).
* Through ``mldpm-run --mech-ranks 2`` with the real solvers over FIFOs (the
  drained column of ``test_run_restart``, implicit IQN-ILS, ``checkpoint_every =
  4``): kill -9 of one mechanics rank once the second checkpoint exists ends the
  whole run within 10 s (the issue's "within seconds", with room for a loaded
  2-core machine) naming the mechanics, with no rank, proxy or flow process and no
  FIFO left; ``--resume`` (on 2 ranks) then ends with exactly (``atol = 0``) the
  fields of an uninterrupted 2-rank run in every frame.

Run as a script under ``mpiexec`` (``python3 tests/test_run_mech_ranks.py --driver
OUT.npz``) it is the MPI side of the checkpoint test.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
WINDOW, T_END = 1.0e-4, 2.0e-4


def _fracturing_case():
    from test_mech_solver import COMPRESSION, _case

    # 10x the compression of the elastic test: the law fractures/compacts
    return _case(COMPRESSION.replace("-2.4e-6", "-2.4e-5"), b=0.5)


def driver(out: str) -> None:
    """The MPI side: a window repeated from its checkpoint, then a restart; rank 0 saves."""
    from mpi4py import MPI
    from test_mech_solver import MESH

    from mech_solver.parallel.solver import DistributedMechSolver
    from mesh_gen.build import build_mesh
    from mldpm_case import Case

    comm = MPI.COMM_WORLD
    case = _fracturing_case()
    mesh = build_mesh(Case.from_text(MESH))
    rng = np.random.default_rng(0)  # the same numbers on every rank
    p_start, p_target = rng.uniform(0, 1e6, (2, mesh.tets.n))

    def new_solver():
        s = DistributedMechSolver(case, mesh, None, comm=comm)
        s.initialize()
        s.hold_next_window_pressure = True  # as the implicit scheme sets it
        return s

    def window(s):
        s.fields_in({"pressure": p_target})
        s.advance_to(T_END)
        g = s.gather_fields()
        h = s.gather_history()
        return None if g is None else {**g, "history": h}

    s = new_solver()
    s.fields_in({"pressure": p_start})
    s.advance_to(WINDOW)
    token = s.save_state()
    whole = s.restart_state()
    passes = []
    for _ in range(2):
        passes.append(window(s))
        s.load_state(token)
    # a restart: a fresh solver takes the gathered state (rank 0 reads it from disk in a
    # real resume and broadcasts it with the load_state call)
    s2 = new_solver()
    s2.load_state(comm.bcast(whole, root=0))
    resumed = window(s2)
    if comm.Get_rank() == 0:
        out_arrays = {}
        for label, d in (("pass1", passes[0]), ("pass2", passes[1]), ("resumed", resumed)):
            out_arrays.update({f"{label}_{k}": v for k, v in d.items()})
        out_arrays.update({f"whole_{k}": np.asarray(v) for k, v in whole.items()})
        np.savez(out, ranks=comm.Get_size(), **out_arrays)


if __name__ == "__main__" and len(sys.argv) > 1 and sys.argv[1] == "--driver":
    sys.path.insert(0, str(REPO))
    try:
        driver(sys.argv[2])
    except BaseException:
        import traceback

        from mpi4py import MPI

        traceback.print_exc()
        MPI.COMM_WORLD.Abort(1)  # never leave a peer waiting
    sys.exit(0)

# ---------------------------------------------------------------------- tests
import pytest  # noqa: E402

from mldpm_case import CaseError  # noqa: E402

#: hard limit of one mpiexec or mldpm-run [s] (measured 8-20 s on 2 busy cores)
TIMEOUT = 240.0
#: kill -9 of a rank to the end of mldpm-run [s]
KILL_BOUND = 10.0
CHECKPOINT_EVERY = 4


def _validate(text: str, ranks: int | None = None, mech_module: str = "mech_solver"):
    from test_run_coupled import B, drained_case

    from coupler_cli.run import validate
    from mldpm_case import Case

    doc = Case.from_text(text + drained_case("implicit", B), "case.toml")  # text: top level
    return validate(doc, {"mech": mech_module, "flow": "flow_solver"}, ranks)


def test_parallel_section_and_option():
    """[parallel] is read into CaseConfig.parallel; --mech-ranks overrides it; the
    mechanics' command is mpiexec only for N > 1."""
    from coupler_cli.run import _child_command

    plan = _validate("")
    assert plan.mech_ranks == 1 and plan.case.parallel is None
    serial = _child_command(plan, "mech", Path("c.toml"), Path("o"), Path("m.h5"), Path("f"), 8)
    assert serial == [
        sys.executable,
        "-m",
        "mech_solver",
        "c.toml",
        "--out",
        "o",
        "--mesh",
        "m.h5",
        "--coupled",
        "f",
        "--resume-from",
        "8",
    ]
    plan = _validate('[parallel]\nmech_ranks = 3\npartition = "rcb"\n')
    assert (plan.mech_ranks, plan.partition) == (3, "rcb")
    assert plan.case.parallel.mech_ranks == 3
    assert _validate("[parallel]\nmech_ranks = 3\n", ranks=2).mech_ranks == 2
    cmd = _child_command(plan, "mech", Path("c.toml"), Path("o"), Path("m.h5"), Path("f"), 8)
    assert cmd[1:3] == ["-n", "3"] and cmd[3:6] == [sys.executable, "-m", "mech_solver.parallel"]
    for flag, value in (
        ("--partition", "rcb"),
        ("--mesh", "m.h5"),
        ("--out", "o"),
        ("--coupled", "f"),
        ("--resume-from", "8"),
    ):
        assert cmd[cmd.index(flag) + 1] == value, (flag, cmd)
    flow = _child_command(plan, "flow", Path("c.toml"), Path("o"), None, Path("f"), None)
    assert flow[:3] == [sys.executable, "-m", "flow_solver"]


@pytest.mark.parametrize(
    "text,ranks,words",
    [
        ("[parallel]\nmech_ranks = 0\n", None, "[parallel] mech_ranks: must be >= 1"),
        ('[parallel]\nmech_ranks = "2"\n', None, "[parallel] mech_ranks: must be an integer"),
        ("[parallel]\nmech_ranks = 1.5\n", None, "[parallel] mech_ranks: must be an integer"),
        ('[parallel]\npartition = "scotch"\n', None, "[parallel] partition: must be one of"),
        (
            "[parallel]\nmech_rank = 2\n",
            None,
            "[parallel] mech_rank: unknown key; did you mean 'mech_ranks'?",
        ),
        ("parallel = 2\n", None, "[parallel] must be a table"),
        ("", 0, "--mech-ranks = 0: must be in 1..65536"),
        ("", 2, None),
    ],
)
def test_bad_parallel_values_are_case_errors(text, ranks, words):
    if words is None:  # the good case of the table, for contrast
        assert _validate(text, ranks).mech_ranks == 2
        return
    with pytest.raises(CaseError) as e:
        _validate(text, ranks)
    assert words in str(e.value), str(e.value)
    assert "case.toml" in str(e.value) or "--mech-ranks" in str(e.value)


def test_ranks_need_the_real_mechanics():
    with pytest.raises(CaseError, match="runs on one process only"):
        _validate("", 2, mech_module="fake_solvers.mech")


# ---------------------------------------------------------------------- on 2 ranks
def _mpi_env():
    return dict(
        os.environ,
        OPENBLAS_NUM_THREADS="1",
        NUMBA_NUM_THREADS="1",
        PYTHONPATH=os.pathsep.join([str(REPO), str(REPO / "tests")]),
    )


@pytest.fixture(scope="module")
def two_ranks(tmp_path_factory):
    pytest.importorskip("mpi4py", reason="needs the mpi extra: pip install 'mldpm[mpi]'")
    from mech_solver.parallel.cli import mpiexec_command

    out = tmp_path_factory.mktemp("ckpt") / "two.npz"
    cmd = mpiexec_command(2, "x")[:3] + [sys.executable, __file__, "--driver", str(out)]
    r = subprocess.run(
        cmd, cwd=REPO, env=_mpi_env(), capture_output=True, text=True, timeout=TIMEOUT
    )
    assert r.returncode == 0, f"{r.stdout}\n{r.stderr[-3000:]}"
    return dict(np.load(out))


@pytest.mark.slow  # MPI ranks under mpiexec (the fast tier leaves them out)
def test_window_repeats_bit_identically_on_two_ranks(two_ranks):
    d = two_ranks
    assert int(d["ranks"]) == 2
    assert d["pass1_opening"][:, 0].max() > 0.0  # the law did fracture
    keys = ("u", "strain", "traction", "opening", "ev", "history")
    for k in keys:
        np.testing.assert_array_equal(d[f"pass1_{k}"], d[f"pass2_{k}"], err_msg=k)


@pytest.mark.slow  # MPI ranks under mpiexec (the fast tier leaves them out)
def test_restart_state_is_the_serial_layout_and_resumes_bit_identically(two_ranks):
    from test_mech_solver import MESH

    from mech_solver.solver import MechSolver
    from mesh_gen.build import build_mesh
    from mldpm_case import Case

    d = two_ranks
    serial = MechSolver(_fracturing_case(), build_mesh(Case.from_text(MESH)), None)
    serial.initialize()
    want = {k: np.asarray(v).shape for k, v in serial.save_state().items()}
    got = {k[len("whole_") :]: v.shape for k, v in d.items() if k.startswith("whole_")}
    assert got == want
    np.testing.assert_array_equal(d["whole_scalars"][0], WINDOW)
    for k in ("u", "strain", "traction", "opening", "ev", "history"):
        np.testing.assert_array_equal(d[f"resumed_{k}"], d[f"pass1_{k}"], err_msg=k)
    # the serial solver resumes from the 2-rank checkpoint: the same window to round-off
    # (1e-9 of the largest value; the serial sums over threads, not over rank slabs)
    serial.load_state({k: d[f"whole_{k}"] for k in want})
    serial.hold_next_window_pressure = True
    _, p_target = np.random.default_rng(0).uniform(0, 1e6, (2, serial.mesh.tets.n))
    serial.fields_in({"pressure": p_target})
    serial.advance_to(T_END)
    for k, x in (("u", serial.state.u), ("history", serial.history)):
        ref = d[f"pass1_{k}"]
        rel = np.abs(x - ref).max() / np.abs(ref).max()
        print(f"serial resumed from the 2-rank checkpoint: {k} {rel:.2e}")
        assert rel < 1e-9, (k, rel)


# ---------------------------------------------------------------------- mldpm-run
@pytest.fixture(scope="module")
def run_env(tmp_path_factory):
    pytest.importorskip("mpi4py", reason="needs the mpi extra: pip install 'mldpm[mpi]'")
    e = dict(
        os.environ, OPENBLAS_NUM_THREADS="1", MLDPM_CACHE=str(tmp_path_factory.mktemp("mesh-cache"))
    )
    e["PYTHONPATH"] = os.pathsep.join(filter(None, [str(REPO), e.get("PYTHONPATH", "")]))
    return e


def _restart_case() -> str:
    from test_run_restart import case_text

    return case_text("implicit")


def _mldpm_run(run_env, args, **kw):
    return subprocess.Popen(
        [sys.executable, "-m", "coupler_cli", *map(str, args), "--mech-ranks", "2"],
        env=run_env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        **kw,
    )


def _descendants(pid: int) -> dict[int, str]:
    """pid -> command line of every live descendant of ``pid``."""
    out, todo = {}, [pid]
    while todo:
        p = todo.pop()
        try:
            kids = Path(f"/proc/{p}/task/{p}/children").read_text().split()
        except OSError:
            continue
        for k in map(int, kids):
            try:
                out[k] = Path(f"/proc/{k}/cmdline").read_bytes().replace(b"\0", b" ").decode()
            except OSError:
                continue
            todo.append(k)
    return out


def _alive(pid: int) -> bool:
    try:
        st = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return st[st.rindex(")") + 2 :][0] != "Z"


@pytest.mark.slow  # MPI ranks under mpiexec (the fast tier leaves them out)
def test_killed_rank_ends_the_run_and_resume_on_two_ranks_equals_uninterrupted(run_env, tmp_path):
    from test_run_coupled import read

    case = tmp_path / "drained.toml"
    case.write_text(_restart_case())
    ref_out = tmp_path / "ref"
    ref = _mldpm_run(run_env, [case, "--out", ref_out])
    _, err = ref.communicate(timeout=TIMEOUT)
    assert ref.returncode == 0, err[-3000:]
    assert "mechanics on 2 MPI ranks" in err
    assert "2 ranks" in (ref_out / "mech.log").read_text()

    out = tmp_path / "killed"
    p = _mldpm_run(run_env, [case, "--out", out])
    ck = out / "checkpoint"
    try:
        deadline = time.monotonic() + TIMEOUT
        while not ((ck / "mech-00000008.h5").exists() and (ck / "flow-00000008.h5").exists()):
            assert p.poll() is None, (
                "the run ended before its second checkpoint: " + p.stderr.read()
            )
            assert time.monotonic() < deadline, "no second checkpoint"
            time.sleep(0.005)
        procs = _descendants(p.pid)
        ranks = sorted(
            k for k, c in procs.items() if "-m mech_solver.parallel" in c and "mpiexec" not in c
        )
        fifo = Path(
            next(c for c in procs.values() if "-m flow_solver" in c)
            .split("--coupled ")[1]
            .split()[0]
        )
        assert len(ranks) == 2, procs
        victim = ranks[-1]
        t0 = time.monotonic()
        os.kill(victim, signal.SIGKILL)
        _, err = p.communicate(timeout=TIMEOUT)
        took = time.monotonic() - t0
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode != 0 and took < KILL_BOUND, (p.returncode, took, err[-2000:])
    assert "the mech solver failed" in err, err[-3000:]
    assert (
        f"an MPI rank of the mechanics (pid {victim}) ended: Killed (signal 9); mpiexec "
        "ended the other ranks"
    ) in err, err[-3000:]
    assert "flow: exit code 5 (lost peer)" in err, err[-3000:]
    left = [pid for pid in procs if _alive(pid)]
    assert not left, {pid: procs[pid] for pid in left}
    assert fifo.name.startswith("mldpm-ipc-") and not fifo.exists(), fifo
    print(f"kill -9 of rank pid {victim}: mldpm-run exit {p.returncode} after {took:.2f} s")

    r = _mldpm_run(run_env, [case, "--resume", out])
    _, err = r.communicate(timeout=TIMEOUT)
    assert r.returncode == 0, err[-3000:]
    assert "resumed from the checkpoint of sync point" in (out / "mech.log").read_text()
    a, b = read(ref_out), read(out)
    assert a.keys() == b.keys()
    for k in a:
        assert a[k].shape == b[k].shape, k
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)
