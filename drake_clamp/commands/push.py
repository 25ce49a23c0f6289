"""``drake-clamp push``: the scripted push along the tool axis, its figures printed.  It
stops at the shared safety limits (``push.stop_at_limits``, on by default: with the defaults
on T_y, at the 1.0 N m limit) and says where; off, it says that it runs without them.  Its
preflight: the common one (``commands.preflight``)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from drake_clamp.report.output import say
from drake_clamp.scenario import Scenario

if TYPE_CHECKING:
    from drake_clamp.experiments.push import PushSummary


STATION_KINDS = ("planar", "spatial")  # the kinds of station it runs on (the preflight checks)


def push(scenario: Scenario, meshcat=None) -> PushSummary:
    """The scripted push along the tool axis; its figures printed."""
    from drake_clamp.experiments.push import (SpatialPushSummary, push_safety, push_summary,
                                              run_push, safety_line)

    trace = run_push(scenario.station, scenario.push, meshcat,
                     recording_fps=scenario.visualization.recording_fps,
                     safety=push_safety(scenario))
    summary = push_summary(trace, scenario.push)
    if isinstance(summary, SpatialPushSummary):
        say(f"push (spatial): F_z {summary.final_normal_force_N:.2f} N, max |F_x|, |F_y| "
            f"{summary.max_abs_shear_N} N, max |T_x|, |T_y|, |T_z| {summary.max_abs_torque_Nm} N m")
    else:
        say(push_line(summary))
    say(safety_line(summary))
    return summary


def push_line(summary: PushSummary) -> str:
    return (f"push: F_z {summary.final_normal_force_N:.2f} N, max |F_x| "
            f"{summary.max_abs_shear_N:.2f} N, max |T_y| {summary.max_abs_torque_Nm:.3f} N m, "
            f"guide deflection {1e3 * summary.final_beam_deflection_m:.1f} mm, "
            f"real-time factor {summary.realtime_factor:.1f}")
