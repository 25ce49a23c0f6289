"""The planar MICO arm model: loading it, and the arm-only kinematics a controller may use.

The arm-only plant (arm + F/T sensor + tool, no beam) is what the real robot's API offers a
controller: forward kinematics and the Jacobian at the measured joint angles.  It is also the
model of Kinova's gravity compensation.
"""

from __future__ import annotations

import functools
import math
from importlib import resources
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex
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


# The planar model's links whose pose along their parent's x sets the parent's length:
# (link, the segment it ends) for the upper arm, the forearm and the wrist-to-flange.
_LINK_ENDS = ("forearm", "wrist", "ft_sensor")
_TOOL_LINK = "tool"


def planar_arm_text(link_length_errors_m=(0.0, 0.0, 0.0), tool_mass_factor: float = 1.0) -> str:
    """The planar model's SDF (models/mico_planar.sdf) with each of its three segments
    ``link_length_errors_m`` longer (m: upper arm 290 mm, forearm 200 mm, wrist-to-flange
    160 mm) and the tool's mass and inertia times ``tool_mass_factor``: a true arm drawn
    about the model (``scenario.world``)."""
    import xml.etree.ElementTree as ElementTree
    root = ElementTree.parse(models_dir() / "mico_planar.sdf").getroot()
    links = {link.get("name"): link for link in root.iter("link")}
    for name, error in zip(_LINK_ENDS, link_length_errors_m):
        pose = links[name].find("pose")
        values = [float(v) for v in pose.text.split()]
        values[0] += float(error)
        pose.text = " ".join(repr(v) for v in values)
    inertial = links[_TOOL_LINK].find("inertial")
    for element in [inertial.find("mass"), *inertial.find("inertia")]:
        element.text = repr(float(element.text) * float(tool_mass_factor))
    return ElementTree.tostring(root, encoding="unicode")


TOOL_COMPLIANCE_JOINT = "tool_contact_compliance"
_TOOL_MOUNT_LINK = "tool_mount"


def split_tool(model_text: str | None = None) -> tuple[str, str]:
    """The planar model's SDF (``model_text``, default models/mico_planar.sdf) cut at the
    tool's root, for a compliant tool: (the arm, whose sensor weld ``ft_sensor_weld`` now
    ends on a massless link ``tool_mount`` at the tool's pose on the sensor face; the tool,
    link ``tool`` with its frame ``tool_tip``, an SDF model ``mico_tool`` of its own).
    ``station.station`` joins the two by a revolute joint about y at the tool's root."""
    import xml.etree.ElementTree as ElementTree
    root = ElementTree.fromstring(model_text) if model_text is not None \
        else ElementTree.parse(models_dir() / "mico_planar.sdf").getroot()
    model = root.find("model")
    tool = next(link for link in model.findall("link") if link.get("name") == _TOOL_LINK)
    tip = next(frame for frame in model.findall("frame") if frame.get("name") == TOOL_FRAME)
    model.remove(tool)
    model.remove(tip)
    mount = ElementTree.SubElement(model, "link", name=_TOOL_MOUNT_LINK)
    pose = tool.find("pose")
    ElementTree.SubElement(mount, "pose", relative_to=pose.get("relative_to")).text = pose.text
    inertial = ElementTree.SubElement(mount, "inertial")
    ElementTree.SubElement(inertial, "mass").text = "0"
    moments = ElementTree.SubElement(inertial, "inertia")
    for name in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz"):
        ElementTree.SubElement(moments, name).text = "0"
    for joint in model.findall("joint"):
        if joint.get("name") == SENSOR_JOINT:
            joint.find("child").text = _TOOL_MOUNT_LINK
    tool.remove(pose)
    tip.set("attached_to", _TOOL_LINK)
    tool_model = ElementTree.Element("model", name="mico_tool")
    tool_model.extend([tool, tip])
    tool_sdf = ElementTree.Element("sdf", version=root.get("version"))
    tool_sdf.append(tool_model)
    return (ElementTree.tostring(root, encoding="unicode"),
            ElementTree.tostring(tool_sdf, encoding="unicode"))


def add_arm(plant: MultibodyPlant, url: str = ARM_URL,
            X_WB: RigidTransform | None = None, model_text: str | None = None) -> ModelInstanceIndex:
    """Parses the arm (``url``, default the planar model; or the SDF ``model_text``, for a
    drawn arm) into ``plant`` through the project's own package.xml (nothing is fetched from
    the network) and welds its base to the world at ``X_WB`` (default the origin)."""
    parser = Parser(plant)
    parser.package_map().AddPackageXml(str(models_dir() / "package.xml"))
    if model_text is None:
        model_text = _model_file_text(parser.package_map().ResolveUrl(url))
    (arm,) = parser.AddModelsFromString(model_text, "sdf")
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base", arm),
                     RigidTransform() if X_WB is None else X_WB)
    return arm


@functools.lru_cache(maxsize=None)
def _model_file_text(path: str) -> str:
    """A model file's text, read once per process.  Drake parses an SDFormat string in about
    1.5 ms and the same model from its file in about 55 ms (sdformat's per-file set-up, measured
    on the planar arm), and the stations parse the arm every time they are built."""
    return Path(path).read_text()


def tool_pose_from_transform(X_WT: RigidTransform) -> np.ndarray:
    """[x, z, pitch] of the tool-contact frame in the world: position (m) and pitch (rad),
    the rotation about world y away from the pose whose tool axis points along +x."""
    R = X_WT.rotation().matrix()
    p = X_WT.translation()
    return np.array([p[0], p[2], np.arctan2(R[0, 2], R[2, 2]) - np.pi / 2])


# ``ArmKinematics.solve_pose``'s solutions by (model text, target): a station's build solves
# its seat, and a reach check every location of a range, each about 10 ms of least squares.
# At most 10,000 (a drawn arm's text is about 5 kB), the oldest dropped first.
_SOLVED_POSES: dict[tuple, np.ndarray] = {}
_SOLVED_POSES_MAX = 10_000


class ArmKinematics:
    """Forward kinematics, planar Jacobian and pose solving of the arm alone.

    The planar Jacobian J(theta) maps joint-angle changes to tool-frame displacements
    dP = [dz, dx, dtheta_y] (thesis Eq. 4.3): z along the tool axis, x across it in the arm's
    plane, theta_y about the tool's y axis (= world y).  Lengths in m, angles in rad.
    """

    def __init__(self, model_text: str | None = None):
        """The model's arm, or the arm of the SDF ``model_text`` (``planar_arm_text``)."""
        self._model_text = model_text
        self.plant = MultibodyPlant(0.0)
        self.arm = add_arm(self.plant, model_text=model_text)
        self.plant.Finalize()
        self._context = self.plant.CreateDefaultContext()  # scratch workspace, not state
        self.tool_frame = self.plant.GetFrameByName(TOOL_FRAME, self.arm)
        self._planar = _PlanarChain(self.plant, self._context, self.tool_frame)

    def _set(self, q) -> None:
        self.plant.SetPositions(self._context, np.asarray(q, dtype=float))

    def tool_pose(self, q) -> np.ndarray:
        """[x, z, pitch] of the tool tip in the world at joint angles q, in closed form
        (``_PlanarChain``; a test checks it against the plant's own forward kinematics)."""
        return self._planar.tool_pose(np.asarray(q, dtype=float))

    def solve_pose_near(self, target: np.ndarray, q0) -> np.ndarray:
        """Joint angles that put the tool tip at ``target`` = [x, z, pitch], by Newton's
        method from ``q0`` on the closed-form kinematics (the neighbouring pose of a path:
        a few iterations); ``solve_pose`` where it does not converge within the joint limits
        or ends elbow down."""
        target = np.asarray(target, dtype=float)
        lower = self.plant.GetPositionLowerLimits()
        upper = self.plant.GetPositionUpperLimits()
        q = np.clip(np.asarray(q0, dtype=float), lower, upper)
        for _ in range(_NEWTON_ITERATIONS):
            residual = target - self._planar.tool_pose(q)
            if np.abs(residual).max() < _NEWTON_TOLERANCE:
                if np.all(q >= lower) and np.all(q <= upper) and q[1] > 0:
                    return q
                break
            q = q + np.linalg.solve(self._planar.world_jacobian(q), residual)
        return self.solve_pose(target)

    def jacobian(self, q) -> np.ndarray:
        """3x3 planar Jacobian in the tool frame: rows dz, dx, dtheta_y; columns joints.

        In closed form (``_PlanarChain``): controllers call it every command period, and it
        is several times cheaper than the plant's own Jacobian, which a test checks it
        against."""
        return self._planar.jacobian(np.asarray(q, dtype=float))

    def mass_matrix(self, q) -> np.ndarray:
        """Mass matrix (kg m^2) of the arm and tool alone at q."""
        self._set(q)
        return self.plant.CalcMassMatrix(self._context)

    def solve_pose(self, target: np.ndarray) -> np.ndarray:
        """Joint angles that put the tool tip at ``target`` = [x, z, pitch] (elbow up).

        Raises ValueError when no joint angles within the limits reach it.  A pure function
        of the arm's model and the target, solved once per process (``_SOLVED_POSES``)."""
        key = (self._model_text, tuple(np.asarray(target, dtype=float).tolist()))
        q = _SOLVED_POSES.get(key)
        if q is None:
            q = self._solve_pose(np.asarray(target, dtype=float))
            if len(_SOLVED_POSES) >= _SOLVED_POSES_MAX:  # the oldest goes
                _SOLVED_POSES.pop(next(iter(_SOLVED_POSES)))
            _SOLVED_POSES[key] = q
        return q.copy()

    def _solve_pose(self, target: np.ndarray) -> np.ndarray:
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


# Newton's method on the closed-form kinematics (``ArmKinematics.solve_pose_near``): it
# converges quadratically from a neighbouring pose; 1e-13 is a few ulps of a metre and a
# radian, under the 1e-9 the least-squares solve accepts.
_NEWTON_ITERATIONS = 20
_NEWTON_TOLERANCE = 1e-13


class _PlanarChain:
    """The arm as a serial chain of revolute joints about world y, read off the plant at
    q = 0: each joint's origin and axis sign s_j (+1 about +y), and the tool frame.  At q,
    link k (joint k to joint k+1, or to the tool tip) turns by phi_k = sum_{i <= k} s_i q_i
    about y, and so does the tool frame.  The Jacobian's column j is s_j (y x (p_T - p_j))
    for the tool tip's velocity and s_j y for its angular velocity, expressed in the tool
    frame.  Written on Python floats in the world's x-z plane: for three joints that is
    several times cheaper than NumPy's per-call overhead."""

    def __init__(self, plant: MultibodyPlant, context, tool_frame):
        plant.SetPositions(context, np.zeros(plant.num_positions()))
        origins, signs = [], []
        for name in ARM_JOINTS:
            joint = plant.GetJointByName(name)
            X_WJ = joint.frame_on_child().CalcPoseInWorld(context)
            axis_W = X_WJ.rotation().matrix() @ joint.revolute_axis()
            if not np.allclose(np.abs(axis_W), [0.0, 1.0, 0.0], atol=1e-12):
                raise ValueError(f"joint {name} does not turn about world y")
            origins.append(X_WJ.translation())
            signs.append(float(np.sign(axis_W[1])))
        X_WT = tool_frame.CalcPoseInWorld(context)
        points = origins + [X_WT.translation()]
        # Links at q = 0 as (x, z) in the world; the base joint's origin is fixed.
        self._links = [(float(b[0] - a[0]), float(b[2] - a[2]))
                       for a, b in zip(points[:-1], points[1:])]
        self._signs = signs
        R = X_WT.rotation().matrix()
        # The tool's x, y and z axes at q = 0 as (x, z) world components; y_T . y_W.
        self._tool_x0 = (float(R[0, 0]), float(R[2, 0]))
        self._tool_z0 = (float(R[0, 2]), float(R[2, 2]))
        self._tool_y_dot_y = float(R[1, 1])
        self._base = (float(origins[0][0]), float(origins[0][2]))
        self._pitch0 = float(tool_pose_from_transform(X_WT)[2])
        if not np.allclose(np.abs(R[1]), [0.0, 1.0, 0.0], atol=1e-12):
            raise ValueError("the tool frame's y axis is not world y: the arm is not planar")

    def _chain(self, q: np.ndarray):
        """The joints' origins and the tool tip (x, z), relative to the base joint's origin,
        and the tool's turn phi about world y at q."""
        # Rotation about world y by phi in the x-z plane: (x, z) -> (c x + s z, -s x + c z).
        x = z = phi = 0.0
        joints = []
        for (lx, lz), sign, angle in zip(self._links, self._signs, q.tolist()):
            joints.append((x, z))
            phi += sign * angle
            c, s = math.cos(phi), math.sin(phi)
            x, z = x + c * lx + s * lz, z - s * lx + c * lz
        return joints, x, z, phi

    def tool_pose(self, q: np.ndarray) -> np.ndarray:
        """[x, z, pitch] of the tool tip in the world (``tool_pose_from_transform``'s): the
        tool's z axis at q is its axis at q = 0 turned by phi, so the pitch is phi plus its
        angle at q = 0."""
        _, x, z, phi = self._chain(q)
        return np.array([self._base[0] + x, self._base[1] + z, self._pitch0 + phi])

    def world_jacobian(self, q: np.ndarray) -> np.ndarray:
        """3x3 d[x, z, pitch]/dq of ``tool_pose``: column j is s_j (y x (p_T - p_j)) in
        (x, z), and s_j for the pitch."""
        joints, x, z, _ = self._chain(q)
        return np.array([[sign * (z - jz) for (jx, jz), sign in zip(joints, self._signs)],
                         [-sign * (x - jx) for (jx, jz), sign in zip(joints, self._signs)],
                         list(self._signs)])

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        joints, x, z, phi = self._chain(q)
        c, s = math.cos(phi), math.sin(phi)
        (ax, az), (bx, bz) = self._tool_x0, self._tool_z0
        tool_x = (c * ax + s * az, -s * ax + c * az)
        tool_z = (c * bx + s * bz, -s * bx + c * bz)
        rows = ([], [], [])
        for (jx, jz), sign in zip(joints, self._signs):
            v = (sign * (z - jz), -sign * (x - jx))  # s_j y x (p_T - p_j), (x, z)
            rows[0].append(tool_z[0] * v[0] + tool_z[1] * v[1])
            rows[1].append(tool_x[0] * v[0] + tool_x[1] * v[1])
            rows[2].append(self._tool_y_dot_y * sign)
        return np.array(rows)
