"""Arm kinematics: the planar Jacobian, pose solving and the joint-stiffness design."""

import numpy as np
import pytest
from pydrake.multibody.tree import JacobianWrtVariable

from drake_clamp.station import arm
from drake_clamp.station.arm import ArmKinematics, joint_stiffness_for_tool_stiffness


@pytest.fixture(scope="module")
def kinematics():
    return ArmKinematics()


def test_jacobian_matches_finite_differences_in_tool_frame(kinematics):
    q = np.array([-1.8, 0.9, 0.9])
    J = kinematics.jacobian(q)
    pitch = kinematics.tool_pose(q)[2]
    # Tool frame axes in world (x, z) coordinates: z_T = tool axis, x_T = shear axis.
    z_T = np.array([np.cos(pitch), -np.sin(pitch)])
    x_T = np.array([-np.sin(pitch), -np.cos(pitch)])
    h = 1e-7
    for i in range(3):
        dq = np.zeros(3)
        dq[i] = h
        d = (kinematics.tool_pose(q + dq) - kinematics.tool_pose(q - dq)) / (2 * h)
        assert J[0, i] == pytest.approx(d[:2] @ z_T, abs=1e-6)
        assert J[1, i] == pytest.approx(d[:2] @ x_T, abs=1e-6)
        assert J[2, i] == pytest.approx(d[2], abs=1e-6)
    assert np.allclose(J[2], 1.0)  # planar arm: every joint turns the tool by its own angle


def test_closed_form_jacobian_equals_the_plants_at_random_poses(kinematics):
    """The closed-form chain against MultibodyPlant's spatial-velocity Jacobian, expressed
    in the tool frame, anywhere in (and beyond) the joint range."""
    plant, context, tool = kinematics.plant, kinematics.plant.CreateDefaultContext(), \
        kinematics.tool_frame
    for q in np.random.default_rng(7).uniform(-3.0, 3.0, (20, 3)):
        plant.SetPositions(context, q)
        J_W = plant.CalcJacobianSpatialVelocity(context, JacobianWrtVariable.kQDot, tool,
                                                np.zeros(3), plant.world_frame(),
                                                plant.world_frame())
        R_TW = tool.CalcPoseInWorld(context).rotation().inverse().matrix()
        w_T, v_T = R_TW @ J_W[:3], R_TW @ J_W[3:]
        assert np.allclose(kinematics.jacobian(q), np.vstack([v_T[2], v_T[0], w_T[1]]),
                           atol=1e-12, rtol=0)


def test_closed_form_tool_pose_equals_the_plants_at_random_poses(kinematics):
    """``tool_pose`` (the closed-form chain) against the plant's forward kinematics."""
    from drake_clamp.station.arm import tool_pose_from_transform
    plant, context = kinematics.plant, kinematics.plant.CreateDefaultContext()
    for q in np.random.default_rng(11).uniform(-3.0, 3.0, (20, 3)):
        plant.SetPositions(context, q)
        exact = tool_pose_from_transform(kinematics.tool_frame.CalcPoseInWorld(context))
        pose = kinematics.tool_pose(q)
        assert np.allclose(pose[:2], exact[:2], atol=1e-12, rtol=0)
        # The pitch is one angle, whatever turn of 2 pi each form reports it in.
        assert abs(np.angle(np.exp(1j * (pose[2] - exact[2])))) < 1e-12


def test_the_newton_solve_from_a_neighbour_finds_the_least_squares_pose(kinematics):
    """``solve_pose_near`` from a neighbouring pose (a load path's step) reaches the
    target to 1e-13 and is the pose ``solve_pose`` finds; from a start that would end elbow
    down it falls back to ``solve_pose``."""
    target = np.array([0.2834, 0.715, 0.0])
    q_ls = kinematics.solve_pose(target)
    q = kinematics.solve_pose_near(target, q_ls + [0.01, -0.02, 0.015])
    assert np.abs(kinematics.tool_pose(q) - target).max() < 1e-13
    assert np.allclose(q, q_ls, atol=1e-8)
    mirrored = q_ls * [1.0, -1.0, 1.0]  # the elbow's other side
    assert kinematics.solve_pose_near(target, mirrored)[1] > 0


def test_solve_pose_reaches_target_and_refuses_the_unreachable(kinematics):
    target = np.array([0.2834, 0.715, 0.0])
    q = kinematics.solve_pose(target)
    assert np.allclose(kinematics.tool_pose(q), target, atol=1e-9)
    with pytest.raises(ValueError, match="out of the arm's reach"):
        kinematics.solve_pose(np.array([0.9, 0.9, 0.0]))


def test_solve_pose_solves_a_target_once_and_hands_out_copies(kinematics, monkeypatch):
    """The second solve of a target (by any ArmKinematics of the same model) is the first's
    answer without a least-squares solve; what the caller gets is its own copy."""
    target = np.array([0.2901, 0.7042, -0.05])
    first = kinematics.solve_pose(target)
    calls = []
    monkeypatch.setattr(ArmKinematics, "_solve_pose",
                        lambda self, t: calls.append(t) or np.zeros(3))
    first[:] = 99.0  # the caller's copy, not the stored one
    again = ArmKinematics().solve_pose(target.tolist())
    assert calls == [] and np.allclose(kinematics.tool_pose(again), target, atol=1e-9)
    # Another target is solved (here by the stand-in).
    assert np.array_equal(kinematics.solve_pose(target + [0.001, 0.0, 0.0]), np.zeros(3))
    assert len(calls) == 1
    # A full store drops its oldest solution first.
    monkeypatch.setattr(arm, "_SOLVED_POSES", {})
    monkeypatch.setattr(arm, "_SOLVED_POSES_MAX", 2)
    for dx in (0.0, 0.001, 0.002):
        kinematics.solve_pose(target + [dx, 0.0, 0.0])
    assert [key[1][0] for key in arm._SOLVED_POSES] == [target[0] + 0.001, target[0] + 0.002]


def test_joint_stiffness_gives_requested_tool_compliance():
    J = np.array([[0.3, -0.1, 0.0], [0.1, 0.3, 0.2], [1.0, 1.0, 1.0]])
    k = joint_stiffness_for_tool_stiffness(J, 5000.0, 6000.0)
    assert k[1] == k[2]
    C = J @ np.diag(1 / k) @ J.T
    assert C[0, 0] == pytest.approx(1 / 5000.0)
    assert C[1, 1] == pytest.approx(1 / 6000.0)


def test_joint_stiffness_refuses_impossible_targets():
    # Shoulder far from the tool tip horizontally: it alone makes the shear direction softer
    # than the target, so no positive stiffness can meet it.
    J = np.array([[0.14, -0.12, 0.0], [0.53, 0.40, 0.24], [1.0, 1.0, 1.0]])
    with pytest.raises(ValueError, match="cannot be met"):
        joint_stiffness_for_tool_stiffness(J, 5170.0, 6300.0)
