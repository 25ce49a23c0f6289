"""PoseMapTrajectorySource built alone, on fixed inputs."""

import numpy as np
import pytest

from drake_clamp.learning.loess import LoessPoseMap
from drake_clamp.learning.profile import SigmoidForceProfile
from drake_clamp.systems.pose_map_source import PoseMapTrajectorySource


def _linear_map():
    force = np.linspace(0, 10, 11)
    return LoessPoseMap.fit(force, np.column_stack([0.1 * force, -0.2 * force, 1 + 0 * force]))


def _latch(source, context, measured, t):
    context.SetTime(t)
    source.GetInputPort("joint_position_measured").FixValue(context, measured)
    context.SetDiscreteState(0, source.EvalUniquePeriodicDiscreteUpdate(context)
                             .get_vector(0).get_value())


def test_source_is_the_map_velocity_plus_a_correction_on_the_sensed_angles():
    pose_map = _linear_map()
    profile = SigmoidForceProfile(10.0, 4.0)
    source = PoseMapTrajectorySource(pose_map, profile, start_s=1.0, tracking_gain_per_s=2.0)
    context = source.CreateDefaultContext()
    context.SetTime(0.5)  # before the start: nothing commanded
    source.GetInputPort("joint_position_measured").FixValue(context, [0.3, 0.0, 1.0])
    assert np.allclose(source.GetOutputPort("joint_velocity_command").Eval(context), 0.0)
    start = np.array([0.3, 0.0, 1.0])  # where the sensor reads the arm at the start
    _latch(source, context, start, 1.0)
    context.SetTime(3.0)  # 2 s into the profile: F_d = 5 N
    assert source.GetOutputPort("force_desired").Eval(context)[0] == pytest.approx(5.0)
    reference = start + np.array([0.5, -1.0, 0.0])  # the map's change from 0 N to 5 N
    assert np.allclose(source.GetOutputPort("joint_position_reference").Eval(context), reference)
    rate = profile.rate(2.0)
    lagging = reference - [0.01, 0.0, -0.02]  # the sensor behind the reference
    source.GetInputPort("joint_position_measured").FixValue(context, lagging)
    assert np.allclose(source.GetOutputPort("joint_velocity_command").Eval(context),
                       [0.1 * rate + 2.0 * 0.01, -0.2 * rate, 2.0 * -0.02])


def test_map_start_pose_connects_by_a_cosine_move_to_the_maps_own_start():
    pose_map = _linear_map()  # Theta(0 N) = [0, 0, 1]
    profile = SigmoidForceProfile(10.0, 4.0)
    source = PoseMapTrajectorySource(pose_map, profile, start_s=1.0, connection_s=2.0,
                                     connect_to_map=True)
    context = source.CreateDefaultContext()
    seated = np.array([0.3, 0.0, 1.0])  # the kinematic pose, 0.3 rad off the map on joint 1
    _latch(source, context, seated, 1.0)
    context.SetTime(2.0)  # half-way through the connection: the fastest point of the cosine
    assert np.allclose(source.GetOutputPort("joint_position_reference").Eval(context),
                       [0.15, 0.0, 1.0])
    assert np.allclose(source.GetOutputPort("joint_velocity_command").Eval(context),
                       [-0.3 * np.pi / 4, 0.0, 0.0])
    context.SetTime(3.0)  # connected: at the map's start pose, the profile begins
    assert source.profile_start_s == pytest.approx(3.0)
    assert np.allclose(source.GetOutputPort("joint_position_reference").Eval(context), [0, 0, 1])
    rate = profile.rate(0.0)  # the sigmoid starts slowly, not at rest
    assert np.allclose(source.GetOutputPort("joint_velocity_command").Eval(context),
                       [0.1 * rate, -0.2 * rate, 0.0])
