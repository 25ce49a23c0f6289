"""Clamp, then drill (issue 22 item 5, issue 31 item 4; docs/spatial.md, "Clamp, then
drill"): one diagram runs the spatial clamp (``systems.spatial_stiffness``) to its target;
then a drill on a feed slide goes through the panel while the clamp is held, its thrust and
torque applied as an external wrench between the end effector and the panel.

The end effector: a pressure foot on the F/T sensor's tool side, seated on the panel as a
one-sided contact with friction (``station.spatial.seat: foot``, ``spatial_station``): it
can lift off.  The spindle on its feed slide is mounted on the sensor's arm side (the
``ft_sensor`` body).  The cut's thrust and torque are a pair between the spindle's mount and
the panel at the hole; the loop closes around the sensor, which therefore measures the
foot's own force on the panel: the clamp force.  Held still, the foot's share of the
panel's load falls by the thrust.

The drill's LeafSystems are in ``systems`` (``systems.drill.Drill``, ``systems.drill_rig``:
``SlideFeed``, ``DrillWrenchApplier``; ``systems.breakthrough.BreakthroughDetector``); the
clamp is the scenario's ``spatial_clamp`` section to the ``drill`` section's target.  The
detector watches the spindle's torque; when it reports the breakthrough the slide feeds
``drill.overtravel_m`` further and retracts (its reaction); the run ends
``drill.after_exit_s`` after the slide is back.  ``run_drill_through`` runs one location and
method (``DrillRun``, its ``DrillRunSummary``); ``run_drill_campaign`` the whole of
``drake-clamp drill`` (``DrillCampaign``, whose ``as_dict()`` is its JSON), on the station
``DRILL_STATION`` sets.

Methods (``METHODS``, the registry's ``DRILLS``), from the clamp's end:

* ``hold``: no force feedback; the finished clamp holds its last command, and the clamp
  force dips by the thrust.
* ``admittance``: ``SpatialAdmittance`` on the forces (``ADMITTANCE_CHANNELS``), through
  the clamp's learned stiffness, holds the clamp's last settled forces, F_z at the target:
  the arm pushes harder by the thrust and backs off as the drill's lips exit.

The breakthrough's figures (``breakthrough``), from ``wrench_true`` (noise-free) and the
foot's contact: ``breakthrough_geometric_s``, when the drill's depth first reached the
exit of its last lip (t + L_p), and ``breakthrough_detected_s``, when the detector reported
it, both from the feed's start (``detection_delay_s`` the difference); peaks of |F_x|,
|F_y|, |T_x|, |T_y| from the tip's exit to ``after_exit_s`` after the last lip's (the
window, ``window_s``); ``clamp_force_min_fraction``, F_z's minimum from the feed's start
to the run's end over the set-point (``drill.target_normal_force_N``); ``lifted_off``,
the foot's contact lost (no point in contact, or no normal force) at any sample in that
time; ``normal_force_dip_N``, F_z over the second before the feed
(``normal_force_before_N``; ``wrench_before``, the whole wrench) less its minimum after;
``within_thresholds``, the window's peaks under the clamp's thresholds (7.5 N, 0.15 N m).
A run succeeds if the clamp did, the drill got through, the detector saw it, the clamp force
stayed at or above ``drill.min_clamp_fraction`` of its set-point with no lift-off, the
peaks were within the thresholds and the shared safety stop (``systems.safety``, the
scenario's ``safety`` limits, on the six-axis wrench) did not end it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from typing import Callable

import numpy as np
from pydrake.systems.primitives import Adder, LogVectorOutput, MatrixGain

from drake_clamp.errors import RunFailed, UserError
from drake_clamp.experiments.results import Result
from drake_clamp.experiments.runner import run_station
from drake_clamp.experiments.spatial_clamp import ClampCounters
from drake_clamp.methods import DRILLS, drill_method
from drake_clamp.physics.cutting import (THRUST_MODEL_SOURCE, DrillParameters,
                                         catalogue_feed_range_m, full_engagement_wrench)
from drake_clamp.scenario import DrillConfig, SafetyConfig, SpatialClampConfig, with_overrides
from drake_clamp.station import arm6
from drake_clamp.station.kinds import SPATIAL, station_kind
from drake_clamp.station.workpieces import workpiece_kind
from drake_clamp.systems.breakthrough import BreakthroughDetector
from drake_clamp.systems.drill import Drill
from drake_clamp.systems.drill_rig import DrillWrenchApplier, GuardedApproach, SlideFeed
from drake_clamp.systems.spatial_admittance import SpatialAdmittance
from drake_clamp.systems.spatial_stiffness import (SpatialStiffnessController,
                                                   add_spatial_stiffness_controller)
from drake_clamp.systems.velocity_stream import add_joint_velocity_stream

METHODS = tuple(DRILLS)  # the registry's (drake_clamp.methods)
# What the admittance holds under the foot: the forces [F_x, F_y, F_z], by the minimum-norm
# move of K's force rows (``SpatialAdmittance.engage``'s ``channels``).  Under the foot the
# tilts are soft (a 4 mm ring: K's T_x, T_y rows ~1-4 N m/rad against 10^3 N/rad for the
# forces, singular values down to 0.03), and through K^-1 the torques' noise moved the arm
# by mrad a period: at (375, 0) mm six axes slid the foot (|F_x| 9.4 N at F_z 20.7 N, its
# friction cone) and it left the panel within a second; F_z alone (K^-1's column) built up
# 8 N of F_y as it pushed.
ADMITTANCE_CHANNELS = (0, 1, 2)
_SHEAR, _TORQUE = [0, 1], [3, 4]

# What ``drake-clamp drill`` sets on the scenario's station, and why (said on the console
# and in the JSON).
DRILL_STATION = {"kind": "spatial", "spatial.workpiece": "panel", "spatial.seat": "foot"}
DRILL_STATION_WHY = ("the spatial station's panel under a pressure foot that can lift off; "
                     "the arm's 0.005 rad minimum move stays on: the clamp and the admittance "
                     "stream joint velocities (spatial_clamp.interface)")


class NotOnThePanelError(UserError):
    """The drill asked of a station that is not the spatial station's panel."""


def drill_parameters(drill: DrillConfig, panel) -> DrillParameters:
    """The drill of the scenario's ``drill`` section, through ``panel`` (a ``PanelConfig``)."""
    return DrillParameters(diameter_m=drill.diameter_m, point_angle_deg=drill.point_angle_deg,
                           spindle_speed_rpm=drill.spindle_speed_rpm,
                           workpiece_thickness_m=panel.thickness_m)


def travel_m(drill: DrillConfig, params: DrillParameters) -> float:
    """The slide's whole travel (m): the gap, the plate and the point, the overtravel."""
    return drill.gap_m + params.exit_depth_m + drill.overtravel_m


# ---- the typed results ---------------------------------------------------------------------
def _plain(value):
    """``value`` with every typed result in it as its ``as_dict()`` (plain JSON values)."""
    if isinstance(value, Result):
        return _plain(value.as_dict())
    if isinstance(value, dict):
        return {key: _plain(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(item) for item in value]
    return value


@dataclass(frozen=True)
class DrillFigures(Result):
    """The drill's figures: its size, speed and feed, the catalogue's feed range for its
    size (``feed_range_mm_per_rev``, ``cutting.catalogue_feed_range_m``) and whether the
    feed is in it, the plate, the model's thrust (N) and torque (N m) at full engagement
    and its source, and the largest thrust and spindle torque of the run."""

    diameter_mm: float
    spindle_speed_rpm: float
    feed_rate_mm_per_s: float
    feed_mm_per_rev: float
    feed_range_mm_per_rev: list
    feed_in_catalogue_range: bool
    plate_thickness_mm: float
    thrust_N: float
    torque_Nm: float
    thrust_model_source: str
    peak_thrust_N: float
    peak_torque_Nm: float


@dataclass(frozen=True)
class Breakthrough(Result):
    """The breakthrough's figures of the module docstring (``wrench_true``, N and N m, tool
    frame; ``window_s`` from the feed's start)."""

    peak_abs_shear_N: list
    peak_abs_torque_Nm: list
    normal_force_before_N: float
    wrench_before: list
    normal_force_after_N: float
    normal_force_dip_N: float
    normal_force_min_N: float
    normal_force_peak_N: float
    peak_abs_shear_while_drilling_N: list
    peak_abs_torque_while_drilling_Nm: list
    window_s: list
    clamp_force_min_fraction: float
    lifted_off: bool
    foot_force_min_N: float
    breakthrough_geometric_s: float
    breakthrough_detected_s: float | None
    detection_delay_s: float | None
    within_thresholds: bool


@dataclass(frozen=True)
class DrillRunSummary(Result):
    """One clamp-then-drill run: the ``method``, the ``clamp``'s counters, the ``drill``'s
    figures, ``succeeded``, ``failure_reason``, ``safety_stop`` (None or the shared stop's
    ``reason``, ``time_s``, ``channel``, ``wrench``, ...), ``stopped_on_safety``,
    ``safety_channel`` (the channel that stopped it, or None), ``saturated_channels``, and
    once the feed has run the ``breakthrough``, the run's ``wall_s``, ``clamp_time_s`` (s,
    simulated, from the sensor's tare to the clamp's end as the drill saw it: the feed's
    start less ``drill.settle_s``) and ``cycle_time_s`` (from the tare to the slide back
    after the retract: clamp, settle, drill, retract; left out of the JSON while None)."""

    method: str
    clamp: ClampCounters
    drill: DrillFigures
    succeeded: bool
    failure_reason: str
    safety_stop: dict | None
    stopped_on_safety: bool = False
    safety_channel: str | None = None
    saturated_channels: list = field(default_factory=list)
    breakthrough: Breakthrough | None = None
    wall_s: float | None = None
    clamp_time_s: float | None = None
    cycle_time_s: float | None = None

    OUTCOME = ("breakthrough", "succeeded", "failure_reason", "safety_stop", "stopped_on_safety",
               "safety_channel", "saturated_channels", "clamp_time_s", "cycle_time_s")
    # issue 31's keys, flat in the campaign's JSON (other tools read them)
    KEYS = ("clamp_force_min_fraction", "lifted_off", "breakthrough_detected_s",
            "breakthrough_geometric_s")
    DRILL_KEYS = {"feed_mm_per_rev": "feed_mm_per_rev", "drill_diameter_mm": "diameter_mm",
                  "thrust_N": "thrust_N", "thrust_model_source": "thrust_model_source"}

    def as_dict(self) -> dict:
        return {key: _plain(value) for key, value in super().as_dict().items()
                if value is not None or key in ("safety_stop", "safety_channel")}

    def keys(self) -> dict:
        """Issue 31's flat keys of this run (``KEYS`` from the breakthrough, None without
        one; ``DRILL_KEYS`` from the drill's figures)."""
        b = self.breakthrough
        flat = {key: (getattr(b, key) if b is not None else None) for key in self.KEYS}
        flat.update({key: getattr(self.drill, name) for key, name in self.DRILL_KEYS.items()})
        return flat

    def outcome(self) -> dict:
        """What the campaign's JSON keeps of a run (``OUTCOME``, those present, and
        ``keys()``)."""
        d = self.as_dict()
        return {**self.keys(), **{key: d[key] for key in self.OUTCOME if key in d}}


@dataclass
class DrillRun:
    """One clamp-then-drill run: ``summary`` (``DrillRunSummary``) and the traces for plots:
    ``time_s`` (s, from the feed's start), ``wrench`` (n x 6, ``wrench_true``), ``thrust_N``
    (n); ``admittance_offset_rad`` (6): what the admittance had added to the clamp's joint
    command by the run's end (the map clamp's shear hold, then the drilling's hold)."""

    summary: DrillRunSummary
    time_s: np.ndarray
    wrench: np.ndarray
    thrust_N: np.ndarray
    admittance_offset_rad: np.ndarray


@dataclass(frozen=True)
class DrillLocation(Result):
    """One panel location of the campaign: ``location_m`` [x, y], the first method's
    ``clamp``, each method's run (``runs``: method -> ``DrillRun``; in the JSON as
    ``methods``, each run's ``outcome``) and ``succeeded`` (every run)."""

    location_m: list
    clamp: ClampCounters
    runs: dict = field(repr=False)
    succeeded: bool

    def as_dict(self) -> dict:
        """With issue 31's keys flat (``DrillRunSummary.keys``) over the methods: the
        lowest ``clamp_force_min_fraction``, ``lifted_off`` if any lifted off, the latest
        ``breakthrough_detected_s`` (None if one was not detected), the drill's; the first
        method's ``clamp_time_s`` and ``cycle_time_s`` (each method's in ``methods``)."""
        keys = [r.summary.keys() for r in self.runs.values()]
        fractions = [k["clamp_force_min_fraction"] for k in keys]
        detected = [k["breakthrough_detected_s"] for k in keys]
        flat = dict(keys[0]) if keys else {}
        if keys:
            flat.update(
                clamp_force_min_fraction=None if None in fractions else min(fractions),
                lifted_off=any(bool(k["lifted_off"]) for k in keys),
                breakthrough_detected_s=None if None in detected else max(detected))
        first = next(iter(self.runs.values())).summary if self.runs else None
        times = {key: getattr(first, key, None) for key in ("clamp_time_s", "cycle_time_s")}
        return {"location_m": list(self.location_m), **flat, **times,
                "clamp": self.clamp.as_dict(),
                "methods": {m: r.summary.outcome() for m, r in self.runs.items()},
                "succeeded": self.succeeded}


@dataclass(frozen=True)
class DrillCampaign(Result):
    """``drake-clamp drill``'s summary (its JSON): per location (``locations``) the
    ``DrillLocation``; the ``drill``'s figures (the last location's first method's; [] with
    no location); the ``station_overrides`` (``DRILL_STATION``) and why; ``succeeded``
    (every run); the wall time (s); ``clamp_method`` (``drill.clamp``) and, with the map,
    ``map_learning`` (``DrillMap.as_dict``: its learning runs, their simulated time) and
    ``comparison`` (``compare_cycles``; None without the spatial clamp's runs beside)."""

    locations: tuple
    drill: DrillFigures | None
    station_overrides: dict
    station_overrides_why: str
    succeeded: bool
    wall_time_s: float
    clamp_method: str = "spatial"
    map_learning: dict | None = None
    comparison: dict | None = None

    def as_dict(self) -> dict:
        return {"locations": _plain(self.locations),
                "drill": _plain(self.drill) if self.locations else [],
                "station_overrides": self.station_overrides,
                "station_overrides_why": self.station_overrides_why,
                "succeeded": self.succeeded, "wall_time_s": self.wall_time_s,
                "clamp_method": self.clamp_method, "map_learning": _plain(self.map_learning),
                "comparison": _plain(self.comparison)}


# ---- the clamp phase -----------------------------------------------------------------------
class SpatialClampPhase:
    """The spatial clamp's phase as the drill sees it (``SpatialClamp.add``): the guarded
    approach and the controller, their sum the joint position command ``command`` (an
    output port, rad).  ``finished``, ``counters``, ``stiffness`` (K, for the admittance)
    and ``held_wrench`` (the last settled wrench) at a root context.  It holds no shear by
    the admittance while it clamps (``shear_hold_from_s`` None): the clamp does."""

    shear_hold_from_s = None

    def __init__(self, controller: SpatialStiffnessController, approach: GuardedApproach,
                 command):
        self.controller, self.approach, self.command = controller, approach, command

    def _context(self, root):
        return self.controller.GetMyContextFromRoot(root)

    def finished(self, root) -> bool:
        return self.controller.finished(self._context(root))

    def counters(self, root) -> dict:
        return self.controller.counters(self._context(root))

    def stiffness(self, root) -> np.ndarray:
        return self.controller.stiffness(self._context(root))

    def held_wrench(self, root) -> np.ndarray:
        return self.controller.settled_points(self._context(root))[2][-1].copy()


@dataclass(frozen=True)
class SpatialClamp:
    """The drill's clamp by ``drake-clamp drill`` (``drill.clamp: spatial``): the guarded
    approach to ``drill.preload_N``, then the spatial clamp (Algorithm 3 on six joints) to
    the target, its moves and the approach's summed into one joint position command."""

    name: str = "spatial"

    def add(self, builder, station, drill: DrillConfig, clamp: SpatialClampConfig,
            safety: SafetyConfig) -> SpatialClampPhase:
        period = station.config.arm.command_period_s
        tare = station.config.sensor.tare_time_s
        controller = add_spatial_stiffness_controller(builder, station, clamp,
                                                      connect_command=False, safety=safety)
        q0 = station.initial_joint_angles  # the approach: along the tool's axis, nominally
        approach = builder.AddNamedSystem("approach", GuardedApproach(
            np.linalg.solve(station.kinematics.jacobian(q0), station.along_tool(1.0)),
            drill.approach_speed_m_per_s, drill.preload_N, tare + period, period))
        builder.Connect(station.diagram.GetOutputPort("wrench_measured"),
                        approach.GetInputPort("wrench_measured"))
        command = builder.AddNamedSystem("clamp_plus_approach", Adder(2, 6))
        builder.Connect(controller.GetOutputPort("joint_position_command"),
                        command.get_input_port(0))
        builder.Connect(approach.get_output_port(), command.get_input_port(1))
        return SpatialClampPhase(controller, approach, command.get_output_port())


MAP_JUDGED_OVER_S = 0.5  # the map clamp's end is judged on the mean wrench over this (s)


class MapClampPhase:
    """A pose map's clamp as the drill sees it (``MapClamp.add``): the map's source, its
    velocity integrated into the joint position command ``command``.  Finished at the
    profile's end (``end_s``), judged then (once) on the measured wrench's mean over the
    last ``MAP_JUDGED_OVER_S``: F_z within ``tolerance`` of ``target_N``, |F_x|, |F_y| under
    the clamp's shear threshold, |T_x|, |T_y| under its torque threshold, the spatial
    clamp's own thresholds.  ``stiffness``: the nominal model's K given (for the
    admittance); ``held_wrench``: the judged mean; ``shear_hold_from_s``: when the drill's
    admittance starts holding F_x, F_y at zero (s, simulated: the profile's start), or None
    (``hold_shear`` off)."""

    def __init__(self, source, integrator, log, end_s: float, target_N: float,
                 tolerance: float, clamp: SpatialClampConfig, stiffness,
                 hold_shear: bool = False):
        self.source, self.integrator, self.log = source, integrator, log
        self.command = integrator.get_output_port()
        self.end_s, self.target_N, self.tolerance = float(end_s), float(target_N), tolerance
        self.shear_N, self.torque_Nm = clamp.shear_threshold_N, clamp.torque_threshold_Nm
        self._stiffness = np.asarray(stiffness, dtype=float)
        self._judged: dict | None = None
        self.shear_hold_from_s = float(source.profile_start_s) if hold_shear else None

    def finished(self, root) -> bool:
        if root.get_time() < self.end_s - 1e-9:
            return False
        if self._judged is None:
            log = self.log.FindLog(root)
            t, W = log.sample_times(), log.data().T
            wrench = np.mean(W[t >= t[-1] - MAP_JUDGED_OVER_S + 1e-9], axis=0)
            self._judged = {"wrench": wrench, **judge_map_clamp(
                wrench, self.target_N, self.tolerance, self.shear_N, self.torque_Nm)}
        return True

    def counters(self, root) -> dict:
        judged = self._judged if self.finished(root) else {
            "succeeded": False, "failure_reason": "the map's profile did not end"}
        return {"succeeded": judged["succeeded"], "failure_reason": judged["failure_reason"],
                "iterations": 0, "increments": 0, "corrections": 0, "probes": 0,
                "filter_updates": 0}

    def stiffness(self, root) -> np.ndarray:
        return self._stiffness.copy()

    def held_wrench(self, root) -> np.ndarray:
        return np.array(self._judged["wrench"], dtype=float)


def judge_map_clamp(wrench, target_N: float, tolerance: float, shear_N: float,
                    torque_Nm: float) -> dict:
    """Whether a map's clamp got there: ``wrench`` (6: [F; T], N, N m, T) with F_z within
    ``tolerance`` (a fraction) of ``target_N``, |F_x|, |F_y| under ``shear_N`` and |T_x|,
    |T_y| under ``torque_Nm``.  ``{"succeeded", "failure_reason"}``."""
    W = np.asarray(wrench, dtype=float)
    reasons = []
    if abs(W[2] / target_N - 1.0) > tolerance:
        reasons.append(f"F_z {W[2]:.2f} N is not within {tolerance:.0%} of {target_N:g} N")
    if max(abs(W[0]), abs(W[1])) >= shear_N:
        reasons.append(f"shear {max(abs(W[0]), abs(W[1])):.2f} N over {shear_N:g} N")
    if max(abs(W[3]), abs(W[4])) >= torque_Nm:
        reasons.append(f"torque {max(abs(W[3]), abs(W[4])):.3f} N m over {torque_Nm:g} N m")
    return {"succeeded": not reasons, "failure_reason": "; ".join(reasons)}


@dataclass(frozen=True)
class MapClamp:
    """The drill's clamp by a pose map (``drill.clamp: map``) at one hole: ``pose_map`` (a
    ``ForceGridMap`` there, ``panel_map.map_at_location``) along ``profile`` (the sigmoid
    to the target), from ``start_s`` (s, simulated, after the sensor's tare), tracked on the
    joint sensor at ``tracking_gain_per_s``, the set-point led by ``setpoint_lead_rad_per_N``
    (``panel_map.setpoint_lead``); ``stiffness``: the nominal K there
    (``panel_map.command_stiffness``) for the admittance; ``tolerance``: the final F_z's
    (``replay.final_force_tolerance``); ``hold_shear``: the drill's admittance holds F_x,
    F_y at zero through ``stiffness`` from the profile's start to its end
    (``MapClampPhase.shear_hold_from_s``).  No approach and no probes: the map's path from
    the seat is the approach."""

    pose_map: object
    profile: object
    start_s: float
    tracking_gain_per_s: float
    setpoint_lead_rad_per_N: np.ndarray
    stiffness: np.ndarray
    tolerance: float
    hold_shear: bool = False
    name: str = "map"

    def add(self, builder, station, drill: DrillConfig, clamp: SpatialClampConfig,
            safety: SafetyConfig) -> MapClampPhase:
        from drake_clamp.systems.pose_map_source import (JointCommandIntegrator,
                                                         add_pose_map_source)
        period = station.config.arm.command_period_s
        source = add_pose_map_source(builder, station, self.pose_map, self.profile,
                                     self.start_s, 0.0, connect_to_map=False,
                                     tracking_gain_per_s=self.tracking_gain_per_s,
                                     drive_station=False,
                                     setpoint_lead_rad_per_N=self.setpoint_lead_rad_per_N)
        integrator = builder.AddNamedSystem("map_command", JointCommandIntegrator(
            station.initial_joint_angles, period))
        builder.Connect(source.GetOutputPort("joint_velocity_command"),
                        integrator.get_input_port())
        log = LogVectorOutput(station.diagram.GetOutputPort("wrench_measured"), builder, period)
        return MapClampPhase(source, integrator, log,
                             source.profile_start_s + self.profile.duration_s,
                             drill.target_normal_force_N, self.tolerance, clamp, self.stiffness,
                             self.hold_shear)


# ---- one run -------------------------------------------------------------------------------
@dataclass(frozen=True)
class DrillHandles:
    """What the drill's ``add_commander`` added: the clamp's phase (``SpatialClampPhase`` or
    ``MapClampPhase``), the admittance, the slide's feed, the drill, the breakthrough
    detector and the logs of the drill's wrench, the drill's state and the foot's contact."""

    clamp: object
    admittance: SpatialAdmittance
    feed: SlideFeed
    drill: Drill
    detector: BreakthroughDetector
    log: object
    depth_log: object
    foot_log: object


def _check_drill_station(station_config) -> None:
    if station_kind(station_config) is not SPATIAL:
        raise NotOnThePanelError("station.kind: the drill runs on the spatial station's panel "
                                 f"(station.kind: spatial, got {station_config.kind!r})")
    if workpiece_kind(station_config).name != "panel":
        raise NotOnThePanelError("station.spatial.workpiece: the drill runs on the panel "
                                 f"(got {station_config.spatial.workpiece!r})")
    if station_config.spatial.seat != "foot":
        raise NotOnThePanelError("station.spatial.seat: the drill's clamp is a pressure foot "
                                 f"(seat: foot, got {station_config.spatial.seat!r})")


def drill_clamp_config(station_config, drill: DrillConfig,
                       clamp: SpatialClampConfig) -> SpatialClampConfig:
    """The spatial clamp the drill runs: ``clamp`` to ``drill.target_normal_force_N``,
    started ``drill.approach_s`` after the sensor's tare."""
    return replace(clamp, target_normal_force_N=drill.target_normal_force_N,
                   start_s=station_config.sensor.tare_time_s + drill.approach_s)


def run_drill_through(station_config, drill: DrillConfig, method: str = "admittance",
                      max_duration_s: float = 200.0, meshcat=None,
                      safety: SafetyConfig = SafetyConfig(),
                      clamp: SpatialClampConfig = SpatialClampConfig(),
                      clamper=SpatialClamp()) -> DrillRun:
    """Clamp, then drill (``drill``, the scenario's section) with ``method`` (``METHODS``)
    on the panel of ``station_config`` (``kind: spatial``, ``spatial.workpiece: panel``,
    ``spatial.seat: foot``) at its ``spatial.location_*``; the clamp is ``clamper``'s
    (``SpatialClamp``: ``clamp``, the scenario's ``spatial_clamp``, to the section's target;
    or ``MapClamp``), and whichever got the foot there the drilling is the same.
    ``safety``: the shared safety stop's limits (the scenario's ``safety``), which end the
    run at the first sample over one, in the clamp or in the drilling."""
    feedback = drill_method(method).feedback
    _check_drill_station(station_config)
    params = drill_parameters(drill, station_config.spatial.panel)
    tare = station_config.sensor.tare_time_s
    clamp = drill_clamp_config(station_config, drill, clamp)
    travel = travel_m(drill, params)
    full_torque = full_engagement_wrench(params, params.feed_per_rev_m(drill.feed_rate_m_per_s))[1]

    def add_commander(builder, station) -> DrillHandles:
        arm = station.config.arm
        period = arm.command_period_s
        phase = clamper.add(builder, station, drill, clamp, safety)
        admittance = builder.AddNamedSystem("admittance", SpatialAdmittance(
            period, drill.admittance_gain_per_period))
        diagram = station.diagram
        builder.Connect(phase.command, admittance.GetInputPort("base_command"))
        builder.Connect(diagram.GetOutputPort("wrench_measured"),
                        admittance.GetInputPort("wrench_measured"))
        if diagram.HasInputPort("joint_velocity_command"):  # streamed as joint velocities
            stream = add_joint_velocity_stream(builder, station)
            builder.Connect(admittance.GetOutputPort("joint_position_command"),
                            stream.GetInputPort("joint_position_command"))
        else:
            builder.Connect(admittance.GetOutputPort("joint_position_command"),
                            diagram.GetInputPort("joint_position_command"))
        feed = builder.AddNamedSystem("slide_feed", SlideFeed(
            drill.feed_rate_m_per_s, travel, period, drill.overtravel_m,
            drill.retract_rate_m_per_s))
        drill_system = builder.AddNamedSystem("drill", Drill(params, period, -drill.gap_m))
        builder.Connect(feed.GetOutputPort("feed_rate_m_per_s"),
                        drill_system.GetInputPort("feed_rate_m_per_s"))
        detector = builder.AddNamedSystem("breakthrough_detector", BreakthroughDetector(
            period, drill.breakthrough_arm_fraction * full_torque,
            drill.breakthrough_release_fraction))
        spindle = builder.AddNamedSystem("spindle_torque", MatrixGain(np.array([[0.0, 1.0]])))
        builder.Connect(drill_system.GetOutputPort("drill_wrench"), spindle.get_input_port())
        builder.Connect(spindle.get_output_port(), detector.GetInputPort("spindle_torque_Nm"))
        builder.Connect(detector.GetOutputPort("breakthrough"), feed.GetInputPort("breakthrough"))
        plant = station.plant
        tool_frame = plant.GetFrameByName(arm6.TOOL_FRAME)
        mount = plant.GetJointByName(arm6.SENSOR_JOINT).parent_body()
        applier = builder.AddNamedSystem("drill_wrench", DrillWrenchApplier(
            tool_frame.body().index(), tool_frame.GetFixedPoseInBodyFrame(), mount.index(),
            station.contact_body.index()))
        builder.Connect(drill_system.GetOutputPort("tool_spatial_force"),
                        applier.GetInputPort("tool_spatial_force"))
        builder.Connect(diagram.GetOutputPort("body_poses"), applier.GetInputPort("body_poses"))
        builder.Connect(applier.get_output_port(), diagram.GetInputPort("external_force"))
        log = LogVectorOutput(drill_system.GetOutputPort("drill_wrench"), builder, period)
        depth_log = LogVectorOutput(drill_system.GetOutputPort("state"), builder, period)
        foot_log = LogVectorOutput(diagram.GetOutputPort("foot_contact"), builder, period)
        return DrillHandles(phase, admittance, feed, drill_system, detector, log,
                            depth_log, foot_log)

    def stop(root, handles: DrillHandles) -> bool:
        phase, feed = handles.clamp, handles.feed
        feed_context = feed.GetMyMutableContextFromRoot(root)
        t, t0 = root.get_time(), feed.start(feed_context)
        if np.isfinite(t0):
            done = feed.state(feed_context).done_s
            return bool(np.isfinite(done) and t >= done + drill.after_exit_s)
        admittance = handles.admittance
        admittance_context = admittance.GetMyMutableContextFromRoot(root)
        if not phase.finished(root):
            hold_from = phase.shear_hold_from_s
            if (hold_from is not None and t >= hold_from
                    and not admittance.engaged(admittance_context)):
                admittance.engage(admittance_context, phase.stiffness(root), np.zeros(6),
                                  channels=_SHEAR)
            return False
        if not phase.counters(root)["succeeded"]:
            return True
        feed.start_at(feed_context, t + drill.settle_s)
        if feedback:  # hold the clamp's last settled wrench, F_z at the target
            reference = phase.held_wrench(root)
            reference[2] = clamp.target_normal_force_N
            admittance.engage(admittance_context, phase.stiffness(root), reference,
                              channels=ADMITTANCE_CHANNELS)
        else:  # hold still: keep what the shear's hold moved, if anything
            admittance.disengage(admittance_context)
        return False

    trace = run_station(station_config, add_commander, max_duration_s, stop=stop,
                        check_period_s=0.1, meshcat=meshcat, safety=safety,
                        interface=clamp.interface)
    handles: DrillHandles = trace.handles
    phase, feed = handles.clamp, handles.feed
    counters = ClampCounters(**phase.counters(trace.context))
    t0 = feed.start(feed.GetMyContextFromRoot(trace.context))
    done = feed.state(feed.GetMyContextFromRoot(trace.context)).done_s
    times, W = trace.time_s, trace["wrench_true"]
    offset = handles.admittance.offset(handles.admittance.GetMyContextFromRoot(trace.context))
    log = handles.log.FindLog(trace.context)
    thrust = np.interp(times, log.sample_times(), log.data()[0], left=0.0, right=0.0)
    summary = DrillRunSummary(method=method, clamp=counters,
                              drill=_drill_figures(drill, params, log), succeeded=False,
                              failure_reason="", safety_stop=trace.safety_stop,
                              **trace.safety_keys())
    if not np.isfinite(t0):
        finished = phase.finished(trace.context)  # a failed clamp ends the run where it ends
        if finished:
            reason = f"the clamp failed: {counters.failure_reason}"
        elif trace.stopped_on_safety:
            reason = f"safety stop in the clamp: {trace.safety_stop['reason']}"
        else:
            reason = f"the clamp did not finish in {max_duration_s} s"
        return DrillRun(replace(summary, failure_reason=reason, clamp_time_s=float(
            trace.context.get_time() - tare) if finished else None), times, W, thrust, offset)
    before, during = (times >= t0 - drill.settle_s) & (times < t0), times >= t0
    if not np.any(during):  # the safety stop ended the run before the feed started
        reason = f"safety stop: {trace.safety_stop['reason']}"
        return DrillRun(replace(summary, failure_reason=reason), times - t0, W, thrust, offset)
    depth = handles.depth_log.FindLog(trace.context)
    depth_t, depth_m = depth.sample_times(), depth.data()[0]
    foot = handles.foot_log.FindLog(trace.context)
    foot_t, foot_N, foot_points = foot.sample_times(), foot.data()[0], foot.data()[1]

    def first_reached(z):
        hit = np.flatnonzero(depth_m >= z - 1e-12)
        return float(depth_t[hit[0]]) if hit.size else np.inf

    t_tip_exit, t_exit = first_reached(params.workpiece_thickness_m), first_reached(
        params.exit_depth_m)
    through_ok = np.isfinite(t_exit)
    through = (times >= t_tip_exit) & (times <= t_exit + drill.after_exit_s)
    if not np.any(through):  # the run ended before the tip's exit: the peaks are the drilling's
        through = during
    detected_s = handles.detector.state(
        handles.detector.GetMyContextFromRoot(trace.context)).detected_s
    detected = bool(np.isfinite(detected_s))
    fz_before = float(np.mean(W[before, 2]))
    clamp_force_min = float(np.min(W[during, 2]))
    fraction = clamp_force_min / clamp.target_normal_force_N
    on = foot_t >= t0
    lifted_off = bool(np.any(foot_points[on] < 1) or np.any(foot_N[on] <= 0.0))
    peak_abs_shear = np.max(np.abs(W[through][:, _SHEAR]), axis=0).tolist()
    peak_abs_torque = np.max(np.abs(W[through][:, _TORQUE]), axis=0).tolist()
    within = bool(max(peak_abs_shear) < clamp.shear_threshold_N
                  and max(peak_abs_torque) < clamp.torque_threshold_Nm)
    breakthrough = Breakthrough(
        peak_abs_shear_N=peak_abs_shear,
        peak_abs_torque_Nm=peak_abs_torque,
        normal_force_before_N=fz_before,
        wrench_before=np.mean(W[before], axis=0).tolist(),
        normal_force_after_N=float(np.mean(W[times >= times[-1] - 0.25, 2])),
        normal_force_dip_N=fz_before - clamp_force_min,
        normal_force_min_N=clamp_force_min,
        normal_force_peak_N=float(np.max(W[during, 2])),
        peak_abs_shear_while_drilling_N=np.max(np.abs(W[during][:, _SHEAR]), axis=0).tolist(),
        peak_abs_torque_while_drilling_Nm=np.max(np.abs(W[during][:, _TORQUE]), axis=0).tolist(),
        window_s=[t_tip_exit - t0, t_exit + drill.after_exit_s - t0],
        clamp_force_min_fraction=fraction,
        lifted_off=lifted_off,
        foot_force_min_N=float(np.min(foot_N[on])),
        breakthrough_geometric_s=t_exit - t0 if through_ok else None,
        breakthrough_detected_s=detected_s - t0 if detected else None,
        detection_delay_s=detected_s - t_exit if detected and through_ok else None,
        within_thresholds=within)
    reasons = [text for bad, text in (
        (not through_ok, "the run ended before the drill was through"),
        (not detected, "no breakthrough detected"),
        (fraction < drill.min_clamp_fraction,
         f"the clamp force fell to {fraction:.0%} of its set-point (under "
         f"{drill.min_clamp_fraction:.0%})"),
        (lifted_off, "the foot lifted off"),
        (not within, "the shear or torque passed the clamp's thresholds at the breakthrough"),
        (trace.stopped_on_safety,
         f"safety stop: {(trace.safety_stop or {}).get('reason')}")) if bad]
    summary = replace(summary, breakthrough=breakthrough, succeeded=not reasons,
                      failure_reason="; ".join(reasons), wall_s=trace.wall_s,
                      clamp_time_s=float(t0 - drill.settle_s - tare),
                      cycle_time_s=float(done - tare) if np.isfinite(done) else None)
    return DrillRun(summary, times - t0, W, thrust, offset)


def _drill_figures(drill: DrillConfig, params: DrillParameters, log) -> DrillFigures:
    feed = params.feed_per_rev_m(drill.feed_rate_m_per_s)
    low, high = catalogue_feed_range_m(params.diameter_m)
    thrust, torque = full_engagement_wrench(params, feed)
    return DrillFigures(
        diameter_mm=params.diameter_m * 1e3, spindle_speed_rpm=params.spindle_speed_rpm,
        feed_rate_mm_per_s=drill.feed_rate_m_per_s * 1e3,
        feed_mm_per_rev=feed * 1e3, feed_range_mm_per_rev=[low * 1e3, high * 1e3],
        feed_in_catalogue_range=bool(low - 1e-12 <= feed <= high + 1e-12),
        plate_thickness_mm=params.workpiece_thickness_m * 1e3,
        thrust_N=float(thrust), torque_Nm=float(torque),
        thrust_model_source=THRUST_MODEL_SOURCE,
        peak_thrust_N=float(np.max(log.data()[0])),
        peak_torque_Nm=float(np.max(log.data()[1])))


# ---- the campaign --------------------------------------------------------------------------
def drill_station(station_config):
    """The station ``drake-clamp drill`` runs on: ``station_config`` with ``DRILL_STATION``."""
    return with_overrides(station_config, DRILL_STATION)


def _drill_at(scenario, station, clamper_at, meshcat, progress, label: str = "") -> list:
    """Every run of the campaign at ``drill.locations_*``: each location with each method
    (``METHODS``), the clamp ``clamper_at([x, y])`` (None: ``run_drill_through``'s default,
    the spatial clamp) (``DrillLocation`` each)."""
    c = scenario.drill
    locations = []
    for k, (x, y) in enumerate(zip(c.locations_x_m, c.locations_y_m)):
        here = with_overrides(station, {"spatial.location_x_m": x, "spatial.location_y_m": y})
        clamper = clamper_at([x, y]) if clamper_at is not None else None
        runs = {}
        for method in METHODS:
            progress(f"  ({1e3 * x:.0f}, {1e3 * y:.0f}) mm, {label}{method} ...")
            extra = {"clamper": clamper} if clamper is not None else {}
            runs[method] = run_drill_through(
                here, c, method, meshcat=meshcat if (k == 0 and drill_method(method).feedback)
                else None, safety=scenario.safety, clamp=scenario.spatial_clamp, **extra)
            summary = runs[method].summary
            if not summary.succeeded:
                progress(f"    failed: {summary.failure_reason}")
        first = runs[METHODS[0]].summary
        locations.append(DrillLocation(
            location_m=[x, y], clamp=first.clamp, runs=runs,
            succeeded=all(r.summary.succeeded for r in runs.values())))
    return locations


def run_drill_campaign(scenario, meshcat=None,
                       progress: Callable[[str], None] = lambda line: None) -> DrillCampaign:
    """``drake-clamp drill``'s runs: clamp, then drill, at each of ``drill.locations_*``
    with each method (``METHODS``), on the scenario's station with ``DRILL_STATION`` set, the
    clamp ``drill.clamp``'s (``spatial``: the scenario's ``spatial_clamp``; ``map``: first
    ``learn_drill_map``, then its ``MapClamp`` at every hole and, with
    ``drill.map_compare_spatial``, the spatial clamp's runs at the same holes for
    ``compare_cycles``), the safety stop its ``safety``.  The first location's runs with
    feedback are recorded into ``meshcat`` (if given).  ``progress`` gets one line per run
    (and one per failed run)."""
    c = scenario.drill
    station = drill_station(scenario.station)
    progress(f"clamp, then drill: the station with {DRILL_STATION} ({DRILL_STATION_WHY})")
    start = time.perf_counter()
    learned = comparison = None
    if c.clamp == "map":
        learned = learn_drill_map(scenario, progress)
        locations = _drill_at(scenario, station, lambda xy: map_clamper(scenario, learned, xy),
                              meshcat, progress, "map clamp, ")
        if c.map_compare_spatial:
            spatial = _drill_at(scenario, station, None, None, progress, "spatial clamp, ")
            comparison = compare_cycles(locations, spatial, learned.map_learning_time_s)
            progress(comparison["summary"])
    else:
        locations = _drill_at(scenario, station, None, meshcat, progress)
    first = locations[-1].runs[METHODS[0]].summary if locations else None
    return DrillCampaign(locations=tuple(locations), drill=first.drill if first else None,
                         station_overrides=DRILL_STATION,
                         station_overrides_why=DRILL_STATION_WHY,
                         succeeded=all(loc.succeeded for loc in locations),
                         wall_time_s=time.perf_counter() - start, clamp_method=c.clamp,
                         map_learning=learned, comparison=comparison)


# ---- the clamp by the map ------------------------------------------------------------------
@dataclass(frozen=True)
class FootLearnSummary:
    """One learning run under the foot (``run_foot_learn``): whether the clamp succeeded,
    why not, its wall time (s) and ``duration_s`` (s, simulated, from the sensor's tare to
    the clamp's end)."""

    succeeded: bool
    failure_reason: str
    wall_s: float
    duration_s: float


FOOT_LEARN_MAX_DURATION_S = 400.0  # simulated: as spatial_learn's


def run_foot_learn(scenario) -> tuple:
    """One learning run on the drill's station (``station.spatial.seat: foot``, at its
    ``spatial.location_*``): the drill's clamp (``SpatialClamp``: the approach, then the
    spatial clamp to ``drill.target_normal_force_N``) slowed to
    ``pose_map.normal_force_increment_N`` (``spatial_learn.learning_scenario``), until it
    finishes.  Its interaction log (``spatial_learn.clamp_log``) with the seat two periods
    after the tare as the ``initial`` row (F_z ~ 0: the foot seats with no force), and a
    ``FootLearnSummary``; ``experiments.panel_map.measure``'s ``learn``."""
    from types import SimpleNamespace

    from drake_clamp.experiments.spatial_learn import clamp_log, learning_scenario

    scenario = learning_scenario(scenario)
    config, drill = scenario.station, scenario.drill
    _check_drill_station(config)
    clamp = drill_clamp_config(config, drill, scenario.spatial_clamp)
    tare = config.sensor.tare_time_s

    def add_commander(builder, station) -> SpatialClampPhase:
        phase = SpatialClamp().add(builder, station, drill, clamp, scenario.safety)
        if station.diagram.HasInputPort("joint_velocity_command"):
            stream = add_joint_velocity_stream(builder, station)
            builder.Connect(phase.command, stream.GetInputPort("joint_position_command"))
        else:
            builder.Connect(phase.command, station.diagram.GetInputPort("joint_position_command"))
        return phase

    trace = run_station(config, add_commander, FOOT_LEARN_MAX_DURATION_S,
                        stop=lambda root, phase: phase.finished(root), check_period_s=0.1,
                        safety=scenario.safety, interface=clamp.interface)
    phase: SpatialClampPhase = trace.handles
    counters = phase.counters(trace.context)
    settled = phase.controller.settled_points(phase.controller.GetMyContextFromRoot(trace.context))
    location = [config.spatial.location_x_m, config.spatial.location_y_m]
    log = clamp_log(SimpleNamespace(settled=settled), trace.time_s,
                    trace["joint_position_measured"], trace["wrench_measured"], location,
                    tare + 2 * config.arm.command_period_s,
                    (clamp.shear_threshold_N, clamp.torque_threshold_Nm))
    reason = counters["failure_reason"]
    if not phase.finished(trace.context):
        reason = (f"safety stop: {trace.safety_stop['reason']}" if trace.stopped_on_safety
                  else f"the clamp did not finish in {FOOT_LEARN_MAX_DURATION_S} s")
    return log, FootLearnSummary(
        succeeded=bool(counters["succeeded"]) and not trace.stopped_on_safety,
        failure_reason=reason, wall_s=trace.wall_s,
        duration_s=float(trace.context.get_time() - tare))


class MapLearningError(RunFailed):
    """No learning run of the drill's map succeeded: there is no map to clamp by."""


@dataclass(frozen=True)
class DrillMap(Result):
    """The drill's panel map (``learn_drill_map``): the measured ``locations_m`` [[x, y]],
    each run's ``succeeded`` and settled ``poses``, ``learning_runs`` (how many),
    ``map_learning_time_s`` (s, simulated, the runs' sum, each from the tare to the clamp's
    end) and ``learning_wall_s``; the replay's ``replay_speed`` and ``profile_duration_s``;
    ``shear_hold`` (``drill.map_shear_hold``: the shear held at zero by the admittance while
    the map pushes, the profile untracked); ``gp`` (the ``PanelGpMap``, not in the JSON)."""

    locations_m: list
    succeeded: list
    poses: list
    learning_runs: int
    map_learning_time_s: float
    learning_wall_s: float
    replay_speed: float
    profile_duration_s: float
    shear_hold: bool = False
    gp: object = field(repr=False, default=None)

    def as_dict(self) -> dict:
        d = super().as_dict()
        del d["gp"]
        return d


class NominalPoseMap:
    """The map with no measurement (``drill.map_prior_only``): the nominal plate prior
    ``prior`` (a ``PanelPriorMean``) as a map's ``predict(force_N, location_m)`` -> (mean
    (n, 6) rad, std 0)."""

    def __init__(self, prior):
        self.prior = prior

    def predict(self, force_N, location_m):
        force = np.atleast_1d(np.asarray(force_N, dtype=float)).ravel()
        return self.prior.at(force, location_m), np.zeros((len(force), len(self.prior.theta0_rad)))


def map_scenario(scenario):
    """The drill map's scenario: the drill's station (``DRILL_STATION``) and the spatial
    clamp's target the drill's, as what the map (its prior, its bounds) is learned to."""
    return with_overrides(scenario, {
        **{f"station.{k}": v for k, v in DRILL_STATION.items()},
        "spatial_clamp.target_normal_force_N": scenario.drill.target_normal_force_N},
        where="the drill's map, with")


def learn_drill_map(scenario, progress: Callable[[str], None] = lambda line: None) -> DrillMap:
    """The panel map of ``drill.clamp: map``: a learning run (``run_foot_learn`` through
    ``panel_map.measure``, the sensor seed ``panel_map.location_seed``'s) at each of
    ``drill.map_locations_*`` on the (possibly drawn) world's physics, and the GP fitted on
    the succeeded ones (``panel_map.map_fitter`` about the nominal plate prior, its bounds
    ``gp_bounds``; ``fit_measurements`` on every ``drill.map_fit_force_step_N``); with
    ``drill.map_prior_only`` no run, the prior alone (``NominalPoseMap``).  Raises
    ``MapLearningError`` if no run succeeded."""
    from drake_clamp.experiments.panel_map import (fit_measurements, gp_bounds, location_seed,
                                                   map_fitter, measure, nominal_sensitivity,
                                                   plate_prior_mean)

    c = scenario.drill
    learn = map_scenario(scenario)
    measurements = []
    sensitivity = nominal_sensitivity(learn)
    prior = plate_prior_mean(learn, sensitivity)
    profile_s = scenario.pose_map.measurement_duration_s / c.map_replay_speed
    if c.map_prior_only:
        progress("  the map: the nominal model's alone (drill.map_prior_only), no learning run")
        return DrillMap(locations_m=[], succeeded=[], poses=[], learning_runs=0,
                        map_learning_time_s=0.0, learning_wall_s=0.0,
                        replay_speed=c.map_replay_speed, profile_duration_s=profile_s,
                        shear_hold=c.map_shear_hold, gp=NominalPoseMap(prior))
    for i, xy in enumerate(zip(c.map_locations_x_m, c.map_locations_y_m)):
        progress(f"  learning the map at ({1e3 * xy[0]:.0f}, {1e3 * xy[1]:.0f}) mm ...")
        m = measure(learn, xy, location_seed(learn, 0, i), learn=run_foot_learn)
        progress(f"    {'ok' if m['succeeded'] else 'FAILED: ' + m['failure_reason']}, "
                 f"{len(m['force_N'])} poses, {m['duration_s']:.1f} s simulated, "
                 f"{m['wall_s']:.0f} s wall")
        measurements.append(m)
    good = [m for m in measurements if m["succeeded"]]
    if not good:
        raise MapLearningError("no learning run of the drill's map succeeded: "
                               + "; ".join(m["failure_reason"] for m in measurements))
    fit = map_fitter(learn, prior, gp_bounds(learn, sensitivity))
    gp = fit_measurements(good, fit, c.map_fit_force_step_N)
    return DrillMap(locations_m=[list(m["location_m"]) for m in measurements],
                    succeeded=[bool(m["succeeded"]) for m in measurements],
                    poses=[int(len(m["force_N"])) for m in measurements],
                    learning_runs=len(measurements),
                    map_learning_time_s=float(sum(m["duration_s"] for m in measurements)),
                    learning_wall_s=float(sum(m["wall_s"] for m in measurements)),
                    replay_speed=c.map_replay_speed, profile_duration_s=profile_s,
                    shear_hold=c.map_shear_hold, gp=gp)


def map_clamper(scenario, learned: DrillMap, location_m) -> MapClamp:
    """The ``MapClamp`` at ``location_m`` [x, y] from ``learned``'s map and the nominal
    model alone (``map_scenario``'s station, the world's draw unread): the map there over
    [0, target + ``spatial_clamp.final_margin_N``], the sigmoid to the drill's target over
    ``pose_map.measurement_duration_s / drill.map_replay_speed`` (steepness
    ``replay.sigmoid_steepness``) from ``replay.start_s``, ``setpoint_lead`` and
    ``command_stiffness`` there; with ``drill.map_shear_hold`` the shear held at zero by the
    admittance while it pushes and the profile untracked, without it tracked at
    ``replay.tracking_gain_per_s``."""
    from drake_clamp.experiments.panel_map import (command_stiffness, map_at_location,
                                                   setpoint_lead)
    from drake_clamp.learning.profile import SigmoidForceProfile

    x, y = (float(v) for v in location_m)
    here = with_overrides(map_scenario(scenario).station,
                          {"spatial.location_x_m": x, "spatial.location_y_m": y})
    target, r = scenario.drill.target_normal_force_N, scenario.replay
    profile = SigmoidForceProfile(target, learned.profile_duration_s, r.sigmoid_steepness)
    hold_shear = scenario.drill.map_shear_hold
    return MapClamp(pose_map=map_at_location(learned.gp, [x, y],
                                             target + scenario.spatial_clamp.final_margin_N),
                    profile=profile, start_s=r.start_s,
                    tracking_gain_per_s=0.0 if hold_shear else r.tracking_gain_per_s,
                    setpoint_lead_rad_per_N=setpoint_lead(here),
                    stiffness=command_stiffness(here, [x, y]),
                    tolerance=r.final_force_tolerance, hold_shear=hold_shear)


def compare_cycles(map_locations, spatial_locations, learning_time_s: float) -> dict:
    """The map's cycle per hole against the spatial clamp's at the same holes (the two lists
    in the same order), per method: each hole's ``cycle_time_s`` both ways (None: the run
    did not drill), their means over the holes where both have one (``paired_holes``; s,
    simulated; None without such a hole), the saving per hole and ``payoff_holes``, the
    holes after which the saving has paid ``learning_time_s`` (the map's learning runs,
    simulated; None if the map saves nothing), and how many runs succeeded each way;
    ``summary``, one line; ``spatial_locations``, the spatial clamp's ``DrillLocation``s
    (their JSON) to judge them by."""
    holes = [[list(loc.location_m) for loc in locations]
             for locations in (map_locations, spatial_locations)]
    if holes[0] != holes[1]:
        raise ValueError(f"the map's holes {holes[0]} and the spatial clamp's {holes[1]} "
                         "must be the same, in the same order")
    out, lines = {"map_learning_time_s": learning_time_s}, []
    for method in METHODS:
        def times(locations, key="cycle_time_s"):
            return [loc.runs[method].summary.as_dict().get(key) for loc in locations]

        mapped, spatial = times(map_locations), times(spatial_locations)
        pairs = [(m, s) for m, s in zip(mapped, spatial) if m is not None and s is not None]

        def mean(values):
            done = [v for v in values if v is not None]
            return float(np.mean(done)) if done else None

        m_mean, s_mean = (mean([p[k] for p in pairs]) for k in (0, 1))
        saving = s_mean - m_mean if pairs else None
        payoff = (int(np.ceil(learning_time_s / saving - 1e-9))
                  if saving is not None and saving > 0 else None)
        out[method] = {
            "map_cycle_time_s": mapped, "spatial_cycle_time_s": spatial,
            "map_clamp_time_s": times(map_locations, "clamp_time_s"),
            "spatial_clamp_time_s": times(spatial_locations, "clamp_time_s"),
            "map_cycle_time_per_hole_s": m_mean, "spatial_cycle_time_per_hole_s": s_mean,
            "paired_holes": len(pairs), "saving_per_hole_s": saving, "payoff_holes": payoff,
            "map_succeeded": sum(loc.runs[method].summary.succeeded for loc in map_locations),
            "spatial_succeeded": sum(loc.runs[method].summary.succeeded
                                     for loc in spatial_locations),
            "holes": len(map_locations)}
        if saving is None:  # no hole drilled both ways: each clamp's own cycles
            lines.append(f"{method}: no hole drilled both ways; " + ", ".join(
                f"the {name} clamp {'no cycle' if v is None else f'{v:.1f} s a hole'}"
                for name, v in (("map", mean(mapped)), ("spatial", mean(spatial)))))
        else:
            lines.append(f"{method}: {m_mean:.1f} s a hole by the map against {s_mean:.1f} s by "
                         f"the spatial clamp, " + (f"the map's {learning_time_s:.0f} s of "
                                                   f"learning paid after {payoff} holes"
                                                   if payoff else "the map saves nothing"))
    out["summary"] = "cycle time per hole: " + "; ".join(lines)
    out["spatial_locations"] = [loc.as_dict() for loc in spatial_locations]
    return out
