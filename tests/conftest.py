"""Shared test set-up: the messages' handler of every command (:func:`ipc.log.setup`).

Tests call command bodies (``run_case``, ``mesh_for_case``, the solver CLIs' ``run``)
in this process and read what the user would see on stderr (``capsys``/``capfd``); the
commands set the handler up in their entry points, so each test starts as they do.
"""

import pytest

from ipc import log


@pytest.fixture(autouse=True)
def _command_messages():
    log.setup()
    yield
