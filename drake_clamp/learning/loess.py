"""The LOESS pose map of thesis 3.1.3: joint angles as a function of the normal force.

Fitted by statsmodels' ``lowess`` (locally weighted linear regression, tricube weights) to
the accepted points of an interaction log, one fit per joint.  The fit is evaluated on a
dense grid over the data's force range; between grid points it is interpolated linearly,
and outside the data's range it holds its end values (``monotone-safe``: no extrapolated
swing of a local-linear fit beyond its data).  No Drake here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from statsmodels.nonparametric.smoothers_lowess import lowess

from drake_clamp.learning.interaction_log import InteractionLog

GRID_POINTS = 400


@dataclass
class LoessPoseMap:
    """Theta(F_z): ``force_grid_N`` (m,), ``theta_grid_rad`` (m, 3) and the fit's residuals
    at the training points, ``residuals_rad`` (n, 3)."""

    force_grid_N: np.ndarray
    theta_grid_rad: np.ndarray
    residuals_rad: np.ndarray
    frac: float

    @classmethod
    def fit(cls, force_N, theta_rad, frac: float = 2 / 3) -> "LoessPoseMap":
        """Fits each joint's angle against F_z (at least 3 distinct forces)."""
        force = np.asarray(force_N, dtype=float)
        theta = np.asarray(theta_rad, dtype=float).reshape(len(force), -1)
        if len(np.unique(force)) < 3:
            raise ValueError("a LOESS pose map needs at least 3 distinct force levels "
                             f"(got {len(np.unique(force))})")
        grid = np.linspace(force.min(), force.max(), GRID_POINTS)
        fitted_grid = np.column_stack([
            lowess(theta[:, j], force, frac=frac, it=0, xvals=grid) for j in range(theta.shape[1])])
        fitted_points = np.column_stack([
            lowess(theta[:, j], force, frac=frac, it=0, xvals=force) for j in range(theta.shape[1])])
        return cls(grid, fitted_grid, theta - fitted_points, frac)

    @classmethod
    def from_log(cls, log: InteractionLog, frac: float = 2 / 3) -> "LoessPoseMap":
        """Fits the accepted points of ``log`` (measured F_z against measured angles)."""
        accepted = log.accepted
        return cls.fit(log.wrench[accepted, 0], log.theta[accepted], frac)

    def theta(self, force_N) -> np.ndarray:
        """Joint angles (rad), shape (..., 3), at normal force(s) ``force_N``."""
        f = np.asarray(force_N, dtype=float)
        out = np.stack([np.interp(f, self.force_grid_N, self.theta_grid_rad[:, j])
                        for j in range(self.theta_grid_rad.shape[1])], axis=-1)
        return out

    def dtheta_dforce(self, force_N) -> np.ndarray:
        """d theta / d F_z (rad/N), zero outside the data's range."""
        f = np.asarray(force_N, dtype=float)
        slope = np.gradient(self.theta_grid_rad, self.force_grid_N, axis=0)
        inside = (f >= self.force_grid_N[0]) & (f <= self.force_grid_N[-1])
        out = np.stack([np.interp(f, self.force_grid_N, slope[:, j])
                        for j in range(slope.shape[1])], axis=-1)
        return np.where(inside[..., None], out, 0.0)

    @property
    def residual_rms_rad(self) -> np.ndarray:
        return np.sqrt(np.mean(self.residuals_rad**2, axis=0))
