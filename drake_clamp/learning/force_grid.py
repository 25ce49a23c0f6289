"""A pose map over the normal force sampled on a grid: theta(F) by linear interpolation,
held at its end values outside the grid, and its slope d theta / d F (zero outside).
The common form of the LOESS map (chapter 3) and of a GP map at one location (chapter 5),
which is what ``PoseMapTrajectorySource`` reads."""

from __future__ import annotations

import numpy as np


class ForceGridMap:
    """``force_grid_N`` (m,) increasing, ``theta_grid_rad`` (m, n_joints)."""

    force_grid_N: np.ndarray
    theta_grid_rad: np.ndarray

    def __init__(self, force_grid_N, theta_grid_rad):
        self.force_grid_N = np.array(force_grid_N, dtype=float)
        self.theta_grid_rad = np.array(theta_grid_rad, dtype=float)
        # The slope on the grid, once (a replay reads it every command period); the grids
        # are read-only so that it cannot go stale.
        self._slope_grid = np.gradient(self.theta_grid_rad, self.force_grid_N, axis=0)
        for grid in (self.force_grid_N, self.theta_grid_rad, self._slope_grid):
            grid.setflags(write=False)

    def _interp(self, force_N, grid) -> np.ndarray:
        f = np.asarray(force_N, dtype=float)
        return np.stack([np.interp(f, self.force_grid_N, grid[:, j])
                         for j in range(grid.shape[1])], axis=-1)

    def theta(self, force_N) -> np.ndarray:
        """Joint angles (rad), shape (..., n_joints), at normal force(s) ``force_N``."""
        return self._interp(force_N, self.theta_grid_rad)

    def dtheta_dforce(self, force_N) -> np.ndarray:
        """d theta / d F_z (rad/N), zero outside the grid."""
        f = np.asarray(force_N, dtype=float)
        inside = (f >= self.force_grid_N[0]) & (f <= self.force_grid_N[-1])
        return np.where(inside[..., None], self._interp(f, self._slope_grid), 0.0)
