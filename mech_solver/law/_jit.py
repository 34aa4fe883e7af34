"""The decorators of the facet law, built from the flags of :mod:`ipc.jit`.

``error_model="numpy"`` makes a division by zero return inf/nan instead of
raising, which removes a hidden branch per division from the hot loop; every
division in the law is guarded by construction (see the docstrings).
``fastmath`` stays off so that the kernel and the plain-Python twin
(``tests/reference/mech_law_reference.py``) agree to round-off.
"""

from __future__ import annotations

from numba import njit

from ..config import LAW_NJIT, LAW_NJIT_INLINE

#: decorator for every numba function of the law (cached, no Python error checks)
law_jit = njit(**LAW_NJIT)
#: the same, inlined into its caller (numba IR inlining): the per-facet entry of the loops
law_jit_inline = njit(**LAW_NJIT_INLINE)
