"""The arm against its model, drawn by the world: link lengths, the joints' zero offsets, the
F/T sensor's mounting and the tool's mass.  Each alone, on a noise-free station: the physics
is the drawn arm's, what the arm reports is its own angles, and the model a controller is
given is the nominal one."""

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from drake_clamp.experiments.contact_stiffness import noise_free
from drake_clamp.scenario import Scenario, with_overrides
from drake_clamp.scenario.world import draw_world
from drake_clamp.station.arm import ArmKinematics, add_arm, planar_arm_text
from drake_clamp.station.devices import StationSensors, sensor_mounting_map
from drake_clamp.station.station import MakeClampStation

ARM_TOLERANCES = ("link_length_tolerance_m", "joint_zero_offset_tolerance_rad",
                  "sensor_mounting_tolerance_rad", "tool_mass_tolerance_fraction")
OTHERS = ("beam_thickness_tolerance_m", "beam_width_tolerance_m",
          "youngs_modulus_tolerance_fraction", "mount_stiffness_tolerance_fraction",
          "clamp_length_tolerance_m", "guide_position_tolerance_m",
          "servo_stiffness_tolerance_fraction")


def only(name: str, value: float, seed: int = 2):
    """A noise-free station config whose world draws ``name`` alone, within +/- ``value``."""
    overrides = {"station.world.tolerances": "published", "station.world.seed": seed}
    for other in OTHERS + ARM_TOLERANCES:
        overrides[f"station.world.{other}"] = value if other == name else 0.0
    return noise_free(with_overrides(Scenario(), overrides).station)


# How far the held arm may move from its seat: the gravity compensation runs on the model
# (nominal links and masses, at the reported angles), so a drawn arm sags by its model error
# over the servo's stiffness, 0.1-0.3 mrad for the exaggerated draws here; a seat off the
# true one by the draws' 1 mrad or more would be pulled by the weld by as much.
HELD_RAD = 5e-4


def hold_seat(station, duration_s: float = 1.0):
    """Holds the reported seat for ``duration_s``: (the arm's true joint angles, the angles
    it reports, the tool-frame wrench it measures) at the end."""
    builder = DiagramBuilder()
    builder.AddNamedSystem("station", station.diagram)
    hold = builder.AddNamedSystem("hold", ConstantVectorSource(station.initial_joint_angles))
    builder.Connect(hold.get_output_port(), station.diagram.GetInputPort("joint_position_command"))
    simulator = Simulator(builder.Build())
    station.set_initial_state(simulator.get_mutable_context())
    simulator.AdvanceTo(duration_s)
    context = station.diagram.GetMyContextFromRoot(simulator.get_context())
    plant_context = station.plant.GetMyContextFromRoot(simulator.get_context())
    q = station.plant.GetPositions(plant_context, station.plant.GetModelInstanceByName("mico_planar"))
    return (q, station.diagram.GetOutputPort("joint_position_measured").Eval(context),
            station.diagram.GetOutputPort("wrench_measured").Eval(context))


def test_a_turned_sensor_reports_the_wrench_in_its_own_axes():
    """By hand: 10 N along the tool read by axes turned 0.01 rad about y: F_z' = 10 cos a,
    F_x' = -10 sin a (the force leans towards -x' in the turned axes), T_y unchanged."""
    a = 0.01
    M = sensor_mounting_map(a)
    np.testing.assert_allclose(M @ [10.0, 0.0, 0.2], [10 * np.cos(a), -10 * np.sin(a), 0.2])
    assert sensor_mounting_map(0.0) is None
    # The StationSensors LeafSystem alone, its inputs fixed: the reading is M w, the true w.
    X_JcT = RigidTransform(RotationMatrix.MakeYRotation(np.pi / 2), [0.06, 0, 0])
    sensor = StationSensors(np.zeros(3), 0.0, 0.01, 0, X_JcT, [0.0, 0.0, 0.0], 0.01, -1.0,
                            mounting=M)
    context = sensor.CreateDefaultContext()
    sensor.GetInputPort("joint_state").FixValue(context, np.zeros(6))
    sensor.GetInputPort("noise").FixValue(context, np.zeros(3))
    # 10 N along the joint frame's +x, which is the tool's +z: F_z = 10 in the tool frame.
    sensor.GetInputPort("reaction_forces").FixValue(context, [SpatialForce([0, 0, 0], [10.0, 0, 0])])
    context.SetDiscreteState(sensor.EvalUniquePeriodicDiscreteUpdate(context))  # one sample
    np.testing.assert_allclose(sensor.GetOutputPort("wrench_true").Eval(context), [10.0, 0, 0],
                               atol=1e-12)
    np.testing.assert_allclose(sensor.GetOutputPort("wrench_measured").Eval(context),
                               [10 * np.cos(a), -10 * np.sin(a), 0.0], atol=1e-12)


def test_the_servos_hold_the_true_seat_while_the_arm_reports_its_own_zeros():
    """Zero offsets alone (+/- 20 mrad here, to show): the arm reports the true angles less
    its offsets, the servos close their loops on what it reports (holding the reported seat
    holds the true one), and the nominal kinematics at the reported angles miss the guide."""
    config = only("joint_zero_offset_tolerance_rad", 0.02)
    zeros = np.asarray(draw_world(config, config.world).joint_zero_offsets_rad)
    assert np.abs(zeros).min() > 1e-3  # a draw that shows
    station = MakeClampStation(config)
    nominal = MakeClampStation(noise_free(Scenario().station))
    np.testing.assert_allclose(station.initial_joint_angles + zeros, nominal.initial_joint_angles,
                               atol=1e-12)
    q, reported, wrench = hold_seat(station)
    np.testing.assert_allclose(q, nominal.initial_joint_angles, atol=HELD_RAD)
    np.testing.assert_allclose(reported, q - zeros, atol=1e-12)
    miss = station.kinematics.tool_pose(reported) - nominal.kinematics.tool_pose(q)
    assert np.hypot(miss[0], miss[1]) > 5e-3  # the model puts the tool centimetres off


def test_the_true_links_seat_the_tool_on_the_guide_and_the_model_misses_it():
    """Link lengths alone (+/- 5 mm here, to show): the station seats the drawn arm on the
    guide (held, its joints do not move: no weld preload), the seat differs from the
    model's, and the model's forward kinematics at the seat miss the guide."""
    config = only("link_length_tolerance_m", 0.005)
    world = draw_world(config, config.world)
    assert np.abs(world.link_length_errors_m).max() > 1e-3
    station = MakeClampStation(config)
    nominal = MakeClampStation(noise_free(Scenario().station))
    assert np.abs(station.initial_joint_angles - nominal.initial_joint_angles).max() > 1e-3
    q, reported, _ = hold_seat(station)
    np.testing.assert_allclose(q, station.initial_joint_angles, atol=HELD_RAD)
    true_arm = ArmKinematics(planar_arm_text(world.link_length_errors_m))
    seat = station.initial_joint_angles
    np.testing.assert_allclose(true_arm.tool_pose(seat), nominal.kinematics.tool_pose(
        nominal.initial_joint_angles), atol=1e-9)  # the drawn arm's seat is on the guide
    miss = station.kinematics.tool_pose(q) - true_arm.tool_pose(q)
    assert np.hypot(miss[0], miss[1]) > 1e-3


@pytest.mark.parametrize("factor", [0.9, 1.1])
def test_the_drawn_tool_mass_is_the_plant_s(factor):
    plant = MultibodyPlant(0.0)
    arm = add_arm(plant, model_text=planar_arm_text(tool_mass_factor=factor))
    plant.Finalize()
    tool = plant.GetBodyByName("tool", arm)
    assert tool.default_mass() == pytest.approx(0.040 * factor, rel=1e-12)
    assert plant.GetBodyByName("wrist", arm).default_mass() == pytest.approx(0.93)


def test_a_nominal_arm_text_is_the_model():
    """The SDF rewritten with no errors is the model's arm, pose for pose."""
    q = np.array([-1.0, 1.5, -0.5])
    np.testing.assert_array_equal(ArmKinematics(planar_arm_text()).tool_pose(q),
                                  ArmKinematics().tool_pose(q))
    np.testing.assert_array_equal(ArmKinematics(planar_arm_text()).mass_matrix(q),
                                  ArmKinematics().mass_matrix(q))
