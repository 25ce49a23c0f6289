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

from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.framework import BasicVector, LeafSystem
from pydrake.systems.primitives import LogVectorOutput

from drake_clamp.experiments.runner import run_station
from drake_clamp.methods import DRILLS, drill_method
from drake_clamp.scenario import DrillConfig, SafetyConfig
from drake_clamp.station import arm6
from drake_clamp.physics.cutting import DrillParameters
from drake_clamp.systems.drill import Drill
from drake_clamp.systems.spatial_admittance import SpatialAdmittance
from drake_clamp.systems.spatial_stiffness import (SpatialStiffnessConfig,
                                                   add_spatial_stiffness_controller)

METHODS = tuple(DRILLS)  # the registry's (drake_clamp.methods)
_SHEAR, _TORQUE = [0, 1], [3, 4]


def drill_parameters(drill: DrillConfig, panel) -> DrillParameters:
    """The drill of the scenario's ``drill`` section, through ``panel`` (a ``PanelConfig``)."""
    return DrillParameters(diameter_m=drill.diameter_m, point_angle_deg=drill.point_angle_deg,
                           spindle_speed_rpm=drill.spindle_speed_rpm,
                           workpiece_thickness_m=panel.thickness_m)


def travel_m(drill: DrillConfig, params: DrillParameters) -> float:
    """The slide's whole travel (m): the gap, the plate and the point, the overtravel."""
    return drill.gap_m + params.exit_depth_m + drill.overtravel_m


class SlideFeed(LeafSystem):
    """The slide's feed (m/s): ``rate`` from the start time (a parameter, +inf until
    ``start_at``) for ``travel_m / rate`` seconds, then 0."""

    def __init__(self, rate: float, travel_m: float):
        super().__init__()
        self._rate, self._duration = float(rate), float(travel_m) / float(rate)
        self.DeclareNumericParameter(BasicVector([np.inf]))
        self.DeclareVectorOutputPort("feed_rate_m_per_s", 1, self._calc)

    def start_at(self, context, t: float) -> None:
        context.get_mutable_numeric_parameter(0).SetAtIndex(0, t)

    def start(self, context) -> float:
        return float(context.get_numeric_parameter(0).GetAtIndex(0))

    def _calc(self, context, output):
        t0 = self.start(context)
        output.SetFromVector([self._rate if t0 <= context.get_time() < t0 + self._duration
                              else 0.0])


class DrillWrenchApplier(LeafSystem):
    """``tool_spatial_force`` (6: Drake's [torque; force] on the drill, in the tool frame T)
    to the plant's ``applied_spatial_force``: that load on ``mount_body`` (the spindle's
    mount) and its opposite on ``panel_body`` (the hole), both at the tool tip, in the world;
    T's pose from the plant's ``body_poses``."""

    def __init__(self, tool_body_index, X_BT: RigidTransform, mount_body_index,
                 panel_body_index):
        super().__init__()
        self._tool, self._X_BT = int(tool_body_index), X_BT
        self._bodies = ((BodyIndex(int(mount_body_index)), 1.0),
                        (BodyIndex(int(panel_body_index)), -1.0))
        self._force = self.DeclareVectorInputPort("tool_spatial_force", 6)
        self._poses = self.DeclareAbstractInputPort(
            "body_poses", AbstractValue.Make([RigidTransform()]))
        self.DeclareAbstractOutputPort(
            "spatial_forces", lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._calc)

    def _calc(self, context, output):
        poses = self._poses.Eval(context)
        X_WT = poses[self._tool] @ self._X_BT
        R = X_WT.rotation().matrix()
        f = self._force.Eval(context)
        torque_W, force_W = R @ f[:3], R @ f[3:]
        loads = []
        for index, sign in self._bodies:
            load = ExternallyAppliedSpatialForce()
            load.body_index = index
            load.p_BoBq_B = poses[int(index)].inverse() @ X_WT.translation()
            load.F_Bq_W = SpatialForce(sign * torque_W, sign * force_W)
            loads.append(load)
        output.set_value(loads)


@dataclass
class DrillRun:
    """One clamp-then-drill run: ``summary`` (JSON-ready: ``clamp``, ``breakthrough``,
    ``drill``, ``succeeded``, ``failure_reason``) and the traces for plots: ``time_s``
    (s, from the feed's start), ``wrench`` (n x 6, ``wrench_true``), ``thrust_N`` (n)."""

    summary: dict
    time_s: np.ndarray
    wrench: np.ndarray
    thrust_N: np.ndarray


def run_drill_through(station_config, drill: DrillConfig, method: str = "admittance",
                      max_duration_s: float = 200.0, meshcat=None,
                      safety: SafetyConfig = SafetyConfig()) -> DrillRun:
    """Clamp, then drill (``drill``, the scenario's section) with ``method`` (``METHODS``)
    on the panel of ``station_config`` (``kind: spatial``, ``spatial.workpiece: panel``) at
    its ``spatial.location_*``; the clamp is ``SpatialStiffnessConfig``'s to the section's
    target.  ``safety``: the shared safety stop's limits (the scenario's ``safety``), which
    end the run at the first sample over one, in the clamp or in the drilling."""
    feedback = drill_method(method).feedback
    if station_config.kind != "spatial" or station_config.spatial.workpiece != "panel":
        raise ValueError("the drill runs on the spatial station's panel "
                         "(station.kind: spatial, station.spatial.workpiece: panel)")
    params = drill_parameters(drill, station_config.spatial.panel)
    clamp = SpatialStiffnessConfig(target_normal_force_N=drill.target_normal_force_N)
    travel = travel_m(drill, params)
    held = {}

    def add_commander(builder, station):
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
        held.update(controller=controller, admittance=admittance, feed=feed, log=log)

    def stop(root, _handles=None):
        controller, feed = held["controller"], held["feed"]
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
            admittance = held["admittance"]
            admittance.engage(admittance.GetMyMutableContextFromRoot(root),
                              controller.stiffness(c), reference)
        return False

    trace = run_station(station_config, add_commander, max_duration_s, stop=stop,
                        check_period_s=0.1, meshcat=meshcat, safety=safety)
    controller, feed = held["controller"], held["feed"]
    controller_context = controller.GetMyContextFromRoot(trace.context)
    counters = controller.counters(controller_context)
    t0 = feed.start(feed.GetMyContextFromRoot(trace.context))
    times, W = trace.time_s, trace["wrench_true"]
    log = held["log"].FindLog(trace.context)
    thrust = np.interp(times, log.sample_times(), log.data()[0], left=0.0, right=0.0)
    summary = {"method": method, "clamp": counters, "drill": _drill_summary(drill, params, log),
               "succeeded": False, "failure_reason": ""}
    summary["safety_stop"] = trace.safety_stop
    if not np.isfinite(t0):
        summary["failure_reason"] = (f"the clamp failed: {counters['failure_reason']}"
                                     if controller.finished(controller_context) else
                                     f"the clamp did not finish in {max_duration_s} s")
        return DrillRun(summary, times, W, thrust)
    v = drill.feed_rate_m_per_s
    t_tip_exit = t0 + (drill.gap_m + params.workpiece_thickness_m) / v
    t_exit = t0 + (drill.gap_m + params.exit_depth_m) / v
    before, during = (times >= t0 - drill.settle_s) & (times < t0), times >= t0
    through = (times >= t_tip_exit) & (times <= t_exit + drill.after_exit_s)
    if not np.any(during):  # the safety stop ended the run before the feed started
        summary["failure_reason"] = f"safety stop: {trace.safety_stop['reason']}"
        return DrillRun(summary, times - t0, W, thrust)
    if not np.any(through):  # ... or before the tip's exit: the peaks are the drilling's
        through = during
    fz_before = float(np.mean(W[before, 2]))
    clamp_force_min = float(np.min(W[during, 2]))
    summary["breakthrough"] = {
        "peak_abs_shear_N": np.max(np.abs(W[through][:, _SHEAR]), axis=0).tolist(),
        "peak_abs_torque_Nm": np.max(np.abs(W[through][:, _TORQUE]), axis=0).tolist(),
        "normal_force_before_N": fz_before,
        "wrench_before": np.mean(W[before], axis=0).tolist(),
        "normal_force_after_N": float(np.mean(W[times >= times[-1] - 0.25, 2])),
        "normal_force_dip_N": fz_before - clamp_force_min,
        "normal_force_min_N": clamp_force_min,
        "normal_force_peak_N": float(np.max(W[during, 2])),
        "peak_abs_shear_while_drilling_N": np.max(np.abs(W[during][:, _SHEAR]), axis=0).tolist(),
        "peak_abs_torque_while_drilling_Nm":
            np.max(np.abs(W[during][:, _TORQUE]), axis=0).tolist(),
        "window_s": [t_tip_exit - t0, t_exit + drill.after_exit_s - t0],
        "foot_lifted_off": clamp_force_min <= 0.0,
    }
    b = summary["breakthrough"]
    b["within_thresholds"] = bool(max(b["peak_abs_shear_N"]) < clamp.shear_threshold_N
                                  and max(b["peak_abs_torque_Nm"]) < clamp.torque_threshold_Nm)
    through_ok = times[-1] >= t_exit
    reasons = [text for bad, text in (
        (not through_ok, "the run ended before the drill was through"),
        (clamp_force_min <= 0.0, "the clamp force fell to zero: the foot would lift off"),
        (trace.stopped_on_safety,
         f"safety stop: {(trace.safety_stop or {}).get('reason')}")) if bad]
    summary["succeeded"] = not reasons
    summary["failure_reason"] = "; ".join(reasons)
    summary["wall_s"] = trace.wall_s
    return DrillRun(summary, times - t0, W, thrust)


def _drill_summary(drill: DrillConfig, params: DrillParameters, log) -> dict:
    return {"diameter_mm": params.diameter_m * 1e3, "spindle_speed_rpm": params.spindle_speed_rpm,
            "feed_rate_mm_per_s": drill.feed_rate_m_per_s * 1e3,
            "feed_mm_per_rev": params.feed_per_rev_m(drill.feed_rate_m_per_s) * 1e3,
            "plate_thickness_mm": params.workpiece_thickness_m * 1e3,
            "peak_thrust_N": float(np.max(log.data()[0])),
            "peak_torque_Nm": float(np.max(log.data()[1]))}
