"""Sigmoid normal-force profile F_d(t) (thesis Fig. 3.5).  No Drake here."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SigmoidForceProfile:
    """F_d(t) rises smoothly from 0 at t = 0 to ``target_N`` at t = ``duration_s``.

    A logistic curve of steepness ``steepness`` over the normalized time u = t / T, shifted
    and scaled so that it starts exactly at 0 and ends exactly at the target:
    F_d = target (s(u) - s(0)) / (s(1) - s(0)), s(u) = 1 / (1 + exp(-a (u - 1/2))).
    Constant outside [0, T]."""

    target_N: float
    duration_s: float
    steepness: float = 10.0

    def _s(self, u):
        return 1.0 / (1.0 + np.exp(-self.steepness * (u - 0.5)))

    def force(self, t) -> np.ndarray:
        u = np.clip(np.asarray(t, dtype=float) / self.duration_s, 0.0, 1.0)
        s0, s1 = self._s(0.0), self._s(1.0)
        return self.target_N * (self._s(u) - s0) / (s1 - s0)

    def rate(self, t) -> np.ndarray:
        """dF_d/dt (N/s)."""
        t = np.asarray(t, dtype=float)
        u = np.clip(t / self.duration_s, 0.0, 1.0)
        s = self._s(u)
        s0, s1 = self._s(0.0), self._s(1.0)
        inside = (t >= 0) & (t <= self.duration_s)
        return np.where(inside, self.target_N * self.steepness * s * (1 - s)
                        / ((s1 - s0) * self.duration_s), 0.0)
