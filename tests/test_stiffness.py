"""Stiffness estimation (Eqs. 4.7-4.17) and Algorithm 3, each piece on its own."""

import numpy as np
import pytest

from drake_clamp.learning.kalman import (column_measurements, initial_estimate, kalman_update,
                                         least_squares_estimate, matrix_kalman_update,
                                         process_noise)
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


def test_the_matrix_filter_on_a_single_joint_move_is_the_thesis_column_update():
    """Joint 2 moves alone by 0.004 rad: with a diagonal P and no process noise the nine-state
    filter updates column 2 exactly as the thesis's three scalar filters (Eq. 4.17 with
    Q = R / dtheta^2) and leaves the other columns alone."""
    K = np.array([[100.0, 50.0, -20.0], [1000.0, 2000.0, 900.0], [5.0, 40.0, 50.0]])
    P = np.diag(np.array([[4.0, 25.0, 9.0], [100.0, 400.0, 100.0], [1.0, 0.25, 1.0]]).ravel())
    R = np.array([1e-3, 4e-2, 1e-6])
    dtheta = np.array([0.0, 0.004, 0.0])
    dW = np.array([0.26, 8.2, 0.1604])  # y = dW / 0.004 = [65, 2050, 40.1]
    k, P_new = matrix_kalman_update(K.ravel(), P, dW, dtheta, R, np.zeros(9))
    K_new, P_new = k.reshape(3, 3), np.diag(P_new).reshape(3, 3)
    for r in range(3):
        Q = R[r] / 0.004**2  # 62.5, 2500, 0.0625
        expected = kalman_update(K[r, 1], P[3 * r + 1, 3 * r + 1], dW[r] / 0.004, Q)
        assert (K_new[r, 1], P_new[r, 1]) == pytest.approx(expected)
    # By hand, row F_z: alpha = 25 / (25 + 62.5) = 2/7, k = 50 + (2/7)(65 - 50) = 54.29.
    assert K_new[0, 1] == pytest.approx(50.0 + 2.0 / 7.0 * 15.0)
    assert np.array_equal(K_new[:, [0, 2]], K[:, [0, 2]])
    assert np.array_equal(P_new[:, [0, 2]], np.diag(P).reshape(3, 3)[:, [0, 2]])


def test_the_matrix_filter_learns_from_a_move_of_every_joint():
    """P = p I, a move of two joints, one channel by hand: S = p |dtheta|^2 + R,
    k_ri += p dtheta_i (dW - K dtheta) / S."""
    p, R = 100.0, 0.5
    K = np.zeros((3, 3))
    dtheta = np.array([0.01, -0.02, 0.0])
    dW = np.array([1.0, 0.0, 0.0])
    k, P = matrix_kalman_update(K.ravel(), p * np.eye(9), dW, dtheta, np.full(3, R), np.zeros(9))
    S = p * 5e-4 + R  # 0.55
    assert k[:3] == pytest.approx([p * 0.01 / S, -p * 0.02 / S, 0.0])
    assert np.allclose(k[3:], 0.0)
    # The variance falls along the move's direction only: P_00 = p - p^2 dtheta_0^2 / S.
    assert P[0, 0] == pytest.approx(p - p**2 * 1e-4 / S) and P[2, 2] == pytest.approx(p)
    # Process noise adds to the prior before the update: with R -> 0 the move is fitted.
    k, _ = matrix_kalman_update(K.ravel(), p * np.eye(9), dW, dtheta, np.full(3, 1e-12),
                                np.full(9, 50.0))
    assert k[:3] @ dtheta == pytest.approx(1.0)


def test_least_squares_start_recovers_a_linear_stiffness_with_coupled_moves():
    """Probe moves of one commanded joint that move the others too (as on the station):
    the least-squares start recovers K exactly where Eq. 4.8's attribution is far off."""
    K_true = np.array([[77.0, -73.0, -140.0], [2075.0, 3866.0, 2214.0], [7.5, 48.7, 49.9]])
    dtheta = np.array([[0.0035, -0.0005, -0.0003], [-0.0043, 0.005, -0.0006],
                       [-0.0024, -0.0006, 0.0057]])
    dtheta = np.vstack([dtheta, -dtheta])
    dW = dtheta @ K_true.T
    K, P, R = least_squares_estimate(dW, dtheta, np.full(3, 1e-6))
    assert np.allclose(K, K_true) and np.allclose(R, 1e-6)  # no residual: the floor
    assert np.allclose(P[:3, :3], 1e-6 * np.linalg.inv(dtheta.T @ dtheta))
    attributed = dW[1] / dtheta[1, 1]  # Eq. 4.8: all of the change to joint 2
    assert abs(attributed[1] - K_true[1, 1]) > 0.3 * K_true[1, 1]
    with pytest.raises(ValueError, match="span"):
        least_squares_estimate(dW[[0, 3]], dtheta[[0, 3]], np.zeros(3))


def test_process_noise_is_a_fraction_of_each_row_per_newton():
    K = np.array([[3.0, 4.0, 0.0], [0.0, 0.0, 10.0], [1.0, 0.0, 0.0]])  # row norms 5, 10, 1
    W = process_noise(K, [0.1, 0.01, 0.2], force_change_N=-2.0)
    assert np.allclose(W, np.repeat([(0.1 * 5 * 2) ** 2, (0.01 * 10 * 2) ** 2, (0.2 * 2) ** 2], 3))


@pytest.mark.parametrize("filter", ["matrix", "elementwise"])
def test_the_estimator_counts_its_updates_for_single_and_multi_joint_moves(filter):
    """After six probes: a move of joint 1 alone updates both filters; a move of all joints
    (a synchronized increment or a correction) only the matrix filter."""
    K_true = np.array([[120.0, -130.0, -170.0], [1400.0, 1800.0, 930.0], [-4.0, 37.0, 42.0]])
    estimator = StiffnessEstimator(6, 0.002, [1.0, 1.0, 1e-4], 0.01, filter=filter,
                                   process_noise_per_N=[0.05, 0.01, 0.01],
                                   sensor_noise_std=[1 / 16, 1 / 16, 1 / 752])
    context = estimator.CreateDefaultContext()
    theta, t = np.zeros(3), 0.0
    _record(estimator, context, t, np.zeros(3), theta, theta)
    for n in range(6):
        step = np.zeros(3)
        step[n // 2] = 0.006 if n % 2 == 0 else -0.006
        theta, t = theta + step, t + 1.0
        _record(estimator, context, t, K_true @ theta, theta, theta)
    assert estimator.updates(context) == 0
    K_probes = estimator.GetOutputPort("stiffness_estimate").Eval(context).reshape(3, 3)
    assert np.allclose(K_probes, K_true, rtol=1e-6)  # noise-free probes of a linear spring
    single = theta + [0.01, 0.0, 0.0]
    _record(estimator, context, t + 1.0, K_true @ single, single, single)
    assert estimator.updates(context) == 1
    every = single + [0.01, -0.01, 0.02]
    _record(estimator, context, t + 2.0, K_true @ every, every, every)
    assert estimator.updates(context) == (2 if filter == "matrix" else 1)


def test_a_model_prior_replaces_the_probes_and_the_filter_learns_from_there():
    K_true = np.array([[120.0, -130.0, -170.0], [1400.0, 1800.0, 930.0], [-4.0, 37.0, 42.0]])
    K0 = 1.1 * K_true
    std = 0.2 * np.linalg.norm(K0, axis=1)
    estimator = StiffnessEstimator(0, 0.002, [1.0, 1.0, 1e-4], 0.01, filter="matrix",
                                   sensor_noise_std=[1 / 16, 1 / 16, 1 / 752],
                                   prior=(K0, np.diag(np.repeat(std**2, 3))))
    context = estimator.CreateDefaultContext()
    assert np.allclose(estimator.GetOutputPort("stiffness_estimate").Eval(context), K0.ravel())
    rng = np.random.default_rng(0)
    theta = np.zeros(3)
    _record(estimator, context, 0.0, np.zeros(3), theta, theta)
    for n in range(30):
        theta = theta + rng.uniform(-0.01, 0.01, 3)
        _record(estimator, context, n + 1.0, K_true @ theta, theta, theta)
    assert estimator.updates(context) == 30
    K = estimator.GetOutputPort("stiffness_estimate").Eval(context).reshape(3, 3)
    assert np.linalg.norm(K - K_true) / np.linalg.norm(K_true) < 0.01 < \
        np.linalg.norm(K0 - K_true) / np.linalg.norm(K_true)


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
