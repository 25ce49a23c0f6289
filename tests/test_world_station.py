"""Only the physics reads the world: a station drawn far from nominal has other physics,
while every prior mean, model start and model the station hands to a controller is the
nominal one's; a world of no tolerances is the nominal station, number for number."""

import ast
from pathlib import Path

import numpy as np
import pytest

import drake_clamp
from drake_clamp.experiments.chapter5 import prior_mean
from drake_clamp.scenario import Scenario, with_overrides
from drake_clamp.scenario.world import draw_world
from drake_clamp.station.arm import ARM_JOINTS
from drake_clamp.station.station import MakeClampStation, arm_joint_stiffness

# A world far outside the published tolerances, so that nothing can pass by being close.
FAR = {"station.world.tolerances": "published", "station.world.seed": 11,
       "station.world.beam_thickness_tolerance_m": 0.0006,
       "station.world.youngs_modulus_tolerance_fraction": 0.25,
       "station.world.mount_stiffness_tolerance_fraction": 0.4,
       "station.world.clamp_length_tolerance_m": 0.005,
       "station.world.guide_position_tolerance_m": 0.005,
       "station.world.servo_stiffness_tolerance_fraction": 0.3}


@pytest.fixture(scope="module")
def stations():
    nominal = Scenario()
    far = with_overrides(nominal, FAR)
    return nominal, far, MakeClampStation(nominal.station), MakeClampStation(far.station)


def _servo_gains(station) -> np.ndarray:
    arm = station.plant.GetModelInstanceByName("mico_planar")
    return np.array([station.plant.GetJointActuatorByName(name, arm).get_controller_gains().p
                     for name in ARM_JOINTS])


def test_the_far_world_s_physics_is_not_the_model(stations):
    nominal, far, at_nominal, at_far = stations
    world = draw_world(far.station, far.station.world)
    assert abs(world.station.beam.thickness_m - nominal.station.beam.thickness_m) > 1e-5
    # The servos are the true ones: the nominal stiffness times the world's factors.
    np.testing.assert_allclose(_servo_gains(at_far), _servo_gains(at_nominal)
                               * np.asarray(world.joint_stiffness_factors), rtol=1e-12)
    assert np.max(np.abs(np.asarray(world.joint_stiffness_factors) - 1)) > 0.05
    # The tool is seated where the true guide is, not where the model says it is.
    assert np.max(np.abs(at_far.initial_joint_angles - at_nominal.initial_joint_angles)) > 1e-4


def test_what_a_controller_is_given_is_the_nominal_model(stations):
    nominal, far, at_nominal, at_far = stations
    assert at_far.config.beam == nominal.station.beam
    np.testing.assert_array_equal(at_far.joint_stiffness_Nm_per_rad,
                                  arm_joint_stiffness(at_nominal.kinematics, nominal.station))
    np.testing.assert_array_equal(at_far.nominal_joint_stiffness(),
                                  at_nominal.nominal_joint_stiffness())  # stiffness.start: model
    q = at_nominal.initial_joint_angles
    np.testing.assert_array_equal(at_far.kinematics.jacobian(q), at_nominal.kinematics.jacobian(q))


@pytest.mark.parametrize("kind", ["kinematic", "loaded"])
def test_every_prior_mean_is_unchanged_by_the_world(kind):
    nominal = with_overrides(Scenario(), {"pose_map.prior_mean": kind})
    far = with_overrides(nominal, FAR)
    grid = np.linspace(0.3, 0.43, 7)
    forces = np.linspace(0.0, 10.0, 7)
    a, b = prior_mean(nominal), prior_mean(far)
    if kind == "loaded":
        np.testing.assert_array_equal(a.at(forces, grid), b.at(forces, grid))
    else:
        np.testing.assert_array_equal(a(grid), b(grid))


def test_a_world_of_no_tolerances_builds_the_nominal_station(stations):
    nominal, _, at_nominal, _ = stations
    np.testing.assert_array_equal(_servo_gains(at_nominal),
                                  arm_joint_stiffness(at_nominal.kinematics, nominal.station))
    explicit = MakeClampStation(with_overrides(nominal.station, {"world.tolerances": "none",
                                                                 "world.seed": 9}))
    np.testing.assert_array_equal(explicit.initial_joint_angles, at_nominal.initial_joint_angles)
    np.testing.assert_array_equal(_servo_gains(explicit), _servo_gains(at_nominal))


def test_only_the_station_factory_draws_the_world():
    """``draw_world`` is called in the stations' factories (the planar and the spatial) and
    nowhere a learner lives; the one
    other caller is chapter 5's tolerance study, which draws worlds of its own reserved seeds
    (``pose_map.tolerance_study_seeds``, refused among the evaluated ``world_seeds``) from
    the published tolerances through the nominal model, as a lab can without the world."""
    package = Path(drake_clamp.__file__).parent
    callers = set()
    for path in package.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Call) and getattr(node.func, "id", None) == "draw_world":
                callers.add(path.relative_to(package).as_posix())
    assert callers == {"station/station.py", "station/spatial_station.py", "scenario/world.py",
                       "experiments/chapter5.py"}
