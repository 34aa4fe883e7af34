"""Aggregate sizes: the Fuller sieve curve and the volume of aggregate to place.

Cusatis, Pelessone, Mencarelli 2011 (LDPM Part I), Sec. 2.1:

* sieve curve (mass passing) ``F(d) = (d / d_a)^n_F``;
* the particles simulated are those between ``d_0`` and ``d_a``; by number their
  probability density is ``f(d) = q d_0^q / (1 - (d_0/d_a)^q) d^-(q+1)``, ``q = 3 - n_F``,
  with cumulative ``P(d) = (1 - (d_0/d)^q) / (1 - (d_0/d_a)^q)`` and inverse
  ``d = d_0 (1 - P (1 - (d_0/d_a)^q))^(-1/q)``;
* aggregate volume fraction from the mix: ``v_a = 1 - c/rho_c - w/rho_w - v_air``
  with ``w = (w/c) c``; the simulated fraction is ``v_a0 = (1 - F(d_0)) v_a`` and the
  aggregate volume to place ``V_a0 = v_a0 V``.
"""

from __future__ import annotations

import numpy as np


def fuller_passing(d, d_a: float, n_F: float):
    """Sieve curve ``F(d) = (d/d_a)^n_F`` (mass fraction passing) [-]."""
    return (np.asarray(d, dtype=float) / d_a) ** n_F


def number_cdf(d, d_0: float, d_a: float, n_F: float):
    """Cumulative number distribution of the simulated sizes ``P(d)`` [-]."""
    q = 3.0 - n_F
    d = np.clip(np.asarray(d, dtype=float), d_0, d_a)
    return (1.0 - (d_0 / d) ** q) / (1.0 - (d_0 / d_a) ** q)


def volume_cdf(d, d_0: float, d_a: float, n_F: float):
    """Fraction of the simulated aggregate volume in sizes <= d:
    ``(F(d) - F(d_0)) / (1 - F(d_0))`` [-]."""
    d = np.clip(np.asarray(d, dtype=float), d_0, d_a)
    f0 = fuller_passing(d_0, d_a, n_F)
    return (fuller_passing(d, d_a, n_F) - f0) / (1.0 - f0)


def inverse_number_cdf(p, d_0: float, d_a: float, n_F: float):
    """Diameters [m] for uniform variates ``p`` in [0, 1)."""
    q = 3.0 - n_F
    return d_0 * (1.0 - np.asarray(p) * (1.0 - (d_0 / d_a) ** q)) ** (-1.0 / q)


def aggregate_fraction_from_mix(
    c: float, w_c: float, rho_c: float, rho_w: float, v_air: float
) -> float:
    """Aggregate volume fraction ``v_a = 1 - c/rho_c - w/rho_w - v_air`` [-].

    Parameters: cement content ``c`` [kg/m^3], water-cement ratio ``w_c`` [-],
    densities ``rho_c``, ``rho_w`` [kg/m^3], entrapped air fraction ``v_air`` [-].
    """
    return 1.0 - c / rho_c - w_c * c / rho_w - v_air


def simulated_fraction(v_a: float, d_0: float, d_a: float, n_F: float) -> float:
    """Volume fraction of aggregate with d >= d_0: ``(1 - F(d_0)) v_a`` [-]."""
    return float((1.0 - fuller_passing(d_0, d_a, n_F)) * v_a)


def mean_particle_volume(d_0: float, d_a: float, n_F: float) -> float:
    """Mean volume pi/6 E[d^3] of a particle of the number distribution [m^3]."""
    q = 3.0 - n_F
    k = q * d_0**q / (1.0 - (d_0 / d_a) ** q)
    mean_d3 = (
        k * (d_a ** (3.0 - q) - d_0 ** (3.0 - q)) / (3.0 - q) if q != 3.0 else k * np.log(d_a / d_0)
    )
    return float(np.pi / 6.0 * mean_d3)


def sample_diameters(
    rng: np.random.Generator, volume: float, d_0: float, d_a: float, n_F: float
) -> np.ndarray:
    """Draw diameters [m] until their total volume would exceed ``volume`` [m^3].

    Sizes follow the number distribution by inverse CDF; the draw that would
    overshoot is discarded (Cusatis 2011). Returned sorted largest first.
    """
    mean_v = mean_particle_volume(d_0, d_a, n_F)  # to size the batch
    out = []
    total = 0.0
    while True:
        batch = int(max(64, 1.2 * (volume - total) / mean_v + 64))
        d = inverse_number_cdf(rng.random(batch), d_0, d_a, n_F)
        v = np.cumsum(np.pi / 6.0 * d**3) + total
        n_ok = int(np.searchsorted(v, volume, side="right"))
        out.append(d[:n_ok])
        if n_ok < batch:
            break
        total = float(v[-1])
    d = np.concatenate(out)
    return np.sort(d)[::-1].copy()
