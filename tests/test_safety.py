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


def step(stop, context, wrench, t, saturated=None):
    """One periodic update of ``stop`` at ``t`` with ``wrench`` (and ``saturated``) fixed on
    its inputs, its new state kept; ``stop.stop`` after it."""
    stop.GetInputPort("wrench_measured").FixValue(context, wrench)
    if saturated is not None:
        stop.GetInputPort("wrench_saturated").FixValue(context, saturated)
    context.SetTime(t)
    context.SetDiscreteState(stop.EvalUniquePeriodicDiscreteUpdate(context))
    return stop.stop(context)


def test_safety_stop_latches_the_first_sample_over_a_limit():
    stop = SafetyStop(SafetyConfig(), 0.01, active_after_s=0.1)
    context = stop.CreateDefaultContext()
    stop.get_input_port().FixValue(context, [0.0, 40.0, 0.0])
    context.SetTime(0.05)  # before the tare: not yet armed
    values = stop.EvalUniquePeriodicDiscreteUpdate(context)
    assert values.get_vector(0).GetAtIndex(0) == 0.0
    assert step(stop, context, [0.0, 40.0, 0.0], 0.2) == {
        "reason": "shear force over its safety limit", "time_s": 0.2, "channel": "F_x",
        "value": 40.0, "saturated_channels": [], "wrench": [0.0, 40.0, 0.0]}
    # latched: a later sample within the limits changes nothing
    assert step(stop, context, [0.0, 0.0, 0.0], 0.3)["time_s"] == 0.2


PLANAR_OVER = {"F_z": [30.5, 0.0, 0.0], "F_x": [5.0, -30.5, 0.0], "T_y": [5.0, 0.0, -1.05]}
SPATIAL_OVER = {"F_z": [0, 0, 30.5, 0, 0, 0], "F_x": [30.5, 0, 5, 0, 0, 0],
                "F_y": [0, -30.5, 5, 0, 0, 0], "T_x": [0, 0, 5, 1.05, 0, 0],
                "T_y": [0, 0, 5, 0, -1.05, 0], "T_z": [0, 0, 5, 0, 0, 2.6]}


@pytest.mark.parametrize("size, cases", [(3, PLANAR_OVER), (6, SPATIAL_OVER)])
def test_each_channels_limit_trips_with_that_channel_named(size, cases):
    """Every channel the station reads has its limit (T_z its own, ``torque_z_Nm``), and
    the stop names the channel that passed it."""
    for channel, wrench in cases.items():
        stop = SafetyStop(SafetyConfig(), 0.01, active_after_s=0.1, wrench_size=size)
        context = stop.CreateDefaultContext()
        within = np.asarray(wrench, dtype=float) * 0.95
        assert step(stop, context, within, 0.2) is None, channel
        tripped = step(stop, context, wrench, 0.21)
        assert tripped["channel"] == channel and tripped["time_s"] == 0.21
        assert tripped["value"] == wrench[("F_z", "F_x", "T_y").index(channel) if size == 3
                                          else ("F_x", "F_y", "F_z", "T_x", "T_y",
                                                "T_z").index(channel)]


def test_t_z_has_its_own_limit():
    stop = SafetyStop(SafetyConfig(torque_z_Nm=4.0), 0.01, active_after_s=0.1, wrench_size=6)
    context = stop.CreateDefaultContext()
    assert step(stop, context, [0, 0, 5, 0, 0.5, -3.9], 0.2) is None  # T_y, T_z within
    tripped = step(stop, context, [0, 0, 5, 0, 0.5, -4.1], 0.21)
    assert tripped["channel"] == "T_z" and "T_z" in tripped["reason"]


@pytest.mark.parametrize("size", [3, 6])
def test_the_normal_floor_trips_after_contact_and_not_before(size):
    """F_z below ``normal_floor_N`` stops the run only once F_z has been above the floor
    plus its margin (contact): a run that has not yet touched the workpiece is left alone."""
    limits = SafetyConfig(normal_floor_N=0.25, normal_floor_margin_N=1.0)
    k = 0 if size == 3 else 2

    def wrench(f_z):
        w = np.zeros(size)
        w[k] = f_z
        return w

    stop = SafetyStop(limits, 0.01, active_after_s=0.1, wrench_size=size)
    context = stop.CreateDefaultContext()
    assert step(stop, context, wrench(0.0), 0.2) is None      # before contact: no floor
    assert step(stop, context, wrench(1.2), 0.21) is None     # below floor + margin
    assert step(stop, context, wrench(0.1), 0.22) is None     # still not in contact
    assert step(stop, context, wrench(1.3), 0.23) is None     # contact: the floor is armed
    assert step(stop, context, wrench(0.3), 0.24) is None     # above the floor
    tripped = step(stop, context, wrench(0.2), 0.25)
    assert tripped["channel"] == "F_z" and tripped["time_s"] == 0.25
    assert "below its floor" in tripped["reason"] and "0.20 N" in tripped["reason"]
    off = SafetyStop(SafetyConfig(normal_floor_N=0.0), 0.01, active_after_s=0.1)
    context = off.CreateDefaultContext()
    step(off, context, [5.0, 0, 0], 0.2)
    assert step(off, context, [-3.0, 0, 0], 0.21) is None  # floor 0: off


def test_a_saturated_reading_stops_any_run_with_the_channel_named():
    """``wrench_saturated`` from the sensor stops a run with the limits and one without
    (``limits=None``), in one line naming the channel and its full scale."""
    full_scale = [145.0, 145.0, 290.0, 5.0, 5.0, 5.0]
    for limits in (SafetyConfig(torque_z_Nm=10.0), None):
        stop = SafetyStop(limits, 0.01, active_after_s=0.1, wrench_size=6,
                          full_scale=full_scale)
        context = stop.CreateDefaultContext()
        assert step(stop, context, [0, 0, 5, 0, 0, 4.9], 0.2, [0] * 6) is None
        tripped = step(stop, context, [0, 0, 5, 0, 0, 4.99], 0.21, [0, 0, 0, 0, 0, 1])
        assert tripped["channel"] == "T_z" and tripped["saturated_channels"] == ["T_z"]
        assert tripped["reason"] == ("the F/T sensor saturated on T_z (its full scale 5 N m "
                                     "on T_z)")
        assert "\n" not in tripped["reason"]
    # without limits, nothing else stops it
    stop = SafetyStop(None, 0.01, active_after_s=0.1, full_scale=[290.0, 145.0, 5.0])
    context = stop.CreateDefaultContext()
    assert step(stop, context, [100.0, 100.0, 3.0], 0.2, [0, 0, 0]) is None
    assert step(stop, context, [100.0, 100.0, 3.0], 0.21, [0, 1, 0])["channel"] == "F_x"


def test_the_sensor_saturates_at_its_full_scale():
    """``StationSensors`` clips its raw reading to +-``full_scale`` and flags the channel
    (the planar station's sensor, at the configured SI-145-5 ranges)."""
    from drake_clamp.scenario import StationConfig
    from drake_clamp.station.station import MakeClampStation

    config = StationConfig()
    assert config.sensor.full_scale == [290.0, 145.0, 5.0]
    station = MakeClampStation(config)
    sensors = station.diagram.GetSubsystemByName("sensors")
    assert list(sensors.full_scale) == [290.0, 145.0, 5.0]
    from drake_clamp.station.spatial_station import per_channel
    assert per_channel(config.sensor.full_scale).tolist() == [145, 145, 290, 5, 5, 5]
    assert station.diagram.HasOutputPort("wrench_saturated")


def test_the_spatial_wrench_is_bounded_on_its_larger_shear_and_torque_and_stops_alike():
    """[F_x, F_y, F_z, T_x, T_y, T_z]: F_z, the larger-|.| of F_x and F_y, and of T_x and
    T_y (T_z has its own limit); the six-channel stop trips on |F_y| as the planar one on
    |F_x|."""
    assert bounded_channels([1.0, -2.0, 3.0, 0.1, -0.05, 9.0]) == (3.0, -2.0, 0.1)
    assert bounded_channels([0.0, 40.0, 0.0]) == (0.0, 40.0, 0.0)  # planar: as it is
    with pytest.raises(ValueError, match="3 or 6"):
        bounded_channels([0.0] * 4)
    stop = SafetyStop(SafetyConfig(), 0.01, active_after_s=0.1, wrench_size=6)
    context = stop.CreateDefaultContext()
    assert step(stop, context, [1.0, -31.0, 5.0, 0.0, 0.2, 1.9], 0.2) == {
        "reason": "shear force over its safety limit", "time_s": 0.2, "channel": "F_y",
        "value": -31.0, "saturated_channels": [], "wrench": [5.0, -31.0, 0.2]}


def test_a_push_past_a_limit_stops_with_the_channel_named():
    """The scripted push with the defaults stops on T_y at the 1.0 N m limit (unstopped it
    reaches 1.885 N m); its summary names the channel."""
    from drake_clamp.experiments.push import safety_line
    from drake_clamp.experiments.push import push_safety, push_summary, run_push
    from drake_clamp.scenario import Scenario

    scenario = Scenario()
    trace = run_push(scenario.station, scenario.push, safety=push_safety(scenario))
    summary = push_summary(trace, scenario.push)
    assert summary.stopped_on_safety and summary.safety_channel == "T_y"
    assert summary.saturated_channels == [] and summary.safety_limits
    assert abs(trace["wrench_measured"][-1, 2]) > 1.0
    assert np.all(np.abs(trace["wrench_measured"][:-1, 2]) <= 1.0)
    assert trace.time_s[-1] < scenario.push.start_s + scenario.push.duration_s
    assert safety_line(summary).startswith("push: safety stop at t = ")
    assert "on T_y: torque over its safety limit" in safety_line(summary)


def test_a_push_that_saturates_the_sensor_stops_on_saturation():
    """Without the limits, a push that loads T_y past the Mini45's range (here a range
    narrowed to 0.5 N m) stops at the saturated sample, with the channel named."""
    from drake_clamp.experiments.push import push_summary, run_push
    from drake_clamp.scenario import Scenario

    scenario = Scenario()
    scenario.station.sensor.full_scale = [290.0, 145.0, 0.5]
    trace = run_push(scenario.station, scenario.push)
    summary = push_summary(trace, scenario.push)
    assert not summary.safety_limits
    assert summary.stopped_on_safety and summary.safety_channel == "T_y"
    assert summary.saturated_channels == ["T_y"]
    assert "saturated on T_y" in summary.safety_stop["reason"]
    # clipped at 0.5 N m raw; the tared reading is off it by the tare's offset (the tool's
    # weight, a few 0.01 N m)
    assert np.max(np.abs(trace["wrench_measured"][:, 2])) < 0.55
    assert trace.time_s[-1] < scenario.push.start_s + scenario.push.duration_s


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
