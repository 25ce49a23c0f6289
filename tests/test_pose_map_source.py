"""PoseMapTrajectorySource and JointVelocityIntegrator built alone, on fixed inputs."""

import numpy as np
import pytest

from drake_clamp.learning.loess import LoessPoseMap
from drake_clamp.learning.profile import SigmoidForceProfile
from drake_clamp.station.devices import JointVelocityIntegrator
from drake_clamp.systems.pose_map_source import PoseMapTrajectorySource


def test_source_outputs_map_of_profile_and_its_chain_rule_derivative():
    force = np.linspace(0, 10, 11)
    pose_map = LoessPoseMap.fit(force, np.column_stack([0.1 * force, -0.2 * force, 1 + 0 * force]))
    profile = SigmoidForceProfile(10.0, 4.0)
    source = PoseMapTrajectorySource(pose_map, profile, start_s=1.0)
    context = source.CreateDefaultContext()
    context.SetTime(3.0)  # 2 s into the profile: F_d = 5 N
    assert source.GetOutputPort("force_desired").Eval(context)[0] == pytest.approx(5.0)
    assert np.allclose(source.GetOutputPort("joint_position_command").Eval(context),
                       [0.5, -1.0, 1.0])
    rate = profile.rate(2.0)
    assert np.allclose(source.GetOutputPort("joint_velocity_command").Eval(context),
                       [0.1 * rate, -0.2 * rate, 0.0])
    context.SetTime(0.5)  # before the start: at rest at the map's zero-force pose
    assert np.allclose(source.GetOutputPort("joint_velocity_command").Eval(context), 0.0)
    assert np.allclose(source.GetOutputPort("joint_position_command").Eval(context), [0, 0, 1])


def test_velocity_integrator_integrates_and_clips_to_the_limits():
    integrator = JointVelocityIntegrator([0.5, 0.5, 1.0], 0.01)
    context = integrator.CreateDefaultContext()
    context.SetDiscreteState(0, [1.0, 2.0, 3.0, 0, 0, 0])
    integrator.get_input_port().FixValue(context, [0.2, -0.9, 1.0])
    state = integrator.EvalUniquePeriodicDiscreteUpdate(context).get_vector(0).get_value()
    assert np.allclose(state, [1.002, 1.995, 3.01, 0.2, -0.5, 1.0])
