"""Against what practitioners use (issue 9): the thesis's controllers, a map replay, an
admittance controller and a map with admittance feedback, on one station, one set of
limits and one sensor, against the time-optimal bound of the map's joint path.

Cases (``CASES``), each a contact location and the map that serves it:

* ``learned``: the chapter-3 LOESS map, replayed where it was learned (X_w), from
  ``replay.start_pose``;
* ``unmeasured``: chapter 5's linear-positioning GP map of ``pose_map.replay_measurements``
  locations, at ``pose_map.replay_location_m`` (never measured), from the map's own pose;
* ``shifted``: the LOESS map with the contact ``replay.location_offset_m`` towards the mount
  (appendix A), from the map's own pose.

Methods (``METHODS``): ``heuristic`` (Algorithm 2) and ``stiffness`` (Algorithm 3, the
scenario's variant) run once at the case's location; ``map`` (the replay of
``experiments.replay``), ``admittance`` (``systems.admittance``, tuned once on the contact
stiffness measured at X_w) and ``map_admittance`` (the map's joint velocities as
feed-forward, no joint-sensor tracking, plus the admittance on the wrench error) are swept
over ``control.speeds`` until one is unacceptable.  A sweep's speed s means the force
profile takes (the case's 1x duration) / s: the learning run's duration for the LOESS
cases, ``pose_map.measurement_duration_s`` for the GP case.

Every run is on the nominal station (no trial variation, the same seeded sensor noise) and
judged as the replays are (``replay.judge``: peak |F_x| and |T_y| from the
start, final F_z over the last second within ``replay.final_force_tolerance``), and timed
by ``time_to_target``.  Nothing here writes files.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Callable

import numpy as np

from drake_clamp.experiments.campaign import LOCAL, Backend, run_tasks
from drake_clamp.experiments.chapter5 import candidates_m, measure_location
from drake_clamp.experiments.contact_stiffness import tool_contact_stiffness
from drake_clamp.experiments.interaction import run_interaction
from drake_clamp.experiments.replay import judge, replay, replay_limits
from drake_clamp.experiments.runner import run_station
from drake_clamp.experiments.time_optimal import time_optimal_traversal
from drake_clamp.learning.gp_pose_map import GpPoseMap, PoseMapAtLocation
from drake_clamp.learning.loess import LoessPoseMap
from drake_clamp.learning.profile import SigmoidForceProfile
from drake_clamp.scenario import Scenario
from drake_clamp.systems.admittance import AdmittanceGains, add_admittance, admittance_gains
from drake_clamp.systems.pose_map_source import GpPoseMapTrajectorySource, PoseMapTrajectorySource

CASES = ("learned", "unmeasured", "shifted")
METHODS = ("heuristic", "stiffness", "map", "admittance", "map_admittance")
SWEPT = ("map", "admittance", "map_admittance")


@dataclass
class ControlCase:
    """One case: the contact at ``location_m`` (m), the ``pose_map`` that serves it (any
    ``theta``/``dtheta_dforce`` map), its 1x profile duration (s), the start pose of the
    map-driven methods and whether the map is a GP (``PoseMapAtLocation``)."""

    name: str
    location_m: float
    pose_map: object
    duration_1x_s: float
    start_pose: str
    gp: bool


@dataclass
class ControlRun:
    """One run: ``row`` (the JSON row: ``method``, ``case``, ``speed``, ``time_to_target_s``,
    ``max_abs_shear_N``, ``max_abs_torque_Nm``, ``final_normal_force_fraction``,
    ``acceptable`` and what failed), and for plots the measured wrench [F_z, F_x, T_y] (n, 3)
    at ``time_s`` (n,), s since the run's motion started."""

    row: dict
    time_s: np.ndarray
    wrench: np.ndarray


def time_to_target(time_s, force_N, start_s: float, target_N: float, tolerance: float) -> float | None:
    """The time (s, from ``start_s``) after which the normal force stays within
    ``tolerance`` (a fraction) of ``target_N`` to the end of the run; None if it never
    enters the band for good."""
    time_s, force_N = np.asarray(time_s), np.asarray(force_N)
    outside = np.flatnonzero(np.abs(force_N - target_N) > tolerance * target_N)
    if len(outside) == 0:
        return 0.0
    last = outside[-1]
    if last == len(force_N) - 1:
        return None
    return float(max(time_s[last + 1] - start_s, 0.0))


def build_cases(scenario: Scenario, backend: Backend = LOCAL,
                progress: Callable[[str], None] = lambda line: None) -> tuple[list[ControlCase], object]:
    """The three cases: learns at X_w with the heuristic (its log's LOESS map) and measures
    the linear-positioning locations for the GP map (on ``backend``).  Returns the cases and the learning
    run (an ``InteractionResult``: the ``learned`` case's heuristic run, reused as such)."""
    x_w = scenario.station.tool_location_m
    r, c = scenario.replay, scenario.pose_map
    progress(f"  learning at X_w = {1e3 * x_w:.1f} mm (heuristic) ...")
    learned = run_interaction(scenario, "heuristic")
    if not learned.summary["succeeded"]:
        raise RuntimeError(f"the learning run at X_w failed: {learned.summary['failure_reason']}")
    loess = LoessPoseMap.from_log(learned.log, r.loess_frac)
    locations = candidates_m(scenario)[:c.replay_measurements]  # linear positioning
    progress(f"  measuring {', '.join(f'{1e3 * x:.0f}' for x in locations)} mm for the "
             f"linear-positioning GP map ({backend.description}) ...")
    measured = run_tasks(measure_location, [(scenario, x, scenario.station.sensor.seed + k)
                                            for k, x in enumerate(locations)],
                         backend, "GP map measurements")
    gp = GpPoseMap.fit(np.concatenate([m["force_N"] for m in measured]),
                       np.concatenate([np.full(len(m["force_N"]), m["location_m"]) for m in measured]),
                       np.concatenate([m["theta_rad"] for m in measured]))
    at = PoseMapAtLocation(gp, c.replay_location_m, scenario.stiffness.target_normal_force_N)
    cases = [ControlCase("learned", x_w, loess, learned.log.duration_s, r.start_pose, False),
             ControlCase("unmeasured", c.replay_location_m, at, c.measurement_duration_s, "map", True),
             ControlCase("shifted", x_w - r.location_offset_m, loess, learned.log.duration_s,
                         "map", False)]
    return cases, learned


def _at(scenario: Scenario, case: ControlCase) -> Scenario:
    moved = copy.deepcopy(scenario)
    moved.station.tool_location_m = case.location_m
    moved.replay.start_pose = case.start_pose
    return moved


def _target(scenario: Scenario, case: ControlCase) -> float:
    return (scenario.stiffness if case.gp else scenario.heuristic).target_normal_force_N


def _row(scenario, case, method, speed, summary, trace, start_s) -> ControlRun:
    target = _target(scenario, case)
    reached = time_to_target(trace.time_s, trace["wrench_measured"][:, 0], start_s, target,
                             scenario.replay.final_force_tolerance)
    row = {"method": method, "case": case.name, "speed": speed, "time_to_target_s": reached,
           **{k: summary[k] for k in ("max_abs_shear_N", "max_abs_torque_Nm",
                                      "final_normal_force_fraction", "acceptable", "failed_on")}}
    if reached is None and row["acceptable"]:
        row["acceptable"], row["failed_on"] = False, row["failed_on"] + ["never settled"]
    keep = trace.time_s >= start_s - 1.0
    return ControlRun(row, trace.time_s[keep] - start_s, trace["wrench_measured"][keep])


def interaction_run(scenario: Scenario, case: ControlCase, algorithm: str,
                    result=None) -> ControlRun:
    """The heuristic or stiffness-based interaction at the case's location (``result``: an
    ``InteractionResult`` already run there), judged as a replay: its peaks from its start,
    its final F_z against the target."""
    moved = _at(scenario, case)
    result = result or run_interaction(moved, algorithm)
    config = moved.heuristic if algorithm == "heuristic" else moved.stiffness
    s = result.summary
    target = _target(scenario, case)
    shear_limit, torque_limit = replay_limits(scenario)
    fraction = s["final_normal_force_N"] / target
    force_ok = abs(fraction - 1) <= scenario.replay.final_force_tolerance
    failed = [name for name, ok in (("shear", s["max_abs_shear_N"] <= shear_limit),
                                    ("torque", s["max_abs_torque_Nm"] <= torque_limit),
                                    ("final normal force", force_ok),
                                    (s["failure_reason"], s["succeeded"])) if not ok]
    summary = {"max_abs_shear_N": s["max_abs_shear_N"], "max_abs_torque_Nm": s["max_abs_torque_Nm"],
               "final_normal_force_fraction": fraction, "acceptable": not failed,
               "failed_on": failed}
    return _row(scenario, case, algorithm, None, summary, result.trace, config.start_s)


def admittance_run(scenario: Scenario, case: ControlCase, speed: float, gains: AdmittanceGains,
                   with_map: bool, meshcat=None) -> ControlRun:
    """Admittance alone (from the seated pose) or with the case's map as feed-forward (from
    the case's start pose), on a sigmoid of (1x duration) / ``speed``."""
    moved = _at(scenario, case)
    r = moved.replay
    target = _target(scenario, case)
    profile = SigmoidForceProfile(target, case.duration_1x_s / speed, r.sigmoid_steepness)
    profile_start = r.start_s + (r.connection_s if with_map and case.start_pose == "map" else 0.0)
    config = copy.deepcopy(moved.admittance)
    config.start_s = profile_start

    def add_commander(builder, station):
        controller, _ = add_admittance(builder, station, config, gains, profile, feedforward=with_map)
        if with_map:
            make = GpPoseMapTrajectorySource if case.gp else PoseMapTrajectorySource
            source = builder.AddNamedSystem("pose_map_source", make(
                case.pose_map, profile, r.start_s, connection_s=r.connection_s,
                connect_to_map=case.start_pose == "map", tracking_gain_per_s=0.0,
                period_s=station.config.arm.command_period_s))
            builder.Connect(station.diagram.GetOutputPort("joint_position_measured"),
                            source.GetInputPort("joint_position_measured"))
            builder.Connect(source.GetOutputPort("joint_velocity_command"),
                            controller.GetInputPort("joint_velocity_feedforward"))

    trace = run_station(moved.station, add_commander, profile_start + profile.duration_s + r.hold_s,
                        meshcat, interface="velocity",
                        recording_fps=scenario.visualization.recording_fps,
                        safety=scenario.safety)
    summary = judge(moved, trace, profile, profile_start, speed, target, replay_limits(scenario))
    return _row(scenario, case, "map_admittance" if with_map else "admittance", float(speed),
                summary, trace, profile_start)


def map_run(scenario: Scenario, case: ControlCase, speed: float, meshcat=None) -> ControlRun:
    """The map replayed (``experiments.replay``) from the case's start pose."""
    moved = _at(scenario, case)
    result = replay(moved, case.pose_map, case.duration_1x_s, speed, case.location_m, meshcat,
                    limits=replay_limits(scenario),
                    make_source=GpPoseMapTrajectorySource if case.gp else PoseMapTrajectorySource,
                    target_N=_target(scenario, case))
    return _row(scenario, case, "map", float(speed), result.summary, result.trace,
                result.profile_start_s)


def method_runs(scenario: Scenario, case: ControlCase, method: str, gains: AdmittanceGains,
                speeds) -> list[ControlRun]:
    """One method on one case: a sweep (``SWEPT``) or one interaction run (a campaign task)."""
    if method in SWEPT:
        return sweep_method(scenario, case, method, gains, speeds)
    return [interaction_run(scenario, case, method)]


def sweep_method(scenario: Scenario, case: ControlCase, method: str, gains: AdmittanceGains,
                 speeds) -> list[ControlRun]:
    """``method`` (one of ``SWEPT``) at rising ``speeds`` until a run is unacceptable."""
    runs = []
    for speed in speeds:
        run = (map_run(scenario, case, speed) if method == "map" else
               admittance_run(scenario, case, speed, gains, with_map=method == "map_admittance"))
        runs.append(run)
        if not run.row["acceptable"]:
            break
    return runs


@dataclass
class ControlComparison:
    """The comparison.  ``summary``: the JSON (``rows``, ``time_optimal_bound_s``,
    ``fastest``, the gains and the contact stiffness they were tuned on, the limits);
    ``runs`` every run, by (method, case); ``cases`` the cases."""

    summary: dict
    runs: dict[tuple[str, str], list[ControlRun]]
    cases: list[ControlCase]
    gains: AdmittanceGains


def compare_control(scenario: Scenario, backend: Backend = LOCAL, speeds=None,
                    progress: Callable[[str], None] = lambda line: None) -> ControlComparison:
    """Every method on every case (module docstring); ``speeds`` default ``control.speeds``;
    the GP map's measurements and the method x case runs on ``backend``.

    Every run, the learning and the GP measurements included, is on the nominal station
    (``variation`` off): the replays and the admittance runs have no trial draw, and a
    re-clamped guide under the interactions alone would compare them on different stations
    (and put the learned map off its own location).  The seeded sensor noise stays."""
    scenario = copy.deepcopy(scenario)
    scenario.variation.enabled = False
    speeds = list(scenario.control.speeds if speeds is None else speeds)
    progress("identifying the tool-frame contact stiffness at X_w (three probe moves) ...")
    stiffness = tool_contact_stiffness(scenario)
    gains = admittance_gains(scenario.admittance, stiffness)
    progress(f"  diag K = {np.round(np.diag(stiffness), 1).tolist()} (N/m, N/m, N m/rad); "
             f"admittance critically damped at {gains.bandwidth_rad_per_s:g} rad/s")
    cases, learned = build_cases(scenario, backend, progress)
    by_name = {case.name: case for case in cases}
    tasks = [(method, case.name) for case in cases for method in METHODS
             if not (method == "heuristic" and case.name == "learned")]
    progress(f"  {len(tasks)} method x case runs and sweeps on {backend.description} ...")
    runs: dict[tuple[str, str], list[ControlRun]] = {}
    results = run_tasks(method_runs, [(scenario, by_name[name], method, gains, speeds)
                                      for method, name in tasks],
                        backend, "method x case runs")
    for (method, name), result in zip(tasks, results):
        runs[(method, name)] = result
        best = _fastest(result)
        progress(f"  {method} / {name}: {len(result)} run(s), fastest acceptable "
                 + ("none" if best is None else f"{best:.1f} s"))
    # The learning run is the learned case's heuristic run: the same station, seed and code.
    runs[("heuristic", "learned")] = [interaction_run(scenario, by_name["learned"], "heuristic",
                                                      learned)]
    bounds = {case.name: time_optimal_traversal(
        case.pose_map, (0.0, _target(scenario, case)), scenario=scenario).duration_s for case in cases}
    rows = [run.row for method in METHODS for case in CASES for run in runs[(method, case)]]
    shear_limit, torque_limit = replay_limits(scenario)
    summary = {
        "rows": rows,
        "time_optimal_bound_s": bounds,
        "fastest": {method: {case: _fastest(runs[(method, case)]) for case in CASES}
                    for method in METHODS},
        "cases": {case.name: {"location_m": case.location_m, "start_pose": case.start_pose,
                              "duration_1x_s": case.duration_1x_s,
                              "map": "gp_linear" if case.gp else "loess"} for case in cases},
        "speeds": speeds,
        "limits": {"shear_N": shear_limit, "torque_Nm": torque_limit,
                   "final_force_tolerance": scenario.replay.final_force_tolerance},
        "contact_stiffness_tool": stiffness.tolist(),
        "admittance_gains": {"mass": gains.mass, "damping": gains.damping, "spring": gains.spring,
                             "bandwidth_rad_per_s": gains.bandwidth_rad_per_s},
        "learning_duration_s": learned.summary["duration_s"],
        "trial_variation": False,
    }
    return ControlComparison(summary, runs, cases, gains)


def _fastest(runs: list[ControlRun]) -> float | None:
    times = [r.row["time_to_target_s"] for r in runs if r.row["acceptable"]]
    return min(times) if times else None
