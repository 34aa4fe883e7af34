"""numba flags of the flow solver: the names its modules import.

The flags are chosen in :mod:`ipc.jit`, the one place for every kernel of the
project (serial, cached, IEEE arithmetic unless ``MLDPM_FLOW_FASTMATH=1``; why,
there). Importing this module also drops the cached kernels of
``flow_solver`` when any of its sources changed: the assembly inlines the
terms of ``flow_solver/terms/`` (:func:`ipc.jit.refresh_stale_caches`).
"""

from __future__ import annotations

from pathlib import Path

from ipc.jit import CACHE, FLOW_FASTMATH, FLOW_NJIT, refresh_stale_caches

#: allow non-IEEE floating-point reordering
FASTMATH: bool = FLOW_FASTMATH
#: flags for the element kernels
NJIT = FLOW_NJIT

__all__ = ["CACHE", "FASTMATH", "NJIT"]

refresh_stale_caches(Path(__file__).resolve().parent)
