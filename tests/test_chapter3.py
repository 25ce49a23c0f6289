"""Integration: learn at 415 mm with the heuristic, fit the LOESS map, replay it at 2x."""

import numpy as np
import pytest

from drake_clamp.experiments.replay import replay, replay_limits
from drake_clamp.learning.loess import LoessPoseMap


@pytest.fixture(scope="module")
def replays_2x(learned_4N):
    """learned_4N's LOESS map replayed at 2x where it was learned, by tracking gain (1/s):
    0 (pure feed-forward) and 2 (the default)."""
    import copy

    scenario, result = learned_4N
    assert scenario.replay.tracking_gain_per_s == 2.0
    pose_map = LoessPoseMap.from_log(result.log)
    runs = {}
    for gain in (0.0, 2.0):
        moved = copy.deepcopy(scenario)
        moved.replay.tracking_gain_per_s = gain
        runs[gain] = replay(moved, pose_map, result.summary.duration_s, 2.0, 0.415)
    return pose_map, runs


def test_learn_at_415_and_replay_at_2x_within_the_limits(learned_4N, replays_2x):
    scenario, result = learned_4N  # to 4 N: a short run, 30 steps
    s = result.summary
    assert s.succeeded, s.failure_reason
    assert s.final_normal_force_N >= 4.0
    assert s.iterations == s.increments + s.corrections == len(result.log) - 1
    final = result.log.wrench[-1]
    assert abs(final[1]) <= 7.5 and abs(final[2]) <= 0.15  # the thresholds hold at the end
    assert result.log.accepted[-1] and result.log.kinds[0] == "initial"
    # Each step takes the move plus the 1.2 s settle time.
    steps = np.diff(result.log.time_s)
    assert np.all(steps >= 1.2) and np.all(steps < 1.5)

    r = replays_2x[1][2.0].summary  # the default tracking gain
    shear_limit, torque_limit = replay_limits(scenario)
    assert r.duration_s == s.duration_s / 2
    assert r.max_abs_shear_N <= shear_limit and r.max_abs_torque_Nm <= torque_limit
    assert r.acceptable, r


class _LinearMap:
    """theta(F) = a F (rad), so dTheta/dF = a everywhere."""

    def __init__(self, slope):
        self.slope = np.asarray(slope, dtype=float)

    def theta(self, force):
        return np.atleast_1d(force)[:, None] * self.slope

    def dtheta_dforce(self, force):
        return np.ones((np.size(force), 1)) * self.slope


def test_velocity_limit_speed_by_hand():
    from drake_clamp.experiments.replay import velocity_limit_speed
    from drake_clamp.learning.profile import SigmoidForceProfile

    profile = SigmoidForceProfile(10.0, 100.0, 10.0)
    t = np.linspace(0.0, 100.0, 200001)
    peak_rate = float(np.max(profile.rate(t)))  # N/s at 1x, the sigmoid's midpoint
    # Joint i's peak velocity at 1x is |a_i| * peak rate; at speed s it is s times that, so a
    # joint reaches its limit at s = limit_i / (|a_i| peak rate), and the first one binds.
    slope = [0.01, -0.02, 0.005]  # rad/N
    limits = [0.6, 0.6, 0.8]
    expected = min(lim / (abs(a) * peak_rate) for a, lim in zip(slope, limits))
    assert expected == pytest.approx(0.6 / (0.02 * peak_rate))  # joint 2 binds
    got = velocity_limit_speed(_LinearMap(slope), profile, limits)
    assert got == pytest.approx(expected, rel=1e-4)
    # Half the slope doubles the speed; a wider limit on the binding joint hands it on.
    assert velocity_limit_speed(_LinearMap(np.array(slope) / 2), profile, limits) == \
        pytest.approx(2 * expected, rel=1e-4)
    assert velocity_limit_speed(_LinearMap(slope), profile, [0.6, 10.0, 0.8]) == \
        pytest.approx(0.6 / (0.01 * peak_rate), rel=1e-4)


def test_tracking_ends_nearer_the_maps_pose_than_pure_feedforward(learned_4N, replays_2x):
    """The same map at 2x on the station, tracking gain 0 against 2 /s: the map holds
    link-side angles, which the loaded joints' deflection keeps a pure feed-forward replay
    from reaching; the tracked one ends nearer the map's final pose and the target."""
    scenario, _ = learned_4N
    pose_map, runs = replays_2x
    ends = {}
    for gain, r in runs.items():
        trace = r.trace
        theta_start = trace["joint_position_measured"][np.searchsorted(
            trace.time_s, scenario.replay.start_s)]
        # Where the map says the sensed angles end: its change from F_0 to the target.
        reference = theta_start + pose_map.theta(np.array([4.0]))[0] - \
            pose_map.theta(np.array([r.profile.force(0.0)]))[0]
        ends[gain] = (float(np.linalg.norm(trace["joint_position_measured"][-1] - reference)),
                      abs(r.summary.final_normal_force_fraction - 1))
    assert ends[2.0][0] < 0.5 * ends[0.0][0], ends
    assert ends[2.0][1] < ends[0.0][1], ends


def test_reproduce_end_to_end_reports_tracked_and_feedforward_replays(reproduced_4N):
    """``reproduce --from`` a folder holding a 4 N learning run's log (conftest's
    ``reproduced_4N``): the JSON keys other tools read, and the physics: tracked replays
    settle nearer the target than pure feed-forward ones.  The log is ``learned_4N``'s, the
    run ``learn --config`` of the same settings makes (the same CSV and sidecar, byte for
    byte); the command ``learn`` itself is run by ``test_cli``."""
    run, s = reproduced_4N
    assert (run / "reproduce_summary.json").stat().st_size > 0
    for key in ("fastest_acceptable_speed", "fastest_acceptable_speed_thesis_limits",
                "fastest_acceptable_speed_feedforward_only",
                "fastest_acceptable_speed_thesis_limits_feedforward_only"):
        assert key in s
    assert s["tracking_gain_per_s"] == 2.0 and s["feedforward_only"]["tracking_gain_per_s"] == 0.0
    assert s["fastest_acceptable_speed"] == 8
    for sweep in (s, s["feedforward_only"], *s["appendix_a"]["start_poses"].values(),
                  *(p["feedforward_only"] for p in s["appendix_a"]["start_poses"].values())):
        for row in sweep["speeds"]:
            assert isinstance(row["stopped_on_safety"], bool)
            # every run holds the shared limits (or stops at them)
            assert row["stopped_on_safety"] or row["max_abs_shear_N"] <= 30.0
    tracked, ff = s["speeds"][0], s["feedforward_only"]["speeds"][0]
    assert tracked["speed"] == ff["speed"] == 8
    assert abs(tracked["final_normal_force_fraction"] - 1) < abs(ff["final_normal_force_fraction"] - 1)
    assert "fastest_acceptable_speed_feedforward_only" in s["appendix_a"]["start_poses"]["map"]
