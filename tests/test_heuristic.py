"""HeuristicInteractionController built alone: its phase logic stepped by hand."""

import numpy as np
import pytest

from drake_clamp.scenario import HeuristicConfig, SafetyConfig
from drake_clamp.station.arm import ArmKinematics
from drake_clamp.learning.record import Phase, StepKind, records_from_samples
from drake_clamp.systems.heuristic import HeuristicInteractionController, Loop

Q0 = np.array([-2.313, 1.870, 0.443])
LIMITS = [0.628, 0.628, 0.838]


@pytest.fixture(scope="module")
def kinematics():
    return ArmKinematics()


def _controller(kinematics, safety=None, **overrides):
    config = HeuristicConfig(start_s=0.0, **overrides)
    controller = HeuristicInteractionController(kinematics, config, safety or SafetyConfig(),
                                                LIMITS, 0.01, Q0)
    context = controller.CreateDefaultContext()
    controller.GetInputPort("joint_position_measured").FixValue(context, Q0)
    return controller, context


def _step(controller, context, wrench, t=None):
    if t is not None:
        context.SetTime(t)
    controller.GetInputPort("wrench_measured").FixValue(context, wrench)
    context.SetDiscreteState(controller.EvalUniquePeriodicDiscreteUpdate(context))
    return controller.GetOutputPort("joint_position_command").Eval(context)


def _tool_move(kinematics, command):
    return kinematics.jacobian(Q0) @ (command - Q0)  # [dz, dx, dtheta_y], tool frame


def test_the_default_context_holds_the_initial_pose_and_no_record(kinematics):
    controller = HeuristicInteractionController(kinematics, HeuristicConfig(), SafetyConfig(),
                                                LIMITS, 0.01, Q0)
    context = controller.CreateDefaultContext()
    assert np.array_equal(controller.GetOutputPort("joint_position_command").Eval(context), Q0)
    assert controller.GetOutputPort("record").Eval(context)[0] == -1.0
    state = controller.state(context)
    assert controller.phase(context) == Phase.WAITING and state.kind == StepKind.INITIAL
    assert state.loop == Loop.TORQUE and state.steps == 0


def test_torque_over_threshold_rotates_by_exactly_epsilon_against_it(kinematics):
    controller, context = _controller(kinematics)
    command = _step(controller, context, [1.0, 0.0, 0.2])  # T_y = +0.2 > 0.15
    assert np.allclose(_tool_move(kinematics, command), [0.0, 0.0, -0.005], atol=1e-12)
    controller, context = _controller(kinematics)
    command = _step(controller, context, [1.0, 0.0, -0.2])
    assert np.allclose(_tool_move(kinematics, command), [0.0, 0.0, +0.005], atol=1e-12)
    assert controller.counters(context)["corrections"] == 1


def test_shear_over_threshold_moves_mu_against_it_and_stays_in_the_shear_loop(kinematics):
    controller, context = _controller(kinematics)
    command = _step(controller, context, [1.0, 8.0, 0.0])
    assert np.allclose(_tool_move(kinematics, command), [0.0, -0.001, 0.0], atol=1e-12)
    # Alg. 2 lines 19-22: while |F_x| is over, shear again even though T_y is now over too.
    decide_at = controller.state(context).decide_at
    assert controller.state(context).loop == Loop.SHEAR
    assert controller.state(context).kind == StepKind.SHEAR_CORRECTION
    command = _step(controller, context, [1.0, 8.0, 0.5], t=decide_at)
    assert np.allclose(_tool_move(kinematics, command), [0.0, -0.002, 0.0], atol=1e-12)
    record = controller.GetOutputPort("record").Eval(context)
    assert record[1] == StepKind.SHEAR_CORRECTION and record[0] == pytest.approx(decide_at)


def test_satisfied_step_moves_forward_dz_along_the_tool_axis(kinematics):
    controller, context = _controller(kinematics)
    command = _step(controller, context, [1.0, 3.0, -0.1])  # within 7.5 N and 0.15 N m
    assert np.allclose(_tool_move(kinematics, command), [0.002, 0.0, 0.0], atol=1e-12)
    assert controller.counters(context)["increments"] == 1
    assert controller.phase(context) == Phase.SETTLING


def test_waits_for_the_move_and_the_settle_time_before_reading(kinematics):
    controller, context = _controller(kinematics)
    command = _step(controller, context, [1.0, 0.0, 0.0])
    dq = command - Q0
    decide_at = controller.state(context).decide_at
    assert decide_at == pytest.approx(np.max(np.abs(dq) / LIMITS) + 1.2)
    again = _step(controller, context, [1.0, 0.0, 0.0], t=decide_at - 0.05)
    assert np.array_equal(again, command)  # still settling: no new move
    assert controller.counters(context)["iterations"] == 1


def test_stops_at_target_within_thresholds(kinematics):
    controller, context = _controller(kinematics)
    command = _step(controller, context, [10.2, 1.0, 0.01])
    assert np.array_equal(command, Q0) and controller.phase(context) == Phase.DONE
    assert controller.counters(context)["succeeded"]


def test_safety_stop_holds_the_command_and_fails(kinematics):
    controller, context = _controller(kinematics, SafetyConfig(normal_N=15.0))
    command = _step(controller, context, [1.0, 0.0, 0.0])
    below = _step(controller, context, [14.9, 0.0, 0.0], t=0.05)  # settling: no decision yet
    assert np.array_equal(below, command) and controller.phase(context) == Phase.SETTLING
    held = _step(controller, context, [15.1, 0.0, 0.0], t=0.06)  # F_z over the shared 15 N
    assert np.array_equal(held, command)
    assert controller.phase(context) == Phase.FAILED
    assert controller.counters(context)["failure_reason"] == "normal force over its safety limit"
    decide_at = controller.state(context).decide_at
    assert np.array_equal(_step(controller, context, [1.0, 0.0, 0.0], t=decide_at + 1), command)


def test_records_become_one_row_per_recorded_step():
    samples = np.array([[-1] + [0] * 11,
                        [0.3, 0, 1, 0.0, 0.1, 0.0, 1, 2, 3, 1, 2, 3],
                        [0.3, 0, 1, 0.0, 0.1, 0.0, 1, 2, 3, 1, 2, 3],
                        [1.5, 1, 0, 1.5, 5.0, -0.3, 1, 2, 3, 1.1, 2, 3]])
    rows = records_from_samples(samples, 0.415)
    assert [r["kind"] for r in rows] == ["initial", "increment"]
    assert [r["accepted"] for r in rows] == [True, False]
    assert rows[1]["F_x_N"] == 5.0 and rows[1]["theta_cmd_1_rad"] == 1.1
