"""``drake-clamp compare-stiffness``: chapter 4, the heuristic against stiffness estimation
(Table 4.2, the threshold procedure, Figs. 4.3-4.6).  Its preflight: the common one and
``--trials`` (``commands.preflight``)."""

from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

from drake_clamp.experiments.campaign import LOCAL, Backend
from drake_clamp.report.output import prepare_report_dir, say, write_json
from drake_clamp.scenario import Scenario, with_overrides

if TYPE_CHECKING:
    from drake_clamp.experiments.chapter4 import CampaignSummary


def compare_stiffness(scenario: Scenario, out: Path, trials: int, backend: Backend = LOCAL,
                      cells_per_method: int | None = None, worlds: int | None = None,
                      world_trials: int | None = None) -> CampaignSummary:
    """Table 4.2 (``table_4_2.md``, ``compare_stiffness.json``), the threshold procedure and
    Figs. 4.3-4.6 into ``out``; the trials on ``backend``.  ``cells_per_method``: default
    ``compare.cells_per_method``; ``worlds`` drawn worlds (default ``compare.worlds``) with
    ``world_trials`` trials a cell (default ``trials``) beside the zero-tolerance world
    (``chapter4.campaign``; the table file then adds the ratios over worlds).  The JSON adds
    ``wall_time_s`` (the campaign's, pilots included) and ``backend`` (where it ran).  The
    threshold procedure and the example trials are on the zero-tolerance world."""
    from drake_clamp.experiments.chapter4 import (ExampleEstimate, campaign, example_trials,
                                                  threshold_procedure)
    from drake_clamp.methods import interaction
    from drake_clamp.report.markdown import ratio_lines, table_markdown, worlds_markdown
    from drake_clamp.report.plots import plot_campaign, plot_stiffness_tracking, plot_wrench

    cells_per_method = cells_per_method or scenario.compare.cells_per_method
    worlds = scenario.compare.worlds if worlds is None else worlds
    out = prepare_report_dir(out)
    say(f"threshold procedure (section 4.1.2): each joint moved by the smallest command, "
        f"{scenario.compare.threshold_trials} trials ...")
    # over worlds, the threshold procedure and the example trials are the zero world's
    zero = with_overrides(scenario, {"station.world.tolerances": "none"}) if worlds else scenario
    thresholds = threshold_procedure(zero)
    say(f"  thresholds: |F_x| {thresholds.shear_threshold_N:.2f} N (thesis 7.5), "
        f"|T_y| {thresholds.torque_threshold_Nm:.3f} N m (thesis 0.15)")
    say(f"campaign: heuristic and four setups of Algorithm 3 x {cells_per_method} increments x "
        f"{trials} trials, joint sensor on the {scenario.station.arm.joint_sensor} side"
        + (f"; and {worlds} drawn worlds x {scenario.compare.world_cells_per_method} "
           f"increment(s) x {world_trials or trials} trial(s)" if worlds else "") + " ...")
    start = time.perf_counter()
    summary = campaign(scenario, trials, backend, say, cells_per_method, worlds, world_trials)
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
    for row, trial, result in example_trials(zero, summary):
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
    text = table_markdown(summary.rows)
    if summary.worlds:
        text += "\n\n" + worlds_markdown(summary)
    (out / "table_4_2.md").write_text(text + "\n")
    write_json(out / "compare_stiffness.json", summary)
    say(text)
    if not summary.worlds:
        say(ratio_lines(summary))
    return summary
