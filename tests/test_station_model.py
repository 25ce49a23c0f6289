"""The station's model of the arm interface, each property on a short whole-station run: where
the joint sensor sits, the command latency, the start pose of a replay, and the trial
variation."""

import copy

import numpy as np
import pytest
from pydrake.systems.primitives import ConstantVectorSource, TrajectorySource
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.trajectories import PiecewisePolynomial

from drake_clamp.experiments.interaction import run_interaction
from drake_clamp.experiments.replay import replay
from drake_clamp.experiments.runner import SimulationDiverged, run_station
from drake_clamp.learning.force_grid import ForceGridMap
from drake_clamp.scenario import Scenario, StationConfig, TrialVariationConfig
from drake_clamp.station.station import MakeClampStation
from drake_clamp.station.variation import draw_trial


def _push_at(config: StationConfig, distance_m: float, at_s=0.3, duration_s=2.0):
    """Steps the command at ``at_s`` to the joint move that pushes the tool ``distance_m``
    along its axis (Eq. 4.3), on the position interface; returns (trace, station)."""
    held = {}

    def add(builder, station):
        q0 = station.initial_joint_angles
        dq = np.linalg.solve(station.kinematics.jacobian(q0), [distance_m, 0.0, 0.0])
        step = PiecewisePolynomial.ZeroOrderHold([0.0, at_s, duration_s + 1],
                                                 np.column_stack([q0, q0 + dq, q0 + dq]))
        source = builder.AddNamedSystem("command", TrajectorySource(step))
        builder.Connect(source.get_output_port(),
                        station.diagram.GetInputPort("joint_position_command"))
        held["station"] = station
    return run_station(config, add, duration_s), held["station"]


@pytest.mark.parametrize("sensor", ["link", "motor"])
def test_the_joint_sensor_reads_its_own_side_of_the_compliance(sensor):
    """Pushing into the beam loads the compliant joints.  The motor side stands at the
    set-point; the link side is deflected from it by the load's joint torques over the joint
    stiffnesses, dtheta = -K^-1 J^T dw (the principle of virtual work through Eq. 4.3's J)."""
    config = StationConfig()
    config.arm.joint_sensor = sensor
    trace, station = _push_at(config, 0.008)
    before = np.argmin(np.abs(trace.time_s - 0.25))
    deflection = trace["joint_position_measured"] - trace["joint_setpoint"]
    d_deflection = deflection[-1] - deflection[before]
    d_wrench = trace["wrench_true"][-1] - trace["wrench_true"][before]
    assert d_wrench[0] > 4.0  # the push loads the beam
    resolution = np.asarray(config.arm.encoder_resolution_rad())
    if sensor == "motor":
        assert np.all(np.abs(deflection[-1]) <= resolution)
    else:
        J = station.kinematics.jacobian(trace["joint_position_measured"][-1])
        expected = -(J.T @ d_wrench) / station.joint_stiffness_Nm_per_rad
        assert np.all(expected > 4 * resolution)
        assert np.allclose(d_deflection, expected, rtol=0.02, atol=resolution)


def test_latency_delays_the_measured_response_by_its_value():
    """A velocity step at 0.3 s: on the motor-side sensor the joint first moves one period
    after the command is applied, and 50 ms of transport latency moves that onset by 50 ms."""
    onsets = {}
    for latency in (0.0, 0.05):
        config = StationConfig()
        config.arm.joint_sensor = "motor"
        config.arm.command_latency_s = latency

        def add(builder, station):
            step = PiecewisePolynomial.ZeroOrderHold([0.0, 0.3, 2.0],
                                                     np.array([[0, 0.05, 0.05], [0, 0, 0], [0, 0, 0]]))
            source = builder.AddNamedSystem("command", TrajectorySource(step))
            builder.Connect(source.get_output_port(),
                            station.diagram.GetInputPort("joint_velocity_command"))
        trace = run_station(config, add, 0.6, interface="velocity")
        moved = np.abs(trace["joint_position_measured"][:, 0]
                       - trace["joint_position_measured"][0, 0]) > 0
        onsets[latency] = trace.time_s[np.argmax(moved)]
    assert onsets[0.05] - onsets[0.0] == pytest.approx(0.05, abs=1e-6)
    assert 0.3 < onsets[0.0] <= 0.33


def test_a_default_context_holds_the_initial_pose_in_the_command_delay():
    """No set-up after Build: the delay starts holding the hold command (the initial pose, or
    zero velocity)."""
    config = StationConfig()
    config.arm.command_latency_s = 0.03
    for interface in ("position", "velocity"):
        station = MakeClampStation(config, interface=interface)
        context = station.diagram.CreateDefaultContext()
        arm = station.diagram.GetSubsystemByName("arm_interface")
        buffer = arm.GetMyContextFromRoot(context).get_discrete_state(0).get_value()
        hold = station.initial_joint_angles if interface == "position" else np.zeros(3)
        assert np.array_equal(buffer, np.tile(hold, 3))


def _hold(builder, station):
    source = builder.AddNamedSystem("hold", ConstantVectorSource(station.initial_joint_angles))
    builder.Connect(source.get_output_port(),
                    station.diagram.GetInputPort("joint_position_command"))


def test_the_run_stops_at_the_first_check_after_stop_and_raises_on_a_non_finite_state():
    asked = []

    def stop(root_context, _handles):
        asked.append(root_context.get_time())
        return root_context.get_time() > 0.7

    trace = run_station(StationConfig(), _hold, 3.0, stop=stop, check_period_s=0.5)
    assert asked == [0.5, 1.0] and trace.time_s[-1] == 1.0 and len(trace.time_s) == 101

    def diverging(builder, station):  # the plant's state reads NaN from t = 0.6 s on
        _hold(builder, station)
        plant = station.plant

        class NanPlant:
            def GetMyContextFromRoot(self, root_context):
                return plant.GetMyContextFromRoot(root_context)

            def GetPositionsAndVelocities(self, context):
                state = plant.GetPositionsAndVelocities(context)
                return state * np.nan if context.get_time() > 0.6 else state
        station.plant = NanPlant()

    with pytest.raises(SimulationDiverged, match=r"diverged at t = 1\.00 s \(non-finite plant "
                                                  r"state\); try a smaller time_step_s"):
        run_station(StationConfig(), diverging, 3.0, check_period_s=0.5)


def test_map_start_pose_preloads_the_beam_in_proportion_to_the_maps_error():
    """A map that is right but for a constant offset of the first joint: started from the
    kinematic pose its error never matters; started from the map's own pose, the connection
    loads the beam, and twice the error gives about twice the preload (a linear station)."""
    scenario = Scenario()
    scenario.heuristic.target_normal_force_N = 4.0
    location = scenario.station.tool_location_m
    q0 = MakeClampStation(scenario.station).initial_joint_angles

    def offset_map(offset):
        force = np.linspace(0.0, 4.0, 9)
        # Theta(F): the seated pose plus a small push along the first joint, plus the error.
        theta = q0 + np.outer(force, [0.004, 0.0, 0.0]) + [offset, 0.0, 0.0]
        return ForceGridMap(force, theta)

    preload = {}
    for start_pose, offset in (("kinematic", 0.004), ("map", 0.002), ("map", 0.004)):
        s = copy.deepcopy(scenario)
        s.replay.start_pose = start_pose
        s.replay.hold_s = 0.5
        result = replay(s, offset_map(offset), 2.0, 1.0, location)
        preload[(start_pose, offset)] = np.abs(result.summary.connection_wrench)
    assert np.all(preload[("kinematic", 0.004)][:2] < 0.3)  # N: sensor noise and drift only
    shear_1, shear_2 = preload[("map", 0.002)][1], preload[("map", 0.004)][1]
    assert shear_1 > 1.0
    assert shear_2 / shear_1 == pytest.approx(2.0, rel=0.15)


def test_two_seeds_differ_within_the_tolerances_and_one_seed_repeats_exactly():
    variation = TrialVariationConfig()
    station = StationConfig()
    draws = [draw_trial(variation, station, seed) for seed in range(20)]
    offsets = np.array([d.contact_offset_m for d in draws])
    moves = np.array([d.min_joint_move_rad for d in draws])
    assert len(set(offsets)) == 20
    assert np.all(np.abs(offsets) <= variation.contact_location_tolerance_m)
    assert np.all(np.abs(moves - station.arm.min_joint_move_rad) <= variation.min_joint_move_spread_rad)
    assert draw_trial(variation, station, 3) == draws[3]
    off = draw_trial(TrialVariationConfig(enabled=False), station, 3)
    assert off.contact_offset_m == 0.0 and off.ft_drift_per_s == (0.0, 0.0, 0.0)

    scenario = Scenario()
    scenario.stiffness.target_normal_force_N = 2.0
    runs = [run_interaction(scenario, "stiffness", seed=seed) for seed in (1, 1, 2)]
    assert np.array_equal(runs[0].log.values, runs[1].log.values)
    assert runs[0].summary.trial_variation != runs[2].summary.trial_variation
    # The seated pose follows the guide: different contact, different initial angles.
    assert not np.allclose(runs[0].log.theta[0], runs[2].log.theta[0])


def _shoulder_move_under_friction(coulomb_Nm: float, command_rad: float) -> float:
    """The shoulder's link-side move (rad) 3 s after a position command ``command_rad``
    from rest, the tool free of the beam, no minimum-move deadband."""
    config = StationConfig()
    config.arm.min_joint_move_rad = 0.0
    config.arm.joint_coulomb_friction_Nm = [coulomb_Nm, coulomb_Nm, coulomb_Nm / 2]
    station = MakeClampStation(config, attach_tool=False)
    builder = DiagramBuilder()
    builder.AddSystem(station.diagram)
    q0 = station.initial_joint_angles
    source = builder.AddSystem(ConstantVectorSource(q0 + [command_rad, 0.0, 0.0]))
    builder.Connect(source.get_output_port(), station.diagram.GetInputPort("joint_position_command"))
    simulator = Simulator(builder.Build())
    station.set_initial_state(simulator.get_mutable_context())
    simulator.AdvanceTo(3.0)
    plant_context = station.plant.GetMyContextFromRoot(simulator.get_context())
    return station.plant.GetJointByName("shoulder").get_angle(plant_context) - q0[0]


def test_friction_holds_a_joint_under_its_breakaway_torque_and_leaves_the_coulomb_band():
    """Harmonic-drive friction by hand: the shoulder's servo spring k (N m/rad) pulls with
    k * command.  Breakaway 1.5 x 0.5 N m = 0.75 N m.  A 1 mrad command pulls with 0.47 N m,
    under breakaway: the joint stays stuck.  A 5 mrad command pulls with 2.3 N m: the joint
    slips and stops where the spring's pull has fallen to the Coulomb friction, k e = 0.5 N m,
    e = 1.07 mrad short of the command (the servo leaves friction uncompensated)."""
    k = MakeClampStation(StationConfig()).joint_stiffness_Nm_per_rad[0]
    assert 0.001 * k < 0.75 < 0.005 * k
    assert abs(_shoulder_move_under_friction(0.5, 0.001)) < 0.05e-3
    short = 0.005 - _shoulder_move_under_friction(0.5, 0.005)
    assert short == pytest.approx(0.5 / k, rel=0.05)
    assert _shoulder_move_under_friction(0.0, 0.005) == pytest.approx(0.005, abs=1e-6)


def test_the_trace_keeps_the_plant_state_only_when_asked():
    """Issue 20: a run holds no plant state unless ``record_positions``; with it the
    read-outs are there; without, asking for one names the parameter.  The logged signals
    and their sample times are the same either way, number for number."""
    config = StationConfig()
    bare = run_station(config, _hold, 0.3)
    assert bare.plant_state is None
    with pytest.raises(KeyError, match="record_positions=True"):
        bare["beam_deflection"]
    kept = run_station(config, _hold, 0.3, record_positions=True)
    plant = kept.station.plant
    assert kept.plant_state.shape == (len(kept.time_s),
                                      plant.num_positions() + plant.num_velocities())
    assert np.array_equal(kept.plant_state[-1], plant.GetPositionsAndVelocities(kept.plant_context))
    assert kept["tool_pose"].shape == kept["beam_deflection"].shape == (len(kept.time_s), 3)
    assert np.array_equal(bare.time_s, kept.time_s)
    for name in bare.signals:
        assert np.array_equal(bare[name], kept[name]), name
