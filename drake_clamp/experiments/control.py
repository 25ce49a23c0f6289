"""Against what practitioners use (issue 9): the thesis's controllers, a map replay, an
admittance controller and a map with admittance feedback, on one station, one set of
limits and one sensor, against the time-optimal bound of the map's joint path.

Cases (``CASES``), each a contact location and the map that serves it:

* ``learned``: the chapter-3 LOESS map, replayed where it was learned (X_w);
* ``unmeasured``: chapter 5's linear-positioning GP map of ``pose_map.replay_measurements``
  locations, at ``pose_map.replay_location_m`` (never measured);
* ``shifted``: the LOESS map with the contact ``replay.location_offset_m`` towards the mount
  (appendix A), a guide that moved without anyone measuring it.

Methods (``METHODS``): ``heuristic`` (Algorithm 2) and ``stiffness`` (Algorithm 3, the
scenario's variant) run once a seed; ``map`` (the replay of ``experiments.replay``),
``admittance`` (``systems.admittance``, tuned once on the contact stiffness measured at X_w)
and ``map_admittance`` (the map's joint velocities as feed-forward, no joint-sensor
tracking, plus the admittance on the wrench error) are swept over ``control.speeds`` until
one is unacceptable.  A sweep's speed s means the force profile takes (the case's 1x
duration) / s: the learning run's duration for the LOESS cases,
``pose_map.measurement_duration_s`` for the GP case.

Equal terms: every method starts from what its own information gives, and none is given the
true seat of a guide that has moved.  The station seats the tool on the trial's true guide
(the case's location plus the trial's re-clamping offset); after the sensor's tare every
method first moves, over ``replay.connection_s``, to its own start pose, and starts
(steps, profile) after it: the methods without a map (heuristic, stiffness, admittance) to
the inverse-kinematics seat at the nominal location (``ControlCase.nominal_location_m``:
the case's location, or X_w for the shifted guide, where it was believed to be), the
methods with a map (map, map + admittance) to the map's own pose Theta(F_0).  The
mismatch loads the beam, and that preload counts.  On the velocity interface (replays,
admittance) the connection is a 1 s cosine move; the interactions command their seat as one
move of the position interface (``StepMachineController.start_from``), where a joint whose
change is under its minimum move (the deadband) holds the true seat's set-point, and that
joint's next command is measured from there: a real arm that came to the nominal seat in
free air would hold the nominal one.  So on a guide within a deadband of the nominal seat
(the re-clamping of the learned and unmeasured cases) an interaction starts nearer the
true seat than a real one would, and its next move of that joint is off by the difference
(it can leave a probe of Algorithm 3 under the deadband: "an initialization probe did not
move its joint").

Held out: the maps and the admittance tuning are learned on the training seeds
(``training_seeds``: the learning run at X_w and the contact-stiffness probes on
``sensor.seed``, the GP map's measurements on ``sensor.seed`` + 0 .. J-1) and on the
scenario's own world (the training world: the nominal station unless ``station.world``
draws one); every method is evaluated on ``control.seeds`` other trials
(``evaluation_seeds``, from ``control.evaluation_first_seed``; a scenario that makes them
overlap is refused, ``SeedOverlapError``), on the training world and on each of
``control.worlds`` drawn worlds (``evaluation_worlds``: published tolerances, none of them
the training world).  So no evaluation trial re-clamps the guide where a map was learned,
and on a drawn world the maps meet a beam, a mount, a guide and servos they were not
learned on.  The unmeasured case's map has no measurement within
``unmeasured.UNMEASURED_CLEARANCE_M`` of its location (refused otherwise, before anything
runs).

Every method runs on the varied station (``variation``, on unless ``--no-variation``), with
the one shared safety stop, and is judged by one rule (``judge_hold``): from when it reports
completion (an interaction: its last record, having succeeded, after which the run goes on
holding its last command; a replay: the end of its force profile) over ``replay.hold_s``,
F_z within ``replay.final_force_tolerance`` of the target and |F_x|, |T_y| within the
limits at every sample, and no safety stop.  Transients before completion are reported (the
whole-run peaks ``max_abs_shear_N``, ``max_abs_torque_Nm``) but not judged by it.  Beside
it, the thesis's own judging (``acceptable_thesis_judging``): an interaction's limits at its
settled points (``judge_settled_points``: every record, and its last F_z in the band), a
replay's over the run (``replay.judge``: peaks from ``replay.start_s``, the last second's
mean F_z).  ``time_to_target`` times every run; ``success_rates`` says how the seeds fared
under each judging, ``spread`` how the drawn worlds did.  Nothing here writes files.

The time to target and the time-optimal bound end at the same force: the lower edge of
the target band, (1 - ``replay.final_force_tolerance``) x target (9 N of 10 N).
``time_to_target`` is when F_z enters the band for good, which is never before it first
reaches the lower edge; the bound is Toppra's fastest traversal of the map's path from 0 N
to that edge (``time_optimal_bound``), so no run that follows the path within the joint
velocity and acceleration limits can beat it.  It is a kinematic bound, not a law: the
velocity interface limits velocity, not acceleration, and a connection's preload can lift
F_z towards the band before the joints are there, so a run at a low target can come close
to it or under it (at 10 N every run of the default comparison is several times slower).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from drake_clamp.errors import UserError
from drake_clamp.experiments.campaign import LOCAL, Backend, run_tasks
from drake_clamp.experiments.chapter5 import candidates_m, gp_fit_options, measure_location
from drake_clamp.experiments.contact_stiffness import tool_contact_stiffness
from drake_clamp.experiments.interaction import run_interaction
from drake_clamp.experiments.replay import ReplaySummary, judge, replay, replay_limits
from drake_clamp.experiments.results import Result
from drake_clamp.experiments.runner import run_station
from drake_clamp.station.station import initial_joint_angles
from drake_clamp.station.variation import draw_trial
from drake_clamp.experiments.time_optimal import time_optimal_traversal
from drake_clamp.experiments.unmeasured import require_unmeasured
from drake_clamp.learning.gp_pose_map import GpPoseMap, PoseMapAtLocation
from drake_clamp.learning.loess import LoessPoseMap
from drake_clamp.learning.profile import SigmoidForceProfile
from drake_clamp.methods import (CONTROL_CASES, GP, INTERACTIONS, LEARNED, LOESS, REPLAYS, SHIFTED,
                                 UNMEASURED, MapMethod, interaction, replay_method)
from drake_clamp.scenario import Scenario, with_overrides
from drake_clamp.scenario.world import world_summary
from drake_clamp.systems.admittance import AdmittanceGains, add_admittance, admittance_gains
from drake_clamp.systems.pose_map_source import add_pose_map_source

CASES = tuple(CONTROL_CASES)  # the cases' names, in the registry's order
# The registry's interaction controllers (run once a seed), then its replay methods (swept).
METHODS = (*INTERACTIONS, *REPLAYS)


@dataclass
class ControlCase:
    """One case: the contact (the guide's nominal place) at ``location_m`` (m), the
    ``pose_map`` that serves it (any ``theta``/``dtheta_dforce`` map), its 1x profile
    duration (s), the start pose of the map-driven methods (``map``: the map's own pose),
    whether the map is a GP (``PoseMapAtLocation``), ``nominal_location_m`` (m), where the
    methods without a map believe the guide is (default ``location_m``), and how the map's
    locations were chosen (``positioning``: ``linear``; None for a one-location map)."""

    name: str
    location_m: float
    pose_map: object
    duration_1x_s: float
    start_pose: str
    gp: bool
    nominal_location_m: float | None = None
    positioning: str | None = None

    def __post_init__(self):
        if self.nominal_location_m is None:
            self.nominal_location_m = self.location_m

    @property
    def map_method(self) -> MapMethod:
        """The pose-map method of the case's map (``methods``): GP or LOESS."""
        return GP if self.gp else LOESS

    @property
    def map_name(self) -> str:
        """The map as the JSON names it: its method's name (``methods``) and, for a map over
        several locations, how they were chosen (``gp_linear``, ``loess``)."""
        return "_".join(filter(None, (self.map_method.name, self.positioning)))


class SeatPose:
    """A constant "map", theta(F) = ``position`` (rad) for every force: what a method
    without a map knows of where to start.  Through a ``PoseMapTrajectorySource`` with
    ``connect_to_map`` it gives the connection move to that pose and nothing after."""

    def __init__(self, position):
        self._q = np.asarray(position, dtype=float).copy()

    def theta(self, force_N):
        return self._q.copy() if np.ndim(force_N) == 0 else np.tile(self._q, (np.size(force_N), 1))

    def dtheta_dforce(self, force_N):
        return np.zeros(3) if np.ndim(force_N) == 0 else np.zeros((np.size(force_N), 3))


@dataclass(frozen=True)
class ControlRow(Result):
    """One run of the comparison, judged (a row of ``compare_control.json``): ``method``,
    ``case``, ``seed``, the trial's re-clamped guide offset ``contact_offset_m`` (m), the
    ``speed`` factor (None for an interaction, run once), ``time_to_target_s`` (s from the
    end of the connection; None: never settled), whether it ``stopped_on_safety``, the peaks
    ``max_abs_shear_N`` (N) and ``max_abs_torque_Nm`` (N m, tool frame, from the start), the
    ``final_normal_force_fraction`` of the target, ``acceptable`` and what it ``failed_on``
    under the one judging rule (``judge_hold``: in the band and within the limits over the
    hold after the method reports completion); ``completed_s`` (s, from the end of the
    connection) when it reported completion (None: never), the hold's peaks
    ``hold_max_abs_shear_N``, ``hold_max_abs_torque_Nm`` and its F_z range
    ``hold_normal_force_fraction`` [min, max] of the target; ``acceptable_thesis_judging``
    and ``failed_on_thesis_judging`` under the thesis's own judging (an interaction's limits
    at its settled points, a replay's over the run); ``world_seed`` the world's seed (None:
    the scenario's own world, the maps' training world)."""

    method: str
    case: str
    seed: int
    contact_offset_m: float
    speed: float | None
    time_to_target_s: float | None
    stopped_on_safety: bool
    max_abs_shear_N: float
    max_abs_torque_Nm: float
    final_normal_force_fraction: float
    acceptable: bool
    failed_on: list[str]
    completed_s: float | None = None
    hold_max_abs_shear_N: float | None = None
    hold_max_abs_torque_Nm: float | None = None
    hold_normal_force_fraction: list[float] | None = None
    acceptable_thesis_judging: bool | None = None
    failed_on_thesis_judging: list[str] | None = None
    world_seed: int | None = None
    safety_channel: str | None = None  # the channel that stopped the run (``Trace``), or None
    saturated_channels: list[str] | None = None  # the F/T channels that saturated

    def accepted(self, judging: str = "hold") -> bool:
        """Acceptable under ``judging``: ``hold`` (the one rule) or ``thesis``."""
        return bool(self.acceptable if judging == "hold" else self.acceptable_thesis_judging)


JUDGINGS = ("hold", "thesis")


@dataclass(frozen=True)
class HoldVerdict(Result):
    """The one judging rule on one run (``judge_hold``): ``acceptable``, what it
    ``failed_on``; over the hold its peaks |F_x| (N) and |T_y| (N m) and F_z's [min, max]
    as fractions of the target (None: no sample in the hold)."""

    acceptable: bool
    failed_on: list[str]
    max_abs_shear_N: float | None
    max_abs_torque_Nm: float | None
    normal_force_fraction: list[float] | None


def judge_hold(time_s, wrench, completed_s: float | None, hold_s: float, target_N: float,
               tolerance: float, shear_limit_N: float, torque_limit_Nm: float,
               stopped_on_safety: bool = False, sample_s: float = 0.011) -> HoldVerdict:
    """The one judging rule, the same for every method: from ``completed_s`` (s, the trace's
    time at which the method reported completion: an interaction's last record, a replay's
    end of profile; None: it never did) over ``hold_s`` (s), every sample of the measured
    wrench [F_z, F_x, T_y] has F_z within ``tolerance`` (a fraction) of ``target_N`` and
    |F_x|, |T_y| within the limits; a run the shared safety stop ended, or whose trace ends
    more than ``sample_s`` before the hold does, fails.  Transients before completion are
    not judged here (the rows report the whole-run peaks beside it)."""
    time_s, wrench = np.asarray(time_s, dtype=float), np.asarray(wrench, dtype=float)
    failed = ["safety stop"] if stopped_on_safety else []
    if completed_s is None:
        return HoldVerdict(False, failed + ["never reported completion"], None, None, None)
    inside = (time_s >= completed_s) & (time_s <= completed_s + hold_s)
    if not np.any(inside):
        return HoldVerdict(False, failed + ["no hold recorded"], None, None, None)
    held = wrench[inside]
    shear, torque = float(np.max(np.abs(held[:, 1]))), float(np.max(np.abs(held[:, 2])))
    fraction = held[:, 0] / target_N
    band = [float(np.min(fraction)), float(np.max(fraction))]
    if time_s[-1] < completed_s + hold_s - sample_s:
        failed.append("hold cut short")
    failed += [name for name, ok in (
        ("shear over the hold", shear <= shear_limit_N),
        ("torque over the hold", torque <= torque_limit_Nm),
        ("normal force out of the band over the hold",
         band[0] >= 1 - tolerance and band[1] <= 1 + tolerance)) if not ok]
    return HoldVerdict(not failed, failed, shear, torque, band)


def judge_settled_points(records_wrench, succeeded: bool, failure_reason: str | None,
                         target_N: float, tolerance: float, shear_limit_N: float,
                         torque_limit_Nm: float) -> tuple[bool, list[str]]:
    """The thesis's judging of an interaction: the limits at its settled points (every
    record, each read ``settle_s`` after a move; ``records_wrench`` (n, 3) [F_z, F_x, T_y])
    and the last record's F_z within ``tolerance`` of ``target_N``, the controller having
    succeeded.  Returns (acceptable, failed_on)."""
    w = np.asarray(records_wrench, dtype=float).reshape(-1, 3)
    failed = [] if succeeded else [failure_reason or "did not succeed"]
    failed += [name for name, ok in (
        ("shear at a settled point", np.max(np.abs(w[:, 1])) <= shear_limit_N),
        ("torque at a settled point", np.max(np.abs(w[:, 2])) <= torque_limit_Nm),
        ("final normal force", abs(w[-1, 0] / target_N - 1) <= tolerance)) if not ok]
    return not failed, failed


@dataclass
class ControlRun:
    """One run: its judged ``row``, and for plots the measured wrench [F_z, F_x, T_y]
    (n, 3) at ``time_s`` (n,), s since the run's motion started."""

    row: ControlRow
    time_s: np.ndarray
    wrench: np.ndarray


def time_to_target(time_s, force_N, start_s: float, target_N: float, tolerance: float) -> float | None:
    """The time (s, from ``start_s``) after which the normal force stays within
    ``tolerance`` (a fraction) of ``target_N`` to the end of the run; None if it never
    enters the band for good."""
    time_s, force_N = np.asarray(time_s), np.asarray(force_N)
    outside = np.flatnonzero(np.abs(force_N - target_N) > tolerance * target_N)
    if len(outside) == 0:
        return 0.0
    last = outside[-1]
    if last == len(force_N) - 1:
        return None
    return float(max(time_s[last + 1] - start_s, 0.0))


def build_cases(scenario: Scenario, backend: Backend = LOCAL,
                progress: Callable[[str], None] = lambda line: None) -> tuple[list[ControlCase], object]:
    """The three cases: learns at X_w with the heuristic (its log's LOESS map) and measures
    the linear-positioning locations for the GP map (on ``backend``).  Returns the cases and the learning
    run (an ``InteractionResult``: the ``learned`` case's heuristic run, reused as such)."""
    x_w = scenario.station.tool_location_m
    r, c = scenario.replay, scenario.pose_map
    progress(f"  learning at X_w = {1e3 * x_w:.1f} mm (heuristic) ...")
    learned = run_interaction(scenario, "heuristic")
    if not learned.summary.succeeded:
        raise RuntimeError(f"the learning run at X_w failed: {learned.summary.failure_reason}")
    loess = LoessPoseMap.from_log(learned.log, r.loess_frac)
    locations = candidates_m(scenario)[:c.replay_measurements]  # linear positioning
    require_unmeasured(locations, c.replay_location_m, "compare-control's unmeasured case")
    progress(f"  measuring {', '.join(f'{1e3 * x:.0f}' for x in locations)} mm for the "
             f"linear-positioning GP map ({backend.description}) ...")
    measured = run_tasks(measure_location, [(scenario, x, scenario.station.sensor.seed + k)
                                            for k, x in enumerate(locations)],
                         backend, "GP map measurements")
    gp = GpPoseMap.fit(np.concatenate([m["force_N"] for m in measured]),
                       np.concatenate([np.full(len(m["force_N"]), m["location_m"]) for m in measured]),
                       np.concatenate([m["theta_rad"] for m in measured]),
                       **gp_fit_options(scenario, locations, [c.replay_location_m]))
    require_unmeasured([m["location_m"] for m in measured if len(m["force_N"])],
                       c.replay_location_m, "compare-control's unmeasured case")
    at = PoseMapAtLocation(gp, c.replay_location_m, scenario.stiffness.target_normal_force_N)
    cases = [ControlCase(LEARNED.name, x_w, loess, learned.log.duration_s, "map", False),
             ControlCase(UNMEASURED.name, c.replay_location_m, at, c.measurement_duration_s, "map",
                         True, positioning="linear"),
             ControlCase(SHIFTED.name, x_w - r.location_offset_m, loess, learned.log.duration_s,
                         "map", False, nominal_location_m=x_w)]
    return cases, learned


def _at(scenario: Scenario, case: ControlCase) -> Scenario:
    return with_overrides(scenario, {"station.tool_location_m": case.location_m,
                                     "replay.start_pose": case.start_pose},
                          where=f"at the {case.name} case")


def case_target(scenario: Scenario, case: ControlCase) -> float:
    """The case's force target (N): the stiffness-based map's for a GP case, else the
    heuristic's (what its map was learned to)."""
    return (scenario.stiffness if case.gp else scenario.heuristic).target_normal_force_N


def _seed(scenario: Scenario, seed: int | None) -> int:
    return scenario.station.sensor.seed if seed is None else int(seed)


def _world_seed(scenario: Scenario) -> int | None:
    w = scenario.station.world
    return int(w.seed) if w.tolerances != "none" else None


def _row(scenario, case, method, speed, trace, start_s, seed, *, max_abs_shear_N,
         max_abs_torque_Nm, final_normal_force_fraction, completed_s, acceptable_thesis,
         failed_on_thesis) -> ControlRun:
    """One run's row: the whole-run figures (as ``ReplaySummary`` names them), the one
    judging rule over the hold after ``completed_s`` (s of the trace's time; None: never
    completed), the thesis's verdict, and when F_z reached the target."""
    target = case_target(scenario, case)
    r = scenario.replay
    wrench = trace["wrench_measured"]
    reached = time_to_target(trace.time_s, wrench[:, 0], start_s, target, r.final_force_tolerance)
    shear_limit, torque_limit = replay_limits(scenario)
    held = judge_hold(trace.time_s, wrench, completed_s, r.hold_s, target,
                      r.final_force_tolerance, shear_limit, torque_limit,
                      trace.stopped_on_safety)
    acceptable, failed_on = held.acceptable, list(held.failed_on)
    if reached is None and acceptable:
        acceptable, failed_on = False, failed_on + ["never settled"]
    draw = draw_trial(scenario.variation, scenario.station, seed)
    row = ControlRow(method=method, case=case.name, seed=seed,
                     contact_offset_m=draw.contact_offset_m, speed=speed,
                     time_to_target_s=reached, **trace.safety_keys(),
                     max_abs_shear_N=max_abs_shear_N, max_abs_torque_Nm=max_abs_torque_Nm,
                     final_normal_force_fraction=final_normal_force_fraction,
                     acceptable=acceptable, failed_on=failed_on,
                     completed_s=None if completed_s is None else float(completed_s - start_s),
                     hold_max_abs_shear_N=held.max_abs_shear_N,
                     hold_max_abs_torque_Nm=held.max_abs_torque_Nm,
                     hold_normal_force_fraction=held.normal_force_fraction,
                     acceptable_thesis_judging=bool(acceptable_thesis),
                     failed_on_thesis_judging=list(failed_on_thesis),
                     world_seed=_world_seed(scenario))
    keep = trace.time_s >= start_s - 1.0
    return ControlRun(row, trace.time_s[keep] - start_s, trace["wrench_measured"][keep])


def interaction_run(scenario: Scenario, case: ControlCase, algorithm: str,
                    seed: int | None = None) -> ControlRun:
    """The heuristic or stiffness-based interaction on trial ``seed``'s guide at the case's
    location, started from the seat at the case's nominal location (``run_interaction``'s
    ``believed_location_m``), judged as a replay: its peaks from the connection on, its
    final F_z against the target, timed from the end of the connection."""
    moved = _at(scenario, case)
    seed = _seed(scenario, seed)
    result = run_interaction(moved, algorithm, seed=seed,
                             believed_location_m=case.nominal_location_m,
                             hold_after_s=scenario.replay.hold_s)
    config = interaction(algorithm).config(moved)
    s = result.summary
    target = case_target(scenario, case)
    shear_limit, torque_limit = replay_limits(scenario)
    fraction = s.final_normal_force_N / target
    thesis_ok, thesis_failed = judge_settled_points(
        result.log.wrench, s.succeeded, s.failure_reason, target,
        scenario.replay.final_force_tolerance, shear_limit, torque_limit)
    # Completion: the last record of a controller that succeeded (it holds its command
    # from there); a failed or unfinished one never completed.
    completed = float(result.log.time_s[-1]) if s.succeeded else None
    # The steps start after the connection, as a replay's profile does.
    return _row(scenario, case, algorithm, None, result.trace,
                config.start_s + moved.replay.connection_s, seed,
                max_abs_shear_N=s.max_abs_shear_N, max_abs_torque_Nm=s.max_abs_torque_Nm,
                final_normal_force_fraction=fraction, completed_s=completed,
                acceptable_thesis=thesis_ok, failed_on_thesis=thesis_failed)


def _replay_row(scenario, case, method, speed, judged: ReplaySummary, trace, start_s,
                seed) -> ControlRun:
    """A replay's row: completion at the end of its profile (``start_s`` + its duration);
    the thesis's judging is ``replay.judge``'s (the limits over the run from the start, the
    last second's mean F_z), under the comparison's limits."""
    return _row(scenario, case, method, speed, trace, start_s, seed,
                max_abs_shear_N=judged.max_abs_shear_N, max_abs_torque_Nm=judged.max_abs_torque_Nm,
                final_normal_force_fraction=judged.final_normal_force_fraction,
                completed_s=start_s + judged.duration_s,
                acceptable_thesis=judged.acceptable, failed_on_thesis=judged.failed_on)


def replay_run(scenario: Scenario, case: ControlCase, method: str, speed: float,
               gains: AdmittanceGains, meshcat=None, seed: int | None = None) -> ControlRun:
    """One replay method (``methods.REPLAYS``) on the case at ``speed``, on trial ``seed``'s
    station, on a sigmoid of (1x duration) / ``speed`` that starts after the connection move
    (``replay.start_s`` + ``replay.connection_s``).

    The map alone (``experiments.replay``, tracked as ``replay.tracking_gain_per_s`` says)
    starts from the map's own pose.  With the admittance, the admittance controller acts on
    the wrench error, from the seat at the case's nominal location (admittance alone) or
    with the case's map as feed-forward from the map's own pose (map + admittance); the
    connection rides on the feed-forward input (a ``PoseMapTrajectorySource`` of the map,
    or of ``SeatPose``), which the controller passes through before its start."""
    how = replay_method(method)
    moved = _at(scenario, case)
    seed = _seed(scenario, seed)
    trial = draw_trial(moved.variation, moved.station, seed)
    target = case_target(scenario, case)
    if not how.admittance:
        result = replay(moved, case.pose_map, case.duration_1x_s, speed, case.location_m, meshcat,
                        limits=replay_limits(scenario), make_source=case.map_method.source,
                        target_N=target, seed=seed, trial=trial)
        return _replay_row(scenario, case, how.name, float(speed), result.summary, result.trace,
                           result.profile_start_s, seed)
    r = moved.replay
    profile = SigmoidForceProfile(target, case.duration_1x_s / speed, r.sigmoid_steepness)
    profile_start = r.start_s + r.connection_s
    config = with_overrides(moved, {"admittance.start_s": profile_start},
                            where="admittance.start_s after the connection").admittance

    def add_commander(builder, station):
        controller = add_admittance(builder, station, config, gains, profile,
                                    feedforward=True).controller
        if how.follows_map:
            name, options = "pose_map_source", {"source_class": case.map_method.source}
            pose_map = case.pose_map
        else:
            name, options = "seat_connection", {}
            pose_map = SeatPose(initial_joint_angles(station.kinematics, station.config,
                                                     case.nominal_location_m, "nominal_location_m"))
        source = add_pose_map_source(builder, station, pose_map, profile, r.start_s,
                                     r.connection_s, connect_to_map=True, tracking_gain_per_s=0.0,
                                     name=name, drive_station=False, **options)
        builder.Connect(source.GetOutputPort("joint_velocity_command"),
                        controller.GetInputPort("joint_velocity_feedforward"))
        return controller, source

    trace = run_station(moved.station, add_commander, profile_start + profile.duration_s + r.hold_s,
                        meshcat, interface="velocity",
                        recording_fps=scenario.visualization.recording_fps,
                        safety=scenario.safety, seed=seed, trial=trial)
    judged = judge(moved, trace, profile, profile_start, speed, target, replay_limits(scenario))
    return _replay_row(scenario, case, how.name, float(speed), judged, trace, profile_start, seed)


def method_runs(scenario: Scenario, case: ControlCase, method: str, gains: AdmittanceGains,
                speeds, seed: int | None = None) -> list[ControlRun]:
    """One method on one case and seed: a replay method's sweep over ``speeds`` until a run
    has been unacceptable under both judgings (``JUDGINGS``; a run at one speed that fails
    one of them counts as failing it at every faster speed, ``success_rates``), or one
    interaction run (a campaign task)."""
    if method in INTERACTIONS:
        return [interaction_run(scenario, case, method, seed)]
    runs, failed = [], set()
    for speed in speeds:
        runs.append(replay_run(scenario, case, method, speed, gains, seed=seed))
        failed |= {j for j in JUDGINGS if not runs[-1].row.accepted(j)}
        if len(failed) == len(JUDGINGS):
            break
    return runs


@dataclass(frozen=True)
class SuccessRates(Result):
    """How one method fared on one case over the seeds (``success_rates``):
    ``rate_by_speed`` per speed (as text; ``"once"`` for an interaction) the fraction of
    seeds acceptable there; ``speed`` the fastest speed at which every seed was (None: at
    none, or an interaction); ``success_rate`` there, else the best fraction, at
    ``success_rate_speed``; ``time_to_target_s`` (s) the slowest seed's at ``speed``, else
    None."""

    rate_by_speed: dict[str, float]
    speed: float | None
    success_rate: float
    success_rate_speed: float | None
    time_to_target_s: float | None


@dataclass(frozen=True)
class CaseSummary(Result):
    """A case as the JSON describes it: the guide's ``location_m`` and the
    ``nominal_location_m`` the methods without a map start from (m), the map methods'
    ``map_methods_start_pose``, the 1x profile ``duration_1x_s`` (s) and the ``map``
    (``gp_linear`` or ``loess``)."""

    location_m: float
    nominal_location_m: float
    map_methods_start_pose: str
    duration_1x_s: float
    map: str

    def as_dict(self) -> dict:
        return {"location_m": self.location_m, "nominal_location_m": self.nominal_location_m,
                "map_methods_start_pose": self.map_methods_start_pose,
                "other_methods_start": "inverse-kinematics seat at nominal_location_m",
                "duration_1x_s": self.duration_1x_s, "map": self.map}


TIME_TO_TARGET_DEFINITION = (
    "F_z within replay.final_force_tolerance of the target for good; the bound is the "
    "time-optimal traversal of the map path from 0 N to (1 - tolerance) x target, the "
    "band's lower edge")


@dataclass(frozen=True)
class ControlSummary(Result):
    """The comparison's figures (``compare_control.json``).

    ``rows`` one per run and seed; ``time_optimal_bound_s`` (s) by case; ``success`` by
    method and case (the JSON also gives its ``fastest`` = ``time_to_target_s``,
    ``fastest_speed`` = ``speed`` and ``success_rate`` by method and case); ``seeds``,
    ``variation_enabled`` (the JSON repeats it as ``trial_variation``), the ``cases``, the
    swept ``speeds``; the judging limits ``shear_limit_N``, ``torque_limit_Nm`` (N, N m) and
    ``final_force_tolerance`` (a fraction; JSON ``limits``), the shared safety limits (N,
    N m; JSON ``safety_limits``); ``contact_stiffness_tool`` the 3x3 tool-frame dW/dP (N/m,
    N m/rad) the admittance ``gains`` were tuned on (JSON ``admittance_gains``: mass,
    damping, spring, bandwidth); ``learning_duration_s`` (s) of the run at X_w.
    ``commands.compare_control`` adds ``wall_time_s`` (s) and ``backend``."""

    rows: list[ControlRow]
    time_optimal_bound_s: dict[str, float]
    success: dict[str, dict[str, SuccessRates]]
    seeds: list[int]
    variation_enabled: bool
    cases: dict[str, CaseSummary]
    speeds: list[float]
    shear_limit_N: float
    torque_limit_Nm: float
    final_force_tolerance: float
    safety_normal_limit_N: float
    safety_shear_limit_N: float
    safety_torque_limit_Nm: float
    contact_stiffness_tool: list
    gains: AdmittanceGains
    learning_duration_s: float
    wall_time_s: float | None = None
    backend: str | None = None
    world: dict | None = None  # the maps' training world (``world_summary``)
    training_seeds: list[int] | None = None
    success_thesis_judging: dict | None = None  # as ``success``, the thesis's judging
    worlds: list[dict] | None = None  # the drawn evaluation worlds (``world_summary``)
    world_rows: list[ControlRow] | None = None  # their runs (``ControlRow.world_seed``)
    success_by_world: dict | None = None  # judging -> [method -> case -> rate] per world
    success_rate_over_worlds: dict | None = None  # judging -> method -> case -> ``spread``

    def as_dict(self) -> dict:
        def by(name):
            return {method: {case: getattr(rates, name) for case, rates in by_case.items()}
                    for method, by_case in self.success.items()}
        g = self.gains
        out = {"rows": [row.as_dict() for row in self.rows],
               "time_optimal_bound_s": self.time_optimal_bound_s,
               "time_to_target_definition": TIME_TO_TARGET_DEFINITION,
               "fastest": by("time_to_target_s"), "fastest_speed": by("speed"),
               "success_rate": by("success_rate"),
               "success": {method: {case: rates.as_dict() for case, rates in by_case.items()}
                           for method, by_case in self.success.items()},
               "seeds": self.seeds, "variation_enabled": self.variation_enabled,
               "cases": {name: case.as_dict() for name, case in self.cases.items()},
               "speeds": self.speeds,
               "limits": {"shear_N": self.shear_limit_N, "torque_Nm": self.torque_limit_Nm,
                          "final_force_tolerance": self.final_force_tolerance},
               "safety_limits": {"normal_N": self.safety_normal_limit_N,
                                 "shear_N": self.safety_shear_limit_N,
                                 "torque_Nm": self.safety_torque_limit_Nm},
               "contact_stiffness_tool": self.contact_stiffness_tool,
               "admittance_gains": {"mass": g.mass, "damping": g.damping, "spring": g.spring,
                                    "bandwidth_rad_per_s": g.bandwidth_rad_per_s},
               "learning_duration_s": self.learning_duration_s,
               "trial_variation": self.variation_enabled}
        if self.wall_time_s is not None:
            out["wall_time_s"] = self.wall_time_s
        if self.backend is not None:
            out["backend"] = self.backend
        if self.world is not None:
            out["world"] = self.world
            out["training_world"] = self.world
        if self.training_seeds is not None:
            out["training_seeds"] = self.training_seeds
            out["evaluation_seeds"] = self.seeds
        if self.success_thesis_judging is not None:
            out["judging"] = JUDGING_DEFINITION
            out["success_rate_thesis_judging"] = {
                method: {case: rates.success_rate for case, rates in by_case.items()}
                for method, by_case in self.success_thesis_judging.items()}
            out["success_thesis_judging"] = {
                method: {case: rates.as_dict() for case, rates in by_case.items()}
                for method, by_case in self.success_thesis_judging.items()}
        if self.worlds is not None:
            out["worlds"] = self.worlds
            out["maps_learned_on"] = ("the training world (training_world) and the training "
                                      "seeds; evaluated on evaluation_seeds of the training "
                                      "world and of every drawn world (worlds)")
            out["world_rows"] = [row.as_dict() for row in self.world_rows or []]
            out["success_rate_by_world"] = self.success_by_world
            out["success_rate_over_worlds"] = self.success_rate_over_worlds
        return out


@dataclass
class ControlComparison:
    """The comparison.  ``summary`` (``compare_control.json``); ``runs`` every run, by
    (method, case), every seed's in seed order; ``cases``; the admittance ``gains``."""

    summary: ControlSummary
    runs: dict[tuple[str, str], list[ControlRun]]
    cases: list[ControlCase]
    gains: AdmittanceGains
    runs_by_world: list | None = None  # the training world's ``runs``, then each drawn world's


def time_optimal_bound(scenario: Scenario, case: ControlCase) -> float:
    """The time-optimal traversal (s) of the case's map path from 0 N to the lower edge of
    the target band, (1 - ``replay.final_force_tolerance``) x target: the force at which
    ``time_to_target`` can first count a run as there."""
    target = case_target(scenario, case)
    end = (1.0 - scenario.replay.final_force_tolerance) * target
    return time_optimal_traversal(case.pose_map, (0.0, end), scenario=scenario).duration_s


def success_rates(runs: list[ControlRun], seeds: list[int], speeds,
                  judging: str = "hold") -> SuccessRates:
    """How one method fared on one case over ``seeds``, from its runs (every seed's), under
    ``judging`` (``hold``, the one rule, or ``thesis``).

    ``rate_by_speed``: per speed (a sweep's, as text; ``"once"`` for an interaction), the
    fraction of seeds whose run there and at every slower speed was acceptable: a seed
    unacceptable at a slower speed counts as failing at every faster one (a sweep stops
    there), whether or not it ran them.  ``speed``: the fastest speed
    at which every seed was acceptable (None if at none); ``success_rate``: the fraction
    there (1 by construction), or, when no speed had every seed acceptable, the best
    fraction over the speeds, at the fastest speed that has it (``success_rate_speed``).
    ``time_to_target_s``: at ``speed``, the slowest seed's time to target (what every seed
    achieved), else None."""
    swept = any(run.row.speed is not None for run in runs)
    keys = [float(s) for s in speeds] if swept else [None]
    rate, worst = {}, {}
    alive = set(seeds)  # the seeds acceptable at every speed so far
    for key in keys:
        at = [run.row for run in runs if run.row.speed == key and run.row.seed in alive]
        good = [row for row in at if row.accepted(judging)]
        alive = {row.seed for row in good}
        rate[key] = len(alive) / len(seeds)
        times = [row.time_to_target_s for row in good]
        worst[key] = max(times) if len(good) == len(seeds) and times and None not in times \
            else None
    every = [key for key in keys if rate[key] == 1.0]
    best = max(rate.values())
    chosen = every[-1] if every else [key for key in keys if rate[key] == best][-1]
    return SuccessRates(rate_by_speed={("once" if key is None else f"{key:g}"): value
                                       for key, value in rate.items()},
                        speed=every[-1] if every and swept else None,
                        success_rate=rate[chosen], success_rate_speed=chosen,
                        time_to_target_s=worst[every[-1]] if every else None)


class SeedOverlapError(UserError):
    """Evaluation trials or worlds that the maps were learned on."""


def training_seeds(scenario: Scenario) -> list[int]:
    """The trial seeds the maps and the admittance tuning are learned on: the learning run
    at X_w and the contact-stiffness probes (``station.sensor.seed``) and the GP map's
    measurements (``station.sensor.seed`` + 0 .. ``pose_map.replay_measurements`` - 1)."""
    first = scenario.station.sensor.seed
    return [first + k for k in range(max(1, scenario.pose_map.replay_measurements))]


def evaluation_seeds(scenario: Scenario) -> list[int]:
    """The trial seeds every method is evaluated on, ``control.evaluation_first_seed`` + 0,
    1, ...: disjoint from ``training_seeds``, or ``SeedOverlapError``."""
    c = scenario.control
    seeds = [c.evaluation_first_seed + k for k in range(c.seeds)]
    shared = sorted(set(seeds) & set(training_seeds(scenario)))
    if shared:
        raise SeedOverlapError(
            f"compare-control would evaluate on trial seed(s) {', '.join(map(str, shared))}, "
            f"which the maps are learned on (training seeds "
            f"{', '.join(map(str, training_seeds(scenario)))}: station.sensor.seed + 0 .. "
            f"pose_map.replay_measurements - 1); set control.evaluation_first_seed to at "
            f"least {max(training_seeds(scenario)) + 1}")
    return seeds


def evaluation_worlds(scenario: Scenario) -> list[Scenario]:
    """The drawn worlds besides the scenario's own (the maps' training world):
    ``control.worlds`` of them, published tolerances, world seeds
    ``control.first_world_seed`` + 0, 1, ...; none is the training world, or
    ``SeedOverlapError``."""
    c, own = scenario.control, scenario.station.world
    seeds = [c.first_world_seed + k for k in range(c.worlds)]
    if own.tolerances != "none" and own.seed in seeds:
        raise SeedOverlapError(
            f"compare-control would evaluate on world seed {own.seed}, the world the maps are "
            f"learned on (station.world); set control.first_world_seed past it")
    return [with_overrides(scenario, {"station.world.tolerances": "published",
                                      "station.world.seed": k}, where=f"world {k}")
            for k in seeds]


def spread(values) -> dict:
    """``mean``, ``std`` (population), ``min``, ``max`` of ``values`` and ``by_world``."""
    v = np.asarray(values, dtype=float)
    return {"mean": float(np.mean(v)), "std": float(np.std(v)), "min": float(np.min(v)),
            "max": float(np.max(v)), "by_world": [float(x) for x in v]}


JUDGING_DEFINITION = {
    "hold": ("the one rule for every method: over replay.hold_s after the method reports "
             "completion (an interaction: its last record, having succeeded; a replay: the "
             "end of its profile), F_z within replay.final_force_tolerance of the target and "
             "|F_x|, |T_y| within the limits at every sample, no safety stop, and F_z in the "
             "band for good (time_to_target); transients before completion are reported "
             "(max_abs_*), not judged"),
    "thesis": ("the thesis's own: an interaction's limits at its settled points (every "
               "record) and its last record's F_z in the band, having succeeded; a replay's "
               "limits over the run from replay.start_s and its last second's mean F_z in "
               "the band, no safety stop (replay.judge); the comparison's limits")}


def compare_control(scenario: Scenario, backend: Backend = LOCAL, speeds=None,
                    progress: Callable[[str], None] = lambda line: None,
                    worlds: int | None = None) -> ControlComparison:
    """Every method on every case over ``control.seeds`` held-out trials (module
    docstring); ``speeds`` default ``control.speeds``; ``worlds`` default ``control.worlds``
    drawn worlds besides the scenario's own; the GP map's measurements and the
    world x method x case x seed runs on ``backend``.

    The maps and the admittance tuning are learned once, on the scenario's own world (the
    training world) and on the training seeds (``training_seeds``: the learning run and the
    GP measurements on their own trials, as chapters 3 and 5 learn them), and then used on
    the evaluation seeds (``evaluation_seeds``, disjoint from them) of the training world
    and of every drawn world (``evaluation_worlds``, none of them the training world).
    The station's trial variation is the scenario's (``variation.enabled``; on by default):
    each seed re-clamps the guide, draws the deadbands and the F/T drift, and seeds the
    sensor noise."""
    speeds = list(scenario.control.speeds if speeds is None else speeds)
    seeds = evaluation_seeds(scenario)  # refuses an overlap before anything runs
    trained_on = training_seeds(scenario)
    if worlds is not None:
        scenario = with_overrides(scenario, {"control.worlds": int(worlds)},
                                  where="control.worlds")
    drawn = evaluation_worlds(scenario)
    require_unmeasured(candidates_m(scenario)[:scenario.pose_map.replay_measurements],
                       scenario.pose_map.replay_location_m, "compare-control's unmeasured case")
    progress("identifying the tool-frame contact stiffness at X_w (three probe moves) ...")
    stiffness = tool_contact_stiffness(scenario)
    gains = admittance_gains(scenario.admittance, stiffness)
    progress(f"  diag K = {np.round(np.diag(stiffness), 1).tolist()} (N/m, N/m, N m/rad); "
             f"admittance critically damped at {gains.bandwidth_rad_per_s:g} rad/s")
    cases, learned = build_cases(scenario, backend, progress)
    by_name = {case.name: case for case in cases}
    on = [scenario, *drawn]  # the training world first
    tasks = [(w, method, case.name, seed) for w in range(len(on)) for case in cases
             for method in METHODS for seed in seeds]
    progress(f"  {len(tasks)} world x method x case x seed runs and sweeps: held-out seeds "
             f"{', '.join(map(str, seeds))} (the maps learned on "
             f"{', '.join(map(str, trained_on))}), the training world and "
             f"{len(drawn)} drawn world(s) (trial variation "
             f"{'on' if scenario.variation.enabled else 'off'}) on {backend.description} ...")
    results = run_tasks(method_runs, [(on[w], by_name[name], method, gains, speeds, seed)
                                      for w, method, name, seed in tasks],
                        backend, "world x method x case x seed runs")
    runs_by_world: list[dict[tuple[str, str], list[ControlRun]]] = [{} for _ in on]
    for (w, method, name, _), result in zip(tasks, results):
        runs_by_world[w].setdefault((method, name), []).extend(result)

    def rates_of(runs, judging):
        return {method: {case: success_rates(runs[(method, case)], seeds, speeds, judging)
                         for case in CASES} for method in METHODS}

    runs = runs_by_world[0]
    rates = rates_of(runs, "hold")
    thesis_rates = rates_of(runs, "thesis")
    for method in METHODS:
        for case in CASES:
            s, t = rates[method][case], thesis_rates[method][case]
            progress(f"  {method} / {case}: success {100 * s.success_rate:.0f}% of "
                     f"{len(seeds)} seeds"
                     + ("" if s.success_rate_speed is None else f" at {s.success_rate_speed:g}x")
                     + ("; every seed acceptable: none" if s.time_to_target_s is None else
                        f"; every seed acceptable in {s.time_to_target_s:.1f} s")
                     + f" (thesis judging {100 * t.success_rate:.0f}%"
                     + ("" if t.success_rate_speed is None else f" at {t.success_rate_speed:g}x")
                     + ")")
    over_worlds, by_world_rates = {}, {}
    for judging in JUDGINGS:
        per_world = [rates_of(r, judging) for r in runs_by_world[1:]]
        by_world_rates[judging] = per_world
        over_worlds[judging] = {} if not per_world else {
            method: {case: {**spread([w[method][case].success_rate for w in per_world]),
                            # the speed of each world's rate (None: an interaction)
                            "speed_by_world": [w[method][case].success_rate_speed
                                               for w in per_world]}
                     for case in CASES} for method in METHODS}
    for method in METHODS:
        for case in CASES:
            if over_worlds["hold"]:
                o = over_worlds["hold"][method][case]
                progress(f"  over {len(drawn)} drawn worlds, {method} / {case}: "
                         f"{100 * o['mean']:.0f}% +/- {100 * o['std']:.0f}%")
    bounds = {case.name: time_optimal_bound(scenario, case) for case in cases}
    rows = [run.row for method in METHODS for case in CASES for run in runs[(method, case)]]
    world_rows = [run.row for r in runs_by_world[1:] for method in METHODS for case in CASES
                  for run in r[(method, case)]]
    shear_limit, torque_limit = replay_limits(scenario)
    summary = ControlSummary(
        rows=rows, time_optimal_bound_s=bounds, success=rates, seeds=seeds,
        variation_enabled=bool(scenario.variation.enabled),
        cases={case.name: CaseSummary(case.location_m, case.nominal_location_m, case.start_pose,
                                      case.duration_1x_s, case.map_name)
               for case in cases},
        speeds=speeds, shear_limit_N=shear_limit, torque_limit_Nm=torque_limit,
        final_force_tolerance=scenario.replay.final_force_tolerance,
        safety_normal_limit_N=scenario.safety.normal_N,
        safety_shear_limit_N=scenario.safety.shear_N,
        safety_torque_limit_Nm=scenario.safety.torque_Nm,
        contact_stiffness_tool=stiffness.tolist(), gains=gains,
        learning_duration_s=learned.summary.duration_s, world=world_summary(scenario.station),
        training_seeds=trained_on, success_thesis_judging=thesis_rates,
        worlds=[world_summary(w.station) for w in drawn], world_rows=world_rows,
        success_by_world={j: [{m: {c: r.success_rate for c, r in by_case.items()}
                               for m, by_case in w.items()} for w in by_world_rates[j]]
                          for j in JUDGINGS},
        success_rate_over_worlds=over_worlds)
    return ControlComparison(summary, runs, cases, gains, runs_by_world)
