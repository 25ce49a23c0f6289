"""``drake-clamp drill``: clamp, then drill through the panel on the spatial station, with and
without force feedback, at ``drill.locations_*``; the clamp ``drill.clamp``'s (the spatial
clamp, or a panel map learned first under the foot).  Its preflight: the common one
(``commands.preflight``).  The campaign and its summary are the experiment's
(``experiments.drill_through.run_drill_campaign``); this writes them."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from drake_clamp.report.output import (offline_meshcat, prepare_report_dir, say, write_json,
                                       write_meshcat_html)
from drake_clamp.scenario import Scenario

if TYPE_CHECKING:
    from drake_clamp.experiments.drill_through import DrillCampaign


STATION_KINDS = ("planar", "spatial")  # the kinds of station it runs on (the preflight checks)


def drill(scenario: Scenario, out: Path, meshcat=None) -> "DrillCampaign":
    """Clamp, then drill, at each of ``drill.locations_*`` with each drilling method into
    ``out``: ``drill.json`` (the ``DrillCampaign``), ``drill.md`` (the table),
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
