"""Joint trajectories from a force profile through a learned pose map (thesis 3.1.3).

theta(t) = Theta(F_d(t - t0)) and its time derivative dTheta/dF * dF_d/dt, the joint velocity
trajectory of Fig. 3.6.  The station's velocity interface takes the velocity, as the thesis's
replays did; the position output is there for plots and for the position interface.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import LeafSystem

from drake_clamp.learning.profile import SigmoidForceProfile


class PoseMapTrajectorySource(LeafSystem):
    """Outputs ``joint_position_command`` (rad) and ``joint_velocity_command`` (rad/s) and
    ``force_desired`` (N), functions of time only (no state).  ``pose_map`` is any object with
    ``theta(F)`` and ``dtheta_dforce(F)`` (e.g. ``LoessPoseMap``); the profile starts at
    ``start_s``."""

    def __init__(self, pose_map, profile: SigmoidForceProfile, start_s: float):
        super().__init__()
        self._map = pose_map
        self._profile = profile
        self._start = float(start_s)
        self.DeclareVectorOutputPort("joint_position_command", 3, self._calc_position)
        self.DeclareVectorOutputPort("joint_velocity_command", 3, self._calc_velocity)
        self.DeclareVectorOutputPort("force_desired", 1, self._calc_force)

    def _local_time(self, context):
        return context.get_time() - self._start

    def _calc_position(self, context, output):
        output.SetFromVector(self._map.theta(self._profile.force(self._local_time(context))))

    def _calc_velocity(self, context, output):
        t = self._local_time(context)
        f = self._profile.force(t)
        output.SetFromVector(self._map.dtheta_dforce(f) * self._profile.rate(t))

    def _calc_force(self, context, output):
        output.SetFromVector(np.atleast_1d(self._profile.force(self._local_time(context))))


class GpPoseMapTrajectorySource(PoseMapTrajectorySource):
    """The same trajectories through a GP pose map at one location (``PoseMapAtLocation``),
    with the map's predicted standard deviation at the current force on the extra output
    ``predicted_std`` (rad, per joint).

    Guard: construction refuses (ValueError) a map whose predicted std anywhere on the
    profile exceeds ``max_std_rad``; the thesis's epsilon = 0.01 rad is the variation that
    breaks normality (section 5.2)."""

    def __init__(self, pose_map, profile: SigmoidForceProfile, start_s: float,
                 max_std_rad: float = np.inf):
        worst = float(np.max(pose_map.std_grid_rad))
        if worst > max_std_rad:
            raise ValueError(f"the pose map's predicted std reaches {worst:.4f} rad at "
                             f"X_w = {1e3 * pose_map.location_m:.1f} mm, above the bound "
                             f"{max_std_rad} rad: measure closer to this location first")
        super().__init__(pose_map, profile, start_s)
        self.DeclareVectorOutputPort("predicted_std", 3, self._calc_std)

    def _calc_std(self, context, output):
        output.SetFromVector(self._map.std(self._profile.force(self._local_time(context))))
