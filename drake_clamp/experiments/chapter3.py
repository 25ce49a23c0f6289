"""Thesis chapter 3: learn a controlled interaction, fit the LOESS pose map, replay it faster.

``learn``: the heuristic controller (Algorithms 1/2) on the position interface at X_w, with
its interaction log.  ``reproduce``: the LOESS map of the log's accepted points, a sigmoid
force profile of duration (learning duration / s) through it, commanded as joint velocities
(thesis 3.1.4) at speed factors s = 1, 2, 3, ... until a replay is unacceptable; then
appendix A, the same map replayed with the contact moved towards the mount, from both start
poses.  Every sweep runs twice: tracked (``replay.tracking_gain_per_s``, 2 /s by default)
and pure feed-forward (gain 0, as the thesis commanded), each judged under our limits and
the thesis's; the feed-forward-only sweep under the thesis's limits is the one to set beside
the thesis's figures.  Nothing here writes files or prints: ``drake_clamp.commands`` does.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Callable

from drake_clamp.experiments.interaction import InteractionResult, run_interaction
from drake_clamp.experiments.replay import (ReplayResult, ReplaySummary, fastest_acceptable_speed,
                                            feedforward_only, replay_limits, sweep,
                                            thesis_replay_limits, velocity_limit_speed)
from drake_clamp.experiments.results import Result
from drake_clamp.learning.interaction_log import InteractionLog
from drake_clamp.learning.loess import LoessPoseMap
from drake_clamp.learning.profile import SigmoidForceProfile
from drake_clamp.scenario import START_POSES, Scenario, with_overrides
from drake_clamp.scenario.world import world_summary


def learn(scenario: Scenario, meshcat=None) -> InteractionResult:
    """Runs the heuristic controlled interaction at ``scenario.station.tool_location_m``."""
    return run_interaction(scenario, "heuristic", meshcat=meshcat)


@dataclass(frozen=True)
class ReplaySweep(Result):
    """One sweep of replays at rising speed (``replay.sweep``), judged.

    ``speeds``: each replay's summary in order; ``start_pose``; the replays'
    ``tracking_gain_per_s`` (1/s); the fastest acceptable speed factor under our limits and
    under the thesis's chapter-3 limits (``thesis_shear_limit_N``, ``thesis_torque_limit_Nm``,
    N and N m; None: none was), and ``thesis_limits_reason``, why none was under the
    thesis's.  ``feedforward_only``: the same sweep with tracking gain 0 (on the tracked
    sweeps of ``reproduce``); ``tool_location_m`` (m) where the replays ran (on the tracked
    sweeps).  The JSON nests the thesis's limits as ``thesis_limits`` {``shear_N``,
    ``torque_Nm``} and repeats the feed-forward sweep's two fastest speeds beside the
    tracked ones."""

    speeds: list[ReplaySummary]
    start_pose: str
    tracking_gain_per_s: float
    fastest_acceptable_speed: float | None
    fastest_acceptable_speed_thesis_limits: float | None
    thesis_shear_limit_N: float
    thesis_torque_limit_Nm: float
    thesis_limits_reason: str | None
    feedforward_only: ReplaySweep | None = None
    tool_location_m: float | None = None

    def as_dict(self) -> dict:
        out = {"speeds": [row.as_dict() for row in self.speeds],
               "start_pose": self.start_pose,
               "tracking_gain_per_s": self.tracking_gain_per_s,
               "fastest_acceptable_speed": self.fastest_acceptable_speed,
               "fastest_acceptable_speed_thesis_limits": self.fastest_acceptable_speed_thesis_limits,
               "thesis_limits": {"shear_N": self.thesis_shear_limit_N,
                                 "torque_Nm": self.thesis_torque_limit_Nm},
               "thesis_limits_reason": self.thesis_limits_reason}
        if self.feedforward_only is not None:
            ff = self.feedforward_only
            out.update(fastest_acceptable_speed_feedforward_only=ff.fastest_acceptable_speed,
                       fastest_acceptable_speed_thesis_limits_feedforward_only=
                       ff.fastest_acceptable_speed_thesis_limits,
                       feedforward_only=ff.as_dict())
        if self.tool_location_m is not None:
            out["tool_location_m"] = self.tool_location_m
        return out


@dataclass(frozen=True)
class AppendixA(Result):
    """Appendix A: the map replayed with the contact ``location_offset_m`` (m) towards the
    mount, one sweep per start pose (``start_poses``, each with its ``tool_location_m``)."""

    location_offset_m: float
    start_poses: dict[str, ReplaySweep]

    def as_dict(self) -> dict:
        return {"location_offset_m": self.location_offset_m,
                "start_poses": {pose: sweep.as_dict() for pose, sweep in self.start_poses.items()}}


@dataclass(frozen=True)
class ReproduceSummary(Result):
    """Chapter 3's replays of one log (``reproduce_summary.json``).  ``learned``: the sweep
    at the learned location (its ``tool_location_m``), with its feed-forward sweep;
    ``velocity_limit_speed``: the speed factor at which a joint's velocity limit clips the
    command; ``learning_duration_s`` (s) of the log (the 1x duration) and the
    ``time_saved_s`` (s) of the fastest acceptable replay; ``loess_residual_rms_rad`` (rad,
    per joint) of the LOESS fit; ``appendix_a`` (None: left out).  The JSON has the learned
    sweep's keys at its top level."""

    learned: ReplaySweep
    velocity_limit_speed: float
    learning_duration_s: float
    time_saved_s: float
    loess_residual_rms_rad: list
    appendix_a: AppendixA | None = None
    world: dict | None = None  # the world replayed on (``world_summary``)

    def as_dict(self) -> dict:
        out = {**self.learned.as_dict(),
               "velocity_limit_speed": self.velocity_limit_speed,
               "learning_duration_s": self.learning_duration_s,
               "time_saved_s": self.time_saved_s,
               "loess_residual_rms_rad": self.loess_residual_rms_rad}
        if self.appendix_a is not None:
            out["appendix_a"] = self.appendix_a.as_dict()
        if self.world is not None:
            out["world"] = self.world
        return out


@dataclass
class ReproduceResult:
    """Chapter 3's replays of one log.  ``summary`` (``reproduce_summary.json``);
    ``pose_map`` the LOESS map; ``replays`` at the learned location from
    ``replay.start_pose``; ``appendix_a`` by start pose; ``feedforward`` the same sweeps with
    tracking gain 0 (``"learned"`` and each start pose)."""

    summary: ReproduceSummary
    pose_map: LoessPoseMap
    replays: list[ReplayResult]
    appendix_a: dict[str, list[ReplayResult]]
    feedforward: dict[str, list[ReplayResult]] | None = None


def replay_sweep_summary(scenario: Scenario, results: list[ReplayResult]) -> ReplaySweep:
    """One sweep, judged: each replay's summary, the fastest acceptable speed under our
    limits and under the thesis's, and why none was under the thesis's."""
    first = results[0].summary if results else None
    thesis = fastest_acceptable_speed(results, thesis_limits=True)
    shear_limit, torque_limit = thesis_replay_limits(scenario)
    return ReplaySweep(
        speeds=[r.summary for r in results],
        start_pose=first.start_pose if first else scenario.replay.start_pose,
        tracking_gain_per_s=scenario.replay.tracking_gain_per_s,
        fastest_acceptable_speed=fastest_acceptable_speed(results),
        fastest_acceptable_speed_thesis_limits=thesis,
        thesis_shear_limit_N=shear_limit, thesis_torque_limit_Nm=torque_limit,
        thesis_limits_reason=None if thesis or first is None else
        f"no replay within |F_x| <= {shear_limit:g} N and |T_y| <= {torque_limit:g} N m: "
        f"at {first.speed:g}x it failed on {', '.join(first.failed_on_thesis_limits)} "
        f"(max |F_x| {first.max_abs_shear_N:.2f} N, "
        f"max |T_y| {first.max_abs_torque_Nm:.3f} N m)")


def with_feedforward(scenario: Scenario, tracked: list[ReplayResult],
                     feedforward: list[ReplayResult], tool_location_m: float) -> ReplaySweep:
    """The tracked sweep at ``tool_location_m`` (``replay_sweep_summary``) with the pure
    feed-forward sweep beside it (``feedforward_only``)."""
    return replace(replay_sweep_summary(scenario, tracked), tool_location_m=tool_location_m,
                   feedforward_only=replay_sweep_summary(feedforward_only(scenario), feedforward))


def reproduce(scenario: Scenario, log: InteractionLog,
              progress: Callable[[str], None] = lambda line: None,
              appendix_a: bool = True) -> ReproduceResult:
    """Fits the LOESS map of ``log``, replays it at the learned location at the scenario's
    speeds until one fails, and replays it for appendix A (contact ``replay.location_offset_m``
    towards the mount, speeds up to ``replay.thesis_max_speed``) from both start poses.
    ``appendix_a=False`` leaves appendix A out (a parameter sweep's point): the summary's
    ``appendix_a`` is then None (its JSON has no such key) and ``ReproduceResult.appendix_a``
    is empty."""
    r = scenario.replay
    pose_map = LoessPoseMap.from_log(log, r.loess_frac)
    learning_s = log.duration_s
    location = log.tool_location_m
    shear_limit, torque_limit = replay_limits(scenario)
    progress(f"replaying the map of {len(log)} recorded steps ({int(log.accepted.sum())} "
             f"accepted) until a replay fails (|F_x| <= {shear_limit:g} N, |T_y| <= "
             f"{torque_limit:g} N m, F_z within {100 * r.final_force_tolerance:.0f}%) ...")
    replays = sweep(scenario, pose_map, learning_s, r.speeds, location, progress)
    tracked = r.tracking_gain_per_s > 0
    ff_scenario = feedforward_only(scenario)
    if tracked:
        progress("the same map, pure feed-forward (replay.tracking_gain_per_s = 0) ...")
    feedforward = {"learned": sweep(ff_scenario, pose_map, learning_s, r.speeds, location,
                                    progress, label="feed-forward replay")
                   if tracked else replays}
    appendix = {}
    # The thesis replayed appendix A at 1x-4x; a scenario without such speeds gets its slowest.
    appendix_speeds = [s for s in r.speeds if s <= r.thesis_max_speed] or sorted(r.speeds)[:1]
    for start_pose in START_POSES if appendix_a else ():
        progress(f"appendix A: the same map with the contact {1e3 * r.location_offset_m:.1f} mm "
                 f"towards the mount, {start_pose} start pose ...")
        moved = with_overrides(scenario, {"replay.start_pose": start_pose})
        appendix[start_pose] = sweep(moved, pose_map, learning_s, appendix_speeds,
                                     location - r.location_offset_m, progress)
        feedforward[start_pose] = sweep(
            feedforward_only(moved), pose_map, learning_s, appendix_speeds,
            location - r.location_offset_m, progress,
            label="feed-forward replay") if tracked else appendix[start_pose]
    fastest = fastest_acceptable_speed(replays)
    summary = ReproduceSummary(
        learned=with_feedforward(scenario, replays, feedforward["learned"], location),
        velocity_limit_speed=velocity_limit_speed(
            pose_map, SigmoidForceProfile(scenario.heuristic.target_normal_force_N,
                                          learning_s, r.sigmoid_steepness),
            scenario.station.arm.joint_velocity_limit_rad_per_s),
        learning_duration_s=learning_s,
        time_saved_s=(learning_s - learning_s / fastest) if fastest else 0.0,
        loess_residual_rms_rad=pose_map.residual_rms_rad.tolist(),
        appendix_a=AppendixA(r.location_offset_m, {
            pose: with_feedforward(scenario, results, feedforward[pose],
                                   location - r.location_offset_m)
            for pose, results in appendix.items()}) if appendix_a else None,
        world=world_summary(scenario.station))
    return ReproduceResult(summary, pose_map, replays, appendix, feedforward)

