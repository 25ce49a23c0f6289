"""The learning layer without Drake: LOESS map, sigmoid profile, interaction log."""

import re
import subprocess
import sys

import numpy as np
import pytest
from statsmodels.nonparametric.smoothers_lowess import lowess

from drake_clamp.learning.interaction_log import (NUMERIC_COLUMNS, LogError, read_log,
                                                  rows_to_log, write_log)
from drake_clamp.learning.loess import LoessPoseMap
from drake_clamp.learning.record import (RECORD_FIELDS, STEP_KINDS, StepKind, is_pose,
                                         make_record, records_from_samples)
from drake_clamp.learning.profile import SigmoidForceProfile


def test_loess_recovers_a_line_exactly_and_holds_its_ends():
    force = np.linspace(0, 10, 21)
    theta = np.column_stack([0.1 + 0.02 * force, 1.5 - 0.03 * force, 0.4 + 0.0 * force])
    pose_map = LoessPoseMap.fit(force, theta)
    # Local linear regression reproduces a straight line whatever its weights.
    assert np.allclose(pose_map.theta(3.3), [0.166, 1.401, 0.4])
    assert np.allclose(pose_map.dtheta_dforce(5.0), [0.02, -0.03, 0.0])
    assert np.allclose(pose_map.residuals_rad, 0.0, atol=1e-12)
    # Outside the data the map holds its end values and its slope is zero.
    assert np.allclose(pose_map.theta(-2.0), pose_map.theta(0.0))
    assert np.allclose(pose_map.theta(12.0), pose_map.theta(10.0))
    assert np.allclose(pose_map.dtheta_dforce(12.0), 0.0)


def test_a_force_grid_map_s_slope_is_the_grid_s_and_the_grids_are_its_own():
    """theta = F^2 on [0, 2] N every 0.5 N: the slope is numpy's second-order gradient of
    the grid (1, 1, 2, 3, 3.5 at the nodes; linear between, 0 outside); the map copies the
    arrays it was given and keeps them read-only, so its stored slope cannot go stale."""
    from drake_clamp.learning.force_grid import ForceGridMap

    force = np.arange(0.0, 2.01, 0.5)
    theta = np.column_stack([force ** 2, -force, np.zeros_like(force)])
    grid_map = ForceGridMap(force, theta)
    assert np.allclose(grid_map.dtheta_dforce(force)[:, 0], [0.5, 1.0, 2.0, 3.0, 3.5])
    assert np.allclose(grid_map.dtheta_dforce(0.75), [1.5, -1.0, 0.0])
    assert np.allclose(grid_map.dtheta_dforce([-0.1, 2.1]), 0.0)
    theta[:] = 7.0  # the caller's array
    assert grid_map.theta(1.0)[0] == 1.0
    with pytest.raises(ValueError, match="read-only"):
        grid_map.theta_grid_rad[0, 0] = 1.0


def test_loess_matches_statsmodels_on_noisy_curved_data():
    rng = np.random.default_rng(1)
    force = np.sort(rng.uniform(0, 10, 40))
    theta = np.column_stack([np.sin(0.3 * force), 0.01 * force**2, -force]) \
        + rng.normal(0, 0.01, (40, 3))
    pose_map = LoessPoseMap.fit(force, theta, frac=0.5)
    query = np.array([1.0, 4.5, 9.0])
    for j in range(3):
        expected = lowess(theta[:, j], force, frac=0.5, it=0, xvals=query)
        assert np.allclose(pose_map.theta(query)[:, j], expected, atol=2e-4)  # grid interpolation
    assert np.all(pose_map.residual_rms_rad < 0.05)  # 0.01 noise plus the fit's curvature bias


def test_loess_needs_three_force_levels():
    with pytest.raises(ValueError, match="at least 3"):
        LoessPoseMap.fit([1.0, 1.0, 2.0], np.zeros((3, 3)))


def test_sigmoid_starts_at_zero_ends_at_target_and_is_symmetric():
    p = SigmoidForceProfile(10.0, 20.0)
    assert p.force(0.0) == 0.0 and p.force(20.0) == pytest.approx(10.0)
    assert p.force(10.0) == pytest.approx(5.0)
    assert p.force(5.0) + p.force(15.0) == pytest.approx(10.0)  # point symmetric about T/2
    assert p.force(-1.0) == 0.0 and p.force(25.0) == pytest.approx(10.0)
    t = np.linspace(0, 20, 4001)
    assert np.all(np.diff(p.force(t)) >= 0)
    assert np.trapezoid(p.rate(t), t) == pytest.approx(10.0, rel=1e-4)
    # Peak rate at T/2: target * a * s(1-s) / ((s1 - s0) T) with s = 1/2.
    s1 = 1 / (1 + np.exp(-5.0))
    assert p.rate(10.0) == pytest.approx(10.0 * 10.0 * 0.25 / ((2 * s1 - 1) * 20.0))


def _rows():
    rows = []
    for i, (f, kind, ok) in enumerate([(0.0, "initial", True), (1.5, "increment", False),
                                       (1.2, "torque_correction", True)]):
        row = {"time_s": 1.2 * i, "tool_location_m": 0.415, "F_z_N": f, "F_x_N": 0.1 * i,
               "T_y_Nm": -0.01 * i, "kind": kind, "accepted": ok}
        for j in range(3):
            row[f"theta_{j + 1}_rad"] = 0.1 * j + 0.01 * i
            row[f"theta_cmd_{j + 1}_rad"] = 0.1 * j + 0.02 * i
        rows.append(row)
    return rows


def test_log_round_trip(tmp_path):
    log = rows_to_log(_rows(), {"tool_location_m": 0.415})
    path = write_log(log, tmp_path / "log.csv")
    back = read_log(path)
    assert np.array_equal(back.values, log.values)
    assert list(back.kinds) == ["initial", "increment", "torque_correction"]
    assert list(back.accepted) == [True, False, True]
    assert back.metadata == {"tool_location_m": 0.415}


def test_log_reads_duration_and_location_from_its_columns(tmp_path):
    log = rows_to_log(_rows(), {})
    assert log.duration_s == pytest.approx(2.4) and log.tool_location_m == 0.415
    # A log written before the location lived only in the column: its sidecar still reads.
    old_sidecar = {"tool_location_m": 0.415, "summary": {"duration_s": 2.4}}
    path = write_log(rows_to_log(_rows(), old_sidecar), tmp_path / "old.csv")
    back = read_log(path)
    assert back.tool_location_m == 0.415 and back.duration_s == pytest.approx(2.4)
    assert np.array_equal(back.wrench, back.values[:, 2:5])
    assert np.array_equal(back.theta_cmd[:, 0], back.column("theta_cmd_1_rad"))


def test_one_record_layout_for_the_port_and_the_log():
    """The record's fields are the log's columns, and a record vector becomes one log row."""
    assert set(RECORD_FIELDS) - {"kind", "accepted"} < set(NUMERIC_COLUMNS)
    assert STEP_KINDS[StepKind.SHEAR_CORRECTION] == "shear_correction"
    record = make_record(1.5, StepKind.CORRECTION, True, [1.0, 2.0, 3.0], [4.0, 5.0, 6.0],
                         [7.0, 8.0, 9.0])
    (row,) = records_from_samples(np.vstack([record, record]), 0.4)
    assert row["kind"] == "correction" and row["accepted"] and row["T_y_Nm"] == 3.0
    assert row["theta_2_rad"] == 5.0 and row["theta_cmd_3_rad"] == 9.0
    assert row["tool_location_m"] == 0.4


def test_settled_poses_are_the_loess_maps_samples():
    """One rule: complete, accepted steps; probes and the first joints of a move are not poses."""
    kinds = ["initial", "probe", "joint_move", "increment", "correction", "increment"]
    accepted = [True, True, True, True, True, False]
    assert list(is_pose(kinds, accepted)) == [True, False, False, True, True, False]
    rows = []
    for i, (kind, ok) in enumerate(zip(kinds * 2, accepted * 2)):
        row = {"time_s": float(i), "tool_location_m": 0.4, "F_z_N": float(i), "F_x_N": 0.0,
               "T_y_Nm": 0.0, "kind": kind, "accepted": ok}
        for j in range(3):
            row[f"theta_{j + 1}_rad"] = 0.1 * i + j if kind != "probe" else 9.0
            row[f"theta_cmd_{j + 1}_rad"] = 0.0
        rows.append(row)
    log = rows_to_log(rows, {})
    pose_map = LoessPoseMap.fit(log.wrench[log.settled_poses, 0], log.theta[log.settled_poses])
    assert np.array_equal(LoessPoseMap.from_log(log).theta_grid_rad, pose_map.theta_grid_rad)
    assert np.allclose(LoessPoseMap.from_log(log).residuals_rad, 0.0, atol=1e-12)  # no probe


def test_the_learning_layer_imports_no_drake():
    code = ("import sys, drake_clamp.learning.interaction_log, drake_clamp.learning.loess, "
            "drake_clamp.learning.record, drake_clamp.learning.map_file, "
            "drake_clamp.learning.trajectory, drake_clamp.learning.bag_import; "
            "assert not any(m.startswith('pydrake') for m in sys.modules)")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_bad_log_names_line_and_column(tmp_path):
    path = write_log(rows_to_log(_rows(), {}), tmp_path / "log.csv")
    text = path.read_text().splitlines()
    text[2] = text[2].replace(text[2].split(",")[2], "oops", 1)
    path.write_text("\n".join(text) + "\n")
    with pytest.raises(LogError, match="line 3: column F_z_N"):
        read_log(path)
    with pytest.raises(LogError, match="not found"):
        read_log(tmp_path / "missing.csv")


def _robot_csv(tmp_path, header="", columns=None, rows=None, name="robot.csv"):
    """A hand-written log: ``columns`` (default every required column, no commanded angles)."""
    columns = columns or ["time_s", "tool_location_m", "F_z_N", "F_x_N", "T_y_Nm",
                          "theta_1_rad", "theta_2_rad", "theta_3_rad", "kind", "accepted"]
    rows = rows or [["0", "0.365", "0.0", "0.1", "0.0", "-2.3", "1.9", "0.4", "initial", "1"],
                    ["2.5", "0.365", "1.1", "0.2", "0.01", "-2.29", "1.89", "0.41", "increment", "TRUE"],
                    ["4.0", "0.365", "1.3", "0.3", "0.2", "-2.28", "1.88", "0.42", "torque_correction", "false"]]
    path = tmp_path / name
    path.write_text(header + ",".join(columns) + "\n" + "\n".join(",".join(r) for r in rows) + "\n")
    return path


def test_a_robot_log_needs_no_sidecar_and_no_commanded_angles(tmp_path):
    path = _robot_csv(tmp_path, header="# robot: Kinova MICO\n# sensor: ATI Mini45\n# a comment\n")
    log = read_log(path)
    assert log.metadata == {"robot": "Kinova MICO", "sensor": "ATI Mini45"}
    assert list(log.accepted) == [True, True, False] and log.tool_location_m == 0.365
    assert np.all(np.isnan(log.theta_cmd)) and list(log.settled_poses) == [True, True, False]
    # extra columns and any column order are fine
    columns = ["kind", "accepted", "time_s", "tool_location_m", "F_z_N", "F_x_N", "T_y_Nm",
               "theta_1_rad", "theta_2_rad", "theta_3_rad", "gripper_temp_C"]
    rows = [["initial", "1", "0", "0.4", "0", "0", "0", "1", "2", "3", "31.5"]]
    assert read_log(_robot_csv(tmp_path, columns=columns, rows=rows, name="o.csv")).theta[0, 2] == 3.0
    # the location from a header line (X_w, m) instead of the column
    no_column = [c for c in columns if c != "tool_location_m"]
    rows = [["initial", "1", "0", "0", "0", "0", "1", "2", "3", "31.5"]]
    log = read_log(_robot_csv(tmp_path, "# X_w: 0.38\n", no_column, rows, name="x.csv"))
    assert log.tool_location_m == 0.38 and log.metadata["X_w"] == 0.38


def test_every_bad_cell_names_file_line_and_column(tmp_path):
    base = [["0", "0.365", "0.0", "0.1", "0.0", "-2.3", "1.9", "0.4", "initial", "1"]]
    cases = [
        (0, 8, "nudge", "line 2: column kind: 'nudge' is not one of"),
        (0, 9, "yes", "line 2: column accepted: 'yes' is not 1/0"),
        (0, 2, "", "line 2: column F_z_N is not a number ('')"),
        (0, 6, "nan", "line 2: column theta_2_rad is not finite"),
        (0, 1, "-0.4", "line 2: column tool_location_m must be a positive location"),
    ]
    for row, column, value, message in cases:
        rows = [list(r) for r in base]
        rows[row][column] = value
        with pytest.raises(LogError, match=re.escape(message)):
            read_log(_robot_csv(tmp_path, rows=rows))
    rows = base + [["1", "0.366", "0.0", "0.1", "0.0", "-2.3", "1.9", "0.4", "increment", "1"]]
    with pytest.raises(LogError, match="line 3: column tool_location_m = 0.366 m differs"):
        read_log(_robot_csv(tmp_path, rows=rows))
    with pytest.raises(LogError, match="line 2: 9 cells, the column row has 10"):
        read_log(_robot_csv(tmp_path, rows=[base[0][:9]]))
    with pytest.raises(LogError, match="line 1: missing column T_y_Nm; a log needs"):
        read_log(_robot_csv(tmp_path, columns=["time_s", "tool_location_m", "F_z_N", "F_x_N",
                                               "Ty", "theta_1_rad", "theta_2_rad",
                                               "theta_3_rad", "kind", "accepted"]))
    with pytest.raises(LogError, match="missing column tool_location_m .*X_w"):
        read_log(_robot_csv(tmp_path, columns=["time_s", "F_z_N", "F_x_N", "T_y_Nm",
                                               "theta_1_rad", "theta_2_rad", "theta_3_rad",
                                               "kind", "accepted"], rows=[["0"] * 7 + ["initial", "1"]]))
    with pytest.raises(LogError, match="disagrees with the sidecar"):
        path = _robot_csv(tmp_path, header="# robot: A\n")
        path.with_suffix(".json").write_text('{"robot": "B"}')
        read_log(path)
    with pytest.raises(LogError, match="is not JSON"):
        path.with_suffix(".json").write_text("{oops")
        read_log(path)
    path.with_suffix(".json").unlink()
    with pytest.raises(LogError, match="line 1: X_w must be a positive tool location"):
        read_log(_robot_csv(tmp_path, header="# X_w: left\n"))
    with pytest.raises(LogError, match="differs from the metadata's X_w"):
        read_log(_robot_csv(tmp_path, header="# X_w: 0.4\n"))
    with pytest.raises(LogError, match="no rows"):
        read_log(_robot_csv(tmp_path, rows=[["# only a comment"]]))
