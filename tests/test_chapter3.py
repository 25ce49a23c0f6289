"""Integration: learn at 415 mm with the heuristic, fit the LOESS map, replay it at 2x."""

import numpy as np

from drake_clamp.experiments.replay import replay, replay_limits
from drake_clamp.learning.loess import LoessPoseMap


def test_learn_at_415_and_replay_at_2x_within_the_limits(learned_4N):
    scenario, result = learned_4N  # to 4 N: a short run, about 12 steps
    s = result.summary
    assert s["succeeded"], s["failure_reason"]
    assert s["final_normal_force_N"] >= 4.0
    assert s["iterations"] == s["increments"] + s["corrections"] == len(result.log) - 1
    final = result.log.wrench[-1]
    assert abs(final[1]) <= 7.5 and abs(final[2]) <= 0.15  # the thresholds hold at the end
    assert result.log.accepted[-1] and result.log.kinds[0] == "initial"
    # Each step takes the move plus the 1.2 s settle time.
    steps = np.diff(result.log.time_s)
    assert np.all(steps >= 1.2) and np.all(steps < 1.5)

    pose_map = LoessPoseMap.from_log(result.log)
    r = replay(scenario, pose_map, s["duration_s"], 2.0, 0.415).summary
    shear_limit, torque_limit = replay_limits(scenario)
    assert r["duration_s"] == s["duration_s"] / 2
    assert r["max_abs_shear_N"] <= shear_limit and r["max_abs_torque_Nm"] <= torque_limit
    assert r["acceptable"], r
