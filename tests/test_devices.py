"""The station's device models by hand, and its two device LeafSystems (ArmInterface,
StationSensors) built alone with their inputs fixed on a context."""

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.math import SpatialForce

from pydrake.systems.analysis import Simulator
from pydrake.systems.primitives import DiscreteTimeDelay

from drake_clamp.station.devices import (ArmInterface, StationObserver, StationSensors,
                                         contact_wrench_map,
                                         deadband_step, quantize, rate_limit_step,
                                         wrench_noise_std)


def _update(system, context):
    """One periodic update of ``system``, written back into ``context``."""
    context.SetDiscreteState(system.EvalUniquePeriodicDiscreteUpdate(context))


def _arm(interface="position", latency_steps=0, min_move=0.0, limit=(1e9, 1e9, 1e9),
         accel=1e9, tau=(0.0, 0.0, 0.0), q0=(0.0, 0.0, 0.0), dt=0.01):
    arm = ArmInterface(interface, np.asarray(q0, dtype=float), dt, latency_steps, limit, tau,
                       min_move, accel)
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


def test_noise_std_by_hand():
    std = wrench_noise_std([0.0100, 0.0125, 0.0150], [1 / 16, 1 / 16, 1 / 752], [10.0, 0.0, -0.2])
    assert std[0] == pytest.approx(np.hypot(0.1 / 1.96, (1 / 16) / np.sqrt(12)))
    assert std[1] == pytest.approx((1 / 16) / np.sqrt(12))
    assert std[2] == pytest.approx(np.hypot(0.003 / 1.96, (1 / 752) / np.sqrt(12)))


# The tool-contact frame T sits 0.06 m along the joint frame's x axis, with T's z along Jc's x
# (the same layout as the arm model).
X_JcT = RigidTransform(RotationMatrix.MakeYRotation(np.pi / 2), [0.06, 0, 0])
X_BT = RigidTransform(RotationMatrix.MakeYRotation(np.pi / 2), [0.06, 0, 0])
X_REST = RigidTransform(RotationMatrix.MakeYRotation(np.pi / 2), [0.3, 0, 0.7])


def _sensor(tare_time=-1.0, encoder_resolution=0.0, encoder_period=0.01):
    sensor = StationSensors(np.zeros(3), encoder_resolution, encoder_period, 0, X_JcT,
                            [0.01, 0.0125, 0.015], [1 / 16, 1 / 16, 1 / 752], 0.01, tare_time)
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
    std = wrench_noise_std([0.01, 0.0125, 0.015], [1 / 16, 1 / 16, 1 / 752], [10.0, 2.0, -0.12])
    assert np.allclose(sensor.GetOutputPort("wrench_measured").Eval(context),
                       [10.0 + std[0], 2.0 - std[1], -0.12 + 2 * std[2]])


def test_sensor_tares_before_tare_time_and_keeps_the_offset():
    sensor, context = _sensor(tare_time=0.1)
    port = sensor.GetInputPort("reaction_forces")
    port.FixValue(context, [SpatialForce(tau=[0, 0, 0], f=[0.4, 0, 0])])  # tool weight, say
    _update(sensor, context)
    assert np.allclose(sensor.GetOutputPort("wrench_true").Eval(context), 0.0)
    context.SetTime(0.2)
    port.FixValue(context, [SpatialForce(tau=[0, 0, 0], f=[5.4, 0, 0])])
    _update(sensor, context)
    assert np.allclose(sensor.GetOutputPort("wrench_true").Eval(context), [5.0, 0, 0])


def test_observer_reports_tool_pose_and_guide_displacement():
    observer = StationObserver(0, X_BT, 1, RigidTransform(), X_REST)
    context = observer.CreateDefaultContext()
    X_WB_guide = RigidTransform(RotationMatrix.MakeYRotation(np.pi / 2 + 0.1), [0.31, 0, 0.699])
    observer.get_input_port().FixValue(context, [RigidTransform([0.2, 0, 0.7]), X_WB_guide])
    assert np.allclose(observer.GetOutputPort("tool_pose").Eval(context), [0.26, 0.7, 0.0])
    assert np.allclose(observer.GetOutputPort("beam_deflection").Eval(context),
                       [0.01, -0.001, 0.1])
