"""Calibration: the elastic constants of a case's lattice, measured, and E0, alpha fitted.

``stiffness``: the elastic lattice as a sparse strain operator and stiffness;
``virtual``: drained virtual tests (uniform boundary motion, oedometer, free Biot
expansion) and the constants they give; ``fit``: E0 and alpha for a target E, nu;
``cli``: ``mldpm-calibrate measure`` and ``fit``. Formulation and measured figures:
``docs/calibration.md``.
"""

from .fit import FitResult, fit_elastic
from .stiffness import Lattice, lattice
from .virtual import Constants, Measurement, affine_constants, measure

__all__ = [
    "Constants",
    "FitResult",
    "Lattice",
    "Measurement",
    "affine_constants",
    "fit_elastic",
    "lattice",
    "measure",
]
