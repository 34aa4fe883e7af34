"""The decorator of the facet law, built from the flags of :mod:`ipc.jit`.

``error_model="numpy"`` makes a division by zero return inf/nan instead of
raising, which removes a hidden branch per division from the hot loop; every
division in the law is guarded by construction (see the docstrings).
``fastmath`` stays off so that the kernel and the plain-Python twin
(``tests/reference/mech_law_reference.py``) agree to round-off.
``inline="always"``: every piece of the law is inlined (numba IR) into the
facet loops, so a facet off the fast path makes no calls (each was a call
with its status check and its tuple returned through memory; measured on
2M facets, 1 thread, CPU time: heavy 10.3 -> 13.0, fracturing 14.4 -> 18.4 M
facet-updates/s). The functions stay callable from Python (tests).
"""

from __future__ import annotations

from numba import njit

from ..config import LAW_NJIT_INLINE

#: decorator for every numba function of the law (cached, inlined, no Python error checks)
law_jit = njit(**LAW_NJIT_INLINE)
#: the per-facet entry :func:`mech_solver.law.kernel.facet_law` (the same flags)
law_jit_inline = law_jit
