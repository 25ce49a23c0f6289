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


Q = np.array([-1.83, 0.91, 0.92])


def _command_after_one_update(kinematics, wrench, start_s=0.0):
    """The controller's command after one update from Q, with ``wrench`` measured."""
    controller = NormalForcePush(kinematics, target_N=10.0, period_s=0.01, start_s=start_s,
                                 initial_position=Q, gain_m_per_N=2e-4, max_step_m=5e-4)
    context = controller.CreateDefaultContext()
    controller.GetInputPort("joint_position_measured").FixValue(context, Q)
    controller.GetInputPort("wrench_measured").FixValue(context, wrench)
    return controller.EvalUniquePeriodicDiscreteUpdate(context).get_vector(0).get_value()


def test_push_moves_along_the_tool_axis_through_the_jacobian(kinematics):
    # dz = 2e-4 m/N * (10 - 9) N = 0.2 mm along the tool axis, nothing across, no rotation.
    command = _command_after_one_update(kinematics, [9.0, 0.0, 0.0])
    assert np.allclose(kinematics.jacobian(Q) @ (command - Q), [2e-4, 0.0, 0.0], atol=1e-12)
    # 10 N short: 2 mm asked, clipped to the 0.5 mm maximum step.
    command = _command_after_one_update(kinematics, [0.0, 0.0, 0.0])
    assert np.allclose(kinematics.jacobian(Q) @ (command - Q), [5e-4, 0.0, 0.0], atol=1e-12)


def test_push_waits_for_its_start_time(kinematics):
    assert np.array_equal(_command_after_one_update(kinematics, [0.0, 0.0, 0.0], 0.5), Q)


def test_wrench_arrow_draws_into_meshcat():
    meshcat = Meshcat(MeshcatParams(host="localhost", port=0))
    arrow = WrenchArrow(meshcat)
    context = arrow.CreateDefaultContext()
    arrow.GetInputPort("tool_pose").FixValue(context, [0.28, 0.71, 0.0])
    arrow.GetInputPort("wrench").FixValue(context, [5.0, -2.0, 0.0])
    arrow.ForcedPublish(context)
    assert meshcat.HasPath("/drake/wrench/normal/shift/arrow")
    assert meshcat.HasPath("/drake/wrench/shear/shift/arrow")
