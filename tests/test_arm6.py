"""The six-joint MICO (models/mico_6dof.sdf, drake_clamp.station.arm6): the model parses
with Kinova's published joints, its plant's kinematics equal the DH chain, and at the planar
pose its in-plane calibration agrees with the planar station's (docs/spatial.md)."""

import math

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable

from drake_clamp.station import arm6

# The planar station's measured calibration (docs/station.md, "Measured figures";
# tests/test_discretization.py pins it).
PLANAR_N_PER_MM = {"normal": 5.178, "shear": 6.291}


@pytest.fixture(scope="module")
def plant():
    plant = MultibodyPlant(0.0)
    arm = arm6.add_arm6(plant)
    plant.Finalize()
    return plant, arm


def test_the_sdf_parses_with_six_revolute_joints_and_the_published_limits(plant):
    plant, arm = plant
    assert plant.num_positions() == plant.num_velocities() == 6
    assert plant.num_actuators() == 6
    for name in arm6.ARM6_JOINTS:
        joint = plant.GetJointByName(name, arm)
        assert joint.type_name() == "revolute"
        lower, upper = joint.position_lower_limits()[0], joint.position_upper_limits()[0]
        if name in arm6.JOINT_LIMITS_RAD:
            assert (lower, upper) == pytest.approx(arm6.JOINT_LIMITS_RAD[name], abs=1e-12)
        else:
            assert math.isinf(lower) and math.isinf(upper)
    # Kinova's 50-310 deg and 35-325 deg on joints 2 and 3, in DH angles.
    assert np.degrees(arm6.JOINT_LIMITS_RAD["joint_2"]) == pytest.approx([-40.0, 220.0])
    assert np.degrees(arm6.JOINT_LIMITS_RAD["joint_3"]) == pytest.approx([125.0, 415.0])
    effort = [plant.GetJointActuatorByName(n, arm).effort_limit() for n in arm6.ARM6_JOINTS]
    assert effort == [40, 40, 40, 20, 20, 20]


def test_the_plant_kinematics_equal_the_dh_chain(plant):
    plant, arm = plant
    context = plant.CreateDefaultContext()
    frame = plant.GetFrameByName(arm6.TOOL_FRAME, arm)
    rng = np.random.default_rng(7)
    for q in [np.zeros(6), arm6.planar_pose(), *rng.uniform(-math.pi, math.pi, (5, 6))]:
        plant.SetPositions(context, q)
        X = frame.CalcPoseInWorld(context).GetAsMatrix4()
        assert np.abs(X[:3, 3] - arm6.forward_kinematics(q)[:3, 3]).max() < 1e-9
        assert np.abs(X[:3, :3] - arm6.forward_kinematics(q)[:3, :3]).max() < 1e-9
        # The plant's spatial Jacobian of the tool tip, re-expressed in the tool frame.
        J_W = plant.CalcJacobianSpatialVelocity(context, JacobianWrtVariable.kV, frame,
                                                np.zeros(3), plant.world_frame(),
                                                plant.world_frame())
        R_TW = X[:3, :3].T
        J_T = np.vstack([R_TW @ J_W[3:], R_TW @ J_W[:3]])
        assert np.abs(J_T - arm6.jacobian(q)).max() < 1e-9


def test_the_dh_table_is_kinovas():
    assert (arm6.D1, arm6.D2, arm6.D3, arm6.D4, arm6.D5, arm6.D6, arm6.E2) == (
        0.2755, 0.2900, 0.1233, 0.0741, 0.0741, 0.1600, 0.0070)
    # The toolbox's "ready" pose: the arm straight up, the curved wrist straight (z6 up);
    # its segments D4 and D5 then lean 30 deg (aa) off the vertical, so the hand stands
    # (D4 + D5) sin(aa) + e2 to the side: Kinova's physical lengths, through the DH table.
    X = arm6.forward_kinematics(np.radians([180, 90, 270, 180, 180, 0]))
    aa = arm6.WRIST_ANGLE_RAD
    assert X[:3, 2] == pytest.approx([0, 0, 1], abs=1e-12)
    assert X[2, 3] == pytest.approx(arm6.D1 + arm6.D2 + arm6.D3 + (arm6.D4 + arm6.D5) * math.cos(aa)
                                    + arm6.D6 + arm6.TOOL_OFFSET_M, abs=1e-12)
    assert abs(X[1, 3]) == pytest.approx((arm6.D4 + arm6.D5) * math.sin(aa) + arm6.E2, abs=1e-12)
    assert X[0, 3] == pytest.approx(0.0, abs=1e-12)


def test_the_planar_pose_puts_the_tool_where_the_planar_model_does():
    q = arm6.planar_pose()
    frames = arm6.joint_frames(q)
    for i in (1, 2):  # joints 2 and 3 turn about world y: the arm's plane is x-z
        assert abs(frames[i][:3, 2] @ [0, 1, 0]) == pytest.approx(1.0, abs=1e-12)
    X = arm6.forward_kinematics(q)
    assert X[[0, 2], 3] == pytest.approx(arm6.THESIS_TOOL_XZ_M, abs=1e-9)
    assert X[:3, :3] == pytest.approx(arm6.THESIS_TOOL_ROTATION, abs=1e-9)
    lower = [arm6.JOINT_LIMITS_RAD[n][0] for n in ("joint_2", "joint_3")]
    upper = [arm6.JOINT_LIMITS_RAD[n][1] for n in ("joint_2", "joint_3")]
    assert np.all(q[1:3] >= lower) and np.all(q[1:3] <= upper)


def test_the_cartesian_stiffness_is_the_inverse_compliance():
    q = arm6.planar_pose()
    J = arm6.jacobian(q)
    k = np.array([4000.0, 500.0, 3000.0, 2000.0, 1500.0, 1000.0])
    K = arm6.cartesian_stiffness(J, k)
    assert K == pytest.approx(K.T, rel=1e-9, abs=1e-6)
    assert K @ arm6.compliance(J, k) == pytest.approx(np.eye(6), abs=1e-8)
    # A pure force: the probe's stiffness is 1 / C_uu of the force block.
    C = np.linalg.inv(K)
    assert arm6.probe_stiffness(J, k, [0, 0, 1]) == pytest.approx(1 / C[2, 2], rel=1e-9)


def test_the_six_joint_calibration_agrees_with_the_planar_stations():
    """Within 2 % both ways: the joint stiffnesses and the Jacobian (the solve), and a static
    push on a MultibodyPlant of models/mico_6dof.sdf, against the planar station's measured
    5.178 / 6.291 N/mm."""
    summary = arm6.calibration()
    k = summary["joint_stiffness_Nm_per_rad"]
    assert k[1] < min(k[:1] + k[2:])  # the shoulder has its own, lower stiffness
    assert len(set(np.round(k[:1] + k[2:], 6))) == 1  # every other joint shares one
    for source in ("jacobian", "push"):
        assert summary[f"{source}_normal_N_per_mm"] == pytest.approx(PLANAR_N_PER_MM["normal"], rel=0.02)
        assert summary[f"{source}_shear_N_per_mm"] == pytest.approx(PLANAR_N_PER_MM["shear"], rel=0.02)


def test_the_calibrated_joints_give_the_thesis_stiffness_by_finite_differences():
    """Independent of ``arm6.jacobian`` and of the solve: the tool point's position Jacobian
    by central differences of the DH forward kinematics, and the compliance a pure force
    sees, u^T J_p K_q^-1 J_p^T u (the tool free to turn), along the tool (world +x) and
    across it (world -z), against the thesis's 5.17 / 6.30 N/mm (appendix B)."""
    q = arm6.planar_pose()
    k = np.array(arm6.calibration(simulate=False)["joint_stiffness_Nm_per_rad"])
    h = 1e-6
    J_p = np.column_stack([(arm6.forward_kinematics(q + h * e)[:3, 3]
                            - arm6.forward_kinematics(q - h * e)[:3, 3]) / (2 * h)
                           for e in np.eye(6)])
    C = J_p @ np.diag(1 / k) @ J_p.T
    for u, thesis_N_per_m in (([1.0, 0.0, 0.0], 5170.0), ([0.0, 0.0, -1.0], 6300.0)):
        u = np.array(u)
        assert 1 / (u @ C @ u) == pytest.approx(thesis_N_per_m, rel=1e-6)
