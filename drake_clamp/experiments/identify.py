"""Identifying the twin: station parameters no datasheet gives, fitted to measurements
(``drake-clamp identify``).

A *problem file* (YAML, ``diagrams/identify/thesis_targets.yaml``) declares, before any fit:

* ``parameters`` (1 to ``MAX_PARAMETERS``): each a scenario field (a ``--set`` path) with a
  plausible ``range`` and the ``reason`` for it; a list field takes ``scale`` (its elements
  are ``value * scale``), and ``log: true`` searches the range on a log scale.  A candidate
  is nothing but scenario overrides (``Parameter.overrides``).
* ``targets``: published figures, each with its ``source``, ``value``, ``tolerance``, its
  ``role`` (``fit`` or ``validation``) and the run that measures it (``run``: a heuristic or
  stiffness-based interaction at ``increment_N``, one seeded trial of Table 4.2's cell;
  ``figure``: one of ``FIGURES``);
* ``logs``: recordings, each with its ``role`` and ``kind``: ``interaction`` (the default)
  an interaction log (``learning.interaction_log``, what ``fit`` reads; a ROS 2 bag through
  ``import-bag``), re-simulated with its own commanded joint angles (``resimulate_log``);
  ``replay`` a replay recording (``learning.replay_log``, ``drake-clamp replay --record``)
  with the ``trajectory`` file that was replayed (relative to the problem file, as ``path``),
  re-simulated by replaying that file on the candidate's station with the recording's replay
  settings (``resimulate_replay``).  Either is compared row by row on [F_z, F_x, T_y].

Only the ``fit`` entries enter the misfit; there must be at least as many ``validation``
targets as ``fit`` targets, and as many validation logs as fit logs.  The misfit is a
chi-square: the sum over fit targets of ((simulated - value) / tolerance)^2, plus, per fit
log, the sum over its rows and channels of ((simulated - measured) / sigma)^2 with sigma the
sensor's resolution (its noise std) times sqrt(2) (the recording's noise and the
re-simulation's), each channel's mean residual removed first: the sensor is tared on its
own noisy reading, so each run carries a constant error per channel, which no station
parameter should absorb.  Experiments write nothing: ``commands.identify`` runs the study and writes
the report.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from drake_clamp.errors import UserError
from drake_clamp.experiments.campaign import LOCAL, Backend, run_tasks
from drake_clamp.experiments.chapter4 import heuristic_force_gain_N_per_m, trial
from drake_clamp.experiments.runner import run_station
from drake_clamp.experiments.trajectory_replay import replay_trajectory, replayed_as_recorded
from drake_clamp.learning.interaction_log import InteractionLog, read_log
from drake_clamp.learning.replay_log import ReplayRecording, read_replay_log
from drake_clamp.learning.trajectory import JointTrajectory, read_trajectory
from drake_clamp.scenario import Scenario, ScenarioError, with_overrides
from drake_clamp.scenario.fields import field_type

MAX_PARAMETERS = 5
ROLES = ("fit", "validation")
RUNS = ("heuristic", "stiffness")  # a target's run: one trial of Table 4.2's cell
FIGURES = ("iterations", "correction_share_percent", "normal_force_increment_N")
LOG_TOLERANCE = 2.0  # a log's RMS residual (in noise stds) that a twin meets


class IdentifyError(UserError):
    """A problem file that cannot be used: one line naming the file, the entry's field and
    why."""

    def __init__(self, path, where: str, reason: str):
        super().__init__(f"{path}: {where}: {reason}")


@dataclass(frozen=True)
class Parameter:
    """A free parameter: ``field`` (a scenario field, dotted) set to ``value`` (or, for a
    list field, ``value * scale``) within ``low`` .. ``high``, on a log scale if ``log``."""

    name: str
    field: str
    low: float
    high: float
    reason: str
    scale: tuple[float, ...] | None = None
    log: bool = False

    def overrides(self, value: float) -> dict:
        """The scenario overrides that set this parameter to ``value``."""
        if self.scale is None:
            return {self.field: float(value)}
        return {self.field: [float(value) * s for s in self.scale]}

    def value_in(self, scenario: Scenario) -> float:
        """This parameter's value in ``scenario`` (a list field: its first element over
        ``scale[0]``)."""
        value = scenario
        for part in self.field.split("."):
            value = getattr(value, part)
        return float(value[0]) / self.scale[0] if self.scale is not None else float(value)

    def from_unit(self, u: float) -> float:
        """The value at ``u`` in [0, 1] across the range (log or linear)."""
        if self.log:
            return float(math.exp(math.log(self.low) + u * (math.log(self.high) - math.log(self.low))))
        return float(self.low + u * (self.high - self.low))

    def as_dict(self) -> dict:
        return {"field": self.field, "range": [self.low, self.high], "reason": self.reason,
                "scale": None if self.scale is None else list(self.scale), "log": self.log}


@dataclass(frozen=True)
class Target:
    """A published figure: ``value`` +- ``tolerance`` from ``source``, measured by one
    ``run`` (``RUNS``) at ``increment_N`` (N of dF_z per forward step): its ``figure``."""

    name: str
    source: str
    role: str
    value: float
    tolerance: float
    run: str
    increment_N: float
    figure: str

    @property
    def run_key(self) -> tuple[str, float]:
        return (self.run, self.increment_N)


LOG_KINDS = ("interaction", "replay")


@dataclass(frozen=True)
class Recording:
    """A recorded log and its role; ``name`` its file's stem; ``kind`` one of
    ``LOG_KINDS``: ``log`` an ``InteractionLog``, or a ``ReplayRecording`` of the
    ``trajectory`` (read from ``trajectory_path``)."""

    name: str
    path: str
    role: str
    log: InteractionLog | ReplayRecording = field(repr=False)
    kind: str = "interaction"
    trajectory: JointTrajectory | None = field(default=None, repr=False)
    trajectory_path: str | None = None


@dataclass(frozen=True)
class Problem:
    """A problem file's declarations (see the module)."""

    path: str
    parameters: tuple[Parameter, ...]
    targets: tuple[Target, ...]
    recordings: tuple[Recording, ...]

    @property
    def runs(self) -> list[tuple[str, float]]:
        """The distinct runs the targets need, in order of first use."""
        return list(dict.fromkeys(t.run_key for t in self.targets))


def _need(path, where: str, entry: dict, key: str, kind, check=None, why: str = ""):
    if key not in entry:
        raise IdentifyError(path, f"{where}.{key}", "missing")
    value = entry[key]
    if kind is float and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    if not isinstance(value, kind) or isinstance(value, bool) and kind is not bool:
        raise IdentifyError(path, f"{where}.{key}", f"must be {kind.__name__} (got {value!r})")
    if kind is float and not math.isfinite(value):
        raise IdentifyError(path, f"{where}.{key}", f"must be finite (got {value!r})")
    if check is not None and not check(value):
        raise IdentifyError(path, f"{where}.{key}", f"{why} (got {value!r})")
    return value


def _known_keys(path, where: str, entry, known: tuple[str, ...]) -> None:
    if not isinstance(entry, dict):
        raise IdentifyError(path, where, f"must be a mapping (got {entry!r})")
    unknown = [k for k in entry if k not in known]
    if unknown:
        raise IdentifyError(path, f"{where}.{unknown[0]}", f"unknown; known: {', '.join(known)}")


def _parameter(path, where: str, entry, base: Scenario) -> Parameter:
    _known_keys(path, where, entry, ("name", "field", "range", "reason", "scale", "log"))
    name = _need(path, where, entry, "name", str, bool, "must not be empty")
    name_field = _need(path, where, entry, "field", str)
    try:
        kind = field_type(name_field, Scenario)
    except ScenarioError as error:
        raise IdentifyError(path, f"{where}.field", str(error)) from None
    rng = _need(path, where, entry, "range", list, lambda r: len(r) == 2, "must be [low, high]")
    if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in rng) \
            or not rng[0] < rng[1]:
        raise IdentifyError(path, f"{where}.range", f"must be two numbers, low < high (got {rng})")
    reason = _need(path, where, entry, "reason", str, lambda s: s.strip(), "must say why")
    is_list = getattr(kind, "__origin__", None) is list
    scale = entry.get("scale")
    if is_list != (scale is not None):
        raise IdentifyError(path, f"{where}.scale", f"{name_field} is a list: give its "
                            "elements' scale" if is_list else f"{name_field} is not a list")
    if scale is not None:
        if not (isinstance(scale, list) and all(isinstance(s, (int, float)) and s > 0
                                                for s in scale)):
            raise IdentifyError(path, f"{where}.scale", f"must be positive numbers (got {scale})")
        scale = tuple(float(s) for s in scale)
    log = entry.get("log", False)
    if not isinstance(log, bool) or log and rng[0] <= 0:
        raise IdentifyError(path, f"{where}.log", "must be true or false, and true needs a "
                            f"positive range (got {log!r}, range {rng})")
    p = Parameter(name, name_field, float(rng[0]), float(rng[1]), reason, scale, log)
    for end in (p.low, p.high):
        try:
            with_overrides(base, p.overrides(end), where=f"{where} at {end:g}, with")
        except ScenarioError as error:
            raise IdentifyError(path, f"{where}.range", str(error)) from None
    try:
        default = p.value_in(base)
    except (TypeError, IndexError):
        raise IdentifyError(path, f"{where}.scale", f"does not fit {name_field}") from None
    if scale is not None and not np.allclose(p.overrides(default)[name_field],
                                             _get(base, name_field), rtol=1e-9):
        raise IdentifyError(path, f"{where}.scale", f"the scenario's {name_field} is not "
                            f"{default:g} x {list(scale)}")
    if not p.low <= default <= p.high:
        raise IdentifyError(path, f"{where}.range", f"must hold the scenario's own value "
                            f"{default:g} (the default the identification starts from)")
    return p


def _get(scenario, name: str):
    value = scenario
    for part in name.split("."):
        value = getattr(value, part)
    return value


def _target(path, where: str, entry) -> Target:
    _known_keys(path, where, entry, ("name", "source", "role", "value", "tolerance", "run",
                                     "increment_N", "figure"))
    return Target(
        name=_need(path, where, entry, "name", str, bool, "must not be empty"),
        source=_need(path, where, entry, "source", str, lambda s: s.strip(),
                     "must name the section, table or figure"),
        role=_need(path, where, entry, "role", str, lambda r: r in ROLES, f"one of {', '.join(ROLES)}"),
        value=_need(path, where, entry, "value", float),
        tolerance=_need(path, where, entry, "tolerance", float, lambda v: v > 0, "must be > 0"),
        run=_need(path, where, entry, "run", str, lambda r: r in RUNS, f"one of {', '.join(RUNS)}"),
        increment_N=_need(path, where, entry, "increment_N", float, lambda v: v > 0, "must be > 0"),
        figure=_need(path, where, entry, "figure", str, lambda f: f in FIGURES,
                     f"one of {', '.join(FIGURES)}"))


def _replay_recording(path, where: str, entry, file: str, role: str) -> Recording:
    """A ``kind: replay`` entry: its recording and trajectory file, checked to belong
    together (X_w, speed, duration)."""
    if "trajectory" not in entry:
        raise IdentifyError(path, f"{where}.trajectory", "missing: a replay recording is "
                            "re-simulated by replaying its trajectory file")
    traj = _need(path, where, entry, "trajectory", str, bool, "must not be empty")
    log_path, traj_path = Path(path).parent / file, Path(path).parent / traj
    for key, p in (("path", log_path), ("trajectory", traj_path)):
        if not p.is_file():
            raise IdentifyError(path, f"{where}.{key}", f"{p} not found")
    try:
        log = read_replay_log(log_path)
    except UserError as error:
        raise IdentifyError(path, f"{where}.path", str(error)) from None
    try:
        trajectory = read_trajectory(traj_path)
    except UserError as error:
        raise IdentifyError(path, f"{where}.trajectory", str(error)) from None
    for name, ours, theirs in (("X_w", log.tool_location_m, trajectory.tool_location_m),
                               ("speed", float(log.metadata["speed"]), trajectory.speed),
                               ("duration_s", float(log.metadata["duration_s"]),
                                trajectory.duration_s)):
        if not math.isclose(ours, theirs, rel_tol=1e-9, abs_tol=1e-9):
            raise IdentifyError(path, f"{where}.trajectory", f"{traj_path} is not the "
                                f"trajectory {log_path} replayed ({name} {theirs:g}, the "
                                f"recording's {ours:g})")
    try:
        replayed_as_recorded(Scenario(), log)
    except ScenarioError as error:
        raise IdentifyError(path, f"{where}.path", f"{log_path}: {error}") from None
    return Recording(Path(file).stem, str(log_path), role, log, "replay", trajectory,
                     str(traj_path))


def _recording(path, where: str, entry) -> Recording:
    _known_keys(path, where, entry, ("path", "role", "kind", "trajectory"))
    file = _need(path, where, entry, "path", str, bool, "must not be empty")
    role = _need(path, where, entry, "role", str, lambda r: r in ROLES, f"one of {', '.join(ROLES)}")
    kind = entry.get("kind", "interaction")
    if kind not in LOG_KINDS:
        raise IdentifyError(path, f"{where}.kind", f"one of {', '.join(LOG_KINDS)} (got {kind!r})")
    if kind == "replay":
        return _replay_recording(path, where, entry, file, role)
    if "trajectory" in entry:
        raise IdentifyError(path, f"{where}.trajectory", "only a kind: replay entry has one")
    log_path = Path(path).parent / file
    if not log_path.is_file():
        raise IdentifyError(path, f"{where}.path", f"{log_path} not found")
    log = read_log(log_path)
    if not np.all(np.isfinite(log.theta_cmd)):
        raise IdentifyError(path, f"{where}.path", f"{log_path} has no commanded angles "
                            "(theta_cmd_*_rad) in every row: a re-simulation replays them")
    return Recording(Path(file).stem, str(log_path), role, log)


def _split(path, section: str, roles: list[str]) -> None:
    fit, validation = roles.count("fit"), roles.count("validation")
    if validation < fit:
        raise IdentifyError(path, f"{section}[].role", f"{fit} fit against {validation} "
                            "validation: at least as many validation as fit entries")


def load_problem(path: str | Path, base: Scenario) -> Problem:
    """The problem file at ``path`` checked against ``base`` (the scenario the candidates
    override): an ``IdentifyError`` naming the entry's field and the reason."""
    path = Path(path)
    if not path.is_file():
        raise IdentifyError(path, "file", "not found")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as error:
        raise IdentifyError(path, "file", f"not YAML ({str(error).splitlines()[0]})") from None
    _known_keys(path, "file", data, ("parameters", "targets", "logs"))
    entries = data.get("parameters")
    if not isinstance(entries, list) or not 1 <= len(entries) <= MAX_PARAMETERS:
        raise IdentifyError(path, "parameters", f"must list 1 to {MAX_PARAMETERS} parameters")
    parameters = tuple(_parameter(path, f"parameters[{i}]", e, base) for i, e in enumerate(entries))
    targets = tuple(_target(path, f"targets[{i}]", e)
                    for i, e in enumerate(data.get("targets") or []))
    recordings = tuple(_recording(path, f"logs[{i}]", e)
                       for i, e in enumerate(data.get("logs") or []))
    for section, names in (("parameters", [p.name for p in parameters]),
                           ("targets", [t.name for t in targets]),
                           ("logs", [r.name for r in recordings])):
        twice = sorted({n for n in names if names.count(n) > 1})
        if twice:
            raise IdentifyError(path, f"{section}[].name", f"{twice[0]!r} given twice")
    if not any(e.role == "fit" for e in (*targets, *recordings)):
        raise IdentifyError(path, "targets", "no fit target or log: nothing to fit")
    _split(path, "targets", [t.role for t in targets])
    _split(path, "logs", [r.role for r in recordings])
    return Problem(str(path), parameters, targets, recordings)


# ---- one candidate's simulations ---------------------------------------------------------

def candidate_scenario(base: Scenario, parameters, values) -> Scenario:
    """``base`` with each parameter at its value (``values``: {name: value})."""
    overrides = {}
    for p in parameters:
        overrides.update(p.overrides(values[p.name]))
    return with_overrides(base, overrides, where="the candidate")


def resimulate_log(scenario: Scenario, log: InteractionLog) -> np.ndarray:
    """The log's rows on ``scenario``'s station, commanded as recorded: (n, 3) simulated
    [F_z, F_x, T_y] (N, N, N m, tool frame) at each row's time.

    The station starts seated at the log's X_w; row i's commanded angles (rad) are held
    from row i-1's time (the step machine decides and commands in one update, row 0's from
    the start) until row i's, when the wrench is read; no controller, no safety limits (a
    saturated reading still stops the run)."""
    from pydrake.systems.primitives import TrajectorySource
    from pydrake.trajectories import PiecewisePolynomial

    station = with_overrides(scenario, {"station.tool_location_m": log.tool_location_m},
                             where="the log's X_w").station
    t, q = log.time_s, log.theta_cmd
    end = float(t[-1]) + station.arm.command_period_s
    breaks = np.concatenate([[0.0], t[:-1], [end]])
    keep = np.concatenate([[True], np.diff(breaks) > 0])  # rows recorded at the same time
    samples = np.vstack([q, q[-1:]])[keep].T
    hold = PiecewisePolynomial.ZeroOrderHold(breaks[keep], samples)

    def add_commander(builder, st):
        source = builder.AddNamedSystem("log_commands", TrajectorySource(hold))
        builder.Connect(source.get_output_port(), st.diagram.GetInputPort("joint_position_command"))

    return _wrench_at(run_station(station, add_commander, end, check_period_s=1.0), t)


def _wrench_at(trace, t) -> np.ndarray:
    """(n, 3) the trace's measured wrench at times ``t`` (s; its first sample at or after
    each); NaN past a run that stopped early (on saturation or the safety stop)."""
    index = np.clip(np.searchsorted(trace.time_s, t - 1e-9), 0, len(trace.time_s) - 1)
    simulated = trace["wrench_measured"][index]
    if len(trace.time_s) and trace.time_s[-1] < t[-1] - 1e-6:  # stopped early
        simulated[trace.time_s[index] < t - 1e-6] = np.nan
    return simulated


def resimulate_replay(scenario: Scenario, recording: ReplayRecording,
                      trajectory: JointTrajectory) -> np.ndarray:
    """The replay recording's samples on ``scenario``'s station: (n, 3) simulated
    [F_z, F_x, T_y] (N, N, N m, tool frame) at each of the recording's times, the
    ``trajectory`` replayed as ``drake-clamp replay`` plays it (``replay_trajectory``: its
    X_w, start pose and tracking law) with the recording's replay settings
    (``replayed_as_recorded``); NaN past a run that stopped early."""
    result = replay_trajectory(replayed_as_recorded(scenario, recording), trajectory)
    return _wrench_at(result.trace, recording.time_s)


def log_sigma(scenario: Scenario) -> np.ndarray:
    """Per channel [F_z, F_x, T_y], the residual's std of a perfect twin: the sensor's noise
    std (its resolution) times sqrt(2), for the recording's noise and the re-simulation's."""
    return np.sqrt(2.0) * np.maximum(np.asarray(scenario.station.sensor.resolution, float), 1e-9)


def run_case(scenario: Scenario, case: tuple, gain_N_per_m: float | None = None):
    """One simulation of a candidate: ``("log", log)`` re-simulates an interaction log
    (``resimulate_log``), ``("replay", recording, trajectory)`` a replay recording
    (``resimulate_replay``); ``(run, increment_N)`` one seeded trial (seed 0) of Table 4.2's
    cell: the heuristic at dz = increment / gain, Algorithm 3 at dF_z = increment.  The
    gain is the candidate's own pilot (``pilot_gain``: a lab sets its dz on its own arm, and
    Table 4.2's cells are the dF_z the hardware gave, so a twin runs the cell at the dz that
    gives that dF_z on it), or ``gain_N_per_m`` where given.  Returns the simulated rows, or
    the trial's figures ({figure: value, "succeeded": bool})."""
    if case[0] == "log":
        return resimulate_log(scenario, case[1])
    if case[0] == "replay":
        return resimulate_replay(scenario, case[1], case[2])
    run, increment = case
    if run == "heuristic" and gain_N_per_m is None:
        gain_N_per_m = _own_pilot_gain(scenario)
    result = trial(scenario, run, increment / gain_N_per_m if run == "heuristic" else increment, 0)
    return {"iterations": float(result.iterations),
            "correction_share_percent": float(result.correction_share_percent),
            "normal_force_increment_N": float(result.normal_force_increment_N),
            "succeeded": bool(result.succeeded), "failure_reason": result.failure_reason}


def pilot_gain(scenario: Scenario) -> float:
    """The station's heuristic dF_z per metre of dz (one chapter-3 run)."""
    return heuristic_force_gain_N_per_m(scenario)


_last_pilot: list = [None, None]  # (the scenario's repr, its gain): a candidate's two cells share it


def _own_pilot_gain(scenario: Scenario) -> float:
    key = repr(scenario)
    if _last_pilot[0] != key:
        _last_pilot[:] = [key, pilot_gain(scenario)]
    return _last_pilot[1]


@dataclass
class Evaluation:
    """A candidate's figures: ``targets`` {name: simulated value or None (its run failed)},
    ``logs`` {name: RMS residual in noise stds}, ``log_chi2`` {name: chi-square},
    ``misfit`` (the fit entries' chi-square; inf if a fit run failed) and ``failures``."""

    targets: dict
    logs: dict
    log_chi2: dict
    misfit: float
    failures: list

    def as_dict(self) -> dict:
        return {"targets": self.targets, "logs": self.logs, "log_chi2": self.log_chi2,
                "misfit": self.misfit if math.isfinite(self.misfit) else None,
                "failures": self.failures}


def cases(problem: Problem) -> list[tuple]:
    """Every simulation one candidate needs: the targets' runs, then each log."""
    return [*problem.runs, *[("replay", r.log, r.trajectory) if r.kind == "replay"
                             else ("log", r.log) for r in problem.recordings]]


def evaluate_many(problem: Problem, base: Scenario, candidates: list[dict], gain: float,
                  backend: Backend = LOCAL, description: str = "candidates",
                  show_progress: bool = True) -> list[Evaluation]:
    """Each candidate ({name: value}) evaluated; every simulation of every candidate is one
    task on ``backend``."""
    each = cases(problem)
    scenarios = [candidate_scenario(base, problem.parameters, c) for c in candidates]
    results = run_tasks(run_case, [(s, case, gain) for s in scenarios for case in each],
                        backend, f"{description} ({len(candidates)} x {len(each)} runs)",
                        show_progress=show_progress)
    return [_figures(problem, base, results[k * len(each):(k + 1) * len(each)])
            for k in range(len(candidates))]


def _figures(problem: Problem, base: Scenario, results: list) -> Evaluation:
    by_run = dict(zip(problem.runs, results[:len(problem.runs)]))
    targets, failures, misfit = {}, [], 0.0
    for t in problem.targets:
        figures = by_run[t.run_key]
        ok = figures["succeeded"]
        targets[t.name] = figures[t.figure] if ok else None
        if not ok:
            failures.append(f"{t.run} at {t.increment_N:g} N: {figures['failure_reason']}")
        if t.role == "fit":
            misfit += ((figures[t.figure] - t.value) / t.tolerance) ** 2 if ok else math.inf
    sigma = log_sigma(base)
    logs, chi2 = {}, {}
    for r, simulated in zip(problem.recordings, results[len(problem.runs):]):
        z = (simulated - r.log.wrench) / sigma
        z = z - z.mean(axis=0)  # each channel's constant: the two runs' tare errors
        c = float(np.sum(z ** 2)) if np.all(np.isfinite(z)) else math.inf
        chi2[r.name] = c
        dof = z.size - z.shape[1]
        logs[r.name] = math.sqrt(c / dof) if math.isfinite(c) and dof > 0 else None
        if not math.isfinite(c):
            failures.append(f"log {r.name}: the re-simulation stopped on a saturated reading")
        if r.role == "fit":
            misfit += c
    return Evaluation(targets, logs, chi2, misfit, sorted(set(failures)))


# ---- what the study reports ----------------------------------------------------------------

def chi2_threshold(free: int) -> float:
    """Delta chi-square of a 68.3% joint region for ``free`` parameters."""
    from scipy.stats import chi2
    return float(chi2.ppf(0.6827, free))


def uncertainties(parameters, trials: list[tuple[dict, float]]) -> dict:
    """Per parameter, the largest distance from the best trial's value among the trials
    whose misfit is within ``chi2_threshold`` of the best (None when the best is alone
    there: the trials do not resolve it), and how many trials that region holds."""
    finite = [(v, m) for v, m in trials if math.isfinite(m)]
    best_values, best = min(finite, key=lambda vm: vm[1])
    inside = [v for v, m in finite if m <= best + chi2_threshold(len(parameters))]
    out = {}
    for p in parameters:
        spread = max(abs(v[p.name] - best_values[p.name]) for v in inside)
        out[p.name] = spread if len(inside) > 1 and spread > 0 else None
    return {"uncertainty": out, "trials_in_region": len(inside)}


def morris_screen(problem: Problem, base: Scenario, gain: float, trajectories: int,
                  backend: Backend = LOCAL, seed: int = 0) -> dict:
    """Morris elementary effects (SALib) over the parameters' ranges (in each range's own
    scale, log or linear): per target and log, each parameter's ``mu_star`` (in the
    target's units; a log's RMS residual) and ``sigma``; ``evaluations`` used.  Candidates
    whose run failed are dropped with their trajectory."""
    from SALib.analyze import morris as analyze
    from SALib.sample import morris as sample

    names = [p.name for p in problem.parameters]
    spec = {"num_vars": len(names), "names": names, "bounds": [[0.0, 1.0]] * len(names)}
    unit = sample.sample(spec, trajectories, num_levels=4, seed=seed)
    candidates = [{p.name: p.from_unit(u[i]) for i, p in enumerate(problem.parameters)}
                  for u in unit]
    evaluations = evaluate_many(problem, base, candidates, gain, backend, "Morris screen")
    step = len(names) + 1
    outputs = {**{t.name: [e.targets[t.name] for e in evaluations] for t in problem.targets},
               **{r.name: [e.logs[r.name] for e in evaluations] for r in problem.recordings}}
    screen = {}
    for output, values in outputs.items():
        good = [k for k in range(trajectories)
                if all(values[j] is not None for j in range(k * step, (k + 1) * step))]
        if not good:
            screen[output] = None
            continue
        rows = [j for k in good for j in range(k * step, (k + 1) * step)]
        result = analyze.analyze(spec, unit[rows], np.array([values[j] for j in rows], float),
                                 num_levels=4, print_to_console=False)
        screen[output] = {name: {"mu_star": float(result["mu_star"][i]),
                                 "sigma": float(result["sigma"][i])}
                          for i, name in enumerate(names)}
    return {"trajectories": trajectories, "evaluations": len(candidates), "by_output": screen}


# ---- the study: Optuna over the candidates, kept in SQLite ---------------------------------

STUDY_NAME = "identify"
PROFILE_STEP = 0.05  # a profile point's distance from the best, as a fraction of the range


def _fingerprint(problem: Problem) -> dict:
    """What a study was made for: resuming it on another problem is refused."""
    return {"parameters": {p.name: p.as_dict() for p in problem.parameters},
            "targets": [t.name for t in problem.targets],
            "logs": [r.name if r.kind == "interaction" else f"{r.name} ({r.kind})"
                     for r in problem.recordings],
            "heuristic_dz": "each candidate's own pilot"}


def open_study(problem: Problem, storage_path: Path, seed: int = 0):
    """The study kept at ``storage_path`` (SQLite; made, or resumed if it exists): TPE,
    seeded.  A trial an interruption left running is failed and queued again.  Refuses (an
    ``IdentifyError``) a file that holds a study of another problem."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(
        study_name=STUDY_NAME, storage=f"sqlite:///{Path(storage_path).absolute()}",
        load_if_exists=True, direction="minimize",
        sampler=optuna.samplers.TPESampler(seed=seed, n_startup_trials=5, multivariate=True))
    mine = _fingerprint(problem)
    if "problem" not in study.user_attrs:
        study.set_user_attr("problem", mine)
    elif study.user_attrs["problem"] != mine:
        raise IdentifyError(storage_path, "study", "holds a study of another problem (its "
                            "parameters, ranges, targets or logs differ): use another --out")
    for t in study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.RUNNING,)):
        study.tell(t.number, state=optuna.trial.TrialState.FAIL)
        study.enqueue_trial(t.params, skip_if_exists=False)
    return study


def _distributions(problem: Problem) -> dict:
    import optuna
    return {p.name: optuna.distributions.FloatDistribution(p.low, p.high, log=p.log)
            for p in problem.parameters}


def _record(study, values: dict, evaluation: Evaluation, kind: str, asked=None) -> None:
    """Tells the study one evaluated candidate (``asked``: the trial the optimizer asked
    for; else it is added as a new trial), its evaluation and ``kind`` as user
    attributes; a candidate whose fit run failed is a failed trial."""
    import optuna

    complete = math.isfinite(evaluation.misfit)
    state = optuna.trial.TrialState.COMPLETE if complete else optuna.trial.TrialState.FAIL
    attrs = {"evaluation": evaluation.as_dict(), "kind": kind}
    if asked is None:
        study.add_trial(optuna.trial.create_trial(
            params=values, distributions=_distributions_of(study),
            value=evaluation.misfit if complete else None, state=state, user_attrs=attrs))
        return
    for key, item in attrs.items():
        asked.set_user_attr(key, item)
    study.tell(asked, evaluation.misfit if complete else None, state=state)


def _distributions_of(study) -> dict:
    import optuna
    attrs = study.user_attrs["problem"]["parameters"]
    return {name: optuna.distributions.FloatDistribution(*a["range"], log=a["log"])
            for name, a in attrs.items()}


def evaluated(study, kind: str | None = None) -> list:
    """The study's finished trials (complete or failed, with an evaluation), of ``kind``
    (``default``, ``search``, ``profile``, ``vertex``) or all."""
    import optuna
    states = (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.FAIL)
    return [t for t in study.get_trials(deepcopy=False, states=states)
            if "evaluation" in t.user_attrs and (kind is None or t.user_attrs["kind"] == kind)]


def search(problem: Problem, base: Scenario, study, trials: int, gain: float,
           backend: Backend = LOCAL) -> None:
    """Runs the study until ``trials`` search trials have finished (the defaults first, as
    trial 0): each batch of candidates (as many as ``backend`` runs at once, at least one) is
    asked of the optimizer, simulated on ``backend`` and told; a progress bar counts them."""
    from tqdm import tqdm

    defaults = {p.name: p.value_in(base) for p in problem.parameters}
    if not evaluated(study, "default"):
        evaluation = evaluate_many(problem, base, [defaults], gain, backend, "defaults")[0]
        _record(study, defaults, evaluation, "default")
    done = len(evaluated(study, "search"))
    batch = max(1, backend.jobs // len(cases(problem)))
    bar = tqdm(total=trials, initial=min(done, trials), desc="identify", unit="candidate",
               dynamic_ncols=True)
    try:
        distributions = _distributions(problem)
        while done < trials:
            asked = [study.ask(distributions) for _ in range(min(batch, trials - done))]
            values = [dict(t.params) for t in asked]
            for t, v, e in zip(asked, values, evaluate_many(problem, base, values, gain, backend,
                                                            "candidates", show_progress=False)):
                _record(study, v, e, "search", t)
            done += len(asked)
            bar.update(len(asked))
            best = [t.value for t in evaluated(study) if t.value is not None]
            bar.set_postfix(best_misfit=f"{min(best):.3g}" if best else "none")
    finally:
        bar.close()


def _best(study):
    finite = [t for t in evaluated(study) if t.value is not None]
    return min(finite, key=lambda t: t.value) if finite else None


PROFILE_ROUNDS = 3  # at most this many profiles, each about the best so far


def profile(problem: Problem, base: Scenario, study, gain: float,
            backend: Backend = LOCAL) -> dict:
    """A profile of the misfit about the best trial: per parameter two candidates
    ``PROFILE_STEP`` of its range to either side (both to one side at an end of the range),
    the others at the best; a parabola through the three misfits (``parabola``).  The
    candidate with every parameter at its parabola's vertex (in range) is evaluated too (a
    Newton step); if it is the better, the profile is made again about it, up to
    ``PROFILE_ROUNDS`` profiles in all (the last without a step, so that it is about the
    best).  Returns the last profile: per parameter its three ``points``
    (value, misfit), ``uncertainty`` 1/sqrt(a) (Delta chi-square 1, the others held at the
    best; None where the points bracket no minimum: the fit entries do not resolve it) and
    ``vertex``.  Kept in the study (resumed, not repeated)."""
    best = _best(study)
    if best is None:
        return {}
    key = f"profile_of_{best.number}"
    if key in study.user_attrs:
        return study.user_attrs[key]
    for round_ in range(PROFILE_ROUNDS):
        result, vertex = _profile_about(problem, base, study, best, gain, backend)
        if round_ == PROFILE_ROUNDS - 1 or vertex == dict(best.params):
            break  # the last profile is about the best: no step after it
        e = evaluate_many(problem, base, [vertex], gain, backend, "profile vertex")[0]
        _record(study, vertex, e, "vertex")
        if not e.misfit < best.value:
            break
        best = _best(study)
    result["marginal"] = _marginal(problem, base, study, best, result, gain, backend)
    study.set_user_attr(key, result)
    return result


def _marginal(problem, base, study, best, result, gain, backend) -> dict:
    """Per resolved parameter (a bracketed profile), its uncertainty with the other
    resolved ones free: sqrt of the diagonal of A^-1, A the misfit's quadratic form about the
    best (chi2 = chi2_min + dx' A dx), its diagonal from the profiles' parabolas and each
    off-diagonal term from one more candidate, both parameters a profile step off the best.
    Empty with fewer than two resolved parameters or an A that is not positive definite
    (the conditional profile's uncertainty stands then)."""
    entries = result["parameters"]
    names = [p.name for p in problem.parameters if entries[p.name]["uncertainty"] is not None
             and entries[p.name]["points"][0][0] == best.params[p.name]]
    if len(names) < 2:
        return {}
    fits, steps = {}, {}
    for name in names:
        (x0, y0), (x1, _), _ = entries[name]["points"]
        x = np.array([q[0] for q in entries[name]["points"]]) - x0
        fits[name] = np.polyfit(x, [q[1] for q in entries[name]["points"]], 2)
        steps[name] = x1 - x0
    pairs = [(i, j) for a, i in enumerate(names) for j in names[a + 1:]]
    candidates = [{**best.params, i: best.params[i] + steps[i], j: best.params[j] + steps[j]}
                  for i, j in pairs]
    evaluations = evaluate_many(problem, base, candidates, gain, backend, "profile cross terms")
    for c, e in zip(candidates, evaluations):
        _record(study, c, e, "profile")
    A = np.diag([fits[n][0] for n in names])
    for (i, j), e in zip(pairs, evaluations):
        if not math.isfinite(e.misfit):
            return {}
        hi, hj = steps[i], steps[j]
        rest = e.misfit - best.value - sum(fits[n][1] * steps[n] + fits[n][0] * steps[n] ** 2
                                           for n in (i, j))
        A[names.index(i), names.index(j)] = A[names.index(j), names.index(i)] = rest / (2 * hi * hj)
    if np.any(np.linalg.eigvalsh(A) <= 0):
        return {}
    covariance = np.linalg.inv(A)
    return {"parameters": names, "covariance": covariance.tolist(),
            "uncertainty": {n: float(math.sqrt(covariance[k, k])) for k, n in enumerate(names)}}


def _profile_about(problem, base, study, best, gain, backend) -> tuple[dict, dict]:
    """One profile about ``best`` (see ``profile``): its result and the vertex candidate."""
    candidates, where = [], []
    for p in problem.parameters:
        u0 = _unit(p, best.params[p.name])
        steps = [-PROFILE_STEP, PROFILE_STEP] if PROFILE_STEP <= u0 <= 1 - PROFILE_STEP else \
            ([PROFILE_STEP, 2 * PROFILE_STEP] if u0 < PROFILE_STEP else
             [-PROFILE_STEP, -2 * PROFILE_STEP])
        for du in steps:
            candidates.append({**best.params, p.name: p.from_unit(min(max(u0 + du, 0.0), 1.0))})
            where.append(p.name)
    evaluations = evaluate_many(problem, base, candidates, gain, backend, "profile")
    for c, e in zip(candidates, evaluations):
        _record(study, c, e, "profile")
    out, vertex = {}, dict(best.params)
    for p in problem.parameters:
        points = [(best.params[p.name], best.value)] + [
            (c[p.name], e.misfit) for c, e, name in zip(candidates, evaluations, where)
            if name == p.name]
        entry = {"points": [[float(a), float(b) if math.isfinite(b) else None] for a, b in points]}
        entry.update(parabola(entry["points"]))
        if entry["vertex"] is not None:
            vertex[p.name] = float(min(max(entry["vertex"], p.low), p.high))
        out[p.name] = entry
    return {"best_trial": best.number, "parameters": out}, vertex


def parabola(points) -> dict:
    """The profile's reading of its three points [value, misfit] (the best first): the
    parabola's ``vertex`` where it curves up and neither side is flat, and its
    ``uncertainty`` 1/sqrt(a) (Delta chi-square 1) only where the points also bracket a
    minimum: both neighbours above the best (or, at an end of the range, rising away from
    it).  A misfit of integer counts is flat in steps; a flat side resolves nothing."""
    out = {"uncertainty": None, "vertex": None}
    if len(points) != 3 or any(m is None for _, m in points):
        return out
    (x0, y0), (x1, y1), (x2, y2) = points
    if y1 == y0 or y2 == y0:  # a flat side
        return out
    x = np.array([x0, x1, x2]) - x0
    a, b, _ = np.polyfit(x, [y0, y1, y2], 2)
    if not a * np.max(x ** 2) > 1e-9 * max(abs(y0), abs(y1), abs(y2)):
        return out
    out["vertex"] = float(x0 - b / (2 * a))
    one_side = (x1 - x0) * (x2 - x0) > 0
    rising = (y1 > y0 and y2 > y1) if abs(x2 - x0) > abs(x1 - x0) else (y2 > y0 and y1 > y2)
    if rising if one_side else (y1 > y0 and y2 > y0):
        out["uncertainty"] = float(1.0 / math.sqrt(a))
    return out


def _unit(p: Parameter, value: float) -> float:
    if p.log:
        return (math.log(value) - math.log(p.low)) / (math.log(p.high) - math.log(p.low))
    return (value - p.low) / (p.high - p.low)


def summary(problem: Problem, base: Scenario, study, profiled: dict) -> dict:
    """The identification's figures (``identify.json``, less what the command adds): the
    ``parameters`` (per name: ``value``, ``uncertainty`` with its ``uncertainty_method``,
    ``default``, ``range``, ``reason``, ``field``), every target and log (``targets``: name,
    source, role, a log's ``log_kind`` (``interaction`` or ``replay``), measured, simulated at the default and the identified parameters,
    tolerance, within tolerance, and the closest any evaluated candidate came), the
    fraction of validation entries within tolerance, the misfits, ``evaluations`` and
    ``study_span_s`` (s, from the first trial's start to the last's end, over every run of
    the study: a resumed study's ``wall_time_s`` is its last run's alone)."""
    default = evaluated(study, "default")
    best = _best(study)
    if best is None:
        raise IdentifyError(problem.path, "study", "no candidate completed its fit runs")
    trials = evaluated(study)
    spread = uncertainties(problem.parameters, [(t.params, t.value if t.value is not None
                                                 else math.inf) for t in trials])
    parameters = {}
    for p in problem.parameters:
        prof = profiled.get("parameters", {}).get(p.name, {})
        if prof:
            prof = {"points": prof["points"], **parabola(prof["points"])}
        u, method = prof.get("uncertainty"), "profile (Delta chi-square 1, the others at the best)"
        marginal = (profiled.get("marginal") or {}).get("uncertainty", {})
        if p.name in marginal:
            u, method = marginal[p.name], "profile and cross terms (Delta chi-square 1, the " \
                "other resolved parameters free)"
        if u is None:
            u, method = spread["uncertainty"][p.name], \
                "spread of the trials within the 68% chi-square region"
        if u is None:
            method = "not resolved: the fit entries do not constrain it within the trials run"
        parameters[p.name] = {"value": float(best.params[p.name]), "uncertainty": u,
                              "uncertainty_method": method, "default": p.value_in(base),
                              "range": [p.low, p.high], "reason": p.reason, "field": p.field,
                              "profile": prof or None}
    d = default[0].user_attrs["evaluation"] if default else None
    b = best.user_attrs["evaluation"]
    entries = []
    for t in problem.targets:
        values = [e.user_attrs["evaluation"]["targets"][t.name] for e in trials]
        closest = min((v for v in values if v is not None), key=lambda v: abs(v - t.value),
                      default=None)
        sim = b["targets"][t.name]
        entries.append({"name": t.name, "kind": "figure", "source": t.source, "role": t.role,
                        "run": f"{t.run} at {t.increment_N:g} N", "figure": t.figure,
                        "measured": t.value, "tolerance": t.tolerance,
                        "simulated_default": d["targets"][t.name] if d else None,
                        "simulated_identified": sim,
                        "within_tolerance": sim is not None and abs(sim - t.value) <= t.tolerance,
                        "closest_evaluated": closest,
                        "met_by_any_evaluated": closest is not None
                        and abs(closest - t.value) <= t.tolerance})
    for r in problem.recordings:
        values = [e.user_attrs["evaluation"]["logs"][r.name] for e in trials]
        sim = b["logs"][r.name]
        closest = min((v for v in values if v is not None), default=None)
        run = f"re-simulation of {len(r.log)} rows" if r.kind == "interaction" else \
            f"replay of {r.trajectory_path}, {len(r.log)} samples"
        entries.append({"name": r.name, "kind": "log", "log_kind": r.kind, "source": r.path,
                        "role": r.role, "run": run,
                        "figure": "RMS residual of [F_z, F_x, T_y] in noise stds",
                        "measured": 0.0, "tolerance": LOG_TOLERANCE,
                        "simulated_default": d["logs"][r.name] if d else None,
                        "simulated_identified": sim,
                        "within_tolerance": sim is not None and sim <= LOG_TOLERANCE,
                        "closest_evaluated": closest,
                        "met_by_any_evaluated": closest is not None and closest <= LOG_TOLERANCE})
    validation = [e for e in entries if e["role"] == "validation"]
    return {"parameters": parameters, "targets": entries,
            "validation_within_tolerance": sum(e["within_tolerance"] for e in validation)
            / len(validation) if validation else None,
            "fit_within_tolerance": float(np.mean([e["within_tolerance"] for e in entries
                                                   if e["role"] == "fit"])),
            "misfit_default": d["misfit"] if d else None, "misfit_identified": best.value,
            "identified_trial": best.number, "identified_kind": best.user_attrs["kind"],
            "trials_in_68_region": spread["trials_in_region"],
            "study_span_s": (max(t.datetime_complete for t in trials)
                             - min(t.datetime_start for t in trials)).total_seconds(),
            "evaluations": len(trials),
            "evaluations_by_kind": {k: len(evaluated(study, k))
                                    for k in ("default", "search", "profile", "vertex")},
            "history": [{"trial": t.number, "kind": t.user_attrs["kind"], "misfit": t.value,
                         "params": dict(t.params)} for t in trials]}


__all__ = ["open_study", "summary", "search", "profile", "evaluated", "FIGURES", "IdentifyError", "MAX_PARAMETERS", "Parameter", "Problem", "Recording",
           "Target", "candidate_scenario", "cases", "evaluate_many", "load_problem",
           "log_sigma", "morris_screen", "pilot_gain", "resimulate_log", "resimulate_replay",
           "uncertainties"]
