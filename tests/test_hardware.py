"""With a real robot: logs in (hand-written, no sidecar, or learned on the station), pose
maps, the next location, joint trajectories out, and a trajectory file replayed."""

import json
from pathlib import Path

import numpy as np
import pytest

from drake_clamp.cli import main
from drake_clamp.hardware import force_levels_N, parse_candidates
from drake_clamp.learning.active import next_location, sigma_bar
from drake_clamp.learning.interaction_log import read_log, write_log
from drake_clamp.learning.map_file import PoseMapError, PoseMapFile, Samples
from drake_clamp.learning.trajectory import make_trajectory, read_trajectory

REPLAY_KEYS = {"speed", "duration_s", "start_pose", "max_abs_shear_N", "max_abs_torque_Nm",
               "connection_wrench", "final_normal_force_fraction", "force_ok", "shear_ok",
               "torque_ok", "acceptable", "failed_on", "acceptable_thesis_limits",
               "failed_on_thesis_limits", "stopped_on_safety", "safety_stop", "safety_channel",
               "saturated_channels"}


def true_pose(force, location):
    """A smooth made-up robot: angles linear in F_z, the slope and offset varying with X_w."""
    force, location = np.asarray(force, dtype=float), np.asarray(location, dtype=float)
    d = location - 0.365
    return np.column_stack([-2.33 + 0.8 * d + (0.004 + 0.02 * d) * force,
                            1.92 - 0.6 * d - (0.005 - 0.01 * d) * force + 0.0 * location,
                            0.40 + 0.3 * d + 0.004 * force + 0.0 * location])


def hand_written_log(path: Path, location: float, header=True, kinds=None, seed=0,
                     location_column=False) -> Path:
    """A robot's CSV in the documented columns: no sidecar, no commanded angles, the
    location as a '# X_w:' header line (or a column), accepted as true/false."""
    rng = np.random.default_rng(seed)
    forces = np.arange(0.0, 10.01, 1.0)
    theta = true_pose(forces, location) + rng.normal(0, 0.001, (len(forces), 3))
    lines = []
    if header:
        lines += ["# robot: Kinova MICO (joints 2, 3, 5)", "# sensor: ATI Mini45",
                  f"# X_w: {location}"]
    columns = ["time_s", "F_z_N", "F_x_N", "T_y_Nm", "theta_1_rad", "theta_2_rad",
               "theta_3_rad", "kind", "accepted"] + (["tool_location_m"] if location_column else [])
    lines.append(",".join(columns))
    for k, f in enumerate(forces):
        kind = "initial" if k == 0 else (kinds or {}).get(k, "increment")
        cells = [f"{3.0 * k:.2f}", f"{f:.4f}", "0.8", "-0.02", *(f"{v:.6f}" for v in theta[k]),
                 kind, "true"] + ([str(location)] if location_column else [])
        lines.append(",".join(cells))
        # a rejected step between accepted ones: not a pose
        lines.append(",".join([f"{3.0 * k + 1.5:.2f}", f"{f + 0.3:.4f}", "9.0", "0.3",
                               *(f"{v + 0.05:.6f}" for v in theta[k]), "increment", "false"]
                              + ([str(location)] if location_column else [])))
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.fixture(scope="module")
def robot_logs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("robot")
    return [hand_written_log(folder / f"robot_{1e3 * x:.0f}.csv", x, seed=i)
            for i, x in enumerate((0.335, 0.395))]


@pytest.fixture(scope="module")
def robot_map(robot_logs, tmp_path_factory) -> Path:
    """``drake-clamp fit`` of the two robot logs: a GP map file."""
    path = tmp_path_factory.mktemp("map") / "gp.json"
    assert main(["fit", *sum((["--log", str(p)] for p in robot_logs), []), "--out", str(path)]) == 0
    return path


def test_the_force_levels_are_one_rule_for_chapter_5_and_the_robot_commands():
    """Eq. 5.11's levels stop at the largest one not above the target, wherever they are made."""
    from drake_clamp.experiments import chapter5
    from drake_clamp.learning import active
    from drake_clamp.scenario import Scenario, with_overrides
    assert force_levels_N is active.force_levels_N
    # The thesis's grid, 0 to 10 N every 0.5 N, as it always was (21 levels, exactly).
    assert np.array_equal(chapter5.force_levels_N(Scenario()), np.arange(21) * 0.5)
    assert np.array_equal(force_levels_N(10.0, 0.5), np.arange(21) * 0.5)
    # 10.3 N: the top level is 10 N in both (rounding gave 10.5 N, above the target).
    scenario = with_overrides(Scenario(), {"stiffness.target_normal_force_N": 10.3})
    assert chapter5.force_levels_N(scenario)[-1] == force_levels_N(10.3, 0.5)[-1] == 10.0
    assert len(force_levels_N(0.3, 0.1)) == 4  # 0.3 / 0.1 = 2.9999999999999996: still 0.3 N


def _one_line_error(capsys, argv) -> str:
    assert main([str(a) for a in argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("drake-clamp: ")
    return err[0]


def test_a_hand_written_csv_without_sidecar_reads_and_fits(tmp_path, capsys):
    path = hand_written_log(tmp_path / "robot.csv", 0.365)
    assert not path.with_suffix(".json").exists()
    log = read_log(path)
    assert log.tool_location_m == 0.365 and len(log) == 22
    assert log.metadata["robot"].startswith("Kinova") and np.all(np.isnan(log.theta_cmd))
    assert int(log.settled_poses.sum()) == 11  # the rejected rows are not poses
    out = tmp_path / "map.json"
    assert main(["fit", "--log", str(path), "--out", str(out), "--json", str(tmp_path / "f.json")]) == 0
    data = json.loads(out.read_text())
    assert data["format"] == "drake-clamp-pose-map" and data["version"] == 3
    assert data["method"] == "loess" and data["training"]["locations_m"] == [0.365]
    assert data["signature"] == {"robot": "Kinova MICO (joints 2, 3, 5)", "sensor": "ATI Mini45"}
    assert data["support"]["force_range_N"] == [0.0, 10.0]
    assert data["duration_1x_s"] == pytest.approx(31.5)  # the log's own duration
    summary = json.loads((tmp_path / "f.json").read_text())
    assert max(summary["loess_residual_rms_rad"]) < 0.002
    back = PoseMapFile.load(out)
    assert np.array_equal(back.pose_map.theta_grid_rad, PoseMapFile.fit(
        [log], [str(path)], None, {}, 93.0).pose_map.theta_grid_rad)
    traj = tmp_path / "traj.csv"
    assert main(["trajectory", "--map", str(out), "--location", "0.365", "--speed", "2",
                 "--out", str(traj)]) == 0
    tr = read_trajectory(traj)
    assert tr.duration_s == pytest.approx(15.75) and len(tr.time_s) == 1576
    assert np.allclose(tr.positions_rad[-1], true_pose([10.0], 0.365)[0], atol=0.002)
    assert tr.max_predicted_std_rad == 0.0
    capsys.readouterr()


def test_the_gp_map_file_round_trips_exactly(robot_logs, tmp_path):
    logs = [read_log(p) for p in robot_logs]
    fitted = PoseMapFile.fit(logs, [str(p) for p in robot_logs], None, {"robot": "r"}, 93.0)
    assert fitted.method == "gp"
    back = PoseMapFile.load(fitted.save(tmp_path / "gp.json"))
    F, X = np.meshgrid(np.linspace(0, 10, 11), np.linspace(0.32, 0.41, 7))
    for include_noise in (False, True):
        a = fitted.pose_map.predict(F.ravel(), X.ravel(), include_noise)
        b = back.pose_map.predict(F.ravel(), X.ravel(), include_noise)
        assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    assert back.locations_m == [0.335, 0.395] and back.duration_1x_s == 93.0
    data = json.loads((tmp_path / "gp.json").read_text())
    assert len(data["gp"]["joints"]) == 3 and len(data["gp"]["joints"][0]["length_scale"]) == 2
    assert data["training"]["per_location"][0] == {"location_m": 0.335, "samples": 11,
                                                   "force_range_N": [0.0, 10.0]}
    # the true pose between the logs, and its claimed std
    mean, std = back.pose_map.predict(np.linspace(0, 10, 5), 0.365)
    assert np.max(np.abs(mean - true_pose(np.linspace(0, 10, 5), 0.365))) < 0.005
    assert np.max(std) < 0.01


def test_next_location_is_algorithm_4_on_candidates_and_a_search_on_a_range(robot_logs, tmp_path):
    logs = ["--log", str(robot_logs[0]), "--log", str(robot_logs[1])]
    out = tmp_path / "next.json"
    assert main(["next-location", *logs, "--candidates", "0.315:0.415:0.010",
                 "--json", str(out)]) == 0
    nl = json.loads(out.read_text())
    assert {"next_location_m", "sigma_bar_rad", "epsilon_met", "measured_locations_m"} <= set(nl)
    assert nl["measured_locations_m"] == [0.335, 0.395]
    # the same as Algorithm 4's own functions on the same GP
    samples = Samples.from_logs([read_log(p) for p in robot_logs], ["a", "b"])
    from drake_clamp.experiments.chapter5 import gp_fit_options
    from drake_clamp.learning.gp_pose_map import GpPoseMap
    from drake_clamp.scenario import Scenario
    candidates = parse_candidates("0.315:0.415:0.010")
    # fitted as chapter 5 fits (the default prior mean, X_w length-scale floor), judged by the
    # default stopping std (predictive)
    gp = GpPoseMap.fit(samples.force_N, samples.location_m, samples.theta_rad,
                       **gp_fit_options(Scenario(), [0.335, 0.395], candidates))
    unexplored = [x for x in candidates if x not in (0.335, 0.395)]
    forces = force_levels_N(10.0, 0.5)
    assert nl["next_location_m"] == next_location(gp, unexplored, forces)
    assert nl["stopping_std"] == "predictive"
    assert nl["sigma_bar_rad"] == pytest.approx(sigma_bar(gp, unexplored, forces, "predictive"),
                                                rel=1e-9)
    assert nl["epsilon_met"] == (nl["sigma_bar_rad"] <= 0.01)
    # continuous: the maximizer lies far from both measurements, at least as good as any candidate
    assert main(["next-location", *logs, "--range", "0.315,0.415", "--json", str(out)]) == 0
    nr = json.loads(out.read_text())
    from drake_clamp.learning.active import accumulated_variance
    best = nr["next_location_m"]
    assert 0.315 <= best <= 0.415 and min(abs(best - 0.335), abs(best - 0.395)) > 0.015
    assert accumulated_variance(gp, best, forces) >= max(
        accumulated_variance(gp, x, forces) for x in unexplored) * (1 - 1e-9)
    assert nr["sigma_bar_rad"] >= nl["sigma_bar_rad"] * (1 - 1e-9)
    # a loose epsilon is met
    assert main(["next-location", *logs, "--candidates", "0.335:0.395:0.060", "--epsilon", "1",
                 "--json", str(out)]) == 0
    done = json.loads(out.read_text())
    assert done["next_location_m"] is None and done["epsilon_met"] and done["sigma_bar_rad"] == 0.0


def test_trajectory_json_is_shaped_like_a_ros_joint_trajectory(robot_map, tmp_path):
    map_path = robot_map
    out, summary = tmp_path / "traj.json", tmp_path / "summary.json"
    assert main(["trajectory", "--map", str(map_path), "--location", "0.365", "--speed", "4",
                 "--rate", "50", "--out", str(out), "--json", str(summary)]) == 0
    data = json.loads(out.read_text())
    assert data["joint_names"] == ["shoulder", "elbow", "wrist_pitch"]
    point = data["points"][-1]
    assert set(point) >= {"positions", "velocities", "time_from_start", "predicted_std_rad"}
    assert point["time_from_start"] == {"sec": 23, "nanosec": 250_000_000}  # 93 s / 4
    assert len(data["points"]) == 1163 and data["duration_s"] == pytest.approx(23.25)
    s = json.loads(summary.read_text())
    assert {"duration_s", "points", "max_predicted_std_rad", "peak_joint_velocity_rad_per_s"} <= set(s)
    assert s["points"] == 1163 and 0 < s["max_predicted_std_rad"] < 0.02
    tr = read_trajectory(out)
    # velocities integrate to the positions
    steps = np.diff(tr.time_s)[:, None] * (tr.velocities_rad_per_s[1:] + tr.velocities_rad_per_s[:-1]) / 2
    assert np.allclose(tr.positions_rad[0] + steps.sum(axis=0), tr.positions_rad[-1], atol=2e-4)
    assert max(s["peak_joint_velocity_rad_per_s"]) == pytest.approx(
        np.max(np.abs(tr.velocities_rad_per_s)))


def test_refused_trajectories_say_what_to_do(robot_map, tmp_path, capsys):
    map_path = robot_map
    base = ["trajectory", "--map", map_path, "--speed", "4", "--out", tmp_path / "t.csv"]
    line = _one_line_error(capsys, base + ["--location", "0.300"])
    assert "outside the map's support" in line and "next-location" in line
    line = _one_line_error(capsys, base + ["--location", "0.365", "--max-std", "0.0001"])
    assert "predicted std reaches" in line and "--max-std" in line
    line = _one_line_error(capsys, base + ["--location", "0.365", "--target", "12"])
    assert "above the map's force range" in line and "--target 10" in line
    line = _one_line_error(capsys, ["trajectory", "--map", map_path, "--speed", "4",
                                    "--location", "0.365", "--out", tmp_path / "t.txt"])
    assert ".csv or .json" in line
    line = _one_line_error(capsys, ["trajectory", "--map", tmp_path / "nope.json", "--speed", "4",
                                    "--location", "0.365", "--out", tmp_path / "t.csv"])
    assert "not found" in line
    assert not (tmp_path / "t.csv").exists()
    with pytest.raises(PoseMapError, match="--speed"):
        make_trajectory(PoseMapFile.load(map_path), 0.365, 0.0, 10.0, 100.0, 0.02)


def test_bad_logs_exit_2_with_file_line_and_column(tmp_path, capsys):
    good = hand_written_log(tmp_path / "good.csv", 0.365)
    lines = good.read_text().splitlines()
    cases = {
        "unknown kind": (5, lambda l: l.replace("increment", "nudge"), "line 6: column kind: 'nudge'"),
        "non-numeric": (7, lambda l: l.replace(l.split(",")[5], "0.1.2", 1),
                        "line 8: column theta_2_rad is not a number ('0.1.2')"),
        "missing column": (3, lambda l: l.replace("F_x_N", "Fx"), "line 4: missing column F_x_N"),
        "no location": (2, lambda l: "# no location here", "missing column tool_location_m"),
    }
    for name, (index, change, message) in cases.items():
        bad = list(lines)
        bad[index] = change(bad[index])
        path = tmp_path / f"{name.replace(' ', '_')}.csv"
        path.write_text("\n".join(bad) + "\n")
        line = _one_line_error(capsys, ["fit", "--log", path, "--out", tmp_path / "m.json"])
        assert f"log '{path}'" in line and message in line, (name, line)
    assert not (tmp_path / "m.json").exists()
    # a location missing from all logs, for next-location too
    path = tmp_path / "no_location.csv"
    line = _one_line_error(capsys, ["next-location", "--log", path, "--log", path,
                                    "--range", "0.3,0.4"])
    assert "X_w" in line
    line = _one_line_error(capsys, ["next-location", "--log", good, "--candidates", "0.4:0.3:0.01"])
    assert "--candidates" in line
    line = _one_line_error(capsys, ["fit", "--log", good, "--log", hand_written_log(
        tmp_path / "other.csv", 0.385), "--method", "loess", "--out", tmp_path / "m.json"])
    assert "fit a GP map (--method gp)" in line, line


def test_round_trip_on_the_station_learned_log_to_replay(learned_4N, tmp_path, capsys):
    """The heuristic learning run at 415 mm to 4 N (its log stands in for a robot's), LOESS
    map, an 8x trajectory file, replayed on the station and judged as the replays are."""
    scenario, learned = learned_4N
    log = write_log(learned.log, tmp_path / "interaction_log.csv")
    map_path, traj, result = tmp_path / "map.json", tmp_path / "traj.csv", tmp_path / "r.json"
    assert main(["fit", "--log", str(log), "--out", str(map_path)]) == 0
    data = json.loads(map_path.read_text())
    assert data["signature"]["robot"] == "drake-clamp simulated station"
    assert data["duration_1x_s"] == pytest.approx(learned.log.duration_s)
    assert data["support"]["force_range_N"][1] >= 4.0
    assert main(["trajectory", "--map", str(map_path), "--location", "0.415", "--speed", "8",
                 "--target", "4", "--out", str(traj)]) == 0
    status = main(["replay", "--trajectory", str(traj), "--json", str(result)])
    summary = json.loads(result.read_text())
    assert set(summary) == REPLAY_KEYS
    assert status == 0 and summary["acceptable"] and summary["speed"] == 8.0
    assert summary["duration_s"] == pytest.approx(data["duration_1x_s"] / 8)
    assert "note" not in capsys.readouterr().out  # the same station
    # the map replay itself, at the same speed: the same verdict, close figures
    from drake_clamp.experiments.replay import replay
    direct = replay(scenario, PoseMapFile.load(map_path).pose_map, data["duration_1x_s"], 8.0,
                    0.415, target_N=4.0).summary
    assert direct.acceptable
    assert summary["max_abs_shear_N"] == pytest.approx(direct.max_abs_shear_N, abs=0.3)
    assert summary["final_normal_force_fraction"] == pytest.approx(
        direct.final_normal_force_fraction, abs=0.02)


@pytest.mark.slow
def test_example_round_trip_gp_at_an_unmeasured_location(tmp_path):
    """examples/hardware_round_trip.py, short: learn at two locations to 3 N, GP map,
    next-location both ways, a trajectory at the midpoint, replayed."""
    import importlib.util
    spec = importlib.util.spec_from_file_location(
        "hardware_round_trip", Path(__file__).resolve().parents[1] / "examples" / "hardware_round_trip.py")
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    r = example.round_trip(tmp_path, [0.375, 0.415], 0.395, 8.0, 3.0)
    assert r["fit"]["method"] == "gp" and r["fit"]["locations_m"] == [0.375, 0.415]
    assert r["next_location"]["next_location_m"] in parse_candidates("0.315:0.415:0.010")
    assert set(r["replay"]) == REPLAY_KEYS and r["replay_status"] == (0 if r["replay"]["acceptable"] else 1)
    assert r["replay"]["acceptable"]


def test_the_epsilon_line_says_why_a_small_sigma_bar_does_not_stop_one_location():
    """Within epsilon with one location is not a stop (Algorithm 4 needs two); over epsilon
    is not met; within it with two is met."""
    from drake_clamp.hardware import epsilon_verdict
    assert epsilon_verdict(0.01, 0.0004, 1).startswith("epsilon 0.01 rad not met: sigma_bar is within")
    assert epsilon_verdict(0.01, 0.02, 3) == "epsilon 0.01 rad not met"
    assert epsilon_verdict(0.01, 0.0004, 2) == "epsilon 0.01 rad met: Algorithm 4 would stop here"
