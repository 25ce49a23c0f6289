"""The world drawn about the nominal station (scenario.world), alone: no Drake."""

import numpy as np
import pytest

from drake_clamp.scenario import StationConfig
from drake_clamp.scenario.world import draw_world, nominal_world
from drake_clamp.scenario.world_sections import WorldConfig

PUBLISHED = WorldConfig(tolerances="published")


def test_a_world_of_no_tolerances_is_the_nominal_station():
    nominal = StationConfig()
    world = draw_world(nominal, WorldConfig())
    assert world.station == nominal and world.is_nominal
    assert world.guide_offset_m == 0.0 and world.joint_stiffness_factors == (1.0, 1.0, 1.0)
    assert world.as_dict() == {"seed": 0, "parameters": {}}
    assert world == nominal_world(nominal)


def test_a_world_is_its_seed_s_and_leaves_the_nominal_untouched():
    nominal = StationConfig()
    first = draw_world(nominal, WorldConfig(tolerances="published", seed=3))
    again = draw_world(nominal, WorldConfig(tolerances="published", seed=3))
    other = draw_world(nominal, WorldConfig(tolerances="published", seed=4))
    assert first == again and first != other
    assert nominal == StationConfig()
    assert first.station.beam.thickness_m != nominal.beam.thickness_m
    # what is not drawn stays nominal
    assert first.station.arm == nominal.arm and first.station.tool_location_m == 0.415


@pytest.mark.parametrize("seed", range(20))
def test_every_drawn_parameter_lies_within_its_tolerance(seed):
    nominal = StationConfig()
    world = draw_world(nominal, WorldConfig(tolerances="published", seed=seed))
    beam, beam0 = world.station.beam, nominal.beam
    assert abs(beam.thickness_m - beam0.thickness_m) <= 1.0e-4
    assert abs(beam.width_m - beam0.width_m) <= 1.0e-4
    assert abs(beam.youngs_modulus_Pa / beam0.youngs_modulus_Pa - 1) <= 0.02
    assert abs(beam.mount_axial_stiffness_N_per_m / beam0.mount_axial_stiffness_N_per_m - 1) <= 0.2
    assert abs(beam.clamp_length_m - beam0.clamp_length_m) <= 1.0e-3
    assert abs(world.guide_offset_m) <= 1.0e-3
    assert all(abs(f - 1) <= 0.05 for f in world.joint_stiffness_factors)
    assert all(abs(e) <= 5.0e-4 for e in world.link_length_errors_m)
    assert all(abs(z) <= 3.5e-3 for z in world.joint_zero_offsets_rad)
    assert abs(world.sensor_mounting_rad) <= 2.5e-3
    assert abs(world.tool_mass_factor - 1) <= 0.10
    assert not world.arm_is_nominal
    for name, value in world.as_dict()["parameters"].items():
        assert value["true"] != value["nominal"], name


def test_the_draws_spread_uniformly_over_the_band():
    """Over 400 worlds a uniform +/- t draw has mean 0 (std t/sqrt(3)/20) and reaches past
    0.9 t on both sides."""
    nominal = StationConfig()
    t = np.array([draw_world(nominal, WorldConfig(tolerances="published", seed=s)).station.beam
                  .thickness_m for s in range(400)]) - nominal.beam.thickness_m
    assert abs(t.mean()) < 4 * 1e-4 / np.sqrt(3) / 20
    assert t.max() > 0.9e-4 and t.min() < -0.9e-4
    assert t.std() == pytest.approx(1e-4 / np.sqrt(3), rel=0.1)


def test_the_arm_s_errors_are_drawn_after_the_rest_and_leave_their_draws_alone():
    """The arm's tolerances come last on a world's stream: with them off, a seed's beam,
    guide and servos are what they are with them on, and the arm is the model's."""
    nominal = StationConfig()
    off = WorldConfig(tolerances="published", seed=5, link_length_tolerance_m=0.0,
                      joint_zero_offset_tolerance_rad=0.0, sensor_mounting_tolerance_rad=0.0,
                      tool_mass_tolerance_fraction=0.0)
    with_arm = draw_world(nominal, WorldConfig(tolerances="published", seed=5))
    without = draw_world(nominal, off)
    assert without.station == with_arm.station and without.guide_offset_m == with_arm.guide_offset_m
    assert without.joint_stiffness_factors == with_arm.joint_stiffness_factors
    assert without.arm_is_nominal and not any(without.joint_zero_offsets_rad)
    assert without.sensor_mounting_rad == 0.0
    assert {"link_length_errors_m", "joint_zero_offsets_rad", "sensor_mounting_rad",
            "tool_mass_factor"} <= set(with_arm.drawn)
    assert not {"link_length_errors_m", "joint_zero_offsets_rad"} & set(without.drawn)


@pytest.mark.parametrize("name, value, reason", [
    ("joint_zero_offset_tolerance_rad", 0.06, "under 0.05 rad"),
    ("sensor_mounting_tolerance_rad", 0.2, "under 0.05 rad"),
    ("link_length_tolerance_m", 0.09, "under half the nominal value, 0.08"),
    ("tool_mass_tolerance_fraction", 0.6, "under half the nominal value, 0.5")])
def test_an_arm_tolerance_out_of_its_range_names_its_field(name, value, reason):
    from drake_clamp.scenario import Scenario, ScenarioError, with_overrides
    with pytest.raises(ScenarioError, match=f"station.world.{name}.*{reason}"):
        with_overrides(Scenario(), {f"station.world.{name}": value})


@pytest.mark.parametrize("seed", range(10))
def test_the_spatial_world_draws_the_panel_and_six_joints_within_their_tolerances(seed):
    """On the spatial station the world draws the panel's thickness, modulus and length, six
    servo factors and six zero offsets, each within its tolerance; the arm's other errors
    and the planar beam stay nominal."""
    from drake_clamp.scenario import with_overrides
    nominal = with_overrides(StationConfig(), {"kind": "spatial"})
    world = draw_world(nominal, WorldConfig(tolerances="published", seed=seed))
    panel, panel0 = world.station.spatial.panel, nominal.spatial.panel
    assert 0 < abs(panel.thickness_m - panel0.thickness_m) <= 1.0e-4
    assert 0 < abs(panel.youngs_modulus_Pa / panel0.youngs_modulus_Pa - 1) <= 0.02
    assert 0 < abs(panel.length_m - panel0.length_m) <= 1.0e-3
    assert panel.width_m == panel0.width_m and world.station.beam == nominal.beam
    assert len(world.joint_stiffness_factors) == 6 and len(world.joint_zero_offsets_rad) == 6
    assert all(abs(f - 1) <= 0.05 for f in world.joint_stiffness_factors)
    assert all(0 < abs(z) <= 3.5e-3 for z in world.joint_zero_offsets_rad)
    assert world.arm_is_nominal and world.sensor_mounting_rad == 0.0
    assert draw_world(nominal, WorldConfig(tolerances="published", seed=seed)) == world
