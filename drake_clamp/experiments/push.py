"""The scripted push of the demo: the tool moves along its own axis, open loop.

At the initial pose, dq = J(q0)^-1 [d, 0, 0] moves the tool tip a distance d along the tool
axis with no change across it or in pitch (thesis Eq. 4.3).  The command ramps from q0 to
q0 + dq with a smooth (cubic, zero end slopes) profile after the sensor's tare, then holds.
No correction of shear or torque: this is the uncorrected push that the thesis's algorithms
improve on, and it shows how F_x and T_y grow when the tool does not follow the beam.

The push stops at the shared safety limits (``push_safety``: ``scenario.safety`` while
``push.stop_at_limits``, the default), as every controlled run does: with the defaults it
reaches the 1.0 N m T_y limit before its end (unstopped it would reach 1.885 N m) and stops
there, which its summary reports (``stopped_on_safety``, ``safety_channel``).  ``run_push``
without ``safety`` runs the whole push, stopped only by the sensor's saturation: the
studies of the push's own physics (its stiffness, its convergence in the time step, the
benchmark) do, and say so.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.trajectories import PiecewisePolynomial
from pydrake.systems.primitives import TrajectorySource

from drake_clamp.experiments.results import Result
from drake_clamp.experiments.runner import Trace, run_station
from drake_clamp.scenario import PushConfig, SafetyConfig, StationConfig

# What a run of the push without the safety limits says about them.
WITHOUT_LIMITS = ("runs without the safety limits (push.stop_at_limits off): the push's "
                  "own physics, past them; the F/T sensor's saturation still stops it")


def push_safety(scenario) -> SafetyConfig | None:
    """The limits the scenario's push stops at: ``scenario.safety``, or None with
    ``push.stop_at_limits`` off."""
    return scenario.safety if scenario.push.stop_at_limits else None


def push_command(station, push: PushConfig, start_s: float) -> PiecewisePolynomial:
    """Joint command trajectory (rad) of the scripted push."""
    q0 = station.initial_joint_angles
    # Along the tool (``along_tool``): the planar station's [normal, shear, pitch]; the
    # spatial station's [v_x, v_y, v_z, w_x, w_y, w_z] of the tool-contact frame.
    dq = np.linalg.solve(station.kinematics.jacobian(q0), station.along_tool(push.distance_m))
    end = start_s + push.duration_s
    times = [0.0, start_s, end, end + push.hold_s + 1.0]
    knots = np.column_stack([q0, q0, q0 + dq, q0 + dq])
    return PiecewisePolynomial.CubicShapePreserving(times, knots, zero_end_point_derivatives=True)


def run_push(config: StationConfig, push: PushConfig, meshcat=None,
             recording_fps: float | None = None, safety: SafetyConfig | None = None,
             saturation_stop: bool = True) -> Trace:
    """Simulates the scripted push and returns its trace (starts at ``push.start_s``, after
    the sensor's tare), with the plant's positions for the guide's deflection.  ``safety``:
    the limits it stops at (``push_safety``; None: without them, to the end unless the
    sensor saturates; ``saturation_stop`` False: not even then, ``run_station``)."""
    start = push.start_s

    def add_commander(builder, station):
        source = builder.AddNamedSystem("push_command", TrajectorySource(
            push_command(station, push, start)))
        builder.Connect(source.get_output_port(),
                        station.diagram.GetInputPort("joint_position_command"))

    return run_station(config, add_commander, start + push.duration_s + push.hold_s, meshcat,
                       recording_fps=recording_fps, record_positions=True, safety=safety,
                       saturation_stop=saturation_stop)


@dataclass(frozen=True)
class PushSummary(Result):
    """Figures of a push run (``drake-clamp push``'s JSON: every field by its name): the
    ``push_distance_m`` (m) over ``push_duration_s`` (s); the final F_z and the peaks of
    |F_x| and |T_y| (N, N m, tool frame, noise-free); the guide's final deflection
    ``final_beam_deflection_m`` (m, along the beam's normal); the run's ``realtime_factor``;
    ``safety_limits`` (whether it ran with the shared safety limits), ``stopped_on_safety``,
    ``safety_channel`` (the channel that stopped it, or None), ``saturated_channels`` and
    ``safety_stop`` (``Trace.safety_stop``: its reason and time); the final figures are at
    the stop when it stopped."""

    push_distance_m: float
    push_duration_s: float
    final_normal_force_N: float
    max_abs_shear_N: float
    max_abs_torque_Nm: float
    final_beam_deflection_m: float
    realtime_factor: float
    safety_limits: bool
    stopped_on_safety: bool
    safety_channel: str | None
    saturated_channels: list
    safety_stop: dict | None


@dataclass(frozen=True)
class SpatialPushSummary(Result):
    """A push on the spatial station: the final F_z, the peaks of |F_x|, |F_y| (N) and of
    |T_x|, |T_y|, |T_z| (N m) (tool-contact frame, noise-free), the workpiece's final
    deflection along the tool (m) and the run's real-time factor."""

    push_distance_m: float
    push_duration_s: float
    final_normal_force_N: float
    max_abs_shear_N: list
    max_abs_torque_Nm: list
    final_workpiece_deflection_m: float
    realtime_factor: float
    safety_limits: bool
    stopped_on_safety: bool
    safety_channel: str | None
    saturated_channels: list
    safety_stop: dict | None


def push_summary(trace: Trace, push: PushConfig):
    """Figures of a push run: final and peak wrench (noise-free), deflection, speed: a
    ``PushSummary`` for the planar station's three wrench channels, a
    ``SpatialPushSummary`` for the spatial station's six."""
    true = trace["wrench_true"]
    guard = dict(safety_limits=trace.limits_guarded, **trace.safety_keys(),
                 safety_stop=trace.safety_stop)
    if true.shape[1] == 6:
        peak = np.max(np.abs(true), axis=0)
        return SpatialPushSummary(
            push_distance_m=push.distance_m, push_duration_s=push.duration_s,
            final_normal_force_N=float(true[-1, 2]), max_abs_shear_N=peak[:2].tolist(),
            max_abs_torque_Nm=peak[3:].tolist(),
            final_workpiece_deflection_m=float(trace["beam_deflection"][-1, 2]),
            realtime_factor=trace.realtime_factor, **guard)
    return PushSummary(
        push_distance_m=push.distance_m,
        push_duration_s=push.duration_s,
        final_normal_force_N=float(true[-1, 0]),
        max_abs_shear_N=float(np.max(np.abs(true[:, 1]))),
        max_abs_torque_Nm=float(np.max(np.abs(true[:, 2]))),
        final_beam_deflection_m=float(trace["beam_deflection"][-1, 0]),
        realtime_factor=trace.realtime_factor, **guard)


def safety_line(summary: PushSummary) -> str:
    """One line: where the safety stop ended the push, or that it ran to its end (with or
    without the limits)."""
    stop = summary.safety_stop
    if stop is not None:
        return (f"push: safety stop at t = {stop['time_s']:.2f} s on {stop['channel']}: "
                f"{stop['reason']}")
    if not summary.safety_limits:
        return f"push: {WITHOUT_LIMITS}; it ran to its end"
    return "push: within the safety limits to its end"
