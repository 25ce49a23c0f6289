"""Scenario loading: defaults are the thesis's, and every bad value names its field."""

import dataclasses
import math
import re
from pathlib import Path

import pytest

from drake_clamp.cli import main
from drake_clamp.scenario import (CHECK, Check, ConfigFileError, HeuristicConfig,
                                  InteractionConfig, Scenario, ScenarioError, StationConfig,
                                  StiffnessConfig, load_scenario, validate, with_overrides)
from drake_clamp.station.station import MakeClampStation

DIAGRAMS = Path(__file__).resolve().parents[1] / "diagrams"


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
    ("heuristic:\n  max_steps: 0\n", "heuristic.max_steps"),
    ("stiffness:\n  max_duration_s: 0.0\n", "stiffness.max_duration_s"),
    ("stiffness:\n  variance_floor: [1.0, 1.0]\n", "stiffness.variance_floor"),
    ("replay:\n  speeds: []\n", "replay.speeds"),
    ("replay:\n  thesis_max_speed: 0\n", "replay.thesis_max_speed"),
    ("compare:\n  trials: 1\n", "compare.trials"),
    ("compare:\n  cells_per_method: 7\n", "compare.cells_per_method"),
    ("compare:\n  cells_per_method: 0\n", "compare.cells_per_method"),
    ("compare:\n  threshold_trials: 0\n", "compare.threshold_trials"),
    ("compare:\n  threshold_settle_s: 0.0\n", "compare.threshold_settle_s"),
    ("visualization:\n  recording_fps: 0\n", "visualization.recording_fps"),
    ("demo:\n  compare_trials: 1\n", "demo.compare_trials"),
    ("control:\n  seeds: 0\n", "control.seeds"),
    ("control:\n  seeds: 2.5\n", "control.seeds"),
])
def test_bad_values_name_the_field(tmp_path, text, field):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ScenarioError) as error:
        load_scenario(path)
    assert error.value.field_name == field
    assert field in str(error.value)


def _error(tmp_path, text) -> ScenarioError:
    path = tmp_path / "s.yaml"
    path.write_text(text)
    with pytest.raises(ScenarioError) as error:
        load_scenario(path)
    return error.value


@pytest.mark.parametrize("text, message", [
    ("station:\n  beam:\n    thicknes_m: 0.003\n",
     "scenario field 'station.beam.thicknes_m': unknown; did you mean thickness_m?"),
    ("heuristc:\n  max_steps: 3\n", "scenario field 'heuristc': unknown; did you mean heuristic?"),
    # An inherited field is a valid name of its section; a sibling's field is not.
    ("stiffness:\n  max_step: 3\n",
     "scenario field 'stiffness.max_step': unknown; did you mean max_steps?"),
    ("stiffness:\n  increment_m: 1\n",
     "scenario field 'stiffness.increment_m': unknown; the fields of stiffness are "
     "target_normal_force_N, shear_threshold_N,"),
    # Without a close match: the section's fields, or the sections.
    ("visualization:\n  zzz: 1\n",
     "scenario field 'visualization.zzz': unknown; the fields of visualization are recording_fps"),
    ("qqqq: 1\n", "scenario field 'qqqq': unknown; the sections are station, push,"),
])
def test_an_unknown_key_gets_the_nearest_name_or_its_sections_names(tmp_path, text, message):
    error = _error(tmp_path, text)
    assert str(error).startswith(message)
    assert error.field_name == message.split("'")[1]


@pytest.mark.parametrize("text, message", [
    ("station:\n  beam:\n    thickness_m: {a: 1}\n",
     "scenario field 'station.beam.thickness_m': must be a number (got a mapping)"),
    ("station:\n  beam:\n    thickness_m: thin\n",
     "scenario field 'station.beam.thickness_m': must be a number (got 'thin')"),
    ("station:\n  beam:\n    num_links: 2.5\n",
     "scenario field 'station.beam.num_links': must be an integer (got 2.5)"),
    ("station:\n  beam: 3\n",
     "scenario field 'station.beam': is a section: must be a mapping of its fields (got 3)"),
    ("station:\n", "scenario field 'station': is a section: must be a mapping of its fields (got nothing)"),
    ("station:\n  arm:\n    joint_sensor: 3\n",
     "scenario field 'station.arm.joint_sensor': must be one of 'link', 'motor' (got 3)"),
    ("variation:\n  enabled: maybe\n",
     "scenario field 'variation.enabled': must be true or false (got 'maybe')"),
    ("replay:\n  speeds: 4\n", "scenario field 'replay.speeds': must be a list of numbers (got 4)"),
    ("replay:\n  speeds: [1, fast]\n",
     "scenario field 'replay.speeds': must be a list of numbers (got 'fast' at position 2)"),
])
def test_a_value_of_the_wrong_type_names_its_field(tmp_path, text, message):
    assert str(_error(tmp_path, text)) == message


def test_values_that_drakes_loader_converts_are_accepted(tmp_path):
    path = tmp_path / "s.yaml"
    # PyYAML reads 68.9e9 and 1e-4 as text; Drake's loader converts them, so must we.
    path.write_text("station:\n  beam:\n    youngs_modulus_Pa: 68.9e9\n    num_links: 8.0\n"
                    "stiffness:\n  variance_floor: [1, 1, 1e-4]\nvariation:\n  enabled: false\n")
    s = load_scenario(path)
    assert s.station.beam.youngs_modulus_Pa == 68.9e9 and s.station.beam.num_links == 8
    assert s.stiffness.variance_floor == [1.0, 1.0, 1e-4] and s.variation.enabled is False


def test_file_level_errors_name_the_file(tmp_path):
    missing = tmp_path / "missing.yaml"
    with pytest.raises(ConfigFileError) as error:
        load_scenario(missing)
    assert str(error.value) == f"config file '{missing}': not found"
    broken = tmp_path / "broken.yaml"
    broken.write_text("station: [unclosed\n")
    with pytest.raises(ConfigFileError) as error:
        load_scenario(broken)
    assert str(error.value).startswith(f"config file '{broken}': cannot be read: ")
    assert "broken.yaml" in str(error.value).split("cannot be read", 1)[1]  # where in the file
    listed = tmp_path / "list.yaml"
    listed.write_text("- station\n")
    with pytest.raises(ConfigFileError) as error:
        load_scenario(listed)
    assert str(error.value).startswith(f"config file '{listed}': not a mapping of sections")
    assert isinstance(error.value, ScenarioError)  # the one type the CLI catches
    assert "scenario field" not in str(error.value)


def test_an_empty_file_is_the_defaults(tmp_path):
    path = tmp_path / "empty.yaml"
    path.write_text("# nothing changed\n")
    assert load_scenario(path) == Scenario()


def test_cli_names_a_missing_config_file(tmp_path, capsys):
    assert main(["calibrate", "--config", str(tmp_path / "nope.yaml")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"drake-clamp: config file '{tmp_path / 'nope.yaml'}': not found"]


def _leaf_fields(schema=Scenario, prefix=""):
    for f in dataclasses.fields(schema):
        if dataclasses.is_dataclass(f.type):
            yield from _leaf_fields(f.type, f"{prefix}{f.name}.")
        else:
            yield f"{prefix}{f.name}", f


def test_every_field_declares_its_constraint():
    """A new field without a check fails here (and in validate), so none goes unchecked."""
    leaves = list(_leaf_fields())
    assert len(leaves) > 100
    missing = [name for name, f in leaves if not isinstance(f.metadata.get(CHECK), Check)]
    assert missing == []
    numeric = [name for name, f in leaves if f.type in (int, float, list[float])]
    assert all(_leaf_check(name).kind in ("number", "integer") for name in numeric)


def _leaf_check(name):
    return dict(_leaf_fields())[name].metadata[CHECK]


def test_the_interactions_share_their_common_fields_through_the_base():
    names = lambda cls: {f.name for f in dataclasses.fields(cls)}  # noqa: E731
    shared = names(HeuristicConfig) & names(StiffnessConfig)
    assert shared == names(InteractionConfig)
    assert {"target_normal_force_N", "shear_threshold_N", "torque_threshold_Nm", "settle_s",
            "start_s", "max_steps", "max_duration_s"} == shared
    assert HeuristicConfig().max_steps == 600 and StiffnessConfig().max_steps == 200
    assert HeuristicConfig().max_duration_s == StiffnessConfig().max_duration_s == 1500.0
    assert issubclass(HeuristicConfig, InteractionConfig) and issubclass(StiffnessConfig, InteractionConfig)


def test_yaml_sets_inherited_fields(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text("heuristic:\n  target_normal_force_N: 8.0\n  max_duration_s: 900\n"
                    "  increment_m: 0.001\nstiffness:\n  settle_s: 0.8\n  max_steps: 50\n")
    s = load_scenario(path)
    assert s.heuristic.target_normal_force_N == 8.0 and s.heuristic.max_duration_s == 900.0
    assert s.heuristic.increment_m == 0.001 and s.heuristic.max_steps == 600
    assert s.stiffness.settle_s == 0.8 and s.stiffness.max_steps == 50
    assert s.stiffness.target_normal_force_N == 10.0


def test_the_defaults_taken_from_the_thesis_are_the_thesis():
    """Each default the thesis gives, against the thesis's own figure (section cited)."""
    s = Scenario()
    # 3.1.1: robot 5.17 N/mm along the tool, 6.30 N/mm across; beam mount 10.12 N/mm axially.
    assert (s.station.arm.tool_stiffness_normal_N_per_mm, s.station.arm.tool_stiffness_shear_N_per_mm,
            s.station.beam.mount_axial_stiffness_N_per_m) == (5.17, 6.30, 10120.0)
    # 3.1.1: 6061-T6, 18.9 mm x 3.15 mm.
    assert (s.station.beam.width_m, s.station.beam.thickness_m) == (0.0189, 0.00315)
    # 4.1.2: thresholds 7.5 N and 0.15 N m; epsilon = 0.005 rad (appendix B), mu = 1 mm.
    h = s.heuristic
    assert (h.shear_threshold_N, h.torque_threshold_Nm) == (7.5, 0.15)
    assert s.station.arm.min_joint_move_rad == 0.005
    # Chapter 3: the goal F_z = 10 N; replays unacceptable past 4 N / 0.1 N m (3.2).
    assert h.target_normal_force_N == s.stiffness.target_normal_force_N == 10.0
    assert (s.replay.thesis_shear_limit_N, s.replay.thesis_torque_limit_Nm) == (4.0, 0.1)
    # Table 4.2: seven trials at six increments; 5.3: epsilon = 0.01 rad.
    assert (s.compare.trials, s.compare.cells_per_method) == (7, 6)
    assert s.pose_map.epsilon_rad == 0.01


@pytest.mark.parametrize("section, name", [
    ("push", "start_s"), ("heuristic", "start_s"), ("stiffness", "start_s"),
    ("replay", "start_s"), ("compare", "threshold_start_s")])
def test_every_start_comes_after_the_tare(tmp_path, section, name):
    error = _error(tmp_path, f"{section}:\n  {name}: 0.1\n")
    assert error.field_name == f"{section}.{name}"
    assert "station.sensor.tare_time_s = 0.1 s" in str(error) and "tared away" in str(error)
    path = tmp_path / "later.yaml"
    path.write_text(f"{section}:\n  {name}: 0.05\nstation:\n  sensor:\n    tare_time_s: 0.01\n")
    assert getattr(getattr(load_scenario(path), section), name) == 0.05


def test_integer_bounds_say_why(tmp_path):
    assert str(_error(tmp_path, "compare:\n  trials: 1\n")) == (
        "scenario field 'compare.trials': must be an integer >= 2 (got 1): "
        "a standard deviation needs two trials")
    assert str(_error(tmp_path, "compare:\n  cells_per_method: 7\n")) == (
        "scenario field 'compare.cells_per_method': must be an integer from 1 to 6 (got 7): "
        "Table 4.2 has six increments per method")
    s = Scenario()
    s.heuristic.max_steps = 2.5
    with pytest.raises(ScenarioError, match="'heuristic.max_steps': must be an integer >= 1"):
        validate(s)


def test_the_readme_message_for_a_zero_thickness(tmp_path):
    assert str(_error(tmp_path, "station:\n  beam:\n    thickness_m: 0.0\n")) == \
        "scenario field 'station.beam.thickness_m': must be > 0 (got 0.0)"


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


def test_the_thesis_station_file_is_the_defaults():
    """``diagrams/thesis_station.yaml`` says it holds every value at its default."""
    loaded = load_scenario(DIAGRAMS / "thesis_station.yaml")
    assert loaded.station == Scenario().station
    assert loaded.safety == Scenario().safety and loaded.push == Scenario().push


@pytest.mark.parametrize("path", sorted(DIAGRAMS.glob("*.yaml")), ids=lambda path: path.name)
def test_every_scenario_file_in_diagrams_loads_and_validates(path):
    assert isinstance(load_scenario(path), Scenario)


def test_with_overrides_is_a_validated_copy_that_sets_only_what_it_names():
    base = Scenario()
    s = with_overrides(base, {"station.tool_location_m": 0.355, "heuristic.max_steps": 50.0,
                              "stiffness.target_normal_force_N": 8,
                              "station.arm.joint_velocity_limit_rad_per_s": [0.6, 0.6, 0.8]})
    assert s.station.tool_location_m == 0.355 and s.stiffness.target_normal_force_N == 8.0
    assert s.heuristic.max_steps == 50 and isinstance(s.heuristic.max_steps, int)
    assert s.station.arm.joint_velocity_limit_rad_per_s == [0.6, 0.6, 0.8]
    assert s.station.beam == base.station.beam and s.heuristic.increment_m == base.heuristic.increment_m
    assert base == Scenario()  # the base is untouched, and shares nothing with the copy
    s.station.sensor.resolution[0] = 1.0
    assert base.station.sensor.resolution == Scenario().station.sensor.resolution
    assert with_overrides(base, {}) == base and with_overrides(base, {}) is not base


@pytest.mark.parametrize("overrides, text", [
    ({"station.beam.thicknes_m": 0.004}, "station:\n  beam:\n    thicknes_m: 0.004\n"),
    ({"heuristc.max_steps": 3}, "heuristc:\n  max_steps: 3\n"),
    ({"station.beam.thickness_m": 0.0}, "station:\n  beam:\n    thickness_m: 0.0\n"),
    ({"station.beam.thickness_m": "thin"}, "station:\n  beam:\n    thickness_m: thin\n"),
    ({"station.beam.num_links": 2.5}, "station:\n  beam:\n    num_links: 2.5\n"),
    ({"station.arm.joint_sensor": "elbow"}, "station:\n  arm:\n    joint_sensor: elbow\n"),
    ({"replay.speeds": [1, "fast"]}, "replay:\n  speeds: [1, fast]\n"),
    ({"stiffness.variance_floor": [1.0, 1.0]}, "stiffness:\n  variance_floor: [1.0, 1.0]\n"),
    ({"stiffness.target_normal_force_N": 30.0}, "stiffness:\n  target_normal_force_N: 30.0\n"),
])
def test_with_overrides_says_what_a_scenario_file_says(tmp_path, overrides, text):
    with pytest.raises(ScenarioError) as error:
        with_overrides(Scenario(), overrides)
    assert str(error.value) == str(_error(tmp_path, text))


@pytest.mark.parametrize("name, message", [
    ("station.beam", "'station.beam': is a section, not a value: set one of its fields, "
                     "youngs_modulus_Pa,"),
    ("station.tool_location_m.x", "'station.tool_location_m': is a value, not a section "
                                  "(has no field 'x')"),
])
def test_with_overrides_sets_values_not_sections(name, message):
    with pytest.raises(ScenarioError, match=re.escape(message)):
        with_overrides(Scenario(), {name: 1})


def test_with_overrides_names_what_it_set_when_another_field_breaks():
    with pytest.raises(ScenarioError) as error:
        with_overrides(Scenario(), {"safety.shear_N": 5.0})
    assert error.value.field_name == "heuristic.shear_threshold_N"
    assert str(error.value).endswith("is not below its safety limit 5.0 (with safety.shear_N = 5)")
    with pytest.raises(ScenarioError, match=r"\(at the sweep point safety.shear_N = 5\)$"):
        with_overrides(Scenario(), {"safety.shear_N": 5.0}, where="at the sweep point")


def test_with_overrides_on_a_station_alone_names_its_own_fields():
    """A ``StationConfig`` (as the calibration and the noise-free station vary it) is
    overlaid and validated alone: its fields' names, its sections' checks."""
    base = StationConfig()
    station = with_overrides(base, {"beam.mount_axial_stiffness_N_per_m": 1e9,
                                    "arm.encoder_counts_per_turn": [0, 0, 0]})
    assert station.beam.mount_axial_stiffness_N_per_m == 1e9 and base == StationConfig()
    assert station.arm.encoder_counts_per_turn == [0.0, 0.0, 0.0]
    assert station.sensor == base.sensor and station.tool_location_m == base.tool_location_m
    with pytest.raises(ScenarioError, match=re.escape("'beam.thicknes_m': unknown; did you "
                                                      "mean thickness_m?")):
        with_overrides(base, {"beam.thicknes_m": 0.004})
    with pytest.raises(ScenarioError, match=r"'tool_location_m': 0.9 m is outside the beam's "):
        with_overrides(base, {"tool_location_m": 0.9})
    with pytest.raises(ScenarioError, match=r"'arm.command_latency_s': must be a whole number.* "
                                            r"\(with arm.command_period_s = 0.03\)$"):
        with_overrides(base, {"arm.command_period_s": 0.03})
    with pytest.raises(ScenarioError, match="the fields are tool_location_m, time_step_s, arm"):
        with_overrides(base, {"xyz": 1})


def test_with_overrides_takes_numpy_values_as_python_ones():
    import numpy as np

    s = with_overrides(Scenario(), {"station.sensor.resolution": 2 * np.array([0.5, 0.25, 1.0]),
                                    "station.tool_location_m": np.float64(0.355),
                                    "stiffness.variance_floor": [np.float64(2.0), 1.0, 1e-4]})
    assert s.station.sensor.resolution == [1.0, 0.5, 2.0]
    assert s.station.tool_location_m == 0.355 and s.stiffness.variance_floor == [2.0, 1.0, 1e-4]
    assert all(type(v) is float for v in s.station.sensor.resolution + s.stiffness.variance_floor)


def test_the_beam_s_mechanics_is_the_station_s_on_plain_numbers():
    """``BeamConfig``'s figures are ``physics.beams``'s, which imports nothing (so the
    scenario can call it without a cycle) and knows no scenario."""
    import subprocess
    import sys

    from drake_clamp.physics import beams

    beam = Scenario().station.beam
    assert beam.second_moment_m4 == beams.second_moment_m4(0.0189, 0.00315)
    assert beam.free_length_m(0.415) == beams.free_length_m(0.415, 0.031)
    assert beam.euler_bernoulli_stiffness_N_per_m(0.415) == beams.cantilever_stiffness_N_per_m(
        68.9e9 * 0.0189 * 0.00315**3 / 12.0, 0.415 - 0.031)
    assert beams.encoder_resolution_rad([4.0, 0.0]) == [math.pi / 2, 0.0]
    loaded = subprocess.run([sys.executable, "-c", "import sys, drake_clamp.physics.beams; "
                             "print(sorted(m for m in sys.modules if m.startswith(('drake_clamp', "
                             "'pydrake'))))"], capture_output=True, text=True, check=True).stdout
    assert loaded.strip() == "['drake_clamp', 'drake_clamp.physics', 'drake_clamp.physics.beams']"


def test_a_t_z_cap_at_the_safety_stop_is_refused_naming_the_field():
    from drake_clamp.scenario import ScenarioError, with_overrides
    with pytest.raises(ScenarioError, match=r"'spatial_clamp.torque_z_cap_Nm': 2.5 N m is not "
                                            r"below the safety stop's safety.torque_z_Nm"):
        with_overrides(Scenario(), {"spatial_clamp.torque_z_cap_Nm": 2.5})
    with_overrides(Scenario(), {"spatial_clamp.torque_z_cap_Nm": 2.4})  # below: accepted
