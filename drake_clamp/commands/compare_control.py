"""``drake-clamp compare-control``: heuristic, stiffness, map replay, admittance and map +
admittance at the learned, an unmeasured and a shifted contact, against the time-optimal
bound.  Its preflight: the common one and the reach of chapter 5's locations
(``CHECKS_REACH``)."""

from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

from drake_clamp.experiments.campaign import LOCAL, Backend
from drake_clamp.report.output import (offline_meshcat, prepare_report_dir, say, write_json,
                                       write_meshcat_html)
from drake_clamp.scenario import Scenario

if TYPE_CHECKING:
    from drake_clamp.experiments.control import ControlSummary

CHECKS_REACH = True  # every chapter-5 location on the beam and within reach


def compare_control(scenario: Scenario, out: Path, backend: Backend = LOCAL,
                    speeds=None, worlds: int | None = None) -> ControlSummary:
    """The control comparison into ``out``: ``compare_control.md`` (the table and every
    run), ``compare_control.json``, one plot per case (``control_<case>.png``) and
    ``control.html``, the Meshcat replay of the fastest acceptable map + admittance run at
    the unmeasured location (``methods.showcase``).  ``speeds``: default ``control.speeds``;
    ``worlds``: default ``control.worlds`` drawn worlds; the runs on
    ``backend``.  The JSON adds ``wall_time_s`` (the comparison's, every run in it) and
    ``backend``."""
    from drake_clamp.experiments.control import METHODS, case_target, replay_run
    from drake_clamp.experiments.control import compare_control as run_comparison
    from drake_clamp.experiments.replay import replay_limits
    from drake_clamp.methods import showcase
    from drake_clamp.report.markdown import control_judgings, control_rows, control_table
    from drake_clamp.report.plots import plot_control_case

    out = prepare_report_dir(out)
    start = time.perf_counter()
    result = run_comparison(scenario, backend, speeds, say, worlds=worlds)
    summary = replace(result.summary, wall_time_s=time.perf_counter() - start,
                      backend=backend.description)
    say(f"  comparison: {summary.wall_time_s:.1f} s on {backend.description}")
    write_json(out / "compare_control.json", summary)  # first: the figures survive a plot's failure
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
                          case_target(scenario, case),
                          scenario.replay.final_force_tolerance, shear_limit, torque_limit,
                          f"Clamping at X_w = {1e3 * case.location_m:.1f} mm ({case.name}): each "
                          f"method's fastest acceptable run, seed {first_seed}")
    method, kind = showcase()
    shown_case = next(case for case in result.cases if case.name == kind.name)
    best = [r for r in result.runs[(method.name, kind.name)] if r.row.acceptable]
    if best:
        fastest = min(best, key=lambda r: r.row.time_to_target_s)
        meshcat = offline_meshcat()
        replay_run(scenario, shown_case, method.name, fastest.row.speed, result.gains,
                   meshcat, seed=fastest.row.seed)
        write_meshcat_html(meshcat, out / "control.html")
    text = f"{control_table(summary)}\n\n{control_judgings(summary)}"
    world_rows = ("" if not summary.world_rows else
                  f"\n\nThe drawn worlds' runs:\n\n{control_rows(summary, summary.world_rows)}")
    (out / "compare_control.md").write_text(f"{text}\n\n{control_rows(summary)}{world_rows}\n")
    write_json(out / "compare_control.json", summary)
    say(text)
    return summary
