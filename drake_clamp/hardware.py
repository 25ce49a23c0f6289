"""The jobs of the commands for a real robot: learn from recorded logs, choose where to
measure next, export a joint trajectory, and play a trajectory file on the simulated
station (``drake-clamp fit``, ``next-location``, ``trajectory``, ``replay``).

Each checks its options and paths before it reads, fits or simulates anything, prints what
it did, and returns a typed summary (``MapFit``, ``NextLocation``, ``TrajectoryWritten``,
``ReplaySummary`` or ``RobotReplay``, ``BagImport``) whose ``as_dict()`` ``--json``
writes.  Bad input (a log cell, a map or trajectory file, an option, a refused request)
raises a ``drake_clamp.errors.UserError`` (``LogError``, ``PoseMapFileError`` or
``OptionError``), which the command line reports in one line with status 2.  Nothing here imports the commands layer (``drake_clamp.commands``).  The log
format is documented in ``drake_clamp.learning.interaction_log``, the map file in
``drake_clamp.learning.map_file``, the trajectory files in ``drake_clamp.learning.trajectory``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drake_clamp.errors import OptionError
from drake_clamp.experiments.replay import ReplaySummary
from drake_clamp.experiments.results import Result
from drake_clamp.learning.active import force_levels_N  # Eq. 5.11's, as chapter 5's
from drake_clamp.learning.interaction_log import read_log
from drake_clamp.learning.map_file import PoseMapFile, Samples, log_signature
from drake_clamp.report.output import say
from drake_clamp.scenario import Scenario

# The continuous search (--range): a dense grid of the accumulated variance, then a bounded
# scalar refinement between the best grid point's neighbours.
RANGE_GRID_POINTS = 201
RANGE_TOLERANCE_M = 1e-5


def _positive(name: str, value: float) -> float:
    if value is None or not (math.isfinite(value) and value > 0):
        raise OptionError(f"{name}: must be a positive number (got {value})")
    return float(value)


def _check_out(path, suffixes: tuple[str, ...], option: str = "--out") -> Path:
    from drake_clamp.report.output import check_output_file
    path = Path(path)
    if path.suffix not in suffixes:
        raise OptionError(f"{option} '{path}': must end in {' or '.join(suffixes)}")
    return check_output_file(path, option)


def _read_logs(paths) -> tuple[list, list[str]]:
    if not paths:
        raise OptionError("--log: give at least one interaction log")
    names = [str(p) for p in paths]
    return [read_log(p) for p in paths], names


def _simulated_signature(scenario: Scenario) -> dict:
    from drake_clamp.learning.gp_pose_map import station_signature
    return station_signature(scenario.station)


def _gp_options(scenario: Scenario, locations_m, also_m=()) -> dict:
    """The GP fit of the logs as chapter 5 fits its maps (``chapter5.gp_fit_options``): the
    prior mean of ``pose_map.prior_mean`` from the scenario's station (its arm's kinematics
    and its beam's nominal geometry and stiffness: give your cell's in --config), tabulated
    over the measured locations and ``also_m``, and the X_w length-scale floor of its beam."""
    from drake_clamp.experiments.chapter5 import gp_fit_options
    return gp_fit_options(scenario, locations_m, list(also_m))


# ---- fit -----------------------------------------------------------------------------------

@dataclass(frozen=True)
class MapFit(Result):
    """What ``fit`` wrote: the map file's ``map_path`` and ``method``; the measured
    ``locations_m`` (m, X_w); its settled ``samples``; the ``force_range_N`` (N, F_z, at
    every location) and ``duration_1x_s`` (s, the 1x replay); the map's ``support`` (as its
    file has it); the logs' ``robot`` (None: drake-clamp's station); ``fitted`` the method's
    own figures (``PoseMapMethod.fit_report``: LOESS residuals, or the GP's kernels, noise
    and prior mean), which the JSON has beside the rest."""

    map_path: str
    method: str
    locations_m: list[float]
    samples: int
    force_range_N: list[float]
    duration_1x_s: float
    support: dict
    robot: str | None
    fitted: dict

    def as_dict(self) -> dict:
        out = super().as_dict()
        fitted = out.pop("fitted")
        return {**out, **fitted}


def fit(scenario: Scenario, log_paths, out, method: str | None = None) -> MapFit:
    """``drake-clamp fit``: the pose map of the logs into the map file ``out`` (JSON)."""
    out = _check_out(out, (".json",))
    logs, names = _read_logs(log_paths)
    signature = log_signature(logs, names, _simulated_signature(scenario))
    map_file = PoseMapFile.fit(logs, names, method, signature,
                               scenario.pose_map.measurement_duration_s,
                               scenario.replay.loess_frac,
                               gp_options=lambda locations: _gp_options(scenario, locations))
    map_file.save(out)
    lo, hi = map_file.force_range_N
    samples = len(map_file.samples.force_N)
    where = ", ".join(f"{1e3 * x:.1f}" for x in map_file.locations_m)
    say(f"{map_file.method.upper()} map of {samples} settled poses from "
        f"{len(logs)} log{'s' if len(logs) > 1 else ''} at X_w = {where} mm, F_z "
        f"{lo:.2f} to {hi:.2f} N at every location; 1x = {map_file.duration_1x_s:.1f} s "
        f"({map_file.duration_1x_source})")
    fitted, line = map_file.format.fit_report(map_file.pose_map)
    say(f"  {line}")
    say(f"wrote {out}")
    return MapFit(map_path=str(out), method=map_file.method, locations_m=map_file.locations_m,
                  samples=samples, force_range_N=[lo, hi], duration_1x_s=map_file.duration_1x_s,
                  support=map_file.support(), robot=signature.get("robot"), fitted=fitted)


# ---- next-location -------------------------------------------------------------------------

@dataclass(frozen=True)
class NextLocation(Result):
    """``next-location``'s answer: the ``next_location_m`` (m, X_w; None: every candidate
    is measured), sigma_bar (rad, Eq. 5.11 of ``stopping_std``) over the unexplored
    locations, whether it is within ``epsilon_rad`` (rad) with enough locations measured
    (``epsilon_met``); the ``measured_locations_m`` (m), the ``force_levels_N`` (N, F_z) of
    the test and the ``mode`` ("candidates" or "range")."""

    next_location_m: float | None
    sigma_bar_rad: float
    epsilon_met: bool
    epsilon_rad: float
    measured_locations_m: list[float]
    force_levels_N: list[float]
    stopping_std: str
    mode: str


def parse_candidates(text: str) -> list[float]:
    """``first:last:step`` (m) -> the candidates first, first + step, ... last (to 1 um)."""
    try:
        first, last, step = (float(v) for v in text.split(":"))
    except ValueError:
        raise OptionError(f"--candidates: expected first:last:step in m, e.g. "
                          f"0.315:0.415:0.010 (got {text!r})") from None
    if not all(math.isfinite(v) for v in (first, last, step)) or step <= 0 or last < first \
            or first <= 0:
        raise OptionError(f"--candidates {text}: needs 0 < first <= last and step > 0")
    n = int(math.floor((last - first) / step + 1e-6)) + 1
    if n > 10000:
        raise OptionError(f"--candidates {text}: {n} candidates; use --range for a continuous set")
    return [round(first + k * step, 6) for k in range(n)]


def parse_range(text: str) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in text.split(","))
    except ValueError:
        raise OptionError(f"--range: expected low,high in m, e.g. 0.315,0.415 (got {text!r})") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi):
        raise OptionError(f"--range {text}: needs 0 < low < high")
    return lo, hi


def _max_std(gp, locations, forces, stopping_std: str = "latent") -> float:
    """The largest predicted std over every (force, location) pair (Eq. 5.11), latent or
    predictive (``pose_map.stopping_std``)."""
    locations = np.asarray(locations, dtype=float)
    if len(locations) == 0:
        return 0.0
    F = np.tile(forces, len(locations))
    X = np.repeat(locations, len(forces))
    return float(gp.predict(F, X, include_noise=stopping_std == "predictive")[1].max())


def search_range(gp, low: float, high: float, forces,
                 stopping_std: str = "latent") -> tuple[float, float]:
    """The location in [low, high] that maximizes the accumulated variance (Eq. 5.8), by a
    dense grid (``RANGE_GRID_POINTS``; there the trace is the sum of the latent variances,
    from one prediction) and a bounded Brent refinement between the best grid
    point's neighbours (scipy ``minimize_scalar``, to ``RANGE_TOLERANCE_M``); and sigma_bar
    over the range (Eq. 5.11 on the grid and the chosen point)."""
    from scipy.optimize import minimize_scalar

    from drake_clamp.learning.active import accumulated_variance
    grid = np.linspace(low, high, RANGE_GRID_POINTS)
    # On the grid in one prediction: the trace of Sigma_u is the sum of the latent variances.
    F, X = np.tile(forces, len(grid)), np.repeat(grid, len(forces))
    variance = gp.predict(F, X, include_noise=False)[1] ** 2
    scores = variance.reshape(len(grid), len(forces), -1).sum(axis=(1, 2))
    k = int(np.argmax(scores))
    best, best_score = float(grid[k]), float(scores[k])
    a, b = grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]
    refined = minimize_scalar(lambda x: -accumulated_variance(gp, x, forces), bounds=(a, b),
                              method="bounded", options={"xatol": RANGE_TOLERANCE_M})
    if refined.success and -refined.fun > best_score:
        best = float(refined.x)
    noise = gp.noise_variance() if stopping_std == "predictive" else np.zeros(gp.num_joints)
    sigma = float(np.sqrt((variance + noise).max()))
    return best, max(sigma, _max_std(gp, [best], forces, stopping_std))


def next_location(scenario: Scenario, log_paths, candidates: str | None = None,
                  location_range: str | None = None, epsilon_rad: float | None = None,
                  target_N: float | None = None) -> NextLocation:
    """``drake-clamp next-location``: Algorithm 4's next location among ``candidates``
    (``first:last:step``), or the maximizer of the accumulated variance over the continuous
    ``location_range`` (``low,high``, thesis 6.2), from a GP of the logs; with sigma_bar and
    whether it is within ``epsilon_rad`` (default ``pose_map.epsilon_rad``)."""
    from drake_clamp.learning.active import MIN_MEASUREMENTS_TO_STOP
    from drake_clamp.learning.active import next_location as algorithm_4_next
    from drake_clamp.learning.gp_pose_map import GpPoseMap

    if (candidates is None) == (location_range is None):
        raise OptionError("give exactly one of --candidates first:last:step and --range low,high")
    if location_range is not None and ":" in location_range:
        return next_panel_location(scenario, log_paths, location_range, epsilon_rad, target_N)
    epsilon = _positive("--epsilon", scenario.pose_map.epsilon_rad if epsilon_rad is None
                        else epsilon_rad)
    target = _positive("--target", scenario.stiffness.target_normal_force_N if target_N is None
                       else target_N)
    step = scenario.pose_map.normal_force_increment_N
    # This fit has no per-trial term (``pose_map.per_trial_offset`` is chapter 5's), so its
    # latent std is the one that claims 1-2 mrad where a map is 8-10 mrad off (2-sigma
    # coverage 0.3-0.65, ``drake_clamp.learning.active``): it is judged by the predictive std,
    # as before the per-trial default, whatever ``pose_map.stopping_std`` says.
    stopping_std = "predictive"
    discrete = parse_candidates(candidates) if candidates is not None else None
    span = parse_range(location_range) if location_range is not None else None
    logs, names = _read_logs(log_paths)
    samples = Samples.from_logs(logs, names)
    measured = samples.locations_m()
    forces = force_levels_N(target, step)
    asked = discrete if discrete is not None else list(span)
    gp = GpPoseMap.fit(samples.force_N, samples.location_m, samples.theta_rad,
                       **_gp_options(scenario, measured, asked))
    if discrete is not None:
        spacing = min(np.diff(discrete)) if len(discrete) > 1 else np.inf
        tol = min(5e-4, spacing / 2)
        unexplored = [x for x in discrete if all(abs(x - m) > tol for m in measured)]
        sigma = _max_std(gp, unexplored, forces, stopping_std)
        chosen = float(algorithm_4_next(gp, unexplored, forces)) if unexplored else None
        how = (f"Algorithm 4 over {len(unexplored)} unexplored of {len(discrete)} candidates"
               if unexplored else "every candidate is measured")
    else:
        chosen, sigma = search_range(gp, *span, forces, stopping_std)
        how = (f"the maximum of the accumulated variance over {1e3 * span[0]:.1f}-"
               f"{1e3 * span[1]:.1f} mm (dense grid + bounded refinement)")
    # Algorithm 4 tests sigma_bar from the second location on (learning.active).
    met = bool(sigma <= epsilon and len(measured) >= MIN_MEASUREMENTS_TO_STOP)
    summary = NextLocation(next_location_m=chosen, sigma_bar_rad=sigma, epsilon_met=met,
                           epsilon_rad=epsilon, measured_locations_m=measured,
                           force_levels_N=forces.tolist(), stopping_std=stopping_std,
                           mode="candidates" if discrete is not None else "range")
    say(f"measured at {', '.join(f'{1e3 * x:.1f}' for x in measured)} mm; sigma_bar = "
        f"{sigma:.4f} rad ({stopping_std} std) over the unexplored locations (F_z "
        f"0-{forces[-1]:g} N every {step:g} N)")
    say(epsilon_verdict(epsilon, sigma, len(measured)))
    if chosen is not None:
        say(f"next location: {1e3 * chosen:.1f} mm ({how})")
    else:
        say(f"no next location: {how}")
    return summary


def epsilon_verdict(epsilon_rad: float, sigma_bar_rad: float, measured: int) -> str:
    """The console's line on Algorithm 4's stop: met, not met, or within epsilon but with
    fewer locations than the rule's least (``learning.active.MIN_MEASUREMENTS_TO_STOP``)."""
    from drake_clamp.learning.active import MIN_MEASUREMENTS_TO_STOP
    if sigma_bar_rad > epsilon_rad:
        return f"epsilon {epsilon_rad:g} rad not met"
    if measured < MIN_MEASUREMENTS_TO_STOP:
        return (f"epsilon {epsilon_rad:g} rad not met: sigma_bar is within it, but Algorithm 4 "
                f"stops only with at least {MIN_MEASUREMENTS_TO_STOP} locations measured "
                f"({measured} so far)")
    return f"epsilon {epsilon_rad:g} rad met: Algorithm 4 would stop here"


def parse_region(text: str) -> tuple[tuple[float, float], tuple[float, float]]:
    """``x0,x1:y0,y1`` (m, on the panel) -> ((x0, x1), (y0, y1))."""
    try:
        (x0, x1), (y0, y1) = ((float(v) for v in part.split(",")) for part in text.split(":"))
    except ValueError:
        raise OptionError(f"--range: expected x0,x1:y0,y1 in m on the panel, e.g. "
                          f"0.175,0.375:-0.1,0.1 (got {text!r})") from None
    if not all(math.isfinite(v) for v in (x0, x1, y0, y1)) or not (0 < x0 < x1 and y0 < y1):
        raise OptionError(f"--range {text}: needs 0 < x0 < x1 and y0 < y1")
    return (x0, x1), (y0, y1)


def next_panel_location(scenario: Scenario, log_paths, region: str,
                        epsilon_rad: float | None = None,
                        target_N: float | None = None) -> NextLocation:
    """``next-location --range x0,x1:y0,y1``: the continuous search over a panel region
    (``learning.active.search_region``) from six-joint logs (``learn`` on the spatial
    station), the GP over (F_z, x, y) fitted as ``panel-map`` fits it (the plate prior of the
    scenario's nominal station, each log one trial, ``experiments.panel_map.gp_bounds``);
    sigma_bar (predictive) over the region's grid."""
    from drake_clamp.experiments.panel_map import (gp_bounds, nominal_sensitivity,
                                                   plate_prior_mean, thin_poses)
    from drake_clamp.learning.active import MIN_MEASUREMENTS_TO_STOP, search_region
    from drake_clamp.learning.panel_map import PanelGpMap

    xs, ys = parse_region(region)
    epsilon = _positive("--epsilon", scenario.panel_map.epsilon_rad if epsilon_rad is None
                        else epsilon_rad)
    target = _positive("--target", scenario.spatial_clamp.target_normal_force_N
                       if target_N is None else target_N)
    logs, names = _read_logs(log_paths)
    for log, name in zip(logs, names):
        if log.joints != 6:
            raise OptionError(f"--log {name}: a {log.joints}-joint log; --range x0,x1:y0,y1 "
                              "needs six-joint logs (learn on the spatial station)")
    c = scenario.panel_map
    F, XY, theta, trial = [], [], [], []
    for k, log in enumerate(logs):
        keep = log.settled_poses
        f, th = thin_poses(log.column("F_z_N")[keep], log.theta[keep], c.fit_force_step_N)
        F.append(f)
        XY.append(np.tile(log.location_m, (len(f), 1)))
        theta.append(th)
        trial.append(np.full(len(f), k))
    sensitivity = nominal_sensitivity(scenario)
    gp = PanelGpMap.fit(np.concatenate(F), np.vstack(XY), np.vstack(theta),
                        prior_mean=plate_prior_mean(scenario, sensitivity),
                        groups=np.concatenate(trial),
                        min_location_length_scale_m=c.location_length_scale_floor_m,
                        restarts=c.restarts, **gp_bounds(scenario, sensitivity))
    forces = force_levels_N(target, scenario.pose_map.normal_force_increment_N)
    chosen, sigma = search_region(gp, xs, ys, forces, "predictive")
    measured = [log.location_m for log in logs]
    met = bool(sigma <= epsilon and len(measured) >= MIN_MEASUREMENTS_TO_STOP)
    say(f"measured at {', '.join(f'({1e3 * x:.1f}, {1e3 * y:.1f})' for x, y in measured)} mm; "
        f"sigma_bar = {sigma:.5f} rad (predictive std) over the region")
    say(epsilon_verdict(epsilon, sigma, len(measured)))
    say(f"next location: ({1e3 * chosen[0]:.1f}, {1e3 * chosen[1]:.1f}) mm (the maximum of the "
        "accumulated variance over the region: a grid and a bounded refinement)")
    return NextLocation(next_location_m=chosen, sigma_bar_rad=sigma, epsilon_met=met,
                        epsilon_rad=epsilon, measured_locations_m=measured,
                        force_levels_N=forces.tolist(), stopping_std="predictive",
                        mode="region")


# ---- trajectory ----------------------------------------------------------------------------

@dataclass(frozen=True)
class TrajectoryWritten(Result):
    """What ``trajectory`` wrote: the file's ``header`` (``JointTrajectory.summary()``: its
    metadata, ``duration_s``, ``points``, ``max_predicted_std_rad`` and
    ``peak_joint_velocity_rad_per_s``) and the ``trajectory_path``.  The JSON has the
    header's keys beside the path."""

    header: dict
    trajectory_path: str

    def as_dict(self) -> dict:
        return {**self.header, "trajectory_path": self.trajectory_path}


def trajectory(scenario: Scenario, map_path, location_m: float, speed: float, out,
               target_N: float | None = None, rate_hz: float | None = None,
               max_std_rad: float = 0.02) -> TrajectoryWritten:
    """``drake-clamp trajectory``: the joint trajectory at ``location_m`` and ``speed`` into
    ``out`` (``.csv`` or ``.json``, see ``drake_clamp.learning.trajectory``)."""
    from drake_clamp.learning.trajectory import make_trajectory, write_trajectory

    out = _check_out(out, (".csv", ".json"))
    _positive("--location", location_m)
    map_file = PoseMapFile.load(map_path)
    if target_N is None:
        target_N = getattr(scenario, map_file.format.target_section).target_normal_force_N
    rate = 1.0 / scenario.station.arm.command_period_s if rate_hz is None else rate_hz
    tr = make_trajectory(map_file, location_m, speed, target_N, rate, max_std_rad,
                         scenario.replay.sigmoid_steepness)
    write_trajectory(tr, out)
    summary = TrajectoryWritten(tr.summary(), str(out))
    say(f"{tr.speed:g}x at X_w = {1e3 * location_m:.1f} mm to {target_N:g} N: {len(tr.time_s)} "
        f"points at {rate:g} Hz over {tr.duration_s:.2f} s; peak joint velocity "
        f"{', '.join(f'{v:.3f}' for v in tr.peak_joint_velocity_rad_per_s)} rad/s; max predicted "
        f"std {tr.max_predicted_std_rad:.4f} rad")
    limits = np.asarray(scenario.station.arm.joint_velocity_limit_rad_per_s)
    over = [j + 1 for j, v in enumerate(tr.peak_joint_velocity_rad_per_s) if v > limits[j]]
    if over:
        say(f"  warning: joint{'s' if len(over) > 1 else ''} {', '.join(map(str, over))} exceed "
            f"the arm's velocity limit ({', '.join(f'{v:g}' for v in limits)} rad/s); the robot "
            "will clip the command and leave the learned path: choose a lower --speed")
    say(f"wrote {out}")
    return summary


# ---- replay --------------------------------------------------------------------------------

@dataclass(frozen=True)
class RobotReplay(Result):
    """A trajectory replayed on a robot: its ``replay`` summary, the ``robot`` ("lcm") at
    ``lcm_url`` and the streams' watchdog (``streams``: ``late_messages``,
    ``longest_gap_s``, ``stopped_on_stream_loss``, ``ClampStationInterface.stream_report``),
    which the JSON has beside the replay's keys."""

    replay: ReplaySummary
    robot: str
    lcm_url: str
    streams: dict

    def as_dict(self) -> dict:
        return {**self.replay.as_dict(), "robot": self.robot, "lcm_url": self.lcm_url,
                **self.streams}


def replay(scenario: Scenario, trajectory_path, robot: str | None = None,
           lcm_url: str | None = None, record=None) -> tuple[ReplaySummary | RobotReplay, int]:
    """``drake-clamp replay``: plays the trajectory file on the simulated station (or, with
    ``robot="lcm"``, on the arm at ``lcm_url``: ``station.kinova.robot_station``) and judges
    it (``experiments.replay.judge``); status 0 if acceptable, 1 if not.  ``record``: the
    replay's recording (``learning.replay_log``, CSV) is written there, on the station or
    the arm alike (planar station only)."""
    from drake_clamp.station.kinova import robot_station
    from drake_clamp.experiments.replay import replay_limits
    from drake_clamp.experiments.trajectory_replay import replay_recording, replay_trajectory
    from drake_clamp.learning.replay_log import write_replay_log
    from drake_clamp.learning.trajectory import read_trajectory

    if record is not None:
        record = _check_out(record, (".csv",), "--record")
        if scenario.station.kind != "planar":
            raise OptionError(f"--record: records the planar station's replays (this scenario's "
                              f"station.kind is {scenario.station.kind})")
    tr = read_trajectory(trajectory_path)
    signature = tr.metadata.get("signature") or {}
    station = signature.get("station")
    if station is not None and station != _simulated_signature(scenario):
        ours = _simulated_signature(scenario)
        differ = sorted(k for k in set(station) | set(ours) if station.get(k) != ours.get(k))
        say(f"note: the map was learned on another simulated station (differs in "
            f"{', '.join(differ)}); replaying on this one")
    elif station is None:
        say(f"note: the map was learned on {signature.get('robot', 'an unnamed robot')}; "
            "replaying on the simulated station")
    shear, torque = replay_limits(scenario)
    say(f"replaying {trajectory_path} ({tr.speed:g}x, {tr.duration_s:.2f} s, X_w = "
        f"{1e3 * tr.tool_location_m:.1f} mm, {scenario.replay.start_pose} start pose) ...")
    on_robot, make_station = robot_station(scenario.robot, robot, lcm_url)
    if on_robot:
        say(on_robot.pop("line"))
    result = replay_trajectory(scenario, tr, make_station=make_station,
                               log_reference=record is not None)
    s = result.summary
    if record is not None:
        where = f"{on_robot['robot']} at {on_robot['lcm_url']}" if on_robot \
            else "drake-clamp simulated station"
        recording = replay_recording(scenario, tr, result, str(trajectory_path), where)
        write_replay_log(recording, record)
        say(f"  recorded {len(recording)} samples at "
            f"{1 / scenario.station.arm.command_period_s:g} Hz to {record}")
    verdict = "acceptable" if s.acceptable else f"unacceptable ({', '.join(s.failed_on)})"
    say(f"  max |F_x| {s.max_abs_shear_N:.2f} N (limit {shear:g}), max |T_y| "
        f"{s.max_abs_torque_Nm:.3f} N m (limit {torque:g}), F_z "
        f"{100 * s.final_normal_force_fraction:.0f}% of {tr.target_N:g} N -> {verdict}")
    summary = RobotReplay(s, on_robot["robot"], on_robot["lcm_url"], result.trace.station.stream_report(
        result.trace.context)) if on_robot else s
    return summary, 0 if s.acceptable else 1


# ---- import-bag ----------------------------------------------------------------------------

def _three(option: str, text: str | None, default) -> tuple[float, float, float]:
    if text is None:
        return tuple(default)
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise OptionError(f"{option}: expected three numbers X,Y,Z (got {text!r})")
    return values


def settle_rule(scenario: Scenario, window_s: float | None = None, still_rad: float | None = None,
                noise_multiple: float | None = None):
    """The settled-step rule (``learning.bag_import.SettleRule``): the sensor's noise std from
    ``station.sensor.resolution`` (a channel given as 0, a noise-free simulated sensor, gets
    1/1000 of the Mini45's), the window, joint tolerance and multiple as given or their
    defaults (see ``learning.bag_import``)."""
    from drake_clamp.learning import bag_import as b

    floor = (1e-3 / 16, 1e-3 / 16, 1e-3 / 752)
    noise = tuple(max(float(r), f) for r, f in zip(scenario.station.sensor.resolution, floor))
    return b.SettleRule(
        noise,
        _positive("--window", b.WINDOW_S if window_s is None else window_s),
        _positive("--still-rad", b.STILL_RAD if still_rad is None else still_rad),
        _positive("--noise-multiple", b.NOISE_MULTIPLE if noise_multiple is None else noise_multiple))


@dataclass(frozen=True)
class BagImport(Result):
    """What ``import-bag`` read and wrote: the bag's ``settled_steps`` and the
    ``accepted_steps`` among them, the streams' ``duration_s`` (s), the three ``joints`` and
    the two ``topics`` (joint, wrench), the log's ``log_path``, ``location_m`` (m, X_w) and
    ``log_duration_s`` (s); the ``settle_rule`` and the ``sensor_frame`` (as the log's
    metadata has them)."""

    settled_steps: int
    accepted_steps: int
    duration_s: float
    joints: list[str]
    topics: list[str]
    log_path: str
    location_m: float
    log_duration_s: float
    settle_rule: dict
    sensor_frame: dict


def import_bag(scenario: Scenario, bag, joint_topic: str, joints: str, wrench_topic: str, out,
               location_m: float | None = None, sensor_rpy_deg: str | None = None,
               sensor_offset_m: str | None = None, window_s: float | None = None,
               still_rad: float | None = None, noise_multiple: float | None = None,
               robot: str | None = None, sensor: str | None = None,
               json_path=None) -> BagImport:
    """``drake-clamp import-bag``: the interaction log (``out``, CSV) of the settled steps of
    a ROS 2 bag's joint and wrench streams (``learning.bag_import``), accepted by the
    heuristic's thresholds; ``fit`` reads it as any log."""
    from drake_clamp.learning import bag_import as b
    from drake_clamp.learning.interaction_log import write_log

    out = _check_out(out, (".csv",))
    if json_path is not None and Path(json_path).resolve() == out.with_suffix(".json").resolve():
        raise OptionError(f"--json '{json_path}': is the log's sidecar (its metadata); give "
                          "the summary another name")
    names = [n.strip() for n in joints.split(",")]
    if len(names) != 3 or not all(names) or len(set(names)) != 3:
        raise OptionError(f"--joints: name three different joints, comma-separated, MICO "
                          f"joints 2, 3 and 5 in that order (got {joints!r})")
    location = _positive("--location", scenario.station.tool_location_m if location_m is None
                         else location_m)
    frame = b.SensorFrame(_three("--sensor-rpy", sensor_rpy_deg, (0.0, 0.0, 0.0)),
                          _three("--sensor-offset", sensor_offset_m, (0.0, 0.0, 0.0)))
    rule = settle_rule(scenario, window_s, still_rad, noise_multiple)
    h = scenario.heuristic
    streams = b.read_bag(bag, joint_topic, names, wrench_topic, frame)
    steps = b.find_settled_steps(*streams.on_wrench_times(), rule)
    if not len(steps):
        raise b.BagError(
            f"bag '{bag}': no settled step in {streams.duration_s:.1f} s (joints still within "
            f"{rule.still_rad:g} rad and the wrench std within {rule.noise_multiple:g} times the "
            f"sensor noise, over {rule.window_s:g} s); try a shorter --window or a larger "
            "--still-rad or --noise-multiple")
    sensor_name = sensor or f"{wrench_topic} ({streams.frame_id or 'no frame_id'})"
    metadata = {"robot": robot or "ROS 2 robot", "sensor": sensor_name, "X_w": location,
                "joint_names": ",".join(names), "source": "import-bag",
                "bag": str(bag), "topics": {"joint": joint_topic, "wrench": wrench_topic},
                "sensor_frame": {"rpy_deg": list(frame.rpy_deg), "offset_m": list(frame.offset_m)},
                "settle_rule": rule.to_json(),
                "thresholds": {"shear_threshold_N": h.shear_threshold_N,
                               "torque_threshold_Nm": h.torque_threshold_Nm}}
    log = b.steps_to_log(steps, location, h.shear_threshold_N, h.torque_threshold_Nm, metadata)
    write_log(log, out)
    accepted = int(log.accepted.sum())
    summary = BagImport(settled_steps=len(log), accepted_steps=accepted,
                        duration_s=streams.duration_s, joints=names,
                        topics=[joint_topic, wrench_topic], log_path=str(out),
                        location_m=location, log_duration_s=log.duration_s,
                        settle_rule=rule.to_json(), sensor_frame=metadata["sensor_frame"])
    say(f"read {bag}: {joint_topic} ({', '.join(names)}) and {wrench_topic} over "
        f"{streams.duration_s:.1f} s" + ("" if frame.is_identity
                                         else f"; sensor frame {frame.describe()}"))
    say(f"  {len(log)} settled steps ({rule.window_s:g} s windows: joints within "
        f"{rule.still_rad:g} rad, wrench std within {rule.noise_multiple:g}x the sensor noise), "
        f"{accepted} accepted (|F_x| <= {h.shear_threshold_N:g} N, |T_y| <= "
        f"{h.torque_threshold_Nm:g} N m); F_z {log.wrench[:, 0].min():.2f} to "
        f"{log.wrench[:, 0].max():.2f} N at X_w = {1e3 * location:.1f} mm")
    say(f"wrote {out}")
    return summary


# ---- sim-driver ----------------------------------------------------------------------------

def sim_driver(scenario: Scenario, lcm_url: str | None, duration_s: float | None) -> dict:
    """``drake-clamp sim-driver``: the simulated station behind the Kinova LCM protocol
    (``station.kinova.sim_driver``) at ``lcm_url`` (default ``robot.lcm_url``), in real time, for
    ``duration_s`` (None: until Ctrl-C)."""
    from pydrake.lcm import DrakeLcm

    from drake_clamp.station.kinova.sim_driver import run_sim_driver

    if duration_s is not None:
        _positive("--duration", duration_s)
    url = lcm_url or scenario.robot.lcm_url
    r = scenario.robot
    say(f"sim-driver at {url}: status on {r.status_channel} and F/T on {r.ft_channel} at "
        f"{1 / scenario.station.arm.command_period_s:g} Hz, commands from {r.command_channel}"
        f"{'' if duration_s is None else f' for {duration_s:g} s'} (Ctrl-C stops)")
    summary = {**run_sim_driver(scenario, DrakeLcm(url), duration_s, progress=say), "lcm_url": url}
    say(f"sim-driver: ran {summary['duration_s']:.1f} s at a real-time rate of "
        f"{summary['realtime_rate']:.2f}")
    return summary
