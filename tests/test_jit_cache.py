"""The stale-cache guard of the numba kernels (ipc.jit.refresh_stale_caches).

numba re-validates a cached kernel only against the file that defines it, so a
facet loop that inlined the law of a subpackage (``mech_solver/law/``) would
keep running the old law after an edit there. The guard hashes every source
below the package and, when the hash changes, must drop the cache index files
of every ``__pycache__`` below it -- subpackages included (the bug this test
pins: only the top folder's were dropped). Checked on a throw-away package
tree, and on the flags every solver module reads.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from ipc import jit
from ipc.jit import refresh_stale_caches


def _package(root: Path) -> dict[str, Path]:
    (root / "law" / "__pycache__").mkdir(parents=True)
    (root / "__pycache__").mkdir()
    (root / "__init__.py").write_text("")
    (root / "loop.py").write_text("def loop(): pass\n")
    (root / "law" / "__init__.py").write_text("")
    (root / "law" / "kernel.py").write_text("def law(): return 1\n")
    return {
        "top": root / "__pycache__" / "loop.loop-1.py311.nbi",
        "sub": root / "law" / "__pycache__" / "kernel.law-1.py311.nbi",
        "data": root / "law" / "__pycache__" / "kernel.law-1.py311.1.nbc",
    }


def _touch(files):
    for f in files.values():
        f.write_bytes(b"x")


def test_an_edit_in_a_subpackage_drops_every_cache_index(tmp_path, monkeypatch):
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    files = _package(tmp_path / "pkg")
    _touch(files)
    assert refresh_stale_caches(tmp_path / "pkg")  # no stamp yet: drop once
    assert not files["top"].exists() and not files["sub"].exists()
    assert files["data"].exists()  # only the index goes
    _touch(files)
    assert not refresh_stale_caches(tmp_path / "pkg")  # unchanged sources: keep
    assert files["top"].exists() and files["sub"].exists()
    (tmp_path / "pkg" / "law" / "kernel.py").write_text("def law(): return 2\n")
    assert refresh_stale_caches(tmp_path / "pkg")
    assert not files["top"].exists() and not files["sub"].exists()
    _touch(files)
    (tmp_path / "pkg" / "law" / "extra.py").write_text("")  # a new source counts too
    assert refresh_stale_caches(tmp_path / "pkg")
    assert not files["sub"].exists()


def test_a_custom_cache_dir_is_left_alone(tmp_path, monkeypatch):
    files = _package(tmp_path / "pkg")
    _touch(files)
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "elsewhere"))
    assert not refresh_stale_caches(tmp_path / "pkg")
    assert files["top"].exists() and files["sub"].exists()


@pytest.mark.parametrize("module", ["mech_solver.config", "flow_solver.config"])
def test_solver_flags_come_from_the_one_module(module):
    import importlib

    cfg = importlib.import_module(module)
    names = {
        "mech_solver.config": ("NJIT_PARALLEL", "NJIT_SERIAL", "LAW_NJIT"),
        "flow_solver.config": ("NJIT",),
    }[module]
    for name in names:
        assert getattr(cfg, name) in (
            jit.MECH_NJIT_PARALLEL,
            jit.MECH_NJIT_SERIAL,
            jit.LAW_NJIT,
            jit.FLOW_NJIT,
        )
        assert getattr(cfg, name)["cache"] is True
    assert jit.LAW_NJIT.get("fastmath", False) is False  # the law is never fastmath
