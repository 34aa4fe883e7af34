"""numba flags of the mechanical solver: the names its modules import.

The flags themselves are chosen in :mod:`ipc.jit`, the one place for every
kernel of the project (what each flag does and which environment variables
change it is documented there). Importing this module also drops the cached
kernels of ``mech_solver`` when any of its sources (subpackages included)
changed (:func:`ipc.jit.refresh_stale_caches`).
"""

from __future__ import annotations

from pathlib import Path

from ipc.jit import (
    CACHE,
    LAW_NJIT,
    LAW_NJIT_INLINE,
    LAW_NJIT_PARALLEL,
    MECH_FASTMATH,
    MECH_NJIT_PARALLEL,
    MECH_NJIT_SERIAL,
    MECH_PARALLEL,
    refresh_stale_caches,
)

#: compile with prange loops
PARALLEL: bool = MECH_PARALLEL
#: allow non-IEEE floating-point reordering (step kernels only, never the law)
FASTMATH: bool = MECH_FASTMATH
#: flags for kernels with a prange loop
NJIT_PARALLEL = MECH_NJIT_PARALLEL
#: flags for serial kernels and scalar helpers
NJIT_SERIAL = MECH_NJIT_SERIAL

__all__ = [
    "CACHE",
    "FASTMATH",
    "LAW_NJIT",
    "LAW_NJIT_INLINE",
    "LAW_NJIT_PARALLEL",
    "NJIT_PARALLEL",
    "NJIT_SERIAL",
    "PARALLEL",
]

refresh_stale_caches(Path(__file__).resolve().parent)
