"""Message conversion for Drake's Kinova LCM protocol, plain functions: the joint mapping
between the arm's joints and the station's (``robot.station_joints``, ``robot.joint_signs``,
``robot.joint_offsets_rad``), the wrench between the F/T sensor's reading and the station's
[F_z, F_x, T_y] (``contact_wrench``, ``sensor_reading``: the tool's weight removed or added
at the measured pose), and the ``lcmt_jaco_command`` messages.
"""

from __future__ import annotations

import numpy as np
from drake import lcmt_jaco_command
from pydrake.math import RollPitchYaw, RotationMatrix

from drake_clamp.scenario import RobotConfig
from drake_clamp.station.arm import ArmKinematics

GRAVITY_W = np.array([0.0, 0.0, -9.81])  # m/s^2, the plant's default gravity
PLANAR = [2, 0, 4]  # the station's F_z, F_x, T_y among [F_x, F_y, F_z, T_x, T_y, T_z]


def station_angles(q_robot, robot: RobotConfig) -> np.ndarray:
    """The station's 3 joint angles from the arm's ``num_joints`` (rad)."""
    q = np.asarray(q_robot, dtype=float)
    index = np.asarray(robot.station_joints) - 1
    return np.asarray(robot.joint_signs) * q[index] + np.asarray(robot.joint_offsets_rad)


def robot_angles(theta, robot: RobotConfig, others=None) -> np.ndarray:
    """The arm's ``num_joints`` angles with the station's at ``theta`` and the others at
    ``others`` (default 0): the inverse of ``station_angles``."""
    q = np.zeros(robot.num_joints) if others is None else np.array(others, dtype=float)
    index = np.asarray(robot.station_joints) - 1
    q[index] = (np.asarray(theta, dtype=float) - robot.joint_offsets_rad) / np.asarray(robot.joint_signs)
    return q


def robot_velocities(v_station, robot: RobotConfig) -> np.ndarray:
    """The arm's ``num_joints`` joint velocities: the station's 3 mapped, 0 elsewhere."""
    v = np.zeros(robot.num_joints)
    v[np.asarray(robot.station_joints) - 1] = np.asarray(robot.joint_signs) * np.asarray(v_station)
    return v


def station_velocities(v_robot, robot: RobotConfig) -> np.ndarray:
    """The station's 3 joint velocities from the arm's."""
    v = np.asarray(v_robot, dtype=float)
    return np.asarray(robot.joint_signs) * v[np.asarray(robot.station_joints) - 1]


def _sensor_geometry(robot: RobotConfig):
    R_ST = RollPitchYaw(robot.sensor_to_contact_rpy_rad).ToRotationMatrix().matrix()
    return (R_ST, np.asarray(robot.contact_position_m, dtype=float),
            np.asarray(robot.tool_center_of_mass_m, dtype=float), float(robot.tool_mass_kg))


def contact_rotation(kinematics: ArmKinematics, theta) -> np.ndarray:
    """R_WT, the tool-contact frame's orientation in the world at the station's angles
    (the planar arm: a rotation about world y by the tool's pitch + pi/2)."""
    pitch = kinematics.tool_pose(theta)[2]
    return RotationMatrix.MakeYRotation(pitch + np.pi / 2).matrix()


def contact_wrench6(reading, R_WT, robot: RobotConfig) -> np.ndarray:
    """[F_x, F_y, F_z, T_x, T_y, T_z] (N, N m) the tool applies to the workpiece, at the
    tool-contact frame T's origin, in T, from a sensor ``reading`` [fx, fy, fz, tx, ty, tz]
    (the tool's load on the sensor at S, in S) with the tool's weight removed at the
    orientation ``R_WT``."""
    R_ST, p, c, m = _sensor_geometry(robot)
    reading = np.asarray(reading, dtype=float)
    g_S = (R_WT @ R_ST.T).T @ GRAVITY_W
    f_c = reading[:3] - m * g_S  # the contact's load on the tool, at S
    tau_c = reading[3:] - np.cross(c, m * g_S)
    f_push = R_ST.T @ -f_c
    tau_push = R_ST.T @ -(tau_c - np.cross(p, f_c))  # about the contact point
    return np.r_[f_push, tau_push]


def contact_wrench(reading, R_WT, robot: RobotConfig) -> np.ndarray:
    """[F_z, F_x, T_y] (N, N, N m) of ``contact_wrench6``: the station's channels."""
    return contact_wrench6(reading, R_WT, robot)[PLANAR]



def sensor_reading(wrench, R_WT, robot: RobotConfig, bias=None) -> np.ndarray:
    """The inverse of ``contact_wrench``: what the sensor reads (``bias`` added, 6) when the
    tool applies ``wrench`` = [F_z, F_x, T_y] (and nothing else) at orientation ``R_WT``."""
    R_ST, p, c, m = _sensor_geometry(robot)
    F_z, F_x, T_y = np.asarray(wrench, dtype=float)
    g_S = (R_WT @ R_ST.T).T @ GRAVITY_W
    f_c = -(R_ST @ np.array([F_x, 0.0, F_z]))
    tau_c = -(R_ST @ np.array([0.0, T_y, 0.0])) + np.cross(p, f_c)
    out = np.r_[f_c + m * g_S, tau_c + np.cross(c, m * g_S)]
    return out if bias is None else out + np.asarray(bias, dtype=float)


def zero_command(robot: RobotConfig, utime: int, q_robot=None) -> lcmt_jaco_command:
    """An ``lcmt_jaco_command`` of zero joint and finger velocities."""
    return jaco_command(robot, utime, np.zeros(robot.num_joints), q_robot)


def jaco_command(robot: RobotConfig, utime: int, v_robot, q_robot=None) -> lcmt_jaco_command:
    msg = lcmt_jaco_command()
    msg.utime = int(utime)
    msg.num_joints = robot.num_joints
    msg.joint_position = [float(x) for x in (np.zeros(robot.num_joints) if q_robot is None
                                             else q_robot)]
    msg.joint_velocity = [float(x) for x in v_robot]
    msg.num_fingers = robot.num_fingers
    msg.finger_position = [0.0] * robot.num_fingers
    msg.finger_velocity = [0.0] * robot.num_fingers
    return msg
