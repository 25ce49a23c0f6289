"""The spatial station's workpieces (``station.spatial.workpiece``): one table, the only
reader of that field.

``workpiece_kind(spatial)`` gives the ``WorkpieceKind`` of a ``SpatialConfig``:

* ``panel``: the condensed lattice panel (``panel.add_condensed_panel``) at the work
  location (``spatial.location_x_m``, ``location_y_m``), its normal along world -x facing
  the tool, the arm at the thesis's pose (``arm6.planar_pose()``);
* ``beam``: the 3-D beam (``beam3d.add_beam3d``) at ``station.tool_location_m``, the arm
  posed by ``planar_pose`` at the guide's rest pose.

Each kind seats the arm (``seat``), adds itself to the plant (``add``) and names where it
is calibrated and its theory there (``calibration_points``, ``normal_stiffness_theory_N_per_mm``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant

from drake_clamp.scenario import ScenarioError, StationConfig, with_overrides
from drake_clamp.station import arm6
from drake_clamp.station.beam import guide_rest_pose
from drake_clamp.station.beam3d import add_beam3d, analytic_tip_stiffness
from drake_clamp.station.panel import CondensedPanel, add_condensed_panel

# The panel's frame P in the world: P's x (along, from the clamp) world +z, P's y world +y,
# P's normal z world -x (facing the tool, whose z_T is world +x).
R_WP = RotationMatrix(np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]))


@dataclass
class Workpiece:
    """A workpiece in the plant (``WorkpieceKind.add``): its model ``instance``, the
    ``contact_body`` the tool is welded to, the contact frame ``X_BC`` in it, the size of its
    rest set-point (``rest_size``, [q, v] of its springs) and, for the panel, its ``chain``."""

    instance: object
    contact_body: object
    X_BC: RigidTransform
    rest_size: int
    chain: CondensedPanel | None = None


# --- the panel ---------------------------------------------------------------------------

def _panel_seat(config: StationConfig) -> np.ndarray:
    return arm6.planar_pose()


def _add_panel(plant: MultibodyPlant, config: StationConfig, X_WT: RigidTransform) -> Workpiece:
    spatial = config.spatial
    panel = spatial.panel
    X_PQs = RigidTransform([spatial.location_x_m, spatial.location_y_m, panel.thickness_m / 2])
    X_WP = RigidTransform(R_WP, X_WT.translation()) @ X_PQs.inverse()
    instance, contact_body, chain = add_condensed_panel(
        plant, panel, spatial.location_x_m, spatial.location_y_m, X_WP,
        spatial.panel_mass_fraction)
    # The contact frame: on the surface facing the tool, oriented as the tool's frame.
    X_BC = RigidTransform(R_WP.inverse() @ X_WT.rotation(), [0, 0, panel.thickness_m / 2])
    return Workpiece(instance, contact_body, X_BC, 12, chain)


def _panel_points(config: StationConfig):
    spatial = config.spatial
    locations = [[x, y] for x, y in zip(spatial.calibration_x_m, spatial.calibration_y_m)]
    return locations, [with_overrides(config, {"spatial.location_x_m": x,
                                               "spatial.location_y_m": y})
                       for x, y in locations]


def _panel_theory(config: StationConfig, locations) -> list:
    from drake_clamp.physics.plate_reference import point_compliance_m_per_N

    p = config.spatial.panel
    return (1.0 / point_compliance_m_per_N(p.length_m, p.width_m, p.thickness_m,
                                           p.youngs_modulus_Pa, p.poissons_ratio,
                                           locations, "cantilever", 64) * 1e-3).tolist()


# --- the beam ----------------------------------------------------------------------------

def _beam_seat(config: StationConfig) -> np.ndarray:
    X = guide_rest_pose(config.beam, config.tool_location_m)
    p = X.translation()
    try:
        return arm6.planar_pose((p[0], p[2]), X.rotation().matrix())
    except ValueError as error:
        raise ScenarioError("station.tool_location_m", str(error)) from None


def _add_beam(plant: MultibodyPlant, config: StationConfig, X_WT: RigidTransform) -> Workpiece:
    beam = add_beam3d(plant, config.beam, config.tool_location_m)
    return Workpiece(beam.instance, beam.guide_body, beam.X_BG, 2 * beam.num_springs)


def _beam_points(config: StationConfig):
    return [config.tool_location_m], [config]


def _beam_theory(config: StationConfig, locations) -> list:
    return [analytic_tip_stiffness(config.beam, config.tool_location_m).thin_N_per_m * 1e-3]


# --- the table ---------------------------------------------------------------------------

@dataclass(frozen=True)
class WorkpieceKind:
    """One workpiece of the spatial station.

    ``seat(config)``: the arm's DH angles at the seat (before the base's lateral shift);
    ``add(plant, config, X_WT)``: adds the workpiece (before Finalize) under the tool at its
    seated pose ``X_WT`` and returns its ``Workpiece``; ``calibration_points(config)``: the
    locations where ``drake-clamp calibrate`` probes it and the station config at each;
    ``normal_stiffness_theory_N_per_mm(config, locations)``: theory's normal stiffness there
    (the panel: Kirchhoff's plate by scikit-fem's Morley element, ``plate_reference``, 64
    elements along; the beam: 3EI/L^3)."""

    name: str
    seat: Callable[[StationConfig], np.ndarray]
    add: Callable[[MultibodyPlant, StationConfig, RigidTransform], Workpiece]
    calibration_points: Callable
    normal_stiffness_theory_N_per_mm: Callable


WORKPIECE_KINDS = {
    "panel": WorkpieceKind("panel", _panel_seat, _add_panel, _panel_points, _panel_theory),
    "beam": WorkpieceKind("beam", _beam_seat, _add_beam, _beam_points, _beam_theory),
}


def workpiece_kind(config) -> WorkpieceKind:
    """The ``WorkpieceKind`` of ``config`` (a ``StationConfig``, its ``spatial.workpiece``, or
    a ``SpatialConfig``); ScenarioError naming ``station.spatial.workpiece`` for an unknown
    one."""
    spatial = getattr(config, "spatial", config)
    name = spatial.workpiece
    try:
        return WORKPIECE_KINDS[name]
    except KeyError:
        raise ScenarioError("station.spatial.workpiece",
                            f"unknown workpiece {name!r} (known: "
                            f"{', '.join(WORKPIECE_KINDS)})") from None
