"""The command line as a user runs it: JSON keys, report folders, the diagram picture."""

import json
from pathlib import Path

import pytest

from drake_clamp.cli import main
from drake_clamp.diagrams import stable_graphviz
from drake_clamp.scenario import StationConfig
from drake_clamp.station.station import MakeClampStation

REPO = Path(__file__).resolve().parents[1]


def test_calibrate_json_has_the_documented_keys(tmp_path):
    out = tmp_path / "cal.json"
    assert main(["calibrate", "--json", str(out)]) == 0
    summary = json.loads(out.read_text())
    for key in ("robot_normal_N_per_mm", "robot_shear_N_per_mm", "beam_normal_N_per_mm",
                "beam_axial_N_per_mm", "beam_normal_analytic_N_per_mm"):
        assert summary[key] > 0


def test_demo_writes_a_report_and_never_writes_into_a_foreign_folder(tmp_path):
    out = tmp_path / "report"
    assert main(["demo", "--out", str(out)]) == 0
    for name in ("report.md", "summary.json", "push_wrench.png", "push.html"):
        assert (out / name).stat().st_size > 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["push"]["final_normal_force_N"] > 5.0
    assert "<html" in (out / "push.html").read_text()[:2000].lower()
    assert main(["demo", "--out", str(out)]) == 0  # an earlier report may be replaced
    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("keep me")
    assert main(["demo", "--out", str(foreign)]) == 2
    assert (foreign / "notes.txt").read_text() == "keep me"


def test_committed_station_picture_matches_the_diagram():
    committed = (REPO / "diagrams" / "station.dot").read_text()
    assert committed == stable_graphviz(MakeClampStation(StationConfig()).diagram), \
        "diagrams/station.dot is stale: run `drake-clamp diagram`"


@pytest.mark.parametrize("port", ["joint_position_measured", "wrench_measured", "wrench_true",
                                  "tool_pose", "beam_deflection"])
def test_station_exports_the_documented_ports(port):
    diagram = MakeClampStation(StationConfig()).diagram
    assert diagram.GetOutputPort(port).size() == 3
    assert diagram.GetInputPort("joint_position_command").size() == 3
