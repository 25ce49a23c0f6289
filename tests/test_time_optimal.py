"""The time-optimal traversal of a pose map (drake_clamp.experiments.time_optimal)."""

import numpy as np
import pytest

from drake_clamp.experiments.time_optimal import time_optimal_traversal
from drake_clamp.learning.loess import LoessPoseMap

V = np.array([0.628, 0.628, 0.838])  # the station's joint velocity limits, rad/s
A = 2.0  # the station's joint acceleration limit, rad/s^2


class LineMap:
    """A fake pose map, theta(F) = theta0 + F d (rad, F in N): a straight joint path."""

    def __init__(self, theta0, d):
        self.theta0, self.d = np.asarray(theta0, float), np.asarray(d, float)

    def theta(self, force_N):
        return self.theta0 + np.asarray(force_N, float)[..., None] * self.d


LINE = LineMap([0.1, 1.0, -0.5], [0.3, -0.5, 0.2])  # over s in [0, 1] N: |d| is each joint's travel


def rest_to_rest_s(length, v, a):
    """Trapezoid (bang-coast-bang) when L > v^2/a, else triangle (bang-bang)."""
    return length / v + v / a if length > v * v / a else 2.0 * np.sqrt(length / a)


def test_straight_line_velocity_bound():
    # Acceleration is no limit: T = max_i |d_i| / v_i = 0.5 / 0.628 = 0.7962 s (the elbow).
    # Toppra starts and ends at rest, one grid step (1/128 of the path) at each end costs
    # about 2 (1/128) T more: ~1.6%.
    result = time_optimal_traversal(LINE, (0.0, 1.0), V, 1e4)
    assert result.duration_s == pytest.approx(0.5 / 0.628, rel=0.02)
    assert result.duration_s == pytest.approx(np.max(np.abs(LINE.d) / V), rel=0.02)
    assert result.peak_velocity_rad_per_s[1] == pytest.approx(0.628, rel=0.01)


@pytest.mark.parametrize("accel, expected_s", [
    (2.0, 0.5 / 0.628 + 0.628 / 2.0),   # L = 0.5 > v^2/a = 0.197: trapezoid, 1.1102 s
    (0.2, 2.0 * np.sqrt(0.5 / 0.2)),    # L = 0.5 < v^2/a = 1.97: triangle, 3.1623 s
])
def test_straight_line_velocity_and_acceleration_bound(accel, expected_s):
    # The elbow (|d| = 0.5) binds both limits: v_i/|d_i| = 2.09, 1.26, 4.19 and
    # a_i/|d_i| = 3.3a, 2a, 5a, smallest for joint index 1.
    assert rest_to_rest_s(0.5, 0.628, accel) == pytest.approx(expected_s)
    result = time_optimal_traversal(LINE, (0.0, 1.0), V, accel)
    assert result.duration_s == pytest.approx(expected_s, rel=0.01)
    assert result.peak_acceleration_rad_per_s2[1] == pytest.approx(accel, rel=0.01)
    # Every joint waits for the elbow: none is faster than its own rest-to-rest time.
    for j in range(3):
        assert result.duration_s >= 0.99 * rest_to_rest_s(abs(LINE.d[j]), V[j], accel)


def test_default_limits_are_the_stations():
    default = time_optimal_traversal(LINE, (0.0, 1.0))
    np.testing.assert_allclose(default.velocity_limit_rad_per_s, V)
    np.testing.assert_allclose(default.acceleration_limit_rad_per_s2, [A, A, A])
    assert default.duration_s == pytest.approx(0.5 / 0.628 + 0.628 / 2.0, rel=0.01)


def finite_difference_peaks(result, samples=4001):
    t = np.linspace(0.0, result.duration_s, samples)
    q, _, _ = result.joint_motion(t)
    dt = t[1] - t[0]
    qd = np.diff(q, axis=0) / dt
    qdd = np.diff(q, 2, axis=0) / dt**2
    return q, np.abs(qd).max(axis=0), np.abs(qdd).max(axis=0)


def synthetic_loess_map():
    """A curved map like a learned one: LOESS through noisy poses at 0-10 N."""
    rng = np.random.default_rng(3)
    force = np.repeat(np.linspace(0.0, 10.0, 26), 3)
    theta = np.column_stack([-2.3 + 0.028 * force + 0.0005 * force**2,
                             1.87 - 0.03 * force - 0.3 * (1 - np.exp(-force / 3)) * 0.1,
                             0.44 + 0.025 * force + 0.02 * np.sin(force / 2)])
    return LoessPoseMap.fit(force, theta + rng.normal(0, 5e-4, theta.shape))


@pytest.mark.parametrize("pose_map, force_range", [(LINE, (0.0, 1.0)),
                                                   (synthetic_loess_map(), (0.0, 10.0))])
def test_trajectory_respects_the_limits(pose_map, force_range):
    result = time_optimal_traversal(pose_map, force_range, V, A)
    q, qd_peak, qdd_peak = finite_difference_peaks(result)
    assert np.all(qd_peak <= 1.02 * V)
    assert np.all(qdd_peak <= 1.02 * A)
    assert np.all(result.peak_velocity_rad_per_s <= 1.02 * V)
    assert np.all(result.peak_acceleration_rad_per_s2 <= 1.02 * A)
    # Some joint is at a limit (else it would not be time-optimal), and it goes end to end.
    assert np.any(qd_peak >= 0.98 * V) or np.any(qdd_peak >= 0.98 * A)
    np.testing.assert_allclose(q[0], pose_map.theta(force_range[0]), atol=1e-9)
    np.testing.assert_allclose(q[-1], pose_map.theta(force_range[1]), atol=1e-9)
    assert result.s_of_t.start_time() == 0.0
    assert result.s_of_t.value(result.duration_s)[0, 0] == pytest.approx(force_range[1])


def test_learned_map_bound_exceeds_the_velocity_bound():
    pose_map = synthetic_loess_map()
    result = time_optimal_traversal(pose_map)  # 0 to 10 N, the station's limits
    theta = pose_map.theta(np.linspace(0.0, 10.0, 1001))
    travel = theta.max(axis=0) - theta.min(axis=0)
    assert result.duration_s > 0
    assert result.duration_s >= np.max(travel / V)
    # ...and the rest-to-rest time of each joint's own travel (the path is monotone here).
    assert result.duration_s >= 0.99 * max(rest_to_rest_s(travel[j], V[j], A) for j in range(3))
