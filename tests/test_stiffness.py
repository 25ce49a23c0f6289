"""Stiffness estimation (Eqs. 4.7-4.17) and Algorithm 3, each piece on its own."""

import numpy as np
import pytest

from drake_clamp.learning.kalman import column_measurements, initial_estimate, kalman_update
from drake_clamp.scenario import SafetyConfig, StiffnessConfig
from drake_clamp.station.devices import deadband_step
from drake_clamp.learning.record import StepKind, make_record
from drake_clamp.systems.records import Record
from drake_clamp.systems.stiffness import (Estimate, StiffnessBasedController, StiffnessEstimator,
                                           stiffness_moves)


def test_kalman_filter_by_hand():
    # Step 1: prior k = 100 with P = sigma^2 = 25 = Q; y = 110 -> alpha = 25/50 = 0.5,
    # k = 100 + 0.5 * 10 = 105, P = 0.5 * 25 = 12.5.
    k, P = kalman_update(100.0, 25.0, 110.0, 25.0)
    assert (k, P) == pytest.approx((105.0, 12.5))
    # Step 2: y = 99 -> alpha = 12.5 / 37.5 = 1/3, k = 105 - 6/3 = 103, P = 12.5 * 2/3.
    k, P = kalman_update(k, P, 99.0, 25.0)
    assert (k, P) == pytest.approx((103.0, 25.0 / 3.0))
    # Step 3: y = 103 -> no innovation, P = (25/3) * (1 - (25/3)/(25/3 + 25)) = 6.25.
    k, P = kalman_update(k, P, 103.0, 25.0)
    assert (k, P) == pytest.approx((103.0, 6.25))


def test_initial_estimate_is_mean_and_sample_variance_with_a_floor():
    samples = np.array([[10.0, 1.0, 0.1], [14.0, 1.0, 0.1], [5.0, 2.0, 0.0],
                        [7.0, 2.0, 0.0], [1.0, 0.0, 0.0], [3.0, 0.0, 0.0]])
    K0, sigma2 = initial_estimate(samples, [0, 0, 1, 1, 2, 2], np.array([0.5, 0.5, 0.01]))
    assert np.allclose(K0[:, 0], [12.0, 1.0, 0.1]) and np.allclose(K0[:, 1], [6.0, 2.0, 0.0])
    assert np.allclose(sigma2[:, 0], [8.0, 0.5, 0.01])  # var(10, 14) = 8; others floored
    with pytest.raises(ValueError, match="joint 3"):
        initial_estimate(samples[:4], [0, 0, 1, 1], np.ones(3))


def test_columns_need_one_commanded_joint_and_a_measured_move():
    dF = np.array([1.0, 10.0, 0.2])
    # Joint 2 commanded alone and sensed 4 mrad (others coupled a little): column 2, divided
    # by the sensed change, not the commanded 5 mrad.
    got = column_measurements(dF, np.array([-0.001, 0.004, 0.0]), np.array([0, 0.005, 0]), 0.002)
    assert list(got) == [1] and np.allclose(got[1], dF / 0.004)
    # Commanded but the deadband held it (sensed 0.1 mrad): no measurement, no division.
    assert column_measurements(dF, np.array([0, 1e-4, 0]), np.array([0, 0.004, 0]), 0.002) == {}
    # A correction moves every joint at once: the columns are confounded.
    assert column_measurements(dF, np.full(3, 0.01), np.full(3, 0.01), 0.002) == {}


def test_a_held_deadband_remainder_is_divided_with_the_move_that_releases_it():
    """Deadband 5 mrad, motor-side sensor: a 3 mrad command is held (nothing moves), the
    next +4 mrad releases 7 mrad.  The column is dF / 7 mrad, not dF / 4 mrad."""
    def setpoint(command, held=np.zeros(3)):
        return np.array(deadband_step(held, np.asarray(command), 0.005))

    held = setpoint([0.0, 0.003, 0.0])
    assert np.allclose(held, 0.0)
    released = setpoint([0.0, 0.007, 0.0], held)
    assert np.allclose(released, [0.0, 0.007, 0.0])
    dF = np.array([0.7, 14.0, 0.07])
    # The controller's record: commanded change 4 mrad on joint 2, sensed change 7 mrad.
    got = column_measurements(dF, released - held, np.array([0.0, 0.004, 0.0]), 0.002)
    assert np.allclose(got[1], [100.0, 2000.0, 10.0])


def _record(estimator, context, t, F, theta, command):
    estimator.get_input_port().FixValue(
        context, make_record(t, StepKind.PROBE, True, F, theta, command))
    context.SetTime(t)
    context.SetDiscreteState(estimator.EvalUniquePeriodicDiscreteUpdate(context))


def test_estimator_converges_to_the_stiffness_of_a_linear_spring_system():
    K_true = np.array([[120.0, -130.0, -170.0], [1400.0, 1800.0, 930.0], [-4.0, 37.0, 42.0]])
    noise = np.array([0.03, 0.05, 0.001])  # N, N, N m
    rng = np.random.default_rng(3)
    probes = 12
    estimator = StiffnessEstimator(probes, 0.002, [1.0, 1.0, 1e-4], 0.01)
    context = estimator.CreateDefaultContext()
    theta = np.zeros(3)
    t = 0.0
    _record(estimator, context, t, rng.normal(0, noise), theta, theta)  # the initial point
    for n in range(probes + 90):
        joint = (n // 4) % 3 if n < probes else n % 3
        step = np.zeros(3)
        step[joint] = (0.005 if n % 2 == 0 else -0.005) if n < probes else rng.uniform(0.005, 0.02)
        theta = theta + step
        t += 1.0
        _record(estimator, context, t, K_true @ theta + rng.normal(0, noise), theta, theta)
    K_hat = estimator.GetOutputPort("stiffness_estimate").Eval(context).reshape(3, 3)
    P = estimator.GetOutputPort("stiffness_variance").Eval(context).reshape(3, 3)
    assert np.allclose(K_hat, K_true, rtol=0.05, atol=2.0)
    assert np.all(P > 0)


def test_stiffness_moves_solve_and_fall_back_on_a_singular_matrix():
    K = np.array([[100.0, -100.0, -150.0], [1400.0, 1800.0, 900.0], [-4.0, 37.0, 42.0]])
    dF = np.array([1.0, -2.0, 0.05])
    moves, fallback = stiffness_moves(K, dF / 10, 1e6, 0.05)
    assert not fallback and np.allclose(K @ moves, dF / 10)
    # A large request is clipped joint by joint to the largest step.
    moves, fallback = stiffness_moves(K, dF, 1e6, 0.05)
    assert not fallback and np.max(np.abs(moves)) == pytest.approx(0.05)
    singular = K.copy()
    singular[2] = 0.0  # nothing measured for T_y
    moves, fallback = stiffness_moves(singular, dF, 1e6, 0.05)
    assert fallback and np.all(np.isfinite(moves)) and np.all(np.abs(moves) <= 0.05)
    # The damped solution still meets the rows K does see.
    assert np.allclose((singular @ moves)[:2], dF[:2], atol=1e-2)
    moves, fallback = stiffness_moves(np.zeros((3, 3)), dF, 1e6, 0.05)
    assert fallback and np.allclose(moves, 0.0)


Q0 = np.array([-2.3, 1.9, 0.4])
K_TEST = np.array([[100.0, -100.0, -150.0], [1400.0, 1800.0, 900.0], [-4.0, 37.0, 42.0]])


def _controller(variant, safety=None, K=K_TEST):
    """A controller with one probe per joint, at Q0, fed ``K``; returns (controller, step),
    ``step(wrench)`` running one decision and returning the commanded angles."""
    config = StiffnessConfig(start_s=0.0, probes_per_joint=1, variant=variant)
    controller = StiffnessBasedController(config, safety or SafetyConfig(), [0.628, 0.628, 0.838],
                                          0.01, Q0)
    context = controller.CreateDefaultContext()
    controller.GetInputPort("joint_position_measured").FixValue(context, Q0)
    controller.GetInputPort("stiffness_estimate").FixValue(context, np.asarray(K).ravel())

    def step(wrench):
        controller.GetInputPort("wrench_measured").FixValue(context, wrench)
        context.SetDiscreteState(controller.EvalUniquePeriodicDiscreteUpdate(context))
        context.SetTime(context.get_time() + 5.0)  # past every settle time
        return controller.GetOutputPort("joint_position_command").Eval(context).copy()
    return controller, context, step


def test_controller_commands_K_inverse_dF_one_joint_at_a_time():
    controller, context, step = _controller("joint_by_joint")
    q0, K = Q0, K_TEST

    command = q0
    for probe in range(6):  # joint 1 +, -, joint 2 +, -, joint 3 +, -
        command = step([0.0, 0.0, 0.0])
    assert np.allclose(command, q0)
    record = Record(controller.GetOutputPort("record").Eval(context))
    assert record.kind == StepKind.PROBE and controller.state(context).probes == 6
    step([0.0, 0.0, 0.0])  # last probe recorded: waits for the estimator
    assert controller.state(context).estimate == Estimate.AWAITING
    w = np.array([0.2, 3.0, -0.05])  # within thresholds, below target
    first = step(w)
    expected = np.linalg.solve(K, [1.0 - 0.2, -3.0, 0.05])  # target 0 + dF_z = 1 N
    assert np.allclose(first - q0, [expected[0], 0, 0])
    second = step(w)
    third = step(w)
    assert np.allclose(second - q0, [expected[0], expected[1], 0])
    assert Record(controller.GetOutputPort("record").Eval(context)).kind == StepKind.JOINT_MOVE
    assert np.allclose(third - q0, expected)
    assert controller.state(context).next_joint == 3
    assert controller.counters(context)["increments"] == 1
    # Out of threshold: one correction of all joints, dF_d = [target - F_z, -F_x, -T_y].
    w_bad = np.array([0.9, 9.0, 0.0])
    fourth = step(w_bad)
    assert np.allclose(fourth - third, np.linalg.solve(K, [1.0 - 0.9, -9.0, 0.0]))
    assert controller.counters(context)["corrections"] == 1


def test_synchronized_variant_applies_the_whole_move_at_once_and_the_safety_stop_is_shared():
    safety = SafetyConfig(normal_N=30.0, shear_N=12.0, torque_Nm=1.0)
    controller, context, step = _controller("synchronized", safety)
    q0, K = Q0, K_TEST
    for _ in range(7):  # six probes and the wait for the estimator
        step([0.0, 0.0, 0.0])
    w = np.array([0.2, 3.0, -0.05])
    first = step(w)
    assert np.allclose(first - q0, np.linalg.solve(K, [1.0 - 0.2, -3.0, 0.05]))
    assert controller.counters(context)["increments"] == 1
    # 12.5 N of shear passes the shared safety limit of 12 N: the run stops as failed.
    step([5.0, 12.5, 0.0])
    counters = controller.counters(context)
    assert not counters["succeeded"] and counters["failure_reason"].startswith("shear force")


def test_a_probe_that_never_moves_its_joint_fails_the_run_with_a_reason():
    controller, context, step = _controller("synchronized", K=np.full(9, np.nan))
    for _ in range(8):
        step(np.zeros(3))
    counters = controller.counters(context)
    assert not counters["succeeded"] and "probe did not move" in counters["failure_reason"]
