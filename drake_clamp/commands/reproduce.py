"""``drake-clamp reproduce``: chapter 3's LOESS map of a learned log and its replays.  Its
preflight: the common one, with the report folder only checked (``REPORT_FOLDER``): the job
makes it once the log has been read."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from drake_clamp.commands.learn import LOG_NAME
from drake_clamp.report.output import (offline_meshcat, prepare_report_dir, say, write_json,
                                       write_meshcat_html)
from drake_clamp.scenario import Scenario

if TYPE_CHECKING:
    from drake_clamp.experiments.chapter3 import ReproduceSummary

REPORT_FOLDER = "checked"  # made by the job, once the log has been read


def read_learned_log(from_dir: Path):
    """The interaction log that ``learn`` wrote into ``from_dir`` (LogError if missing/bad)."""
    from drake_clamp.learning.interaction_log import read_log
    return read_log(Path(from_dir) / LOG_NAME)


def reproduce(scenario: Scenario, log, out: Path) -> ReproduceSummary:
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
