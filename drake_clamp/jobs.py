"""The jobs the command line runs: each runs experiments (``drake_clamp.experiments``, which
return results and write nothing) and writes what a user reads (``drake_clamp.report``) into
a report folder, printing progress as it goes.  Each returns the JSON summary that
``--json`` writes.

Before any job starts, ``preflight`` checks everything the command was given (its options,
the scenario's locations, every path it will write) and makes its report folder; what it
refuses is a ``drake_clamp.errors.UserError`` (one line, exit status 2).
"""

from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from drake_clamp.errors import OptionError  # the options' error, named here too as before
from drake_clamp.experiments.campaign import LOCAL, Backend
from drake_clamp.report.output import (offline_meshcat, prepare_report_dir, say, write_json,
                                       write_meshcat_html)
from drake_clamp.scenario import Scenario

if TYPE_CHECKING:
    from drake_clamp.experiments.calibration import Calibration
    from drake_clamp.experiments.chapter4 import CampaignSummary
    from drake_clamp.experiments.chapter5 import PoseMapSummary
    from drake_clamp.experiments.control import ControlSummary
    from drake_clamp.experiments.drill_through import DrillCampaign
    from drake_clamp.experiments.push import PushSummary

LOG_NAME = "interaction_log.csv"
GROUND_TRUTH_NAME = "ground_truth.npz"


# ---- before anything runs --------------------------------------------------------------------

# The commands that simulate at chapter 5's locations (fidelity: the GP's measured locations
# and 355 mm): each location must be on the beam and within reach.
REACH_CHECKED = ("pose-map", "compare-control", "demo", "fidelity")


def _at_least(option: str, value: int | None, least: int, why: str = "") -> None:
    if value is not None and value < least:
        raise OptionError(f"{option}: must be at least {least}{why} (got {value})")


def preflight(command: str, scenario: Scenario, *, out: str | Path | None = None,
              json_path: str | Path | None = None, html_path: str | Path | None = None,
              trials: int | None = None, heuristic_trials: int | None = None,
              repeats: int | None = None, backend: Backend | None = None, sweep=None):
    """Everything ``command`` was given, checked before it simulates anything, in this order:
    the counts (``--trials``, ``--heuristic-trials``, ``--repeats``), the paths it will write
    (``json_path``, ``html_path``), the scenario's chapter-5 locations (``REACH_CHECKED``),
    a sweep's grid (``sweep``: ``plan_sweep``'s arguments as a dict; every point's scenario
    built and validated), the Dask scheduler of ``backend`` (reached) and last the report
    folder ``out`` (made, so that a folder that cannot be made stops here; ``reproduce``'s
    only checked).  The hardware commands check their own files and options
    (``drake_clamp.hardware``) before they read anything.  Raises a ``UserError`` naming what it refuses; returns the sweep's plan
    (None for the other commands)."""
    from drake_clamp.report.output import check_output_dir, check_output_file
    from drake_clamp.station.station import check_reach

    _at_least("--trials", trials, 2, ", for a standard deviation")
    _at_least("--heuristic-trials", heuristic_trials, 1)
    _at_least("--repeats", repeats, 1)
    if json_path:
        check_output_file(json_path, "--json")
    if html_path:
        check_output_file(html_path, "--html")
    if command in REACH_CHECKED:
        check_reach(scenario)
    plan = plan_sweep(scenario, **sweep) if command == "sweep" else None
    if backend is not None and backend.scheduler:
        reach_scheduler(backend.scheduler)
    if command == "reproduce":  # made by the job, once the log has been read
        check_output_dir(out)
    elif out is not None and command != "diagram":  # a diagram goes into any folder
        prepare_report_dir(out)
    return plan


def reach_scheduler(address: str) -> None:
    """Connects to the Dask scheduler at ``address`` (``campaign.SCHEDULER_TIMEOUT_S``) and
    says how many workers it has; an ``OptionError`` if nothing answers there."""
    from drake_clamp.experiments.campaign import SchedulerError, connect

    try:
        client = connect(address)
    except SchedulerError as error:
        raise OptionError(f"--scheduler: {error}") from None
    try:
        threads = client.nthreads()
    finally:
        client.close()
    say(f"Dask scheduler {address}: {len(threads)} worker(s), {sum(threads.values())} "
        "thread(s)" + ("" if threads else "; the campaign waits until a worker connects "
                       f"(dask worker {address} --nthreads 1)"))


# ---- the station ---------------------------------------------------------------------------

def calibrate(scenario: Scenario) -> Calibration:
    """The four stiffnesses by probe loads, printed as a table."""
    from drake_clamp.experiments.calibration import measure_spatial_stiffness, measure_stiffness
    from drake_clamp.report.markdown import calibration_table

    if scenario.station.kind == "spatial":
        say("calibrating the spatial station: tool, workpiece and beam probes ...")
        spatial = measure_spatial_stiffness(scenario.station)
        say(f"workpiece normal (N/mm): {spatial.workpiece_normal_N_per_mm} (theory "
            f"{spatial.workpiece_normal_analytic_N_per_mm}); beam torsion "
            f"{spatial.torsion_Nm_per_rad:.3f} N m/rad (G J / L {spatial.torsion_analytic_Nm_per_rad:.3f})")
        return spatial
    say("calibrating: four probe simulations ...")
    summary = measure_stiffness(scenario.station)
    say(calibration_table(summary))
    return summary


def push(scenario: Scenario, meshcat=None) -> PushSummary:
    """The scripted push along the tool axis; its figures printed."""
    from drake_clamp.experiments.push import push_summary, run_push

    trace = run_push(scenario.station, scenario.push, meshcat,
                     recording_fps=scenario.visualization.recording_fps)
    summary = push_summary(trace, scenario.push)
    if scenario.station.kind == "spatial":
        say(f"push (spatial): F_z {summary.final_normal_force_N:.2f} N, max |F_x|, |F_y| "
            f"{summary.max_abs_shear_N} N, max |T_x|, |T_y|, |T_z| {summary.max_abs_torque_Nm} N m")
        return summary
    say(push_line(summary))
    return summary


def push_line(summary: PushSummary) -> str:
    return (f"push: F_z {summary.final_normal_force_N:.2f} N, max |F_x| "
            f"{summary.max_abs_shear_N:.2f} N, max |T_y| {summary.max_abs_torque_Nm:.3f} N m, "
            f"guide deflection {1e3 * summary.final_beam_deflection_m:.1f} mm, "
            f"real-time factor {summary.realtime_factor:.1f}")


def bench(scenario: Scenario, repeats: int):
    """Real-time factors of the bare plant, the station and the closed loop, side by side,
    and the closed loop's cost breakdown (``experiments.bench.BenchSummary``), on the planar
    station and, in the same run, on the spatial one."""
    from drake_clamp.experiments.bench import COST_UNIT, RUNS, benchmark

    say(f"benchmarking: bare plant, station and closed loop, planar and spatial, {repeats} "
        f"runs each ...")
    summary = benchmark(scenario, repeats=repeats)
    spatial = summary.spatial
    say(f"{'real-time factor':30s} {'planar':>7s} {'spatial':>8s}  cost ratio spatial/planar "
        f"(spatial: {spatial.workpiece})")
    rows = (("bare plant (C++ only)", "realtime_factor_bare_plant"),
            ("station (scripted push)", "realtime_factor_station"),
            ("Python controller in loop", "realtime_factor_closed_loop"))
    for (label, field), run in zip(rows, RUNS):
        say(f"  {label:28s} {getattr(summary, field):7.1f} {getattr(spatial, field):8.1f}  "
            f"{summary.spatial_to_planar_cost_ratio[run]:5.2f}")
    say(f"closed-loop cost ratio to the bare plant: {summary.closed_loop_cost_ratio:.2f} planar, "
        f"{spatial.closed_loop_cost_ratio:.2f} spatial  ({summary.machine})")
    say(f"where the closed loop's time goes ({COST_UNIT}):")
    say(f"  {'':26s} {'planar':>7s} {'spatial':>8s}")
    for (name, value), (_, spatial_value) in zip(summary.cost_breakdown.parts(),
                                                 spatial.cost_breakdown.parts()):
        say(f"  {name:26s} {value:7.1f} {spatial_value:8.1f}")
    return summary


def diagram(scenario: Scenario, out: Path) -> list[Path]:
    """The station Diagram's Graphviz picture (``station.dot``, ``station.svg``)."""
    from drake_clamp.diagrams import write_station_diagram

    paths = write_station_diagram(scenario.station, Path(out))
    for path in paths:
        say(f"wrote {path}")
    return paths


# ---- chapter 3 -----------------------------------------------------------------------------

def learn(scenario: Scenario, out: Path, algorithm: str = "heuristic", meshcat=None,
          wording=None, robot: str | None = None, lcm_url: str | None = None) -> dict:
    """One controlled interaction at X_w into ``out``: ``interaction_log.csv``,
    ``learn_summary.json``, ``learn_wrench.png`` (thesis Fig. 3.3) and ``learn.html``.
    ``algorithm``: ``heuristic`` (Algorithms 1/2) or ``stiffness`` (Algorithm 3 in
    ``stiffness.variant``).  The summary names the ``algorithm``; ``failure_reason`` is one
    line saying why a failed run stopped and what to change (empty when it succeeded), in
    scenario fields (``experiments.diagnosis``).  ``wording``: how the console line words
    that reason (the command line passes one that names each choice's flag,
    ``cli.with_flags``); default as in the summary.  ``robot="lcm"``: on the arm behind
    Drake's Kinova LCM protocol at ``lcm_url`` (default ``robot.lcm_url``,
    ``station.lcm_interface``), paced by the wall clock, with no Meshcat scene and no
    simulated reference; the summary adds ``robot`` and ``lcm_url``."""
    from drake_clamp.experiments.interaction import run_interaction
    from drake_clamp.learning.interaction_log import write_log
    from drake_clamp.methods import interaction
    from drake_clamp.report.plots import plot_wrench

    out = prepare_report_dir(out)
    on_robot, make_station = robot_station(scenario, robot, lcm_url)
    meshcat = None if on_robot else meshcat or offline_meshcat()
    method = interaction(algorithm)
    c = method.config(scenario)
    name = method.title(scenario)
    location_mm = 1e3 * scenario.station.tool_location_m
    say(f"learning ({algorithm}) at X_w = {location_mm:.1f} mm to {c.target_normal_force_N:g} N "
        f"(|F_x| <= {c.shear_threshold_N} N, |T_y| <= {c.torque_threshold_Nm} N m) ...")
    result = run_interaction(scenario, algorithm, meshcat=meshcat,
                             reference="every" if method.estimates_stiffness and not on_robot
                             else "none", make_station=make_station)
    if meshcat is not None:
        write_meshcat_html(meshcat, out / "learn.html")
    log_path = write_log(result.log, out / LOG_NAME)
    summary = replace(result.summary, log_path=str(log_path), **on_robot)
    plot_wrench(result.trace, out / "learn_wrench.png",
                f"{name} controlled interaction at X_w = {location_mm:.0f} mm: "
                f"{summary.increments} increments, {summary.corrections} corrections, "
                f"{summary.duration_s:.0f} s",
                bands=[c.target_normal_force_N, c.shear_threshold_N, c.torque_threshold_Nm],
                log=result.log)
    if result.stiffness_reference is not None:
        from drake_clamp.report.plots import plot_stiffness_tracking
        plot_stiffness_tracking(result, out / "learn_stiffness.png",
                                f"K_m over the run ({scenario.stiffness.filter} filter, "
                                f"{scenario.stiffness.start} start): estimate against the "
                                "station's true K_m")
    write_json(out / "learn_summary.json", summary)
    reason = (wording or str)(summary.failure_reason)
    state = "succeeded" if summary.succeeded else f"FAILED: {reason}"
    say(f"learning ({algorithm}) {state}\n  {summary.iterations} steps "
        f"({summary.increments} increments, {summary.corrections} corrections) in "
        f"{summary.duration_s:.1f} s, final F_z {summary.final_normal_force_N:.2f} N; "
        f"log {log_path}")
    if summary.stiffness is not None:
        reference = summary.stiffness.reference
        start, final = ((None, None) if reference is None else
                        (reference.stiffness_relative_error_after_probes,
                         reference.stiffness_relative_error_final))
        say(f"  K_m: {summary.probes} probes, {summary.stiffness.kalman_updates} filter updates "
            f"after them; relative error to the station's true K_m "
            f"{'n/a' if start is None else f'{start:.3f}'} at the start, "
            f"{'n/a' if final is None else f'{final:.3f}'} at the end")
    return summary


def robot_station(scenario: Scenario, robot: str | None, lcm_url: str | None):
    """``--robot lcm --lcm-url URL`` (``station.lcm_interface.robot_station``), said on the
    console."""
    from drake_clamp.station.lcm_interface import robot_station as connect
    on_robot, make_station = connect(scenario.robot, robot, lcm_url)
    if on_robot:
        say(on_robot.pop("line"))
    return on_robot, make_station


def read_learned_log(from_dir: Path):
    """The interaction log that ``learn`` wrote into ``from_dir`` (LogError if missing/bad)."""
    from drake_clamp.learning.interaction_log import read_log
    return read_log(Path(from_dir) / LOG_NAME)


def reproduce(scenario: Scenario, log, out: Path) -> dict:
    """Chapter 3's replays of ``log`` into ``out``: ``loess_fit.png`` (Fig. 3.4),
    ``profiles.png`` (3.5), ``joint_velocity.png`` (3.6), ``replay_wrench.png`` (3.7-3.9),
    appendix A for both start poses, ``replay.html`` (the fastest acceptable speed) and
    ``reproduce_summary.json``."""
    from drake_clamp.experiments.chapter3 import reproduce as run_reproduce
    from drake_clamp.experiments.replay import replay, replay_limits
    from drake_clamp.report import plots

    out = prepare_report_dir(out)
    result = run_reproduce(scenario, log, say)
    summary = result.summary
    r = scenario.replay
    target = scenario.heuristic.target_normal_force_N
    shear_limit, torque_limit = replay_limits(scenario)
    location, offset = summary.learned.tool_location_m, r.location_offset_m
    plots.plot_loess(result.pose_map, log, out / "loess_fit.png",
                     "LOESS pose map Theta(F_z) of the accepted points")
    fastest = summary.learned.fastest_acceptable_speed
    profiles = {x.speed: x.profile for x in result.replays}
    plots.plot_profiles(profiles, out / "profiles.png")
    plots.plot_joint_velocities(result.pose_map, {s: p for s, p in profiles.items()
                                                  if s <= r.thesis_max_speed or s == fastest},
                                out / "joint_velocity.png")
    plots.plot_replays(result.replays, out / "replay_wrench.png", target, r.final_force_tolerance,
                       shear_limit, torque_limit,
                       f"Replays at X_w = {1e3 * location:.1f} mm (learned there), "
                       f"{r.start_pose} start pose")
    for start_pose, replays in result.appendix_a.items():
        plots.plot_replays(replays, out / f"appendix_a_{start_pose}_wrench.png", target,
                           r.final_force_tolerance, shear_limit, torque_limit,
                           f"Appendix A: replays at X_w = {1e3 * (location - offset):.1f} mm "
                           f"(learned at {1e3 * location:.1f} mm), {start_pose} start pose")
    if fastest is not None:
        meshcat = offline_meshcat()
        replay(scenario, result.pose_map, summary.learning_duration_s, fastest, location, meshcat)
        write_meshcat_html(meshcat, out / "replay.html")
    write_json(out / "reproduce_summary.json", summary)
    thesis_fastest = summary.learned.fastest_acceptable_speed_thesis_limits
    say("under the thesis's chapter-3 limits: " + (
        f"fastest acceptable {thesis_fastest:g}x" if thesis_fastest
        else summary.learned.thesis_limits_reason))
    ff = summary.learned.feedforward_only
    ff_fastest, ff_thesis = ff.fastest_acceptable_speed, ff.fastest_acceptable_speed_thesis_limits
    say("pure feed-forward (tracking gain 0): fastest acceptable "
        + ("none" if ff_fastest is None else f"{ff_fastest:g}x") + "; under the thesis's limits "
        + (f"{ff_thesis:g}x" if ff_thesis else ff.thesis_limits_reason))
    learning_s = summary.learning_duration_s
    say("no replay speed was acceptable" if fastest is None else
        f"fastest acceptable replay: {fastest:g}x ({learning_s / fastest:.1f} s against "
        f"{learning_s:.1f} s of learning; {summary.time_saved_s:.1f} s saved)")
    return summary


# ---- chapter 4 -----------------------------------------------------------------------------

def compare_stiffness(scenario: Scenario, out: Path, trials: int, backend: Backend = LOCAL,
                      cells_per_method: int | None = None) -> CampaignSummary:
    """Table 4.2 (``table_4_2.md``, ``compare_stiffness.json``), the threshold procedure and
    Figs. 4.3-4.6 into ``out``; the trials on ``backend``.  ``cells_per_method``: default
    ``compare.cells_per_method``.  The JSON adds ``wall_time_s`` (the campaign's, pilot
    included) and ``backend`` (where it ran)."""
    from drake_clamp.experiments.chapter4 import (ExampleEstimate, campaign, example_trials,
                                                  threshold_procedure)
    from drake_clamp.methods import interaction
    from drake_clamp.report.markdown import table_markdown
    from drake_clamp.report.plots import plot_campaign, plot_stiffness_tracking, plot_wrench

    cells_per_method = cells_per_method or scenario.compare.cells_per_method
    out = prepare_report_dir(out)
    say(f"threshold procedure (section 4.1.2): each joint moved by the smallest command, "
        f"{scenario.compare.threshold_trials} trials ...")
    thresholds = threshold_procedure(scenario)
    say(f"  thresholds: |F_x| {thresholds.shear_threshold_N:.2f} N (thesis 7.5), "
        f"|T_y| {thresholds.torque_threshold_Nm:.3f} N m (thesis 0.15)")
    say(f"campaign: heuristic and four setups of Algorithm 3 x {cells_per_method} increments x "
        f"{trials} trials, joint sensor on the {scenario.station.arm.joint_sensor} side ...")
    start = time.perf_counter()
    summary = campaign(scenario, trials, backend, say, cells_per_method)
    summary = replace(summary, wall_time_s=time.perf_counter() - start,
                      backend=backend.description, thresholds=thresholds)
    say(f"  campaign: {summary.wall_time_s:.1f} s on {backend.description}")
    target = scenario.stiffness.target_normal_force_N
    plot_campaign(summary, "iterations", "iterations N_i", out / "iterations.png",
                  f"Iterations to reach {target:g} N (Fig. 4.3)")
    plot_campaign(summary, "duration_s", "duration (s)", out / "duration.png",
                  f"Time to reach {target:g} N")
    plot_campaign(summary, "correction_share_percent", "correction steps N_c (% of N_i)",
                  out / "correction_share.png", "Share of correction steps (Fig. 4.6)")
    estimates = []
    for row, trial, result in example_trials(scenario, summary):
        method = interaction(trial.algorithm)
        c, figure = method.config(scenario), method.figure
        outcome = "succeeded" if trial.succeeded else f"failed: {trial.failure_reason}"
        plot_wrench(result.trace, out / f"trial_{trial.algorithm}_{trial.method}.png",
                    f"Fig. {figure}: {trial.algorithm} ({trial.method}), dF_z = "
                    f"{row.normal_force_increment_N:.2f} N, N_i = {trial.iterations}, "
                    f"{outcome}",
                    bands=[c.target_normal_force_N, c.shear_threshold_N, c.torque_threshold_Nm],
                    log=result.log)
        if result.stiffness_reference is not None:
            plot_stiffness_tracking(result, out / f"stiffness_{trial.method}.png",
                                    f"K_m over the Fig. 4.5 trial ({trial.method}): estimate "
                                    "against the station's true K_m")
            estimate = result.summary.stiffness
            estimates.append(ExampleEstimate(
                method=trial.method, seed=trial.seed, kalman_updates=estimate.kalman_updates,
                probes=result.summary.probes,
                stiffness_relative_error_after_probes=
                    estimate.reference.stiffness_relative_error_after_probes,
                stiffness_relative_error_final=estimate.reference.stiffness_relative_error_final))
    summary = replace(summary, example_estimates=estimates)
    (out / "table_4_2.md").write_text(table_markdown(summary.rows) + "\n")
    write_json(out / "compare_stiffness.json", summary)
    say(table_markdown(summary.rows))
    for variant, ratios in summary.ratios_by_variant.items():
        say(f"at about 1 N, heuristic / stiffness ({variant}): iterations "
            f"{ratios.iteration_ratio_at_1N:.2f}x, time {ratios.time_ratio_at_1N:.2f}x"
            if ratios.all_succeeded else
            f"at about 1 N, stiffness ({variant}): not every trial succeeded; no ratio")
    return summary


# ---- chapter 5 -----------------------------------------------------------------------------

def cached_ground_truth(scenario: Scenario, path: Path, backend: Backend = LOCAL) -> dict:
    """Chapter 5's ground truth, read from ``path`` (npz) if it was measured for the same
    ``ground_truth_key``, otherwise measured (on ``backend``) and written there."""
    from drake_clamp.experiments.chapter5 import ground_truth, ground_truth_key

    key = ground_truth_key(scenario)
    if path.is_file():
        with np.load(path, allow_pickle=False) as data:
            if str(data["key"]) == key:
                say(f"  ground truth: reusing {path}")
                return _unpack_ground_truth(data)
    truth = ground_truth(scenario, backend, say)
    arrays = {"key": np.array(key), "truth": np.array(truth["truth"]),
              "locations": np.array(truth["locations"]),
              "succeeded": np.array(truth["succeeded"]),
              "evaluation_locations": np.array(truth["evaluation_locations"]),
              "evaluation_succeeded": np.array(truth["evaluation_succeeded"])}
    for prefix, locations in (("", truth["locations"]),
                              ("evaluation_", truth["evaluation_locations"])):
        for k, x in enumerate(locations):
            arrays[f"{prefix}force_{k}"], arrays[f"{prefix}theta_{k}"] = truth["samples"][x]
    np.savez(path, **arrays)
    with np.load(path, allow_pickle=False) as data:
        return _unpack_ground_truth(data)


def _unpack_ground_truth(data) -> dict:
    truth = {"truth": str(data["truth"]), "locations": [float(x) for x in data["locations"]],
             "succeeded": [bool(s) for s in data["succeeded"]],
             "evaluation_locations": [float(x) for x in data["evaluation_locations"]],
             "evaluation_succeeded": [bool(s) for s in data["evaluation_succeeded"]],
             "samples": {}}
    for prefix, key in (("", "locations"), ("evaluation_", "evaluation_locations")):
        for k, x in enumerate(truth[key]):
            truth["samples"][x] = (np.array(data[f"{prefix}force_{k}"]),
                                   np.array(data[f"{prefix}theta_{k}"]))
    return truth


def pose_map(scenario: Scenario, out: Path, backend: Backend = LOCAL) -> PoseMapSummary:
    """Chapter 5 into ``out``: the ground truth (cached; measured on ``backend``), both
    strategies, ``sigma_bar.png`` (Fig. 5.4), the J-measurement maps
    (``pose_map_<strategy>_J<J>.joblib``), their replays at the unmeasured location and
    ``pose_map_summary.json``, whose ``wall_time_s`` is the ground truth's (read from the
    cache or measured) and the study's together, and ``backend`` where the ground truth ran."""
    from drake_clamp.experiments.chapter5 import pose_map_study
    from drake_clamp.report.plots import plot_replays, plot_sigma_bar
    from drake_clamp.station.station import check_reach

    check_reach(scenario)  # every location reachable and on the beam, before any simulation
    out = prepare_report_dir(out)
    start = time.perf_counter()
    truth = cached_ground_truth(scenario, out / GROUND_TRUTH_NAME, backend)
    study = pose_map_study(scenario, truth, say)
    summary = replace(study.summary, wall_time_s=time.perf_counter() - start,
                      backend=backend.description)
    c = scenario.pose_map
    plot_sigma_bar(study.runs, c.epsilon_rad, out / "sigma_bar.png")
    for strategy, gp in study.replay_maps.items():
        J = summary.strategies[strategy].replay_map_measurements
        gp.save(out / f"pose_map_{strategy}_J{J}.joblib")
        for start_pose, replays in study.replays[strategy].items():
            suffix = "" if start_pose == scenario.replay.start_pose else f"_{start_pose}"
            plot_replays(replays, out / f"replay_{strategy}{suffix}.png",
                         scenario.stiffness.target_normal_force_N,
                         scenario.replay.final_force_tolerance, c.shear_limit_N, c.torque_limit_Nm,
                         f"{strategy} map (J = {J}) replayed at X_w = "
                         f"{1e3 * c.replay_location_m:.0f} mm, {start_pose} start pose")
    write_json(out / "pose_map_summary.json", summary)
    return summary


# ---- against what practitioners use ----------------------------------------------------------

def compare_control(scenario: Scenario, out: Path, backend: Backend = LOCAL,
                    speeds=None) -> ControlSummary:
    """The control comparison into ``out``: ``compare_control.md`` (the table and every
    run), ``compare_control.json``, one plot per case (``control_<case>.png``) and
    ``control.html``, the Meshcat replay of the fastest acceptable map + admittance run at
    the unmeasured location.  ``speeds``: default ``control.speeds``; the runs on
    ``backend``.  The JSON adds ``wall_time_s`` (the comparison's, every run in it) and
    ``backend``."""
    from drake_clamp.experiments.control import METHODS, replay_run
    from drake_clamp.experiments.control import compare_control as run_comparison
    from drake_clamp.experiments.replay import replay_limits
    from drake_clamp.report.markdown import control_rows, control_table
    from drake_clamp.report.plots import plot_control_case

    out = prepare_report_dir(out)
    start = time.perf_counter()
    result = run_comparison(scenario, backend, speeds, say)
    summary = replace(result.summary, wall_time_s=time.perf_counter() - start,
                      backend=backend.description)
    say(f"  comparison: {summary.wall_time_s:.1f} s on {backend.description}")
    shear_limit, torque_limit = replay_limits(scenario)
    first_seed = summary.seeds[0]
    for case in result.cases:
        shown = {}
        for method in METHODS:
            runs = [r for r in result.runs[(method, case.name)] if r.row.seed == first_seed]
            acceptable = [r for r in runs if r.row.acceptable]
            shown[method] = min(acceptable, key=lambda r: r.row.time_to_target_s) \
                if acceptable else runs[-1]
        plot_control_case(case.name, shown, out / f"control_{case.name}.png",
                          (scenario.stiffness if case.gp else scenario.heuristic).target_normal_force_N,
                          scenario.replay.final_force_tolerance, shear_limit, torque_limit,
                          f"Clamping at X_w = {1e3 * case.location_m:.1f} mm ({case.name}): each "
                          f"method's fastest acceptable run, seed {first_seed}")
    unmeasured = next(case for case in result.cases if case.name == "unmeasured")
    best = [r for r in result.runs[("map_admittance", "unmeasured")] if r.row.acceptable]
    if best:
        fastest = min(best, key=lambda r: r.row.time_to_target_s)
        meshcat = offline_meshcat()
        replay_run(scenario, unmeasured, "map_admittance", fastest.row.speed, result.gains,
                   meshcat, seed=fastest.row.seed)
        write_meshcat_html(meshcat, out / "control.html")
    text = control_table(summary)
    (out / "compare_control.md").write_text(f"{text}\n\n{control_rows(summary)}\n")
    write_json(out / "compare_control.json", summary)
    say(text)
    return summary


def fidelity(scenario: Scenario, out: Path, names, heuristic_trials: int,
             backend: Backend = LOCAL):
    """The fidelity study (``experiments.fidelity``) into ``out``: ``fidelity.md`` and
    ``fidelity.json``; the rows on ``backend``.  Its ``FidelitySummary`` with
    ``wall_time_s`` and ``backend``."""
    from drake_clamp.experiments.fidelity import fidelity_study
    from drake_clamp.report.markdown import fidelity_markdown

    out = prepare_report_dir(out)
    start = time.perf_counter()
    summary = replace(fidelity_study(scenario, names, heuristic_trials, backend=backend),
                      wall_time_s=time.perf_counter() - start, backend=backend.description)
    text = fidelity_markdown(summary)
    (out / "fidelity.md").write_text(text + "\n")
    write_json(out / "fidelity.json", summary)
    say(text)
    return summary


# ---- parameter sweeps ------------------------------------------------------------------------

def plan_sweep(scenario: Scenario, params: list[str], values: list[str], run: str,
               plot_key: str | None):
    """The sweep's grid, every point's scenario validated (``experiments.sweep.plan_sweep``);
    an option that cannot be used is a SweepError, a bad field's value a ScenarioError (both
    ``UserError``s)."""
    from drake_clamp.experiments.sweep import plan_sweep as make_plan

    return make_plan(scenario, params, values, run, plot_key)


def sweep(plan, out: Path, backend: Backend = LOCAL) -> dict:
    """A parameter sweep (``plan_sweep``) into ``out``: ``sweep.json``, ``sweep.md`` (one row
    per point, printed) and ``sweep_<key>.png``, the plot key against the first field."""
    from drake_clamp.experiments.sweep import RUNS, format_value, run_sweep
    from drake_clamp.report.markdown import sweep_table
    from drake_clamp.report.plots import plot_sweep

    out = prepare_report_dir(out)
    axes = ", ".join(f"{a.field} = {', '.join(format_value(v) for v in a.values)}"
                     for a in plan.axes)
    say(f"sweep: --run {plan.run} at {len(plan.points)} points ({axes}) on {backend.description} ...")
    summary = run_sweep(plan, backend).as_dict()
    write_json(out / "sweep.json", summary)
    table = sweep_table(summary, RUNS[plan.run].main_keys)
    (out / "sweep.md").write_text(table + "\n")
    plot = plot_sweep(summary, plan.plot_key, out / f"sweep_{plan.plot_key}.png")
    say(table)
    say(f"{len(plan.points)} points in {summary['wall_time_s']:.1f} s; wrote {out / 'sweep.json'}, "
        f"{out / 'sweep.md'} and {plot}")
    return summary


# ---- every chapter -------------------------------------------------------------------------

def demo(scenario: Scenario, out: Path, meshcat=None, full: bool = False,
         backend: Backend | None = None) -> dict:
    """Every chapter as one report folder: calibration, the scripted push, chapter 3 (learn,
    reproduce), chapter 4 (short campaigns; ``full``: ``compare.trials`` a cell over
    ``compare.cells_per_method`` increments), chapter 5 and the control comparison (at
    ``demo.control_speeds``), with ``report.md`` and ``summary.json``.  The campaigns run on
    ``backend`` (default ``demo.jobs`` local processes)."""
    backend = backend or Backend("joblib", scenario.demo.jobs)
    from drake_clamp.experiments.push import push_summary, run_push
    from drake_clamp.report import markdown
    from drake_clamp.report.plots import plot_deflection, plot_wrench

    out = prepare_report_dir(out)
    say("[1/7] calibration: four probe simulations ...")
    calibration = calibrate(scenario)

    say("[2/7] scripted push along the tool axis ...")
    meshcat = meshcat or offline_meshcat()
    trace = run_push(scenario.station, scenario.push, meshcat,
                     recording_fps=scenario.visualization.recording_fps)
    write_meshcat_html(meshcat, out / "push.html")
    pushed = push_summary(trace, scenario.push)
    say(push_line(pushed))
    plot_wrench(trace, out / "push_wrench.png",
                f"Scripted push of {1e3 * scenario.push.distance_m:.1f} mm along the tool axis, "
                f"X_w = {1e3 * scenario.station.tool_location_m:.0f} mm (no corrections)",
                bands=[scenario.heuristic.target_normal_force_N, None, None])
    plot_deflection(trace, out / "push_deflection.png", "Guide displacement during the push")

    say("[3/7] chapter 3: learning with the heuristic controller ...")
    learned = learn(scenario, out)
    say("[4/7] chapter 3: LOESS map and replays ...")
    reproduced = reproduce(scenario, read_learned_log(out), out)

    trials = scenario.compare.trials if full else scenario.demo.compare_trials
    cells = scenario.compare.cells_per_method if full else scenario.demo.compare_cells
    say(f"[5/7] chapter 4: heuristic against stiffness estimation, {trials} trials a cell ...")
    compared = compare_stiffness(scenario, out / "chapter4", trials, backend, cells)

    say("[6/7] chapter 5: GP pose map, active learning, replays where nothing was measured ...")
    mapped = pose_map(scenario, out / "chapter5", backend)

    say(f"[7/7] against what practitioners use: admittance control and the time-optimal bound, "
        f"at {', '.join(f'{s:g}x' for s in scenario.demo.control_speeds)} ...")
    controlled = compare_control(scenario, out / "control", backend,
                                 scenario.demo.control_speeds)

    summary = {"calibration": calibration, "push": pushed, "learn": learned,
               "reproduce": reproduced, "compare_stiffness": compared, "pose_map": mapped,
               "compare_control": controlled}
    write_json(out / "summary.json", summary)
    (out / "report.md").write_text(markdown.demo_header(scenario, calibration, pushed)
                                   + markdown.chapter3_section(scenario, learned, reproduced)
                                   + markdown.chapter4_section(compared, trials)
                                   + markdown.chapter5_section(scenario, mapped)
                                   + markdown.control_section(controlled))
    say(f"wrote report {out / 'report.md'}")
    return summary



# ---- beyond the plane: clamp, then drill ---------------------------------------------------

def drill(scenario: Scenario, out: Path, meshcat=None) -> "DrillCampaign":
    """Clamp, then drill (``experiments.drill_through.run_drill_campaign``; its
    ``DrillCampaign`` is the JSON) into ``out``: ``drill.json``, ``drill.md`` (the table),
    ``drill_<k>.png`` per location and ``drill.html`` (the Meshcat replay of the first
    location's admittance run; into ``meshcat`` instead when one is given, a live session or
    the command line's ``--html``)."""
    from drake_clamp.experiments.drill_through import run_drill_campaign
    from drake_clamp.report.markdown import drill_table
    from drake_clamp.report.plots import plot_drill_campaign

    out = prepare_report_dir(out)
    recorder = meshcat or offline_meshcat()
    summary = run_drill_campaign(scenario, recorder, progress=say)
    plot_drill_campaign(summary, out, scenario.drill.target_normal_force_N,
                        scenario.spatial_clamp)
    write_json(out / "drill.json", summary)
    (out / "drill.md").write_text(drill_table(summary))
    say(drill_table(summary))
    if meshcat is None:
        write_meshcat_html(recorder, out / "drill.html")
    return summary
