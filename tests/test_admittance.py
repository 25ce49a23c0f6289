"""The admittance baseline: the controller built alone and stepped by hand, its tuning rule,
its scenario section, the contact-stiffness probe, and one short closed-loop run."""

import numpy as np
import pytest

from drake_clamp.experiments.runner import run_station
from drake_clamp.learning.profile import SigmoidForceProfile
from drake_clamp.scenario import AdmittanceConfig, Scenario, ScenarioError, load_scenario, validate
from drake_clamp.station.arm import ArmKinematics
from drake_clamp.systems.admittance import (AdmittanceController, AdmittanceGains,
                                            ForceReferenceSource, add_admittance,
                                            admittance_gains, saturation_scale)

Q0 = np.array([-2.313, 1.870, 0.443])
LIMITS = np.array([0.628, 0.628, 0.838])
H = 0.01
# Hand-picked gains (kg, kg, kg m^2; N s/m, N s/m, N m s/rad), no springs.
HAND = AdmittanceGains(mass=(2.0, 4.0, 0.5), damping=(4.0, 8.0, 1.0), spring=(0.0, 0.0, 0.0),
                       stiffness=(1.0, 1.0, 1.0), bandwidth_rad_per_s=1.0)


@pytest.fixture(scope="module")
def kinematics():
    return ArmKinematics()


def _controller(kinematics, gains=HAND, feedforward=False, start_s=0.0):
    config = AdmittanceConfig(start_s=start_s)
    controller = AdmittanceController(kinematics, config, gains, LIMITS, H, feedforward=feedforward)
    context = controller.CreateDefaultContext()
    controller.GetInputPort("joint_position_measured").FixValue(context, Q0)
    if feedforward:
        controller.GetInputPort("joint_velocity_feedforward").FixValue(context, np.zeros(3))
    return controller, context


def _step(controller, context, error, t=None):
    if t is not None:
        context.SetTime(t)
    controller.GetInputPort("wrench_error").FixValue(context, error)
    context.SetDiscreteState(controller.EvalUniquePeriodicDiscreteUpdate(context))
    return controller.GetOutputPort("joint_velocity_command").Eval(context)


def _tool_twist(kinematics, command):
    return kinematics.jacobian(Q0) @ command  # [v_z, v_x, omega_y], tool frame


# ---- the controller alone -------------------------------------------------------------------
def test_the_default_context_is_at_rest(kinematics):
    controller, context = _controller(kinematics)
    assert np.array_equal(controller.GetOutputPort("joint_velocity_command").Eval(context), np.zeros(3))
    s = controller.state(context)
    assert (s.v_z, s.v_x, s.omega_y, s.z, s.x, s.theta_y, s.scale) == (0, 0, 0, 0, 0, 0, 1)
    assert not controller.HasInputPort("joint_velocity_feedforward")
    # The output is read from state: no direct feedthrough from any input.
    assert not controller.HasAnyDirectFeedthrough()


def test_one_and_two_updates_match_the_backward_euler_closed_form(kinematics):
    """(M + h D) v+ = M v - h e, with e held: from rest v_n = -(e / D) (1 - r^n),
    r = M / (M + h D).  By hand for the first step: v_z = -0.01 * 1 / (2 + 0.04)."""
    controller, context = _controller(kinematics)
    e = np.array([1.0, -2.0, 0.1])
    command = _step(controller, context, e)
    assert np.allclose(controller.twist(context), [-0.01 / 2.04, 0.02 / 4.08, -0.001 / 0.51], rtol=1e-12)
    assert np.allclose(command, np.linalg.solve(kinematics.jacobian(Q0), controller.twist(context)))
    _step(controller, context, e)
    M, D = np.array(HAND.mass), np.array(HAND.damping)
    r = M / (M + H * D)
    assert np.allclose(controller.twist(context), -(e / D) * (1 - r**2), rtol=1e-12)
    s = controller.state(context)
    # x integrates the commanded twist: x_2 = h (v_1 + v_2).
    v1 = -(e / D) * (1 - r)
    assert np.allclose([s.z, s.x, s.theta_y], H * (v1 + controller.twist(context)), rtol=1e-12)


def test_a_spring_axis_is_implicit_in_x_as_well(kinematics):
    """(M + h D + h^2 K) v+ = M v - h (e + K x): M = 1, D = 2, K = 100, e = 1 from rest gives
    v_z = -0.01 / (1 + 0.02 + 0.01) and x = h v_z."""
    gains = AdmittanceGains((1.0, 1.0, 1.0), (2.0, 2.0, 2.0), (100.0, 0.0, 0.0),
                            (1.0, 1.0, 1.0), 1.0)
    controller, context = _controller(kinematics, gains)
    _step(controller, context, [1.0, 0.0, 0.0])
    s = controller.state(context)
    assert s.v_z == pytest.approx(-0.01 / 1.03, rel=1e-12)
    assert s.z == pytest.approx(H * s.v_z, rel=1e-12)
    # Held error: v_z settles to 0 and the spring to K x = -e (the axis yields).
    for _ in range(2000):
        _step(controller, context, [1.0, 0.0, 0.0])
    s = controller.state(context)
    assert s.v_z == pytest.approx(0.0, abs=1e-9) and s.z == pytest.approx(-0.01, rel=1e-6)


@pytest.mark.parametrize("error, axis, sign", [
    ([-1.0, 0.0, 0.0], 0, +1),   # F_z below F_d: forward along +z (the heuristic's +dz)
    ([+1.0, 0.0, 0.0], 0, -1),   # F_z above F_d: back off
    ([0.0, +1.0, 0.0], 1, -1),   # F_x > 0: move -x (dx = -sign(F_x) mu)
    ([0.0, -1.0, 0.0], 1, +1),
    ([0.0, 0.0, +0.1], 2, -1),   # T_y > 0: rotate -theta_y (dtheta_y = -sign(T_y) eps)
    ([0.0, 0.0, -0.1], 2, +1),
])
def test_each_axis_moves_against_its_error_and_only_along_itself(kinematics, error, axis, sign):
    gains = admittance_gains(AdmittanceConfig(), [700.0, 3700.0, 35.0])
    controller, context = _controller(kinematics, gains)
    twist = _tool_twist(kinematics, _step(controller, context, error))
    assert np.sign(twist[axis]) == sign
    others = [k for k in range(3) if k != axis]
    assert np.allclose(twist[others], 0.0, atol=1e-12 * abs(twist[axis]))


def test_saturation_keeps_the_direction_respects_every_limit_and_does_not_wind_up(kinematics):
    controller, context = _controller(kinematics)
    e = np.array([-50.0, 20.0, -3.0])
    command = _step(controller, context, e)
    M, D = np.array(HAND.mass), np.array(HAND.damping)
    free = np.linalg.solve(kinematics.jacobian(Q0), -H * e / (M + H * D))  # unsaturated
    assert np.all(np.abs(command) <= LIMITS * (1 + 1e-12))
    assert np.isclose(np.max(np.abs(command) / LIMITS), 1.0)  # one limit is reached
    scale = controller.state(context).scale
    assert 0 < scale < 1 and np.allclose(command, scale * free, rtol=1e-12)  # same direction
    # Anti-windup: the stored twist is the one commanded; holding the error, it stays at
    # what the limits allow instead of growing towards -e / D.
    assert np.allclose(controller.twist(context), _tool_twist(kinematics, command), rtol=1e-9)
    for _ in range(300):
        command = _step(controller, context, e)
    assert np.all(np.abs(command) <= LIMITS * (1 + 1e-12))
    assert np.allclose(controller.twist(context), _tool_twist(kinematics, command), rtol=1e-9)
    assert np.linalg.norm(controller.twist(context)) < np.linalg.norm(e / D)
    # Released, it stops at once: no stored excess to unwind.
    twist_before = controller.twist(context)
    _step(controller, context, np.zeros(3))
    assert np.all(np.abs(controller.twist(context)) <= np.abs(twist_before))


def test_saturation_scale():
    assert saturation_scale([0.1, -0.2, 0.3], LIMITS) == 1.0
    assert saturation_scale([1.256, 0.0, 0.0], LIMITS) == pytest.approx(0.5)
    assert saturation_scale([0.0, -1.256, 0.838 * 4], LIMITS) == pytest.approx(0.25)


def test_zero_before_start(kinematics):
    controller, context = _controller(kinematics, start_s=0.3)
    command = _step(controller, context, [-5.0, 2.0, 0.3], t=0.2)
    assert np.array_equal(command, np.zeros(3)) and np.allclose(controller.twist(context), 0.0)
    command = _step(controller, context, [-5.0, 2.0, 0.3], t=0.3)
    assert np.all(command != 0.0)


def test_before_start_only_the_feedforward_moves_the_arm(kinematics):
    """The connection move (a map's pose, or the nominal seat) rides on the feed-forward
    before the admittance starts: the command is the feed-forward alone, scaled into the
    limits, and the admittance's state stays at rest."""
    controller, context = _controller(kinematics, feedforward=True, start_s=1.3)
    ff = np.array([0.01, -0.02, 0.005])
    controller.GetInputPort("joint_velocity_feedforward").FixValue(context, ff)
    command = _step(controller, context, [-5.0, 2.0, 0.3], t=0.5)
    assert np.array_equal(command, ff) and np.allclose(controller.twist(context), 0.0)
    controller.GetInputPort("joint_velocity_feedforward").FixValue(context, 10 * LIMITS)
    command = _step(controller, context, [-5.0, 2.0, 0.3], t=0.6)
    assert np.allclose(command, LIMITS) and np.allclose(controller.twist(context), 0.0)


def test_feedforward_is_added_before_the_saturation(kinematics):
    controller, context = _controller(kinematics, feedforward=True)
    ff = np.array([0.1, -0.1, 0.05])
    controller.GetInputPort("joint_velocity_feedforward").FixValue(context, ff)
    assert np.allclose(_step(controller, context, np.zeros(3)), ff, rtol=1e-15)
    e = np.array([-1.0, 0.5, 0.0])
    command = _step(controller, context, e)
    assert np.allclose(command, ff + np.linalg.solve(kinematics.jacobian(Q0), controller.twist(context)))
    # A feed-forward over the limits is scaled with the correction, one factor for all.
    controller.GetInputPort("joint_velocity_feedforward").FixValue(context, 10 * LIMITS)
    command = _step(controller, context, np.zeros(3))
    assert np.isclose(np.max(np.abs(command) / LIMITS), 1.0)


# ---- the tuning rule and the reference -------------------------------------------------------
def test_gains_rule_by_hand():
    k = np.array([700.0, 3600.0, 35.0])
    gains = admittance_gains(AdmittanceConfig(bandwidth_rad_per_s=4.0), k)
    assert np.allclose(gains.mass, k / 16.0) and np.allclose(gains.damping, k / 2.0)
    assert gains.spring == (0.0, 0.0, 0.0) and gains.bandwidth_rad_per_s == 4.0
    matrix = np.diag(k) + np.array([[0, -70, -137], [-70, 0, 18], [-137, 18, 0]])
    assert admittance_gains(AdmittanceConfig(bandwidth_rad_per_s=4.0), matrix) == gains
    # Critically damped: (M/k) s^2 + (D/k) s + 1 has a double root at -omega.
    roots = np.roots([gains.mass[0] / k[0], gains.damping[0] / k[0], 1.0])
    assert np.allclose(roots, -4.0, atol=1e-6)
    with pytest.raises(ValueError, match="positive"):
        admittance_gains(AdmittanceConfig(), [700.0, -1.0, 35.0])


def test_force_reference_source():
    profile = SigmoidForceProfile(4.0, 3.0)
    source = ForceReferenceSource(profile, start_s=0.3)
    context = source.CreateDefaultContext()
    for t, f in ((0.0, 0.0), (0.3, 0.0), (1.8, 2.0), (3.3, 4.0), (9.0, 4.0)):
        context.SetTime(t)
        assert np.allclose(source.get_output_port().Eval(context), [f, 0.0, 0.0], atol=1e-12)


# ---- the scenario section --------------------------------------------------------------------
def test_admittance_section_defaults_and_checks(tmp_path):
    scenario = Scenario()
    validate(scenario)
    assert scenario.admittance.bandwidth_rad_per_s == 4.0
    assert scenario.admittance.spring_stiffness == [0.0, 0.0, 0.0]
    bad = Scenario()
    bad.admittance.start_s = 0.05
    with pytest.raises(ScenarioError, match="admittance.start_s"):
        validate(bad)
    bad = Scenario()
    bad.admittance.spring_stiffness = [0.0, 1.0]
    with pytest.raises(ScenarioError, match="admittance.spring_stiffness"):
        validate(bad)
    bad = Scenario()
    bad.admittance.bandwidth_rad_per_s = 0.0
    with pytest.raises(ScenarioError, match="admittance.bandwidth_rad_per_s"):
        validate(bad)
    path = tmp_path / "admittance.yaml"
    path.write_text("admittance:\n  bandwidth_rad_per_s: 3.0\n  spring_stiffness: [10, 0, 0]\n")
    loaded = load_scenario(path)
    assert loaded.admittance.bandwidth_rad_per_s == 3.0
    assert loaded.admittance.spring_stiffness == [10.0, 0.0, 0.0]
    path.write_text("admittance:\n  bandwith_rad_per_s: 3.0\n")
    with pytest.raises(ScenarioError, match="did you mean bandwidth_rad_per_s"):
        load_scenario(path)


# ---- the station: contact stiffness and a closed-loop run --------------------------------------
def test_contact_stiffness_matches_the_calibrated_springs_in_series(contact_stiffness):
    """Measured here (default scenario, X_w = 415 mm, sensor seed 0):
        K = [[ 701.7,  -72.1, -136.8],      rows F_z, F_x, T_y;
             [ -73.9, 3669.4,   18.5],      columns z (m), x (m), theta_y (rad)
             [-136.0,   18.4,   34.9]]
    Robot and beam are springs in series at the weld, so their compliances add:
    C = K^-1 = C_robot + C_beam.  The thesis's figures are compliances under a pure force
    (the other directions free), so they compare with 1 / C_kk, not with K_kk:
      1 / C_zz = 169.0 N/m   vs 1 / (1/5170 + 1/180)   = 174.0 N/m (thesis figures; 171.8
                              with the station's calibrated 5.178 and 0.1777 N/mm);
      1 / C_xx = 3660 N/m    vs 1 / (1/6300 + 1/10120) = 3883 N/m (3789 with the calibrated
                              6.291 and 9.530 N/mm: the mount's axial spring calibrates low).
    K_zz itself is 4x that: a z probe with theta_y held (the weld and the robot's wrist hold
    the guide's rotation) bends the beam as a cantilever with its tip rotation held:
    12 EI/L^3 = 4 x 3 EI/L^3 = 711 N/m with EI from the calibrated 3 EI/L^3 = 177.7 N/m,
    L = 0.384 m (the robot in series takes 1.3% off).  The same beam matrix gives
    K_thz ~ -6 EI/L^2 = -136.5 N (measured -136.0) and K_thth ~ 4 EI/L = 34.9 N m/rad
    (34.9): the robot barely matters in these, the beam sets them."""
    K = contact_stiffness
    C = np.linalg.inv(K)
    assert 1 / C[0, 0] == pytest.approx(1 / (1 / 5170 + 1 / 180), rel=0.05)
    assert 1 / C[1, 1] == pytest.approx(1 / (1 / 6300 + 1 / 10120), rel=0.08)
    ei = 177.7 * 0.384**3 / 3  # N m^2, from the calibrated beam normal stiffness
    assert K[0, 0] == pytest.approx(12 * ei / 0.384**3, rel=0.06)
    assert K[2, 0] == pytest.approx(-6 * ei / 0.384**2, rel=0.06)
    assert K[2, 2] == pytest.approx(4 * ei / 0.384, rel=0.06)
    # An elastic structure: K symmetric, positive definite.
    scale = np.sqrt(np.outer(np.diag(K), np.diag(K)))
    assert np.all(np.abs(K - K.T) <= 0.02 * scale)
    assert np.all(np.linalg.eigvalsh((K + K.T) / 2) > 0)


def test_closed_loop_reaches_the_force_with_small_shear_and_torque(contact_stiffness):
    """Station (velocity interface) + sigmoid reference to 4 N over 3 s + admittance tuned by
    the rule on the measured diagonal.  The coupled loop's slow mode (eigenvalue 0.13 of
    K diag(1/k), time constant about 4 s at omega = 4 rad/s) sets how long F_z takes: 8 s
    of hold.  Bounds: a push along z with the rotation held would build
    T_y = (K_thz / K_zz) F_z = -0.19 m x 4 N = -0.78 N m and F_x = (K_xz / K_zz) F_z =
    -0.42 N; the x and theta_y axes must take at least half of that away at every instant.
    Measured: F_z 3.82 N at the end (last second's mean of wrench_measured; 3.84 N true),
    no overshoot, max |T_y| 0.33 N m during the ramp (bound 0.39), 0.04 N m at the end,
    max |F_x| 0.05 N (bound 0.21); about 2.5 s of wall time for 11.3 s simulated."""
    scenario = Scenario()
    config = scenario.admittance
    profile = SigmoidForceProfile(4.0, 3.0, scenario.replay.sigmoid_steepness)
    gains = admittance_gains(config, contact_stiffness)
    K = contact_stiffness
    trace = run_station(scenario.station,
                        lambda builder, station: add_admittance(builder, station, config, gains,
                                                                profile),
                        config.start_s + 3.0 + 8.0, interface="velocity")
    t, measured, true = trace.time_s, trace["wrench_measured"], trace["wrench_true"]
    final = measured[t > t[-1] - 1.0, 0].mean()
    assert final == pytest.approx(4.0, rel=0.10)
    assert np.max(true[:, 0]) < 4.0 * 1.10  # no overshoot past the band
    assert np.max(np.abs(true[:, 2])) < 0.5 * abs(K[2, 0] / K[0, 0]) * 4.0
    assert np.max(np.abs(true[:, 1])) < 0.5 * abs(K[1, 0] / K[0, 0]) * 4.0
    assert abs(true[-1, 2]) < 0.15  # back inside chapter 4's torque band
