"""What code a process runs: package version, git commit (``-dirty`` for local changes),
and a digest of the solvers' sources, compared at the init sync point.

One place for these (the solvers' results writers and ``mldpm-run`` record them;
:mod:`ipc.runner` compares ``package_version`` and ``source_digest`` in the handshake,
so a copy of the code with a changed constant cannot couple with the original).
"""

from __future__ import annotations

import functools
import hashlib
import subprocess
from pathlib import Path

_REPO = Path(__file__).resolve().parent.parent
#: the packages whose sources make up a coupled run
PACKAGES = ("ipc", "mech_solver", "flow_solver", "mesh_gen")


@functools.lru_cache(maxsize=1)
def package_version() -> str:
    """The installed distribution's version, else pyproject's, else "unknown"."""
    try:
        from importlib.metadata import version

        return version("mldpm")
    except Exception:  # noqa: BLE001 - not installed: fall back to the source tree
        try:
            import tomllib

            return tomllib.loads((_REPO / "pyproject.toml").read_text())["project"]["version"]
        except Exception:  # noqa: BLE001
            return "unknown"


@functools.lru_cache(maxsize=1)
def git_commit() -> str:
    """HEAD of the source checkout, with ``-dirty`` when tracked files changed; "" outside git."""
    try:
        rev = subprocess.run(
            ["git", "-C", str(_REPO), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=5,
        )
        if rev.returncode != 0:
            return ""
        dirty = subprocess.run(
            ["git", "-C", str(_REPO), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=5,
        )
        return rev.stdout.strip() + ("-dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return ""


def source_digest(root: Path | None = None) -> str:
    """sha256 over the path and bytes of every ``.py`` file of :data:`PACKAGES` under
    ``root`` (default: this process's own sources, computed once)."""
    return _own_digest() if root is None else _digest(Path(root))


@functools.lru_cache(maxsize=1)
def _own_digest() -> str:
    return _digest(_REPO)


def _digest(root: Path) -> str:
    h = hashlib.sha256()
    for pkg in PACKAGES:
        for path in sorted((Path(root) / pkg).rglob("*.py")):
            h.update(str(path.relative_to(root)).encode())
            h.update(b"\0")
            h.update(path.read_bytes())
    return h.hexdigest()
