"""NormalForcePush and WrenchArrow built alone, inputs fixed on a context."""

import numpy as np
import pytest
from pydrake.geometry import Meshcat, MeshcatParams

from drake_clamp.station.arm import ArmKinematics
from drake_clamp.station.devices import WrenchArrow
from drake_clamp.systems.force_push import NormalForcePush


@pytest.fixture(scope="module")
def kinematics():
    return ArmKinematics()


def test_push_moves_along_the_tool_axis_through_the_jacobian(kinematics):
    controller = NormalForcePush(kinematics, target_N=10.0, period_s=0.01, start_s=0.0,
                                 gain_m_per_N=2e-4, max_step_m=5e-4)
    context = controller.CreateDefaultContext()
    q = np.array([-1.83, 0.91, 0.92])
    context.SetDiscreteState(0, q)
    controller.GetInputPort("joint_position_measured").FixValue(context, q)
    controller.GetInputPort("wrench_measured").FixValue(context, [9.0, 0.0, 0.0])
    command = controller.EvalUniquePeriodicDiscreteUpdate(context).get_vector(0).get_value()
    # dz = 2e-4 m/N * (10 - 9) N = 0.2 mm along the tool axis, nothing across, no rotation.
    assert np.allclose(kinematics.jacobian(q) @ (command - q), [2e-4, 0.0, 0.0], atol=1e-12)
    controller.GetInputPort("wrench_measured").FixValue(context, [0.0, 0.0, 0.0])
    command = controller.EvalUniquePeriodicDiscreteUpdate(context).get_vector(0).get_value()
    assert np.allclose(kinematics.jacobian(q) @ (command - q), [5e-4, 0.0, 0.0], atol=1e-12)


def test_push_waits_for_its_start_time(kinematics):
    controller = NormalForcePush(kinematics, 10.0, 0.01, start_s=0.5)
    context = controller.CreateDefaultContext()
    q = np.array([-1.83, 0.91, 0.92])
    context.SetDiscreteState(0, q)
    controller.GetInputPort("joint_position_measured").FixValue(context, q)
    controller.GetInputPort("wrench_measured").FixValue(context, [0.0, 0.0, 0.0])
    command = controller.EvalUniquePeriodicDiscreteUpdate(context).get_vector(0).get_value()
    assert np.array_equal(command, q)


def test_wrench_arrow_draws_into_meshcat():
    meshcat = Meshcat(MeshcatParams(host="localhost", port=0))
    arrow = WrenchArrow(meshcat)
    context = arrow.CreateDefaultContext()
    arrow.GetInputPort("tool_pose").FixValue(context, [0.28, 0.71, 0.0])
    arrow.GetInputPort("wrench").FixValue(context, [5.0, -2.0, 0.0])
    arrow.ForcedPublish(context)
    assert meshcat.HasPath("/drake/wrench/normal/arrow")
    assert meshcat.HasPath("/drake/wrench/shear/arrow")
