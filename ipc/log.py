"""Messages for the user, through the standard :mod:`logging` module.

Each module that talks to the user has its logger, ``_log = logging.getLogger(__name__)``,
so its messages go to its package's logger (``mech_solver``, ``flow_solver``, ``ipc``,
``coupler_cli``, ``mesh_gen``, ``mldpm_case``). A library stays silent below warnings
until a command sets the one handler up: each command's entry point calls :func:`setup`
(``mldpm-mech`` and ``mldpm-flow`` through :func:`ipc.runner.main_guard`), which
writes each message alone (no level, no time: the lines the tests and docs quote) as one
line on the current ``sys.stderr``, flushed; a closed pipe is ignored (the reader went
away). To hear a library call from Python: ``ipc.log.setup()``.
"""

from __future__ import annotations

import logging
import sys

#: the project's packages, each with one logger that carries the handler
PACKAGES = ("mech_solver", "flow_solver", "ipc", "coupler_cli", "mesh_gen", "mldpm_case")


class StderrHandler(logging.Handler):
    """The message as one line on the ``sys.stderr`` of the moment (so a test's capture,
    or a redirected stream, sees it), flushed at once; a closed stream is ignored."""

    def emit(self, record: logging.LogRecord) -> None:
        try:
            stream = sys.stderr
            stream.write(self.format(record) + "\n")
            stream.flush()
        except (BrokenPipeError, ValueError):  # the reader went away, or stderr is closed
            pass
        except Exception:  # noqa: BLE001 - logging's own report of a failed record
            self.handleError(record)


_HANDLER = StderrHandler()
_HANDLER.setFormatter(logging.Formatter("%(message)s"))


def setup(level: int = logging.INFO) -> logging.Handler:
    """Set the command's handler on every package logger, showing ``level`` and above.

    Idempotent: a second call (a command run twice in one process, as tests do) changes
    the level only. Returns the handler."""
    for name in PACKAGES:
        logger = logging.getLogger(name)
        logger.setLevel(level)
        if _HANDLER not in logger.handlers:
            logger.addHandler(_HANDLER)
    return _HANDLER


def is_setup() -> bool:
    """Whether :func:`setup` has run in this process."""
    return _HANDLER in logging.getLogger(PACKAGES[0]).handlers
