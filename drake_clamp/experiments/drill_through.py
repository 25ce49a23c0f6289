"""Clamp, then drill (issue 22 item 5, the drilling half; docs/spatial.md, "Clamp, then
drill"): one diagram runs the spatial clamp (``systems.spatial_stiffness``) to its target,
then a drill fed by a constant slide feed goes through the panel while the clamp force is
held, its thrust and torque applied as an external wrench between the tool and the panel.

Which forces the F/T sensor measures (``DrillThroughConfig.reaction``):

* ``"tool"`` (default, a pressure-foot end effector): the spindle and its feed slide are part
  of the tool, on the sensor's tool side, and the tool's foot is clamped to the panel (the
  station's weld).  The cut's thrust and torque are an internal pair between the tool (at
  the tip, -[T; F] along z_T) and the panel (at the hole, +[T; F]).  The sensor carries
  everything the workpiece puts on the tool, the foot's force plus the drill's, so it sees
  the thrust *and* the foot's unloading by the same amount: statically the sum is the
  panel's load, which the pair does not change.  The foot's own force is F_z - F_thrust; it
  must stay > 0 (the weld cannot lift off, a real foot would), so the thrust must stay below
  the clamp force: ``foot_force_min_N`` reports it.
* ``"arm"``: the spindle is mounted ahead of the sensor (on its arm-side body,
  ``ft_sensor``): the pair acts between the arm and the panel, across the sensor, which then
  sees the thrust as a drop of F_z by up to F_thrust, recovering through breakthrough.

The feed is the slide's constant feed ``feed_rate_m_per_s`` (commanded, not measured: with
the tool welded to the panel the hole and the tool do not move apart, so the relative
velocity at the hole is the slide's), started ``settle_s`` after the clamp finishes, from a
gap ``gap_m`` above the surface, and stopped once the drill is ``overtravel_m`` past the exit.

Methods (``run_drill_through(method=...)``): ``"hold"`` (no force feedback: the clamp
controller, finished, holds its last command, so the arm holds its clamp pose) and
``"fz_feedback"`` (from the feed's start, an integral admittance on F_z alone adds
``pinv(J)[:, z_T] * gain * (target - F_z)`` to the command every period; ``FzAdmittance``).
"""

from __future__ import annotations

from dataclasses import dataclass, field, asdict

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.systems.framework import LeafSystem
from pydrake.systems.primitives import LogVectorOutput

from drake_clamp.experiments.runner import run_station
from drake_clamp.station import arm6
from drake_clamp.station.drilling import DrillParameters
from drake_clamp.systems.drill import Drill
from drake_clamp.systems.spatial_stiffness import SpatialStiffnessConfig, SpatialStiffnessController

METHODS = ("hold", "fz_feedback")


@dataclass(frozen=True)
class DrillThroughConfig:
    """The drill (``drill``: 2 mm, 118 deg, 6000 rpm, the panel's 3.15 mm), its slide feed
    (``feed_rate_m_per_s``: 0.5 mm/s, i.e. 0.005 mm/rev, a thrust of 10.0 N and a torque of
    0.008 N m at full engagement), where the reaction goes (``reaction``, module docstring),
    the gap, settling, overtravel and the F_z admittance's gain (m/N per command period)."""

    drill: DrillParameters = field(default_factory=lambda: DrillParameters(
        diameter_m=0.002, spindle_speed_rpm=6000.0))
    feed_rate_m_per_s: float = 0.0005
    reaction: str = "tool"
    gap_m: float = 1e-4
    settle_s: float = 1.0
    overtravel_m: float = 2e-4
    after_exit_s: float = 1.0
    feedback_gain_m_per_N: float = 1e-5


class SlideFeed(LeafSystem):
    """The slide's feed (m/s): ``rate`` from ``start`` (a parameter of the Context, +inf until
    set with ``start_at``) for ``travel_m / rate`` seconds, then 0."""

    def __init__(self, rate: float, travel_m: float):
        super().__init__()
        self._rate, self._duration = float(rate), float(travel_m) / float(rate)
        self._start = self.DeclareNumericParameter(_vector([np.inf]))
        self.DeclareVectorOutputPort("feed_rate_m_per_s", 1, self._calc)

    def start_at(self, context, t: float):
        context.get_mutable_numeric_parameter(0).SetAtIndex(0, t)

    def start(self, context) -> float:
        return float(context.get_numeric_parameter(0).GetAtIndex(0))

    def _calc(self, context, output):
        t0 = self.start(context)
        on = t0 <= context.get_time() < t0 + self._duration
        output.SetFromVector([self._rate if on else 0.0])


def _vector(values):
    from pydrake.systems.framework import BasicVector
    return BasicVector(np.asarray(values, dtype=float))


class DrillWrenchApplier(LeafSystem):
    """``tool_spatial_force`` (6, Drake's [torque; force] on the tool in T) to the plant's
    ``applied_spatial_force``: that load on ``reaction_body`` at the tool tip, and its
    opposite on the panel's contact body at the same point (the hole), both in the world,
    T's orientation from the plant's ``body_poses``."""

    def __init__(self, tool_body_index, X_BT: RigidTransform, reaction_body_index,
                 panel_body_index):
        super().__init__()
        self._tool, self._X_BT = int(tool_body_index), X_BT
        self._reaction, self._panel = reaction_body_index, panel_body_index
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
        forces = []
        for index, sign in ((self._reaction, 1.0), (self._panel, -1.0)):
            load = ExternallyAppliedSpatialForce()
            load.body_index = index
            load.p_BoBq_B = poses[int(index)].inverse() @ X_WT.translation()
            load.F_Bq_W = SpatialForce(sign * torque_W, sign * force_W)
            forces.append(load)
        output.set_value(forces)


class FzAdmittance(LeafSystem):
    """Passes ``base_command`` (6) through to ``joint_position_command``, plus an offset that,
    once enabled (``enable``: a parameter set from outside), integrates
    ``pinv(J(q))[:, 2] * gain * (target - F_z)`` once per ``period_s``: a move of the tool
    along z_T alone, gain in m/N.  (Solving through the clamp's estimated K instead, to hold
    F_x .. T_y too, was worse: |F_y| 8.6-11.7 N; that estimate is poor off its own moves.)"""

    def __init__(self, period_s: float, gain_m_per_N: float, target_N: float):
        super().__init__()
        self._gain, self._target = float(gain_m_per_N), float(target_N)
        self._base = self.DeclareVectorInputPort("base_command", 6)
        self._w = self.DeclareVectorInputPort("wrench_measured", 6)
        self._enabled = self.DeclareNumericParameter(_vector([0.0]))
        self._offset = self.DeclareDiscreteState(6)
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._update)
        self.DeclareVectorOutputPort("joint_position_command", 6, self._calc,
                                     {self.all_state_ticket(), self._base.ticket()})

    def enable(self, context):
        context.get_mutable_numeric_parameter(0).SetAtIndex(0, 1.0)

    def _update(self, context, state):
        if context.get_numeric_parameter(0).GetAtIndex(0) < 0.5:
            return
        offset = context.get_discrete_state(self._offset).get_value()
        q = self._base.Eval(context) + offset
        dz = self._gain * (self._target - float(self._w.Eval(context)[2]))
        state.get_mutable_vector(self._offset).SetFromVector(
            offset + np.linalg.pinv(arm6.jacobian(q))[:, 2] * dz)

    def _calc(self, context, output):
        output.SetFromVector(self._base.Eval(context)
                             + context.get_discrete_state(self._offset).get_value())


def run_drill_through(station_config, method: str = "hold",
                      clamp: SpatialStiffnessConfig = SpatialStiffnessConfig(),
                      drill: DrillThroughConfig = DrillThroughConfig(),
                      max_duration_s: float = 200.0, meshcat=None) -> dict:
    """Clamp, then drill, on the spatial station (panel) of ``station_config``: the summary
    ``{"clamp", "breakthrough", "drill", "succeeded", ...}`` of the module docstring, and the
    traces under ``"trace"`` (times, wrench_true, thrust) for plots."""
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS} (got {method!r})")
    if drill.reaction not in ("tool", "arm"):
        raise ValueError(f"reaction must be 'tool' or 'arm' (got {drill.reaction!r})")
    if station_config.spatial.workpiece != "panel":
        raise ValueError("the drill runs on the panel (station.spatial.workpiece: panel)")
    params = drill.drill
    held = {}

    def add_commander(builder, station):
        from dataclasses import replace
        from drake_clamp.station.spatial_station import _per_joint
        arm = station.config.arm
        config = clamp if clamp.velocity_limit_rad_per_s is not None else replace(
            clamp, velocity_limit_rad_per_s=tuple(_per_joint(arm.joint_velocity_limit_rad_per_s)))
        period = arm.command_period_s
        controller = builder.AddNamedSystem("controller", SpatialStiffnessController(
            config, period, station.initial_joint_angles, float(np.max(arm.min_joint_move_rad))))
        diagram = station.diagram
        for name in ("joint_position_measured", "wrench_measured"):
            builder.Connect(diagram.GetOutputPort(name), controller.GetInputPort(name))
        admittance = builder.AddNamedSystem("fz_admittance", FzAdmittance(
            period, drill.feedback_gain_m_per_N, clamp.target_normal_force_N))
        builder.Connect(controller.GetOutputPort("joint_position_command"),
                        admittance.GetInputPort("base_command"))
        builder.Connect(diagram.GetOutputPort("wrench_measured"),
                        admittance.GetInputPort("wrench_measured"))
        builder.Connect(admittance.GetOutputPort("joint_position_command"),
                        diagram.GetInputPort("joint_position_command"))
        plant = station.plant
        travel = drill.gap_m + params.exit_depth_m + drill.overtravel_m
        feed = builder.AddNamedSystem("slide_feed", SlideFeed(drill.feed_rate_m_per_s, travel))
        time_step = station.config.time_step_s
        drill_system = builder.AddNamedSystem("drill", Drill(params, time_step, -drill.gap_m))
        builder.Connect(feed.get_output_port(), drill_system.GetInputPort("feed_rate_m_per_s"))
        tool_frame = plant.GetFrameByName(arm6.TOOL_FRAME)
        reaction = tool_frame.body() if drill.reaction == "tool" else \
            plant.GetJointByName(arm6.SENSOR_JOINT).parent_body()
        applier = builder.AddNamedSystem("drill_wrench", DrillWrenchApplier(
            tool_frame.body().index(), tool_frame.GetFixedPoseInBodyFrame(), reaction.index(),
            station.contact_body.index()))
        builder.Connect(drill_system.GetOutputPort("tool_spatial_force"),
                        applier.GetInputPort("tool_spatial_force"))
        builder.Connect(diagram.GetOutputPort("body_poses"), applier.GetInputPort("body_poses"))
        builder.Connect(applier.get_output_port(), diagram.GetInputPort("external_force"))
        log = LogVectorOutput(drill_system.GetOutputPort("drill_wrench"), builder, period)
        held.update(controller=controller, admittance=admittance, feed=feed, drill=drill_system,
                    log=log, travel=travel)

    def stop(root):
        controller, feed = held["controller"], held["feed"]
        feed_context = feed.GetMyMutableContextFromRoot(root)
        t0 = feed.start(feed_context)
        t = root.get_time()
        if np.isinf(t0):
            c = controller.GetMyContextFromRoot(root)
            if not controller.finished(c):
                return False
            if not controller.counters(c)["succeeded"]:
                return True
            feed.start_at(feed_context, t + drill.settle_s)
            held["feed_start_s"] = t + drill.settle_s
            if method == "fz_feedback":
                held["admittance"].enable(held["admittance"].GetMyMutableContextFromRoot(root))
            return False
        return t >= t0 + held["travel"] / drill.feed_rate_m_per_s + drill.after_exit_s

    trace = run_station(station_config, add_commander, max_duration_s, stop=stop,
                        check_period_s=0.5, meshcat=meshcat)
    controller = held["controller"]
    counters = controller.counters(controller.GetMyContextFromRoot(trace.context))
    times, W = trace.time_s, trace["wrench_true"]
    log = held["log"].FindLog(trace.context)
    thrust = np.interp(times, log.sample_times(), log.data()[0])
    result = {"clamp": {k: counters[k] for k in ("succeeded", "failure_reason", "iterations")
                        if k in counters},
              "method": method, "reaction": drill.reaction,
              "drill": {"diameter_mm": params.diameter_m * 1e3,
                        "spindle_speed_rpm": params.spindle_speed_rpm,
                        "feed_rate_mm_per_s": drill.feed_rate_m_per_s * 1e3,
                        "feed_mm_per_rev": params.feed_per_rev_m(drill.feed_rate_m_per_s) * 1e3,
                        "plate_thickness_mm": params.workpiece_thickness_m * 1e3,
                        "peak_thrust_N": float(np.max(thrust)),
                        "peak_torque_Nm": float(np.max(log.data()[1]))},
              "succeeded": False}
    result["clamp"].update(counters)
    if "feed_start_s" not in held:
        result["failure_reason"] = "the clamp did not finish" if counters["succeeded"] \
            else f"the clamp failed: {counters['failure_reason']}"
        result["trace"] = {"times": times, "wrench_true": W, "thrust_N": thrust}
        return result
    t0 = held["feed_start_s"]
    v = drill.feed_rate_m_per_s
    t_tip_exit = t0 + (drill.gap_m + params.workpiece_thickness_m) / v
    t_exit = t0 + (drill.gap_m + params.exit_depth_m) / v
    before = (times >= t0 - drill.settle_s) & (times < t0)
    during = times >= t0
    through = (times >= t_tip_exit) & (times <= t_exit + drill.after_exit_s)
    fz_before = float(np.mean(W[before, 2]))
    result["clamp"]["F_z_before_drill_N"] = fz_before
    result["breakthrough"] = {
        "peak_abs_shear_N": np.max(np.abs(W[through][:, :2]), axis=0).tolist(),
        "peak_abs_torque_Nm": np.max(np.abs(W[through][:, 3:5]), axis=0).tolist(),
        "normal_force_dip_N": float(fz_before - np.min(W[during, 2])),
        "normal_force_peak_N": float(np.max(W[during, 2])),
        "peak_abs_shear_while_drilling_N": np.max(np.abs(W[during][:, :2]), axis=0).tolist(),
        "peak_abs_torque_while_drilling_Nm": np.max(np.abs(W[during][:, 3:5]), axis=0).tolist(),
        "window_s": [float(t_tip_exit), float(t_exit + drill.after_exit_s)],
        "foot_force_min_N": float(np.min((W[during, 2] - thrust[during])))
        if drill.reaction == "tool" else None}
    result["feed_start_s"] = t0
    result["wall_s"] = trace.wall_s
    result["succeeded"] = bool(counters["succeeded"] and times[-1] >= t_exit)
    result["trace"] = {"times": times, "wrench_true": W, "thrust_N": thrust}
    return result
