"""Playing a joint-trajectory file on the simulated station (``drake-clamp replay``), judged
as the map replays are (``replay.judge``).  Writes nothing.

The file's samples are what a robot would be sent: joint positions and velocities at the
command rate.  They are played as the map replays play a map, on the velocity interface,
by the same ``PoseMapTrajectorySource``: the file's velocities are the feed-forward, and
the tracking term ``replay.tracking_gain_per_s`` (Theta_ref - theta_sensed) pulls the joint
sensor onto the file's positions, taken relative to the pose at the start
(``replay.start_pose: kinematic``) or absolute after a connection move to the file's first
point (``map``).  The source reads the pose map through ``theta(F)`` and ``dtheta_dforce(F)``
along ``profile.force(t)``; here the "map" is the file, indexed by time, and the "profile"
is the clock over [0, T] (``_SampledTrajectory``, ``_Clock``): the same timeline,
connection and tracking law, and so the same acceptance.  Between samples the file is
interpolated linearly; after its last point the velocity is zero.  ``replay_recording``
makes the replay's recording (``learning.replay_log``), which ``hardware.replay`` writes
with ``--record``.
"""

from __future__ import annotations

import numpy as np

from drake_clamp.experiments.replay import ReplayResult, replay
from drake_clamp.learning.replay_log import REPLAY_SETTINGS, ReplayRecording
from drake_clamp.learning.trajectory import JointTrajectory
from drake_clamp.scenario import Scenario, with_overrides


class _SampledTrajectory:
    """The file's samples as the source's "map": theta(t) and, as dtheta_dforce, the
    velocity at t (zero outside [0, T])."""

    def __init__(self, time_s, positions, velocities):
        self._t = np.asarray(time_s, dtype=float) - float(time_s[0])
        self._q = np.asarray(positions, dtype=float)
        self._v = np.asarray(velocities, dtype=float)

    def _interp(self, t, table):
        t = np.asarray(t, dtype=float)
        return np.stack([np.interp(t, self._t, table[:, j]) for j in range(table.shape[1])],
                        axis=-1)

    def theta(self, t):
        return self._interp(t, self._q)

    def dtheta_dforce(self, t):
        t = np.asarray(t, dtype=float)
        inside = (t >= self._t[0]) & (t <= self._t[-1])
        return np.where(inside[..., None], self._interp(t, self._v), 0.0)


class _Clock:
    """The source's "profile": force(t) = t on [0, T] (held outside), rate 1 inside."""

    def __init__(self, duration_s: float):
        self.duration_s = float(duration_s)

    def force(self, t):
        return np.clip(np.asarray(t, dtype=float), 0.0, self.duration_s)

    def rate(self, t):
        t = np.asarray(t, dtype=float)
        return np.where((t >= 0) & (t <= self.duration_s), 1.0, 0.0)


def replay_trajectory(scenario: Scenario, trajectory: JointTrajectory,
                      meshcat=None, make_station=None, log_reference: bool = False) -> ReplayResult:
    """Plays ``trajectory`` at its ``tool_location_m`` on the station of ``scenario`` and
    judges it (``replay.judge``: the keys of one entry of reproduce's ``speeds``) against
    ``replay_limits(scenario)``, the final force against the file's target.  ``make_station``:
    the station's factory (``run_station``'s; e.g. a real arm's interface);
    ``log_reference``: also log the commanded positions (``ReplayResult.reference``, what
    ``replay_recording`` records)."""
    samples = _SampledTrajectory(trajectory.time_s, trajectory.positions_rad,
                                 trajectory.velocities_rad_per_s)
    return replay(scenario, samples, trajectory.duration_s, trajectory.speed,
                  trajectory.tool_location_m, meshcat, target_N=trajectory.target_N,
                  profile=_Clock(trajectory.duration_s), make_station=make_station,
                  log_reference=log_reference)


def replay_recording(scenario: Scenario, trajectory: JointTrajectory, result: ReplayResult,
                     trajectory_path: str, robot: str) -> ReplayRecording:
    """The recording (``learning.replay_log``) of ``result``, a ``replay_trajectory`` of
    ``trajectory`` (read from ``trajectory_path``) on ``scenario``'s station (or ``robot``)
    with ``log_reference``: every command period's time, commanded positions, measured
    joint angles and measured [F_z, F_x, T_y]; its header names the trajectory and the
    replay settings it ran with."""
    trace = result.trace
    metadata = {"source": "drake-clamp replay", "robot": robot,
                "trajectory": str(trajectory_path), "speed": float(trajectory.speed),
                "X_w": float(trajectory.tool_location_m), "target_N": float(trajectory.target_N),
                "duration_s": float(trajectory.duration_s),
                **{k: getattr(scenario.replay, k) for k in REPLAY_SETTINGS}}
    return ReplayRecording(trace.time_s.copy(), result.reference.copy(),
                           trace["joint_position_measured"].copy(),
                           trace["wrench_measured"].copy(), metadata)


def replayed_as_recorded(scenario: Scenario, recording: ReplayRecording) -> Scenario:
    """``scenario`` with the replay settings the recording ran with (its header's)."""
    return with_overrides(scenario, {f"replay.{k}": v
                                     for k, v in recording.replay_settings.items()},
                          where="the recording's replay settings")
