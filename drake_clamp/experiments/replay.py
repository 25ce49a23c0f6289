"""Replaying a pose map: a sigmoid force profile through the map, commanded as joint
velocities (thesis 3.1.4), judged against shear, torque and final-force limits.

Shared by chapter 3 (the LOESS map at the learned location and appendix A), chapter 5 (the GP
map at a location never measured) and the latency study: one replay, one sweep at rising
speed, one judgement.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Callable

import numpy as np
from pydrake.systems.primitives import LogVectorOutput

from drake_clamp.experiments.results import Result
from drake_clamp.experiments.runner import Trace, run_station
from drake_clamp.learning.profile import SigmoidForceProfile
from drake_clamp.scenario import Scenario, with_overrides
from drake_clamp.systems.pose_map_source import PoseMapTrajectorySource, add_pose_map_source

SETTLED_WINDOW_S = 1.0  # the final normal force is the mean over the replay's last second
REFERENCE_LOG = "joint_position_reference_log"  # the logger of the source's Theta_ref


@dataclass(frozen=True)
class ReplaySummary(Result):
    """One replay's figures and verdicts (one entry of reproduce's ``speeds``).

    ``speed`` (the speed factor) and the profile's ``duration_s`` (s); ``start_pose``; the
    peaks of |F_x| and |T_y| from ``replay.start_s`` on (N, N m, tool frame) and the
    ``connection_wrench`` [F_z N, F_x N, T_y N m] when the profile starts; F_z over the last
    second as a ``final_normal_force_fraction`` of the target and ``force_ok`` (within
    ``replay.final_force_tolerance``); ``stopped_on_safety`` (the shared safety stop,
    ``scenario.safety``, ended the run: its reason and time in ``safety_stop``, the channel
    in ``safety_channel``, the sensor's saturated channels in ``saturated_channels``);
    ``shear_ok``, ``torque_ok``, ``acceptable`` and ``failed_on`` under the replay's limits,
    and the last two under the thesis's chapter-3 limits (``..._thesis_limits``)."""

    speed: float
    duration_s: float
    start_pose: str
    max_abs_shear_N: float
    max_abs_torque_Nm: float
    connection_wrench: list
    final_normal_force_fraction: float
    force_ok: bool
    stopped_on_safety: bool
    safety_stop: dict | None
    safety_channel: str | None
    saturated_channels: list
    shear_ok: bool
    torque_ok: bool
    acceptable: bool
    failed_on: list
    acceptable_thesis_limits: bool
    failed_on_thesis_limits: list

    def as_dict(self) -> dict:
        return asdict(self)


@dataclass
class ReplayResult:
    """One replay: its ``summary``, ``trace`` the run; ``profile`` the force profile, which
    started at ``profile_start_s`` (s of simulated time); ``reference`` the source's
    ``joint_position_reference`` (rad) at each of ``trace.time_s``, where the replay was
    asked to log it (``log_reference``), else None."""

    summary: ReplaySummary
    trace: Trace
    profile: SigmoidForceProfile
    profile_start_s: float
    reference: np.ndarray | None = None  # (n, joints) rad, the source's Theta_ref, if logged

    @property
    def acceptable(self) -> bool:
        return self.summary.acceptable

    @property
    def speed(self) -> float:
        return self.summary.speed


def replay_limits(scenario: Scenario) -> tuple[float, float]:
    """(|F_x| limit N, |T_y| limit N m): twice the learning thresholds (thesis 3.2)."""
    return 2 * scenario.heuristic.shear_threshold_N, 2 * scenario.heuristic.torque_threshold_Nm


def thesis_replay_limits(scenario: Scenario) -> tuple[float, float]:
    """(|F_x| N, |T_y| N m): chapter 3's own replay limits, twice its 2 N / 0.05 N m."""
    return scenario.replay.thesis_shear_limit_N, scenario.replay.thesis_torque_limit_Nm


def feedforward_only(scenario: Scenario) -> Scenario:
    """A copy of ``scenario`` whose replays are pure feed-forward
    (``replay.tracking_gain_per_s`` = 0): the map's joint velocities alone, as the thesis
    commanded them.  Every replay table shows these beside the tracked ones."""
    return with_overrides(scenario, {"replay.tracking_gain_per_s": 0.0})


def replay(scenario: Scenario, pose_map, duration_s: float, speed: float,
           tool_location_m: float, meshcat=None, limits: tuple[float, float] | None = None,
           make_source=PoseMapTrajectorySource, target_N: float | None = None,
           profile=None, seed: int | None = None, trial=None,
           make_station=None, log_reference: bool = False) -> ReplayResult:
    """One replay of ``pose_map`` at ``speed`` (a profile of ``duration_s / speed``) on the
    velocity interface, tracked on the joint sensor and started from
    ``scenario.replay.start_pose`` (see ``ReplayConfig``).

    Judged from the connection on (its preload counts) against ``limits`` = (|F_x| N,
    |T_y| N m), by default ``replay_limits(scenario)``, and against the thesis's chapter-3
    limits (``acceptable_thesis_limits``); F_z over the last second must be within
    ``replay.final_force_tolerance`` of ``target_N`` (default the heuristic's target).
    ``make_source(pose_map, profile, start_s, **replay options)`` builds the source
    (``PoseMapTrajectorySource`` or ``GpPoseMapTrajectorySource``); ``profile`` (anything
    with ``force(t)``, ``rate(t)`` and ``duration_s``), default the sigmoid to the target
    over ``duration_s / speed``.  ``seed`` seeds the sensor noise (default the scenario's)
    and ``trial`` is the station's trial variation (a ``TrialDraw``; default the nominal
    station, as every replay of chapters 3 and 5 runs); ``make_station``: the station's
    factory (``run_station``'s; e.g. a real arm's interface); ``log_reference``: also log
    the source's commanded positions (``ReplayResult.reference``)."""
    config = with_overrides(scenario, {"station.tool_location_m": tool_location_m},
                            where="at the replay's location").station
    r = scenario.replay
    target = scenario.heuristic.target_normal_force_N if target_N is None else target_N
    if profile is None:
        profile = SigmoidForceProfile(target, duration_s / speed, r.sigmoid_steepness)

    def add_commander(builder, station):
        source = add_pose_map_source(
            builder, station, pose_map, profile, r.start_s, r.connection_s,
            connect_to_map=r.start_pose == "map", tracking_gain_per_s=r.tracking_gain_per_s,
            source_class=make_source)
        if log_reference:
            LogVectorOutput(source.GetOutputPort("joint_position_reference"), builder,
                            station.config.arm.command_period_s).set_name(REFERENCE_LOG)
        return source

    trace = run_station(config, add_commander,
                        r.start_s + r.connection_s + profile.duration_s + r.hold_s,
                        meshcat, interface="velocity",
                        recording_fps=scenario.visualization.recording_fps,
                        safety=scenario.safety, seed=seed, trial=trial,
                        make_station=make_station)
    profile_start_s = trace.handles.profile_start_s  # the source add_commander returned
    summary = judge(scenario, trace, profile, profile_start_s, speed, target,
                    limits or replay_limits(scenario))
    reference = None
    if log_reference:
        log = trace.diagram.GetSubsystemByName(REFERENCE_LOG).FindLog(trace.context)
        reference = log.data().T.copy()
        assert np.array_equal(log.sample_times(), trace.time_s), "the two loggers' samples"
    return ReplayResult(summary, trace, profile, profile_start_s, reference)


def judge(scenario: Scenario, trace: Trace, profile: SigmoidForceProfile, profile_start_s: float,
          speed: float, target_N: float, limits: tuple[float, float]) -> ReplaySummary:
    """The replay's figures and verdicts (see ``ReplaySummary``), from the measured wrench
    after ``replay.start_s``.  A run the shared safety stop ended is unacceptable under both
    sets of limits (``failed_on`` starts with ``safety stop``), whatever its last second
    shows."""
    r = scenario.replay
    wrench = trace["wrench_measured"]
    measured = wrench[trace.time_s >= r.start_s]
    connected = wrench[np.argmin(np.abs(trace.time_s - profile_start_s))]
    settled = wrench[trace.time_s >= trace.time_s[-1] - SETTLED_WINDOW_S]
    fraction = float(np.mean(settled[:, 0]) / target_N)
    shear = float(np.max(np.abs(measured[:, 1])))
    torque = float(np.max(np.abs(measured[:, 2])))
    force_ok = bool(abs(fraction - 1) <= r.final_force_tolerance)
    safe = not trace.stopped_on_safety

    def verdict(shear_limit, torque_limit):
        shear_ok, torque_ok = bool(shear <= shear_limit), bool(torque <= torque_limit)
        failed = [name for name, ok in (("safety stop", safe), ("shear", shear_ok),
                                        ("torque", torque_ok), ("final normal force", force_ok))
                  if not ok]
        return shear_ok, torque_ok, bool(shear_ok and torque_ok and force_ok and safe), failed

    shear_ok, torque_ok, acceptable, failed_on = verdict(*limits)
    _, _, acceptable_thesis, failed_on_thesis = verdict(*thesis_replay_limits(scenario))
    return ReplaySummary(
        speed=float(speed), duration_s=float(profile.duration_s), start_pose=r.start_pose,
        max_abs_shear_N=shear, max_abs_torque_Nm=torque, connection_wrench=connected.tolist(),
        final_normal_force_fraction=fraction, force_ok=force_ok,
        stopped_on_safety=trace.stopped_on_safety, safety_stop=trace.safety_stop,
        safety_channel=trace.safety_channel, saturated_channels=trace.saturated_channels,
        shear_ok=shear_ok, torque_ok=torque_ok, acceptable=acceptable, failed_on=failed_on,
        acceptable_thesis_limits=acceptable_thesis, failed_on_thesis_limits=failed_on_thesis)


def sweep(scenario: Scenario, pose_map, duration_s: float, speeds, tool_location_m: float,
          progress: Callable[[str], None] = lambda line: None, label: str = "replay",
          whole_grid: bool = False, **replay_options) -> list[ReplayResult]:
    """Replays at each of ``speeds`` in order until one is unacceptable (that one included),
    or, with ``whole_grid``, at every speed (for effects that spoil slow replays and spare
    fast ones).  ``replay_options`` go to ``replay``; ``progress`` gets one line per
    replay."""
    results = []
    for speed in speeds:
        result = replay(scenario, pose_map, duration_s, speed, tool_location_m, **replay_options)
        results.append(result)
        s = result.summary
        progress(f"  {label} {speed:g}x ({s.duration_s:.1f} s, {s.start_pose} start): "
                 f"max |F_x| {s.max_abs_shear_N:.2f} N, "
                 f"max |T_y| {s.max_abs_torque_Nm:.3f} N m, "
                 f"F_z {100 * s.final_normal_force_fraction:.0f}% -> "
                 f"{'acceptable' if s.acceptable else 'unacceptable'}"
                 f"{' (also under the thesis limits)' if s.acceptable_thesis_limits else ''}")
        if not result.acceptable and not whole_grid:
            break
    return results


def fastest_acceptable_speed(results: list[ReplayResult],
                             thesis_limits: bool = False) -> float | None:
    """The largest speed whose replay is acceptable (under the thesis's chapter-3 limits
    with ``thesis_limits``); None if none is."""
    return max((r.speed for r in results if (r.summary.acceptable_thesis_limits
                                             if thesis_limits else r.summary.acceptable)),
               default=None)


def velocity_limit_speed(pose_map, profile_1x: SigmoidForceProfile,
                         velocity_limit_rad_per_s) -> float:
    """The speed factor at which the replay's peak joint velocity reaches a joint's limit:
    beyond it the velocity interface clips the command and the arm leaves the learned path."""
    t = np.linspace(0.0, profile_1x.duration_s, 4001)
    velocity = pose_map.dtheta_dforce(profile_1x.force(t)) * profile_1x.rate(t)[:, None]
    peak = np.max(np.abs(velocity), axis=0)
    return float(np.min(np.asarray(velocity_limit_rad_per_s) / peak))
