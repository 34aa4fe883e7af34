"""Acceleration of the implicit coupling's fixed-point iteration (preCICE-style).

Inside one coupling window the coupled problem is a fixed point ``x = H(x)``:
``x`` is the interface field the mechanics receives (the end-of-window tet
pressures), ``H`` one pass mech -> flow (the mechanics advanced with ``x``,
the flow advanced with the resulting openings and strains). Iteration ``i``
gives ``x_hat_i = H(x_i)`` and the residual ``r_i = x_hat_i - x_i``; an
acceleration proposes the next ``x_{i+1}``:

* :class:`ConstantRelaxation` -- ``x_{i+1} = x_i + omega r_i``.
* :class:`Aitken` -- the same with a dynamic ``omega`` (Irons-Tuck / Kuettler &
  Wall 2008): ``omega_i = -omega_{i-1} r_{i-1}.(r_i - r_{i-1}) / |r_i - r_{i-1}|^2``;
  each window starts from ``sign(omega) min(|omega_last|, omega_0)`` as preCICE does.
* :class:`IQNILS` -- interface quasi-Newton with an inverse Jacobian from least
  squares (Degroote et al. 2009): the differences ``V = [dr]``, ``W = [dx_hat]``
  of this window's iterations (and of the last ``reuse`` windows') give
  ``alpha = argmin |V alpha + r_i|`` and ``x_{i+1} = x_hat_i + W alpha``. Columns
  whose QR pivot falls below ``filter_eps`` times the largest are dropped
  (QR1 filter, Haelterman et al. 2016), newest kept first. The first iteration
  with no columns at all is a constant relaxation with ``omega``.

All three work on one flat float64 vector and keep plain-numpy state that
:meth:`state` / :meth:`load_state` hand to the checkpoint.
"""

from __future__ import annotations

import numpy as np

ACCELERATIONS = ("constant", "aitken", "iqn-ils")


class ConstantRelaxation:
    """``x_{i+1} = x_i + omega (x_hat_i - x_i)``."""

    name = "constant"

    def __init__(self, omega: float = 0.5):
        if not 0.0 < omega <= 1.0:
            raise ValueError(f"relaxation omega must be in (0, 1], got {omega}")
        self.omega = float(omega)

    def begin_window(self) -> None:
        """A new coupling window starts (nothing to forget)."""

    def next(self, x: np.ndarray, x_hat: np.ndarray) -> np.ndarray:
        """The next iterate from the current one ``x`` and its image ``x_hat = H(x)``."""
        return x + self.omega * (x_hat - x)

    def end_window(self) -> None:
        """The window converged."""

    def state(self) -> dict:
        return {}

    def load_state(self, state: dict) -> None:
        pass


class Aitken(ConstantRelaxation):
    """Dynamic under-relaxation (Aitken's delta-squared, vector form)."""

    name = "aitken"

    def __init__(self, omega: float = 0.5):
        super().__init__(omega)
        self.omega0 = self.omega
        self._r_prev: np.ndarray | None = None

    def begin_window(self) -> None:
        self.omega = float(np.sign(self.omega) * min(abs(self.omega), self.omega0))
        self._r_prev = None

    def next(self, x: np.ndarray, x_hat: np.ndarray) -> np.ndarray:
        r = x_hat - x
        if self._r_prev is not None:
            dr = r - self._r_prev
            den = float(dr @ dr)
            if den > 0.0:
                self.omega = -self.omega * float(self._r_prev @ dr) / den
        self._r_prev = r.copy()
        return x + self.omega * r

    def state(self) -> dict:
        return {"omega": np.array([self.omega])}

    def load_state(self, state: dict) -> None:
        if "omega" in state:
            self.omega = float(np.asarray(state["omega"])[0])


class IQNILS:
    """Interface quasi-Newton, inverse least-squares Jacobian, with reuse and filtering.

    Parameters
    ----------
    omega
        Relaxation of the very first iteration (no differences known yet).
    reuse
        Number of previous windows whose columns are kept [-].
    filter_eps
        QR1 filter threshold: a column whose ``|R_jj|`` is below ``filter_eps``
        times the largest ``|R_jj|`` is dropped [-].
    """

    name = "iqn-ils"

    def __init__(self, omega: float = 0.5, reuse: int = 8, filter_eps: float = 1e-2):
        if not 0.0 < omega <= 1.0:
            raise ValueError(f"relaxation omega must be in (0, 1], got {omega}")
        if reuse < 0:
            raise ValueError(f"reuse must be >= 0, got {reuse}")
        self.omega = float(omega)
        self.reuse = int(reuse)
        self.filter_eps = float(filter_eps)
        #: columns of past windows, newest first: lists of (dr, dx_hat) per window
        self._old: list[tuple[np.ndarray, np.ndarray]] = []
        self._V: list[np.ndarray] = []
        self._W: list[np.ndarray] = []
        self._r_prev: np.ndarray | None = None
        self._xh_prev: np.ndarray | None = None
        self.dropped = 0

    def begin_window(self) -> None:
        self._V, self._W = [], []
        self._r_prev = self._xh_prev = None

    def next(self, x: np.ndarray, x_hat: np.ndarray) -> np.ndarray:
        r = x_hat - x
        if self._r_prev is not None:
            self._V.insert(0, r - self._r_prev)
            self._W.insert(0, x_hat - self._xh_prev)
        self._r_prev, self._xh_prev = r.copy(), x_hat.copy()
        V, W = self._columns()
        if V is None:
            return x + self.omega * r
        alpha = self._least_squares(V, -r)
        return x_hat + W @ alpha

    def _columns(self):
        cols_v = list(self._V)
        cols_w = list(self._W)
        for dv, dw in self._old:
            cols_v.extend(dv.T)
            cols_w.extend(dw.T)
        if not cols_v:
            return None, None
        V = np.stack(cols_v, axis=1)
        W = np.stack(cols_w, axis=1)
        keep = self._filter(V)
        if not keep.any():
            return None, None
        return V[:, keep], W[:, keep]

    def _filter(self, V: np.ndarray) -> np.ndarray:
        """QR1 filter: drop near-dependent columns (newest kept first)."""
        keep = np.ones(V.shape[1], dtype=bool)
        while True:
            idx = np.flatnonzero(keep)
            R = np.linalg.qr(V[:, idx], mode="r")
            d = np.abs(np.diag(R))
            if d.size == 0:
                return keep
            bad = d < self.filter_eps * max(d.max(), 1e-300)
            if not bad.any():
                return keep
            # drop the oldest offending column and refactor
            keep[idx[np.flatnonzero(bad)[-1]]] = False
            self.dropped += 1

    @staticmethod
    def _least_squares(V: np.ndarray, rhs: np.ndarray) -> np.ndarray:
        Q, R = np.linalg.qr(V)
        return np.linalg.solve(R, Q.T @ rhs)

    def end_window(self) -> None:
        if self.reuse > 0 and self._V:
            self._old.insert(0, (np.stack(self._V, 1), np.stack(self._W, 1)))
            del self._old[self.reuse :]
        self._V, self._W = [], []
        self._r_prev = self._xh_prev = None

    def state(self) -> dict:
        out = {}
        for j, (dv, dw) in enumerate(self._old):
            out[f"V{j}"], out[f"W{j}"] = dv, dw
        return out

    def load_state(self, state: dict) -> None:
        self._old = []
        j = 0
        while f"V{j}" in state:
            self._old.append((np.asarray(state[f"V{j}"]), np.asarray(state[f"W{j}"])))
            j += 1


def make_acceleration(name: str, omega: float = 0.5, reuse: int = 8, filter_eps: float = 1e-2):
    """The acceleration called ``name`` (one of :data:`ACCELERATIONS`)."""
    if name == "constant":
        return ConstantRelaxation(omega)
    if name == "aitken":
        return Aitken(omega)
    if name == "iqn-ils":
        return IQNILS(omega, reuse, filter_eps)
    raise ValueError(f"acceleration must be one of {ACCELERATIONS}, got {name!r}")
