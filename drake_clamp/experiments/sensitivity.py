"""How the fastest acceptable replay depends on the arm's command latency (issue: speed limits
that come from physics).

For each latency: the chapter-3 learning run (heuristic, Algorithm 2) at the learned location
and its LOESS map replayed there at rising speed; and a GP map from the stiffness-based
measurements at ``gp_locations_m`` replayed at chapter 5's unmeasured ``replay_location_m``.
Each sweep runs until the first unacceptable speed; what failed there (shear, torque, final
force) and the speed at which the map's peak joint velocity reaches a joint's limit say what
binds.  The station, the maps and the replays all see the same latency.

Every sweep runs tracked (``replay.tracking_gain_per_s``) and pure feed-forward (gain 0, as
the thesis commanded; ``feedforward_only``), each judged under our limits and the thesis's
chapter-3 limits (``fastest_acceptable_speed_thesis_limits``); every run stops at the
shared safety limits (``stopped_on_safety`` in each replay).
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

import numpy as np

from drake_clamp.experiments.campaign import LOCAL, Backend, run_tasks
from drake_clamp.experiments.replay import (ReplaySummary, fastest_acceptable_speed,
                                            feedforward_only, sweep, velocity_limit_speed)
from drake_clamp.experiments.results import Result
from drake_clamp.experiments.chapter5 import gp_fit_options, measure_location
from drake_clamp.experiments.interaction import run_interaction
from drake_clamp.learning.gp_pose_map import GpPoseMap, PoseMapAtLocation
from drake_clamp.learning.loess import LoessPoseMap
from drake_clamp.learning.profile import SigmoidForceProfile
from drake_clamp.scenario import Scenario, with_overrides
from drake_clamp.systems.pose_map_source import GpPoseMapTrajectorySource, PoseMapTrajectorySource
from drake_clamp.experiments.unmeasured import require_unmeasured

LATENCIES_S = (0.0, 0.01, 0.02, 0.05)
GP_LOCATIONS_M = (0.315, 0.415, 0.365, 0.335)  # four measured locations around 355 mm
SPEEDS = (1, 2, 4, 8, 16, 24, 32, 48, 64, 96, 128, 192, 256, 384, 512)


@dataclass(frozen=True)
class SpeedSweep(Result):
    """One sweep of replays at rising speed over ``SPEEDS``, judged: the replays'
    ``tracking_gain_per_s`` (1/s); the fastest acceptable speed factor under our limits and
    under the thesis's chapter-3 limits (None: none was); every acceptable speed under each;
    the first unacceptable replay's ``failed_at_speed`` and what it ``failed_on`` (None and
    []: none failed); the speeds whose run the safety stop ended; ``replays`` each replay's
    summary in order.  ``feedforward_only``: the same sweep with tracking gain 0 (on a
    tracked sweep); ``velocity_limit_speed``: the speed factor at which the map's peak joint
    velocity reaches a joint's limit (on a tracked sweep)."""

    tracking_gain_per_s: float
    fastest_acceptable_speed: float | None
    fastest_acceptable_speed_thesis_limits: float | None
    acceptable_speeds: list[float]
    acceptable_speeds_thesis_limits: list[float]
    failed_at_speed: float | None
    failed_on: list[str]
    stopped_on_safety_at: list[float]
    replays: list[ReplaySummary]
    feedforward_only: SpeedSweep | None = None
    velocity_limit_speed: float | None = None

    def as_dict(self) -> dict:
        """Every field by its name, the replays' summaries as dicts; ``feedforward_only``
        and ``velocity_limit_speed`` only when set."""
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        out["replays"] = [r.as_dict() for r in self.replays]
        for name in ("feedforward_only", "velocity_limit_speed"):
            if out[name] is None:
                del out[name]
        if self.feedforward_only is not None:
            out["feedforward_only"] = self.feedforward_only.as_dict()
        return out


@dataclass(frozen=True)
class ReplaySpeedLimits(Result):
    """The fastest acceptable replays of one station (``replay_speed_limits``): the LOESS
    map's sweeps at the learned location and the GP map's at the unmeasured one (each
    tracked, with its feed-forward sweep); whether the learning run and every GP
    measurement succeeded."""

    learned_location: SpeedSweep
    unmeasured_location: SpeedSweep
    learning_succeeded: bool
    gp_measurements_succeeded: bool

    def as_dict(self) -> dict:
        return {"learned_location": self.learned_location.as_dict(),
                "unmeasured_location": self.unmeasured_location.as_dict(),
                "learning_succeeded": self.learning_succeeded,
                "gp_measurements_succeeded": self.gp_measurements_succeeded}


@dataclass(frozen=True)
class LatencyRow(Result):
    """The replay speed limits at one command latency ``latency_s`` (s).  The JSON has the
    limits' keys beside ``latency_s``."""

    latency_s: float
    limits: ReplaySpeedLimits

    def as_dict(self) -> dict:
        return {"latency_s": self.latency_s, **self.limits.as_dict()}


@dataclass(frozen=True)
class LatencyStudy(Result):
    """The latency study (``latency_sensitivity``): one row per latency, the ``speeds``
    grid (speed factors) and the GP's measured ``gp_locations_m`` (m)."""

    rows: list[LatencyRow]
    speeds: list[float]
    gp_locations_m: list[float]

    def as_dict(self) -> dict:
        return {"rows": [row.as_dict() for row in self.rows], "speeds": self.speeds,
                "gp_locations_m": self.gp_locations_m}


def _one_sweep(scenario, pose_map, duration_s, location_m, target_N, make_source, limits=None,
               whole_grid=False) -> SpeedSweep:
    results = sweep(scenario, pose_map, duration_s, SPEEDS, location_m, limits=limits,
                    make_source=make_source, target_N=target_N, whole_grid=whole_grid)
    first_failure = next((r.summary for r in results if not r.acceptable), None)
    return SpeedSweep(
        tracking_gain_per_s=scenario.replay.tracking_gain_per_s,
        fastest_acceptable_speed=fastest_acceptable_speed(results),
        fastest_acceptable_speed_thesis_limits=fastest_acceptable_speed(results, thesis_limits=True),
        acceptable_speeds=[r.speed for r in results if r.acceptable],
        acceptable_speeds_thesis_limits=[r.speed for r in results
                                         if r.summary.acceptable_thesis_limits],
        failed_at_speed=first_failure.speed if first_failure else None,
        failed_on=first_failure.failed_on if first_failure else [],
        stopped_on_safety_at=[r.speed for r in results if r.summary.stopped_on_safety],
        replays=[r.summary for r in results])


def _sweep(scenario, pose_map, duration_s, location_m, target_N, make_source, profile_1x,
           limits=None, whole_grid=False) -> SpeedSweep:
    """The tracked sweep, with the pure feed-forward one under ``feedforward_only`` and the
    speed at which ``profile_1x`` reaches a joint velocity limit."""
    tracked = _one_sweep(scenario, pose_map, duration_s, location_m, target_N, make_source,
                         limits, whole_grid)
    feedforward = _one_sweep(feedforward_only(scenario), pose_map, duration_s, location_m,
                             target_N, make_source, limits, whole_grid)
    return replace(tracked, feedforward_only=feedforward, velocity_limit_speed=velocity_limit_speed(
        pose_map, profile_1x, scenario.station.arm.joint_velocity_limit_rad_per_s))


def one_latency(scenario: Scenario, latency_s: float) -> LatencyRow:
    """Both sweeps at one command latency (s)."""
    scenario = with_overrides(scenario, {"station.arm.command_latency_s": latency_s})
    return LatencyRow(latency_s, replay_speed_limits(scenario))


def replay_speed_limits(scenario: Scenario, learned=None,
                        whole_grid: bool = False) -> ReplaySpeedLimits:
    """The fastest acceptable replays of ``scenario``'s station: the chapter-3 learning run
    (``learned``, run here if not given) replayed at the learned location through its LOESS
    map (``learned_location``), and a GP map from the stiffness-based measurements at
    ``GP_LOCATIONS_M`` replayed at chapter 5's unmeasured ``replay_location_m``
    (``unmeasured_location``); each tracked, with the pure feed-forward sweep under
    ``feedforward_only``; each until its first unacceptable speed or, with ``whole_grid``,
    over every speed of ``SPEEDS``."""
    require_unmeasured(GP_LOCATIONS_M, scenario.pose_map.replay_location_m,
                       "the unmeasured-location sweep")  # before anything runs
    learned = learned or run_interaction(scenario, "heuristic")
    loess = LoessPoseMap.from_log(learned.log, scenario.replay.loess_frac)
    duration = learned.summary.duration_s
    target = scenario.heuristic.target_normal_force_N
    steepness = scenario.replay.sigmoid_steepness
    chapter3 = _sweep(scenario, loess, duration, scenario.station.tool_location_m, target,
                      PoseMapTrajectorySource, SigmoidForceProfile(target, duration, steepness),
                      whole_grid=whole_grid)

    c = scenario.pose_map
    samples = [measure_location(scenario, x) for x in GP_LOCATIONS_M]
    require_unmeasured([m["location_m"] for m in samples if len(m["force_N"])],
                       c.replay_location_m, "the unmeasured-location sweep")
    gp = GpPoseMap.fit(np.concatenate([m["force_N"] for m in samples]),
                       np.concatenate([np.full(len(m["force_N"]), m["location_m"]) for m in samples]),
                       np.concatenate([m["theta_rad"] for m in samples]),
                       **gp_fit_options(scenario, GP_LOCATIONS_M, [c.replay_location_m]))
    target5 = scenario.stiffness.target_normal_force_N
    at = PoseMapAtLocation(gp, c.replay_location_m, target5)
    chapter5 = _sweep(scenario, at, c.measurement_duration_s, c.replay_location_m, target5,
                      GpPoseMapTrajectorySource,
                      SigmoidForceProfile(target5, c.measurement_duration_s, steepness),
                      limits=(c.shear_limit_N, c.torque_limit_Nm), whole_grid=whole_grid)
    return ReplaySpeedLimits(learned_location=chapter3, unmeasured_location=chapter5,
                             learning_succeeded=learned.summary.succeeded,
                             gp_measurements_succeeded=all(m["succeeded"] for m in samples))


def latency_sensitivity(scenario: Scenario, latencies_s=LATENCIES_S,
                        backend: Backend = LOCAL) -> LatencyStudy:
    """The fastest acceptable replay at each latency, at the learned location (LOESS) and at
    the unmeasured one (GP), one latency a task on ``backend``."""
    rows = run_tasks(one_latency, [(scenario, latency) for latency in latencies_s], backend,
                     "latencies")
    return LatencyStudy(rows, list(SPEEDS), list(GP_LOCATIONS_M))
