"""``drake-clamp diagram``: the station Diagram's Graphviz picture.  Its preflight: the
common one, but its folder is not a report folder (a diagram goes into any folder)."""

from __future__ import annotations

from pathlib import Path

from drake_clamp.report.output import say
from drake_clamp.scenario import Scenario

REPORT_FOLDER = None  # ``--out`` is any folder, not made or checked by the preflight


def diagram(scenario: Scenario, out: Path) -> list[Path]:
    """The station Diagram's Graphviz picture (``station.dot``, ``station.svg``)."""
    from drake_clamp.diagrams import write_station_diagram

    paths = write_station_diagram(scenario.station, Path(out))
    for path in paths:
        say(f"wrote {path}")
    return paths
