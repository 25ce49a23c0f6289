"""Thesis chapter 5: a GP pose map over force and location, measurement locations chosen by
active learning (Algorithm 4) or in order (linear positioning), and fast replays at a
location never measured.

A measurement at X_w is the stiffness-based interaction (section 5.1.2) from 0 to 10 N in
increments of dF_n = 0.5 N, the station in its initial pose for X_w; its settled accepted
poses (``InteractionLog.settled_poses``) are the samples of Theta(F_z, X_w).  Measuring every candidate once gives a ground truth the
thesis did not have; it is cached on disk and used as the measurement each strategy gets
when it asks for a location (the same simulation either way).  The ground truth also
measures the evaluation locations (``pose_map.evaluation_locations_m``, none of them a
candidate, each its own simulation); the true error of every map, of both strategies and
at every J, is scored there and nowhere else.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
from joblib import Parallel, delayed

from drake_clamp.experiments.chapter3 import replay, velocity_limit_speed
from drake_clamp.experiments.interaction import run_interaction
from drake_clamp.learning.active import learn_pose_map
from drake_clamp.learning.gp_pose_map import GpPoseMap, PoseMapAtLocation, station_signature
from drake_clamp.learning.profile import SigmoidForceProfile
from drake_clamp.scenario import START_POSES, Scenario
from drake_clamp.systems.pose_map_source import GpPoseMapTrajectorySource

GROUND_TRUTH = "ground_truth.npz"


def candidates_m(scenario: Scenario) -> list[float]:
    return scenario.pose_map.candidate_locations_m()


def evaluation_m(scenario: Scenario) -> list[float]:
    return [round(float(x), 6) for x in scenario.pose_map.evaluation_locations_m]


def force_levels_N(scenario: Scenario) -> np.ndarray:
    c = scenario.pose_map
    K = int(round(scenario.stiffness.target_normal_force_N / c.normal_force_increment_N))
    return np.arange(K + 1) * c.normal_force_increment_N


def measure_location(scenario: Scenario, location_m: float, seed: int | None = None) -> dict:
    """The stiffness-based measurement at ``location_m``: accepted (F_z, theta) samples.
    ``seed`` (default the scenario's sensor seed) draws the noise and the trial variation:
    give each measurement its own, as each re-clamping of the guide is its own."""
    config = copy.deepcopy(scenario)
    config.station.tool_location_m = location_m
    config.stiffness.normal_force_increment_N = scenario.pose_map.normal_force_increment_N
    result = run_interaction(config, "stiffness", seed=seed)
    log = result.log
    keep = log.settled_poses
    return {"location_m": location_m, "force_N": log.wrench[keep, 0], "theta_rad": log.theta[keep],
            "succeeded": result.summary["succeeded"],
            "failure_reason": result.summary["failure_reason"],
            "iterations": result.summary["iterations"]}


def ground_truth(scenario: Scenario, folder: Path, jobs: int = 2, progress=None) -> dict:
    """All candidates and all evaluation locations measured once each, cached in
    ``folder/ground_truth.npz`` (reused while the station, the stiffness-based interaction,
    the candidates, the evaluation locations, dF_n, the trial variation and the seed are
    unchanged).  Each location is measured with its own seed (the scenario's plus its
    index), as each re-clamping of the guide is its own.  ``samples`` holds both, keyed by
    location (the two sets are disjoint)."""
    progress = progress or (lambda line: print(line, flush=True))
    key = json.dumps({"station": station_signature(scenario.station),
                      "location": scenario.station.tool_location_m,
                      "stiffness": vars(scenario.stiffness),
                      "candidates_m": candidates_m(scenario),
                      "evaluation_m": evaluation_m(scenario),
                      "increment_N": scenario.pose_map.normal_force_increment_N,
                      "variation": vars(scenario.variation), "seed": scenario.station.sensor.seed},
                     sort_keys=True, default=str)
    path = folder / GROUND_TRUTH
    if path.is_file():
        with np.load(path, allow_pickle=False) as data:
            if str(data["key"]) == key:
                progress(f"  ground truth: reusing {path}")
                return _unpack(data)
    locations, evaluation = candidates_m(scenario), evaluation_m(scenario)
    every = locations + evaluation
    progress(f"  ground truth: measuring {len(locations)} candidate and {len(evaluation)} "
             f"evaluation locations on {jobs} jobs ...")
    results = []
    for done, result in enumerate(Parallel(n_jobs=jobs, return_as="generator")(
            delayed(measure_location)(scenario, x, scenario.station.sensor.seed + k)
            for k, x in enumerate(every)), start=1):
        results.append(result)
        kind = "candidate" if done <= len(locations) else "evaluation"
        progress(f"  [{done}/{len(every)}] X_w = {1e3 * result['location_m']:.0f} mm ({kind}): "
                 f"{'ok' if result['succeeded'] else 'FAILED: ' + result['failure_reason']}, "
                 f"{len(result['force_N'])} poses")
    arrays = {"key": np.array(key), "locations": np.array(locations),
              "succeeded": np.array([r["succeeded"] for r in results[:len(locations)]]),
              "evaluation_locations": np.array(evaluation),
              "evaluation_succeeded": np.array([r["succeeded"] for r in results[len(locations):]])}
    for k, r in enumerate(results[:len(locations)]):
        arrays[f"force_{k}"] = r["force_N"]
        arrays[f"theta_{k}"] = r["theta_rad"]
    for k, r in enumerate(results[len(locations):]):
        arrays[f"evaluation_force_{k}"] = r["force_N"]
        arrays[f"evaluation_theta_{k}"] = r["theta_rad"]
    np.savez(path, **arrays)
    with np.load(path, allow_pickle=False) as data:
        return _unpack(data)


def _unpack(data) -> dict:
    locations = [float(x) for x in data["locations"]]
    evaluation = [float(x) for x in data["evaluation_locations"]]
    samples = {x: (np.array(data[f"force_{k}"]), np.array(data[f"theta_{k}"]))
               for k, x in enumerate(locations)}
    samples.update({x: (np.array(data[f"evaluation_force_{k}"]),
                        np.array(data[f"evaluation_theta_{k}"]))
                    for k, x in enumerate(evaluation)})
    return {"locations": locations, "succeeded": [bool(s) for s in data["succeeded"]],
            "evaluation_locations": evaluation,
            "evaluation_succeeded": [bool(s) for s in data["evaluation_succeeded"]],
            "samples": samples}


def true_pose(truth: dict, location_m: float, forces_N) -> np.ndarray:
    """The measured angles at ``location_m`` interpolated at ``forces_N`` (n, 3)."""
    F, theta = truth["samples"][location_m]
    order = np.argsort(F)
    return np.column_stack([np.interp(forces_N, F[order], theta[order, j]) for j in range(3)])


def run_pose_map(scenario: Scenario, out, jobs: int = 2) -> dict:
    """``drake-clamp pose-map``: both strategies, their sigma_bar and true errors against J,
    and replays at the unmeasured location with the J-measurement maps."""
    from drake_clamp.report import prepare_report_dir, write_json
    from drake_clamp.station.station import check_reach

    check_reach(scenario)  # every location reachable and on the beam, before any simulation
    out = prepare_report_dir(out)
    c = scenario.pose_map
    truth = ground_truth(scenario, out, jobs)
    forces = force_levels_N(scenario)
    signature = station_signature(scenario.station)

    def measure(x):
        return truth["samples"][x]

    summary = {"strategies": {}, "replay_location_m": c.replay_location_m,
               "replay_start_pose": scenario.replay.start_pose,
               "evaluation_locations_mm": [1e3 * x for x in truth["evaluation_locations"]],
               "ground_truth_all_succeeded": all(truth["succeeded"])
               and all(truth["evaluation_succeeded"])}
    runs = {}
    for strategy in ("active", "linear"):
        print(f"{strategy} learning ...", flush=True)
        run = learn_pose_map(measure, truth["locations"], forces, strategy, c.epsilon_rad,
                             c.max_measurements, truth=lambda x, f: true_pose(truth, x, f),
                             station=signature, evaluation_m=truth["evaluation_locations"])
        runs[strategy] = run
        print(f"  sequence {[round(1e3 * x) for x in run.sequence_m]} mm; sigma_bar "
              f"{[round(s, 4) for s in run.sigma_bar_rad]} rad; epsilon reached at J = "
              f"{run.measurements_to_epsilon}")
        print(f"  on the evaluation set: true max error "
              f"{[round(e, 4) for e in run.true_max_error_rad]} rad; 2 x predicted std "
              f"{[round(2 * s, 4) for s in run.sigma_bar_evaluation_rad]} rad", flush=True)
        J = min(c.replay_measurements, len(run.maps))
        pose_map = run.maps[J - 1]
        pose_map.save(out / f"pose_map_{strategy}_J{J}.joblib")
        by_start_pose = {pose: _replay_sweep(scenario, pose_map, pose) for pose in START_POSES}
        replays, traces = by_start_pose[scenario.replay.start_pose]
        at = PoseMapAtLocation(pose_map, c.replay_location_m, scenario.stiffness.target_normal_force_N)
        limit_speed = velocity_limit_speed(
            at, SigmoidForceProfile(scenario.stiffness.target_normal_force_N,
                                    c.measurement_duration_s, scenario.replay.sigmoid_steepness),
            scenario.station.arm.joint_velocity_limit_rad_per_s)
        summary["strategies"][strategy] = {
            "sequence_mm": [1e3 * x for x in run.sequence_m],
            "sigma_bar_rad": run.sigma_bar_rad,
            "measurements_to_epsilon": run.measurements_to_epsilon,
            "true_max_error_rad": run.true_max_error_rad,
            "true_rms_error_rad": run.true_rms_error_rad,
            "sigma_bar_evaluation_rad": run.sigma_bar_evaluation_rad,
            "within_2sigma": run.within_2sigma,
            "noise_std_rad": run.noise_std_rad,
            "replay_map_measurements": J,
            "replay_location_measured": any(abs(x - c.replay_location_m) < 1e-9
                                            for x in run.sequence_m[:J]),
            "replay": replays,
            "fastest_acceptable_speed": _fastest(replays),
            "replays_by_start_pose": {pose: results for pose, (results, _) in by_start_pose.items()},
            "fastest_acceptable_speed_by_start_pose": {
                pose: _fastest(results) for pose, (results, _) in by_start_pose.items()},
            "velocity_limit_speed": limit_speed,
            "kernels": pose_map.kernels(),
        }
        summary["strategies"][strategy]["_traces"] = traces
    active = summary["strategies"]["active"]["measurements_to_epsilon"]
    linear = summary["strategies"]["linear"]["measurements_to_epsilon"]
    summary["measurement_saving_percent"] = (100.0 * (linear - active) / linear
                                             if active and linear else None)
    _plots(scenario, summary, runs, out)
    for s in summary["strategies"].values():
        s.pop("_traces")
    write_json(out / "pose_map_summary.json", summary)
    return summary


def _fastest(results: list[dict]):
    return max((r["speed"] for r in results if r["acceptable"]), default=None)


def _replay_sweep(scenario: Scenario, gp: GpPoseMap, start_pose: str) -> tuple[list[dict], list]:
    """Replays of ``gp`` at the replay location at rising speed until one is unacceptable,
    started from ``start_pose``."""
    c = scenario.pose_map
    target = scenario.stiffness.target_normal_force_N
    at = PoseMapAtLocation(gp, c.replay_location_m, target)
    scenario = copy.deepcopy(scenario)
    scenario.replay.start_pose = start_pose

    def source(pose_map, profile, start_s, **replay_options):
        return GpPoseMapTrajectorySource(pose_map, profile, start_s, **replay_options)

    results, traces = [], []
    for speed in c.replay_speeds:
        trace, result = replay(scenario, at, c.measurement_duration_s, speed, c.replay_location_m,
                               limits=(c.shear_limit_N, c.torque_limit_Nm), make_source=source,
                               target_N=target)
        result["predicted_std_max_rad"] = float(at.std_grid_rad.max())
        results.append(result)
        traces.append(trace)
        print(f"  replay at {1e3 * c.replay_location_m:.0f} mm, {start_pose} start, {speed:g}x "
              f"({result['duration_s']:.1f} s): max |F_x| {result['max_abs_shear_N']:.2f} N, "
              f"max |T_y| {result['max_abs_torque_Nm']:.3f} N m, "
              f"F_z {100 * result['final_normal_force_fraction']:.0f}% -> "
              f"{'acceptable' if result['acceptable'] else 'unacceptable'}", flush=True)
        if not result["acceptable"]:
            break
    return results, traces


def _plots(scenario, summary, runs, out: Path) -> None:
    from drake_clamp.report import plot_replays, plot_sigma_bar

    c = scenario.pose_map
    plot_sigma_bar(runs, c.epsilon_rad, out / "sigma_bar.png")
    for strategy, s in summary["strategies"].items():
        plot_replays(s["_traces"], s["replay"], out / f"replay_{strategy}.png",
                     scenario.stiffness.target_normal_force_N, c.shear_limit_N, c.torque_limit_Nm,
                     f"{strategy} map (J = {s['replay_map_measurements']}) replayed at "
                     f"X_w = {1e3 * c.replay_location_m:.0f} mm, {scenario.replay.start_pose} "
                     "start pose", scenario.replay.start_s)
