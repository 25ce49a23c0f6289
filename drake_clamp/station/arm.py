"""The planar MICO arm model: loading it, and the arm-only kinematics a controller may use.

The arm-only plant (arm + F/T sensor + tool, no beam) is what the real robot's API offers a
controller: forward kinematics and the Jacobian at the measured joint angles.  It is also the
model of Kinova's gravity compensation.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable, ModelInstanceIndex
from scipy.optimize import least_squares

ARM_JOINTS = ("shoulder", "elbow", "wrist_pitch")
TOOL_FRAME = "tool_tip"
SENSOR_JOINT = "ft_sensor_weld"
ARM_URL = "package://drake_clamp/mico_planar.sdf"


def models_dir() -> Path:
    """The folder with ``package.xml``: inside the installed package, or the source tree's."""
    installed = Path(str(resources.files("drake_clamp"))) / "models"
    if (installed / "package.xml").is_file():
        return installed
    source = Path(__file__).resolve().parents[2] / "models"
    if (source / "package.xml").is_file():
        return source
    raise FileNotFoundError("drake_clamp models (package.xml) not found; reinstall drake-clamp")


def add_arm(plant: MultibodyPlant) -> ModelInstanceIndex:
    """Parses the arm into ``plant`` through the project's own package.xml (nothing is fetched
    from the network) and welds its base to the world at the origin."""
    parser = Parser(plant)
    parser.package_map().AddPackageXml(str(models_dir() / "package.xml"))
    (arm,) = parser.AddModels(url=ARM_URL)
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base", arm))
    return arm


def tool_pose_from_transform(X_WT: RigidTransform) -> np.ndarray:
    """[x, z, pitch] of the tool-contact frame in the world: position (m) and pitch (rad),
    the rotation about world y away from the pose whose tool axis points along +x."""
    R = X_WT.rotation().matrix()
    p = X_WT.translation()
    return np.array([p[0], p[2], np.arctan2(R[0, 2], R[2, 2]) - np.pi / 2])


class ArmKinematics:
    """Forward kinematics, planar Jacobian and pose solving of the arm alone.

    The planar Jacobian J(theta) maps joint-angle changes to tool-frame displacements
    dP = [dz, dx, dtheta_y] (thesis Eq. 4.3): z along the tool axis, x across it in the arm's
    plane, theta_y about the tool's y axis (= world y).  Lengths in m, angles in rad.
    """

    def __init__(self):
        self.plant = MultibodyPlant(0.0)
        self.arm = add_arm(self.plant)
        self.plant.Finalize()
        self._context = self.plant.CreateDefaultContext()  # scratch workspace, not state
        self.tool_frame = self.plant.GetFrameByName(TOOL_FRAME, self.arm)

    def _set(self, q) -> None:
        self.plant.SetPositions(self._context, np.asarray(q, dtype=float))

    def tool_pose(self, q) -> np.ndarray:
        """[x, z, pitch] of the tool tip in the world at joint angles q."""
        self._set(q)
        return tool_pose_from_transform(self.tool_frame.CalcPoseInWorld(self._context))

    def jacobian(self, q) -> np.ndarray:
        """3x3 planar Jacobian in the tool frame: rows dz, dx, dtheta_y; columns joints."""
        self._set(q)
        J_W = self.plant.CalcJacobianSpatialVelocity(
            self._context, JacobianWrtVariable.kQDot, self.tool_frame, np.zeros(3),
            self.plant.world_frame(), self.plant.world_frame())
        R_TW = self.tool_frame.CalcPoseInWorld(self._context).rotation().inverse().matrix()
        w_T = R_TW @ J_W[:3]
        v_T = R_TW @ J_W[3:]
        return np.vstack([v_T[2], v_T[0], w_T[1]])

    def mass_matrix(self, q) -> np.ndarray:
        """Mass matrix (kg m^2) of the arm and tool alone at q."""
        self._set(q)
        return self.plant.CalcMassMatrix(self._context)

    def solve_pose(self, target: np.ndarray) -> np.ndarray:
        """Joint angles that put the tool tip at ``target`` = [x, z, pitch] (elbow up).

        Raises ValueError when no joint angles within the limits reach it."""
        lower = self.plant.GetPositionLowerLimits()
        upper = self.plant.GetPositionUpperLimits()
        best = None
        for guess in ([-1.2, 1.8, -0.6], [-0.6, 1.2, -0.6], [-1.6, 2.4, -0.8]):
            result = least_squares(lambda q: self.tool_pose(q) - target, guess,
                                   bounds=(lower, upper), xtol=1e-15, ftol=1e-15, gtol=1e-15)
            if best is None or result.cost < best.cost:
                best = result
            if result.cost < 1e-20 and result.x[1] > 0:
                return result.x
        error = np.abs(self.tool_pose(best.x) - target)
        if error.max() > 1e-7:
            raise ValueError(f"tool pose {np.round(target, 4).tolist()} is out of the arm's reach "
                             f"(closest miss {error.max():.3g})")
        return best.x


def joint_stiffness_for_tool_stiffness(jacobian: np.ndarray, normal_N_per_m: float,
                                       shear_N_per_m: float) -> np.ndarray:
    """Joint stiffnesses [k_shoulder, k_elbow, k_wrist] (N m/rad) that give the tool tip the
    requested translational stiffness along the tool normal (z) and across it (x).

    The tool-tip compliance under a pure force is C = J K^-1 J^T; with c_i = 1/k_i its
    diagonal is linear in c.  The elbow and the wrist share one stiffness, so C_zz and C_xx
    give two linear equations in (c_shoulder, c_elbow_wrist).  Raises ValueError when
    the targets need a negative compliance (no joint stiffness can give them at this pose).
    """
    J = np.asarray(jacobian)
    A = np.array([[J[0, 0] ** 2, J[0, 1] ** 2 + J[0, 2] ** 2],
                  [J[1, 0] ** 2, J[1, 1] ** 2 + J[1, 2] ** 2]])
    c = np.linalg.solve(A, [1.0 / normal_N_per_m, 1.0 / shear_N_per_m])
    if np.any(c <= 0):
        raise ValueError("tool stiffness targets cannot be met by positive joint stiffnesses "
                         f"at this pose (compliances {c})")
    return np.array([1.0 / c[0], 1.0 / c[1], 1.0 / c[1]])
