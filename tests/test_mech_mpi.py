"""The explicit LDPM on MPI ranks (issue 15.1) against the serial solver.

Two small cases, each run by the serial :class:`MechSolver` in this process
and by :class:`DistributedMechSolver` under ``mpiexec -n N`` for N = 1, 2, 3, 4
(3 and 4 oversubscribe the 2 cores here; correctness only), each under a hard
timeout:

* ``fracture``: the 0.04 x 0.04 x 0.06 m prism of ``test_mech_law_prism``
  pulled through its peak to a softened state (cracked facets, damage up to 1);
* ``terzaghi``: a 0.04 x 0.04 x 0.12 m oedometer column (rollers, fixed base,
  1 MPa on the top) under a prescribed decaying pore pressure (b = 0.5): the
  mechanics of a consolidation, one-way.

What is compared, and to what:

* the default scatter (``"chunks"``), N = 1, 2, 3, 4 against the serial
  solver and each other: displacements, facet histories (damage) and
  reactions to round-off, bound 1e-9 of the largest value (measured
  1e-15..1e-14, printed by the test). Not zero: each rank sums a particle's
  facet forces in two slabs (its interior tets, then its boundary tets), so
  the grouping of the floating-point sum depends on the partition, as it
  depends on the thread count in the serial solver. A fracturing run could
  amplify round-off at a bifurcation; this one does not.
* ``scatter = "csr"``, N = 1 and 3: bit-identical to each other (each owned
  particle's force is summed over its facets in global facet order whatever
  the partition, and every kernel sees the same inputs), and to the serial
  csr run through the first ``advance_to`` (after it, the serial step driver
  records the facet fields of each window's last step with the fused
  "chunks" kernel, whose strain arithmetic differs by round-off).
* the energy balance closes the same: external, internal, kinetic within
  1e-9 (relative) of the serial figures (the per-rank partial sums are added
  in another order), and the balance residual the same to 1e-9 of the work.

Run as a script (``python3 tests/test_mech_mpi.py --driver CASE OUT.npz``)
it is the MPI side of these tests.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from reference.cases import (
    ROLLERS,
    fixed,
    mech_bcs_toml,
    mech_material_toml,
    prism_mesh_toml,
    pulled,
)

REPO = Path(__file__).resolve().parents[1]

#: the tension prism's concrete (test_mech_law_prism's) and its damping, no XDMF
CONCRETE = (
    mech_material_toml(E0=3.0e10, alpha=0.25, sigma_t=3.0e6, l_t=0.05, r_st=2.7)
    + """
[mech.time]
mass_damping = 2.0e4
[mech.output]
xdmf = false
"""
)

FRACTURE = (
    prism_mesh_toml((0.04, 0.04, 0.06), seed=1, d_min=0.006, d_max=0.012)
    + CONCRETE
    + mech_bcs_toml(
        fixed("bottom"),
        fixed("top", ("ux", "uy", "r"), "top_guide"),
        pulled("top", "uz", 2.4e-5, rise_time=6.0e-4),
    )
    + "[coupling]\nt_sim = 6.0e-4\nn_sync = 6\n"
)

TERZAGHI = (
    prism_mesh_toml((0.04, 0.04, 0.12), seed=2, d_min=0.006, d_max=0.012)
    + """
[biot]
b = 0.5                         # Biot coefficient [-], shared by [mech] and [flow]
"""
    + mech_material_toml(E0=2.15e10, alpha=0.3, elastic_only=True)
    + """
[mech.time]
mass_damping = 5.0e4
[mech.output]
xdmf = false
[mech.pressure]
value = 1.0e6
history = "table"
times = [0.0, 1.0e-4, 2.0e-4, 3.0e-4, 4.0e-4]
values = [0.0, 1.0, 0.6, 0.3, 0.1]
"""
    + mech_bcs_toml(fixed("bottom", name="base"), *ROLLERS)
    + """
[[mech.load]]
kind = "pressure"
set = "top"
value = 1.0e6
history = "ramp"
rise_time = 1.0e-4
[coupling]
t_sim = 4.0e-4
n_sync = 4
"""
)

CASES = {"fracture": FRACTURE, "terzaghi": TERZAGHI}


def _case(name: str, extra: str = ""):
    from mldpm_case import Case

    return Case.from_text(CASES[name] + extra, f"{name}.toml")


def _windows(case):
    from ipc.schedule import Schedule

    sch = Schedule.from_case(case)
    return [sch.time(k) for k in range(1, sch.n_steps + 1)]


def _record(solver, u_of, hist_of, react):
    """Per window: reactions; at the end: u, history, energies."""
    return {
        "u": u_of(),
        "history": hist_of(),
        "reactions": np.array(react),
        "energy": np.array(
            [
                solver.state.energies.external,
                solver.state.energies.internal,
                solver.state.energies.kinetic,
                solver.state.energies.damping,
                solver.state.energies.elastic,
            ]
        ),
    }


def run_serial(name: str, scatter: str = "chunks", n_windows: int | None = None) -> dict:
    from mech_solver.solver import MechSolver
    from mesh_gen.build import build_mesh

    case = _case(name, f'[mech]\nscatter = "{scatter}"\n')
    mesh = build_mesh(case)
    s = MechSolver(case, mesh, None)
    s.initialize()
    react, first_u = [], None
    for t in _windows(case)[:n_windows]:
        s.advance_to(t)
        react.append(np.concatenate(list(s.reactions().values())))
        if first_u is None:
            first_u = s.state.u.copy()
    s.update_elastic_energy()
    out = _record(s, lambda: s.state.u.copy(), lambda: s.history.copy(), react)
    out["first_u"] = first_u
    return out


def driver(name: str, scatter: str, out: str) -> None:
    """The MPI side: the distributed run of case ``name``; rank 0 saves ``out`` (.npz)."""
    from mpi4py import MPI

    from mech_solver.parallel.solver import DistributedMechSolver
    from mesh_gen.build import build_mesh

    comm = MPI.COMM_WORLD
    case = _case(name, f'[mech]\nscatter = "{scatter}"\n')
    mesh = build_mesh(case)
    s = DistributedMechSolver(case, mesh, None, comm=comm)
    s.initialize()
    react, first_u = [], None
    for k, t in enumerate(_windows(case)):
        s.advance_to(t)
        react.append(np.concatenate(list(s.reactions().values())))
        if k == 0:
            first_u = s.gather_displacements()  # collective: every rank calls it
    s.update_elastic_energy()
    rec = _record(s, s.gather_displacements, s.gather_history, react)
    q = s.quality()
    if comm.Get_rank() == 0:
        np.savez(
            out,
            first_u=first_u,
            halo=np.array(q["halo_bytes_per_step"]),
            cut=q["edge_cut_facets"],
            **rec,
        )


def mpirun(n: int, args: list[str], timeout: float, **kw) -> subprocess.CompletedProcess:
    from mech_solver.parallel.cli import mpiexec_command

    cmd = mpiexec_command(n, "x")[:3] + [sys.executable, *args]
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", NUMBA_NUM_THREADS="1", PYTHONPATH=str(REPO))
    return subprocess.run(
        cmd, cwd=REPO, env=env, capture_output=True, text=True, timeout=timeout, **kw
    )


if __name__ == "__main__" and len(sys.argv) > 1 and sys.argv[1] == "--serial":
    sys.path.insert(0, str(REPO))
    np.savez(sys.argv[4], **run_serial(sys.argv[2], sys.argv[3]))
    sys.exit(0)

if __name__ == "__main__" and len(sys.argv) > 1 and sys.argv[1] == "--driver":
    sys.path.insert(0, str(REPO))
    try:
        driver(sys.argv[2], sys.argv[3], sys.argv[4])
    except BaseException:
        import traceback

        from mpi4py import MPI

        traceback.print_exc()
        MPI.COMM_WORLD.Abort(1)  # never leave a peer waiting
    sys.exit(0)

# ---------------------------------------------------------------------- tests
import pytest  # noqa: E402

#: long runs (seconds to minutes each here): outside the fast tier, pytest -m "not slow"
pytestmark = pytest.mark.slow

pytest.importorskip("mpi4py", reason="needs the mpi extra: pip install 'mldpm[mpi]'")
pytest.importorskip("pymetis", reason="needs the mpi extra: pip install 'mldpm[mpi]'")

RANKS = (1, 2, 3, 4)
CSR_RANKS = (1, 3)
#: hard limit of one mpiexec run [s] (measured 5-25 s each, 4 ranks on 2 busy cores)
TIMEOUT = 240.0


@pytest.fixture(scope="module", params=sorted(CASES))
def results(request, tmp_path_factory):
    name = request.param
    d = tmp_path_factory.mktemp(name)
    par = {}
    for scatter, ranks in (("chunks", RANKS), ("csr", CSR_RANKS)):
        for n in ranks:
            out = d / f"{scatter}{n}.npz"
            r = mpirun(n, [__file__, "--driver", name, scatter, str(out)], TIMEOUT)
            assert r.returncode == 0, f"mpiexec -n {n} failed:\n{r.stdout}\n{r.stderr[-3000:]}"
            par[n if scatter == "chunks" else f"csr{n}"] = dict(np.load(out))
    ser = []
    for scatter in ("csr", "chunks"):
        # one numba thread, as each rank: the serial solver's Biot row and stable step are
        # sums over 2 x threads chunks, so its own round-off depends on the thread count
        out = d / f"serial_{scatter}.npz"
        env = dict(
            os.environ, OPENBLAS_NUM_THREADS="1", NUMBA_NUM_THREADS="1", PYTHONPATH=str(REPO)
        )
        r = subprocess.run(
            [sys.executable, __file__, "--serial", name, scatter, str(out)],
            cwd=REPO,
            env=env,
            capture_output=True,
            text=True,
            timeout=TIMEOUT,
        )
        assert r.returncode == 0, r.stderr[-3000:]
        ser.append(dict(np.load(out)))
    return name, par, ser[0], ser[1]


def test_csr_ranks_agree_bit_for_bit(results):
    name, par, csr, _ = results
    a, b = par["csr1"], par["csr3"]
    assert np.array_equal(a["u"], b["u"]), name
    assert np.array_equal(a["history"], b["history"]), name
    assert b["halo"].sum() > 0
    assert np.allclose(a["energy"], b["energy"], rtol=1e-12, atol=0.0), name
    assert np.array_equal(b["first_u"], csr["first_u"])  # = the serial csr run


def test_ranks_and_serial_agree_to_round_off(results):
    name, par, csr, chunks = results
    from mech_solver.law import H_EN_MAX

    for label, ser in (("serial chunks", chunks), ("serial csr", csr), ("N=1", par[1])):
        for n in RANKS:
            p = par[n]
            scale = np.abs(ser["u"]).max()
            du = np.abs(p["u"] - ser["u"]).max() / scale
            dh = np.abs(p["history"][:, H_EN_MAX] - ser["history"][:, H_EN_MAX]).max() / max(
                np.abs(ser["history"][:, H_EN_MAX]).max(), 1e-300
            )
            de = np.abs(p["energy"] - ser["energy"]).max() / np.abs(ser["energy"]).max()
            dr = np.abs(p["reactions"] - ser["reactions"]).max() / np.abs(ser["reactions"]).max()
            print(
                f"{name} N={n} vs {label}: |du|/max|u| {du:.2e}, e_N,max {dh:.2e}, "
                f"energies {de:.2e}, reactions {dr:.2e}"
            )
            assert du < 1e-9 and dh < 1e-9 and de < 1e-9 and dr < 1e-9, (name, label, n)


def test_energy_balance_closes_the_same(results):
    name, par, _, chunks = results
    ext, internal, kin, damp, elastic = chunks["energy"]
    res_serial = ext - internal - kin - damp
    e = par[3]["energy"]
    res_par = e[0] - e[1] - e[2] - e[3]
    assert abs(res_par - res_serial) < 1e-9 * abs(ext), (res_par, res_serial)
    assert abs(res_serial) < 1e-2 * abs(ext)  # the balance itself closes


def test_cases_do_what_they_claim(results):
    """fracture: cracked facets and a softened force; terzaghi: the base carries the load."""
    name, par, _, _ = results
    from mech_solver.law import H_EN_MAX

    h, R = par[2]["history"], par[2]["reactions"]
    if name == "fracture":
        assert (h[:, H_EN_MAX] > 10 * 3.0e6 / 3.0e10).sum() > 20  # cracked facets
        F = R[:, 2 * 6 + 2]  # "top" reaction z per window
        assert F.max() > 1.5 * abs(F[-1])  # past the peak: softened
    else:
        # 1 MPa on 0.04 x 0.04 m; the base's own dofs carry 95 % (measured 0.946), the
        # bottom corner nodes shared with the roller sets the rest
        assert 0.85 * 1600.0 < R[-1, 2] < 1600.0, R[-1, 2]


def test_killed_rank_ends_the_run(tmp_path):
    """kill -9 of one rank: mpiexec ends the others and exits non-zero within seconds."""
    case = tmp_path / "long.toml"
    case.write_text(
        TERZAGHI.replace("t_sim = 4.0e-4", "t_sim = 4.0e-1").replace("n_sync = 4", "n_sync = 400")
    )
    from mech_solver.parallel.cli import mpiexec_command

    cmd = mpiexec_command(2, str(case), out=str(tmp_path / "out"))
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", PYTHONPATH=str(REPO))
    p = subprocess.Popen(
        cmd,
        cwd=tmp_path,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        ranks = _wait_for_ranks(p.pid, 2, 120.0)
        time.sleep(8.0)  # into the time loop
        assert p.poll() is None, p.communicate()
        victim = ranks[-1]
        t0 = time.monotonic()
        os.kill(victim, signal.SIGKILL)
        out, err = p.communicate(timeout=30.0)
        took = time.monotonic() - t0
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
    assert p.returncode != 0
    assert took < 10.0, took
    text = out + err  # hydra's report names the dead rank's pid and its signal
    assert "BAD TERMINATION" in text and f"PID {victim}" in text and "signal 9" in text, text
    for pid in ranks:  # no orphans
        assert not _alive(pid), pid
    print(f"killed rank {victim}: mpiexec exit {p.returncode} after {took:.2f} s")


def _children(pid: int) -> list[int]:
    try:
        out = subprocess.run(["pgrep", "-P", str(pid)], capture_output=True, text=True).stdout
    except OSError:
        return []
    return [int(x) for x in out.split()]


def _wait_for_ranks(pid: int, n: int, timeout: float) -> list[int]:
    """The python rank processes under mpiexec (hydra: mpiexec -> hydra_pmi_proxy -> ranks)."""
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        ranks = [c for p in _children(pid) for c in _children(p)] + [
            c for c in _children(pid) if "python" in _cmd(c)
        ]
        ranks = [r for r in ranks if "python" in _cmd(r)]
        if len(ranks) >= n:
            return sorted(ranks)
        time.sleep(0.2)
    raise AssertionError(f"{n} ranks did not start within {timeout} s")


def _cmd(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().decode(errors="replace")
    except OSError:
        return ""


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    s = Path(f"/proc/{pid}/stat")
    return s.exists() and s.read_text().split()[2] != "Z"


def _coupled_run(case: Path, mesh: str, out: Path, n_ranks: int | None) -> tuple[int, int]:
    """Both solvers over FIFOs as mldpm-run starts them; the mechanics serial or on N ranks."""
    from ipc.channel import make_fifo_dir, remove_fifo_dir
    from mech_solver.parallel.cli import mpiexec_command

    out.mkdir(parents=True)
    d = make_fifo_dir()
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", PYTHONPATH=str(REPO))
    if n_ranks is None:
        mech_cmd = [
            sys.executable,
            "-m",
            "mech_solver",
            str(case),
            "--mesh",
            mesh,
            "--out",
            str(out),
            "--coupled",
            str(d),
        ]
    else:
        mech_cmd = mpiexec_command(n_ranks, str(case), mesh, str(out), coupled=str(d))
    procs = []
    try:
        for name, cmd in (
            (
                "flow",
                [
                    sys.executable,
                    "-m",
                    "flow_solver",
                    str(case),
                    "--mesh",
                    mesh,
                    "--out",
                    str(out),
                    "--coupled",
                    str(d),
                ],
            ),
            ("mech", mech_cmd),
        ):
            procs.append(
                subprocess.Popen(
                    cmd,
                    cwd=REPO,
                    env=env,
                    start_new_session=True,
                    stdout=open(out / f"{name}.log", "w"),
                    stderr=subprocess.STDOUT,
                )
            )
        return tuple(p.wait(timeout=TIMEOUT) for p in procs)
    finally:
        for p in procs:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGKILL)
        remove_fifo_dir(d)


def test_coupled_demo_on_two_ranks_equals_serial(tmp_path):
    """cases/demo.toml (Terzaghi, two-way, Gauss-Seidel): the mechanics on 2 ranks (rank 0
    on the FIFOs) gives the serial coupled run's pressures and displacements to round-off
    (measured 4.7e-16 and 5.8e-16 of their largest values)."""
    import h5py

    from mesh_gen.cache import mesh_for_case
    from mldpm_case import Case

    case = REPO / "cases" / "demo.toml"
    _, mesh = mesh_for_case(Case.load(str(case)))
    for label, n in (("serial", None), ("mpi2", 2)):
        codes = _coupled_run(case, str(mesh), tmp_path / label, n)
        assert codes == (0, 0), (label, codes, (tmp_path / label / "mech.log").read_text()[-2000:])
    ser, par = tmp_path / "serial", tmp_path / "mpi2"
    for fn, key in (
        ("flow.h5", "frames/pressure"),
        ("mech.h5", "tets/pressure"),
        ("mech.h5", "particles/displacement"),
        ("mech.h5", "particles/rotation"),
        ("mech.h5", "facets/strain"),
        ("mech.h5", "energy/external"),
    ):
        with h5py.File(ser / fn) as a, h5py.File(par / fn) as b:
            x, y = a[key][()], b[key][()]
        assert x.shape == y.shape and x.shape[0] == 10, (key, x.shape, y.shape)
        rel = np.abs(x - y).max() / np.abs(x).max()
        print(f"coupled demo, 2 ranks vs serial: {fn}:{key} {rel:.2e}")
        assert rel < 1e-9, (key, rel)
    assert "[mech] coupled run done" in (par / "mech.log").read_text()


@pytest.mark.parametrize("method", ["metis", "rcb"])
def test_partition_and_layout_invariants(method):
    """Both partitioners on the terzaghi column (244 particles) into 3 parts: balanced,
    and every rank's layout holds what its owned particles need, with matching halos."""
    from mech_solver.parallel.halo import LocalLayout, ghost_pairs
    from mech_solver.parallel.partition import partition_particles, partition_quality
    from mesh_gen.build import build_mesh

    mesh = build_mesh(_case("terzaghi"))
    tn, fp = mesh.tets.nodes, mesh.facets.particles
    parts = partition_particles(mesh.particles.coords, tn, 3, method)
    q = partition_quality(parts, tn, fp)
    assert sorted(set(parts.tolist())) == [0, 1, 2]
    assert q["owned_imbalance"] < 1.05 and q["work_imbalance"] < 1.15, q
    assert 0.0 < q["edge_cut_fraction"] < 0.2 and 0.0 < q["redundant_tets"] < 0.4, q
    pairs = ghost_pairs(parts, tn)
    lay = [LocalLayout.build(parts, tn, fp, r, pairs) for r in range(3)]
    for r, L in enumerate(lay):
        assert np.array_equal(L.owned_g, np.flatnonzero(parts == r))
        # every tet touching an owned particle is computed here, and only those
        touches = np.isin(tn, L.owned_g).any(axis=1)
        assert np.array_equal(np.sort(L.tets_g), np.flatnonzero(touches))
        # the CSR lists exactly the facets of each owned particle
        for p in (0, L.n_own // 2, L.n_own - 1):
            ks = L.facets_g[L.csr_entries[L.csr_ptr[p] : L.csr_ptr[p + 1]] >> 1]
            want = np.flatnonzero((fp == L.owned_g[p]).any(axis=1))
            assert np.array_equal(np.sort(ks), want)
        # ghosts: the nodes of the computed tets that r does not own
        nodes = np.unique(tn[L.tets_g])
        assert np.array_equal(L.ghost_g, nodes[parts[nodes] != r])
        for s, ids in L.send.items():  # what r sends is what s receives
            got = lay[s].recv[r] - lay[s].n_own
            assert np.array_equal(L.owned_g[ids], lay[s].ghost_g[got])
    # each tet's record is kept by exactly one rank
    kept = np.concatenate([L.tets_g[L.tet_owned] for L in lay])
    assert np.array_equal(np.sort(kept), np.arange(mesh.tets.n))
