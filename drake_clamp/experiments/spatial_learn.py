"""A learning run on the six-joint station (issue 31 item 2): the spatial clamp
(``experiments.spatial_clamp.run_spatial_clamp``, the six-joint Algorithm 3) at the panel
location ``station.spatial.location_x_m``, ``location_y_m``, slowed to the pose map's force
increment (``pose_map.normal_force_increment_N``, 0.5 N, the thesis's dF_n, instead of the
clamp's 1 N), and its interaction log: one row per settled reading, with the location
[x, y], the six-axis wrench and the six joint angles the joint sensor read at that instant
(``learning.interaction_log``'s six-joint columns).

The clamp keeps its own log of the settled readings (time, kind, wrench); the joint angles
are the station's ``joint_position_measured`` at the same command-period sample of the run's
trace.  The first row is the seated reading at the controller's start (``start_s``), kind
``initial``: the pose at F_z ~ 0.  ``accepted``: |F_x|, |F_y| within the clamp's shear
threshold and |T_x|, |T_y| within its torque threshold (T_z is free), the thesis's red
points.  The settled poses of the log (``InteractionLog.settled_poses``) are then the
accepted initial, increment and correction rows: the samples of the pose map."""

from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np

from drake_clamp.experiments.spatial_clamp import (ClampCounters, SpatialClampResult,
                                                  run_spatial_clamp)
from drake_clamp.learning.interaction_log import InteractionLog, rows_to_log
from drake_clamp.learning.record import StepKind
from drake_clamp.scenario import Scenario, with_overrides

_WRENCH_COLUMNS = ("F_x_N", "F_y_N", "F_z_N", "T_x_Nm", "T_y_Nm", "T_z_Nm")  # the sensor's order
_THETA_COLUMNS = tuple(f"theta_{i}_rad" for i in range(1, 7))


@dataclass(frozen=True)
class SpatialLearnSummary(ClampCounters):
    """``learn`` on the spatial station: the ``location_m`` [x, y] (m, on the panel), the
    final settled ``joints`` (6, rad, measured), the planar keys that apply (``algorithm``,
    ``succeeded``, ``failure_reason``, ``iterations``, ``increments``, ``corrections``,
    ``probes``, ``duration_s`` simulated from the controller's start, ``final_normal_force_N``,
    ``settled_poses`` the log's pose rows, ``log_path``) and the spatial clamp's ones
    (``filter_updates``, ``max_abs_after_probes`` [F_x, F_y, T_x, T_y], the safety keys,
    ``wall_s``); ``min_joint_move_rad`` the arm's deadband the run had and
    ``normal_force_increment_N`` the increment it rose by."""

    algorithm: str  # the counters (succeeded .. filter_updates): ClampCounters'
    location_m: list[float]
    joints: list[float]
    duration_s: float
    final_normal_force_N: float
    settled_poses: int
    max_abs_after_probes: list[float]
    stopped_on_safety: bool
    safety_channel: str | None
    saturated_channels: list
    wall_s: float
    min_joint_move_rad: float
    normal_force_increment_N: float
    log_path: str = ""


def learning_scenario(scenario: Scenario) -> Scenario:
    """The scenario of a spatial learning run: the clamp's increment set to the pose map's
    (``pose_map.normal_force_increment_N``)."""
    return with_overrides(scenario, {"spatial_clamp.normal_force_increment_N":
                                     scenario.pose_map.normal_force_increment_N},
                          where="the spatial learning run, with")


def clamp_log(result: SpatialClampResult, trace_time_s, trace_theta, trace_wrench,
              location_m, start_s: float, thresholds) -> InteractionLog:
    """The interaction log of one spatial clamp: the seated reading at ``start_s`` (kind
    ``initial``) and every settled reading of the clamp (``result.settled``), each with the
    joint angles ``trace_theta`` (n, 6) at the trace's sample nearest its time.
    ``thresholds``: (shear N, torque N m) for ``accepted``."""
    times, kinds, W = result.settled
    t = np.asarray(trace_time_s, dtype=float)
    first = int(np.argmin(np.abs(t - start_s)))
    rows_t = np.r_[t[first], times]
    rows_kind = [StepKind.INITIAL] + [StepKind(int(k)) for k in kinds]
    rows_W = np.vstack([np.asarray(trace_wrench)[first], W]) if len(W) else \
        np.asarray(trace_wrench)[first][None, :]
    shear, torque = thresholds
    x, y = (float(v) for v in location_m)
    rows = []
    for time, kind, w in zip(rows_t, rows_kind, rows_W):
        k = int(np.argmin(np.abs(t - time)))
        row = {"time_s": float(time), "tool_location_m": x, "location_y_m": y,
               **dict(zip(_WRENCH_COLUMNS, (float(v) for v in w))),
               **dict(zip(_THETA_COLUMNS, (float(v) for v in trace_theta[k]))),
               "kind": kind.label,
               "accepted": bool(max(abs(w[0]), abs(w[1])) < shear
                                and max(abs(w[3]), abs(w[4])) < torque)}
        rows.append(row)
    return rows_to_log(rows, {"station_kind": "spatial", "joints": 6,
                              "location_x_m": x, "location_y_m": y, "X_w": x})


@contextmanager
def _keeping_traces(kept: list):
    """Keeps every ``Trace`` that ``run_spatial_clamp`` runs (appended to ``kept``).  Its
    result has the settled wrenches but not the joint angles, which a pose map needs; its
    run's trace has them (``joint_position_measured``).  Until the clamp's ``settled`` carries
    the joints (a change in ``experiments/spatial_clamp.py``, not this module's), this is
    how they are read without changing how the clamp runs."""
    from drake_clamp.experiments import spatial_clamp
    original = spatial_clamp.run_station

    def run(*args, **kwargs):
        trace = original(*args, **kwargs)
        kept.append(trace)
        return trace

    spatial_clamp.run_station = run
    try:
        yield
    finally:
        spatial_clamp.run_station = original


MAX_DURATION_S = 400.0  # simulated: the 0.5 N run takes about 50 s after its probes


def run_spatial_learn(scenario: Scenario) -> tuple[InteractionLog, SpatialLearnSummary]:
    """One slow spatial clamp at the scenario's panel location (``learning_scenario``), its
    log (``clamp_log``) and summary.  The arm's deadband is the scenario's
    (``station.arm.min_joint_move_rad``): the clamp is called through its public signature,
    so that it works wherever ``run_spatial_clamp`` does."""
    scenario = learning_scenario(scenario)
    c, station = scenario.spatial_clamp, scenario.station
    traces: list = []
    with _keeping_traces(traces):
        result = run_spatial_clamp(station, c, MAX_DURATION_S, scenario.safety)
    trace = traces[-1]
    location = [station.spatial.location_x_m, station.spatial.location_y_m]
    log = clamp_log(result, trace.time_s, trace["joint_position_measured"],
                    trace["wrench_measured"], location, c.start_s,
                    (c.shear_threshold_N, c.torque_threshold_Nm))
    poses = log.settled_poses
    summary = SpatialLearnSummary(
        algorithm="stiffness", location_m=location,
        joints=[float(v) for v in log.theta[poses][-1]] if np.any(poses) else
        [float(v) for v in log.theta[-1]],
        succeeded=result.succeeded, failure_reason=result.failure_reason,
        iterations=result.iterations, increments=result.increments,
        corrections=result.corrections, probes=result.probes,
        filter_updates=result.filter_updates, duration_s=result.duration_s,
        final_normal_force_N=result.final_F_z_N, settled_poses=int(np.sum(poses)),
        max_abs_after_probes=result.max_abs_after_probes,
        stopped_on_safety=result.stopped_on_safety, safety_channel=result.safety_channel,
        saturated_channels=result.saturated_channels, wall_s=result.wall_s,
        min_joint_move_rad=float(np.max(station.arm.min_joint_move_rad)),
        normal_force_increment_N=c.normal_force_increment_N)
    return log, summary
