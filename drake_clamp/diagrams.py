"""Graphviz pictures of the Diagrams, generated from the built Diagrams themselves.

``diagrams/station.dot`` is the station Diagram at the default scenario (one level deep),
with Drake's run-dependent system ids renumbered in order of appearance and the edges
sorted, so that the file is stable; a test rebuilds it and compares, so it cannot drift from the code.  The SVG beside
it is rendered by Graphviz's ``dot`` when that program is installed.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

from drake_clamp.scenario import StationConfig
from drake_clamp.station.station import MakeClampStation

_ID = re.compile(r"(?<![\w])(clusters|cluster|_|s)(\d+)")


def stable_graphviz(diagram, max_depth: int = 1) -> str:
    """The Diagram's Graphviz source with system ids renumbered 1, 2, ... by appearance."""
    ids: dict[str, str] = {}

    def renumber(match):
        number = ids.setdefault(match.group(2), str(len(ids) + 1))
        return match.group(1) + number

    lines = _ID.sub(renumber, diagram.GetGraphvizString(max_depth=max_depth)).split("\n")
    # Drake lists the edges in no fixed order: sort each run of edge lines.
    out, edges = [], []
    for line in lines + [""]:
        if "->" in line:
            edges.append(line)
            continue
        out.extend(sorted(edges))
        edges = []
        out.append(line)
    return "\n".join(out[:-1])


def write_station_diagram(config: StationConfig, folder: Path) -> list[Path]:
    """Writes ``station.dot`` (and ``station.svg`` where Graphviz is installed)."""
    folder.mkdir(parents=True, exist_ok=True)
    dot_path = folder / "station.dot"
    dot_path.write_text(stable_graphviz(MakeClampStation(config).diagram))
    written = [dot_path]
    if shutil.which("dot"):
        svg_path = folder / "station.svg"
        subprocess.run(["dot", "-Tsvg", str(dot_path), "-o", str(svg_path)], check=True)
        written.append(svg_path)
    return written
