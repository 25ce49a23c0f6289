"""Thesis chapter 3: learn a controlled interaction, fit the LOESS pose map, replay it faster.

``learn``: the heuristic controller (Algorithms 1/2) on the position interface at X_w, with
its interaction log.  ``reproduce``: the LOESS map of the log's accepted points, a sigmoid
force profile of duration (learning duration / s) through it, commanded as joint velocities
(thesis 3.1.4) at speed factors s = 1, 2, 3, ... until a replay is unacceptable.
``appendix_a``: the same map replayed with the contact moved towards the mount.
"""

from __future__ import annotations

import copy
import numpy as np

from drake_clamp.experiments.interaction import InteractionResult, run_interaction
from drake_clamp.experiments.runner import Trace, run_station
from drake_clamp.learning.interaction_log import InteractionLog
from drake_clamp.learning.loess import LoessPoseMap
from drake_clamp.learning.profile import SigmoidForceProfile
from drake_clamp.scenario import START_POSES, Scenario
from drake_clamp.systems.pose_map_source import PoseMapTrajectorySource

SETTLED_WINDOW_S = 1.0
APPENDIX_A_MAX_SPEED = 4  # the thesis replayed appendix A at 1x-4x


def learn(scenario: Scenario, max_duration_s: float = 1500.0, meshcat=None) -> InteractionResult:
    """Runs the heuristic controlled interaction at ``scenario.station.tool_location_m``."""
    return run_interaction(scenario, "heuristic", max_duration_s, meshcat)


def replay_limits(scenario: Scenario) -> tuple[float, float]:
    """(|F_x| limit N, |T_y| limit N m): twice the learning thresholds (thesis 3.2)."""
    return 2 * scenario.heuristic.shear_threshold_N, 2 * scenario.heuristic.torque_threshold_Nm


def thesis_replay_limits(scenario: Scenario) -> tuple[float, float]:
    """(|F_x| N, |T_y| N m): chapter 3's own replay limits, twice its 2 N / 0.05 N m."""
    return scenario.replay.thesis_shear_limit_N, scenario.replay.thesis_torque_limit_Nm


def replay(scenario: Scenario, pose_map, duration_s: float, speed: float,
           tool_location_m: float, meshcat=None, limits: tuple[float, float] | None = None,
           make_source=PoseMapTrajectorySource,
           target_N: float | None = None) -> tuple[Trace, dict]:
    """One replay of ``pose_map`` at ``speed`` (profile of ``duration_s / speed``) on the
    velocity interface, tracked on the joint sensor and started from
    ``scenario.replay.start_pose`` (see ``ReplayConfig``).

    Judged from the connection on (its preload counts) against ``limits`` = (|F_x| N,
    |T_y| N m), by default ``replay_limits(scenario)``, and against the thesis's chapter-3
    limits (``acceptable_thesis_limits``); F_z over the last second must be within
    ``replay.final_force_tolerance`` of ``target_N`` (default the heuristic's target).
    ``make_source(pose_map, profile, start_s, **replay options)`` builds the source."""
    config = copy.deepcopy(scenario.station)
    config.tool_location_m = tool_location_m
    r = scenario.replay
    target = scenario.heuristic.target_normal_force_N if target_N is None else target_N
    profile = SigmoidForceProfile(target, duration_s / speed, r.sigmoid_steepness)
    held = {}

    def add_commander(builder, station):
        source = builder.AddNamedSystem("pose_map_source", make_source(
            pose_map, profile, r.start_s, connection_s=r.connection_s,
            connect_to_map=r.start_pose == "map", tracking_gain_per_s=r.tracking_gain_per_s,
            period_s=config.arm.command_period_s))
        builder.Connect(source.GetOutputPort("joint_velocity_command"),
                        station.diagram.GetInputPort("joint_velocity_command"))
        builder.Connect(station.diagram.GetOutputPort("joint_position_measured"),
                        source.GetInputPort("joint_position_measured"))
        held["source"] = source

    trace = run_station(config, add_commander,
                        r.start_s + r.connection_s + profile.duration_s + r.hold_s,
                        meshcat, interface="velocity")
    measured = trace["wrench_measured"][trace.time_s >= r.start_s]
    connected = trace["wrench_measured"][
        np.argmin(np.abs(trace.time_s - held["source"].profile_start_s))]
    settled = trace["wrench_measured"][trace.time_s >= trace.time_s[-1] - SETTLED_WINDOW_S]
    fraction = float(np.mean(settled[:, 0]) / target)
    result = {
        "speed": float(speed),
        "duration_s": float(profile.duration_s),
        "start_pose": r.start_pose,
        "max_abs_shear_N": float(np.max(np.abs(measured[:, 1]))),
        "max_abs_torque_Nm": float(np.max(np.abs(measured[:, 2]))),
        "connection_wrench": connected.tolist(),
        "final_normal_force_fraction": fraction,
    }
    result["force_ok"] = abs(fraction - 1) <= r.final_force_tolerance
    for suffix, (shear_limit, torque_limit) in (("", limits or replay_limits(scenario)),
                                                ("_thesis_limits", thesis_replay_limits(scenario))):
        shear_ok = result["max_abs_shear_N"] <= shear_limit
        torque_ok = result["max_abs_torque_Nm"] <= torque_limit
        if not suffix:
            result["shear_ok"], result["torque_ok"] = shear_ok, torque_ok
        result["acceptable" + suffix] = bool(shear_ok and torque_ok and result["force_ok"])
        result["failed_on" + suffix] = [name for name, ok in (
            ("shear", shear_ok), ("torque", torque_ok), ("final normal force", result["force_ok"]))
            if not ok]
    trace.extra["profile"] = profile
    trace.extra["profile_start_s"] = held["source"].profile_start_s
    return trace, result


def velocity_limit_speed(pose_map: LoessPoseMap, profile_1x: SigmoidForceProfile,
                         velocity_limit_rad_per_s) -> float:
    """The speed factor at which the replay's peak joint velocity reaches a joint's limit:
    beyond it the velocity interface clips the command and the arm leaves the learned path."""
    t = np.linspace(0.0, profile_1x.duration_s, 4001)
    velocity = pose_map.dtheta_dforce(profile_1x.force(t)) * profile_1x.rate(t)[:, None]
    peak = np.max(np.abs(velocity), axis=0)
    return float(np.min(np.asarray(velocity_limit_rad_per_s) / peak))


def reproduce(scenario: Scenario, log: InteractionLog, tool_location_m: float | None = None,
              progress=print) -> dict:
    """Fits the map of ``log`` and replays it at the scenario's speeds until one fails.

    Returns ``speeds`` (results), ``fastest_acceptable_speed`` (None if none), the map,
    the learning duration and the traces."""
    pose_map = LoessPoseMap.from_log(log, scenario.replay.loess_frac)
    learning_duration = float(log.metadata["summary"]["duration_s"])
    location = log.metadata["tool_location_m"] if tool_location_m is None else tool_location_m
    results, traces = [], []
    for speed in scenario.replay.speeds:
        trace, result = replay(scenario, pose_map, learning_duration, speed, location)
        results.append(result)
        traces.append(trace)
        progress(f"  replay {speed:g}x ({result['duration_s']:.1f} s, {result['start_pose']} start): "
                 f"max |F_x| {result['max_abs_shear_N']:.2f} N, "
                 f"max |T_y| {result['max_abs_torque_Nm']:.3f} N m, "
                 f"F_z {100 * result['final_normal_force_fraction']:.0f}% "
                 f"-> {'acceptable' if result['acceptable'] else 'unacceptable'}"
                 f"{' (also under the thesis limits)' if result['acceptable_thesis_limits'] else ''}")
        if not result["acceptable"]:
            break
    acceptable = [r["speed"] for r in results if r["acceptable"]]
    thesis = [r["speed"] for r in results if r["acceptable_thesis_limits"]]
    shear_limit, torque_limit = thesis_replay_limits(scenario)
    return {"speeds": results,
            "start_pose": scenario.replay.start_pose,
            "fastest_acceptable_speed_thesis_limits": max(thesis) if thesis else None,
            "thesis_limits": {"shear_N": shear_limit, "torque_Nm": torque_limit},
            "thesis_limits_reason": None if thesis or not results else
            f"no replay within |F_x| <= {shear_limit:g} N and |T_y| <= {torque_limit:g} N m: "
            f"at {results[0]['speed']:g}x it failed on "
            f"{', '.join(results[0]['failed_on_thesis_limits'])} (max |F_x| "
            f"{results[0]['max_abs_shear_N']:.2f} N, max |T_y| {results[0]['max_abs_torque_Nm']:.3f} N m)",
            "velocity_limit_speed": velocity_limit_speed(
                pose_map, SigmoidForceProfile(scenario.heuristic.target_normal_force_N,
                                              learning_duration, scenario.replay.sigmoid_steepness),
                scenario.station.arm.joint_velocity_limit_rad_per_s),
            "fastest_acceptable_speed": max(acceptable) if acceptable else None,
            "learning_duration_s": learning_duration,
            "tool_location_m": location,
            "map": pose_map, "traces": traces}


# ---- the command-line jobs: learn into a folder, reproduce from it --------------------------

LOG_NAME = "interaction_log.csv"


def run_learn(scenario: Scenario, out, meshcat=None, algorithm: str = "heuristic") -> dict:
    """``drake-clamp learn``: one controlled interaction at X_w, its log, summary, plot and
    Meshcat replay.  ``algorithm``: ``"heuristic"`` (Algorithms 1/2, chapter 3) or
    ``"stiffness"`` (Algorithm 3, chapter 4, in ``stiffness.variant``).  The summary
    (``learn_summary.json``) names the ``algorithm``; ``failure_reason`` is one line saying
    why a failed run stopped and what to change (empty when it succeeded)."""
    from pathlib import Path

    from drake_clamp.experiments.interaction import ALGORITHMS
    from drake_clamp.learning.interaction_log import write_log
    from drake_clamp.report import plot_wrench, prepare_report_dir, write_json

    if algorithm not in ALGORITHMS:
        raise ValueError(f"algorithm must be one of {ALGORITHMS} (got {algorithm!r})")
    out = prepare_report_dir(out)
    if meshcat is None:
        from pydrake.geometry import Meshcat, MeshcatParams
        meshcat = Meshcat(MeshcatParams(host="localhost", port=0))
    h = scenario.heuristic if algorithm == "heuristic" else scenario.stiffness
    name = ("Heuristic" if algorithm == "heuristic" else
            f"Stiffness-based ({scenario.stiffness.variant.replace('_', '-')})")
    print(f"learning ({algorithm}) at X_w = {1e3 * scenario.station.tool_location_m:.1f} mm "
          f"to {h.target_normal_force_N:g} N "
          f"(|F_x| <= {h.shear_threshold_N} N, |T_y| <= {h.torque_threshold_Nm} N m) ...",
          flush=True)
    result = run_interaction(scenario, algorithm, meshcat=meshcat)
    (out / "learn.html").write_text(meshcat.StaticHtml())
    log_path = write_log(result.log, Path(out) / LOG_NAME)
    summary = {**result.summary, "algorithm": algorithm, "log_path": str(log_path)}
    plot_wrench(result.trace, out / "learn_wrench.png",
                f"{name} controlled interaction at X_w = "
                  f"{1e3 * scenario.station.tool_location_m:.0f} mm: "
                  f"{summary['increments']} increments, {summary['corrections']} corrections, "
                f"{summary['duration_s']:.0f} s",
                bands=[h.target_normal_force_N, h.shear_threshold_N, h.torque_threshold_Nm],
                log=result.log)
    write_json(out / "learn_summary.json", summary)
    state = "succeeded" if summary["succeeded"] else f"FAILED: {summary['failure_reason']}"
    print(f"learning ({algorithm}) {state}\n  {summary['iterations']} steps "
          f"({summary['increments']} increments, {summary['corrections']} corrections) in "
          f"{summary['duration_s']:.1f} s, final F_z {summary['final_normal_force_N']:.2f} N; "
          f"log {log_path}")
    return summary


def _public(replays: dict) -> dict:
    return {k: v for k, v in replays.items() if k not in ("map", "traces")}


def run_reproduce(scenario: Scenario, from_dir, out=None) -> dict:
    """``drake-clamp reproduce``: fit the map of a learned log, replay it faster until it
    fails, and replay it with the contact moved (appendix A)."""
    from pathlib import Path

    from drake_clamp.learning.interaction_log import read_log
    from drake_clamp.report import (plot_joint_velocities, plot_loess, plot_profiles,
                                    plot_replays, prepare_report_dir, write_json)

    log = read_log(Path(from_dir) / LOG_NAME)
    out = prepare_report_dir(out if out is not None else from_dir)
    target = scenario.heuristic.target_normal_force_N
    shear_limit, torque_limit = replay_limits(scenario)
    print(f"replaying the map of {len(log)} recorded steps ({int(log.accepted.sum())} accepted) "
          f"until a replay fails (|F_x| <= {shear_limit:g} N, |T_y| <= {torque_limit:g} N m, "
          f"F_z within {100 * scenario.replay.final_force_tolerance:.0f}%) ...", flush=True)
    replays = reproduce(scenario, log)
    location = replays["tool_location_m"]
    offset = scenario.replay.location_offset_m
    altered = {}
    for start_pose in START_POSES:
        print(f"appendix A: the same map with the contact {1e3 * offset:.1f} mm towards the mount, "
              f"{start_pose} start pose ...", flush=True)
        altered_scenario = copy.deepcopy(scenario)
        altered_scenario.replay.speeds = [s for s in scenario.replay.speeds
                                          if s <= APPENDIX_A_MAX_SPEED]
        altered_scenario.replay.start_pose = start_pose
        altered[start_pose] = reproduce(altered_scenario, log, tool_location_m=location - offset)
    pose_map = replays["map"]
    start = scenario.replay.start_s
    plot_loess(pose_map, log, out / "loess_fit.png", "LOESS pose map Theta(F_z) of the accepted points")
    profiles = {r["speed"]: t.extra["profile"] for r, t in zip(replays["speeds"], replays["traces"])}
    plot_profiles(profiles, out / "profiles.png")
    fastest = replays["fastest_acceptable_speed"]
    shown = {s: p for s, p in profiles.items() if s <= 4 or s == fastest}  # thesis: 1x-4x
    plot_joint_velocities(pose_map, shown, out / "joint_velocity.png")
    plot_replays(replays["traces"], replays["speeds"], out / "replay_wrench.png", target,
                 shear_limit, torque_limit,
                 f"Replays at X_w = {1e3 * location:.1f} mm (learned there)", start)
    for start_pose, result in altered.items():
        plot_replays(result["traces"], result["speeds"], out / f"appendix_a_{start_pose}_wrench.png",
                     target, shear_limit, torque_limit,
                     f"Appendix A: replays at X_w = {1e3 * (location - offset):.1f} mm "
                     f"(learned at {1e3 * location:.1f} mm), {start_pose} start pose", start)
    if fastest is not None:
        from pydrake.geometry import Meshcat, MeshcatParams
        meshcat = Meshcat(MeshcatParams(host="localhost", port=0))
        replay(scenario, pose_map, replays["learning_duration_s"], fastest, location, meshcat)
        (out / "replay.html").write_text(meshcat.StaticHtml())
    learning_s = replays["learning_duration_s"]
    summary = {**_public(replays),
               "time_saved_s": (learning_s - learning_s / fastest) if fastest else 0.0,
               "loess_residual_rms_rad": pose_map.residual_rms_rad.tolist(),
               "appendix_a": {"location_offset_m": offset,
                              "start_poses": {pose: _public(r) for pose, r in altered.items()}}}
    write_json(out / "reproduce_summary.json", summary)
    thesis_fastest = replays["fastest_acceptable_speed_thesis_limits"]
    print("under the thesis's chapter-3 limits: " + (
        f"fastest acceptable {thesis_fastest:g}x" if thesis_fastest else replays["thesis_limits_reason"]))
    if fastest is None:
        print("no replay speed was acceptable")
    else:
        print(f"fastest acceptable replay: {fastest:g}x ({learning_s / fastest:.1f} s against "
              f"{learning_s:.1f} s of learning; {summary['time_saved_s']:.1f} s saved)")
    return summary
