"""``drake-clamp sweep``: a grid over scenario fields, one ``--run`` at every point.  Its
preflight: the common one, and the grid (``plan``: every point's scenario built and
validated) before anything runs."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from drake_clamp.experiments.campaign import LOCAL, Backend
from drake_clamp.report.output import prepare_report_dir, say, write_json
from drake_clamp.scenario import Scenario

if TYPE_CHECKING:
    from drake_clamp.experiments.sweep import SweepResult


def plan(scenario: Scenario, params: list[str], values: list[str], run: str,
         plot_key: str | None):
    """The sweep's preflight: its grid, every point's scenario validated
    (``experiments.sweep.plan_sweep``); an option that cannot be used is a SweepError, a bad
    field's value a ScenarioError (both ``UserError``s)."""
    from drake_clamp.experiments.sweep import plan_sweep

    return plan_sweep(scenario, params, values, run, plot_key)


def sweep(plan, out: Path, backend: Backend = LOCAL) -> SweepResult:
    """A parameter sweep (``plan_sweep``) into ``out``: ``sweep.json``, ``sweep.md`` (one row
    per point, printed) and ``sweep_<key>.png``, the plot key against the first field."""
    from drake_clamp.experiments.sweep import RUNS, format_value, run_sweep
    from drake_clamp.report.markdown import sweep_table
    from drake_clamp.report.plots import plot_sweep

    out = prepare_report_dir(out)
    axes = ", ".join(f"{a.field} = {', '.join(format_value(v) for v in a.values)}"
                     for a in plan.axes)
    say(f"sweep: --run {plan.run} at {len(plan.points)} points ({axes}) on {backend.description} ...")
    summary = run_sweep(plan, backend)
    write_json(out / "sweep.json", summary)
    table = sweep_table(summary, RUNS[plan.run].main_keys)
    (out / "sweep.md").write_text(table + "\n")
    plot = plot_sweep(summary, plan.plot_key, out / f"sweep_{plan.plot_key}.png")
    say(table)
    say(f"{len(plan.points)} points in {summary.wall_time_s:.1f} s; wrote {out / 'sweep.json'}, "
        f"{out / 'sweep.md'} and {plot}")
    return summary
