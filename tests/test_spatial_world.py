"""The spatial station on a drawn world: the physics reads the world, everything handed to
a learner (the seat, the joint stiffnesses, the panel's prior) reads the nominal model."""

import numpy as np
from pydrake.systems.analysis import Simulator

from drake_clamp.scenario import Scenario, StationConfig, with_overrides
from drake_clamp.scenario.world import draw_world
from drake_clamp.station.spatial_station import MakeSpatialStation

SPATIAL = {"kind": "spatial"}
FAR = {"world.tolerances": "published", "world.seed": 5,
       # a world far from nominal: ten times the published bands
       "world.panel_thickness_tolerance_m": 1.0e-3, "world.youngs_modulus_tolerance_fraction": 0.2,
       "world.servo_stiffness_tolerance_fraction": 0.4,
       "world.joint_zero_offset_tolerance_rad": 0.03}


def _seated_reading(config: StationConfig, seconds: float = 0.3):
    """(reported angles, the tool's true pose) after holding the seat for ``seconds``."""
    station = MakeSpatialStation(config)
    context = station.create_initialized_context()
    diagram = station.diagram
    diagram.GetInputPort("joint_position_command").FixValue(context, station.initial_joint_angles)
    diagram.GetInputPort("external_force").FixValue(context, [])
    Simulator(diagram, context).AdvanceTo(seconds)
    return (diagram.GetOutputPort("joint_position_measured").Eval(context).copy(),
            diagram.GetOutputPort("tool_pose").Eval(context).copy(), station)


def test_a_far_world_changes_the_physics_and_nothing_a_learner_reads():
    from drake_clamp.experiments.panel_map import gp_bounds, nominal_sensitivity, plate_prior_mean
    nominal_scenario = with_overrides(Scenario(), {f"station.{k}": v for k, v in SPATIAL.items()})
    far_scenario = with_overrides(nominal_scenario, {f"station.{k}": v for k, v in FAR.items()})
    world = draw_world(far_scenario.station, far_scenario.station.world)
    q_nominal, X_nominal, nominal_station = _seated_reading(nominal_scenario.station)
    q_far, X_far, far_station = _seated_reading(far_scenario.station)
    # what the station hands a controller: the nominal seat and stiffnesses
    np.testing.assert_array_equal(far_station.initial_joint_angles,
                                  nominal_station.initial_joint_angles)
    np.testing.assert_array_equal(far_station.joint_stiffness_Nm_per_rad,
                                  nominal_station.joint_stiffness_Nm_per_rad)
    # the arm reports its angles less the drawn zeros: held at the seat, it reads the seat
    # (the servo holds the reported command), while its true angles are off by the zeros
    np.testing.assert_allclose(q_far, q_nominal, atol=2e-4)
    assert np.max(np.abs(world.joint_zero_offsets_rad)) > 0.01
    # the prior and the GP's bounds read only the nominal model
    sensitivity = nominal_sensitivity(nominal_scenario)
    far_sensitivity = nominal_sensitivity(far_scenario)
    for a, b in zip(sensitivity, far_sensitivity):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(plate_prior_mean(nominal_scenario, sensitivity).g_rad_per_N,
                                  plate_prior_mean(far_scenario, far_sensitivity).g_rad_per_N)
    assert gp_bounds(nominal_scenario, sensitivity) == gp_bounds(far_scenario, far_sensitivity)
    # the physics reads the world: the tool truly sits elsewhere (by the zeros through the
    # arm's 0.6 m reach, millimetres), its panel mounted where it is
    assert np.linalg.norm(X_far[:3] - X_nominal[:3]) > 1e-3


def test_the_zero_world_builds_the_spatial_station_as_before():
    """``world.tolerances: none`` adds no offset systems: the diagram is the nominal one."""
    config = with_overrides(StationConfig(), SPATIAL)
    names = {s.get_name() for s in MakeSpatialStation(config).diagram.GetSystems()}
    assert "reported_joint_state" not in names and "servo_zero_offsets" not in names
    far = with_overrides(config, FAR)
    names = {s.get_name() for s in MakeSpatialStation(far).diagram.GetSystems()}
    assert {"reported_joint_state", "servo_zero_offsets"} <= names
