"""The command line as a user runs it: JSON keys, report folders, the diagram picture."""

import json
import os
from pathlib import Path

import pytest

from drake_clamp import __version__
from drake_clamp.cli import _check_options, build_parser, main, resolve_jobs, scenario_from_args
from drake_clamp.experiments.campaign import Backend
from drake_clamp.diagrams import stable_graphviz
from drake_clamp.scenario import Scenario, StationConfig
from drake_clamp.station.station import MakeClampStation

REPO = Path(__file__).resolve().parents[1]


def test_calibrate_json_has_the_documented_keys(tmp_path):
    out = tmp_path / "cal.json"
    assert main(["calibrate", "--json", str(out)]) == 0
    summary = json.loads(out.read_text())
    for key in ("robot_normal_N_per_mm", "robot_shear_N_per_mm", "beam_normal_N_per_mm",
                "beam_axial_N_per_mm", "beam_normal_analytic_N_per_mm"):
        assert summary[key] > 0


QUICK_DEMO = """
demo:
  compare_cells: 1
  control_speeds: [8]
  control_worlds: 1
replay:
  speeds: [1, 8]
pose_map:
  location_step_m: 0.05
  max_measurements: 3
  replay_location_m: 0.34
  replay_measurements: 2
  replay_speeds: [1, 8]
  evaluation_locations_m: [0.39]
"""


@pytest.mark.slow  # every chapter, about 5 minutes; the chapters' own tests cover the parts
def test_demo_writes_a_report_and_never_writes_into_a_foreign_folder(tmp_path):
    out = tmp_path / "report"
    config = tmp_path / "quick.yaml"
    config.write_text(QUICK_DEMO)  # fewer speeds and locations: the same code, sooner
    assert main(["demo", "--config", str(config), "--out", str(out)]) == 0
    for name in ("report.md", "summary.json", "push_wrench.png", "push.html", "learn.html",
                 "interaction_log.csv", "learn_wrench.png", "loess_fit.png", "replay_wrench.png",
                 "appendix_a_kinematic_wrench.png", "appendix_a_map_wrench.png", "replay.html",
                 "chapter5/ground_truth.npz"):
        assert (out / name).stat().st_size > 0
    summary = json.loads((out / "summary.json").read_text())
    # the push stops at the shared T_y limit (1 N m) with about 5 N of F_z
    assert summary["push"]["final_normal_force_N"] > 4.0
    learn = summary["learn"]
    for key in ("iterations", "increments", "corrections", "duration_s", "final_normal_force_N",
                "max_abs_shear_N", "max_abs_torque_Nm", "succeeded", "log_path"):
        assert key in learn
    reproduce = summary["reproduce"]
    for row in reproduce["speeds"]:
        assert set(row) >= {"speed", "duration_s", "max_abs_shear_N", "max_abs_torque_Nm",
                            "final_normal_force_fraction", "acceptable"}
    # Replay is faster than learning: 8x is acceptable.
    assert reproduce["fastest_acceptable_speed"] == 8
    assert reproduce["start_pose"] == "kinematic"
    assert {"fastest_acceptable_speed_thesis_limits"} <= set(reproduce)
    assert all("acceptable_thesis_limits" in row for row in reproduce["speeds"])
    compare = summary["compare_stiffness"]
    assert {(r["algorithm"], r["variant"]) for r in compare["rows"]} == {
        ("heuristic", "as_written"), ("stiffness", "joint_by_joint"), ("stiffness", "synchronized")}
    assert compare["safety_limits"] == {"normal_N": 30.0, "shear_N": 30.0, "torque_Nm": 1.0}
    assert compare["joint_sensor"] == "link" and compare["trial_variation"]["enabled"]
    for row in compare["rows"]:
        assert {"duration_s_mean", "duration_s_std", "peak_abs_shear_N", "peak_abs_torque_Nm",
                "success_rate", "final_normal_force_N_std", "iterations_std"} <= set(row)
    # the synchronized variant: at least twice the heuristic's speed at about 1 N
    assert compare["time_ratio_at_1N"] > 2.0 and compare["iteration_ratio_at_1N"] > 2.0
    campaign = summary["pose_map"]  # over worlds: the zero-tolerance world first
    # the demo's chapter 5: the zero world and demo.pose_map_worlds (2) drawn worlds
    assert [w["tolerances"] for w in campaign["worlds"]] == ["none"] + ["published"] * 2
    assert len(campaign["saving_by_world"]) == 3
    pose_map = campaign["by_world"][0]
    for strategy in ("active", "linear"):
        s = pose_map["strategies"][strategy]
        assert len(s["sigma_bar_rad"]) == len(s["sequence_mm"]) == 3
        assert len(s["coverage_2sigma"]) == len(s["coverage_2sigma_predictive"]) == 3
        assert s["stopping_std"] == "predictive"
        assert s["replay"] and "fastest_acceptable_speed" in s
        assert set(s["replays_by_start_pose"]) == {"kinematic", "map"}
    assert pose_map["replay_start_pose"] == "kinematic"
    assert pose_map["truth"] == "noise-free" and pose_map["stopping_std"] == "predictive"
    control = summary["compare_control"]
    assert {(r["method"], r["case"]) for r in control["rows"]} == {
        (m, c) for m in ("heuristic", "stiffness", "map", "admittance", "map_admittance")
        for c in ("learned", "unmeasured", "shifted")}
    assert set(control["time_optimal_bound_s"]) == {"learned", "unmeasured", "shifted"}
    for name in ("chapter4/table_4_2.md", "chapter4/iterations.png", "chapter5/sigma_bar.png",
                 "control/compare_control.md", "control/control_shifted.png"):
        assert (out / name).stat().st_size > 0
    assert "<html" in (out / "push.html").read_text()[:2000].lower()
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


def test_reproduce_from_a_folder_without_a_log_exits_2(tmp_path, capsys):
    assert main(["reproduce", "--from", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "interaction_log.csv" in err[0] and "not found" in err[0]


def test_report_folder_is_reused_only_when_it_is_ours(tmp_path):
    from drake_clamp.report.output import OutputError, prepare_report_dir
    ours = prepare_report_dir(tmp_path / "r")
    (ours / "old.png").write_text("x")
    assert prepare_report_dir(ours) == ours  # an earlier report may be replaced
    (tmp_path / "file").write_text("x")
    with pytest.raises(OutputError, match="is a file"):
        prepare_report_dir(tmp_path / "file")


def test_learn_runs_either_algorithm_and_exits_1_with_one_reason_when_it_fails(tmp_path, capsys):
    # A short target (2 N) keeps both runs to a few seconds of wall time.  The stiffness run
    # starts from the model's K_m (no probes: test_stiffness_station runs them): ``learn``
    # measures the true K_m at every record's pose for its plot, 11 s simulated a pose.
    config = tmp_path / "short.yaml"
    config.write_text("heuristic:\n  target_normal_force_N: 2.0\n"
                      "stiffness:\n  target_normal_force_N: 2.0\n  variant: synchronized\n"
                      "  start: model\n")
    for algorithm in ("heuristic", "stiffness"):
        out = tmp_path / algorithm
        assert main(["learn", "--algorithm", algorithm, "--config", str(config),
                     "--out", str(out)]) == 0
        summary = json.loads((out / "learn_summary.json").read_text())
        assert summary["algorithm"] == algorithm and summary["succeeded"]
        assert summary["stopped_on_safety"] is False
        assert summary["final_normal_force_N"] >= 2.0
        assert (out / "interaction_log.csv").stat().st_size > 0
        assert (out / "learn_wrench.png").stat().st_size > 0
        assert (out / "learn_stiffness.png").exists() == (algorithm == "stiffness")
    # A beam twice as thick (8x as stiff): the first 2 mm increment twists it past the
    # torque limit.  The run stops safely, exits 1, and says why in one line.
    stiff = tmp_path / "stiff.yaml"
    stiff.write_text(config.read_text() + "station:\n  beam:\n    thickness_m: 0.0063\n")
    out = tmp_path / "stiff"
    capsys.readouterr()
    assert main(["learn", "--config", str(stiff), "--out", str(out)]) == 1
    console = capsys.readouterr().out
    summary = json.loads((out / "learn_summary.json").read_text())
    assert summary["algorithm"] == "heuristic" and not summary["succeeded"]
    # The shared safety stop ended the run at the first sample over the 1 N m limit.
    assert summary["stopped_on_safety"] is True
    assert 1.0 < summary["max_abs_torque_Nm"] < 1.3  # one 10 ms sample past the limit
    reason = summary["failure_reason"]
    assert "\n" not in reason and reason.startswith("torque over its safety limit after 1 increment")
    assert "2 mm increment changed" in reason and "try " in reason
    # The summary names the other controller in words, the console adds its flag.
    assert "try the stiffness-based controller (Algorithm 3), " in reason
    assert "try the stiffness-based controller (Algorithm 3, --algorithm stiffness), " in console


def _one_line_exit_2(capsys, argv) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("drake-clamp: "), err
    return err[0]



def test_set_is_applied_after_config_and_no_variation(tmp_path):
    config = tmp_path / "s.yaml"
    config.write_text("stiffness:\n  target_normal_force_N: 6.0\n  max_steps: 50\n")
    args = build_parser().parse_args([
        "learn", "--config", str(config), "--no-variation",
        "--set", "stiffness.target_normal_force_N=8", "--algorithm", "stiffness",
        "--out", str(tmp_path / "X"), "--set", "station.arm.joint_velocity_limit_rad_per_s=0.6/0.6/0.8"])
    s = scenario_from_args(args)  # nothing simulated
    assert s.stiffness.target_normal_force_N == 8.0 and s.stiffness.max_steps == 50
    assert s.variation.enabled is False
    assert s.station.arm.joint_velocity_limit_rad_per_s == [0.6, 0.6, 0.8]
    later = build_parser().parse_args(["calibrate", "--no-variation", "--set", "variation.enabled=true"])
    assert scenario_from_args(later).variation.enabled is True
    assert scenario_from_args(build_parser().parse_args(["push"])) == Scenario()


@pytest.mark.parametrize("settings, message", [
    (["station.beam.thicknes_m=0.004"],
     "drake-clamp: scenario field 'station.beam.thicknes_m': unknown; did you mean thickness_m?"),
    (["station.beam.thickness_m=thin"],
     "drake-clamp: scenario field 'station.beam.thickness_m': must be a number (got 'thin')"),
    (["station.arm.joint_velocity_limit_rad_per_s=0.6/0.6"],
     "'station.arm.joint_velocity_limit_rad_per_s': must list 3 values, one per joint"),
    (["safety.shear_N=5"], "'heuristic.shear_threshold_N': 7.5 is not below its safety limit 5.0 "
                           "(with safety.shear_N = 5)"),
    (["station.beam.thickness_m"], "--set 'station.beam.thickness_m': give FIELD=VALUE"),
    (["heuristic.max_steps=5", "heuristic.max_steps=6"], "--set heuristic.max_steps: given twice"),
])
def test_a_bad_set_exits_2_with_one_line_before_any_folder_is_made(tmp_path, capsys, settings,
                                                                   message):
    out = tmp_path / "X"
    sets = [part for setting in settings for part in ("--set", setting)]
    line = _one_line_exit_2(capsys, ["learn", *sets, "--algorithm", "stiffness", "--out", str(out)])
    assert message in line, line
    assert not out.exists()

CAMPAIGNS = ["compare-stiffness", "pose-map", "compare-control", "demo"]


@pytest.mark.parametrize("command", CAMPAIGNS)
@pytest.mark.parametrize("jobs", ["0", "-3"])
def test_bad_jobs_exit_2_before_any_folder_is_made(tmp_path, capsys, command, jobs):
    out = tmp_path / "out"
    line = _one_line_exit_2(capsys, [command, "--jobs", jobs, "--out", str(out)])
    assert "--jobs: must be a positive number" in line and f"(got {jobs})" in line
    assert not out.exists()


def test_jobs_minus_one_means_every_core(capsys):
    import os
    assert resolve_jobs(-1) == (os.cpu_count() or 1)
    assert "all" in capsys.readouterr().out and resolve_jobs(3) == 3


@pytest.mark.parametrize("command", CAMPAIGNS)
@pytest.mark.parametrize("options, expected", [
    (["--backend", "joblib", "--scheduler", "tcp://127.0.0.1:8786"],
     "--scheduler: a Dask scheduler's address needs --backend dask"),
    (["--scheduler", "foo"], "--scheduler: 'foo' is not a Dask scheduler address"),
    (["--backend", "dask", "--scheduler", "http://127.0.0.1:8786"],
     "--scheduler: 'http://127.0.0.1:8786' is not a Dask scheduler address"),
    (["--scheduler", "tcp://127.0.0.1:1"],
     "--scheduler: cannot reach a Dask scheduler at tcp://127.0.0.1:1 within 0.5 s"),
])
def test_bad_backend_or_scheduler_exits_2_before_any_folder_is_made(tmp_path, capsys, monkeypatch,
                                                                    command, options, expected):
    import drake_clamp.experiments.campaign as campaign
    monkeypatch.setattr(campaign, "SCHEDULER_TIMEOUT_S", 0.5)  # nothing answers on port 1
    out = tmp_path / "out"
    line = _one_line_exit_2(capsys, [command, *options, "--out", str(out)])
    assert expected in line, line
    assert not out.exists()


@pytest.mark.parametrize("command", CAMPAIGNS)
def test_an_unknown_backend_is_refused_by_argparse(tmp_path, capsys, command):
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as exit_:  # argparse: the choices, on the usage line
        main([command, "--backend", "ray", "--out", str(out)])
    assert exit_.value.code == 2 and "--backend" in capsys.readouterr().err
    assert not out.exists()


def test_campaign_options_make_one_backend(tmp_path):
    from drake_clamp.scenario import Scenario

    def backend(*argv, scenario=None):
        args = build_parser().parse_args([*argv, "--out", str(tmp_path / "out")])
        _check_options(args, scenario or Scenario())
        return args.backend_spec

    assert backend("compare-stiffness") == Backend("joblib", 2)  # the default: 2 processes
    assert backend("pose-map", "--jobs", "3") == Backend("joblib", 3)
    assert backend("compare-control", "--backend", "dask") == Backend("dask", 2)
    assert backend("compare-stiffness", "--backend", "dask", "--jobs", "1") == Backend("dask", 1)
    demo = Scenario()
    demo.demo.jobs = 3
    assert backend("demo", scenario=demo) == Backend("joblib", 3)  # demo.jobs, unless --jobs
    assert backend("demo", "--jobs", "1", scenario=demo) == Backend("joblib", 1)
    args = build_parser().parse_args(["calibrate"])
    _check_options(args, Scenario())
    assert not hasattr(args, "backend_spec")  # not a campaign


def test_unwritable_outputs_exit_2_before_simulating(tmp_path, capsys):
    missing = tmp_path / "nodir" / "x.json"
    line = _one_line_exit_2(capsys, ["push", "--json", str(missing)])
    assert "--json" in line and "does not exist" in line
    line = _one_line_exit_2(capsys, ["learn", "--out", str(tmp_path), "--html", str(tmp_path)])
    assert "--html" in line and "is a folder" in line
    (tmp_path / "afile").write_text("keep me")
    line = _one_line_exit_2(capsys, ["learn", "--out", str(tmp_path / "afile" / "run")])
    assert "--out" in line and "is a file, not a folder" in line
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        if not os.access(locked, os.W_OK):  # root may write anywhere
            line = _one_line_exit_2(capsys, ["compare-stiffness", "--out", str(locked / "r")])
            assert "not writable" in line
    finally:
        locked.chmod(0o700)
    assert (tmp_path / "afile").read_text() == "keep me"
    line = _one_line_exit_2(capsys, ["learn", "--out", "/proc/drake-clamp-test/run"])
    assert "--out" in line and "cannot create it" in line


def test_version_and_help_read_as_plain_text(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["--version"])
    assert exit_.value.code == 0 and capsys.readouterr().out.strip() == f"drake-clamp {__version__}"
    text = build_parser().format_help()
    assert "``" not in text and "demo" in text
    with pytest.raises(SystemExit):
        main(["demo", "--help"])
    demo = " ".join(capsys.readouterr().out.split())
    assert all(part in demo for part in ("calibration", "chapter 3", "chapter 4", "chapter 5"))


def test_every_user_error_is_one_base_and_the_rest_are_not():
    from drake_clamp.errors import OptionError, UserError
    from drake_clamp.experiments.campaign import SchedulerError
    from drake_clamp.experiments.runner import SimulationDiverged
    from drake_clamp.experiments.sweep import SweepError
    from drake_clamp.learning.gp_pose_map import PoseMapFileError
    from drake_clamp.learning.interaction_log import LogError
    from drake_clamp.learning.bag_import import BagError
    from drake_clamp.learning.map_file import PoseMapError
    from drake_clamp.methods import UnknownMethodError
    from drake_clamp.station.kinova import SensorMountingError, StartPoseError
    from drake_clamp.report.output import OutputError
    from drake_clamp.scenario import ConfigFileError, ScenarioError

    for error in (OptionError, OutputError, ScenarioError, ConfigFileError, SweepError,
                  PoseMapFileError, PoseMapError, LogError, BagError, StartPoseError,
                  SensorMountingError, UnknownMethodError):
        assert issubclass(error, UserError) and issubclass(error, ValueError), error
    assert not issubclass(SimulationDiverged, UserError)
    assert not issubclass(SchedulerError, UserError)
    from drake_clamp.errors import RunFailed
    from drake_clamp.experiments.drill_through import MapLearningError
    assert issubclass(MapLearningError, RunFailed) and not issubclass(RunFailed, UserError)


def test_hardware_does_not_import_the_commands_layer():
    import ast
    import drake_clamp.hardware as hardware
    tree = ast.parse(open(hardware.__file__).read())
    imported = {node.module for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)}
    imported |= {alias.name for node in ast.walk(tree) if isinstance(node, ast.Import)
                 for alias in node.names}
    assert not any(name and name.startswith("drake_clamp.commands") for name in imported)
    assert "drake_clamp" not in imported


def test_the_command_line_names_the_flag_of_a_choice_a_message_names_in_words():
    from drake_clamp.cli import with_flags
    from drake_clamp.diagnosis import STIFFNESS_CONTROLLER
    line = f"torque over its safety limit ...; try {STIFFNESS_CONTROLLER}, which corrects all"
    assert with_flags(line, "learn").endswith(
        "try the stiffness-based controller (Algorithm 3, --algorithm stiffness), which corrects all")
    assert with_flags("...; fit a GP map", "fit").endswith("fit a GP map (--method gp)")
    assert "fit a GP map (drake-clamp fit --method gp) over" in with_flags(
        "fit a GP map over logs", "trajectory")
    assert with_flags("try heuristic.max_steps >= 70", "learn") == "try heuristic.max_steps >= 70"
