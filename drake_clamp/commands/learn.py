"""``drake-clamp learn``: one controlled interaction at X_w (chapter 3, or Algorithm 3 of
chapter 4), logged, on the simulated station or (``--robot lcm``) a real arm.  Its preflight:
the common one (``commands.preflight``); the command line checks the robot options."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from drake_clamp.report.output import (offline_meshcat, prepare_report_dir, say, write_json,
                                       write_meshcat_html)
from drake_clamp.scenario import Scenario

if TYPE_CHECKING:
    from drake_clamp.experiments.interaction import InteractionSummary

STATION_KINDS = ("planar", "spatial")  # the kinds of station it runs on (the preflight checks)
LOG_NAME = "interaction_log.csv"  # the log ``learn`` writes and ``reproduce --from`` reads


def learn(scenario: Scenario, out: Path, algorithm: str = "heuristic", meshcat=None,
          wording=None, robot: str | None = None, lcm_url: str | None = None) -> InteractionSummary:
    """One controlled interaction at X_w into ``out``: ``interaction_log.csv``,
    ``learn_summary.json``, ``learn_wrench.png`` (thesis Fig. 3.3) and ``learn.html``.
    ``algorithm``: ``heuristic`` (Algorithms 1/2) or ``stiffness`` (Algorithm 3 in
    ``stiffness.variant``).  The summary names the ``algorithm``; ``failure_reason`` is one
    line saying why a failed run stopped and what to change (empty when it succeeded), in
    scenario fields (``drake_clamp.diagnosis``).  ``wording``: how the console line words
    that reason (the command line passes one that names each choice's flag,
    ``cli.with_flags``); default as in the summary.  ``robot="lcm"``: on the arm behind
    Drake's Kinova LCM protocol at ``lcm_url`` (default ``robot.lcm_url``,
    ``station.kinova``), paced by the wall clock, with no Meshcat scene and no
    simulated reference; the summary adds ``robot``, ``lcm_url`` and the streams' watchdog's
    ``late_messages``, ``longest_gap_s`` and ``stopped_on_stream_loss``."""
    from drake_clamp.experiments.interaction import run_interaction
    from drake_clamp.learning.interaction_log import write_log
    from drake_clamp.methods import interaction
    from drake_clamp.report.plots import plot_wrench

    if scenario.station.kind == "spatial":
        return learn_spatial(scenario, out, algorithm, robot)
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
    streams = result.trace.station.stream_report(result.trace.context) if on_robot else {}
    summary = replace(result.summary, log_path=str(log_path), **on_robot, **streams)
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
    if streams:
        say(f"  streams: {streams['late_messages']} late messages, the longest gap "
            f"{1e3 * streams['longest_gap_s']:.0f} ms (robot.late_message_s, robot.stream_timeout_s)")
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
    """``--robot lcm --lcm-url URL`` (``station.kinova.robot_station``), said on the
    console."""
    from drake_clamp.station.kinova import robot_station as connect
    on_robot, make_station = connect(scenario.robot, robot, lcm_url)
    if on_robot:
        say(on_robot.pop("line"))
    return on_robot, make_station


def learn_spatial(scenario: Scenario, out: Path, algorithm: str, robot: str | None):
    """``learn`` on the spatial station (``station.kind: spatial``): the slow six-joint
    Algorithm 3 at the panel location ``station.spatial.location_x_m``, ``location_y_m``
    (``experiments.spatial_learn``), into ``out``: ``interaction_log.csv`` (with the
    location's y and the six joints) and ``learn_summary.json``.  Only ``--algorithm
    stiffness`` and the simulated station."""
    from drake_clamp.errors import OptionError
    from drake_clamp.experiments.spatial_learn import run_spatial_learn
    from drake_clamp.learning.interaction_log import write_log

    if algorithm != "stiffness":
        raise OptionError(f"--algorithm {algorithm}: the spatial station has only the "
                          "stiffness-based clamp (the six-joint Algorithm 3): use --algorithm "
                          "stiffness")
    if robot:
        raise OptionError(f"--robot {robot}: learn on the spatial station runs on the simulated "
                          "station only")
    out = prepare_report_dir(out)
    spatial = scenario.station.spatial
    deadband = float(np.max(scenario.station.arm.min_joint_move_rad))
    say(f"learning (stiffness, six joints) at (x, y) = ({1e3 * spatial.location_x_m:.1f}, "
        f"{1e3 * spatial.location_y_m:.1f}) mm on the panel to "
        f"{scenario.spatial_clamp.target_normal_force_N:g} N in "
        f"{scenario.pose_map.normal_force_increment_N:g} N steps (the arm's deadband "
        f"{deadband:g} rad) ...")
    log, summary = run_spatial_learn(scenario)
    log_path = write_log(log, out / LOG_NAME)
    summary = replace(summary, log_path=str(log_path))
    write_json(out / "learn_summary.json", summary)
    state = "succeeded" if summary.succeeded else f"FAILED: {summary.failure_reason}"
    say(f"learning (stiffness, six joints) {state}\n  {summary.iterations} steps "
        f"({summary.increments} increments, {summary.corrections} corrections) after "
        f"{summary.probes} probes in {summary.duration_s:.1f} s, final F_z "
        f"{summary.final_normal_force_N:.2f} N, {summary.settled_poses} settled poses; "
        f"log {log_path}")
    return summary
