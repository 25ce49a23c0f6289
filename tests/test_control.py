"""The control comparison: the time-to-target rule by hand, and one short run of every method
on the shifted contact (appendix A), from a map learned to 4 N."""

import numpy as np
import pytest

from drake_clamp.experiments.control import (ControlCase, admittance_run, interaction_run,
                                             map_run, time_to_target)
from drake_clamp.experiments.time_optimal import time_optimal_traversal
from drake_clamp.learning.loess import LoessPoseMap
from drake_clamp.systems.admittance import admittance_gains


def test_time_to_target_is_the_last_entry_into_the_band():
    t = np.arange(0.0, 10.0, 1.0)
    force = np.array([0, 5, 9.5, 11.5, 9.2, 10.4, 10.0, 9.9, 10.1, 10.0])
    # last sample outside +/-10% of 10 N is 11.5 N at t = 3: the band holds from t = 4 on.
    assert time_to_target(t, force, 1.0, 10.0, 0.10) == pytest.approx(3.0)
    assert time_to_target(t, force, 1.0, 10.0, 0.02) == pytest.approx(5.0)  # from 10.0 at t = 6
    assert time_to_target(t, np.append(force[:-1], 8.0), 1.0, 10.0, 0.10) is None
    assert time_to_target(t, np.full(10, 10.0), 0.0, 10.0, 0.10) == 0.0


@pytest.fixture(scope="module")
def short(learned_4N, contact_stiffness):
    """The map learned at X_w to 4 N, the shifted case from the map's pose."""
    scenario, learned = learned_4N
    assert learned.summary["succeeded"], learned.summary["failure_reason"]
    pose_map = LoessPoseMap.from_log(learned.log)
    case = ControlCase("shifted", 0.415 - scenario.replay.location_offset_m, pose_map,
                       learned.log.duration_s, "map", False)
    gains = admittance_gains(scenario.admittance, contact_stiffness)
    return scenario, case, gains, learned


def test_every_method_runs_once_on_the_shifted_contact_and_feedback_rescues_the_map(short):
    scenario, case, gains, learned = short
    speed = 2.0
    rows = {"map": map_run(scenario, case, speed).row,
            "admittance": admittance_run(scenario, case, speed, gains, with_map=False).row,
            "map_admittance": admittance_run(scenario, case, speed, gains, with_map=True).row,
            "stiffness": interaction_run(scenario, case, "stiffness").row}
    # The heuristic on the learned case is the learning run itself, judged as the others.
    at_x_w = ControlCase("learned", 0.415, case.pose_map, case.duration_1x_s, "kinematic", False)
    heuristic = interaction_run(scenario, at_x_w, "heuristic", learned).row
    # It enters the 10% band at most two steps (about 1.3 s each) before it stops at 4 N.
    duration = learned.summary["duration_s"]
    assert duration - 2.6 <= heuristic["time_to_target_s"] <= duration
    assert heuristic["max_abs_torque_Nm"] == learned.summary["max_abs_torque_Nm"]
    for method, row in rows.items():
        assert row["method"] == method and row["case"] == "shifted"
        assert np.isfinite(row["max_abs_shear_N"]) and np.isfinite(row["max_abs_torque_Nm"])
    assert rows["stiffness"]["speed"] is None and rows["map"]["speed"] == speed
    # From the map's pose on a guide 2.5 mm nearer the mount the tool starts preloaded; the
    # admittance feedback takes the wrench error out that the feed-forward alone leaves.
    assert rows["map_admittance"]["acceptable"], rows["map_admittance"]
    assert rows["map_admittance"]["max_abs_torque_Nm"] < rows["map"]["max_abs_torque_Nm"]
    assert abs(rows["map_admittance"]["final_normal_force_fraction"] - 1) <= 0.10
    # No run beats the time-optimal traversal of the map's joint path to 4 N.
    bound = time_optimal_traversal(case.pose_map, (0.0, 4.0), scenario=scenario).duration_s
    for row in rows.values():
        assert row["time_to_target_s"] is None or row["time_to_target_s"] > bound
