"""The station's device models by hand, and its two device LeafSystems (ArmInterface,
StationSensors) built alone with their inputs fixed on a context."""

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.math import SpatialForce

from pydrake.systems.analysis import Simulator
from pydrake.systems.primitives import DiscreteTimeDelay

from drake_clamp.station.devices import (ArmInterface, StationObserver, StationSensors,
                                         calibration_error_matrix, contact_wrench_map,
                                         deadband_step, quantize, rate_limit_step,
                                         streamed_arrivals, velocity_deadband)


def _update(system, context):
    """One periodic update of ``system``, written back into ``context``."""
    context.SetDiscreteState(system.EvalUniquePeriodicDiscreteUpdate(context))


def _arm(interface="position", latency_steps=0, min_move=0.0, limit=(1e9, 1e9, 1e9),
         accel=1e9, tau=(0.0, 0.0, 0.0), q0=(0.0, 0.0, 0.0), dt=0.01, rate=None, buffer=2000,
         velocity_deadband=0.0):
    arm = ArmInterface(interface, np.asarray(q0, dtype=float), dt, latency_steps, limit, tau,
                       min_move, accel, rate, buffer, velocity_deadband)
    return arm, arm.CreateDefaultContext()


def _motor(arm, context):
    """One period of the arm interface; returns the motor state [q_motor, v_motor]."""
    _update(arm, context)
    return arm.GetOutputPort("desired_state").Eval(context).copy()


def test_deadband_ignores_moves_below_minimum_and_takes_larger_ones():
    held = deadband_step(np.array([0.1, 0.2, 0.3]), np.array([0.104, 0.2 - 0.0049, 0.305]), 0.005)
    assert np.allclose(held, [0.1, 0.2, 0.305])  # only the third joint moved
    assert np.allclose(deadband_step(held, np.array([0.1051, 0.2, 0.305]), 0.005),
                       [0.1051, 0.2, 0.305])
    # One minimum per joint.
    assert np.allclose(deadband_step(np.zeros(3), np.full(3, 0.004), [0.005, 0.004, 0.003]),
                       [0.0, 0.004, 0.004])


def test_arm_interface_holds_its_set_point_through_the_deadband():
    arm, context = _arm(min_move=[0.005, 0.005, 0.005], q0=[0.1, 0.2, 0.3])
    arm.get_input_port().FixValue(context, [0.104, 0.2 - 0.0049, 0.305])
    _update(arm, context)
    assert np.allclose(arm.GetOutputPort("joint_setpoint").Eval(context), [0.1, 0.2, 0.305])


def test_command_latency_starts_holding_the_initial_pose_and_matches_drakes_delay():
    """latency_steps = 3: the deadband (here 0) takes the command of 3 updates before, as
    Drake's DiscreteTimeDelay of 2 steps (whose buffer holds one sample more than its steps),
    and before that the initial pose (Drake's delay would start from zeros)."""
    hold = np.array([0.1, 0.2, 0.3])
    arm, context = _arm(latency_steps=3, q0=hold)
    drake_delay = DiscreteTimeDelay(0.01, 2, 3)
    drake_context = drake_delay.CreateDefaultContext()
    drake_context.SetDiscreteState(0, np.tile(hold, 3))
    held = []
    for k in range(6):
        command = hold + k + 1.0
        arm.get_input_port().FixValue(context, command)
        drake_delay.get_input_port().FixValue(drake_context, command)
        arrived = drake_delay.get_output_port().Eval(drake_context).copy()
        _update(arm, context)
        _update(drake_delay, drake_context)
        held.append(arm.GetOutputPort("joint_setpoint").Eval(context).copy())
        assert np.array_equal(held[-1], arrived)
    assert np.array_equal(held[:3], [hold] * 3)
    assert np.array_equal(held[3], hold + 1.0)  # the first command, 3 updates later
    with pytest.raises(ValueError, match="latency_steps"):
        ArmInterface("velocity", hold, 0.01, -1, 1.0, 0.0)
    with pytest.raises(ValueError, match="interface"):
        ArmInterface("torque", hold, 0.01, 0, 1.0, 0.0)
    with pytest.raises(ValueError, match="acceleration limit"):
        ArmInterface("position", hold, 0.01, 0, 1.0, 0.0)


def test_the_motor_follows_the_set_point_one_period_after_the_deadband_takes_it():
    """Separate discrete stages: the set-point held at update k is tracked from update k+1."""
    arm, context = _arm(limit=(0.5, 1.0, 2.0))
    arm.get_input_port().FixValue(context, [1.0, 0.0, 0.0])
    assert np.allclose(_motor(arm, context), 0.0)
    assert np.allclose(_motor(arm, context)[:3], [0.005, 0.0, 0.0])


def test_rate_limiter_moves_at_most_velocity_times_period():
    # acceleration: no limit; no lag.  Synchronized: every joint takes the slowest's time.
    q, v = rate_limit_step(np.zeros(3), np.zeros(3), np.array([1.0, 0.0, 0.0]),
                           np.array([0.5, 1.0, 2.0]), 1e9, 0.01)
    # one joint moving: 0.5 * 0.01 = 0.005 (limited)
    assert np.allclose(q, [0.005, 0.0, 0.0]) and np.allclose(v, [0.5, 0, 0])
    q, v = rate_limit_step(q, v, np.array([1.0, 0.0, 0.0]), np.array([0.5, 1.0, 2.0]), 1e9, 0.01)
    assert np.allclose(q, [0.010, 0.0, 0.0])
    # At rest on the set-point: nothing moves.
    q, v = rate_limit_step(np.ones(3), np.zeros(3), np.ones(3), np.ones(3), 2.0, 0.01)
    assert np.array_equal(q, np.ones(3)) and np.array_equal(v, np.zeros(3))


def _move(target, limit, a, dt, steps):
    q, v, path, speed = np.zeros(3), np.zeros(3), [], []
    for _ in range(steps):
        q, v = rate_limit_step(q, v, target, np.asarray(limit, dtype=float), a, dt)
        path.append(q)
        speed.append(v)
    return np.array(path), np.array(speed)


def test_synchronized_move_starts_and_stops_every_joint_together_on_a_line():
    a, dt = 2.0, 0.01
    target = np.array([0.04, -0.01, 0.002])
    path, _ = _move(target, [0.6, 0.6, 0.8], a, dt, 60)
    arrived = [int(np.argmax(np.isclose(path[:, j], target[j], atol=1e-12))) for j in range(3)]
    # The long joint alone: triangular, 2 sqrt(d / a) = 0.283 s; the others are slowed to it.
    assert max(arrived) - min(arrived) <= 2 and 0.27 <= (max(arrived) + 1) * dt <= 0.31
    fraction = path / target
    assert np.allclose(fraction[:, 1], fraction[:, 0], atol=0.02)  # a straight joint-space line
    assert np.allclose(fraction[:, 2], fraction[:, 0], atol=0.02)


def test_rate_limiter_accelerates_and_brakes_within_the_acceleration_limit():
    a, dt = 2.0, 0.01
    path, speed = _move(np.array([0.04, 0.0, -0.04]), [0.6, 0.6, 0.6], a, dt, 60)
    q, v = list(path[:, 0]), list(speed[:, 0])
    assert v[0] == pytest.approx(a * dt)  # first step: one period of acceleration
    arrival = v.index(0.0)
    dv = np.abs(np.diff([0.0] + v[:arrival]))
    # Every period changes the speed by at most a dt, but the last, which lands on the
    # set-point (the remainder of a period's travel).
    assert np.all(dv[:-1] <= a * dt + 1e-12) and dv[-1] <= 1.5 * a * dt
    assert abs(v[arrival - 1]) <= 2 * a * dt  # it arrives slowly, braking all the way
    assert max(v) < np.sqrt(a * 0.04) + a * dt  # triangular profile: peak sqrt(a d)
    assert q[-1] == pytest.approx(0.04) and v[-1] == 0.0
    # By symmetry the third joint mirrors the first.
    assert path[-1, 2] == pytest.approx(-0.04)


def test_motor_lags_its_reference_by_the_velocity_time_constant():
    """A constant velocity command through the lag: after a long time the motor runs at the
    commanded speed, tau behind the reference (a first-order lag's ramp error v tau)."""
    tau, dt, v = 0.04, 0.01, 0.1
    arm, context = _arm("velocity", limit=(1.0, 1.0, 1.0), tau=(tau, tau, 0.0), dt=dt)
    arm.get_input_port().FixValue(context, [v, v, v])
    first = _motor(arm, context)
    alpha = 1 - np.exp(-dt / tau)
    assert first[0] == pytest.approx(alpha * v * dt) and first[2] == pytest.approx(v * dt)
    for _ in range(199):
        state = _motor(arm, context)
    reference = 200 * v * dt
    assert state[3] == pytest.approx(v, rel=1e-6)
    # Discrete lag: the motor trails the reference by v dt (1 - alpha) / alpha ~ v tau.
    assert reference - state[0] == pytest.approx(v * dt * (1 - alpha) / alpha, rel=1e-6)
    assert reference - state[0] == pytest.approx(v * tau, rel=0.15)
    assert state[2] == pytest.approx(reference)  # tau = 0: no lag
    # The velocity interface reports the motor's position as its set-point.
    assert np.array_equal(arm.GetOutputPort("joint_setpoint").Eval(context), state[:3])


def test_velocity_interface_integrates_and_clips_to_the_limits():
    arm, context = _arm("velocity", limit=(0.5, 0.5, 1.0), q0=(1.0, 2.0, 3.0))
    arm.get_input_port().FixValue(context, [0.2, -0.9, 1.0])
    assert np.allclose(_motor(arm, context), [1.002, 1.995, 3.01, 0.2, -0.5, 1.0])


def test_encoder_rounds_to_resolution():
    assert np.allclose(quantize([0.12345, -0.0004, 2.0006], 0.001), [0.123, -0.0, 2.001])
    assert np.array_equal(quantize([0.12345], 0.0), [0.12345])


def test_encoder_rounds_each_joint_to_its_own_resolution():
    # Kinova's KA-75+ (3,686,400 counts per turn) and KA-58 (2,534,400).
    r = [2 * np.pi / 3686400, 2 * np.pi / 3686400, 2 * np.pi / 2534400]
    q = quantize([0.1, 0.1, 0.1], r)
    assert np.all(np.abs(q - 0.1) <= np.asarray(r) / 2 + 1e-15)
    assert np.allclose(q / r, np.rint(q / r), atol=1e-6)
    assert q[0] != q[2]  # a different grid on the wrist


def test_a_velocity_command_under_the_deadband_does_not_move_the_joint():
    assert velocity_deadband([0.004, -0.006, 0.0], 0.005) == [0.0, -0.006, 0.0]
    arm, context = _arm("velocity", velocity_deadband=0.005)
    arm.get_input_port().FixValue(context, [0.004, -0.006, 0.05])
    for _ in range(10):
        motor = _motor(arm, context)
    assert motor[0] == 0.0  # under the deadband: no motion at all
    assert motor[1] == pytest.approx(-0.0006) and motor[2] == pytest.approx(0.005)


def test_streamed_arrivals_at_exactly_100_hz_slower_and_faster():
    assert [streamed_arrivals(k, 100.0, 0.01) for k in range(5)] == [1, 1, 1, 1, 1]
    assert sum(streamed_arrivals(k, 50.0, 0.01) for k in range(100)) == 50
    assert [streamed_arrivals(k, 50.0, 0.01) for k in range(4)] == [1, 0, 1, 0]
    assert sum(streamed_arrivals(k, 110.0, 0.01) for k in range(100)) == 109
    assert max(streamed_arrivals(k, 110.0, 0.01) for k in range(100)) == 2


def test_velocity_commands_streamed_slower_than_100_hz_do_not_reach_the_requested_velocity():
    # kinova-ros README: "For a frequency lower than 100Hz, the robot will not able to
    # achieve the requested velocity": at 50 Hz every other cycle finds the buffer empty
    # and the joint stands still for that cycle, half the requested motion.
    arm, context = _arm("velocity", rate=50.0)
    arm.get_input_port().FixValue(context, [0.1, 0.0, 0.0])
    for _ in range(100):
        motor = _motor(arm, context)
        context.SetTime(context.get_time() + 0.01)
    assert motor[0] == pytest.approx(0.05)  # 1 s at 0.1 rad/s requested: 0.05 rad
    full, full_context = _arm("velocity", rate=100.0)
    full.get_input_port().FixValue(full_context, [0.1, 0.0, 0.0])
    for _ in range(100):
        motor = _motor(full, full_context)
    assert motor[0] == pytest.approx(0.1)


def test_velocity_commands_streamed_faster_fill_the_buffer_and_the_arm_keeps_moving():
    # "Any higher frequency ... fills up a buffer (size of 2000) and the robot may continue
    # to move a bit even [after it] stops receiving velocity": 1 s at 200 Hz queues 100
    # extra commands, which the arm executes for 1 s after the stream turns to 0.
    arm, context = _arm("velocity", rate=200.0)
    port = arm.get_input_port()
    port.FixValue(context, [0.1, 0.0, 0.0])
    for _ in range(100):
        _motor(arm, context)
        context.SetTime(context.get_time() + 0.01)
    moved_while_commanded = _motor(arm, context)[0]
    port.FixValue(context, [0.0, 0.0, 0.0])
    for _ in range(150):
        context.SetTime(context.get_time() + 0.01)
        motor = _motor(arm, context)
    assert moved_while_commanded == pytest.approx(0.101, abs=1e-9)
    assert motor[0] == pytest.approx(0.2, abs=0.002)  # kept moving after the stop
    # A buffer of 10 caps the backlog: 10 cycles of extra motion, the rest dropped.
    small, small_context = _arm("velocity", rate=200.0, buffer=10)
    small.get_input_port().FixValue(small_context, [0.1, 0.0, 0.0])
    for _ in range(100):
        _motor(small, small_context)
        small_context.SetTime(small_context.get_time() + 0.01)
    small.get_input_port().FixValue(small_context, [0.0, 0.0, 0.0])
    for _ in range(150):
        small_context.SetTime(small_context.get_time() + 0.01)
        motor = _motor(small, small_context)
    assert motor[0] == pytest.approx(0.1 + 0.01, abs=0.002)


def test_a_missing_position_command_holds_the_set_point_and_faster_goals_do_not_queue():
    # At 50 Hz the arm's cycles without a new command keep the set-point they hold.
    arm, context = _arm("position", rate=50.0)
    arm.get_input_port().FixValue(context, [0.02, 0.0, 0.0])
    _update(arm, context)  # cycle 0: the command arrives
    assert arm.GetOutputPort("joint_setpoint").Eval(context)[0] == pytest.approx(0.02)
    context.SetTime(0.01)
    arm.get_input_port().FixValue(context, [0.05, 0.0, 0.0])
    _update(arm, context)  # cycle 1: nothing arrives
    assert arm.GetOutputPort("joint_setpoint").Eval(context)[0] == pytest.approx(0.02)
    context.SetTime(0.02)
    _update(arm, context)  # cycle 2: the next command
    assert arm.GetOutputPort("joint_setpoint").Eval(context)[0] == pytest.approx(0.05)
    # At 200 Hz two goals arrive each cycle: the arm takes the latest, nothing queues.
    fast, fast_context = _arm("position", rate=200.0)
    for k, goal in enumerate([0.02, 0.03, 0.0]):
        fast_context.SetTime(0.01 * k)
        fast.get_input_port().FixValue(fast_context, [goal, 0.0, 0.0])
        _update(fast, fast_context)
        assert fast.GetOutputPort("joint_setpoint").Eval(fast_context)[0] == pytest.approx(goal)


def test_calibration_error_is_within_the_accuracy_at_full_scale_95_percent_of_sensors():
    accuracy, full_scale = [0.01, 0.0125, 0.015], [290.0, 145.0, 5.0]
    errors = []
    for seed in range(4000):
        E = calibration_error_matrix(accuracy, full_scale, seed)
        errors.append(E @ (np.array(full_scale) * np.sign(np.sin(seed + np.arange(3)))))
    within = np.mean(np.abs(np.array(errors)) <= np.multiply(accuracy, full_scale), axis=0)
    assert np.allclose(within, 0.95, atol=0.015)
    assert np.array_equal(calibration_error_matrix(accuracy, full_scale, 7),
                          calibration_error_matrix(accuracy, full_scale, 7))
    assert np.array_equal(calibration_error_matrix([0, 0, 0], full_scale, 7), np.zeros((3, 3)))


# The tool-contact frame T sits 0.06 m along the joint frame's x axis, with T's z along Jc's x
# (the same layout as the arm model).
X_JcT = RigidTransform(RotationMatrix.MakeYRotation(np.pi / 2), [0.06, 0, 0])
X_BT = RigidTransform(RotationMatrix.MakeYRotation(np.pi / 2), [0.06, 0, 0])
X_REST = RigidTransform(RotationMatrix.MakeYRotation(np.pi / 2), [0.3, 0, 0.7])


def _sensor(tare_time=-1.0, encoder_resolution=0.0, encoder_period=0.01, calibration_error=None):
    sensor = StationSensors(np.zeros(3), encoder_resolution, encoder_period, 0, X_JcT,
                            [1 / 16, 1 / 16, 1 / 752], 0.01, tare_time,
                            calibration_error=calibration_error)
    context = sensor.CreateDefaultContext()
    sensor.GetInputPort("joint_state").FixValue(context, np.zeros(6))
    sensor.GetInputPort("noise").FixValue(context, [0.0, 0.0, 0.0])
    sensor.GetInputPort("reaction_forces").FixValue(context, [SpatialForce.Zero()])
    return sensor, context


def test_encoders_sample_the_joint_state_and_round_to_resolution():
    sensor, context = _sensor(encoder_resolution=0.001)
    sensor.GetInputPort("joint_state").FixValue(context, [0.12345, -0.0004, 2.0006, 9, 9, 9])
    assert np.array_equal(sensor.GetOutputPort("joint_position_measured").Eval(context), [0, 0, 0])
    _update(sensor, context)
    assert np.allclose(sensor.GetOutputPort("joint_position_measured").Eval(context),
                       [0.123, -0.0, 2.001])


def test_encoders_and_the_ft_sensor_at_their_own_periods():
    """Encoders every 20 ms, F/T every 10 ms: at t = 15 ms the F/T has sampled a change that
    the encoders have not."""
    sensor, context = _sensor(encoder_period=0.02)
    assert sensor.GetUniquePeriodicDiscreteUpdateAttribute() is None  # two events
    simulator = Simulator(sensor, context)
    simulator.AdvanceTo(0.005)  # the t = 0 sample of both
    sensor.GetInputPort("joint_state").FixValue(context, [0.5, 0, 0, 0, 0, 0])
    sensor.GetInputPort("reaction_forces").FixValue(
        context, [SpatialForce(tau=[0, 0, 0], f=[3.0, 0, 0])])
    simulator.AdvanceTo(0.015)
    assert np.allclose(sensor.GetOutputPort("wrench_true").Eval(context), [3.0, 0, 0])
    assert np.allclose(sensor.GetOutputPort("joint_position_measured").Eval(context), 0.0)
    simulator.AdvanceTo(0.025)
    assert np.allclose(sensor.GetOutputPort("joint_position_measured").Eval(context), [0.5, 0, 0])


def test_the_wrench_map_equals_drakes_spatial_force_shift_and_rotation():
    F = SpatialForce(tau=[0.3, -0.2, 0.1], f=[10.0, 1.0, -2.0])
    F_T = F.Shift(X_JcT.translation()).Rotate(X_JcT.rotation().inverse())
    expected = [F_T.translational()[2], F_T.translational()[0], F_T.rotational()[1]]
    assert np.allclose(contact_wrench_map(X_JcT) @ F.get_coeffs(), expected)


def test_sensor_shifts_reaction_to_the_tool_tip_frame():
    sensor, context = _sensor()
    # Parent pushes the tool along Jc +x (the tool axis) with 10 N and along Jc -z with 2 N.
    F = SpatialForce(tau=[0, 0, 0], f=[10.0, 0, -2.0])
    sensor.GetInputPort("reaction_forces").FixValue(context, [F])
    _update(sensor, context)
    # In T: z_T = x_Jc so F_z = 10; x_T = -z_Jc so F_x = +2.  Moment about T of a force
    # applied at Jc: (p_Jc - p_T) x f = (-0.06, 0, 0) x (10, 0, -2) = (0, -0.12, 0) in Jc;
    # y_T = y_Jc, so T_y = -0.12 N m.
    assert np.allclose(sensor.GetOutputPort("wrench_true").Eval(context), [10.0, 2.0, -0.12])
    sensor.GetInputPort("noise").FixValue(context, [1.0, -1.0, 2.0])
    _update(sensor, context)
    # White noise at the resolution, whatever the load.
    assert np.allclose(sensor.GetOutputPort("wrench_measured").Eval(context),
                       [10.0 + 1 / 16, 2.0 - 1 / 16, -0.12 + 2 / 752])


def test_sensor_applies_its_calibration_error_to_the_reading_not_to_the_truth():
    E = np.array([[0.01, 0.0, 0.0], [0.002, 0.0, 0.0], [0.0, 0.0, -0.02]])
    sensor, context = _sensor(calibration_error=E)
    sensor.GetInputPort("reaction_forces").FixValue(
        context, [SpatialForce(tau=[0, 0, 0], f=[10.0, 0, -2.0])])
    _update(sensor, context)
    w = np.array([10.0, 2.0, -0.12])
    assert np.allclose(sensor.GetOutputPort("wrench_true").Eval(context), w)
    assert np.allclose(sensor.GetOutputPort("wrench_measured").Eval(context), w + E @ w)


def test_sensor_tares_on_its_noisy_reading_and_keeps_the_offset():
    sensor, context = _sensor(tare_time=0.1)
    port = sensor.GetInputPort("reaction_forces")
    noise = sensor.GetInputPort("noise")
    port.FixValue(context, [SpatialForce(tau=[0, 0, 0], f=[0.4, 0, 0])])  # tool weight, say
    noise.FixValue(context, [1.0, 0.0, 0.0])  # the tare's sample is one sigma high on F_z
    _update(sensor, context)
    assert np.allclose(sensor.GetOutputPort("wrench_true").Eval(context), 0.0)
    assert np.allclose(sensor.GetOutputPort("wrench_measured").Eval(context), 0.0)
    context.SetTime(0.2)
    port.FixValue(context, [SpatialForce(tau=[0, 0, 0], f=[5.4, 0, 0])])
    noise.FixValue(context, [0.0, 0.0, 0.0])
    _update(sensor, context)
    assert np.allclose(sensor.GetOutputPort("wrench_true").Eval(context), [5.0, 0, 0])
    # The tare's noise stays in every later reading: 5 N read as 5 - 1/16 N.
    assert np.allclose(sensor.GetOutputPort("wrench_measured").Eval(context), [5.0 - 1 / 16, 0, 0])


def test_observer_reports_tool_pose_and_guide_displacement():
    observer = StationObserver(0, X_BT, 1, RigidTransform(), X_REST)
    context = observer.CreateDefaultContext()
    X_WB_guide = RigidTransform(RotationMatrix.MakeYRotation(np.pi / 2 + 0.1), [0.31, 0, 0.699])
    observer.get_input_port().FixValue(context, [RigidTransform([0.2, 0, 0.7]), X_WB_guide])
    assert np.allclose(observer.GetOutputPort("tool_pose").Eval(context), [0.26, 0.7, 0.0])
    assert np.allclose(observer.GetOutputPort("beam_deflection").Eval(context),
                       [0.01, -0.001, 0.1])
