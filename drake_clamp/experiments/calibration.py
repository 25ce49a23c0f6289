"""Calibration: measure the station's four stiffnesses by probe loads, as in the laboratory.

Each probe builds the station with the tool free of the guide, lets it settle, applies a
small force through the plant's external-force port (at the tool tip for the robot, at the
guide for the beam), and divides the force by the measured displacement (the change of
``tool_pose`` or ``beam_deflection`` between the unloaded and the loaded steady state).
Nothing is read back from the parameters: the figures include everything the simulation
does (joint servos, gravity and its compensation, the chain's discretization, SAP).

The probes run without the shared safety stop (``WITHOUT_SAFETY_STOP``, which
``drake-clamp calibrate`` prints): the tool is free of the workpiece, so there is no
contact to guard and no normal force to lose, and each probe's load is fixed by
construction (at most 2 N and 0.05 N m on the tool, 0.5 N on the workpiece), far inside
every limit and the sensor's range.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.multibody.math import SpatialForce
from pydrake.systems.analysis import Simulator

from drake_clamp.experiments.results import Result
from drake_clamp.scenario import StationConfig, with_overrides
from drake_clamp.station import arm6
from drake_clamp.station.arm import TOOL_FRAME
from drake_clamp.station.beam3d import analytic_tip_stiffness
from drake_clamp.station.kinds import PLANAR, SPATIAL, station_kind
from drake_clamp.station.spatial_station import (MakeSpatialStation, seat_pose,
                                                 spatial_joint_stiffness)
from drake_clamp.station.station import MakeClampStation
from drake_clamp.station.workpieces import workpiece_kind

# Thesis section 3.1.1, at the initial pose with the guide at 415 mm.
TARGETS_N_PER_MM = {"robot_normal_N_per_mm": 5.17, "robot_shear_N_per_mm": 6.30,
                    "beam_normal_N_per_mm": 0.18, "beam_axial_N_per_mm": 10.12}
TARGETS_LOCATION_M = 0.415

SETTLE_S = 1.0
HOLD_S = 6.0
AVERAGE_S = 1.0


@dataclass
class ProbeResult:
    force_N: float
    displacement_m: float

    @property
    def stiffness_N_per_mm(self) -> float:
        return self.force_N / self.displacement_m * 1e-3


def _probe(config: StationConfig, target: str, direction_world: np.ndarray,
           force_N: float) -> ProbeResult:
    """Applies ``force_N`` along ``direction_world`` at the tool tip (``target='tool'``) or
    at the guide (``'guide'``) and returns the steady displacement along that direction."""
    station = MakeClampStation(config, attach_tool=False)
    plant, diagram = station.plant, station.diagram
    context = station.create_initialized_context()
    diagram.GetInputPort("joint_position_command").FixValue(context, station.initial_joint_angles)
    force_port = diagram.GetInputPort("external_force")
    force_port.FixValue(context, [])
    if target == "tool":
        frame = plant.GetFrameByName(TOOL_FRAME)
        body, p_BQ = frame.body(), frame.GetFixedPoseInBodyFrame().translation()
        output = diagram.GetOutputPort("tool_pose")
    else:
        body, p_BQ = station.beam.guide_body, station.beam.X_BG.translation()
        output = diagram.GetOutputPort("beam_deflection")
    direction = np.asarray(direction_world, dtype=float)
    planar_direction = direction[[0, 2]]  # outputs hold world x and z in rows 0 and 1

    simulator = Simulator(diagram, context)

    def settled_position(until):
        samples = []
        for t in np.arange(until - AVERAGE_S, until + 1e-9, 0.05):
            simulator.AdvanceTo(t)
            samples.append(output.Eval(context)[:2])
        return np.mean(samples, axis=0)

    unloaded = settled_position(SETTLE_S)
    applied = ExternallyAppliedSpatialForce()
    applied.body_index = body.index()
    applied.p_BoBq_B = p_BQ
    applied.F_Bq_W = SpatialForce(np.zeros(3), force_N * direction)
    force_port.FixValue(context, [applied])
    loaded = settled_position(SETTLE_S + HOLD_S)
    displacement = float(planar_direction @ (loaded - unloaded))
    if not np.isfinite(displacement) or displacement <= 0:
        raise RuntimeError(f"calibration probe at the {target} did not settle "
                           f"(displacement {displacement})")
    return ProbeResult(force_N, displacement)


def beam_normal_stiffness_N_per_mm(config: StationConfig, rigid_mount: bool = False) -> float:
    """The beam's normal stiffness at the guide (N/mm), by a 0.5 N probe."""
    if rigid_mount:
        config = with_overrides(config, {"beam.mount_axial_stiffness_N_per_m": 1e9})
    return _probe(config, "guide", np.array([1.0, 0.0, 0.0]), 0.5).stiffness_N_per_mm


@dataclass(frozen=True)
class Calibration(Result):
    """The station's four stiffnesses by probe loads (N/mm) at its initial pose with the
    guide at ``tool_location_m`` (m): the robot along the tool normal and across it, the
    beam along its normal and its axis; and Euler-Bernoulli's beam normal stiffness (N/mm),
    3EI/L^3 on the free length and 3EI/X_w^3 on the nominal one (``drake-clamp calibrate``'s
    JSON: every field by its name)."""

    robot_normal_N_per_mm: float
    robot_shear_N_per_mm: float
    beam_normal_N_per_mm: float
    beam_axial_N_per_mm: float
    beam_normal_analytic_N_per_mm: float
    beam_normal_analytic_nominal_length_N_per_mm: float
    tool_location_m: float


def measure_stiffness(config: StationConfig) -> Calibration:
    """The four calibration figures (N/mm) at the station's initial pose, plus 3EI/L^3.

    The robot is probed along the tool normal (world +x at the initial pose) and across it
    (world -z); the beam along its normal (world +x) and its axis (world -z)."""
    normal = np.array([1.0, 0.0, 0.0])  # the initial pose seats the tool normal to the guide
    across = np.array([0.0, 0.0, -1.0])
    return Calibration(
        robot_normal_N_per_mm=_probe(config, "tool", normal, 2.0).stiffness_N_per_mm,
        robot_shear_N_per_mm=_probe(config, "tool", across, 2.0).stiffness_N_per_mm,
        beam_normal_N_per_mm=_probe(config, "guide", normal, 0.5).stiffness_N_per_mm,
        beam_axial_N_per_mm=_probe(config, "guide", across, 2.0).stiffness_N_per_mm,
        beam_normal_analytic_N_per_mm=config.beam.euler_bernoulli_stiffness_N_per_m(
            config.tool_location_m) * 1e-3,
        beam_normal_analytic_nominal_length_N_per_mm=(
            3 * config.beam.bending_rigidity_Nm2 / config.tool_location_m**3 * 1e-3),
        tool_location_m=config.tool_location_m)


# --- the spatial station (station.kind: spatial) ----------------------------------------

def _spatial_probes(station, body, X_BF, wrenches_F, hold_s: float = HOLD_S):
    """Static probes on a spatial station (tool free): each of ``wrenches_F`` (6-vectors
    [F; T] at the frame F at ``X_BF`` on ``body``, expressed in F's rest orientation) held
    for ``hold_s`` (s, at least ``AVERAGE_S``) after the previous one, in one run; returns the steady displacements of
    F, [dp; rotation vector] in F's rest frame, one row per wrench (6 x n)."""
    from pydrake.math import RigidTransform

    plant, diagram = station.plant, station.diagram
    context = station.create_initialized_context()
    diagram.GetInputPort("joint_position_command").FixValue(context, station.initial_joint_angles)
    force_port = diagram.GetInputPort("external_force")
    force_port.FixValue(context, [])
    plant_context = plant.GetMyMutableContextFromRoot(context)
    simulator = Simulator(diagram, context)

    def pose():
        return plant.EvalBodyPoseInWorld(plant_context, body) @ X_BF

    def settled(until):
        samples = []
        for t in np.arange(until - AVERAGE_S, until + 1e-9, 0.05):
            simulator.AdvanceTo(t)
            samples.append(pose())
        return samples[-1], samples

    X_rest, _ = settled(SETTLE_S)
    R = X_rest.rotation().matrix()
    out = []
    for k, w in enumerate(np.atleast_2d(wrenches_F)):
        applied = ExternallyAppliedSpatialForce()
        applied.body_index = body.index()
        applied.p_BoBq_B = X_BF.translation()
        applied.F_Bq_W = SpatialForce(R @ w[3:], R @ w[:3])
        force_port.FixValue(context, [applied])
        _, samples = settled(SETTLE_S + (k + 1) * hold_s)
        d = []
        for X in samples:
            X_rel = X_rest.inverse() @ X
            aa = X_rel.rotation().ToAngleAxis()
            d.append(np.r_[X_rel.translation(), aa.angle() * aa.axis()])
        out.append(np.mean(d, axis=0))
    if not np.all(np.isfinite(out)):
        raise RuntimeError("spatial calibration probe did not settle")
    return np.array(out).T


@dataclass(frozen=True)
class SpatialCalibration(Result):
    """``drake-clamp calibrate`` on the spatial station (the issue's JSON keys): the tool's
    6x6 stiffness by probes ``tool_stiffness_N_per_m`` ([F_x, F_y, F_z, T_x, T_y, T_z] per
    [d_x, d_y, d_z, r_x, r_y, r_z] of the tool-contact frame, in it: N/m, N/rad, N m/m,
    N m/rad) beside arm6's J^-T K J^-1 (``tool_stiffness_analytic_N_per_m``); the
    workpiece's point stiffness normal to it by probes at ``workpiece_locations_m`` (the
    panel's (x, y), or the beam's X_w) ``workpiece_normal_N_per_mm`` beside theory
    ``workpiece_normal_analytic_N_per_mm`` (the panel: Kirchhoff's plate by scikit-fem's
    Morley element, ``plate_reference``, 64 elements along; the beam: 3EI/L^3); the 3-D
    beam's torsion at the guide ``torsion_Nm_per_rad`` beside G J / L."""

    tool_stiffness_N_per_m: list
    tool_stiffness_analytic_N_per_m: list
    workpiece: str
    workpiece_locations_m: list
    workpiece_normal_N_per_mm: list
    workpiece_normal_analytic_N_per_mm: list
    torsion_Nm_per_rad: float
    torsion_analytic_Nm_per_rad: float
    beam_location_m: float


WITHOUT_SAFETY_STOP = ("the probes run without the safety stop: the tool is free of the "
                       "workpiece, and each probe's load is fixed (at most 2 N, 0.05 N m), far "
                       "inside the safety limits and the sensor's range")

TOOL_PROBE_FORCE_N = 2.0
TOOL_PROBE_TORQUE_NM = 0.05
# The tool probe's hold (s): the arm alone settles within it.  Held 2 s against 6 s, the
# six-joint tool stiffness came out the same to 2e-6 (relative, every diagonal entry); the
# 3-D beam's normal probe did not (0.3%), so the workpiece probes keep ``HOLD_S``.
TOOL_PROBE_HOLD_S = 2.0
# The 3-D beam's torsion probe's holds (s): its twist settles within them (11.887254 N m/rad
# held 2 s, 11.887252 held 6 s); the normal load before it, whose displacement the torsion
# does not read, does not (0.3%: the beam's normal probe keeps ``HOLD_S``).
TORSION_PROBE_HOLD_S = 2.0


def tool_stiffness_probe(config: StationConfig) -> np.ndarray:
    """The spatial station's tool stiffness (6x6) by six probes, tool free."""
    station = MakeSpatialStation(config, attach_tool=False)
    frame = station.plant.GetFrameByName(arm6.TOOL_FRAME)
    loads = np.diag([TOOL_PROBE_FORCE_N] * 3 + [TOOL_PROBE_TORQUE_NM] * 3)
    D = _spatial_probes(station, frame.body(), frame.GetFixedPoseInBodyFrame(), loads,
                        TOOL_PROBE_HOLD_S)
    compliance = D @ np.linalg.inv(loads)
    return np.linalg.inv((compliance + compliance.T) / 2)


def workpiece_probe(config: StationConfig, force_N: float = 0.5, torque_Nm: float = 0.0,
                    hold_s: float = HOLD_S) -> np.ndarray:
    """The displacement of the spatial station's workpiece contact frame (tool free) under a
    normal force (into it, +z of the contact frame) and, if given, a torque about the
    contact frame's x (the beam's axis at the guide: x_T is world -z), each held ``hold_s``
    (s), in one run: 6 x n."""
    station = MakeSpatialStation(config, attach_tool=False)
    loads = [[0, 0, force_N, 0, 0, 0]]
    if torque_Nm:
        loads.append([0, 0, 0, torque_Nm, 0, 0])
    return _spatial_probes(station, station.contact_body, station.X_BC, np.array(loads), hold_s)


def measure_spatial_stiffness(config: StationConfig) -> SpatialCalibration:
    """The spatial station's calibration (``SpatialCalibration``): the workpiece probed
    where its kind says (``workpieces.WorkpieceKind.calibration_points``), the 3-D beam's
    torsion on the beam whatever the workpiece."""
    q0, _ = seat_pose(config)
    K_theory = arm6.cartesian_stiffness(arm6.jacobian(q0), spatial_joint_stiffness(config))
    K_tool = tool_stiffness_probe(config)
    spatial = config.spatial
    workpiece = workpiece_kind(config)
    locations, probed = workpiece.calibration_points(config)
    measured = []
    for c in probed:
        d = workpiece_probe(c, 0.5)
        measured.append(0.5 / d[2, 0] * 1e-3)
    theory = workpiece.normal_stiffness_theory_N_per_mm(config, locations)
    beam_config = with_overrides(config, {"spatial.workpiece": "beam"})
    torque = 0.05
    d = workpiece_probe(beam_config, 0.5, torque, TORSION_PROBE_HOLD_S)
    torsion = torque / abs(d[3, 1])
    return SpatialCalibration(
        tool_stiffness_N_per_m=K_tool.tolist(),
        tool_stiffness_analytic_N_per_m=K_theory.tolist(),
        workpiece=spatial.workpiece, workpiece_locations_m=locations,
        workpiece_normal_N_per_mm=[float(v) for v in measured],
        workpiece_normal_analytic_N_per_mm=[float(v) for v in theory],
        torsion_Nm_per_rad=float(torsion),
        torsion_analytic_Nm_per_rad=float(analytic_tip_stiffness(
            config.beam, config.tool_location_m).torsion_Nm_per_rad),
        beam_location_m=config.tool_location_m)


# The calibration of each station kind (``station.kinds``).
CALIBRATIONS = {PLANAR: measure_stiffness, SPATIAL: measure_spatial_stiffness}


def calibrate(config: StationConfig) -> Calibration | SpatialCalibration:
    """``drake-clamp calibrate``: the calibration of the station's kind (``station_kind``):
    ``measure_stiffness`` (planar) or ``measure_spatial_stiffness`` (spatial)."""
    return CALIBRATIONS[station_kind(config)](config)
