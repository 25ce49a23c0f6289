"""The six-joint Kinova MICO (Gen2, 6 DOF, curved 60-degree wrist): its published geometry,
Drake-free kinematics, its joint stiffnesses and the tool's 6x6 Cartesian stiffness (plain
NumPy; the plant helpers at the end, ``add_arm6``, ``set_servo_gains``, ``push_stiffness``,
import pydrake when called).  Docs: docs/spatial.md, "The six-joint MICO".

Geometry: Kinova's "DH Parameters of Mico" (v1.0.1, 2013), as transcribed in Peter Corke's
Robotics Toolbox (``mdl_mico.m``): D1 = 0.2755 m (base to shoulder), D2 = 0.2900 m (upper
arm), D3 = 0.1233 m (forearm), D4 = D5 = 0.0741 m (the two wrist segments), D6 = 0.1600 m
(wrist to the hand's end-effector point), e2 = 0.0070 m (the elbow's lateral offset) and the
wrist angle aa = 30 deg (successive wrist axes 2 aa = 60 deg apart).  Classic DH
(theta_i, d_i, a_i, alpha_i), frame i on link i, joint i turning about z_{i-1}:

    i   d_i      a_i   alpha_i
    1   D1       0     pi/2
    2   0        D2    pi
    3   -e2      0     pi/2
    4   -d4b     0     2 aa
    5   -d5b     0     2 aa
    6   -d6b     0     pi

with d4b = D3 + sin(aa)/sin(2aa) D4, d5b = sin(aa)/sin(2aa) (D4 + D5),
d6b = sin(aa)/sin(2aa) D5 + D6.  Joint angles here are the DH angles theta_i (no offsets).
On joints 1-3 Kinova's own angles are q1 = -theta1, q2 = theta2 + 90 deg, q3 = theta3 - 90 deg
(Kinova's DH document): the arm's upper arm and forearm stand straight up at Kinova's 180 deg
on joints 2 and 3, theta = (90, 270) deg here, as in the toolbox's "ready" pose
[180, 90, 270, 180, 180, 0] deg (tool straight up).  The wrist's angle offsets are not
used here.  Frame 6 is the hand's end-effector frame, its
z axis pointing out of the hand.  As on the planar model (models/mico_planar.sdf), the ATI
Mini45 (15.7 mm) sits there and the 3D-printed tool (60 mm) beyond it along z6: the
tool-contact frame T is frame 6 moved 75.7 mm along its z (z_T out of the tool, into the
workpiece).

``models/mico_6dof.sdf`` is this chain as an SDFormat model; a test checks that its forward
kinematics equals ``forward_kinematics`` here.
"""

from __future__ import annotations

import math

import numpy as np

D1, D2, D3, D4, D5, D6, E2 = 0.2755, 0.2900, 0.1233, 0.0741, 0.0741, 0.1600, 0.0070
WRIST_ANGLE_RAD = math.radians(30.0)  # aa
_R = math.sin(WRIST_ANGLE_RAD) / math.sin(2 * WRIST_ANGLE_RAD)
D4B = D3 + _R * D4
D5B = _R * (D4 + D5)
D6B = _R * D5 + D6
FT_SENSOR_M = 0.0157  # ATI Mini45 height, as models/mico_planar.sdf
TOOL_M = 0.060  # the 3D-printed tool, as models/mico_planar.sdf
TOOL_OFFSET_M = FT_SENSOR_M + TOOL_M  # frame 6 to the tool-contact frame, along z6

# (d, a, alpha) per joint; theta is the joint angle.
DH_TABLE = ((D1, 0.0, math.pi / 2),
            (0.0, D2, math.pi),
            (-E2, 0.0, math.pi / 2),
            (-D4B, 0.0, 2 * WRIST_ANGLE_RAD),
            (-D5B, 0.0, 2 * WRIST_ANGLE_RAD),
            (-D6B, 0.0, math.pi))

ARM6_JOINTS = tuple(f"joint_{i}" for i in range(1, 7))
ARM6_URL = "package://drake_clamp/mico_6dof.sdf"
TOOL_FRAME = "tool_tip"
SENSOR_JOINT = "ft_sensor_weld"

# Kinova's published ranges of joints 2 and 3 (kinova-ros m1n6s300.xacro: 50-310 deg and
# 35-325 deg in Kinova's angles), as DH angles; joints 1, 4, 5 and 6 turn without limit.
JOINT_LIMITS_RAD = {"joint_2": (math.radians(50 - 90), math.radians(310 - 90)),
                    "joint_3": (math.radians(35 + 90), math.radians(325 + 90))}

# Which of Kinova's actuators drives each joint: KA-75+ (large) on joints 1-3, KA-58 (small)
# on joints 4-6.
ACTUATOR_CLASS = ("KA-75+", "KA-75+", "KA-75+", "KA-58", "KA-58", "KA-58")


def dh_transform(theta: float, d: float, a: float, alpha: float) -> np.ndarray:
    """Classic DH: Rz(theta) Tz(d) Tx(a) Rx(alpha), 4x4."""
    ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
    return np.array([[ct, -st * ca, st * sa, a * ct],
                     [st, ct * ca, -ct * sa, a * st],
                     [0.0, sa, ca, d],
                     [0.0, 0.0, 0.0, 1.0]])


def joint_frames(q) -> list[np.ndarray]:
    """Frames 0..6 (4x4, in the base frame = world) at DH angles q; joint i turns about the
    z axis of frame i-1."""
    frames = [np.eye(4)]
    for theta, (d, a, alpha) in zip(np.asarray(q, dtype=float), DH_TABLE):
        frames.append(frames[-1] @ dh_transform(theta, d, a, alpha))
    return frames


def _tool_frame(frame6: np.ndarray) -> np.ndarray:
    """X_WT from frame 6: moved ``TOOL_OFFSET_M`` along its z."""
    X = frame6.copy()
    X[:3, 3] += TOOL_OFFSET_M * X[:3, 2]
    return X


def forward_kinematics(q) -> np.ndarray:
    """X_WT (4x4): the tool-contact frame in the world (the base frame) at DH angles q."""
    return _tool_frame(joint_frames(q)[-1])


def jacobian(q) -> np.ndarray:
    """The 6x6 geometric Jacobian of the tool-contact frame T, in T: rows
    [v_x, v_y, v_z, w_x, w_y, w_z] (the velocity of T's origin and T's angular velocity,
    both expressed in T), columns the joints; m/rad and 1.

    The frames once and the six cross products z_i x (p_T - p_i) column-wise (controllers
    evaluate it every command period; ``np.cross``'s own arithmetic, without its overhead)."""
    frames = np.stack(joint_frames(q))
    X_WT = _tool_frame(frames[6])
    z, p = frames[:6, :3, 2], frames[:6, :3, 3]  # joint i's axis and origin (frame i-1)
    r = X_WT[:3, 3] - p
    z0, z1, z2, r0, r1, r2 = z[:, 0], z[:, 1], z[:, 2], r[:, 0], r[:, 1], r[:, 2]
    linear = np.array([z1 * r2 - z2 * r1, z2 * r0 - z0 * r2, z0 * r1 - z1 * r0])
    R_TW = X_WT[:3, :3].T
    return np.vstack([R_TW @ linear, R_TW @ z.T])


def cartesian_stiffness(J: np.ndarray, joint_stiffness) -> np.ndarray:
    """The tool's 6x6 Cartesian stiffness K_x = J^-T K_q J^-1 at a non-singular pose.

    ``J`` from ``jacobian`` (tool-contact frame T); K_q = diag(joint_stiffness), N m/rad.
    K_x maps a small displacement of T, [dp; dtheta] in T (m, rad), to the restoring wrench
    at T's origin, [F_x, F_y, F_z, T_x, T_y, T_z] in T (N, N m): rows and columns in that
    order (N/m, N/rad, N m/m, N m/rad).  The stiffness a probe measures along a direction u
    under a pure force (the tool free to turn) is 1 / (u^T C u) with the compliance
    C = K_x^-1 = J K_q^-1 J^T restricted to the force block; see ``probe_stiffness``."""
    J = np.asarray(J, dtype=float)
    J_inv = np.linalg.inv(J)
    return J_inv.T @ np.diag(np.asarray(joint_stiffness, dtype=float)) @ J_inv


def compliance(J: np.ndarray, joint_stiffness) -> np.ndarray:
    """C = J K_q^-1 J^T (6x6, tool-contact frame): the displacement of T per unit wrench;
    defined at singular poses too."""
    J = np.asarray(J, dtype=float)
    return J @ np.diag(1.0 / np.asarray(joint_stiffness, dtype=float)) @ J.T


def probe_stiffness(J: np.ndarray, joint_stiffness, direction_T) -> float:
    """N/m: a force along the unit vector ``direction_T`` (in T) at T's origin, no torque,
    over T's displacement along it: what ``experiments/calibration.py`` measures."""
    u = np.asarray(direction_T, dtype=float)
    return 1.0 / float(u @ compliance(J, joint_stiffness)[:3, :3] @ u)


SHOULDER = 1  # index of joint 2, the only joint with a stiffness of its own


def joint_stiffness_for_tool_stiffness(J: np.ndarray, normal_N_per_m: float,
                                       shear_N_per_m: float) -> np.ndarray:
    """Per-joint stiffnesses (N m/rad, joints 1-6) that give the tool-contact frame the
    requested translational stiffness along the tool (z_T) and across it in the arm's plane
    (x_T), under pure forces.

    The planar station's rule (``arm.joint_stiffness_for_tool_stiffness``) on six joints:
    the shoulder (joint 2), which carries the largest moments, has its own stiffness and every
    other joint shares one.  The planar rule gives the elbow (a KA-75+) and the wrist pitch (a
    KA-58) one stiffness, the actuator's whatever its size; joints 1, 4 and 6 (the
    out-of-plane joints: base yaw, a KA-75+, and the wrist's KA-58s) take that same actuator
    stiffness, an assumption (Kinova publishes no joint stiffness).  C_zz and C_xx are then
    linear in the two compliances (c_shoulder, c_shared).  Raises ValueError when they come
    out negative."""
    J = np.asarray(J, dtype=float)
    others = [i for i in range(6) if i != SHOULDER]
    A = np.array([[J[2, SHOULDER] ** 2, float(np.sum(J[2, others] ** 2))],
                  [J[0, SHOULDER] ** 2, float(np.sum(J[0, others] ** 2))]])
    c = np.linalg.solve(A, [1.0 / normal_N_per_m, 1.0 / shear_N_per_m])
    if np.any(c <= 0):
        raise ValueError("tool stiffness targets cannot be met by positive joint stiffnesses "
                         f"at this pose (compliances {c})")
    k = np.full(6, 1.0 / c[1])
    k[SHOULDER] = 1.0 / c[0]
    return k


# The thesis's pose (the planar station's initial pose for the calibration location, 415 mm):
# the tool-contact frame at world x = 0.220425 m, z = 0.575 m, its z axis along world +x
# (normal to the guide) and its y axis along world y (the planar model's, ArmKinematics).
THESIS_TOOL_XZ_M = (0.220425, 0.575)
THESIS_TOOL_ROTATION = np.column_stack([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
# The wrist's branch (theta4, theta5, theta6 near these, deg) of the two the curved wrist
# offers with joint 1 at 0: the one that leaves the tool nearer the arm's plane.
_WRIST_GUESS_RAD = np.radians([12.0, 134.0, 12.0])


def planar_pose(tool_xz_m=THESIS_TOOL_XZ_M, rotation=THESIS_TOOL_ROTATION,
                wrist_guess=_WRIST_GUESS_RAD) -> np.ndarray:
    """DH angles that pose the six-joint arm as the planar model is posed: joint 1 at 0, so
    joints 2 and 3 turn about world y and the upper arm and forearm lie in the world x-z
    plane (the planar model's plane), and the tool-contact frame at world (x, z) =
    ``tool_xz_m`` with the orientation ``rotation`` (default the thesis's pose).

    The MICO's wrist is not planar: no wrist joint's axis can be parallel to joints 2 and 3
    (joint 5 stays at least 30 deg from them), so the tool's pitch in the plane takes joints
    4, 5 and 6 together, and the tool-contact frame sits off the arm's plane by a lateral
    offset the wrist sets (``forward_kinematics(q)[1, 3]``, 65.5 mm at the thesis's pose);
    the station puts the base that far to the side.  Five joints, five conditions (x, z and
    the orientation); raises ValueError when no solution within the limits is found."""
    from scipy.optimize import least_squares

    target = np.asarray(tool_xz_m, dtype=float)
    R = np.asarray(rotation, dtype=float)
    lower = np.array([JOINT_LIMITS_RAD.get(n, (-np.inf, np.inf))[0] for n in ARM6_JOINTS])
    upper = np.array([JOINT_LIMITS_RAD.get(n, (-np.inf, np.inf))[1] for n in ARM6_JOINTS])

    def residual(x):
        X = forward_kinematics(np.concatenate([[0.0], x]))
        return np.concatenate([X[[0, 2], 3] - target, 0.1 * (X[:3, :3] - R).ravel()])

    best = None
    for shoulder, elbow in ((2.5, 6.5), (2.2, 6.0), (2.8, 6.8)):
        guess = np.concatenate([[shoulder, elbow], wrist_guess])
        result = least_squares(residual, guess, bounds=(lower[1:], upper[1:]),
                               xtol=1e-15, ftol=1e-15, gtol=1e-15)
        if best is None or result.cost < best.cost:
            best = result
        if result.cost < 1e-24:
            break
    if np.abs(residual(best.x)).max() > 1e-9:
        raise ValueError(f"the six-joint arm cannot reach tool (x, z) = {target.tolist()} m "
                         f"in the planar model's plane (closest miss {np.abs(residual(best.x)).max():.3g})")
    return np.concatenate([[0.0], best.x])


def add_arm6(plant, X_WB=None):
    """Parses models/mico_6dof.sdf into ``plant`` through the project's package.xml and
    welds its base to the world at ``X_WB`` (a RigidTransform; default the origin).  The SDF's
    effort limits give each joint an actuator named after it (``joint_1`` .. ``joint_6``)."""
    from drake_clamp.station.arm import add_arm

    return add_arm(plant, ARM6_URL, X_WB)


def set_servo_gains(plant, arm, joint_stiffness, q, damping_ratio: float = 0.7) -> None:
    """The planar station's series-elastic servos on six joints (before Finalize): each
    joint's actuator a PD controller of stiffness k_i (N m/rad) and damping
    2 zeta sqrt(k_i M_ii(q)), M the arm's own mass matrix at q (``ArmConfig.joint_damping_ratio``
    is the planar station's zeta, 0.7)."""
    from pydrake.multibody.plant import MultibodyPlant
    from pydrake.multibody.tree import PdControllerGains

    alone = MultibodyPlant(0.0)
    add_arm6(alone)
    alone.Finalize()
    context = alone.CreateDefaultContext()
    alone.SetPositions(context, np.asarray(q, dtype=float))
    M = alone.CalcMassMatrix(context)
    for i, name in enumerate(ARM6_JOINTS):
        k = float(joint_stiffness[i])
        d = 2.0 * damping_ratio * math.sqrt(k * M[i, i])
        plant.GetJointActuatorByName(name, arm).set_controller_gains(PdControllerGains(p=k, d=d))


def push_stiffness(joint_stiffness, q, direction_W, force_N: float = 2.0,
                   time_step_s: float = 0.005, settle_s: float = 1.0, hold_s: float = 6.0,
                   average_s: float = 1.0) -> float:
    """N/m: a static push on a MultibodyPlant of the six-joint arm, as
    ``experiments/calibration.py`` probes the planar station: the arm with its compliant
    servos (``set_servo_gains``) holding q, under gravity with Kinova's gravity compensation
    (an inverse-dynamics feed-forward on the arm's own model), in a discrete plant (SAP, the
    station's 5 ms step); after ``settle_s`` a force ``force_N`` along the unit vector
    ``direction_W`` (world) at the tool-contact frame's origin; the steady displacement of
    that point along it (each position averaged over the last ``average_s``) divides the
    force."""
    from pydrake.multibody.math import SpatialForce
    from pydrake.multibody.plant import (AddMultibodyPlant, ExternallyAppliedSpatialForce,
                                         MultibodyPlant, MultibodyPlantConfig)
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.controllers import InverseDynamics
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource

    q = np.asarray(q, dtype=float)
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(MultibodyPlantConfig(
        time_step=time_step_s, discrete_contact_approximation="sap"), builder)
    arm = add_arm6(plant)
    set_servo_gains(plant, arm, joint_stiffness, q)
    plant.Finalize()
    plant.SetDefaultPositions(arm, q)
    model = MultibodyPlant(0.0)
    add_arm6(model)
    model.Finalize()
    gravity = builder.AddSystem(InverseDynamics(
        model, InverseDynamics.InverseDynamicsMode.kGravityCompensation))
    builder.Connect(plant.get_state_output_port(arm), gravity.get_input_port_estimated_state())
    builder.Connect(gravity.get_output_port_generalized_force(), plant.get_actuation_input_port(arm))
    setpoint = builder.AddSystem(ConstantVectorSource(np.concatenate([q, np.zeros(6)])))
    builder.Connect(setpoint.get_output_port(), plant.get_desired_state_input_port(arm))
    builder.ExportInput(plant.get_applied_spatial_force_input_port(), "external_force")
    diagram = builder.Build()

    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    force_port = diagram.get_input_port(0)
    force_port.FixValue(context, [])
    frame = plant.GetFrameByName(TOOL_FRAME, arm)
    direction = np.asarray(direction_W, dtype=float)
    simulator = Simulator(diagram, context)

    def settled_position(until):
        samples = []
        for t in np.arange(until - average_s, until + 1e-9, 0.05):
            simulator.AdvanceTo(t)
            samples.append(frame.CalcPoseInWorld(plant_context).translation())
        return np.mean(samples, axis=0)

    unloaded = settled_position(settle_s)
    applied = ExternallyAppliedSpatialForce()
    applied.body_index = frame.body().index()
    applied.p_BoBq_B = frame.GetFixedPoseInBodyFrame().translation()
    applied.F_Bq_W = SpatialForce(np.zeros(3), force_N * direction)
    force_port.FixValue(context, [applied])
    displacement = float(direction @ (settled_position(settle_s + hold_s) - unloaded))
    if not np.isfinite(displacement) or displacement <= 0:
        raise RuntimeError(f"six-joint push did not settle (displacement {displacement})")
    return force_N / displacement


def calibration(normal_N_per_m: float = 5170.0, shear_N_per_m: float = 6300.0,
                simulate: bool = True) -> dict:
    """The six-joint arm's in-plane calibration at the thesis's pose (``planar_pose``):
    the joint stiffnesses solved for the thesis's 5.17 / 6.30 N/mm, the tool's stiffness along
    the tool (world +x) and across it in the plane (world -z) from the joint stiffnesses and
    the Jacobian and, with ``simulate``, from a static push on the plant (``push_stiffness``),
    N/mm; the tool's 6x6 Cartesian stiffness (N/m, N/rad, N m/rad; tool-contact frame)."""
    q = planar_pose()
    J = jacobian(q)
    k = joint_stiffness_for_tool_stiffness(J, normal_N_per_m, shear_N_per_m)
    summary = {
        "joint_angles_deg": np.degrees(q).tolist(),
        "tool_lateral_offset_m": float(forward_kinematics(q)[1, 3]),
        "joint_stiffness_Nm_per_rad": k.tolist(),
        "jacobian_normal_N_per_mm": probe_stiffness(J, k, [0, 0, 1]) * 1e-3,
        "jacobian_shear_N_per_mm": probe_stiffness(J, k, [1, 0, 0]) * 1e-3,
        "tool_stiffness_N_per_m": cartesian_stiffness(J, k).tolist(),
    }
    if simulate:
        summary["push_normal_N_per_mm"] = push_stiffness(k, q, [1.0, 0.0, 0.0]) * 1e-3
        summary["push_shear_N_per_mm"] = push_stiffness(k, q, [0.0, 0.0, -1.0]) * 1e-3
    return summary


if __name__ == "__main__":  # python -m drake_clamp.station.arm6
    import json

    print(json.dumps(calibration(), indent=1))
