"""Clamp, then drill (issue 22 item 5; docs/spatial.md, "Clamp, then drill"): one diagram
runs the spatial clamp (``systems.spatial_stiffness``) to its target; then a drill on a
feed slide goes through the panel while the clamp is held, its thrust and torque applied as
an external wrench between the end effector and the panel.

The end effector: a pressure foot, bolted to the panel (the station's weld), on the F/T
sensor's tool side, and the spindle on its feed slide mounted on the sensor's arm side (the
``ft_sensor`` body).  The cut's thrust and torque are a pair between the spindle's mount and
the panel at the hole; the loop closes around the sensor, which therefore measures the
foot's own force on the panel: the clamp force.  With the foot and the sensor rigid (the
weld's regularization is 1/dt^2-small at the spatial station's 1 ms), the pair moves
nothing: the panel's total load stays, and the foot's share falls by the thrust.

The drill's LeafSystems are in ``systems`` (``systems.drill.Drill``, ``systems.drill_rig``:
``SlideFeed``, ``DrillWrenchApplier``); the clamp is the scenario's ``spatial_clamp``
section to the ``drill`` section's target.  ``run_drill_through`` runs one location and
method (``DrillRun``, its ``DrillRunSummary``); ``run_drill_campaign`` the whole of
``drake-clamp drill`` (``DrillCampaign``, whose ``as_dict()`` is its JSON), on the station
``DRILL_STATION`` sets.

Methods (``METHODS``, the registry's ``DRILLS``), from the clamp's end:

* ``hold``: no force feedback; the finished clamp holds its last command, and the clamp
  force dips by the thrust (a foot would lift off if the thrust passed it: the weld would
  hold it, so ``foot_lifted_off`` reports a clamp force below zero).
* ``admittance``: ``SpatialAdmittance`` (six axes), through the clamp's learned stiffness,
  holds the clamp's last settled wrench, F_z at the target: the arm pushes harder by the
  thrust and backs off as the drill's lips exit.

The breakthrough's figures (``breakthrough``), from ``wrench_true`` (noise-free): peaks of
|F_x|, |F_y|, |T_x|, |T_y| from the tip's exit to ``after_exit_s`` after the last lip's;
``normal_force_dip_N``, F_z over the second before the feed (``normal_force_before_N``;
``wrench_before``, the whole wrench) less its minimum after; ``normal_force_after_N``, F_z
over the run's last 0.25 s; ``within_thresholds``, the peaks under the clamp's thresholds
(7.5 N, 0.15 N m).  A run succeeds if the clamp did, the drill got through, the clamp
force stayed above zero and the shared safety stop (``systems.safety``, the scenario's
``safety`` limits, on the six-axis wrench) did not end it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from typing import Callable

import numpy as np
from pydrake.systems.primitives import LogVectorOutput

from drake_clamp.errors import UserError
from drake_clamp.experiments.results import Result
from drake_clamp.experiments.runner import run_station
from drake_clamp.experiments.spatial_clamp import ClampCounters
from drake_clamp.methods import DRILLS, drill_method
from drake_clamp.physics.cutting import DrillParameters
from drake_clamp.scenario import DrillConfig, SafetyConfig, SpatialClampConfig, with_overrides
from drake_clamp.station import arm6
from drake_clamp.station.kinds import SPATIAL, station_kind
from drake_clamp.station.workpieces import workpiece_kind
from drake_clamp.systems.drill import Drill
from drake_clamp.systems.drill_rig import DrillWrenchApplier, SlideFeed
from drake_clamp.systems.spatial_admittance import SpatialAdmittance
from drake_clamp.systems.spatial_stiffness import (SpatialStiffnessController,
                                                   add_spatial_stiffness_controller)

METHODS = tuple(DRILLS)  # the registry's (drake_clamp.methods)
_SHEAR, _TORQUE = [0, 1], [3, 4]

# What ``drake-clamp drill`` sets on the scenario's station, and why (said on the console
# and in the JSON).
DRILL_STATION = {"kind": "spatial", "spatial.workpiece": "panel",
                 "arm.min_joint_move_rad": 0.0}
DRILL_STATION_WHY = ("the spatial station's panel; the joint deadband off: with Kinova's "
                     "0.005 rad one joint's smallest move puts ~24 N of shear on the panel "
                     "(docs/spatial.md)")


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
    """The drill's figures: its size, speed and feed, the plate, and the largest thrust
    (N) and spindle torque (N m) of the run."""

    diameter_mm: float
    spindle_speed_rpm: float
    feed_rate_mm_per_s: float
    feed_mm_per_rev: float
    plate_thickness_mm: float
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
    foot_lifted_off: bool
    within_thresholds: bool


@dataclass(frozen=True)
class DrillRunSummary(Result):
    """One clamp-then-drill run: the ``method``, the ``clamp``'s counters, the ``drill``'s
    figures, ``succeeded``, ``failure_reason``, ``safety_stop`` (None or the shared stop's
    ``reason``, ``time_s``, ``channel``, ``wrench``, ...), ``stopped_on_safety``,
    ``safety_channel`` (the channel that stopped it, or None), ``saturated_channels``, and
    once the feed has run the ``breakthrough`` and
    the run's ``wall_s`` (left out of the JSON while None)."""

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

    OUTCOME = ("breakthrough", "succeeded", "failure_reason", "safety_stop", "stopped_on_safety",
               "safety_channel", "saturated_channels")

    def as_dict(self) -> dict:
        return {key: _plain(value) for key, value in super().as_dict().items()
                if value is not None or key in ("safety_stop", "safety_channel")}

    def outcome(self) -> dict:
        """What the campaign's JSON keeps of a run (``OUTCOME``, those present)."""
        d = self.as_dict()
        return {key: d[key] for key in self.OUTCOME if key in d}


@dataclass
class DrillRun:
    """One clamp-then-drill run: ``summary`` (``DrillRunSummary``) and the traces for plots:
    ``time_s`` (s, from the feed's start), ``wrench`` (n x 6, ``wrench_true``), ``thrust_N``
    (n)."""

    summary: DrillRunSummary
    time_s: np.ndarray
    wrench: np.ndarray
    thrust_N: np.ndarray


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
        return {"location_m": list(self.location_m), "clamp": self.clamp.as_dict(),
                "methods": {m: r.summary.outcome() for m, r in self.runs.items()},
                "succeeded": self.succeeded}


@dataclass(frozen=True)
class DrillCampaign(Result):
    """``drake-clamp drill``'s summary (its JSON): per location (``locations``) the
    ``DrillLocation``; the ``drill``'s figures (the last location's first method's; [] with
    no location); the ``station_overrides`` (``DRILL_STATION``) and why; ``succeeded``
    (every run); the wall time (s)."""

    locations: tuple
    drill: DrillFigures | None
    station_overrides: dict
    station_overrides_why: str
    succeeded: bool
    wall_time_s: float

    def as_dict(self) -> dict:
        return {"locations": _plain(self.locations),
                "drill": _plain(self.drill) if self.locations else [],
                "station_overrides": self.station_overrides,
                "station_overrides_why": self.station_overrides_why,
                "succeeded": self.succeeded, "wall_time_s": self.wall_time_s}


# ---- one run -------------------------------------------------------------------------------
@dataclass(frozen=True)
class DrillHandles:
    """What the drill's ``add_commander`` added: the clamp, the six-axis admittance, the
    slide's feed and the drill's wrench log."""

    controller: SpatialStiffnessController
    admittance: SpatialAdmittance
    feed: SlideFeed
    log: object


def run_drill_through(station_config, drill: DrillConfig, method: str = "admittance",
                      max_duration_s: float = 200.0, meshcat=None,
                      safety: SafetyConfig = SafetyConfig(),
                      clamp: SpatialClampConfig = SpatialClampConfig()) -> DrillRun:
    """Clamp, then drill (``drill``, the scenario's section) with ``method`` (``METHODS``)
    on the panel of ``station_config`` (``kind: spatial``, ``spatial.workpiece: panel``) at
    its ``spatial.location_*``; the clamp is ``clamp`` (the scenario's ``spatial_clamp``)
    to the section's target.  ``safety``: the shared safety stop's limits (the scenario's
    ``safety``), which end the run at the first sample over one, in the clamp or in the
    drilling."""
    feedback = drill_method(method).feedback
    if station_kind(station_config) is not SPATIAL:
        raise NotOnThePanelError("station.kind: the drill runs on the spatial station's panel "
                                 f"(station.kind: spatial, got {station_config.kind!r})")
    if workpiece_kind(station_config).name != "panel":
        raise NotOnThePanelError("station.spatial.workpiece: the drill runs on the panel "
                                 f"(got {station_config.spatial.workpiece!r})")
    params = drill_parameters(drill, station_config.spatial.panel)
    clamp = replace(clamp, target_normal_force_N=drill.target_normal_force_N)
    travel = travel_m(drill, params)

    def add_commander(builder, station) -> DrillHandles:
        arm = station.config.arm
        period = arm.command_period_s
        controller = add_spatial_stiffness_controller(builder, station, clamp,
                                                      connect_command=False, safety=safety)
        admittance = builder.AddNamedSystem("admittance", SpatialAdmittance(
            period, drill.admittance_gain_per_period))
        diagram = station.diagram
        builder.Connect(controller.GetOutputPort("joint_position_command"),
                        admittance.GetInputPort("base_command"))
        builder.Connect(diagram.GetOutputPort("wrench_measured"),
                        admittance.GetInputPort("wrench_measured"))
        builder.Connect(admittance.GetOutputPort("joint_position_command"),
                        diagram.GetInputPort("joint_position_command"))
        feed = builder.AddNamedSystem("slide_feed", SlideFeed(drill.feed_rate_m_per_s,
                                                              travel))
        drill_system = builder.AddNamedSystem("drill", Drill(params, period, -drill.gap_m))
        builder.Connect(feed.get_output_port(), drill_system.GetInputPort("feed_rate_m_per_s"))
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
        return DrillHandles(controller, admittance, feed, log)

    def stop(root, handles: DrillHandles) -> bool:
        controller, feed = handles.controller, handles.feed
        feed_context = feed.GetMyMutableContextFromRoot(root)
        t, t0 = root.get_time(), feed.start(feed_context)
        if np.isfinite(t0):
            return t >= t0 + travel / drill.feed_rate_m_per_s + drill.after_exit_s
        c = controller.GetMyContextFromRoot(root)
        if not controller.finished(c):
            return False
        if not controller.counters(c)["succeeded"]:
            return True
        feed.start_at(feed_context, t + drill.settle_s)
        if feedback:  # hold the clamp's last settled wrench, F_z at the target
            reference = controller.settled_points(c)[2][-1].copy()
            reference[2] = clamp.target_normal_force_N
            admittance = handles.admittance
            admittance.engage(admittance.GetMyMutableContextFromRoot(root),
                              controller.stiffness(c), reference)
        return False

    trace = run_station(station_config, add_commander, max_duration_s, stop=stop,
                        check_period_s=0.1, meshcat=meshcat, safety=safety)
    handles: DrillHandles = trace.handles
    controller, feed = handles.controller, handles.feed
    controller_context = controller.GetMyContextFromRoot(trace.context)
    counters = ClampCounters(**controller.counters(controller_context))
    t0 = feed.start(feed.GetMyContextFromRoot(trace.context))
    times, W = trace.time_s, trace["wrench_true"]
    log = handles.log.FindLog(trace.context)
    thrust = np.interp(times, log.sample_times(), log.data()[0], left=0.0, right=0.0)
    summary = DrillRunSummary(method=method, clamp=counters,
                              drill=_drill_figures(drill, params, log), succeeded=False,
                              failure_reason="", safety_stop=trace.safety_stop,
                              **trace.safety_keys())
    if not np.isfinite(t0):
        reason = (f"the clamp failed: {counters.failure_reason}"
                  if controller.finished(controller_context) else
                  f"the clamp did not finish in {max_duration_s} s")
        return DrillRun(replace(summary, failure_reason=reason), times, W, thrust)
    v = drill.feed_rate_m_per_s
    t_tip_exit = t0 + (drill.gap_m + params.workpiece_thickness_m) / v
    t_exit = t0 + (drill.gap_m + params.exit_depth_m) / v
    before, during = (times >= t0 - drill.settle_s) & (times < t0), times >= t0
    through = (times >= t_tip_exit) & (times <= t_exit + drill.after_exit_s)
    if not np.any(during):  # the safety stop ended the run before the feed started
        reason = f"safety stop: {trace.safety_stop['reason']}"
        return DrillRun(replace(summary, failure_reason=reason), times - t0, W, thrust)
    if not np.any(through):  # ... or before the tip's exit: the peaks are the drilling's
        through = during
    fz_before = float(np.mean(W[before, 2]))
    clamp_force_min = float(np.min(W[during, 2]))
    peak_abs_shear = np.max(np.abs(W[through][:, _SHEAR]), axis=0).tolist()
    peak_abs_torque = np.max(np.abs(W[through][:, _TORQUE]), axis=0).tolist()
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
        foot_lifted_off=clamp_force_min <= 0.0,
        within_thresholds=bool(max(peak_abs_shear) < clamp.shear_threshold_N
                               and max(peak_abs_torque) < clamp.torque_threshold_Nm))
    through_ok = times[-1] >= t_exit
    reasons = [text for bad, text in (
        (not through_ok, "the run ended before the drill was through"),
        (clamp_force_min <= 0.0, "the clamp force fell to zero: the foot would lift off"),
        (trace.stopped_on_safety,
         f"safety stop: {(trace.safety_stop or {}).get('reason')}")) if bad]
    summary = replace(summary, breakthrough=breakthrough, succeeded=not reasons,
                      failure_reason="; ".join(reasons), wall_s=trace.wall_s)
    return DrillRun(summary, times - t0, W, thrust)


def _drill_figures(drill: DrillConfig, params: DrillParameters, log) -> DrillFigures:
    return DrillFigures(
        diameter_mm=params.diameter_m * 1e3, spindle_speed_rpm=params.spindle_speed_rpm,
        feed_rate_mm_per_s=drill.feed_rate_m_per_s * 1e3,
        feed_mm_per_rev=params.feed_per_rev_m(drill.feed_rate_m_per_s) * 1e3,
        plate_thickness_mm=params.workpiece_thickness_m * 1e3,
        peak_thrust_N=float(np.max(log.data()[0])),
        peak_torque_Nm=float(np.max(log.data()[1])))


# ---- the campaign --------------------------------------------------------------------------
def drill_station(station_config):
    """The station ``drake-clamp drill`` runs on: ``station_config`` with ``DRILL_STATION``."""
    return with_overrides(station_config, DRILL_STATION)


def run_drill_campaign(scenario, meshcat=None,
                       progress: Callable[[str], None] = lambda line: None) -> DrillCampaign:
    """``drake-clamp drill``'s runs: clamp, then drill, at each of ``drill.locations_*``
    with each method (``METHODS``), on the scenario's station with ``DRILL_STATION`` set, the
    clamp the scenario's ``spatial_clamp``, the safety stop its ``safety``.  The first
    location's runs with feedback are recorded into ``meshcat`` (if given).  ``progress``
    gets one line per run (and one per failed run)."""
    c = scenario.drill
    station = drill_station(scenario.station)
    progress(f"clamp, then drill: the station with {DRILL_STATION} ({DRILL_STATION_WHY})")
    start = time.perf_counter()
    locations, first = [], None
    for k, (x, y) in enumerate(zip(c.locations_x_m, c.locations_y_m)):
        here = with_overrides(station, {"spatial.location_x_m": x, "spatial.location_y_m": y})
        runs = {}
        for method in METHODS:
            progress(f"  ({1e3 * x:.0f}, {1e3 * y:.0f}) mm, {method} ...")
            runs[method] = run_drill_through(
                here, c, method, meshcat=meshcat if (k == 0 and drill_method(method).feedback)
                else None, safety=scenario.safety, clamp=scenario.spatial_clamp)
            summary = runs[method].summary
            if not summary.succeeded:
                progress(f"    failed: {summary.failure_reason}")
        first = runs[METHODS[0]].summary
        locations.append(DrillLocation(
            location_m=[x, y], clamp=first.clamp, runs=runs,
            succeeded=all(r.summary.succeeded for r in runs.values())))
    return DrillCampaign(locations=tuple(locations), drill=first.drill if first else None,
                         station_overrides=DRILL_STATION,
                         station_overrides_why=DRILL_STATION_WHY,
                         succeeded=all(loc.succeeded for loc in locations),
                         wall_time_s=time.perf_counter() - start)
