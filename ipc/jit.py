"""The numba flags of every kernel of the project, in one place, and the stale-cache guard.

Both solvers compile their hot loops with numba; the flags are chosen here and
nowhere else (``mech_solver.config`` and ``flow_solver.config`` only re-export
them under the names their modules import):

* ``cache`` -- always on: compiled kernels are kept in ``__pycache__`` beside
  the sources, so a second run (and each process of a coupled run) starts
  without recompiling. numba notices an edit of the file that defines a kernel,
  not of a function it calls from another file (the facet loop inlines the law
  of ``mech_solver/law/``, the flow assembly the terms of
  ``flow_solver/terms/``): :func:`refresh_stale_caches` drops a package's
  caches when any of its sources changed.
* ``parallel`` -- the mechanics' facet and particle loops use ``prange``
  (threads: ``numba.set_num_threads`` / ``NUMBA_NUM_THREADS``);
  ``MLDPM_MECH_PARALLEL=0`` compiles them serial (debugging, coverage with
  ``NUMBA_DISABLE_JIT=1``). The flow element loop scatters into shared node
  rows and stays serial (it costs a few ms per 100k elements, far less than
  the linear solve).
* ``fastmath`` -- off: the facet law branches on exact zeros and is compared
  with its plain-Python twin to round-off, the cubic law branches on exact
  zero openings and the flow mass balance is checked to round-off.
  ``MLDPM_MECH_FASTMATH=1`` / ``MLDPM_FLOW_FASTMATH=1`` turn it on for the
  mechanics' step kernels / the flow kernels (never for the facet law).
* ``error_model="numpy"`` (the facet law) -- a division by zero gives inf/nan
  instead of raising, which removes a hidden branch per division; every
  division of the law is guarded by construction.

The environment is read once, at import.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path
from typing import Any


def _env_flag(name: str, default: bool) -> bool:
    value = os.environ.get(name)
    if value is None:
        return default
    return value.strip().lower() not in ("0", "false", "no", "off", "")


#: the mechanics' loops use prange (MLDPM_MECH_PARALLEL)
MECH_PARALLEL: bool = _env_flag("MLDPM_MECH_PARALLEL", True)
#: non-IEEE reordering in the mechanics' step kernels (MLDPM_MECH_FASTMATH)
MECH_FASTMATH: bool = _env_flag("MLDPM_MECH_FASTMATH", False)
#: non-IEEE reordering in the flow kernels (MLDPM_FLOW_FASTMATH)
FLOW_FASTMATH: bool = _env_flag("MLDPM_FLOW_FASTMATH", False)
#: keep compiled kernels on disk
CACHE: bool = True

#: mechanics kernels with a prange loop
MECH_NJIT_PARALLEL: dict[str, Any] = dict(
    parallel=MECH_PARALLEL, fastmath=MECH_FASTMATH, cache=CACHE
)
#: mechanics kernels without one (particle passes, constraints, inlined helpers)
MECH_NJIT_SERIAL: dict[str, Any] = dict(parallel=False, fastmath=MECH_FASTMATH, cache=CACHE)
#: the facet law's kernels (IEEE arithmetic, no Python error checks)
LAW_NJIT: dict[str, Any] = dict(cache=CACHE, error_model="numpy", nogil=True)
#: every function of the facet law: the same, inlined into the facet loops (numba IR)
LAW_NJIT_INLINE: dict[str, Any] = dict(LAW_NJIT, inline="always")
#: the law over flat arrays with prange (``mech_solver.law.update_facets``)
LAW_NJIT_PARALLEL: dict[str, Any] = dict(LAW_NJIT, parallel=MECH_PARALLEL)
#: flow kernels (serial)
FLOW_NJIT: dict[str, Any] = dict(fastmath=FLOW_FASTMATH, cache=CACHE)


def refresh_stale_caches(package_dir: str | Path) -> bool:
    """Drop a package's cached kernels when any of its sources changed; True if dropped.

    The sha256 of every ``*.py`` below ``package_dir`` (path and bytes, sorted),
    of this module and of the flags in force (``MLDPM_*`` switches) is kept in ``package_dir/__pycache__/sources.sha256``. When it differs, the
    cache index files (``*.nbi``) of every ``__pycache__`` below ``package_dir``
    -- the top folder and every subpackage -- are removed, so numba recompiles
    each kernel once and cannot run one that inlined an old version of a
    function from another file. Only numba's default cache location is
    handled: with ``NUMBA_CACHE_DIR`` set nothing is done (False). A read-only
    install, where numba cannot cache either, also gives False.
    """
    if os.environ.get("NUMBA_CACHE_DIR"):
        return False
    here = Path(package_dir).resolve()
    sources = sorted(here.rglob("*.py"))
    h = hashlib.sha256()
    for p in sources:
        h.update(str(p.relative_to(here)).encode())
        h.update(b"\0")
        h.update(p.read_bytes())
    # this module and the flags in force (the environment switches) count too
    h.update(Path(__file__).read_bytes())
    h.update(repr((MECH_NJIT_PARALLEL, MECH_NJIT_SERIAL, LAW_NJIT, FLOW_NJIT)).encode())
    digest = h.hexdigest()
    stamp = here / "__pycache__" / "sources.sha256"
    try:
        if stamp.read_text() == digest:
            return False
    except OSError:
        pass
    try:
        for cache in here.rglob("__pycache__"):
            for f in cache.glob("*.nbi"):
                f.unlink(missing_ok=True)
        stamp.parent.mkdir(exist_ok=True)
        tmp = stamp.with_name(f"sources.sha256.{os.getpid()}")
        tmp.write_text(digest)
        tmp.replace(stamp)
    except OSError:
        return False
    return True
