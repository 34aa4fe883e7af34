"""One run of ``mldpm-run``: validate, mesh, launch, watch, collect.

What a run does, in order (issue 5, DESIGN.md "Data flow"):

1. read the case and validate *every* section before anything starts:
   ``[case]`` and ``[sweep]`` here, ``[coupling]`` by :class:`ipc.schedule.Schedule`,
   ``[mesh]``, ``[mech]``, ``[flow]`` by each package's ``validate_case``;
2. build or reuse the mesh (``mesh_gen.cache.mesh_for_case``, cached by content hash);
3. make a private FIFO directory (0700, FIFOs 0600) and claim ``DIR``
   (a lock file naming our pid; a lock left by a dead run is taken over);
4. launch ``python -m mech_solver CASE --mesh MESH --out DIR --coupled FIFO_DIR``
   and the same for ``flow_solver`` as real subprocesses, each in its own
   session, dying with us (``PR_SET_PDEATHSIG``), their output going to
   ``DIR/mech.log`` and ``DIR/flow.log``;
5. show one progress line for both (coupling step, times, ETA) from the
   children's ``@progress`` / ``@event`` lines (:mod:`ipc.progress`);
6. if one child fails, stop the other (SIGTERM, then SIGKILL after a grace
   period) and exit non-zero naming the one that failed and its last error
   lines; on Ctrl-C (SIGINT/SIGTERM to us) stop both cleanly;
7. in every case remove the FIFOs and write ``DIR/summary.json`` (mesh hash,
   package version, git commit, counts, wall times, exit codes, the share of
   each process's wall time spent waiting at sync points).

Exit codes: 0 ok; :data:`ipc.errors.EXIT_CASE` for a bad case; the failing
child's own code (4 handshake, 5 lost peer, 6 protocol, 7 timeout, 1 solver
error) when it exited with one, :data:`ipc.errors.EXIT_CHILD_FAILED` when it
was killed by a signal; 130 on interrupt.
"""

from __future__ import annotations

import difflib
import importlib
import json
import logging
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from ipc import progress as _progress
from ipc.channel import make_fifo_dir, remove_fifo_dir
from ipc.errors import (
    EXIT_CASE,
    EXIT_FAILED,
    EXIT_INTERRUPT,
    EXIT_NAMES,
    EXIT_OK,
)
from ipc.schedule import Schedule
from ipc.version import git_commit, package_version
from mldpm_case import ORDER, Case, CaseConfig, CaseError, read_config, registered
from mldpm_case.config import read_common

from . import post as _post
from .supervisor import (
    FIFO_PREFIX,
    Child,
    Interrupt,
    claim_out_dir,
    clean_stale_fifo_dirs,
    watch,
    write_atomic,
)

_log = logging.getLogger(__name__)


ROLES = ("mech", "flow")
DEFAULT_MODULES = {"mech": "mech_solver", "flow": "flow_solver"}
_REPO = Path(__file__).resolve().parent.parent


# ---------------------------------------------------------------------- validation
@dataclass
class Plan:
    """Everything decided before launching."""

    #: the case, read and checked (the typed configuration)
    case: CaseConfig
    mode: str
    schedule: Schedule
    modules: dict
    name: str
    notes: list = field(default_factory=list)
    #: MPI ranks of the mechanics (``--mech-ranks``, else ``[parallel] mech_ranks``; 1: serial)
    mech_ranks: int = 1
    #: their particle partitioner (``[parallel] partition``)
    partition: str = "metis"


def read_case_section(case: Case | CaseConfig) -> tuple[str, str]:
    """``[case]``: name and mode."""
    common = case if isinstance(case, CaseConfig) else read_common(case)
    if isinstance(common, CaseConfig):
        return common.name, common.mode
    return common["name"], common["mode"]


def _launch_module(name: str) -> None:
    """Import a non-default solver module named on the command line (a test double), so
    that the section reader it registers, if any, takes part in the validation."""
    if name not in DEFAULT_MODULES.values():
        importlib.import_module(name)


def validate(case: Case | CaseConfig, modules: dict, mech_ranks: int | None = None) -> Plan:
    """Validate every section of the case; raise CaseError before any work.

    Each section is read by the reader its package registered (imported above:
    ``mesh_gen.params``, ``mech_solver.settings``, ``mech_solver.parallel.settings``,
    ``flow_solver.case``, ``ipc.schedule``, ``coupler_cli.post``); a role launched
    with another module (``--mech-module``) leaves its section to that module.
    ``mech_ranks`` (``--mech-ranks``) overrides ``[parallel] mech_ranks``."""
    # the section readers register themselves on import (plain imports, no probing)
    import flow_solver.case  # noqa: F401
    import mech_solver.parallel.settings as par
    import mech_solver.settings  # noqa: F401
    import mesh_gen.params  # noqa: F401

    doc = case if isinstance(case, Case) else Case.from_text(case.text, case.path)
    common = read_common(doc)
    mode = common["mode"]
    roles = ROLES if mode == "two-way" else (mode,)
    for role in ROLES:
        _launch_module(modules[role])
    ours = [r for r in ROLES if modules[r] == DEFAULT_MODULES[r] and (r in roles or doc.has(r))]
    sections = (
        "coupling",
        "sweep",
        "mesh",
        *ours,
        "post",
        "parallel",
        *(n for n in registered() if n not in ORDER),
    )
    if not doc.has("mesh") and any(modules[r] == DEFAULT_MODULES[r] for r in roles):
        raise CaseError(
            f"{doc.path}: missing section [mesh]; the solvers need a mesh: add "
            "[mesh] (geometry = ... or deck = ...; see docs/case-mesh.md)"
        )
    for role in ours:
        if role in roles and not doc.has(role):
            raise CaseError(
                f"{doc.path}: missing section [{role}]; add it (see docs/case-format.md)"
            )
    cfg = read_config(doc, sections)
    if cfg.coupling is None:
        raise CaseError(f"{doc.path}: missing section [coupling]; add it (see docs/case-format.md)")
    ranks, partition = _mech_ranks(cfg, doc.path, mode, modules, mech_ranks, par)
    return Plan(cfg, mode, cfg.coupling, modules, cfg.name, [], ranks, partition)


def _mech_ranks(
    cfg: CaseConfig, path: str, mode: str, modules: dict, option: int | None, par
) -> tuple[int, str]:
    """(ranks, partitioner) of the mechanics: ``--mech-ranks``, else ``[parallel]``, else 1;
    more than one must be runnable (a mechanics role, the real solver, mpi4py here)."""
    sec = cfg.parallel or par.ParallelSettings()
    where = "--mech-ranks" if option is not None else f"{path}: [parallel] mech_ranks"
    ranks = sec.mech_ranks if option is None else int(option)
    if not 1 <= ranks <= par.MAX_RANKS:
        raise CaseError(f"{where} = {ranks}: must be in 1..{par.MAX_RANKS}")
    if ranks > 1:
        if mode == "flow":
            raise CaseError(
                f'{where} = {ranks}: [case] mode = "flow" runs no mechanics; '
                "remove it or run a two-way or mech case"
            )
        if modules["mech"] != DEFAULT_MODULES["mech"]:
            raise CaseError(
                f"{where} = {ranks}: the mechanics module {modules['mech']!r} "
                "runs on one process only; drop --mech-module or use one rank"
            )
        par.check_available(ranks, sec.partition, where)
    return ranks, sec.partition


#: measured on the shipped prisms: tets per node (4.8), facets per tet (12), the explicit
#: step as a fraction of d_min / c_p (0.85-1.03 with the default safety factor 0.8), and
#: the facet loop's throughput with 2 threads [facet updates / s] (benchmarks/mech_kernel.py)
_TETS_PER_NODE, _FACETS_PER_TET, _DT_PER_DMIN_OVER_CP, _FACET_RATE = 4.8, 12, 0.9, 3.0e7
#: passes per window of the implicit scheme on the shipped Terzaghi cases (2.5)
_IMPLICIT_PASSES = 2.5


def check_plan(plan: Plan) -> list[str]:
    """``mldpm-run --check``: what a run would do and roughly cost (nothing is run)."""
    from mesh_gen.params import (
        MESH_BYTES_PER_NODE,
        RUN_MEMORY_FACTOR,
        MeshParams,
        estimated_nodes,
        machine_memory,
    )

    case, sched = plan.case, plan.schedule
    lines = [f"case {plan.name!r}: {plan.mode}; {sched.describe()}"]
    if not case.has("mesh"):
        return lines
    params = case.mesh
    if not isinstance(params, MeshParams):
        lines.append("mesh: from the deck (sizes as the deck's)")
        return lines
    nodes = estimated_nodes(params)
    tets = _TETS_PER_NODE * nodes
    facets = _FACETS_PER_TET * tets
    need = nodes * MESH_BYTES_PER_NODE * RUN_MEMORY_FACTOR
    have = machine_memory()
    lines.append(
        f"mesh (estimate, +-20 %): about {nodes:.3g} particles, {tets:.3g} tets, "
        f"{facets:.3g} facets; memory about {need / 1e9:.2g} GB of "
        f"{have / 1e9:.3g} GB"
    )
    if plan.mode in ("two-way", "mech") and case.has("mech"):
        ms = case.mech
        mat = ms.material
        c_p = (mat.E0 * max(1.0, mat.k_d, mat.H_c0, mat.H_c1) / mat.rho_s) ** 0.5
        dt = (
            ms.time.dt
            or (ms.time.safety_factor / 0.8)
            * _DT_PER_DMIN_OVER_CP
            * params.d_min
            * ms.time.mass_scale**0.5
            / c_p
        )
        steps = sched.t_sim / dt
        passes = _IMPLICIT_PASSES if sched.scheme == "implicit" else 1.0
        wall = steps * facets * passes / _FACET_RATE
        lines.append(
            f"mechanics (estimate, +-50 %): dt about {dt:.3g} s, {steps:.3g} explicit "
            f"steps{f' x {passes:g} passes per window' if passes > 1 else ''}, "
            f"about {wall:.3g} s of facet loop at {_FACET_RATE:.2g} facet updates/s"
        )
    return lines


# ---------------------------------------------------------------------- mesh
def _mesh(case: CaseConfig, out: Path) -> tuple[Path | None, str, dict]:
    """(mesh path, mesh hash, counts); (None, "", {}) when the case has no [mesh]."""
    if not case.has("mesh"):
        return None, "", {}
    from mesh_gen.cache import mesh_for_case

    mesh, path = mesh_for_case(case)
    counts = dict(getattr(mesh, "counts", {}) or {})
    return Path(path), str(getattr(mesh, "fingerprint", "")), counts


# ---------------------------------------------------------------------- one run
def _child_command(
    plan: Plan,
    role: str,
    case_file: Path,
    out: Path,
    mesh_path: Path | None,
    fifo_dir: Path | None,
    resume_from: int | None,
) -> list[str]:
    """argv of one solver: ``python -m MODULE CASE --out ... [--mesh] [--coupled]
    [--resume-from]``; the mechanics on N > 1 ranks under ``mpiexec -n N``."""
    if role == "mech" and plan.mech_ranks > 1:
        from mech_solver.parallel.cli import mpiexec_command

        return mpiexec_command(
            plan.mech_ranks,
            str(case_file),
            mesh=str(mesh_path) if mesh_path else None,
            out=str(out),
            method=plan.partition,
            coupled=str(fifo_dir) if fifo_dir else None,
            resume_from=resume_from,
        )
    cmd = [sys.executable, "-m", plan.modules[role], str(case_file), "--out", str(out)]
    if mesh_path:
        cmd += ["--mesh", str(mesh_path)]
    if fifo_dir:
        cmd += ["--coupled", str(fifo_dir)]
    if resume_from is not None:
        cmd += ["--resume-from", str(resume_from)]
    return cmd


def resume_point(case: CaseConfig, out: Path) -> int:
    """The sync point ``mldpm-run --resume`` restarts ``out`` from; CaseError if it cannot.

    The run folder's ``case.toml`` must be the case given now, line for line (a
    changed case is refused with the changed lines), and both solvers must have a
    complete checkpoint of one sync point (:func:`ipc.checkpoint.latest_common`)."""
    from ipc import checkpoint

    old_file = out / "case.toml"
    if not old_file.exists():
        raise CaseError(
            f"--resume {out}: no case.toml there, so it is not a run folder of "
            "mldpm-run; give the folder the run wrote"
        )
    old = old_file.read_text()
    new = case.text
    if old != new:
        diff = [
            ln
            for ln in difflib.unified_diff(
                old.splitlines(), new.splitlines(), "checkpointed", "now", n=0, lineterm=""
            )
            if ln[:1] in "+-" and ln[:3] not in ("---", "+++")
        ]
        raise CaseError(
            f"--resume {out}: the case changed since the checkpoint, refusing to "
            "resume (run it into a new --out folder instead); changed lines:\n  "
            + "\n  ".join(diff[:20])
        )
    k = checkpoint.latest_common(out / "checkpoint")
    if k is None:
        raise CaseError(
            f"--resume {out}: no complete checkpoint of both solvers in "
            f"{out / 'checkpoint'}; a run writes them with [coupling] "
            "checkpoint_every = N"
        )
    return k


def run_case(
    case: Case | CaseConfig,
    out: Path,
    modules: dict | None = None,
    extra_pythonpath=(),
    display_stream=None,
    resume: bool = False,
    mech_ranks: int | None = None,
) -> int:
    """Run one (already loaded) case into ``out``; return the exit code.

    With ``resume`` continue the run in ``out`` from its last common checkpoint; with
    ``mech_ranks`` (``--mech-ranks``) run the mechanics on that many MPI ranks."""
    modules = {**DEFAULT_MODULES, **(modules or {})}
    t0 = time.monotonic()
    try:
        plan = validate(case, modules, mech_ranks)
        case = plan.case
    except CaseError as exc:
        _log.error(f"error: {exc}")
        return EXIT_CASE
    for note in plan.notes:
        _log.warning(f"note: {note}")
    out = Path(out)
    try:
        lock = claim_out_dir(out)
    except CaseError as exc:
        _log.error(f"error: {exc}")
        return EXIT_CASE
    except OSError as exc:  # a full disk, a folder we may not write
        _log.error(f"error: {out}: cannot make or lock the results folder: {exc.strerror or exc}")
        return EXIT_FAILED
    summary: dict = {
        "case": plan.name,
        "case_path": case.path,
        "mode": plan.mode,
        "scheme": plan.schedule.scheme,
        "n_sync": plan.schedule.n_steps,
        "t_sim": plan.schedule.t_sim,
        "k_time": plan.schedule.k_time,
        "mech_ranks": plan.mech_ranks,
        "package_version": package_version(),
        "git_commit": git_commit(),
        "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }
    fifo_dir: Path | None = None
    children: list[Child] = []
    # not "ok" until the watch says so: any way out before it is a failure in the summary
    code = EXIT_FAILED
    resume_from = None
    try:
        if resume:
            resume_from = resume_point(case, out)
            summary["resumed_from"] = resume_from
            _log.info(
                f"mldpm-run: resuming {out} from the checkpoint of sync point {resume_from} "
                f"(t = {plan.schedule.time(resume_from):g} s)"
            )
        (out / "case.toml").write_text(case.text)
        clean_stale_fifo_dirs()
        _log.info(
            f"mldpm-run: case {plan.name!r} ({plan.mode}); {plan.schedule.describe()}"
            + (
                f"; mechanics on {plan.mech_ranks} MPI ranks ({plan.partition})"
                if plan.mech_ranks > 1
                else ""
            )
        )
        mesh_path, mesh_hash, counts = _mesh(case, out)
        summary.update(
            mesh_path=str(mesh_path) if mesh_path else None, mesh_hash=mesh_hash, counts=counts
        )
        if mesh_path:
            _log.info(f"mesh: {mesh_path} (hash {mesh_hash[:16]}), counts {counts}")
        roles = ROLES if plan.mode == "two-way" else (plan.mode,)
        if plan.mode == "two-way":
            fifo_dir = make_fifo_dir(prefix=FIFO_PREFIX)
            (fifo_dir / "owner.pid").write_text(str(os.getpid()))
        env = dict(os.environ)
        pp = [str(_REPO), *map(str, extra_pythonpath)]
        if env.get("PYTHONPATH"):
            pp.append(env["PYTHONPATH"])
        env.update(
            PYTHONPATH=os.pathsep.join(pp),
            PYTHONUNBUFFERED="1",
            OPENBLAS_NUM_THREADS="1",
            MLDPM_PARENT_PID=str(os.getpid()),
        )
        env[_progress.ENV] = "json"
        case_file = Path(case.path).resolve() if case.path != "<string>" else out / "case.toml"
        with Interrupt() as intr:
            for role in roles:
                cmd = _child_command(plan, role, case_file, out, mesh_path, fifo_dir, resume_from)
                children.append(Child(role, cmd, env, out / f"{role}.log"))
            code = watch(children, plan, intr, display_stream)
    except CaseError as exc:  # found while meshing
        code, summary["error"] = EXIT_CASE, str(exc)
    except MemoryError:
        summary["error"] = (
            "out of memory before the solvers started (while meshing); lower "
            "[mesh] size or raise [mesh.aggregates] d_min"
        )
    except OSError as exc:  # a full disk, a folder we may not write
        summary["error"] = f"{exc.strerror or exc} ({exc.filename or out})"
    except KeyboardInterrupt:
        code, summary["error"] = EXIT_INTERRUPT, "interrupted before the solvers started"
    except BaseException as exc:  # a bug: the summary says so, the traceback follows
        summary["error"] = f"{type(exc).__name__}: {exc}"
        raise
    finally:
        if summary.get("error"):
            _log.error(f"error: {summary['error']}")
        for c in children:
            c.close()
        if fifo_dir is not None:
            remove_fifo_dir(fifo_dir, also=("owner.pid",))
        summary["exit_code"] = code
        summary["status"] = EXIT_NAMES.get(code, "error")
        summary["wall"] = time.monotonic() - t0
        summary["processes"] = {
            c.role: {
                "exit_code": c.proc.returncode,
                "pid": c.proc.pid,
                "wall": c.wall,
                "loop_wall": c.summary.get("wall"),
                "wait": c.summary.get("wait"),
                "wait_share": c.summary.get("wait_share"),
                "steps": c.summary.get("steps"),
                "bytes_sent": c.summary.get("bytes_sent"),
                "coupling": c.summary.get("coupling"),
                "checkpoints": c.summary.get("checkpoints"),
                "log": str(c.log_path.name),
                "command": c.cmd,
            }
            for c in children
        }
        # share of each coupling loop's wall time spent blocked at sync points
        summary["wait_share"] = {
            c.role: c.summary.get("wait_share")
            for c in children
            if c.summary.get("wait_share") is not None
        }
        try:
            write_atomic(out / "summary.json", json.dumps(summary, indent=2, default=str) + "\n")
        except OSError as exc:  # a full disk: say so; a previous summary stays whole
            _log.error(f"error: cannot write {out / 'summary.json'}: {exc.strerror or exc}")
        lock.unlink(missing_ok=True)
    shares = [
        f"{c.role} {100 * c.summary['wait_share']:.1f}% "
        f"({c.summary.get('wait', 0.0):.2f} of {c.summary.get('wall', 0.0):.2f} s)"
        for c in children
        if c.summary.get("wait_share") is not None
    ]
    if shares and plan.mode == "two-way":
        _log.info("time waiting at sync points: " + ", ".join(shares))
    if code == EXIT_OK and case.has("post"):
        try:
            for p in _post.run(case, out):
                _log.info(f"post: {p}")
        except Exception as exc:  # a failed plot must not hide a finished run
            _log.info(
                f"post: failed ({type(exc).__name__}: {exc}); the run's results are intact; "
                f"retry with: mldpm-post {out}"
            )
    _log.info(
        f"mldpm-run: {summary['status']} (exit {code}) in {summary['wall']:.1f} s; results in {out}"
    )
    return code
