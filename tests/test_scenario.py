"""Scenario loading: defaults are the thesis's, and every bad value names its field."""

import math

import pytest

from drake_clamp.cli import main
from drake_clamp.scenario import Scenario, ScenarioError, load_scenario, validate
from drake_clamp.station.station import MakeClampStation


def test_defaults_are_the_thesis_setup():
    s = load_scenario(None)
    assert s.station.tool_location_m == 0.415
    assert s.station.beam.width_m == 0.0189 and s.station.beam.thickness_m == 0.00315
    assert s.station.arm.min_joint_move_rad == 0.005
    assert s.station.arm.tool_stiffness_normal_N_per_mm == 5.17
    assert s.station.sensor.accuracy_95_fraction == [0.0100, 0.0125, 0.0150]


def test_yaml_overrides_only_what_it_names(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text("station:\n  tool_location_m: 0.365\n  beam:\n    num_links: 6\n")
    s = load_scenario(path)
    assert s.station.tool_location_m == 0.365 and s.station.beam.num_links == 6
    assert s.station.beam.thickness_m == 0.00315


@pytest.mark.parametrize("text, field", [
    ("station:\n  beam:\n    thickness_m: 0.0\n", "station.beam.thickness_m"),
    ("station:\n  beam:\n    mount_axial_stiffness_N_per_m: -5.0\n",
     "station.beam.mount_axial_stiffness_N_per_m"),
    ("station:\n  time_step_s: .nan\n", "station.time_step_s"),
    ("station:\n  beam:\n    num_links: 1\n", "station.beam.num_links"),
    ("station:\n  tool_location_m: 0.7\n", "station.tool_location_m"),
    ("station:\n  arm:\n    joint_sensor: elbow\n", "station.arm.joint_sensor"),
    ("station:\n  arm:\n    command_latency_s: 0.015\n", "station.arm.command_latency_s"),
    ("stiffness:\n  variant: fast\n", "stiffness.variant"),
    ("replay:\n  start_pose: guess\n", "replay.start_pose"),
    ("stiffness:\n  target_normal_force_N: 30.0\n", "stiffness.target_normal_force_N"),
    ("heuristic:\n  target_normal_force_N: 35.0\n", "heuristic.target_normal_force_N"),
    ("safety:\n  shear_N: 5.0\n", "heuristic.shear_threshold_N"),
    ("stiffness:\n  probe_move_rad: 0.005\n", "stiffness.probe_move_rad"),
    ("variation:\n  min_joint_move_spread_rad: 0.01\n", "variation.min_joint_move_spread_rad"),
])
def test_bad_values_name_the_field(tmp_path, text, field):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ScenarioError) as error:
        load_scenario(path)
    assert error.value.field_name == field
    assert field in str(error.value)


def test_unknown_key_and_unparsable_file_are_refused(tmp_path):
    unknown = tmp_path / "unknown.yaml"
    unknown.write_text("station:\n  beam:\n    thicknes_m: 0.003\n")
    with pytest.raises(ScenarioError, match="thicknes_m"):
        load_scenario(unknown)
    broken = tmp_path / "broken.yaml"
    broken.write_text("station: [unclosed\n")
    with pytest.raises(ScenarioError, match="cannot be read"):
        load_scenario(broken)
    with pytest.raises(ScenarioError, match="not found"):
        load_scenario(tmp_path / "missing.yaml")


def test_unreachable_location_is_a_clear_error():
    s = Scenario()
    s.station.tool_location_m = 0.045  # on the beam, but too close to the shoulder to reach
    validate(s)
    with pytest.raises(ScenarioError, match="out of the arm's reach") as error:
        MakeClampStation(s.station)
    assert error.value.field_name == "station.tool_location_m"


def test_cli_exits_2_with_one_line(tmp_path, capsys):
    path = tmp_path / "bad.yaml"
    path.write_text("station:\n  beam:\n    thickness_m: 0\n")
    assert main(["calibrate", "--config", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "station.beam.thickness_m" in err[0] and "> 0" in err[0]


def test_euler_bernoulli_formula_by_hand():
    beam = Scenario().station.beam
    inertia = 0.0189 * 0.00315**3 / 12  # 4.9226e-11 m^4
    assert math.isclose(beam.second_moment_m4, inertia)
    k = 3 * 68.9e9 * inertia / 0.384**3
    assert math.isclose(beam.euler_bernoulli_stiffness_N_per_m(0.415), k)
    assert 175 < k < 185  # the thesis's 0.18 N/mm


def test_a_probe_at_the_nominal_minimum_move_is_fine_without_trial_variation(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text("stiffness:\n  probe_move_rad: 0.005\nvariation:\n  enabled: false\n")
    assert load_scenario(path).stiffness.probe_move_rad == 0.005
