"""The stiffness-based clamp on the spatial station (systems/spatial_stiffness.py)."""

import numpy as np
import pytest

from drake_clamp.scenario import SpatialClampConfig, StationConfig, with_overrides
from drake_clamp.experiments.spatial_clamp import run_spatial_clamp
from drake_clamp.station import arm6
from drake_clamp.station.spatial_station import MakeSpatialStation
from drake_clamp.systems.spatial_stiffness import (SpatialStiffnessController, probe_amplitudes,
                                                   spatial_moves)
from drake_clamp.systems.velocity_stream import JointVelocityStream, stream_plan


def test_the_commanded_move_solves_dW_equals_K_dtheta():
    rng = np.random.default_rng(3)
    K = rng.normal(size=(6, 6)) * np.array([3e3, 3e3, 3e3, 100, 100, 1e3])[:, None]
    config = SpatialClampConfig(probes_per_joint=1, max_joint_step_rad=1.0, damping=1e-9)
    q0 = np.linspace(0.1, 0.6, 6)
    controller = SpatialStiffnessController(config, 0.01, q0)
    context = controller.CreateDefaultContext()
    w = np.array([1.0, -2.0, 4.0, 0.05, -0.03, 0.0])
    controller.GetInputPort("wrench_measured").FixValue(context, w)
    controller.GetInputPort("joint_position_measured").FixValue(context, q0)
    state = context.get_mutable_discrete_state()
    machine = controller.State(state.get_mutable_vector(0).get_mutable_value())
    machine.phase, machine.probes, machine.have_previous = 1, 12, 1  # probes done, settled
    state.get_mutable_vector(2).SetFromVector(K.ravel())
    state.get_mutable_vector(5).SetFromVector(np.r_[w, q0])
    controller._update(context, context.get_mutable_discrete_state())  # one periodic decision
    dtheta = controller.GetOutputPort("joint_position_command").Eval(context) - q0
    # within the thresholds: the target rises by 1 N from F_z; shear and torques go to 0, T_z free
    wanted = np.r_[-w[:2], 1.0, -w[3:5]]
    np.testing.assert_allclose(K[:5] @ dtheta, wanted, atol=1e-6)
    np.testing.assert_allclose(dtheta, spatial_moves(K[:5], wanted, np.array([7.5] * 3 + [0.15] * 2),
                                                     1e-9, 1.0, 0.0, K[5], w[5]), atol=1e-12)
    assert abs(K[5] @ dtheta + w[5]) < 1e-6  # the null direction took T_z to 0


def test_a_short_clamp_on_the_spatial_station_learns_the_statics_stiffness(spatial_clamp_3N):
    """With the arm's 0.005 rad minimum move on (the default), streamed as joint velocities:
    to 3 N within the thresholds at every settled point after the probes; the filter's K
    (regressed on the commands) is the seated statics' C^-1 J (``seated_compliance``) within
    20% (Frobenius, relative), and it was updated after every move."""
    station, r = spatial_clamp_3N
    assert station.arm.min_joint_move_rad == 0.005
    assert r.succeeded, r.failure_reason
    assert r.final_F_z_N >= 3.0
    f_x, f_y, t_x, t_y = r.max_abs_after_probes
    assert max(f_x, f_y) < 7.5 and max(t_x, t_y) < 0.15
    assert r.filter_updates == r.iterations > 0
    seated = MakeSpatialStation(station)
    plant_context = seated.plant.CreateDefaultContext()
    K_statics = np.linalg.solve(seated.seated_compliance(plant_context),
                                arm6.jacobian(seated.initial_joint_angles))
    error = np.linalg.norm(r.stiffness - K_statics) / np.linalg.norm(K_statics)
    assert error < 0.2, error


def test_the_regressor_is_checked():
    with pytest.raises(ValueError, match="regressor"):
        SpatialStiffnessController(SpatialClampConfig(regressor="link"), 0.01, np.zeros(6))


def test_moves_under_a_deadband_move_each_joint_by_at_least_its_smallest_move():
    """With the arm's deadband (a joint moves only for a change of at least min_move), every
    joint the move touches moves by at least that much, and the move makes the wanted dW no
    worse than holding still (the scaled residual)."""
    rng = np.random.default_rng(7)
    scale = np.array([7.5] * 3 + [0.15] * 2)
    for _ in range(20):
        K = rng.normal(size=(6, 6)) * np.array([3e3, 3e3, 3e3, 100, 100, 1e3])[:, None]
        wanted = rng.normal(size=5) * np.array([2.0, 2.0, 2.0, 0.05, 0.05])
        move = spatial_moves(K[:5], wanted, scale, 1e-3, 0.03, 0.005, K[5], 0.0, 5.0)
        touched = move != 0
        assert np.all(np.abs(move[touched]) >= 0.005)
        residual = np.linalg.norm((K[:5] @ move - wanted) / scale)
        assert residual <= np.linalg.norm(wanted / scale) + 1e-9


def test_a_small_deadband_moves_as_no_deadband_does_taking_T_z_to_zero():
    """A deadband far below the move's shares (the velocity stream's 0.05 mrad against
    shares of mrad) changes nothing: the move is the one without a deadband, whose null
    direction takes T_z (now 1.5 N m) back to zero, not one the T_z cap would refuse."""
    rng = np.random.default_rng(11)
    scale = np.array([7.5] * 3 + [0.15] * 2)
    K = rng.normal(size=(6, 6)) * np.array([3e3, 3e3, 3e3, 100, 100, 1e3])[:, None]
    wanted = np.array([0.5, -0.3, 3.0, 0.01, -0.02])
    free = spatial_moves(K[:5], wanted, scale, 1e-3, 0.03, 0.0, K[5], 1.5, 2.0)
    small = spatial_moves(K[:5], wanted, scale, 1e-3, 0.03, 1e-7, K[5], 1.5, 2.0)
    assert np.min(np.abs(free)) > 1e-7
    np.testing.assert_allclose(small, free, rtol=1e-9, atol=1e-15)
    assert abs(1.5 + K[5] @ small) < 1e-9


def test_later_probes_are_sized_to_half_the_thresholds_by_the_first_round():
    """A hand-made K0: joint 0 answers with 20 N of F_y per mrad (0.0004 rad: 8 N, over half
    of 7.5 N: kept at the first round's 0.0004), joint 1 with 0.1 N m of T_y per mrad
    (0.04 N m at 0.0004: half of 0.15 N m wants 0.00075 rad), joint 2 hardly at all (capped
    at 0.005 rad)."""
    K0 = np.zeros((6, 6))
    K0[1, 0], K0[4, 1], K0[2, 2] = 2e4, 100.0, 1.0
    for j in range(3, 6):
        K0[2, j] = 5e3  # F_z: 2 N at 0.0004, wants 0.0004 * 3.75 / 2 = 0.00075
    d0 = 0.0004
    dtheta = np.vstack([d0 * np.eye(6), -d0 * np.eye(6)])
    amplitudes = probe_amplitudes(dtheta @ K0.T, dtheta, d0, np.array([7.5] * 3 + [0.15] * 2),
                                  0.5, 0.005)
    np.testing.assert_allclose(amplitudes, [0.0004, 0.00075, 0.005, 0.00075, 0.00075, 0.00075])


def test_a_stream_plan_moves_every_joint_together_and_none_below_the_deadband():
    """Worked by hand: 0.01 rad at 0.5 rad/s and 2 rad/s^2 is a triangular move of
    2 sqrt(0.01 / 2) = 0.1414 s, 15 periods of 10 ms: 0.01 / 0.15 = 0.0667 rad/s.  With a
    deadband of 0.005 rad/s, 0.0001 rad (0.00067 rad/s over 15 periods) moves at
    0.0001 / 2 periods = 0.005 rad/s; 0.00003 rad is under one period at the deadband
    (0.00005 rad) and is held; -0.002 rad over 15 periods is -0.0133 rad/s."""
    velocity, periods = stream_plan([0.01, 0.0001, 0.00003, 0.0, -0.002], 0.5, 2.0, 0.01, 0.005)
    np.testing.assert_allclose(periods, [15, 2, 0, 0, 15])
    np.testing.assert_allclose(velocity, [0.01 / 0.15, 0.005, 0.0, 0.0, -0.002 / 0.15])
    velocity, _ = stream_plan([0.0006], 0.5, 2.0, 0.01, 0.02)  # 0.0006 / 0.03 s, in floats
    assert velocity[0] >= 0.02  # 0.019999999999999997 would be held by the arm's deadband
    velocity, periods = stream_plan([0.0001, 0.00003], 0.5, 2.0, 0.01)  # no deadband
    np.testing.assert_allclose(periods, [2, 2])  # 2 sqrt(0.0001 / 2) = 0.0141 s: two periods
    np.testing.assert_allclose(velocity, [0.005, 0.0015])


def test_the_stream_alone_integrates_to_each_new_target():
    """The system alone, its target fixed on a context and its update run by hand: the
    velocities it sends integrate to the target (the first move, then a second from where
    the first ended), within the limits, and then it sends zero."""
    q0 = np.linspace(0.1, 0.6, 6)
    limits = np.array([0.628, 0.628, 0.628, 0.838, 0.838, 0.838])
    stream = JointVelocityStream(q0, 0.01, limits, 2.0)
    context = stream.CreateDefaultContext()
    port = stream.GetInputPort("joint_position_command")
    sent = np.zeros(6)
    for target in (q0 + [0.03, -0.001, 0.0, 0.0004, 0.0, -0.02], q0 + 0.0005):
        port.FixValue(context, target)
        for _ in range(40):  # 0.4 s: longer than either move (0.245 s, 0.032 s)
            state = context.get_mutable_discrete_state()
            stream._update(context, state)  # one period
            v = stream.GetOutputPort("joint_velocity_command").Eval(context)
            assert np.all(np.abs(v) <= limits + 1e-12)
            sent += v * 0.01
        np.testing.assert_allclose(q0 + sent, target, atol=1e-12)
        np.testing.assert_allclose(stream.streamed(context), target, atol=1e-12)
        assert not np.any(v)  # arrived: zero velocity
