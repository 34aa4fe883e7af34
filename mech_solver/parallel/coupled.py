"""The distributed mechanics as one participant of a coupled run: rank 0 on the FIFOs.

``ipc.runner.run_coupled`` drives one solver object through the contract
(initialize, advance_to, fields_out, fields_in, write_output, finalize). On
rank 0 it drives a :class:`Leader`, which broadcasts every method call and
attribute assignment to the other ranks before making it; the other ranks
:func:`follow`, repeating each call on their own :class:`DistributedMechSolver`.
So the coupling code, its handshake and its schemes run unchanged on rank 0,
and every collective of the solver (the halo, the reductions, the gathers of
``fields_out``, the pressures of ``fields_in``, which arrive on every rank as
the call's argument) is entered by all ranks in the same order. The flow
peer sees one mechanics process with the serial solver's messages.

An exception on a follower aborts the job after a grace of
:data:`FOLLOWER_GRACE` seconds, so that rank 0, which meets the same error in
a collective failure, can first tell the flow peer (its abort message); an
error on rank 0 aborts the job after ``run_coupled`` has sent that message.
"""

from __future__ import annotations

import logging
import signal
import time

#: seconds a failed follower waits for rank 0 to report the error before aborting
FOLLOWER_GRACE = 5.0
_log = logging.getLogger(__name__)


class Leader:
    """Rank 0's stand-in for the solver (see the module doc)."""

    def __init__(self, solver, comm):
        object.__setattr__(self, "_solver", solver)
        object.__setattr__(self, "_comm", comm)

    def __getattr__(self, name):
        attr = getattr(self._solver, name)
        if not callable(attr) or name.startswith("__"):
            return attr
        comm = self._comm

        def call(*args, **kwargs):
            comm.bcast(("call", name, args, kwargs), root=0)
            return attr(*args, **kwargs)

        return call

    def __setattr__(self, name, value):
        self._comm.bcast(("set", name, value, None), root=0)
        setattr(self._solver, name, value)

    def end(self) -> None:
        """Release the followers (the run is over)."""
        self._comm.bcast(("end", None, None, None), root=0)


def follow(solver, comm) -> None:
    """Ranks > 0: repeat rank 0's calls on ``solver`` until it ends the run."""
    from ipc.errors import exit_code_for

    while True:
        kind, name, args, kwargs = comm.bcast(None, root=0)
        if kind == "end":
            return
        try:
            if kind == "set":
                setattr(solver, name, args)
            else:
                getattr(solver, name)(*args, **kwargs)
        except BaseException as exc:
            _log.error(f"[mech rank {comm.Get_rank()}/{comm.Get_size()}] error in {name}: {exc}")
            time.sleep(FOLLOWER_GRACE)
            comm.Abort(exit_code_for(exc) or 1)


def run_coupled_ranks(solver, schedule, fifo_dir, comm, resume_from: int | None = None):
    """The coupled run of a :class:`DistributedMechSolver` on every rank of ``comm``.

    Returns ``ipc.runner.run_coupled``'s result on rank 0, None elsewhere.
    """
    from pathlib import Path

    from ipc.runner import run_coupled

    if comm.Get_rank() != 0:
        if schedule.checkpoint_every:
            # mpiexec forwards mldpm-run's SIGTERM to every rank: rank 0 ends the window,
            # checkpoints it (ipc.runner's deferred stop) and then ends the job, so the
            # other ranks must not die first (the checkpoint's gather needs them)
            signal.signal(signal.SIGTERM, signal.SIG_IGN)
        follow(solver, comm)
        return None
    leader = Leader(solver, comm)
    result = run_coupled(leader, schedule, Path(fifo_dir), "mech", resume_from=resume_from)
    leader.end()
    return result
