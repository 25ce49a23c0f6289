"""The flexible beam as compliant links (thesis 3.1.1: 6061-T6, 18.9 mm x 3.15 mm).

Layout, from the mount up (world z), for a guide at height X_w above the mount base:

* ``beam_mount``: the clamped part of the beam (``clamp_length_m``) plus the first half
  link, on a prismatic joint along the beam axis whose spring is the mount's axial
  compliance;
* ``beam_link_0`` ... ``beam_link_{N-1}``: rigid links joined by revolute joints about y at
  heights clamp + (j + 1/2) l, l = free length / N, each a spring of stiffness E I / l (the
  midpoint rule: the chain's static deflection at the guide is Euler-Bernoulli's times
  1 - 1/(4 N^2));
* the last link carries the guide at X_w and the rest of the beam above it, rigidly: that
  part carries no bending moment in a static load at the guide, so statics are exact; its
  own flexural vibration is left out.

Every spring is a PD-controlled joint actuator with desired state zero (``PdControllerGains``
are implicit in Drake's SAP solver, so stiff springs on light links stay stable at a
millisecond-scale step where an explicit ``RevoluteSpring`` diverges).  Damping is
stiffness-proportional: d = tau k.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.geometry import Box
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import (FixedOffsetFrame, ModelInstanceIndex, PdControllerGains, PrismaticJoint,
                                    RevoluteJoint, RigidBody, SpatialInertia, UnitInertia)

from drake_clamp.scenario import BeamConfig

BEAM_COLOR = np.array([0.50, 0.12, 0.60, 1.0])  # purple, against Meshcat's pale background
GUIDE_COLOR = np.array([0.2, 0.45, 0.85, 1.0])

# The guide frame G: origin on the guide's face where the tool tip seats, z into the beam
# (world +x), y = world y, x = y cross z = world -z.  The same orientation as the tool-contact
# frame when the tool is seated normal to the guide.
R_WG = RotationMatrix.MakeYRotation(np.pi / 2)


@dataclass
class Beam:
    """Handles of a beam added to a plant."""

    instance: ModelInstanceIndex
    guide_body: RigidBody
    X_BG: RigidTransform  # the guide frame in the guide body's frame
    X_WG_rest: RigidTransform  # the guide frame in the world, beam unloaded
    num_springs: int  # actuated joints: 1 mount slider + N bending joints


def _box_body(plant, instance, name, length, mass_extra, config: BeamConfig):
    """A rigid beam piece of ``length`` along its own +z, body origin at its lower end."""
    mass = config.density_kg_per_m3 * config.width_m * config.thickness_m * length + mass_extra
    unit = UnitInertia.SolidBox(config.thickness_m, config.width_m, length)
    inertia = SpatialInertia(mass, [0, 0, length / 2], unit.ShiftFromCenterOfMass(
        [0, 0, -length / 2]))
    body = plant.AddRigidBody(name, instance, inertia)
    if plant.geometry_source_is_registered():
        plant.RegisterVisualGeometry(body, RigidTransform([0, 0, length / 2]),
                                     Box(config.thickness_m, config.width_m, length),
                                     f"{name}_visual", BEAM_COLOR)
    return body


def add_beam(plant: MultibodyPlant, config: BeamConfig, tool_location_m: float) -> Beam:
    """Adds the beam, its mount spring and its bending springs to ``plant`` (before Finalize)."""
    return add_compliant_beam(plant, config, tool_location_m,
                              [("beam_bend", [0, 1, 0], config.bending_rigidity_Nm2)])


def add_compliant_beam(plant: MultibodyPlant, config: BeamConfig, tool_location_m: float,
                       springs) -> Beam:
    """The beam's layout (module docstring) with, at each of the N joint heights, one
    revolute spring per entry of ``springs``, ``(name, axis, rigidity)`` (the axis in the
    beam's frame, the rigidity in N m^2: the spring is rigidity / l), in series in that
    order; a joint ``{name}_{j}`` each, joined by massless bodies where there are several."""
    instance = plant.AddModelInstance("beam")
    n = int(config.num_links)
    free = config.free_length_m(tool_location_m)
    link = free / n
    tau = config.damping_time_constant_s

    mount_length = config.clamp_length_m + link / 2
    mount = _box_body(plant, instance, "beam_mount", mount_length, 0.0, config)
    X_W_mount = RigidTransform([config.mount_x_m, 0.0, config.mount_z_m])
    # Prismatic joint: parent frame at the mount base in the world, axis along the beam (z).
    base_frame = plant.AddFrame(FixedOffsetFrame("beam_mount_base", plant.world_frame(), X_W_mount))
    slider = plant.AddJoint(PrismaticJoint("beam_mount_slider", base_frame, mount.body_frame(),
                                           [0, 0, 1]))
    k_axial = config.mount_axial_stiffness_N_per_m
    plant.AddJointActuator("beam_mount_slider", slider).set_controller_gains(
        PdControllerGains(p=k_axial, d=tau * k_axial))

    parent, parent_offset = mount, mount_length
    guide_height_in_last = None
    for j in range(n):
        last = j == n - 1
        start = config.clamp_length_m + (j + 0.5) * link  # height above the mount base
        length = (config.length_m - start) if last else link
        body = _box_body(plant, instance, f"beam_link_{j}", length,
                         config.guide_mass_kg if last else 0.0, config)
        joint_frame = plant.AddFrame(FixedOffsetFrame(
            f"beam_joint_{j}_parent", parent.body_frame(), RigidTransform([0, 0, parent_offset])))
        for i, (name, axis, rigidity) in enumerate(springs):
            child = body if i == len(springs) - 1 else plant.AddRigidBody(
                f"{name}_{j}_node", instance, SpatialInertia.Zero())
            joint = plant.AddJoint(RevoluteJoint(f"{name}_{j}", joint_frame, child.body_frame(),
                                                 axis))
            k = rigidity / link
            plant.AddJointActuator(f"{name}_{j}", joint).set_controller_gains(
                PdControllerGains(p=k, d=tau * k))
            joint_frame = child.body_frame()
        parent, parent_offset = body, link
        if last:
            guide_height_in_last = tool_location_m - start

    # Guide: its face is guide_thickness in front of the beam's near (robot-side) surface.
    face_offset = -(config.thickness_m / 2 + config.guide_thickness_m)
    X_BG = RigidTransform(R_WG, [face_offset, 0.0, guide_height_in_last])
    guide_body = parent
    if plant.geometry_source_is_registered():
        plant.RegisterVisualGeometry(
            guide_body, RigidTransform([face_offset / 2, 0, guide_height_in_last]),
            Box(abs(face_offset) * 2, config.width_m * 1.3, 0.03), "guide_visual", GUIDE_COLOR)
    return Beam(instance, guide_body, X_BG, guide_rest_pose(config, tool_location_m),
                n * len(springs) + 1)


def guide_rest_pose(config: BeamConfig, tool_location_m: float) -> RigidTransform:
    """The guide frame G in the world with the beam unloaded, for a guide at X_w."""
    face_offset = -(config.thickness_m / 2 + config.guide_thickness_m)
    return RigidTransform(R_WG, [config.mount_x_m + face_offset, 0.0,
                                 config.mount_z_m + tool_location_m])


def tool_frame_stiffness(config: BeamConfig, tool_location_m: float) -> np.ndarray:
    """The workpiece's nominal stiffness at the guide, in the tool-contact frame: dW/dP
    (3 x 3), W = [F_z, F_x, T_y] the wrench the tool applies (N, N, N m), P = [z, x, theta_y]
    the guide face's displacement (m, m, rad).

    Euler-Bernoulli for the free length L (a cantilever's tip, deflection u along world x and
    slope phi: EI/L^3 [[12, -6L], [-6L, 4L^2]]), the mount's axial spring k_a for the beam
    axis w, and the guide face's offset e from the beam's axis, which couples the rotation
    into the face's motion along the beam: z = u, x = -(w - e phi), theta_y = phi.  The
    links' discretization, the guide's own stiffness and the load's geometric stiffness are
    left out: this is the model a user would write down, not the station."""
    L = config.free_length_m(tool_location_m)
    EI = config.bending_rigidity_Nm2
    e = -(config.thickness_m / 2 + config.guide_thickness_m)
    K_guide = np.zeros((3, 3))  # generalized coordinates [u, w, phi]
    K_guide[np.ix_([0, 2], [0, 2])] = EI / L**3 * np.array([[12.0, -6.0 * L], [-6.0 * L, 4.0 * L**2]])
    K_guide[1, 1] = config.mount_axial_stiffness_N_per_m
    T = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, e], [0.0, 0.0, 1.0]])  # P = T [u, w, phi]
    T_inv = np.linalg.inv(T)
    return T_inv.T @ K_guide @ T_inv


GRAVITY_M_PER_S2 = 9.81
LOADED_MODELS = ("linear", "incremental", "elastica")


def loaded_guide_displacement(config: BeamConfig, tool_location_m: float, forces_N,
                              model: str = "elastica", max_step_N: float = 0.25,
                              elements: int = 200) -> np.ndarray:
    """The guide face's displacement P = [z, x, theta_y] (m, m, rad; the tool-contact frame
    of the unloaded guide, as ``tool_frame_stiffness``) under a normal force F_z applied by
    a tool seated on it, with zero shear and zero torque, at each of ``forces_N`` (n, 3),
    from the beam's nominal parameters (no simulation).  ``model``:

    * ``linear``: K_wp^-1 [F_z, 0, 0] (``tool_frame_stiffness``);
    * ``incremental``: the same stiffness in force steps of at most ``max_step_N``, each
      step's dF along the deflected normal (the tool stays normal to the guide, so its force
      follows the guide's rotation theta_y: [dF cos theta_y, dF sin theta_y, 0] in the
      unloaded frame);
    * ``elastica`` (the default): the large-deflection (inextensible Euler-Bernoulli)
      cantilever of free length L under that follower force at the guide, solved by shooting
      on theta_y (RK4 over ``elements`` steps, secant iterations), with the beam's own weight
      above each section (the part above the guide and the guide's mass at the guide, the
      free length's along it) as the axial load it is, and the mount's axial spring.  It has
      what a tool-frame stiffness cannot: the beam's foreshortening (the guide drops 5 mm at
      10 N at 415 mm) and the softening of its weight.

    Measured against noise-free station runs (``chapter5.loaded_pose``, the settled poses of
    the stiffness-based interaction to 10.5 N, shear under 0.8 N, link-side sensor) at 315 /
    365 / 415 mm: max pose error 0.0035 / 0.0094 / 0.0248 rad linear, 0.0029 / 0.0071 /
    0.0197 incremental, 0.0025 / 0.0040 / 0.0062 elastica (motor-side sensor: 0.0038 /
    0.0098 / 0.0243, 0.0026 / 0.0077 / 0.0196, 0.0020 / 0.0027 / 0.0039)."""
    forces = np.atleast_1d(np.asarray(forces_N, dtype=float)).ravel()
    if model not in LOADED_MODELS:
        raise ValueError(f"loaded model {model!r}: one of {', '.join(LOADED_MODELS)}")
    if model == "elastica":
        return _elastica_guide_displacement(config, tool_location_m, forces, elements)
    K = tool_frame_stiffness(config, tool_location_m)
    if model == "linear":
        return np.linalg.solve(K, np.vstack([forces, 0 * forces, 0 * forces])).T
    out = np.zeros((len(forces), 3))
    P, F = np.zeros(3), 0.0
    for k in np.argsort(forces, kind="stable"):  # along the load path, from 0 N
        target = forces[k]
        steps = int(np.ceil(abs(target - F) / max_step_N - 1e-12)) if target != F else 0
        for _ in range(steps):
            dF = (target - F) / steps
            phi = P[2]
            P = P + np.linalg.solve(K, [dF * np.cos(phi), dF * np.sin(phi), 0.0])
        F = target
        out[k] = P
    return out


def loaded_guide_displacement_grid(config: BeamConfig, locations_m, forces_N,
                                   model: str = "elastica") -> np.ndarray:
    """``loaded_guide_displacement`` at each of ``locations_m`` (m) for each of ``forces_N``
    (nx, nf, 3); the elastica's shooting runs on every (location, force) pair at once (the
    same numbers, a tenth of the time of one location at a time)."""
    locations = np.atleast_1d(np.asarray(locations_m, dtype=float)).ravel()
    forces = np.atleast_1d(np.asarray(forces_N, dtype=float)).ravel()
    if model != "elastica":
        return np.array([loaded_guide_displacement(config, x, forces, model) for x in locations])
    pairs = _elastica_guide_displacement(config, np.repeat(locations, len(forces)),
                                         np.tile(forces, len(locations)), 200)
    return pairs.reshape(len(locations), len(forces), 3)


def _elastica_guide_displacement(config: BeamConfig, tool_location_m,
                                 forces: np.ndarray, elements: int) -> np.ndarray:
    """See ``loaded_guide_displacement``.  psi(s): the beam's tangent angle from world +z
    towards +x at arc length s from the clamp; the internal force n(s) = f + the weight above
    s, f = F [cos psi_L, -sin psi_L] (world x, z) the follower force at the guide, which
    passes through the beam's axis (it is along the guide's normal, as the face's offset
    is), so the moment there is 0: EI psi'' = -(n_x cos psi - n_z sin psi), psi'(L) = 0,
    psi(0) = 0.  Vectorized over the forces, and over ``tool_location_m`` where it is an
    array of one location per force."""
    x_w = np.asarray(tool_location_m, dtype=float)
    L = np.vectorize(config.free_length_m, otypes=[float])(x_w) if x_w.ndim \
        else config.free_length_m(float(x_w))
    EI = config.bending_rigidity_Nm2
    e = -(config.thickness_m / 2 + config.guide_thickness_m)  # the face's offset, world x
    per_m = config.density_kg_per_m3 * config.width_m * config.thickness_m
    above = (config.length_m - x_w) * per_m + config.guide_mass_kg
    g = GRAVITY_M_PER_S2
    F = forces
    h = L / elements

    def shoot(psi_L):
        fx, fz = F * np.cos(psi_L), -F * np.sin(psi_L)

        def rhs(y, s):
            nz = fz - g * (above + per_m * (L - s))
            return np.array([y[1], (-np.cos(y[0]) * fx + np.sin(y[0]) * nz) / EI])

        y = np.array([psi_L, np.zeros_like(psi_L)])
        path = [y[0]]
        for i in range(elements):  # RK4 from the guide (s = L) down to the clamp
            s = L - i * h
            k1 = rhs(y, s)
            k2 = rhs(y - h / 2 * k1, s - h / 2)
            k3 = rhs(y - h / 2 * k2, s - h / 2)
            k4 = rhs(y - h * k3, s - h)
            y = y - h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            path.append(y[0])
        return y[0], np.array(path[::-1])

    a = F * L**2 / (2 * EI)  # the linear slope, a first guess
    b = 0.9 * a + 1e-9
    ga, gb = shoot(a)[0], shoot(b)[0]
    for _ in range(50):  # secant on psi(0) = 0
        if np.all(np.abs(gb) < 1e-13):
            break
        step = np.where(np.abs(gb - ga) > 0, gb * (b - a) / np.where(gb != ga, gb - ga, 1.0), 0.0)
        a, ga, b = b, gb, b - step
        gb = shoot(b)[0]
    root, psi = shoot(b)
    if not np.all(np.abs(root) < 1e-9):
        raise ValueError(f"the beam's elastica did not converge at X_w = {x_w} m "
                         f"(forces up to {np.abs(F).max():.3g} N)")
    weights = np.ones(elements + 1)
    weights[0] = weights[-1] = 0.5  # trapezoid rule over the RK4 grid, times h
    u = h * (weights @ np.sin(psi))  # the guide's axis point along world x
    shortening = h * (weights @ (1.0 - np.cos(psi)))
    mount = -F * np.sin(b) / config.mount_axial_stiffness_N_per_m  # the slider, world z
    dx = u + e * (np.cos(b) - 1.0)
    dz = -shortening + mount - e * np.sin(b)
    return np.column_stack([dx, -dz, b])
