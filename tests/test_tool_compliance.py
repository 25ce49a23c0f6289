"""The rotational compliance between the F/T sensor's tool side and the contact
(``station.arm.tool_contact_compliance_rad_per_Nm``): rigid by default, the same plant as
before; compliant, the probes measure it in series with the arm."""

import numpy as np
import pytest

from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce, MultibodyPlant
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.analysis import Simulator

from drake_clamp.experiments.calibration import _probe
from drake_clamp.scenario import ScenarioError, StationConfig, with_overrides
from drake_clamp.station.arm import (SENSOR_JOINT, TOOL_COMPLIANCE_JOINT, TOOL_FRAME, add_arm,
                                     split_tool)
from drake_clamp.station.station import MakeClampStation

COMPLIANCE = 0.02  # rad/(N m): k_rot = 50 N m/rad
LEVER_M = 0.060    # the tool's root (sensor face) to the contact, models/mico_planar.sdf


def _compliant(pivot_m: float = 0.0):
    return with_overrides(StationConfig(), {"arm.tool_contact_compliance_rad_per_Nm": COMPLIANCE,
                                            "arm.tool_contact_pivot_m": pivot_m})


def _moment_probe(config, moment_Nm: float) -> float:
    """The tool's steady pitch change (rad) under a moment about y at the contact, the tool
    free of the guide (as ``calibration._probe`` loads a force)."""
    station = MakeClampStation(config, attach_tool=False)
    plant, diagram = station.plant, station.diagram
    context = station.create_initialized_context()
    diagram.GetInputPort("joint_position_command").FixValue(context, station.initial_joint_angles)
    force_port = diagram.GetInputPort("external_force")
    force_port.FixValue(context, [])
    simulator = Simulator(diagram, context)
    pitch = diagram.GetOutputPort("tool_pose")

    def settled(until):
        simulator.AdvanceTo(until)
        return pitch.Eval(context)[2]

    unloaded = settled(1.0)
    frame = plant.GetFrameByName(TOOL_FRAME)
    applied = ExternallyAppliedSpatialForce()
    applied.body_index = frame.body().index()
    applied.p_BoBq_B = frame.GetFixedPoseInBodyFrame().translation()
    applied.F_Bq_W = SpatialForce([0.0, moment_Nm, 0.0], np.zeros(3))
    force_port.FixValue(context, [applied])
    return float(settled(4.0) - unloaded)


def _structure(plant, instance=None):
    """(instance, body, mass) of every body and (name, type, parent, child) of every joint,
    of the model instance ``instance`` (default all)."""
    body_indices = plant.GetBodyIndices(instance) if instance is not None \
        else [BodyIndex(k) for k in range(1, plant.num_bodies())]  # not the world
    joint_indices = plant.GetJointIndices(instance) if instance is not None \
        else plant.GetJointIndices()
    bodies = sorted((plant.GetModelInstanceName(b.model_instance()), b.name(), b.default_mass())
                    for b in map(plant.get_body, body_indices))
    joints = sorted((j.name(), j.type_name(), j.parent_body().name(), j.child_body().name())
                    for j in map(plant.get_joint, joint_indices))
    return bodies, joints, plant.num_positions(), plant.num_actuators()


def test_the_default_tool_is_rigid_and_builds_the_same_plant():
    """The default station's arm is models/mico_planar.sdf as it is (the tool welded to the
    sensor), with nothing added for the tool: the same plant and Diagram as before the
    field."""
    station = MakeClampStation(StationConfig())
    plant = station.plant
    model = MultibodyPlant(0.0)
    add_arm(model)
    model.Finalize()
    arm = plant.GetModelInstanceByName("mico_planar")
    assert _structure(plant, arm)[:2] == _structure(model, model.GetModelInstanceByName("mico_planar"))[:2]
    assert not plant.HasJointNamed(TOOL_COMPLIANCE_JOINT)
    assert not plant.HasBodyNamed("tool_mount")
    assert not plant.HasModelInstanceNamed("mico_tool")
    weld = plant.GetJointByName(SENSOR_JOINT)
    assert weld.type_name() == "weld" and weld.child_body().name() == "tool"
    assert plant.GetFrameByName(TOOL_FRAME).body().name() == "tool"
    names = [system.get_name() for system in station.diagram.GetSystems()]
    assert "tool_compliance_rest" not in names
    explicit = MakeClampStation(with_overrides(StationConfig(),
                                               {"arm.tool_contact_compliance_rad_per_Nm": 0.0}))
    assert _structure(explicit.plant) == _structure(plant)


def test_a_compliant_tool_adds_one_joint_outside_the_arm_and_keeps_the_masses():
    plant = MakeClampStation(_compliant()).plant
    rigid = MakeClampStation(StationConfig()).plant
    joint = plant.GetJointByName(TOOL_COMPLIANCE_JOINT)
    assert joint.type_name() == "revolute"
    assert np.allclose(joint.revolute_axis(), [0, 1, 0])
    arm = plant.GetModelInstanceByName("mico_planar")
    assert plant.num_positions(arm) == rigid.num_positions(rigid.GetModelInstanceByName("mico_planar")) == 3
    assert plant.num_positions() == rigid.num_positions() + 1
    assert plant.GetJointByName(SENSOR_JOINT).child_body().name() == "tool_mount"
    # The sensor's child frame and the tool's origin coincide at rest: the sensor's fixed
    # tool transform (its calibration) is the rigid tool's.
    tool = plant.GetBodyByName("tool")
    assert tool.default_mass() == pytest.approx(rigid.GetBodyByName("tool").default_mass())
    assert plant.GetBodyByName("tool_mount").default_mass() == 0.0
    arm_text, tool_text = split_tool()
    assert "tool_tip" in tool_text and "tool_tip" not in arm_text


def test_the_nominal_model_stays_rigid():
    rigid, compliant = MakeClampStation(StationConfig()), MakeClampStation(_compliant())
    assert not compliant.kinematics.plant.HasJointNamed(TOOL_COMPLIANCE_JOINT)
    assert np.allclose(compliant.joint_stiffness_Nm_per_rad, rigid.joint_stiffness_Nm_per_rad)
    assert np.allclose(compliant.nominal_joint_stiffness(), rigid.nominal_joint_stiffness())
    assert np.allclose(compliant.initial_joint_angles, rigid.initial_joint_angles)


def test_a_pivot_behind_the_tool_s_root_is_refused():
    with pytest.raises(ScenarioError, match="station.arm.tool_contact_pivot_m"):
        MakeClampStation(_compliant(pivot_m=0.07))


def test_a_moment_at_the_contact_turns_the_tool_by_the_arm_s_and_the_spring_s_compliance():
    """Pivot at the contact: a moment T about y turns the tool by T (c_arm + c), c_arm the
    arm's rotational compliance at the tool, the (3, 3) entry of J K^-1 J^T (nominal
    kinematics and joint stiffnesses: 0.0026 rad/(N m)); a force at the contact passes
    through the pivot, so the thesis's stiffness probes do not see the spring."""
    rigid = MakeClampStation(StationConfig())
    J = rigid.kinematics.jacobian(rigid.initial_joint_angles)
    c_arm = (J @ np.diag(1.0 / rigid.joint_stiffness_Nm_per_rad) @ J.T)[2, 2]
    moment = 0.05
    assert _moment_probe(StationConfig(), moment) == pytest.approx(moment * c_arm, rel=0.02)
    assert _moment_probe(_compliant(), moment) == pytest.approx(moment * (c_arm + COMPLIANCE), rel=0.01)
    across = np.array([0.0, 0.0, -1.0])
    assert _probe(_compliant(), "tool", across, 2.0).stiffness_N_per_mm == pytest.approx(
        _probe(StationConfig(), "tool", across, 2.0).stiffness_N_per_mm, rel=2e-3)


def test_the_probe_measures_the_compliance_in_series_with_the_arm():
    """Pivot at the tool's root on the sensor face, L = 60 mm behind the contact.
    A force F across the tool at the contact turns the spring by F L / k_rot and moves
    the contact by F L^2 / k_rot on top of the arm's own deflection: 1 / k = 1 / k_arm +
    L^2 / k_rot (k_rot / L^2 = 13.9 N/mm here, against the arm's 6.3 N/mm).  A force along
    the tool axis passes through the joint's axis and does not turn it."""
    across, normal = np.array([0.0, 0.0, -1.0]), np.array([1.0, 0.0, 0.0])
    arm_shear = _probe(StationConfig(), "tool", across, 2.0).stiffness_N_per_mm
    arm_normal = _probe(StationConfig(), "tool", normal, 2.0).stiffness_N_per_mm
    spring_N_per_mm = 1.0 / COMPLIANCE / LEVER_M**2 * 1e-3
    expected = 1.0 / (1.0 / arm_shear + 1.0 / spring_N_per_mm)
    shear = _probe(_compliant(LEVER_M), "tool", across, 2.0).stiffness_N_per_mm
    assert shear == pytest.approx(expected, rel=5e-3)
    assert shear < 0.75 * arm_shear
    assert _probe(_compliant(LEVER_M), "tool", normal, 2.0).stiffness_N_per_mm == pytest.approx(
        arm_normal, rel=2e-3)
