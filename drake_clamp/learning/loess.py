"""The LOESS pose map of thesis 3.1.3: joint angles as a function of the normal force.

Fitted by statsmodels' ``lowess`` (locally weighted linear regression, tricube weights) to
the settled poses of an interaction log (``InteractionLog.settled_poses``), one fit per
joint.  The fit is evaluated on a dense grid over the data's force range; between grid
points it is interpolated linearly, and outside the data's range it holds its end values
(``monotone-safe``: no extrapolated swing of a local-linear fit beyond its data).  No Drake
here.
"""

from __future__ import annotations

import numpy as np
from statsmodels.nonparametric.smoothers_lowess import lowess

from drake_clamp.learning.force_grid import ForceGridMap
from drake_clamp.learning.interaction_log import InteractionLog

GRID_POINTS = 400


class LoessPoseMap(ForceGridMap):
    """Theta(F_z): ``force_grid_N`` (m,), ``theta_grid_rad`` (m, 3) and the fit's residuals
    at the training points, ``residuals_rad`` (n, 3)."""

    def __init__(self, force_grid_N, theta_grid_rad, residuals_rad, frac: float):
        super().__init__(force_grid_N, theta_grid_rad)
        self.residuals_rad = np.asarray(residuals_rad, dtype=float)
        self.frac = frac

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
        """Fits the settled poses of ``log`` (``InteractionLog.settled_poses``: measured F_z
        against measured angles)."""
        poses = log.settled_poses
        return cls.fit(log.wrench[poses, 0], log.theta[poses], frac)

    @property
    def residual_rms_rad(self) -> np.ndarray:
        return np.sqrt(np.mean(self.residuals_rad**2, axis=0))
