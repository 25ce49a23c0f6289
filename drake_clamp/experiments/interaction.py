"""One controlled interaction on the station: the heuristic (Algorithms 1/2) or the
stiffness-based controller with its estimator (Algorithm 3), run until it finishes, with its
interaction log and summary."""

from __future__ import annotations

import copy
from dataclasses import dataclass, fields, replace

import numpy as np
from pydrake.systems.primitives import LogVectorOutput

from drake_clamp.experiments.contact_stiffness import reference_joint_stiffness
from drake_clamp.experiments.results import Result
from drake_clamp.experiments.runner import Trace, run_station
from drake_clamp.learning.interaction_log import InteractionLog, rows_to_log
from drake_clamp.learning.record import records_from_samples
from drake_clamp.methods import INTERACTIONS, interaction
from drake_clamp.scenario import Scenario, with_overrides
from drake_clamp.scenario.world import world_summary
from drake_clamp.station.station import initial_joint_angles
from drake_clamp.station.variation import TrialDraw, draw_trial

ALGORITHMS = tuple(INTERACTIONS)


@dataclass(frozen=True)
class StiffnessReference:
    """The station's true K_m (N m/rad, joint space, 3x3 nested lists; settled moves on a
    noise-free copy of the trial's station) at the final pose and where the estimate started
    (after the probes), and the estimate's relative Frobenius errors there (None where the
    estimate was not finite)."""

    stiffness_reference: list
    stiffness_reference_after_probes: list
    stiffness_relative_error_after_probes: float | None
    stiffness_relative_error_final: float | None


@dataclass(frozen=True)
class StiffnessEstimate:
    """The estimator's state at the end of a stiffness run: ``stiffness_estimate`` K_m and its
    ``stiffness_variance`` (N m/rad and (N m/rad)^2, joint space, 3x3 nested lists),
    ``kalman_updates`` after the probes, the scenario's ``stiffness_filter`` and
    ``stiffness_start``; ``reference`` the true K_m (with ``reference`` "ends" or "every")."""

    stiffness_estimate: list
    stiffness_variance: list
    kalman_updates: int
    stiffness_filter: str
    stiffness_start: str
    reference: StiffnessReference | None = None


@dataclass(frozen=True)
class InteractionSummary(Result):
    """One controlled interaction's figures (the JSON of ``learn_summary.json``, flat).

    Counters: ``iterations`` (steps), ``increments``, ``corrections`` and, for the stiffness
    controller, ``probes`` (its probe records) and ``fallbacks``; ``failure_reason`` one line
    ("" when it succeeded).  ``duration_s`` of the interaction log (s); the final F_z and the
    peaks of |F_x| and |T_y| (N, N m, tool frame, from the controller's start, a
    connection's preload included); ``recorded_steps`` and ``accepted_points`` of the log;
    ``seed`` of the sensor noise and the trial's ``trial_variation``; ``stiffness`` the
    estimator's K_m (stiffness runs); ``log_path`` where ``commands.learn`` wrote the log."""

    algorithm: str
    iterations: int
    increments: int
    corrections: int
    succeeded: bool
    failure_reason: str
    duration_s: float
    final_normal_force_N: float
    max_abs_shear_N: float
    max_abs_torque_Nm: float
    recorded_steps: int
    accepted_points: int
    stopped_on_safety: bool
    safety_channel: str | None  # the channel that stopped it (Trace.safety_channel), or None
    saturated_channels: list  # the F/T sensor's channels saturated at the stop
    seed: int
    trial_variation: TrialDraw | None  # None on a robot (``make_station``): no trial drawn
    probes: int | None = None
    fallbacks: int | None = None
    stiffness: StiffnessEstimate | None = None
    log_path: str | None = None
    robot: str | None = None  # on a robot (``learn --robot lcm``): "lcm"
    lcm_url: str | None = None
    late_messages: int | None = None  # on a robot: the streams' watchdog (station.kinova)
    longest_gap_s: float | None = None
    stopped_on_stream_loss: bool | None = None
    world: dict | None = None  # the simulated world (``world_summary``); None on a robot

    def as_dict(self) -> dict:
        """The JSON: every field by its name, the trial variation as a dict, the stiffness
        estimate's (and its reference's) keys flat beside the rest; the optional fields only
        when set."""
        out = {}
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "trial_variation":
                out[f.name] = None if value is None else value.as_dict()
            elif f.name == "stiffness":
                if value is not None:
                    out.update({k: v for k, v in vars(value).items() if k != "reference"})
                    if value.reference is not None:
                        out.update(vars(value.reference))
            elif value is not None or f.default is not None:
                out[f.name] = value
        return out


@dataclass
class InteractionResult:
    """``stiffness_history`` (stiffness runs): the estimator's K_m just after each record of
    ``log`` was read, (len(log), 3, 3), NaN before the estimate exists; ``stiffness_reference``
    (with ``reference=True``): the true K_m at each record's commanded pose, same shape."""

    trace: Trace
    log: InteractionLog
    summary: InteractionSummary
    stiffness_history: np.ndarray | None = None
    stiffness_reference: np.ndarray | None = None


@dataclass(frozen=True)
class _Wired:
    """What ``run_interaction``'s commander wires beside the station (``Trace.handles``): the
    ``controller``, the logger of its ``record`` port and, for a controller that estimates
    the stiffness, its ``estimator`` and the logger of its ``stiffness_estimate``."""

    controller: object
    records: object
    estimator: object = None
    estimates: object = None


def run_interaction(scenario: Scenario, algorithm: str = "heuristic", meshcat=None,
                    seed: int | None = None, believed_location_m: float | None = None,
                    reference: str = "none", make_station=None,
                    hold_after_s: float = 0.0) -> InteractionResult:
    """Runs ``algorithm`` at ``scenario.station.tool_location_m`` until it succeeds, fails or
    its config's ``max_duration_s`` passes.  ``seed`` (default the scenario's ``sensor.seed``) seeds the
    sensor noise and the trial's variation (``scenario.variation``).

    ``reference`` (stiffness runs): ``"ends"`` measures the true K_m
    (``reference_joint_stiffness``, on a noise-free copy of this trial's station) where the
    estimate starts (the seat) and at the final pose, for the summary's
    ``stiffness_reference`` and relative errors; ``"every"`` at every record's pose too
    (``InteractionResult.stiffness_reference``, for plots); ``"none"`` skips it.

    The station seats the tool on its (re-clamped) guide.  ``believed_location_m`` (m):
    where the controller believes the guide is; it then starts from what it knows, the
    inverse-kinematics seat at that location: at the config's ``start_s`` it commands that
    seat (one move of the position interface, which loads the beam where the guide is
    elsewhere; a change under a joint's minimum move is held back by its deadband), and its
    steps start ``replay.connection_s`` later, as a replay's profile does after its
    connection.  None: it starts from the true seat (chapters 3 and 4).

    ``make_station``: the station's factory (``run_station``'s), e.g. the twin on a real arm
    (``station.kinova``); it draws no trial (the summary's ``trial_variation`` is
    None).

    ``hold_after_s`` (s): the run goes on this long after the controller finishes (it holds
    its last command), for a judging over a hold after completion
    (``experiments.control``); a controller that has not finished by ``max_duration_s``
    still ends there."""
    method = interaction(algorithm)
    station_cfg = scenario.station
    period = station_cfg.arm.command_period_s
    config = method.config(scenario)
    connect_at = None
    if believed_location_m is not None:
        connect_at = config.start_s
        start_s = f"{method.section}.start_s"
        config = method.config(with_overrides(
            scenario, {start_s: config.start_s + scenario.replay.connection_s},
            where=f"{start_s} after the connection"))

    def add_commander(builder, station) -> _Wired:
        handles = method.add(builder, station, config, scenario.safety)
        controller = handles.controller
        estimates = None
        if handles.estimator is not None:
            estimates = LogVectorOutput(
                handles.estimator.GetOutputPort("stiffness_estimate"), builder, period)
        if connect_at is not None:
            controller.start_from(initial_joint_angles(
                station.kinematics, station_cfg, believed_location_m, "believed_location_m"),
                connect_at)
        records = LogVectorOutput(controller.GetOutputPort("record"), builder, period)
        return _Wired(controller, records, handles.estimator, estimates)

    done_at = []  # when the run first saw the controller finished

    def finished(root_context, wired: _Wired):
        controller = wired.controller
        now = root_context.get_time()
        if not controller.finished(controller.GetMyContextFromRoot(root_context)):
            return now >= max_duration_s
        if not done_at:
            done_at.append(now)
        return now >= done_at[0] + hold_after_s

    seed = station_cfg.sensor.seed if seed is None else seed
    draw = draw_trial(scenario.variation, station_cfg, seed) if make_station is None else None
    max_duration_s = config.max_duration_s
    trace = run_station(station_cfg, add_commander, max_duration_s + max(hold_after_s, 0.0),
                        meshcat, seed=seed,
                        stop=finished, check_period_s=1.0,
                        recording_fps=scenario.visualization.recording_fps, trial=draw,
                        safety=scenario.safety, make_station=make_station)
    context, wired = trace.context, trace.handles
    controller = wired.controller
    counters = controller.counters(controller.GetMyContextFromRoot(context))
    rows = records_from_samples(wired.records.FindLog(context).data().T,
                                station_cfg.tool_location_m)
    if not counters["succeeded"]:
        # A stop the controller's own test does not make (T_z, the normal floor, the
        # sensor's saturation) is the run's failure as the safety stop words it.
        unfinished = f"safety stop: {trace.safety_stop['reason']}" if trace.stopped_on_safety \
            else f"not finished within {max_duration_s:.0f} s"
        counters["failure_reason"] = method.explain_failure(
            counters["failure_reason"] or unfinished,
            counters, rows, trace, controller.GetOutputPort("joint_position_command").Eval(
                controller.GetMyContextFromRoot(context)), scenario)
    # Peaks from the start, the connection's preload included (as a replay is judged).
    measured = trace["wrench_measured"][trace.time_s >= (config.start_s if connect_at is None
                                                         else connect_at)]
    log = rows_to_log(rows, {})
    summary = InteractionSummary(
        algorithm=algorithm, iterations=counters["iterations"],
        increments=counters["increments"], corrections=counters["corrections"],
        succeeded=counters["succeeded"], failure_reason=counters["failure_reason"],
        duration_s=log.duration_s,
        final_normal_force_N=float(rows[-1]["F_z_N"]),
        max_abs_shear_N=float(np.max(np.abs(measured[:, 1]))),
        max_abs_torque_Nm=float(np.max(np.abs(measured[:, 2]))),
        recorded_steps=len(rows),
        accepted_points=int(sum(r["accepted"] for r in rows)),
        stopped_on_safety=trace.stopped_on_safety, safety_channel=trace.safety_channel,
        saturated_channels=trace.saturated_channels,
        seed=seed, trial_variation=draw,
        world=world_summary(station_cfg) if make_station is None else None)
    result = InteractionResult(trace, log, summary)
    if wired.estimator is not None:
        estimator = wired.estimator
        estimator_context = estimator.GetMyContextFromRoot(context)
        estimate = StiffnessEstimate(
            stiffness_estimate=estimator.GetOutputPort("stiffness_estimate")
            .Eval(estimator_context).reshape(3, 3).tolist(),
            stiffness_variance=estimator.GetOutputPort("stiffness_variance")
            .Eval(estimator_context).reshape(3, 3).tolist(),
            kalman_updates=estimator.updates(estimator_context),
            stiffness_filter=config.filter, stiffness_start=config.start)
        result.stiffness_history = _estimates_at_records(wired.estimates.FindLog(context),
                                                         log.time_s, period)
        if reference != "none":
            estimate = replace(estimate, reference=_compare_with_reference(
                scenario, result, estimate, draw, controller.probe_records,
                every=reference == "every"))
        result.summary = replace(summary, probes=controller.probe_records,
                                 fallbacks=counters["fallbacks"], stiffness=estimate)
    log.metadata.update({"summary": result.summary.as_dict(),
                         algorithm: copy.deepcopy(vars(config))})
    return result


def _estimates_at_records(estimates, record_times_s, period_s: float) -> np.ndarray:
    """The estimator's K_m one period after each record (when it has read it)."""
    times, values = estimates.sample_times(), estimates.data().T
    index = np.minimum(np.searchsorted(times, np.asarray(record_times_s) + 1.5 * period_s),
                       len(times) - 1)
    K = values[index].reshape(-1, 3, 3).copy()
    K[~np.any(K != 0, axis=(1, 2))] = np.nan  # before the estimate exists
    return K


def relative_error(K: np.ndarray, K_true: np.ndarray) -> float:
    """||K - K_true||_F / ||K_true||_F."""
    return float(np.linalg.norm(K - K_true) / np.linalg.norm(K_true))


def _compare_with_reference(scenario, result: InteractionResult, estimate: StiffnessEstimate,
                            draw, probe_records: int, every: bool) -> StiffnessReference:
    """The true K_m and the estimate's relative errors (after the probes, at the end);
    with ``every``, ``result.stiffness_reference`` at every record too."""
    log = result.log
    started = min(probe_records, len(log) - 1)  # the record whose reading gives the start
    poses = log.theta_cmd if every else log.theta_cmd[[started, -1]]
    K_true = reference_joint_stiffness(scenario, poses, trial=draw)
    if every:
        result.stiffness_reference = K_true
        K_true = K_true[[started, -1]]
    K_start, K_final = result.stiffness_history[started], np.array(estimate.stiffness_estimate)
    return StiffnessReference(
        stiffness_reference=K_true[1].tolist(),
        stiffness_reference_after_probes=K_true[0].tolist(),
        stiffness_relative_error_after_probes=relative_error(K_start, K_true[0])
        if np.all(np.isfinite(K_start)) else None,
        stiffness_relative_error_final=relative_error(K_final, K_true[1])
        if np.all(np.isfinite(K_final)) else None)
