"""The shared safety stop: the limit test by hand, the LeafSystem alone, and a replay that
would pass the shear limit stopping at it."""

import copy

import numpy as np
import pytest

from drake_clamp.experiments.replay import replay
from drake_clamp.learning.loess import LoessPoseMap
from drake_clamp.learning.record import Failure
from drake_clamp.scenario import SafetyConfig
from drake_clamp.systems.safety import SafetyStop, bounded_channels, safety_violation


def test_safety_violation_by_hand():
    limits = SafetyConfig(normal_N=30.0, shear_N=30.0, torque_Nm=1.0)
    assert safety_violation(29.9, -29.9, 0.99, limits) == Failure.NONE
    assert safety_violation(30.1, 0.0, 0.0, limits) == Failure.NORMAL_LIMIT
    assert safety_violation(-50.0, 0.0, 0.0, limits) == Failure.NONE  # only F_z above
    assert safety_violation(5.0, -30.5, 0.0, limits) == Failure.SHEAR_LIMIT
    assert safety_violation(5.0, 0.0, -1.2, limits) == Failure.TORQUE_LIMIT


def test_safety_stop_latches_the_first_sample_over_a_limit():
    stop = SafetyStop(SafetyConfig(), 0.01, active_after_s=0.1)
    context = stop.CreateDefaultContext()
    stop.get_input_port().FixValue(context, [0.0, 40.0, 0.0])
    context.SetTime(0.05)  # before the tare: not yet armed
    values = stop.EvalUniquePeriodicDiscreteUpdate(context)
    assert values.get_vector(0).GetAtIndex(0) == 0.0
    context.SetTime(0.2)
    values = stop.EvalUniquePeriodicDiscreteUpdate(context)
    context.SetDiscreteState(values)
    assert stop.stop(context) == {"reason": "shear force over its safety limit", "time_s": 0.2,
                                  "wrench": [0.0, 40.0, 0.0]}


def test_the_spatial_wrench_is_bounded_on_its_larger_shear_and_torque_and_stops_alike():
    """[F_x, F_y, F_z, T_x, T_y, T_z]: F_z, the larger-|.| of F_x and F_y, and of T_x and
    T_y (T_z free); the six-channel stop trips on |F_y| as the planar one on |F_x|."""
    assert bounded_channels([1.0, -2.0, 3.0, 0.1, -0.05, 9.0]) == (3.0, -2.0, 0.1)
    assert bounded_channels([0.0, 40.0, 0.0]) == (0.0, 40.0, 0.0)  # planar: as it is
    with pytest.raises(ValueError, match="3 or 6"):
        bounded_channels([0.0] * 4)
    stop = SafetyStop(SafetyConfig(), 0.01, active_after_s=0.1, wrench_size=6)
    context = stop.CreateDefaultContext()
    stop.get_input_port().FixValue(context, [1.0, -31.0, 5.0, 0.0, 0.2, 19.0])  # T_z free
    context.SetTime(0.2)
    context.SetDiscreteState(stop.EvalUniquePeriodicDiscreteUpdate(context))
    assert stop.stop(context) == {"reason": "shear force over its safety limit", "time_s": 0.2,
                                  "wrench": [5.0, -31.0, 0.2]}


def test_a_replay_that_would_pass_the_shear_limit_stops_at_it(learned_4N):
    """Appendix A from the map's pose: the moved guide loads the beam past 10 N of shear.
    With the shared shear limit at 10 N the run ends at the first sample over it."""
    scenario, learned = learned_4N
    scenario = copy.deepcopy(scenario)
    scenario.safety.shear_N = 10.0
    scenario.replay.start_pose = "map"
    pose_map = LoessPoseMap.from_log(learned.log)
    result = replay(scenario, pose_map, learned.log.duration_s, 4.0,
                    0.415 - scenario.replay.location_offset_m)
    s = result.summary
    assert s.stopped_on_safety and s.safety_stop["reason"] == "shear force over its safety limit"
    assert not s.acceptable and s.failed_on[0] == "safety stop"
    assert not s.acceptable_thesis_limits
    trace = result.trace
    # The trace ends at the trip, the first sample over the limit; the one before is within it.
    assert trace.time_s[-1] == pytest.approx(s.safety_stop["time_s"])
    shear = np.abs(trace["wrench_measured"][:, 1])
    assert shear[-1] > 10.0 and np.all(shear[:-1] <= 10.0)
    assert s.max_abs_shear_N < 10.0 + 1.0  # one 10 ms sample's rise past the limit
    assert trace.time_s[-1] < result.profile_start_s + result.profile.duration_s
