"""The panel: a cantilevered plate (``PanelConfig``) as a grid of rigid plate cells joined by
bushings (``plate_mechanics.lattice_springs`` derives their stiffnesses from Kirchhoff's
plate energy, D = E t^3 / (12 (1 - nu^2)) in bending and twist, Poisson's coupling carried
by the diagonal bushings).

The panel frame P: the clamp along P's y axis at x = 0, the plate over 0 <= x <= length
and -width/2 <= y <= width/2, its mid-surface at z = 0, normal +z.  Each of the
``num_cells_x`` by ``num_cells_y`` cells is a free body (an ``RpyFloatingJoint`` on the
world, zero at the rest pose) with the cell's mass and box inertia, and bushings
(``LinearBushingRollPitchYaw``, damping tau k) join

* x-neighbours at their shared edge's midpoint and y-neighbours likewise (bending, twist,
  and the membrane and transverse shear, which a normal load barely strains), stiffer
  beside a free edge (the half cell out to it: ``plate_mechanics``);
* diagonal neighbours at their shared corner (bending about the in-plane normal to the
  diagonal only: Poisson's k_x k_y and most of the twist);
* the first column to the clamp on the clamp line, half a cell from the cells' centres.  At
  a clamped edge w_x = w_y = 0, so k_y = k_xy = 0 there and the energy of the half cell
  between the clamp and the centres is D/2 k_x^2 plus the twist it gathers towards the
  cells: the clamp's bushing carries bending 2 D hy / hx (the whole of D over half the
  distance, no diagonals there to share it) and twist 2 D (1 + nu) hy / hx (the twist's
  share that the interior gives to the x-edge and the diagonals, D (1 + nu) / 2, over half
  the distance), the membrane and shear doubled.

A bushing is an explicit force element: unlike the beam's PD springs (implicit in SAP) it
limits a simulation's time step (a cell's bending mode, sqrt(k / I) ~ 4e3 rad/s with 50 mm
cells of 3.15 mm aluminium).  The statics (``point_stiffness_N_per_m``) are exact for the
model at any step.

The spatial station simulates not the lattice but its condensation at the work location
(``panel_compliance``, ``condense_panel``, ``add_condensed_panel``: a chain of six PD-sprung
joints with the lattice's compliance there, implicit under SAP), at the end of this module.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.geometry import Box
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import (FixedOffsetFrame, LinearBushingRollPitchYaw, ModelInstanceIndex,
                                    PdControllerGains, PrismaticJoint, RevoluteJoint, RigidBody,
                                    RpyFloatingJoint, SpatialInertia, UnitInertia)

from drake_clamp.scenario import PanelConfig
from drake_clamp.physics.plates import flexural_rigidity_Nm, lattice_springs
from drake_clamp.station.statics import generalized_stiffness, point_compliance

PANEL_COLOR = np.array([0.55, 0.58, 0.62, 1.0])


@dataclass
class Panel:
    """Handles of a panel added to a plant: ``cells[i][j]`` the cell i along x, j across y."""

    instance: ModelInstanceIndex
    cells: list[list[RigidBody]]
    X_WP: RigidTransform
    config: PanelConfig

    @property
    def cell_size_m(self) -> tuple[float, float]:
        c = self.config
        return c.length_m / c.num_cells_x, c.width_m / c.num_cells_y

    def cell_centre_P(self, i: int, j: int) -> np.ndarray:
        hx, hy = self.cell_size_m
        return np.array([(i + 0.5) * hx, (j + 0.5) * hy - self.config.width_m / 2, 0.0])

    def locate(self, x_m: float, y_m: float) -> tuple[RigidBody, np.ndarray]:
        """The cell that holds the work location (x, y) (in P, on the mid-surface) and the
        location in that cell's frame."""
        c = self.config
        if not (0.0 < x_m <= c.length_m and abs(y_m) <= c.width_m / 2):
            raise ValueError(f"({x_m}, {y_m}) m is not on the {c.length_m} x {c.width_m} m panel")
        hx, hy = self.cell_size_m
        i = min(int(x_m / hx), c.num_cells_x - 1)
        j = min(int((y_m + c.width_m / 2) / hy), c.num_cells_y - 1)
        return self.cells[i][j], np.array([x_m, y_m, 0.0]) - self.cell_centre_P(i, j)


def add_panel(plant: MultibodyPlant, config: PanelConfig,
              X_WP: RigidTransform = RigidTransform()) -> Panel:
    """Adds the panel's cells and bushings to ``plant`` (before Finalize)."""
    instance = plant.AddModelInstance("panel")
    nx, ny = int(config.num_cells_x), int(config.num_cells_y)
    hx, hy, t = config.length_m / nx, config.width_m / ny, config.thickness_m
    springs = lattice_springs(config.youngs_modulus_Pa, config.poissons_ratio, t, hx, hy)
    mass = config.density_kg_per_m3 * hx * hy * t
    inertia = SpatialInertia(mass, [0, 0, 0], UnitInertia.SolidBox(hx, hy, t))
    tau = config.damping_time_constant_s
    panel = Panel(instance, [], X_WP, config)
    world = plant.world_frame()
    for i in range(nx):
        column = []
        for j in range(ny):
            name = f"panel_cell_{i}_{j}"
            body = plant.AddRigidBody(name, instance, inertia)
            rest = plant.AddFrame(FixedOffsetFrame(
                f"{name}_rest", world, X_WP @ RigidTransform(panel.cell_centre_P(i, j))))
            plant.AddJoint(RpyFloatingJoint(f"{name}_joint", rest, body.body_frame()))
            if plant.geometry_source_is_registered():
                plant.RegisterVisualGeometry(body, RigidTransform(), Box(hx * 0.98, hy * 0.98, t),
                                             f"{name}_visual", PANEL_COLOR)
            column.append(body)
        panel.cells.append(column)

    count = [0]

    def bush(frame_A, p_A, frame_C, p_C, angle, torque, force):
        R = RotationMatrix.MakeZRotation(angle)
        A = plant.AddFrame(FixedOffsetFrame(f"panel_bushing_{count[0]}_A", frame_A,
                                            RigidTransform(R, p_A)))
        C = plant.AddFrame(FixedOffsetFrame(f"panel_bushing_{count[0]}_C", frame_C,
                                            RigidTransform(R, p_C)))
        count[0] += 1
        torque, force = np.asarray(torque, float), np.asarray(force, float)
        plant.AddForceElement(LinearBushingRollPitchYaw(A, C, torque, tau * torque, force, tau * force))

    cell = [[body.body_frame() for body in column] for column in panel.cells]
    diagonal = (0.0, springs.diagonal_bending, 0.0)
    phi = math.atan2(hy, hx)
    for i in range(nx):
        for j in range(ny):
            if i + 1 < nx:
                side = j in (0, ny - 1)
                bush(cell[i][j], [hx / 2, 0, 0], cell[i + 1][j], [-hx / 2, 0, 0], 0.0,
                     springs.x_edge_free_torque if side else springs.x_edge_torque,
                     springs.x_edge_force)
            if j + 1 < ny:
                end = i == nx - 1
                bush(cell[i][j], [0, hy / 2, 0], cell[i][j + 1], [0, -hy / 2, 0], math.pi / 2,
                     springs.y_edge_free_torque if end else springs.y_edge_torque,
                     springs.y_edge_force)
            if i + 1 < nx and j + 1 < ny:
                bush(cell[i][j], [hx / 2, hy / 2, 0], cell[i + 1][j + 1], [-hx / 2, -hy / 2, 0],
                     phi, diagonal, (0, 0, 0))
                bush(cell[i + 1][j], [-hx / 2, hy / 2, 0], cell[i][j + 1], [hx / 2, -hy / 2, 0],
                     math.pi - phi, diagonal, (0, 0, 0))
    D = flexural_rigidity_Nm(config.youngs_modulus_Pa, t, config.poissons_ratio)
    clamp_torque = (2 * D * (1 + config.poissons_ratio) * hy / hx, 2 * D * hy / hx,
                    2 * springs.x_edge_torque[2])
    clamp_force = tuple(2 * k for k in springs.x_edge_force)
    for j in range(ny):
        p_P = panel.cell_centre_P(0, j) - [hx / 2, 0, 0]
        bush(world, (X_WP @ RigidTransform(p_P)).translation(), cell[0][j], [-hx / 2, 0, 0], 0.0,
             clamp_torque, clamp_force)
    return panel


def point_stiffness_N_per_m(config: PanelConfig, locations_m) -> np.ndarray:
    """The Drake model's stiffness normal to the panel (N/m) at each work location (x, y)
    (m, in P), by linear statics (``statics.point_compliance``) about the rest pose."""
    plant, context, panel, K = panel_statics(config)
    out = []
    for x, y in np.atleast_2d(locations_m):
        body, p_BQ = panel.locate(x, y)
        out.append(1.0 / point_compliance(plant, context, body.body_frame(), p_BQ, K)[5, 5])
    return np.array(out)


# --- the condensed panel (the spatial station's) -------------------------------------

def panel_compliance(config, x_m: float, y_m: float) -> np.ndarray:
    """The lattice panel's 6x6 compliance at the work location (x, y) on its mid-surface,
    [rotation; translation] per [torque; force], in the panel's frame P (``panel.py``'s
    linear statics)."""
    plant, context, panel, K = panel_statics(config)
    body, p_BQ = panel.locate(x_m, y_m)
    return point_compliance(plant, context, body.body_frame(), p_BQ, K)


# The lattice's stiffness by panel (``repr`` of its PanelConfig, every field): 2 x 288
# force-element evaluations, about 0.3 s, the same at every work location of one panel.  At
# most 32 panels (0.66 MB each; a campaign over drawn worlds draws one a world), the oldest
# dropped first.
_LATTICE_STIFFNESS: dict[str, np.ndarray] = {}
_LATTICE_STIFFNESS_MAX = 32


def panel_statics(config: PanelConfig):
    """The lattice panel alone at rest, for linear statics: (plant, context, panel, K), K its
    generalized stiffness (``statics.generalized_stiffness``, read-only), computed once per
    process for each panel and shared by every location's compliance."""
    plant = MultibodyPlant(0.0)
    panel = add_panel(plant, config)
    plant.Finalize()
    context = plant.CreateDefaultContext()
    key = repr(config)
    K = _LATTICE_STIFFNESS.get(key)
    if K is None:
        K = generalized_stiffness(plant, context)
        K.setflags(write=False)
        if len(_LATTICE_STIFFNESS) >= _LATTICE_STIFFNESS_MAX:
            _LATTICE_STIFFNESS.pop(next(iter(_LATTICE_STIFFNESS)))
        _LATTICE_STIFFNESS[key] = K
    return plant, context, panel, K


@dataclass(frozen=True)
class CondensedPanel:
    """The chain that stands for the panel at one work location (in P, at the location's
    mid-surface point Q): prismatic x and y and a revolute about z at Q (the membrane,
    their compliances the lattice's diagonal), two revolutes about the in-plane
    eigen-axes ``axes`` of the slope compliance through a pivot at Q - ``pivot_offset_m``,
    and a prismatic along the normal: stiffnesses ``stiffness`` (N/m, N m/rad, in that
    order).  Its compliance (``compliance``) equals the lattice's in the bending block
    (slopes and normal deflection, their couplings included) exactly."""

    stiffness: np.ndarray  # 6: ux, uy, rz, r_e1, r_e2, w
    axes: np.ndarray  # 2 x 3, e1 and e2 (rows), in P
    pivot_offset_m: np.ndarray  # r = Q - pivot, in P (in-plane)

    def columns(self) -> np.ndarray:
        """6 x 6: each joint's unit motion of Q, [rotation; translation] in P (columns)."""
        cols = np.zeros((6, 6))
        cols[3, 0] = cols[4, 1] = cols[2, 2] = cols[5, 5] = 1.0
        for i, e in enumerate(self.axes):
            cols[:3, 3 + i] = e
            cols[3:, 3 + i] = np.cross(e, self.pivot_offset_m)
        return cols

    def compliance(self) -> np.ndarray:
        cols = self.columns()
        return cols @ np.diag(1.0 / self.stiffness) @ cols.T


def condense_panel(C: np.ndarray) -> CondensedPanel:
    """The chain (``CondensedPanel``) for the compliance ``C`` (``panel_compliance``)."""
    C_rr = C[:2, :2]
    c, V = np.linalg.eigh(C_rr)
    axes = np.array([[V[0, i], V[1, i], 0.0] for i in range(2)])
    coupling = C[:2, 5]
    g = np.array([axes[i, :2] @ coupling / c[i] for i in range(2)])
    # (e_i x r)_z = e_x r_y - e_y r_x = g_i
    A = np.array([[-axes[i, 1], axes[i, 0]] for i in range(2)])
    r = np.linalg.solve(A, g)
    normal = C[5, 5] - float(np.sum(c * g ** 2))
    if normal <= 0:
        raise ValueError(f"panel compliance not condensable (normal remainder {normal})")
    stiffness = np.array([1 / C[3, 3], 1 / C[4, 4], 1 / C[2, 2], 1 / c[0], 1 / c[1], 1 / normal])
    return CondensedPanel(stiffness, axes, np.array([r[0], r[1], 0.0]))


def add_condensed_panel(plant: MultibodyPlant, config, x_m: float, y_m: float,
                        X_WP: RigidTransform, mass_fraction: float):
    """Adds the condensed panel (before Finalize) and returns (model instance, contact body,
    X_BQ the mid-surface point Q in the contact body (its origin), the chain).  The joints'
    PD gains are the chain's stiffnesses, damping ``damping_time_constant_s`` times them;
    their desired state is 0 (connect it).  The whole panel is drawn fixed (illustration)."""
    chain = condense_panel(panel_compliance(config, x_m, y_m))
    instance = plant.AddModelInstance("panel")
    t = config.thickness_m
    mass = config.density_kg_per_m3 * config.length_m * config.width_m * t * mass_fraction
    X_WQ = X_WP @ RigidTransform([x_m, y_m, 0.0])
    world = plant.world_frame()
    parent = plant.AddFrame(FixedOffsetFrame("panel_location", world, X_WQ))
    pivot = RigidTransform(-chain.pivot_offset_m)  # the pivot in a body at Q (P's axes)
    light = 1e-3 * mass
    specs = [("panel_ux", "prismatic", [1, 0, 0], None), ("panel_uy", "prismatic", [0, 1, 0], None),
             ("panel_rz", "revolute", [0, 0, 1], None),
             ("panel_r1", "revolute", chain.axes[0], pivot),
             ("panel_r2", "revolute", chain.axes[1], pivot),
             ("panel_w", "prismatic", [0, 0, 1], None)]
    body = None
    for k, (name, kind, axis, offset) in enumerate(specs):
        m = mass if k == len(specs) - 1 else light
        body = plant.AddRigidBody(f"{name}_body", instance,
                                  SpatialInertia(m, [0, 0, 0], UnitInertia.SolidBox(
                                      config.length_m, config.width_m, t)))
        if offset is None:
            frame_parent, frame_child = parent, body.body_frame()
        else:
            frame_parent = plant.AddFrame(FixedOffsetFrame(f"{name}_pivot_P", parent, offset))
            frame_child = plant.AddFrame(FixedOffsetFrame(f"{name}_pivot_C", body.body_frame(), offset))
        Joint = PrismaticJoint if kind == "prismatic" else RevoluteJoint
        joint = plant.AddJoint(Joint(name, frame_parent, frame_child, np.asarray(axis, float)))
        actuator = plant.AddJointActuator(name, joint, np.inf)
        gain = float(chain.stiffness[k])
        actuator.set_controller_gains(PdControllerGains(
            p=gain, d=config.damping_time_constant_s * gain))
        parent = body.body_frame()
    if plant.geometry_source_is_registered():
        plant.RegisterVisualGeometry(
            plant.world_body(), X_WP @ RigidTransform([config.length_m / 2, 0, 0]),
            Box(config.length_m, config.width_m, t), "panel_visual", PANEL_COLOR)
        plant.RegisterVisualGeometry(body, RigidTransform([0, 0, t / 2]), Box(0.02, 0.02, 0.002),
                                     "panel_contact_visual", np.array([0.9, 0.5, 0.1, 1.0]))
    return instance, body, chain
