"""Thesis chapter 4: the heuristic against the stiffness-based interaction (Table 4.2,
Figs. 4.3-4.6), and the threshold procedure of section 4.1.2.

Cells: each algorithm at six normal-force increments, ``trials`` seeded trials per cell (the
trials differ by the sensor noise seed).  The heuristic's dz is chosen per cell so that its
dF_z comes out near the thesis's 0.67 ... 1.62 N: a pilot run at the default dz measures the
mean dF_z per metre of dz.  N_i = increments + corrections (probes not counted), N_c = the
corrections' share of N_i in percent, both exactly as Table 4.2 defines them.

Over worlds (``compare.worlds``): the table on the zero-tolerance world and its cells nearest
1 N on each drawn world (``world_scenarios``), every world's pilot and trials on the one
backend; the ratios at 1 N per world, their mean and spread (``CampaignSummary``).
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from typing import Callable

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from drake_clamp.experiments.campaign import LOCAL, Backend, run_tasks
from drake_clamp.experiments.interaction import InteractionResult, run_interaction
from drake_clamp.experiments.results import Result
from drake_clamp.learning.interaction_log import InteractionLog
from drake_clamp.methods import CAMPAIGN_SETUPS, interaction
from drake_clamp.scenario import Scenario, TrialVariationConfig, with_overrides
from drake_clamp.scenario.world import world_summary
from drake_clamp.station.station import MakeClampStation
from drake_clamp.station.variation import TrialDraw, trial_variation_summary

HEURISTIC_INCREMENTS_N = (0.67, 0.88, 1.03, 1.20, 1.35, 1.62)  # Table 4.2, without estimation
STIFFNESS_INCREMENTS_N = (0.5, 0.75, 1.00, 1.25, 1.50, 1.62)  # Table 4.2, with estimation


@dataclass(frozen=True)
class Trial(Result):
    """One seeded trial of a Table 4.2 cell.

    ``method`` (``cell_key``) and ``variant`` name the setup; ``increment`` is what was set
    in the method's increment field (the heuristic's dz in m, Algorithm 3's dF_z in N) and
    ``normal_force_increment_N`` the dF_z it gave (N; measured for the heuristic);
    ``kalman_updates`` and the estimator's ``start`` (stiffness runs, else 0 and None);
    ``correction_share_percent`` N_c (% of N_i = ``iterations``); the final F_z, |F_x|,
    |T_y| and the whole run's peaks (N, N m, tool frame); ``duration_s`` (s);
    ``trial_variation`` the seed's draw; ``target_increment_N`` (N) the cell's target
    (set by ``campaign``; None, and no JSON key, for a trial run alone)."""

    algorithm: str
    variant: str
    method: str
    seed: int
    increment: float
    kalman_updates: int
    start: str | None
    normal_force_increment_N: float
    iterations: int
    corrections: int
    correction_share_percent: float
    succeeded: bool
    failure_reason: str
    final_normal_force_N: float
    final_abs_shear_N: float
    final_abs_torque_Nm: float
    peak_abs_shear_N: float
    peak_abs_torque_Nm: float
    duration_s: float
    trial_variation: TrialDraw
    target_increment_N: float | None = None

    def as_dict(self) -> dict:
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        out["trial_variation"] = self.trial_variation.as_dict()
        if self.target_increment_N is None:
            del out["target_increment_N"]
        return out


@dataclass(frozen=True)
class CellRow(Result):
    """One row of Table 4.2: means and sample deviations (ddof 1; 0 for one trial) over a
    cell's ``trials``.  dF_z, final F_z and |F_x| in N, |T_y| in N m, durations in s, N_c in
    % of N_i; ``peak_abs_shear_N`` and ``peak_abs_torque_Nm`` the worst trial's whole-run
    peaks; ``success_rate`` (0-1), ``failures`` the distinct failure reasons."""

    algorithm: str
    variant: str
    method: str
    start: str | None
    target_increment_N: float
    kalman_updates_mean: float
    normal_force_increment_N: float
    normal_force_increment_std_N: float
    iterations_mean: float
    iterations_std: float
    correction_share_percent_mean: float
    correction_share_percent_std: float
    duration_s_mean: float
    duration_s_std: float
    final_normal_force_N_mean: float
    final_normal_force_N_std: float
    peak_abs_shear_N: float
    peak_abs_shear_N_mean: float
    peak_abs_shear_N_std: float
    peak_abs_torque_Nm: float
    trials: int
    success_rate: float
    all_succeeded: bool
    failures: list[str]



@dataclass(frozen=True)
class RatiosAt1N(Result):
    """Heuristic over stiffness-based at the cells nearest 1 N: iterations and time (duration
    means), None where a cell has a failed trial; each cell's dF_z (N)."""

    iteration_ratio_at_1N: float | None
    time_ratio_at_1N: float | None
    heuristic_increment_N: float
    stiffness_increment_N: float
    all_succeeded: bool



@dataclass(frozen=True)
class ThresholdProcedure(Result):
    """Section 4.1.2: the mean |dF_x| (N) and |dT_y| (N m, tool frame) after one minimum move
    of each joint (three per quantity), over ``trials`` seeded trials; the thresholds (the
    largest per-joint means) and the thesis's (7.5 N, 0.15 N m, on the real robot)."""

    per_joint_shear_N: list[float]
    per_joint_torque_Nm: list[float]
    shear_threshold_N: float
    torque_threshold_Nm: float
    trials: int
    thesis_shear_threshold_N: float = 7.5
    thesis_torque_threshold_Nm: float = 0.15



@dataclass(frozen=True)
class ExampleEstimate(Result):
    """The estimate of one Fig. 4.5 trial (a method with stiffness estimation) against the
    station's true K_m: the trial's ``method`` and ``seed``, its ``probes`` and
    ``kalman_updates``, and the relative Frobenius errors after the probes and at the end
    (None where the estimate was not finite)."""

    method: str
    seed: int
    kalman_updates: int
    probes: int | None
    stiffness_relative_error_after_probes: float | None
    stiffness_relative_error_final: float | None



@dataclass(frozen=True)
class WorldCampaign(Result):
    """Table 4.2's cells on one drawn world (``station.world.tolerances: published``):
    ``world`` its ``world_summary`` (the world seed and each drawn parameter with its nominal
    value), ``rows`` (the cells nearest 1 N), ``ratios_by_variant`` (``ratios_at_1N``, by
    ``method_key``), the world's own pilot ``heuristic_force_gain_N_per_mm``; ``trials`` in
    task order (not in the JSON).  The JSON entry is ``world`` flattened, then the rest."""

    world: dict
    rows: list[CellRow]
    ratios_by_variant: dict[str, RatiosAt1N]
    heuristic_force_gain_N_per_mm: float
    trials: list[Trial]

    def as_dict(self) -> dict:
        return {**self.world, "heuristic_force_gain_N_per_mm": self.heuristic_force_gain_N_per_mm,
                "ratios_by_variant": {name: r.as_dict() for name, r in self.ratios_by_variant.items()},
                "rows": [row.as_dict() for row in self.rows]}


def spread(values) -> dict:
    """``mean``, ``std`` (ddof 1; 0 for one value), ``min``, ``max`` and ``count`` of the
    values that are not None (a ratio is None where a cell had a failed trial); all None
    (count 0) when none is."""
    given = np.array([v for v in values if v is not None], dtype=float)
    if not len(given):
        return {"mean": None, "std": None, "min": None, "max": None, "count": 0}
    return {"mean": float(given.mean()),
            "std": float(given.std(ddof=1)) if len(given) > 1 else 0.0,
            "min": float(given.min()), "max": float(given.max()), "count": int(len(given))}


@dataclass(frozen=True)
class CampaignSummary(Result):
    """Table 4.2 in simulation (``compare_stiffness.json``).

    ``rows`` per method and increment; ``trials`` every trial in task order (not in the
    JSON); ``trials_per_cell``; ``ratios_by_variant`` (by ``method_key``) and
    ``ratio_variant``, the one whose ratios the JSON also gives at its top level
    (``iteration_ratio_at_1N``, ``time_ratio_at_1N``); the shared safety limits (N, N m; the
    JSON nests them as ``safety_limits`` {``normal_N``, ``shear_N``, ``torque_Nm``});
    ``joint_sensor``, the ``trial_variation`` configuration and the pilot's
    ``heuristic_force_gain_N_per_mm`` (N of dF_z per mm of dz).  ``commands.compare_stiffness``
    adds ``thresholds``, ``example_estimates``, ``wall_time_s`` (s, the campaign's) and
    ``backend``; each is in the JSON once set.

    Over worlds (``worlds``, one ``WorldCampaign`` per drawn world): ``rows``,
    ``ratios_by_variant``, ``world`` and the pilot's gain are the zero-tolerance world's, and
    the JSON adds ``worlds`` (their entries), ``iteration_ratio_at_1N_by_world`` and
    ``time_ratio_at_1N_by_world`` (``ratio_variant``'s, one per drawn world, None where a
    cell failed), ``ratio_spread_by_variant`` (per variant and ratio, ``spread`` over the
    drawn worlds) and ``nominal_world`` (the zero-tolerance world's ``world`` and ratios);
    the top-level ``iteration_ratio_at_1N`` and ``time_ratio_at_1N`` are then the means over
    the drawn worlds (``time_ratio_at_1N_std`` and ``iteration_ratio_at_1N_std`` their
    sample deviations)."""

    rows: list[CellRow]
    trials: list[Trial]
    trials_per_cell: int
    ratio_variant: str
    ratios_by_variant: dict[str, RatiosAt1N]
    safety_normal_limit_N: float
    safety_shear_limit_N: float
    safety_torque_limit_Nm: float
    joint_sensor: str
    trial_variation: TrialVariationConfig
    heuristic_force_gain_N_per_mm: float
    thresholds: ThresholdProcedure | None = None
    example_estimates: list[ExampleEstimate] | None = None
    wall_time_s: float | None = None
    backend: str | None = None
    world: dict | None = None  # the world the campaign ran on (``world_summary``)
    worlds: list[WorldCampaign] | None = None  # the drawn worlds, if the campaign ran any

    @property
    def ratios(self) -> RatiosAt1N:
        """The ratios of ``ratio_variant`` (on the zero-tolerance world, over worlds)."""
        return self.ratios_by_variant[self.ratio_variant]

    def ratios_by_world(self, name: str, variant: str | None = None) -> list[float | None]:
        """``name`` (``time_ratio_at_1N`` or ``iteration_ratio_at_1N``) of ``variant``
        (default ``ratio_variant``) on each drawn world, in world order."""
        variant = variant or self.ratio_variant
        return [getattr(w.ratios_by_variant[variant], name) for w in self.worlds or []]

    def ratio_spread(self, name: str, variant: str | None = None) -> dict:
        """``spread`` of ``ratios_by_world(name, variant)``."""
        return spread(self.ratios_by_world(name, variant))

    def as_dict(self) -> dict:
        out = {"rows": [row.as_dict() for row in self.rows],
               "trials_per_cell": self.trials_per_cell,
               "iteration_ratio_at_1N": self.ratios.iteration_ratio_at_1N,
               "time_ratio_at_1N": self.ratios.time_ratio_at_1N,
               "ratio_variant": self.ratio_variant,
               "ratios_by_variant": {name: r.as_dict() for name, r in self.ratios_by_variant.items()},
               "safety_limits": {"normal_N": self.safety_normal_limit_N,
                                 "shear_N": self.safety_shear_limit_N,
                                 "torque_Nm": self.safety_torque_limit_Nm},
               "joint_sensor": self.joint_sensor,
               "trial_variation": trial_variation_summary(self.trial_variation),
               "heuristic_force_gain_N_per_mm": self.heuristic_force_gain_N_per_mm}
        if self.thresholds is not None:
            out["thresholds"] = self.thresholds.as_dict()
        if self.example_estimates is not None:
            out["example_estimates"] = [e.as_dict() for e in self.example_estimates]
        if self.wall_time_s is not None:
            out["wall_time_s"] = self.wall_time_s
        if self.backend is not None:
            out["backend"] = self.backend
        if self.world is not None:
            out["world"] = self.world
        if self.worlds:
            names = ("iteration_ratio_at_1N", "time_ratio_at_1N")
            out["nominal_world"] = {"world": self.world,
                                    **{name: getattr(self.ratios, name) for name in names},
                                    "ratios_by_variant": out["ratios_by_variant"]}
            out["worlds"] = [w.as_dict() for w in self.worlds]
            for name in names:
                out[f"{name}_by_world"] = self.ratios_by_world(name)
                out[name] = self.ratio_spread(name)["mean"]
                out[f"{name}_std"] = self.ratio_spread(name)["std"]
            out["ratio_spread_by_variant"] = {
                variant: {name: self.ratio_spread(name, variant) for name in names}
                for variant in self.ratios_by_variant}
        return out


def increment_force_changes(log: InteractionLog) -> np.ndarray:
    """dF_z of each forward increment of a heuristic log (N): the change from the accepted
    point to the record after the increment."""
    kinds, f_z = log.kinds, log.wrench[:, 0]
    return np.array([f_z[k] - f_z[k - 1] for k in range(1, len(log))
                     if kinds[k] == "increment" and log.accepted[k - 1]])


def method_key(variant: str, start: str, probes_per_joint: int) -> str:
    """The method's name in rows and ratios: the variant and its start
    (``synchronized_12_probes``, ``synchronized_6_probes``, ``synchronized_model_start``);
    Algorithm 3 as written is ``joint_by_joint`` (from twelve probes)."""
    if variant == "joint_by_joint" and start == "probes" and probes_per_joint == 2:
        return variant
    if start == "model":
        return f"{variant}_model_start"
    return f"{variant}_{6 * probes_per_joint}_probes"


def cell_key(algorithm: str, variant: str, start: str | None, probes_per_joint: int | None) -> str:
    """A row's ``method``: ``as_written`` for a method without variants (the heuristic),
    else ``method_key``."""
    if interaction(algorithm).variant_field is None:
        return "as_written"
    return method_key(variant, start, probes_per_joint)


def configured(scenario: Scenario, algorithm: str, increment: float, variant: str | None = None,
               start: str | None = None, probes_per_joint: int | None = None) -> Scenario:
    """``scenario`` with one cell's settings, validated (``scenario.with_overrides``):
    ``increment`` in the method's ``increment_field`` (``methods``); for one with variants
    (Algorithm 3), ``variant``, ``start`` and ``probes_per_joint`` where given (None, or 0
    probes for a model start: the scenario's own)."""
    method = interaction(algorithm)
    overrides = {method.increment_field: increment}
    if method.variant_field is not None:
        given = {"variant": variant, "start": start, "probes_per_joint": probes_per_joint}
        overrides.update({f"{method.section}.{name}": value
                          for name, value in given.items() if value})
    return with_overrides(scenario, overrides)


def trial(scenario: Scenario, algorithm: str, increment: float, seed: int,
          variant: str | None = None, start: str | None = None,
          probes_per_joint: int | None = None) -> Trial:
    """One trial of ``configured(...)``.  The seed draws the sensor noise and the trial's
    variation."""
    scenario = configured(scenario, algorithm, increment, variant, start, probes_per_joint)
    measured_increment = not interaction(algorithm).increment_sets_force
    c = interaction(algorithm).config(scenario)
    method = cell_key(algorithm, getattr(c, "variant", None), getattr(c, "start", None),
                      getattr(c, "probes_per_joint", None))
    variant = getattr(c, "variant", method)
    result = run_interaction(scenario, algorithm, seed=seed)
    s = result.summary
    changes = increment_force_changes(result.log) if measured_increment else None
    return Trial(
        algorithm=algorithm, variant=variant, method=method, seed=seed, increment=increment,
        kalman_updates=s.stiffness.kalman_updates if s.stiffness else 0,
        start=s.stiffness.stiffness_start if s.stiffness else None,
        normal_force_increment_N=float(np.mean(changes))
        if measured_increment and len(changes) else increment,
        iterations=s.iterations, corrections=s.corrections,
        correction_share_percent=100.0 * s.corrections / max(s.iterations, 1),
        succeeded=s.succeeded, failure_reason=s.failure_reason,
        final_normal_force_N=s.final_normal_force_N,
        final_abs_shear_N=abs(result.log.wrench[-1, 1]),
        final_abs_torque_Nm=abs(result.log.wrench[-1, 2]),
        peak_abs_shear_N=s.max_abs_shear_N, peak_abs_torque_Nm=s.max_abs_torque_Nm,
        duration_s=s.duration_s, trial_variation=s.trial_variation)


def heuristic_force_gain_N_per_m(scenario: Scenario) -> float:
    """Mean dF_z per metre of dz, from one heuristic run at the scenario's dz."""
    result = run_interaction(scenario, "heuristic")
    return float(np.mean(increment_force_changes(result.log)) / scenario.heuristic.increment_m)


def nearest_increments(increments, count: int) -> list[float]:
    """The ``count`` increments nearest 1 N, in increasing order."""
    return sorted(sorted(increments, key=lambda f: abs(f - 1.0))[:count])


def world_scenarios(scenario: Scenario, worlds: int) -> list[Scenario]:
    """The worlds a campaign runs on: ``scenario`` itself for ``worlds`` = 0; else the
    zero-tolerance world (``station.world.tolerances: none``) and ``worlds`` drawn worlds
    (``tolerances: published``, world seeds 1 .. ``worlds``), each ``scenario`` with only its
    world changed, so that every controller, prior and model start is the same nominal one."""
    if worlds == 0:
        return [scenario]
    return [with_overrides(scenario, {"station.world.tolerances": "none"})] + [
        with_overrides(scenario, {"station.world.tolerances": "published",
                                  "station.world.seed": seed})
        for seed in range(1, worlds + 1)]


def _cells(gain: float, cells_per_method: int) -> list:
    """(setup, increment, target) of each cell: the heuristic's dz from the pilot's gain."""
    cells = [(CAMPAIGN_SETUPS[0], target / gain, target)
             for target in nearest_increments(HEURISTIC_INCREMENTS_N, cells_per_method)]
    return cells + [(method, target, target) for method in CAMPAIGN_SETUPS[1:]
                    for target in nearest_increments(STIFFNESS_INCREMENTS_N, cells_per_method)]


def _table(cells: list, results: list[Trial]) -> tuple[list[CellRow], dict[str, RatiosAt1N]]:
    """The rows of ``cells`` from their trials, and the ratios at 1 N by variant."""
    rows = []
    for (algorithm, variant, start, probes), _, target in cells:
        key = cell_key(algorithm, variant, start, probes)
        cell = [r for r in results if r.method == key and r.target_increment_N == target]
        rows.append(cell_row(algorithm, variant, target, cell, key, start))
    by_variant = {method_key(variant, start, probes): ratios_at_1N(rows, method_key(variant, start, probes))
                  for _, variant, start, probes in CAMPAIGN_SETUPS[1:]}
    return rows, by_variant


def campaign(scenario: Scenario, trials: int | None = None, backend: Backend = LOCAL,
             progress: Callable[[str], None] = lambda line: None,
             cells_per_method: int | None = None, worlds: int | None = None,
             world_trials: int | None = None,
             world_cells_per_method: int | None = None) -> CampaignSummary:
    """Table 4.2 in simulation, for the heuristic and both variants of Algorithm 3, with one
    set of safety limits: rows per method and increment, and the ratios at about 1 N.
    ``trials`` per cell and ``cells_per_method`` (< 6 keeps only the increments nearest 1 N)
    default to ``scenario.compare``.  The trials run on ``backend`` (``run_tasks``: results
    in task order, so the same seeds give the same table on every backend).

    Over worlds (``worlds`` > 0, default ``compare.worlds``; ``world_scenarios``): the table
    above on the zero-tolerance world, and on each drawn world its ``world_cells_per_method``
    cells nearest 1 N (default ``compare.world_cells_per_method``) with ``world_trials``
    trials each (default ``trials``); each world's heuristic dz from its own pilot (what a
    lab measures on its station).  The pilots, then every world's trials together, are
    spread over ``backend``."""
    trials = scenario.compare.trials if trials is None else trials
    cells_per_method = scenario.compare.cells_per_method if cells_per_method is None \
        else cells_per_method
    worlds = scenario.compare.worlds if worlds is None else worlds
    world_trials = trials if world_trials is None else world_trials
    world_cells_per_method = scenario.compare.world_cells_per_method \
        if world_cells_per_method is None else world_cells_per_method
    scenarios = world_scenarios(scenario, worlds)
    if len(scenarios) == 1:
        gains = [heuristic_force_gain_N_per_m(scenario)]
    else:
        gains = run_tasks(heuristic_force_gain_N_per_m, [(s,) for s in scenarios], backend,
                          "Table 4.2 pilots")
    plans = [(_cells(gain, cells_per_method if j == 0 else world_cells_per_method),
              trials if j == 0 else world_trials) for j, gain in enumerate(gains)]
    tasks = [(j, setup, increment, target, seed) for j, (cells, n) in enumerate(plans)
             for setup, increment, target in cells for seed in range(n)]
    progress(f"  pilot: heuristic dF_z per mm of dz = {1e-3 * gains[0]:.3f} N/mm"
             + (f" (drawn worlds: {', '.join(f'{1e-3 * g:.3f}' for g in gains[1:])})"
                if worlds else "")
             + f"; {len(tasks)} trials on {len(scenarios)} world(s) on {backend.description}")
    results = run_tasks(trial, [(scenarios[j], algorithm, increment, seed, variant, start, probes)
                                for j, (algorithm, variant, start, probes), increment, _, seed
                                in tasks], backend, "Table 4.2 trials")
    results = [replace(result, target_increment_N=task[3]) for result, task in zip(results, tasks)]
    by_world = [[r for r, task in zip(results, tasks) if task[0] == j] for j in range(len(plans))]
    rows, by_variant = _table(plans[0][0], by_world[0])
    drawn = []
    for j in range(1, len(plans)):
        world_rows, world_ratios = _table(plans[j][0], by_world[j])
        drawn.append(WorldCampaign(world=world_summary(scenarios[j].station), rows=world_rows,
                                   ratios_by_variant=world_ratios,
                                   heuristic_force_gain_N_per_mm=1e-3 * gains[j],
                                   trials=by_world[j]))
    c = scenario.stiffness
    chosen = method_key(c.variant, c.start, c.probes_per_joint)
    if chosen not in by_variant:  # a scenario's own setup outside the table: the default's
        chosen = method_key("synchronized", "probes", 1)
    safety = scenario.safety
    return CampaignSummary(
        rows=rows, trials=by_world[0], trials_per_cell=trials, ratio_variant=chosen,
        ratios_by_variant=by_variant, safety_normal_limit_N=safety.normal_N,
        safety_shear_limit_N=safety.shear_N, safety_torque_limit_Nm=safety.torque_Nm,
        joint_sensor=scenario.station.arm.joint_sensor, trial_variation=scenario.variation,
        heuristic_force_gain_N_per_mm=1e-3 * gains[0],
        world=world_summary(scenarios[0].station), worlds=drawn or None)


def cell_row(algorithm: str, variant: str, target: float, cell: list[Trial],
             method: str | None = None, start: str | None = None) -> CellRow:
    """One row of Table 4.2: means and sample deviations over a cell's trials."""
    def stat(name):
        values = np.array([getattr(r, name) for r in cell], dtype=float)
        return float(values.mean()), float(values.std(ddof=1)) if len(values) > 1 else 0.0

    n_mean, n_std = stat("iterations")
    c_mean, c_std = stat("correction_share_percent")
    f_mean, f_std = stat("normal_force_increment_N")
    d_mean, d_std = stat("duration_s")
    final_mean, final_std = stat("final_normal_force_N")
    shear_mean, shear_std = stat("peak_abs_shear_N")
    succeeded = [r.succeeded for r in cell]
    return CellRow(
        algorithm=algorithm, variant=variant, method=method or variant, start=start,
        target_increment_N=target, kalman_updates_mean=stat("kalman_updates")[0],
        normal_force_increment_N=f_mean, normal_force_increment_std_N=f_std,
        iterations_mean=n_mean, iterations_std=n_std,
        correction_share_percent_mean=c_mean, correction_share_percent_std=c_std,
        duration_s_mean=d_mean, duration_s_std=d_std,
        final_normal_force_N_mean=final_mean, final_normal_force_N_std=final_std,
        peak_abs_shear_N=max(r.peak_abs_shear_N for r in cell),
        peak_abs_shear_N_mean=shear_mean, peak_abs_shear_N_std=shear_std,
        peak_abs_torque_Nm=max(r.peak_abs_torque_Nm for r in cell),
        trials=len(cell), success_rate=float(np.mean(succeeded)),
        all_succeeded=all(succeeded),
        failures=sorted({r.failure_reason for r in cell if not r.succeeded}))


def ratios_at_1N(rows: list[CellRow], variant: str) -> RatiosAt1N:
    """Heuristic over stiffness-based (``variant``) at the cells nearest 1 N: iterations and
    time (duration means), or None where a cell has a failed trial (a failed run's count
    and duration are not the cost of a clamping)."""
    def nearest(algorithm, name):
        candidates = [r for r in rows if r.algorithm == algorithm and r.method == name]
        return min(candidates, key=lambda r: abs(r.normal_force_increment_N - 1.0))
    heuristic, stiffness = nearest("heuristic", "as_written"), nearest("stiffness", variant)
    valid = heuristic.all_succeeded and stiffness.all_succeeded
    return RatiosAt1N(
        iteration_ratio_at_1N=heuristic.iterations_mean / stiffness.iterations_mean
        if valid else None,
        time_ratio_at_1N=heuristic.duration_s_mean / stiffness.duration_s_mean
        if valid else None,
        heuristic_increment_N=heuristic.normal_force_increment_N,
        stiffness_increment_N=stiffness.normal_force_increment_N, all_succeeded=valid)


def threshold_procedure(scenario: Scenario, trials: int | None = None) -> ThresholdProcedure:
    """Section 4.1.2: move each joint by the smallest command from the initial pose (and
    back), and average the resulting |F_x| and |T_y| over ``trials`` seeded trials (default
    ``compare.threshold_trials``), each move held ``compare.threshold_settle_s``.

    Returns per-joint means and the thresholds: the largest per-joint mean, so that after
    any single minimum move a correction can land inside the band."""
    trials = scenario.compare.threshold_trials if trials is None else trials
    settle_s = scenario.compare.threshold_settle_s
    eps = scenario.station.arm.min_joint_move_rad
    station_cfg = scenario.station
    shear = np.zeros((trials, 3))
    torque = np.zeros((trials, 3))
    for k in range(trials):
        builder = DiagramBuilder()
        station = MakeClampStation(station_cfg)
        builder.AddNamedSystem("station", station.diagram)
        q0 = station.initial_joint_angles
        start = scenario.compare.threshold_start_s
        times, knots = [0.0], [q0]
        for i in range(3):
            moved = q0.copy()
            moved[i] += eps
            t = start + 2 * i * settle_s
            times += [t, t + settle_s]
            knots += [moved, q0]
        times.append(times[-1] + settle_s)
        knots.append(q0)
        source = builder.AddNamedSystem("probe_moves", TrajectorySource(
            PiecewisePolynomial.ZeroOrderHold(times, np.column_stack(knots))))
        builder.Connect(source.get_output_port(), station.diagram.GetInputPort("joint_position_command"))
        logger = LogVectorOutput(station.diagram.GetOutputPort("wrench_measured"), builder,
                                 station_cfg.arm.command_period_s)
        diagram = builder.Build()
        simulator = Simulator(diagram)
        station.set_initial_state(simulator.get_mutable_context(), seed=station_cfg.sensor.seed + k)
        simulator.AdvanceTo(times[-1])
        log = logger.FindLog(simulator.get_context())
        t, w = log.sample_times(), log.data().T
        for i in range(3):
            before = w[np.argmin(np.abs(t - (start + 2 * i * settle_s - 0.02)))]
            after = w[np.argmin(np.abs(t - (start + (2 * i + 1) * settle_s - 0.02)))]
            shear[k, i] = abs(after[1] - before[1])
            torque[k, i] = abs(after[2] - before[2])
    return ThresholdProcedure(per_joint_shear_N=shear.mean(axis=0).tolist(),
                              per_joint_torque_Nm=torque.mean(axis=0).tolist(),
                              shear_threshold_N=float(shear.mean(axis=0).max()),
                              torque_threshold_Nm=float(torque.mean(axis=0).max()), trials=trials)


def example_trials(scenario: Scenario, summary: CampaignSummary
                   ) -> list[tuple[CellRow, Trial, InteractionResult]]:
    """Figs. 4.4 and 4.5: for each method, the cell nearest 1 N and, in it, the trial whose
    iteration count is nearest the cell's mean, rerun on its seed (the same run).  Returns
    (row, trial, result) per method in ``CAMPAIGN_SETUPS`` order."""
    examples = []
    for algorithm, variant, start, probes in CAMPAIGN_SETUPS:
        key = cell_key(algorithm, variant, start, probes)
        row = min((r for r in summary.rows if r.method == key),
                  key=lambda r: abs(r.normal_force_increment_N - 1.0))
        cell = [t for t in summary.trials if t.method == key
                and t.target_increment_N == row.target_increment_N]
        closest = min(cell, key=lambda t: abs(t.iterations - row.iterations_mean))
        config = configured(scenario, algorithm, closest.increment, variant, start, probes)
        examples.append((row, closest, run_interaction(
            config, algorithm, seed=closest.seed,
            reference="every" if interaction(algorithm).estimates_stiffness else "none")))
    return examples
