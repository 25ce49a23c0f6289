"""Clamp, then drill (experiments/drill_through.py) and its systems: the six-axis admittance
(systems/spatial_admittance.py), the slide feed, the guarded approach, the breakthrough
detector (systems/breakthrough.py), the drill's wrench pair, and the seated
compliance of the statics (SpatialStation.seated_compliance), which the clamp's learned
stiffness is tested against (tests/test_spatial_clamp.py)."""

import numpy as np
import pytest
from pydrake.math import RigidTransform
from pydrake.systems.primitives import TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from drake_clamp.cli import main
from drake_clamp.experiments.drill_through import (NotOnThePanelError, drill_parameters,
                                                   run_drill_through)
from drake_clamp.experiments.runner import run_station
from drake_clamp.scenario import Scenario, StationConfig, with_overrides
from drake_clamp.station import arm6
from drake_clamp.physics.cutting import drill_wrench
from drake_clamp.systems.breakthrough import BreakthroughDetector
from drake_clamp.systems.drill_rig import DrillWrenchApplier, GuardedApproach, SlideFeed
from drake_clamp.systems.spatial_admittance import SpatialAdmittance

SPATIAL = {"kind": "spatial"}  # the arm's defaults: its 0.005 rad minimum move on
FOOT = {**SPATIAL, "spatial.seat": "foot"}


def test_admittance_moves_by_the_gain_through_the_inverse_stiffness():
    """One period: offset = gain K^-1 (W_ref - W); nothing before it is engaged."""
    system = SpatialAdmittance(0.01, 0.25)
    context = system.CreateDefaultContext()
    base = np.arange(6) * 0.1
    system.GetInputPort("base_command").FixValue(context, base)
    W = np.array([1.0, -2.0, 4.0, 0.1, -0.2, 0.3])
    system.GetInputPort("wrench_measured").FixValue(context, W)
    update = system.EvalUniquePeriodicDiscreteUpdate(context)
    assert np.allclose(update.get_vector().get_value(), 0.0)  # not engaged: no move
    K = np.diag([3e3, 3e3, 2e3, 50.0, 60.0, 1e3]) + 200.0 * np.eye(6, k=1)
    reference = np.array([0.0, 0.0, 10.0, 0.0, 0.0, 0.0])
    system.engage(context, K, reference)
    update = system.EvalUniquePeriodicDiscreteUpdate(context)
    move = update.get_vector().get_value()
    assert np.allclose(K @ move, 0.25 * (reference - W))  # a quarter of the error, every channel
    context.SetDiscreteState(move)
    assert np.allclose(system.GetOutputPort("joint_position_command").Eval(context), base + move)
    with pytest.raises(ValueError, match="gain_per_period"):
        SpatialAdmittance(0.01, 1.5)
    with pytest.raises(ValueError, match="singular"):
        system.engage(context, np.zeros((6, 6)), reference)
    # Disengaged, it keeps the offset it has made and moves no further.
    system.disengage(context)
    assert not system.engaged(context)
    still = system.EvalUniquePeriodicDiscreteUpdate(context).get_vector().get_value()
    assert np.array_equal(still, move)
    assert np.allclose(system.GetOutputPort("joint_position_command").Eval(context), base + move)


def _advance(system, context, until_s, inputs=lambda t: None):
    """Runs ``system``'s periodic update by hand (period 0.01 s) up to ``until_s``."""
    while context.get_time() < until_s - 1e-9:
        inputs(context.get_time())
        context.SetDiscreteState(system.EvalUniquePeriodicDiscreteUpdate(context))
        context.SetTime(round(context.get_time() / 0.01 + 1) * 0.01)


def test_slide_feed_feeds_overtravels_after_the_breakthrough_then_retracts():
    """1 mm/s from t = 0.1 s; the breakthrough at 0.5 s (0.4 mm in); 0.1 mm more, then back at
    2 mm/s to 0, and stopped; without a breakthrough it retracts at its end of travel."""
    feed = SlideFeed(1e-3, 1e-3, 0.01, overtravel_m=1e-4, retract_rate=2e-3)
    context = feed.CreateDefaultContext()
    port = feed.GetOutputPort("feed_rate_m_per_s")
    feed.GetInputPort("breakthrough").FixValue(context, [0.0])
    assert port.Eval(context)[0] == 0.0  # idle: not started
    feed.start_at(context, 0.1)
    _advance(feed, context, 0.5)
    assert port.Eval(context)[0] == 1e-3 and feed.state(context).phase == SlideFeed.FEED
    assert feed.state(context).position_m == pytest.approx(0.39e-3)
    feed.GetInputPort("breakthrough").FixValue(context, [1.0])
    _advance(feed, context, 0.51)
    assert feed.state(context).phase == SlideFeed.OVERTRAVEL
    assert feed.state(context).overtravel_end_m == pytest.approx(0.5e-3)
    _advance(feed, context, 0.62)
    assert port.Eval(context)[0] == -2e-3  # 0.1 mm further, then back
    _advance(feed, context, 1.0)
    s = feed.state(context)
    assert s.phase == SlideFeed.DONE and s.position_m == 0.0 and port.Eval(context)[0] == 0.0
    assert 0.8 < s.done_s < 0.9  # 0.5 mm back at 2 mm/s: 0.25 s after 0.61 s
    # no breakthrough: to the end of travel (1 mm, 1 s of feed), then back
    feed2 = SlideFeed(1e-3, 1e-3, 0.01)
    c2 = feed2.CreateDefaultContext()
    feed2.GetInputPort("breakthrough").FixValue(c2, [0.0])
    feed2.start_at(c2, 0.0)
    _advance(feed2, c2, 1.05)
    assert feed2.state(c2).phase == SlideFeed.RETRACT
    # 1 mm at 1.00 s, then 0.04 s back at the feed rate (its default retract rate)
    assert feed2.state(c2).position_m == pytest.approx(0.96e-3)


def test_breakthrough_detector_on_a_hand_made_torque_trace():
    """A torque that ramps up over 0.1 s to 2 mN m, holds, and falls over 0.1 s to 0 from
    t = 1.0 s (the exit): armed at 1 mN m, it detects the first sample at or below 15% of
    the peak, 0.3 mN m, which the ramp passes at 1.085 s: the sample at 1.09 s; a torque that never reaches the arming
    level is never a breakthrough; once detected it latches."""
    def torque(t):
        return 2e-3 * float(np.clip(t / 0.1, 0, 1) * np.clip((1.1 - t) / 0.1, 0, 1))

    detector = BreakthroughDetector(0.01, 1e-3, 0.15)
    context = detector.CreateDefaultContext()
    port = detector.GetInputPort("spindle_torque_Nm")
    assert detector.GetOutputPort("breakthrough").Eval(context)[0] == 0.0
    _advance(detector, context, 1.0, lambda t: port.FixValue(context, [torque(t)]))
    s = detector.state(context)
    assert s.armed and not s.detected and s.peak_Nm == pytest.approx(2e-3)
    _advance(detector, context, 1.5, lambda t: port.FixValue(context, [torque(t)]))
    s = detector.state(context)
    assert s.detected and s.detected_s == pytest.approx(1.09)
    assert detector.GetOutputPort("breakthrough").Eval(context)[0] == 1.0
    _advance(detector, context, 1.6, lambda t: port.FixValue(context, [5e-3]))
    assert detector.state(context).detected_s == pytest.approx(1.09)  # latched
    weak = BreakthroughDetector(0.01, 1e-3, 0.1)
    c2 = weak.CreateDefaultContext()
    _advance(weak, c2, 1.5, lambda t: weak.get_input_port().FixValue(c2, [0.4 * torque(t)]))
    assert not weak.state(c2).armed and not weak.state(c2).detected
    with pytest.raises(ValueError, match="release_fraction"):
        BreakthroughDetector(0.01, 1e-3, 1.0)


def test_guarded_approach_advances_until_the_preload_then_holds():
    approach = GuardedApproach(np.arange(6.0), 2e-3, 10.0, 0.1, 0.01)
    context = approach.CreateDefaultContext()
    port = approach.get_input_port()
    port.FixValue(context, [0, 0, 3.0, 0, 0, 0])
    _advance(approach, context, 0.1)
    assert approach.advance_m(context) == 0.0  # before its start
    _advance(approach, context, 0.6)
    assert approach.advance_m(context) == pytest.approx(1e-3)  # 2 mm/s for 0.5 s
    assert np.allclose(approach.get_output_port().Eval(context), 1e-3 * np.arange(6.0))
    port.FixValue(context, [0, 0, 10.0, 0, 0, 0])
    _advance(approach, context, 1.0)
    assert approach.done(context) and approach.advance_m(context) == pytest.approx(1e-3)


def test_the_drill_wrench_is_an_equal_and_opposite_pair_at_the_tool_tip():
    """On the mount and the panel, at the same world point: no net force, no net moment."""
    X_BT = RigidTransform([0.0, 0.0, 0.05])
    poses = [RigidTransform(), RigidTransform([0.1, 0.2, 0.3]), RigidTransform([0.4, 0.0, 0.1]),
             RigidTransform([0.1, 0.2, 0.36])]
    system = DrillWrenchApplier(1, X_BT, 2, 3)
    context = system.CreateDefaultContext()
    system.GetInputPort("tool_spatial_force").FixValue(context, [0, 0, -0.008, 0, 0, -10.0])
    system.GetInputPort("body_poses").FixValue(context, poses)
    loads = system.get_output_port().Eval(context)
    tip_W = (poses[1] @ X_BT).translation()
    force = sum(load.F_Bq_W.translational() for load in loads)
    moment = sum(load.F_Bq_W.rotational()
                 + np.cross(poses[int(load.body_index)] @ load.p_BoBq_B, load.F_Bq_W.translational())
                 for load in loads)
    assert np.allclose(force, 0.0) and np.allclose(moment, 0.0)
    assert np.allclose(poses[2] @ loads[0].p_BoBq_B, tip_W)
    assert np.allclose(loads[0].F_Bq_W.translational(), [0, 0, -10.0])  # back along -z_T


def test_the_seated_compliance_predicts_the_simulated_wrench():
    """A set-point move J^-1 C dW_wanted on the seated station makes dW_wanted (linear
    statics of the plant against its simulation, weld included): the forces within 5% of
    |F|, the torques within 0.01 N m (the geometric stiffness of the preload and gravity,
    left out of C, shows on T_z)."""
    wanted = np.array([1.0, -0.5, 3.0, 0.02, -0.02, 0.01])
    # the statics alone: a position step without the arm's minimum move, which would hold
    # the joints whose share is under 0.005 rad
    station_config = with_overrides(StationConfig(), {**SPATIAL, "arm.min_joint_move_rad": 0.0})

    def add(builder, station):
        context = station.plant.CreateDefaultContext()
        C = station.seated_compliance(context)
        q0 = np.asarray(station.initial_joint_angles)
        move = np.linalg.solve(arm6.jacobian(q0), C @ wanted)
        # the move after the sensor's tare (0.1 s), which would take away a load before it
        steps = PiecewisePolynomial.ZeroOrderHold([0.0, 0.3, 9.0], np.c_[q0, q0 + move, q0 + move])
        source = builder.AddSystem(TrajectorySource(steps))
        builder.Connect(source.get_output_port(),
                        station.diagram.GetInputPort("joint_position_command"))
        return C  # kept as trace.handles

    trace = run_station(station_config, add, 2.0)
    got = trace["wrench_true"][-1]
    tolerance = np.r_[np.full(3, 0.05 * np.linalg.norm(wanted[:3])), np.full(3, 0.01)]
    assert np.all(np.abs(got - wanted) < tolerance), (got, wanted)
    # the workpiece's share: the arm alone would be several times stiffer along z_T
    assert trace.handles[2, 2] > 2 * (arm6.jacobian(np.asarray(trace.station.initial_joint_angles))
                                  @ np.diag(1 / trace.station.joint_stiffness_Nm_per_rad)
                                  @ arm6.jacobian(np.asarray(trace.station.initial_joint_angles)).T)[2, 2]


@pytest.mark.slow  # a 50 s simulation; the keys and the breakthrough: the default campaign
def test_a_thrust_above_the_held_clamp_lifts_the_foot_off_and_the_run_fails():
    """A 1 mm drill at the same catalogue feed (17.0 N of thrust, twice the default's: the
    thrust scales with D) against a 15 N clamp, held still, the safety stop's floor off
    (``safety.normal_floor_N: 0``) so that the run goes on: the clamp force falls by the
    thrust, the foot lifts off (simulated: no point in contact), the run fails with it; the
    breakthrough is still detected and the slide retracts."""
    scenario = with_overrides(Scenario(), {"drill.diameter_m": 0.001,
                                           "drill.target_normal_force_N": 15.0,
                                           "drill.locations_x_m": [0.3],
                                           "drill.locations_y_m": [0.05],
                                           "safety.normal_floor_N": 0.0})
    station = with_overrides(scenario.station, {**FOOT, "spatial.location_x_m": 0.3,
                                                "spatial.location_y_m": 0.05})
    run = run_drill_through(station, scenario.drill, "hold", safety=scenario.safety,
                            clamp=scenario.spatial_clamp)
    s = run.summary
    assert s.clamp.succeeded, s.clamp.failure_reason
    assert s.drill.thrust_N == pytest.approx(2 * 8.493, rel=1e-3)
    b = s.breakthrough
    assert b.lifted_off and b.foot_force_min_N == 0.0
    assert b.clamp_force_min_fraction < 0.05
    assert not s.succeeded and "the foot lifted off" in s.failure_reason
    assert b.breakthrough_detected_s is not None
    assert abs(b.detection_delay_s) <= 0.02  # within two samples of the geometric exit
    assert b.normal_force_after_N == pytest.approx(b.normal_force_before_N, abs=1.0)


def test_drill_command_refuses_a_location_off_the_panel(tmp_path, capsys):
    out = tmp_path / "drill"
    assert main(["drill", "--out", str(out), "--set", "drill.locations_x_m=0.9",
                 "--set", "drill.locations_y_m=0"]) == 2
    assert "drill.locations_x_m" in capsys.readouterr().err
    assert not out.exists()


def test_the_drill_refuses_a_station_that_is_not_the_panel_under_a_foot_naming_the_field():
    scenario = Scenario()
    with pytest.raises(NotOnThePanelError, match=r"^station\.kind: "):
        run_drill_through(scenario.station, scenario.drill)
    beam = with_overrides(scenario.station, {"kind": "spatial", "spatial.workpiece": "beam"})
    with pytest.raises(NotOnThePanelError, match=r"^station\.spatial\.workpiece: "):
        run_drill_through(beam, scenario.drill)
    welded = with_overrides(scenario.station, SPATIAL)
    with pytest.raises(NotOnThePanelError, match=r"^station\.spatial\.seat: "):
        run_drill_through(welded, scenario.drill)


def test_the_campaign_clamps_with_the_scenarios_spatial_clamp_section(monkeypatch):
    """``--set spatial_clamp.FIELD=VALUE`` reaches the drill's clamp: the campaign passes the
    scenario's section (and its safety limits) to every run, on the ``DRILL_STATION``."""
    from drake_clamp.experiments import drill_through
    seen = []

    def fake(station, drill, method, meshcat=None, safety=None, clamp=None):
        seen.append((station, method, safety, clamp))
        return _FakeRun()

    monkeypatch.setattr(drill_through, "run_drill_through", fake)
    scenario = with_overrides(Scenario(), {"spatial_clamp.probes_per_joint": 3,
                                           "drill.locations_x_m": [0.3],
                                           "drill.locations_y_m": [0.05]})
    campaign = drill_through.run_drill_campaign(scenario)
    assert [m for _, m, _, _ in seen] == list(drill_through.METHODS)
    assert all(c.probes_per_joint == 3 and s is scenario.safety for _, _, s, c in seen)
    assert all(st.kind == "spatial" and st.spatial.workpiece == "panel"
               and st.spatial.seat == "foot"
               and st.spatial.location_x_m == 0.3 for st, _, _, _ in seen)
    assert campaign.succeeded and campaign.locations[0].location_m == [0.3, 0.05]


class _FakeRun:
    class summary:  # noqa: N801 (a stand-in for a DrillRunSummary)
        succeeded, failure_reason, clamp, drill = True, "", None, None
