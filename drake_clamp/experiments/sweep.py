"""Parameter sweeps: one experiment run at every point of a grid over scenario fields.

A grid is one or more axes, each a scenario field by its dotted name (as a scenario YAML
file nests it: ``station.beam.thickness_m``, ``station.arm.command_latency_s``) with a list
of values; its points are their Cartesian product, the first axis varying slowest.  Each
value is read as the same text would be in a scenario file (the YAML scalar, converted to
the field's type by Drake's loader), and every point's scenario is built from the base
scenario and validated as a file is (``drake_clamp.scenario``: an unknown field gets "did you
mean", a value of the wrong type or out of its constraint names the field), before anything
simulates.  A list-valued field takes its elements separated by ``/``: ``0.6/0.6/0.8``.

What runs at a point (``RUNS``): ``learn``, the chapter-3 learning run (heuristic,
Algorithms 1/2); ``stiffness``, one Algorithm-3 clamping run (chapter 4's ``trial``);
``reproduce``, the learning run and then its LOESS map replayed at the learned location at
``replay.speeds`` until one fails (chapter 3, without appendix A); ``pose-map``, the
chapter-5 study (ground truth, both strategies, replays at the unmeasured location).  A
point's summary is the scalar keys of that experiment's own summary (nested dicts flattened
with dots, lists left out); each run kind's record (``SweepRun``) names the numeric ones,
which ``--plot`` may take.

The points run through ``campaign.run_tasks`` (one task each, results in grid order) on any
``Backend``.  Nothing here prints or writes files: ``drake_clamp.commands.sweep`` does.
"""

from __future__ import annotations

import copy
import itertools
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable

from drake_clamp.errors import UserError
from drake_clamp.experiments.campaign import LOCAL, Backend, run_tasks
# field_type, parse_value and format_value live with the scenario (``--set`` reads values
# as a sweep does); they are named here too, as before.
if TYPE_CHECKING:
    from drake_clamp.experiments.replay import ReplaySummary

from drake_clamp.scenario import (Scenario, field_type, format_value, parse_value,
                                  with_overrides)

# The numeric (and true/false) scalar keys each run kind reports: what --plot may take.
# tests/test_sweep.py checks the stiffness run's against a real summary.
_INTERACTION = ("iterations", "increments", "corrections", "succeeded", "duration_s",
                "final_normal_force_N", "max_abs_shear_N", "max_abs_torque_Nm",
                "recorded_steps", "accepted_points", "seed", "trial_variation.contact_offset_m")
_STRATEGY = ("measurements_to_epsilon", "replay_map_measurements", "replay_location_measured",
             "fastest_acceptable_speed", "fastest_acceptable_speed_by_start_pose.kinematic",
             "fastest_acceptable_speed_by_start_pose.map", "velocity_limit_speed")


@dataclass(frozen=True)
class SweepRun:
    """What one run kind does at a point: ``summarize(scenario)`` runs it and returns its
    summary's scalar keys; ``reported``: the numeric (and true/false) keys among them, what
    ``--plot`` may take; ``main_keys``: the table's columns after the swept fields;
    ``default_plot``; ``spans_locations``: its runs clamp over the pose map's location range
    (so the whole range must be within reach), not only at ``station.tool_location_m``."""

    name: str
    summarize: Callable[[Scenario], dict]
    reported: tuple
    main_keys: tuple
    default_plot: str
    spans_locations: bool = False


def _learn_point(scenario: Scenario) -> dict:
    from drake_clamp.experiments.chapter3 import learn
    return scalars(learn(scenario).summary.as_dict())


def _stiffness_point(scenario: Scenario) -> dict:
    from drake_clamp.experiments.chapter4 import trial
    return scalars(trial(scenario, "stiffness", scenario.stiffness.normal_force_increment_N,
                         scenario.station.sensor.seed).as_dict())


def _reproduce_point(scenario: Scenario) -> dict:
    from drake_clamp.experiments.chapter3 import learn, reproduce
    learned = learn(scenario)
    s = learned.summary
    summary = {"learning_succeeded": s.succeeded, "learning_iterations": s.iterations,
               "learning_final_normal_force_N": s.final_normal_force_N,
               "learning_failure_reason": s.failure_reason}
    if s.succeeded:  # a failed run's log does not reach the target: no map to replay
        replayed = reproduce(scenario, learned.log, appendix_a=False).summary
        summary.update(scalars(replayed.as_dict()))
        summary.update(_first_failure(replayed.learned.speeds))
    else:
        summary.update(learning_duration_s=s.duration_s, **_first_failure([]))
    return summary


def _pose_map_point(scenario: Scenario) -> dict:
    from drake_clamp.experiments.chapter5 import ground_truth, pose_map_study
    truth = ground_truth(scenario, backend=LOCAL)  # the sweep runs the points in parallel
    study = pose_map_study(scenario, truth).summary.as_dict()
    strategies = study.pop("strategies")
    return scalars({**study, **strategies})


RUNS = {run.name: run for run in (
    SweepRun("learn", _learn_point, _INTERACTION,
             main_keys=("succeeded", "iterations", "increments", "corrections", "duration_s",
                        "final_normal_force_N", "max_abs_shear_N", "max_abs_torque_Nm"),
             default_plot="duration_s"),
    SweepRun("stiffness", _stiffness_point,
             ("iterations", "corrections", "correction_share_percent", "succeeded",
              "increment", "normal_force_increment_N", "final_normal_force_N",
              "final_abs_shear_N", "final_abs_torque_Nm", "peak_abs_shear_N",
              "peak_abs_torque_Nm", "duration_s", "seed", "trial_variation.contact_offset_m",
              "kalman_updates"),
             main_keys=("succeeded", "iterations", "corrections", "duration_s",
                        "final_normal_force_N", "final_abs_shear_N", "peak_abs_shear_N",
                        "peak_abs_torque_Nm"),
             default_plot="duration_s"),
    SweepRun("reproduce", _reproduce_point,
             ("learning_succeeded", "learning_iterations", "learning_final_normal_force_N",
              "learning_duration_s", "fastest_acceptable_speed",
              "fastest_acceptable_speed_thesis_limits", "first_failure_speed",
              "fastest_acceptable_speed_feedforward_only",
              "fastest_acceptable_speed_thesis_limits_feedforward_only",
              "velocity_limit_speed", "time_saved_s", "tool_location_m",
              "thesis_limits.shear_N", "thesis_limits.torque_Nm"),
             main_keys=("learning_succeeded", "learning_duration_s", "fastest_acceptable_speed",
                        "first_failure_speed", "first_failure_on",
                        "fastest_acceptable_speed_thesis_limits", "velocity_limit_speed"),
             default_plot="fastest_acceptable_speed"),
    SweepRun("pose-map", _pose_map_point,
             ("ground_truth_all_succeeded", "measurement_saving_percent", "replay_location_m")
             + tuple(f"{s}.{k}" for s in ("active", "linear") for k in _STRATEGY),
             main_keys=("ground_truth_all_succeeded", "active.measurements_to_epsilon",
                        "linear.measurements_to_epsilon", "measurement_saving_percent",
                        "active.fastest_acceptable_speed", "linear.fastest_acceptable_speed"),
             default_plot="active.fastest_acceptable_speed", spans_locations=True))}


class SweepError(UserError):
    """A sweep's options that cannot be used (not a scenario field's value): unequal
    --param/--values counts, a field given twice, a --plot key the run does not report."""


@dataclass(frozen=True)
class Axis:
    """One swept field: its dotted name and its values, as the scenario holds them."""

    field: str
    values: tuple


@dataclass
class SweepPlan:
    """A validated grid: ``points`` (each {field: value}, in grid order, the first axis
    slowest) and each point's scenario, built and validated; ``plot_key`` checked."""

    run: str
    axes: list[Axis]
    points: list[dict]
    scenarios: list[Scenario]
    plot_key: str

    @property
    def fields(self) -> list[str]:
        return [axis.field for axis in self.axes]


@dataclass
class SweepResult:
    """A finished sweep.  ``points``: [{"params": {field: value}, "summary": {...}}] in grid
    order; ``backend`` its description; ``wall_time_s`` of the runs."""

    run: str
    fields: list[str]
    points: list[dict]
    backend: str
    wall_time_s: float
    plot_key: str

    def as_dict(self) -> dict:
        """The JSON of ``sweep.json``."""
        return {"run": self.run, "fields": self.fields, "points": self.points,
                "backend": self.backend, "wall_time_s": self.wall_time_s,
                "plot_key": self.plot_key}


# ---- the grid ------------------------------------------------------------------------------

def parse_axes(params: list[str], values: list[str]) -> list[Axis]:
    """The axes of ``--param FIELD --values V1,V2,...`` (the i-th --values belongs to the
    i-th --param)."""
    params, values = list(params or []), list(values or [])
    if len(params) != len(values):
        raise SweepError(f"--param/--values: {len(params)} --param but {len(values)} --values; "
                         "give one --values V1,V2,... after each --param FIELD")
    if not params:
        raise SweepError("--param: give at least one --param FIELD --values V1,V2,...")
    axes, seen = [], set()
    for field, text in zip(params, values):
        field = field.strip()
        if field in seen:
            raise SweepError(f"--param {field}: given twice; give all its values in one --values")
        seen.add(field)
        texts = [part.strip() for part in text.split(",")]
        if "" in texts:
            raise SweepError(f"--values for {field}: value {texts.index('') + 1} of "
                             f"{len(texts)} is empty ({text!r})")
        parsed = [parse_value(field, part) for part in texts]
        for k, value in enumerate(parsed):
            if value in parsed[:k]:
                raise SweepError(f"--values for {field}: {format_value(value)} is given twice")
        axes.append(Axis(field, tuple(parsed)))
    return axes


def point_scenario(base: Scenario, params: dict) -> Scenario:
    """``base`` with the fields of ``params`` set (``scenario.with_overrides``): loaded and
    validated as a scenario file that sets them would be.  A bad value raises ScenarioError
    naming its field; when the field named is another than those set (a constraint between
    fields), the point is said."""
    return with_overrides(base, params, where="at the sweep point")


def _check_reach(run: SweepRun, scenario: Scenario, kinematics) -> None:
    """Where the point's runs clamp is on the beam and within the arm's reach, and the
    arm's joint stiffnesses can be solved (as ``MakeClampStation`` will)."""
    from drake_clamp.station.station import (arm_joint_stiffness, check_reach,
                                             initial_joint_angles)
    if run.spans_locations:
        check_reach(scenario)
    else:
        initial_joint_angles(kinematics, scenario.station, scenario.station.tool_location_m,
                             "station.tool_location_m")
    arm_joint_stiffness(kinematics, scenario.station)


def plan_sweep(base: Scenario, params: list[str], values: list[str], run: str,
               plot_key: str | None = None) -> SweepPlan:
    """Parses and validates the whole grid before anything simulates: every point's
    scenario is built, validated and checked for reach, and ``plot_key`` (default the run's
    ``default_plot``) must be one of its ``reported`` keys."""
    if run not in RUNS:
        raise SweepError(f"--run: must be one of {', '.join(RUNS)} (got {run!r})")
    kind = RUNS[run]
    plot_key = kind.default_plot if plot_key is None else plot_key
    if plot_key not in kind.reported:
        raise SweepError(f"--plot {plot_key!r}: not reported by --run {run}; one of "
                         f"{', '.join(kind.reported)}")
    axes = parse_axes(params, values)
    points = [dict(zip((a.field for a in axes), combination))
              for combination in itertools.product(*(a.values for a in axes))]
    from drake_clamp.station.arm import ArmKinematics
    kinematics = ArmKinematics()
    scenarios = []
    for point in points:
        scenario = point_scenario(base, point)
        _check_reach(kind, scenario, kinematics)
        scenarios.append(scenario)
    return SweepPlan(run, axes, points, scenarios, plot_key)


# ---- one point -----------------------------------------------------------------------------

def scalars(summary: dict, prefix: str = "") -> dict:
    """The scalar entries of ``summary`` (numbers, true/false, text, None), nested dicts
    flattened with dots, lists left out; NumPy scalars as Python's."""
    out = {}
    for key, value in summary.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(scalars(value, name + "."))
        elif hasattr(value, "item") and not isinstance(value, (list, tuple)) \
                and getattr(value, "ndim", 1) == 0:
            out[name] = value.item()
        elif value is None or isinstance(value, (bool, int, float, str)):
            out[name] = value
    return out


def _first_failure(rows: list[ReplaySummary]) -> dict:
    failed = next((row for row in rows if not row.acceptable), None)
    return {"first_failure_speed": failed.speed if failed else None,
            "first_failure_on": ", ".join(failed.failed_on) if failed else None}


def run_point(run: str, scenario: Scenario) -> dict:
    """One point of a sweep: ``run`` (one of ``RUNS``) on ``scenario``; the scalar keys of
    its summary (``scalars``), every one of the run's ``reported`` keys among them (None
    where the run has no value, such as the replays of a failed learning run)."""
    kind = RUNS[run]
    return {**{key: None for key in kind.reported}, **kind.summarize(scenario)}


# ---- the sweep -----------------------------------------------------------------------------

def run_sweep(plan: SweepPlan, backend: Backend = LOCAL, show_progress: bool = True) -> SweepResult:
    """Every point of ``plan`` through ``run_point`` on ``backend``, results in grid order."""
    start = time.perf_counter()
    summaries = run_tasks(run_point, [(plan.run, s) for s in plan.scenarios], backend,
                          f"sweep ({plan.run})", show_progress=show_progress)
    wall_time_s = time.perf_counter() - start
    points = [{"params": copy.deepcopy(params), "summary": summary}
              for params, summary in zip(plan.points, summaries)]
    return SweepResult(plan.run, plan.fields, points, backend.description, wall_time_s,
                       plan.plot_key)


__all__ = ["RUNS", "SweepRun", "SweepError", "Axis", "SweepPlan",
           "SweepResult", "field_type", "parse_value", "parse_axes", "format_value",
           "point_scenario", "plan_sweep", "scalars", "run_point", "run_sweep"]
