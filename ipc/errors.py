"""Errors of the coupling layer and the process exit codes they map to.

Every failure a coupled run can meet has its own exception class and its own
exit code, so that a script (or ``mldpm-run``) can tell a handshake mismatch
from a dead peer, a garbled frame, a timeout or a Ctrl-C without parsing text.

===================  ====  ==============================================
constant             code  meaning
===================  ====  ==============================================
``EXIT_OK``             0  the run completed
``EXIT_FAILED``         1  the solver itself failed (any other exception)
``EXIT_CASE``           3  the case file is invalid (:class:`mldpm_case.CaseError`)
``EXIT_HANDSHAKE``      4  init sync: the two sides disagree (mesh, counts, ...)
``EXIT_LOST_PEER``      5  the peer died (EOF / EPIPE on the FIFO)
``EXIT_PROTOCOL``       6  malformed / oversized frame, wrong version, wrong step
``EXIT_TIMEOUT``        7  the peer never started or fell silent (no heartbeat)
``EXIT_PEER_ABORT``     8  the peer sent an abort message carrying its error
``EXIT_CHILD_FAILED``   9  ``mldpm-run``: a child process failed
``EXIT_INTERRUPT``    130  SIGINT / SIGTERM (128 + SIGINT, shell convention)
===================  ====  ==============================================

(2 is left to click's usage errors.)
"""

from __future__ import annotations

from mldpm_case import CaseError

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_CASE = 3
EXIT_HANDSHAKE = 4
EXIT_LOST_PEER = 5
EXIT_PROTOCOL = 6
EXIT_TIMEOUT = 7
EXIT_PEER_ABORT = 8
EXIT_CHILD_FAILED = 9
EXIT_INTERRUPT = 130

EXIT_NAMES = {
    EXIT_OK: "ok",
    EXIT_FAILED: "solver failure",
    EXIT_CASE: "invalid case",
    EXIT_HANDSHAKE: "handshake mismatch",
    EXIT_LOST_PEER: "lost peer",
    EXIT_PROTOCOL: "protocol error",
    EXIT_TIMEOUT: "timeout",
    EXIT_PEER_ABORT: "peer aborted",
    EXIT_CHILD_FAILED: "child process failed",
    EXIT_INTERRUPT: "interrupted",
}


class IpcError(RuntimeError):
    """Base of all coupling errors; ``exit_code`` is the process exit code."""

    exit_code = EXIT_FAILED


class HandshakeMismatch(IpcError):
    """The init sync point found a difference between the two sides."""

    exit_code = EXIT_HANDSHAKE


class LostPeer(IpcError):
    """The peer process is gone (EOF on its FIFO, EPIPE when writing)."""

    exit_code = EXIT_LOST_PEER


class ProtocolError(IpcError):
    """A frame or message that breaks the protocol (message says expected vs got)."""

    exit_code = EXIT_PROTOCOL


class IpcTimeout(IpcError):
    """A deadline passed: the peer never opened its end, or fell silent."""

    exit_code = EXIT_TIMEOUT


class PeerAborted(IpcError):
    """The peer sent an abort message; ``str(exc)`` carries its error text."""

    exit_code = EXIT_PEER_ABORT


class Interrupted(IpcError):
    """SIGINT or SIGTERM arrived."""

    exit_code = EXIT_INTERRUPT


def exit_code_for(exc: BaseException) -> int:
    """The process exit code for an exception that ended a run."""
    if isinstance(exc, IpcError):
        return exc.exit_code
    if isinstance(exc, KeyboardInterrupt):
        return EXIT_INTERRUPT
    if isinstance(exc, CaseError):
        return EXIT_CASE
    if isinstance(exc, SystemExit):
        return exc.code if isinstance(exc.code, int) else EXIT_FAILED
    return EXIT_FAILED
