"""Each station device LeafSystem built alone, inputs fixed, numbers worked out by hand."""

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.math import SpatialForce

from pydrake.systems.primitives import DiscreteTimeDelay

from drake_clamp.station.devices import (CommandDelay, ForceTorqueSensor, JointEncoder,
                                         JointRateLimiter, JointVelocityIntegrator,
                                         MinimumMoveDeadband, StationObserver, wrench_noise_std)


def _update(system, context):
    state = system.EvalUniquePeriodicDiscreteUpdate(context)
    context.SetDiscreteState(0, state.get_vector(0).get_value())
    return state.get_vector(0).get_value().copy()


def test_deadband_ignores_moves_below_minimum_and_takes_larger_ones():
    deadband = MinimumMoveDeadband(0.005, 0.01, [0.1, 0.2, 0.3])
    context = deadband.CreateDefaultContext()
    deadband.get_input_port().FixValue(context, [0.104, 0.2 - 0.0049, 0.3 + 0.005])
    held = _update(deadband, context)
    assert np.allclose(held, [0.1, 0.2, 0.305])  # only the third joint moved
    deadband.get_input_port().FixValue(context, [0.1051, 0.2, 0.305])
    assert np.allclose(_update(deadband, context), [0.1051, 0.2, 0.305])
    assert np.allclose(deadband.get_output_port().Eval(context), [0.1051, 0.2, 0.305])


def test_command_delay_starts_holding_its_initial_value_and_matches_drakes_delay():
    """latency_steps samples: the output is the input of latency_steps updates before, and
    before that the construction-time hold value (Drake's delay of latency_steps - 1 steps
    would start from zeros)."""
    hold = np.array([0.1, 0.2, 0.3])
    delay = CommandDelay(0.01, 3, hold)
    drake_delay = DiscreteTimeDelay(0.01, 2, 3)
    context, drake_context = delay.CreateDefaultContext(), drake_delay.CreateDefaultContext()
    drake_context.SetDiscreteState(0, np.tile(hold, 3))
    outputs = []
    for k in range(6):
        command = hold + k + 1.0
        for system, c in ((delay, context), (drake_delay, drake_context)):
            system.get_input_port().FixValue(c, command)
        assert np.array_equal(delay.get_output_port().Eval(context),
                              drake_delay.get_output_port().Eval(drake_context))
        outputs.append(delay.get_output_port().Eval(context).copy())
        _update(delay, context)
        _update(drake_delay, drake_context)
    assert np.array_equal(outputs[:3], [hold] * 3)
    assert np.array_equal(outputs[3], hold + 1.0)  # the first command, 3 updates later
    with pytest.raises(ValueError, match="latency_steps"):
        CommandDelay(0.01, 0, hold)


def _motor_update(system, context):
    """One period of a servo (reference, then motor state); returns [q_motor, v_motor]."""
    state = system.EvalUniquePeriodicDiscreteUpdate(context)
    for group in range(2):
        context.SetDiscreteState(group, state.get_vector(group).get_value())
    return state.get_vector(1).get_value().copy()


def test_rate_limiter_moves_at_most_velocity_times_period():
    # acceleration: no limit; no lag.  Synchronized: every joint takes the slowest's time.
    limiter = JointRateLimiter([0.5, 1.0, 2.0], 1e9, [0, 0, 0], 0.01, np.zeros(3))
    context = limiter.CreateDefaultContext()
    limiter.get_input_port().FixValue(context, [1.0, 0.0, 0.0])
    state = _motor_update(limiter, context)
    # one joint moving: 0.5 * 0.01 = 0.005 (limited)
    assert np.allclose(state[:3], [0.005, 0.0, 0.0]) and np.allclose(state[3:], [0.5, 0, 0])
    state = _motor_update(limiter, context)
    assert np.allclose(state[:3], [0.010, 0.0, 0.0])


def test_synchronized_move_starts_and_stops_every_joint_together_on_a_line():
    a, dt = 2.0, 0.01
    limiter = JointRateLimiter([0.6, 0.6, 0.8], a, [0, 0, 0], dt, np.zeros(3))
    context = limiter.CreateDefaultContext()
    target = np.array([0.04, -0.01, 0.002])
    limiter.get_input_port().FixValue(context, target)
    path = np.array([_motor_update(limiter, context)[:3] for _ in range(60)])
    arrived = [int(np.argmax(np.isclose(path[:, j], target[j], atol=1e-12))) for j in range(3)]
    # The long joint alone: triangular, 2 sqrt(d / a) = 0.283 s; the others are slowed to it.
    assert max(arrived) - min(arrived) <= 2 and 0.27 <= (max(arrived) + 1) * dt <= 0.31
    fraction = path / target
    assert np.allclose(fraction[:, 1], fraction[:, 0], atol=0.02)  # a straight joint-space line
    assert np.allclose(fraction[:, 2], fraction[:, 0], atol=0.02)


def test_rate_limiter_accelerates_and_brakes_within_the_acceleration_limit():
    a, dt = 2.0, 0.01
    limiter = JointRateLimiter([0.6, 0.6, 0.6], a, [0, 0, 0], dt, np.zeros(3))
    context = limiter.CreateDefaultContext()
    limiter.get_input_port().FixValue(context, [0.04, 0.0, -0.04])
    q, v = [], []
    for _ in range(60):
        state = _motor_update(limiter, context)
        q.append(state[0])
        v.append(state[3])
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
    assert state[2] == pytest.approx(-0.04)


def test_motor_lags_its_reference_by_the_velocity_time_constant():
    """A constant velocity command through the lag: after a long time the motor runs at the
    commanded speed, tau behind the reference (a first-order lag's ramp error v tau)."""
    tau, dt, v = 0.04, 0.01, 0.1
    servo = JointVelocityIntegrator([1.0, 1.0, 1.0], [tau, tau, 0.0], dt, np.zeros(3))
    context = servo.CreateDefaultContext()
    servo.get_input_port().FixValue(context, [v, v, v])
    first = _motor_update(servo, context)
    alpha = 1 - np.exp(-dt / tau)
    assert first[0] == pytest.approx(alpha * v * dt) and first[2] == pytest.approx(v * dt)
    for _ in range(199):
        state = _motor_update(servo, context)
    reference = 200 * v * dt
    assert state[3] == pytest.approx(v, rel=1e-6)
    # Discrete lag: the motor trails the reference by v dt (1 - alpha) / alpha ~ v tau.
    assert reference - state[0] == pytest.approx(v * dt * (1 - alpha) / alpha, rel=1e-6)
    assert reference - state[0] == pytest.approx(v * tau, rel=0.15)
    assert state[2] == pytest.approx(reference)  # tau = 0: no lag


def test_encoder_samples_and_rounds_to_resolution():
    encoder = JointEncoder(0.001, 0.01, np.zeros(3))
    context = encoder.CreateDefaultContext()
    encoder.get_input_port().FixValue(context, [0.12345, -0.0004, 2.0006, 9, 9, 9])
    assert np.allclose(_update(encoder, context), [0.123, -0.0, 2.001])


def test_noise_std_by_hand():
    std = wrench_noise_std([0.0100, 0.0125, 0.0150], [1 / 16, 1 / 16, 1 / 752], [10.0, 0.0, -0.2])
    assert std[0] == pytest.approx(np.hypot(0.1 / 1.96, (1 / 16) / np.sqrt(12)))
    assert std[1] == pytest.approx((1 / 16) / np.sqrt(12))
    assert std[2] == pytest.approx(np.hypot(0.003 / 1.96, (1 / 752) / np.sqrt(12)))


def _sensor(tare_time=-1.0):
    # The tool-contact frame T sits 0.06 m along the joint frame's x axis, with T's z along
    # Jc's x (the same layout as the arm model).
    X_JcT = RigidTransform(RotationMatrix.MakeYRotation(np.pi / 2), [0.06, 0, 0])
    sensor = ForceTorqueSensor(0, X_JcT, [0.01, 0.0125, 0.015], [1 / 16, 1 / 16, 1 / 752],
                               0.01, tare_time)
    context = sensor.CreateDefaultContext()
    return sensor, context


def test_sensor_shifts_reaction_to_the_tool_tip_frame():
    sensor, context = _sensor()
    # Parent pushes the tool along Jc +x (the tool axis) with 10 N and along Jc -z with 2 N.
    F = SpatialForce(tau=[0, 0, 0], f=[10.0, 0, -2.0])
    sensor.GetInputPort("reaction_forces").FixValue(context, [F])
    sensor.GetInputPort("noise").FixValue(context, [0.0, 0.0, 0.0])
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
    sensor.GetInputPort("noise").FixValue(context, [0.0, 0.0, 0.0])
    port.FixValue(context, [SpatialForce(tau=[0, 0, 0], f=[0.4, 0, 0])])  # tool weight, say
    _update(sensor, context)
    assert np.allclose(sensor.GetOutputPort("wrench_true").Eval(context), 0.0)
    context.SetTime(0.2)
    port.FixValue(context, [SpatialForce(tau=[0, 0, 0], f=[5.4, 0, 0])])
    _update(sensor, context)
    assert np.allclose(sensor.GetOutputPort("wrench_true").Eval(context), [5.0, 0, 0])


def test_observer_reports_tool_pose_and_guide_displacement():
    X_BT = RigidTransform(RotationMatrix.MakeYRotation(np.pi / 2), [0.06, 0, 0])
    X_rest = RigidTransform(RotationMatrix.MakeYRotation(np.pi / 2), [0.3, 0, 0.7])
    observer = StationObserver(0, X_BT, 1, RigidTransform(), X_rest)
    context = observer.CreateDefaultContext()
    X_WB_guide = RigidTransform(RotationMatrix.MakeYRotation(np.pi / 2 + 0.1), [0.31, 0, 0.699])
    observer.get_input_port().FixValue(context, [RigidTransform([0.2, 0, 0.7]), X_WB_guide])
    assert np.allclose(observer.GetOutputPort("tool_pose").Eval(context), [0.26, 0.7, 0.0])
    assert np.allclose(observer.GetOutputPort("beam_deflection").Eval(context),
                       [0.01, -0.001, 0.1])
