"""Parameter sweeps (``drake-clamp sweep``, ``drake_clamp.experiments.sweep``): the grid is
read and validated as a scenario file is, before anything simulates; a real sweep runs every
point and lays its JSON out as documented."""

import json

import pytest

from drake_clamp.cli import main
from drake_clamp.experiments.sweep import RUNS, SweepResult, plan_sweep
from drake_clamp.report.markdown import sweep_table
from drake_clamp.report.plots import plot_sweep
from drake_clamp.scenario import Scenario


def _one_line_exit_2(capsys, argv) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("drake-clamp: "), err
    return err[0]


THICKNESS = "station.beam.thickness_m"


@pytest.mark.parametrize("grid, message", [
    (["--param", "station.beam.thicknes_m", "--values", "0.003"],
     "scenario field 'station.beam.thicknes_m': unknown; did you mean thickness_m?"),
    (["--param", THICKNESS, "--values", "0.003,abc"],
     f"scenario field '{THICKNESS}': must be a number (got 'abc')"),
    (["--param", THICKNESS, "--values", "0.003,-0.001"],  # the second point is the bad one
     f"scenario field '{THICKNESS}': must be > 0 (got -0.001)"),
    (["--param", "station.arm.joint_velocity_limit_rad_per_s", "--values", "0.6/0.6/0.8,0.6/0.6"],
     "'station.arm.joint_velocity_limit_rad_per_s': must list 3 values, one per joint"),
    (["--param", "heuristic.max_steps", "--values", "10,10.5"],
     "'heuristic.max_steps': must be an integer (got 10.5)"),
    (["--param", "station.beam", "--values", "1"], "'station.beam': is a section, not a value"),
    (["--param", "station.arm.command_period_s", "--values", "0.01,0.03"],  # between fields
     "'station.arm.command_latency_s': must be a whole number of command periods (0.03 s; got "
     "0.01) (at the sweep point station.arm.command_period_s = 0.03)"),
    (["--param", "station.tool_location_m", "--values", "0.415,0.2"],
     "'station.tool_location_m': X_w = 0.2 m: tool pose"),
    (["--param", THICKNESS, "--param", "stiffness.target_normal_force_N", "--values", "0.003"],
     "--param/--values: 2 --param but 1 --values"),
    (["--param", THICKNESS, "--values", "0.003", "--param", THICKNESS, "--values", "0.004"],
     f"--param {THICKNESS}: given twice"),
    (["--param", THICKNESS, "--values", "0.003,0.003"], "0.003 is given twice"),
    (["--param", THICKNESS, "--values", "0.003,,0.004"], "value 2 of 3 is empty"),
    (["--param", THICKNESS, "--values", "0.003", "--plot", "fastest_acceptable_speed"],
     "--plot 'fastest_acceptable_speed': not reported by --run stiffness; one of iterations,"),
])
def test_a_bad_grid_exits_2_with_one_line_before_any_folder_is_made(tmp_path, capsys, grid,
                                                                      message):
    out = tmp_path / "sweep"
    line = _one_line_exit_2(capsys, ["sweep", "--run", "stiffness", *grid, "--out", str(out)])
    assert message in line
    assert not out.exists()


def test_values_are_read_as_a_scenario_file_would_and_the_grid_is_their_product():
    base = Scenario()
    plan = plan_sweep(base, ["station.arm.joint_velocity_limit_rad_per_s", "heuristic.max_steps",
                             "variation.enabled", "station.beam.thickness_m"],
                      ["0.6/0.6/0.8,1/1/1", "50", "true,false", "3.5e-3"], "learn")
    assert plan.plot_key == "duration_s"
    assert len(plan.points) == len(plan.scenarios) == 4
    first, last = plan.points[0], plan.points[-1]
    assert first["station.arm.joint_velocity_limit_rad_per_s"] == [0.6, 0.6, 0.8]
    assert last["station.arm.joint_velocity_limit_rad_per_s"] == [1.0, 1.0, 1.0]
    # the first field varies slowest; every value has its field's type
    assert [p["variation.enabled"] for p in plan.points] == [True, False, True, False]
    assert isinstance(first["heuristic.max_steps"], int)
    assert first["station.beam.thickness_m"] == 0.0035  # '3.5e-3' is text to YAML, as in a file
    s = plan.scenarios[-1]
    assert s.station.arm.joint_velocity_limit_rad_per_s == [1.0, 1.0, 1.0]
    assert s.heuristic.max_steps == 50 and not s.variation.enabled
    assert s.station.beam.thickness_m == 0.0035 and s.station.beam.width_m == base.station.beam.width_m
    assert base.heuristic.max_steps == 600 and base.variation.enabled  # the base is untouched


def test_the_plot_draws_flags_choices_and_missing_values(tmp_path):
    points = [{"params": {"stiffness.variant": variant, "station.arm.command_latency_s": latency},
               "summary": {"succeeded": ok, "fastest_acceptable_speed": speed}}
              for variant, latency, ok, speed in (("joint_by_joint", 0.0, True, 64.0),
                                                  ("joint_by_joint", 0.02, False, None),
                                                  ("synchronized", 0.0, True, 96.0),
                                                  ("synchronized", 0.02, True, 32.0))]
    summary = SweepResult(run="reproduce", points=points, backend="", wall_time_s=0.0,
                          plot_key="succeeded",
                          fields=["stiffness.variant", "station.arm.command_latency_s"])
    for key in ("succeeded", "fastest_acceptable_speed"):
        path = plot_sweep(summary, key, tmp_path / f"{key}.png")
        assert path.stat().st_size > 10_000


def test_the_table_says_why_each_failed_point_stopped():
    summary = SweepResult(run="learn", backend="", wall_time_s=0.0, plot_key="succeeded",
                          fields=["station.beam.thickness_m"], points=[
        {"params": {"station.beam.thickness_m": 0.004},
         "summary": {"succeeded": True, "failure_reason": ""}},
        {"params": {"station.beam.thickness_m": 0.005},
         "summary": {"succeeded": False, "failure_reason": "torque over its safety limit"}},
        {"params": {"station.beam.thickness_m": 0.006},
         "summary": {"learning_succeeded": False, "learning_failure_reason": "shear"}}])
    table = sweep_table(summary, ["succeeded"]).splitlines()
    assert table[-3:] == ["Why the failed points stopped:",
                          "- station.beam.thickness_m = 0.005: torque over its safety limit",
                          "- station.beam.thickness_m = 0.006: shear"]


def test_a_stiffness_sweep_reaches_each_target_and_a_thicker_beam_twists_more(tmp_path):
    # 2 beam thicknesses x 2 targets, without trial variation: four short Algorithm-3 runs,
    # on one job (a joblib pool's start-up is most of a run this short; two jobs:
    # test_campaign's).
    out, json_path = tmp_path / "sweep", tmp_path / "sweep_copy.json"
    assert main(["sweep", "--run", "stiffness", "--no-variation", "--jobs", "1",
                 "--param", THICKNESS, "--values", "0.00315,0.0045",
                 "--param", "stiffness.target_normal_force_N", "--values", "2,4",
                 "--out", str(out), "--json", str(json_path)]) == 0
    result = json.loads((out / "sweep.json").read_text())
    assert json.loads(json_path.read_text()) == result
    assert result["run"] == "stiffness" and result["wall_time_s"] > 0
    assert result["backend"].startswith("joblib")
    assert result["fields"] == [THICKNESS, "stiffness.target_normal_force_N"]
    assert [tuple(p["params"].values()) for p in result["points"]] == [
        (0.00315, 2.0), (0.00315, 4.0), (0.0045, 2.0), (0.0045, 4.0)]  # grid order
    margin = Scenario().stiffness.final_margin_N
    for point in result["points"]:
        s, target = point["summary"], point["params"]["stiffness.target_normal_force_N"]
        # every numeric key is one --plot may name, and the other way round
        assert {k for k, v in s.items() if isinstance(v, (bool, int, float))} == \
            set(RUNS["stiffness"].reported)
        # Algorithm 3 stops at the target; its last increment asks for at most target +
        # margin, and a K^-1 move that also cancels the shear lands within another margin of
        # that request (2.77 N for a 2.5 N request on the 4.5 mm beam, 2 N target)
        assert s["succeeded"] and target <= s["final_normal_force_N"] <= target + 2 * margin, point
    by = {tuple(p["params"].values()): p["summary"] for p in result["points"]}
    for target in (2.0, 4.0):
        # A beam 1.43x thicker bends 2.9x stiffer (E b h^3 / 12): the same minimum joint
        # moves twist the contact more.
        assert by[(0.0045, target)]["peak_abs_torque_Nm"] > \
            1.5 * by[(0.00315, target)]["peak_abs_torque_Nm"]
    table = (out / "sweep.md").read_text().strip().splitlines()
    assert len(table) == 2 + 4 and table[0].startswith(f"| {THICKNESS} |")
    assert (out / "sweep_duration_s.png").stat().st_size > 10_000
