"""The robot and the sensor as their makers document them: what each documented behaviour
does to the figures (``drake-clamp fidelity``).

Each effect of ``EFFECTS`` is a behaviour of the Kinova arm's interface or the ATI sensor,
with its source and sizes.  The study runs the same measurements on:

* ``ideal``: the station with every effect off (perfect 100 Hz streaming, no velocity
  deadband, no joint friction, exact encoders, an exact and noise-free F/T sensor);
* each effect alone on that station, at its documented size (where a document gives one)
  and at two other sizes;
* ``defaults``: the station as shipped, every documented effect at its documented size and
  every assumed one off (``Scenario()``);
* ``all``: the defaults plus every assumed effect at its middle size;
* with ``worlds`` > 0, the ``defaults`` row again on each of that many drawn worlds
  (``station.world.tolerances: published``, world seeds 1, 2, ...): its key figures' mean
  and spread over them (``defaults_over_worlds``) beside the scenario's own world (the
  zero-tolerance one by default).

On each: the chapter-3 learning run and its LOESS map replayed at the learned location, and
a GP map from four stiffness-based measurements replayed at 355 mm, tracked and pure
feed-forward, at every speed of the grid (a velocity deadband spoils slow replays and spares
fast ones, so a sweep may not stop at its first failure), each judged under our limits and
the thesis's (``sensitivity.replay_speed_limits``); the heuristic's iterations in Table 4.2's cell nearest
1 N (``heuristic_trials`` seeded trials); and section 4.1.2's threshold procedure.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from drake_clamp.errors import UserError
from drake_clamp.experiments.campaign import LOCAL, Backend, run_tasks
from drake_clamp.experiments.chapter4 import (HEURISTIC_INCREMENTS_N, ThresholdProcedure,
                                              increment_force_changes, threshold_procedure, trial)
from drake_clamp.experiments.interaction import run_interaction
from drake_clamp.experiments.results import Result
from drake_clamp.experiments.sensitivity import (GP_LOCATIONS_M, SPEEDS, SpeedSweep,
                                                 replay_speed_limits)
from drake_clamp.scenario import ArmConfig, Scenario, SensorConfig, with_overrides
from drake_clamp.experiments.unmeasured import require_unmeasured
from drake_clamp.scenario.world import world_summary

# The documented sizes the effects scale: the shipped defaults (see ``ArmConfig`` and
# ``SensorConfig`` for their sources).
_ARM, _SENSOR = ArmConfig(), SensorConfig()
KA58_TO_KA75_COUNTS = _ARM.encoder_counts_per_turn[2] / _ARM.encoder_counts_per_turn[0]


@dataclass(frozen=True)
class Effect:
    """One documented behaviour: ``sizes`` (the documented one first, if a document gives
    one) in ``unit``; ``off`` the size that removes it; ``fields(size)`` the scenario fields
    that set it (dotted names, for ``with_overrides``; ``apply`` makes the variant);
    ``size_of(scenario)`` reads it back."""

    name: str
    what: str
    source: str  # the document, or "assumption"
    unit: str
    documented: float | None
    sizes: tuple[float, ...]
    off: float
    fields: Callable[[float], dict]
    size_of: Callable[[Scenario], float]

    def apply(self, scenario: Scenario, size: float) -> Scenario:
        """A validated copy of ``scenario`` with this effect at ``size``."""
        return with_overrides(scenario, self.fields(size), where=f"{self.name} at {size:g}, with")

    def as_dict(self) -> dict:
        """Its JSON (``fidelity.json``'s ``effect_details``): all but the field setters."""
        return {"effect": self.name, "what": self.what, "source": self.source, "unit": self.unit,
                "documented": self.documented, "sizes": list(self.sizes), "off": self.off}


def _streaming(hz):
    return {"station.arm.command_streaming_rate_hz": hz}


def _deadband(v):
    return {"station.arm.velocity_deadband_rad_per_s": v}


def _friction(coulomb):
    # The KA-58 of the wrist is the smaller actuator (half the rated torque of the
    # KA-75+), so half the friction; viscous: a fifth of the Coulomb level per rad/s.
    return {"station.arm.joint_coulomb_friction_Nm": [coulomb, coulomb, coulomb / 2],
            "station.arm.joint_viscous_friction_Nm_s_per_rad":
                [0.2 * coulomb, 0.2 * coulomb, 0.1 * coulomb]}


def _encoder(counts):
    return {"station.arm.encoder_counts_per_turn":
            [counts, counts, counts * KA58_TO_KA75_COUNTS] if counts > 0 else [0.0, 0.0, 0.0]}


def _calibration(factor):
    return {"station.sensor.accuracy_95_fraction": factor * np.array(_SENSOR.accuracy_95_fraction)}


def _ft_noise(factor):
    return {"station.sensor.resolution": factor * np.array(_SENSOR.resolution)}


EFFECTS = (
    Effect("command_streaming",
           "commands streamed at this rate into the arm's 10 ms cycle and 2000-entry buffer: "
           "slower leaves cycles without motion, faster queues motion after the stream stops",
           "kinova-ros README (velocity control: 100 Hz required, 2000-entry buffer)",
           "Hz", 100.0, (100.0, 90.0, 110.0), 100.0, _streaming,
           lambda s: s.station.arm.command_streaming_rate_hz),
    Effect("velocity_deadband",
           "joint velocity commands below this produce no motion",
           "assumption (kinova-ros issue 205 reports 0.03 m/s and 0.2 rad/s for Cartesian "
           "commands; no joint-level figure is published)",
           "rad/s", None, (0.002, 0.005, 0.02), 0.0, _deadband,
           lambda s: s.station.arm.velocity_deadband_rad_per_s),
    Effect("joint_friction",
           "harmonic-drive Coulomb friction (wrist half), breakaway 1.5x, Stribeck 0.01 rad/s, "
           "viscous 0.2 N m s/rad per N m, uncompensated by the servo",
           "assumption (kinova-ros issue 423 reports friction's effect, not its size)",
           "N m", None, (0.1, 0.3, 1.0), 0.0, _friction,
           lambda s: s.station.arm.joint_coulomb_friction_Nm[0]),
    Effect("encoder_resolution",
           "joint position sensor counts per turn (KA-75+; the KA-58 wrist in proportion)",
           "kinova-ros issue 243 (3,686,400 counts per turn on the KA-75+, 2,534,400 on the KA-58)",
           "counts/turn", _ARM.encoder_counts_per_turn[0],
           (_ARM.encoder_counts_per_turn[0], 65536.0, 4096.0), 0.0, _encoder,
           lambda s: s.station.arm.encoder_counts_per_turn[0]),
    Effect("ft_calibration_error",
           "a per-sensor calibration error, held over the campaign, as a multiple of ATI's "
           "accuracy (1.00/1.25/1.50% of full scale at 95%)",
           "ATI Mini45 specification (SI-145-5), thesis 4.1.1",
           "x accuracy", 1.0, (1.0, 0.5, 2.0), 0.0, _calibration,
           lambda s: s.station.sensor.accuracy_95_fraction[0] / _SENSOR.accuracy_95_fraction[0]),
    Effect("ft_noise",
           "white noise (and the tare's share of it) as a multiple of ATI's resolution "
           "(1/16 N, 1/16 N, 1/752 N m)",
           "ATI Mini45 specification (SI-145-5)",
           "x resolution", 1.0, (1.0, 0.5, 2.0), 0.0, _ft_noise,
           lambda s: s.station.sensor.resolution[0] / _SENSOR.resolution[0]),
)
EFFECT_NAMES = tuple(e.name for e in EFFECTS)


def effect(name: str) -> Effect:
    return next(e for e in EFFECTS if e.name == name)


def ideal(scenario: Scenario) -> Scenario:
    """A copy of ``scenario`` with every effect off."""
    off = {name: value for e in EFFECTS for name, value in e.fields(e.off).items()}
    return with_overrides(scenario, off, where="with every effect off:")


@dataclass(frozen=True)
class DefaultEffect(Result):
    """An effect that is on in a scenario: its name, ``size`` (in ``unit``) and ``source``."""

    effect: str
    size: float
    unit: str
    source: str


def defaults(scenario: Scenario | None = None) -> list[DefaultEffect]:
    """The effects that are on in ``scenario`` (default ``Scenario()``), with their sizes:
    for the shipped defaults, exactly the documented ones at their documented sizes."""
    scenario = scenario or Scenario()
    return [DefaultEffect(e.name, e.size_of(scenario), e.unit, e.source)
            for e in EFFECTS
            if e.size_of(scenario) != e.off or (e.documented is not None
                                                and e.size_of(scenario) == e.documented)]


def study_cases(scenario: Scenario, names=EFFECT_NAMES) -> list[tuple[str, float | None, Scenario]]:
    """(effect, size, scenario) of every row: ``ideal``, each effect in ``names`` alone at
    each of its sizes, ``defaults`` (``scenario`` itself) and ``all`` (the defaults plus
    every assumed effect in ``names`` at its middle size; left out when ``names`` holds no
    assumed effect, where it would be the defaults row again)."""
    base = ideal(scenario)
    cases = [("ideal", None, base)]
    for e in EFFECTS:
        if e.name in names:
            cases += [(e.name, size, e.apply(base, size)) for size in e.sizes]
    cases.append(("defaults", None, scenario))
    assumed = {name: value for e in EFFECTS if e.documented is None and e.name in names
               for name, value in e.fields(e.sizes[1]).items()}
    if assumed:
        cases.append(("all", None, with_overrides(
            scenario, assumed, where="with every assumed effect at its middle size:")))
    return cases


@dataclass(frozen=True)
class HeuristicAt1N(Result):
    """Table 4.2's heuristic cell nearest 1 N: its ``target_increment_N`` (N), the trials'
    mean ``normal_force_increment_N`` (N per step), their ``iterations`` (steps) and mean
    (None unless every trial succeeded), and the failed trials' reasons."""

    target_increment_N: float
    normal_force_increment_N: float
    iterations_mean: float | None
    iterations: list[int]
    all_succeeded: bool
    failure_reasons: list[str]


@dataclass(frozen=True)
class LearningRun(Result):
    """A row's chapter-3 learning run: whether it ``succeeded``, its ``iterations`` (steps),
    ``duration_s`` (s) and final F_z (N, tool frame)."""

    succeeded: bool
    iterations: int
    duration_s: float
    final_normal_force_N: float


@dataclass(frozen=True)
class FidelityRow(Result):
    """One case of the study: the ``effect`` (or ``ideal``, ``defaults``, ``all``) at
    ``size`` in ``unit`` (None for a whole-station row), its ``source``, whether the size is
    the ``documented`` one; the learning run; the sweeps at the learned and the unmeasured
    location (tracked, with feed-forward under each); whether every GP measurement
    succeeded; the heuristic at about 1 N and the threshold procedure (N, N m).  The JSON
    repeats the sweeps' fastest speeds, the heuristic's mean iterations and the thresholds
    at its top level."""

    effect: str
    size: float | None
    unit: str | None
    source: str
    documented: bool
    learning: LearningRun
    learned_location: SpeedSweep
    unmeasured_location: SpeedSweep
    gp_measurements_succeeded: bool
    heuristic_at_1N: HeuristicAt1N
    threshold_procedure: ThresholdProcedure

    def as_dict(self) -> dict:
        chapter3, chapter5 = self.learned_location, self.unmeasured_location
        return {
            "effect": self.effect, "size": self.size, "unit": self.unit, "source": self.source,
            "documented": self.documented,
            "fastest_acceptable_speed": chapter3.fastest_acceptable_speed,
            "fastest_acceptable_speed_thesis_limits": chapter3.fastest_acceptable_speed_thesis_limits,
            "fastest_acceptable_speed_feedforward": chapter3.feedforward_only.fastest_acceptable_speed,
            "fastest_acceptable_speed_feedforward_thesis_limits":
                chapter3.feedforward_only.fastest_acceptable_speed_thesis_limits,
            "fastest_acceptable_speed_unmeasured": chapter5.fastest_acceptable_speed,
            "fastest_acceptable_speed_unmeasured_feedforward":
                chapter5.feedforward_only.fastest_acceptable_speed,
            "heuristic_iterations_at_1N": self.heuristic_at_1N.iterations_mean,
            "heuristic_at_1N": self.heuristic_at_1N.as_dict(),
            "learning": self.learning.as_dict(),
            "shear_threshold_N": self.threshold_procedure.shear_threshold_N,
            "torque_threshold_Nm": self.threshold_procedure.torque_threshold_Nm,
            "threshold_procedure": self.threshold_procedure.as_dict(),
            "learned_location": chapter3.as_dict(), "unmeasured_location": chapter5.as_dict(),
            "gp_measurements_succeeded": self.gp_measurements_succeeded}


@dataclass(frozen=True)
class ThesisFigures(Result):
    """The thesis's hardware figures the study is read against: the fastest acceptable
    replay at the learned location and the fastest speed it tried at the unmeasured one
    (speed factors), the heuristic's iterations at 1.03 N (steps) and the thresholds (N,
    N m)."""

    fastest_acceptable_speed_learned: int = 3
    fastest_speed_tried_unmeasured: int = 8
    heuristic_iterations_at_1N: float = 47.42
    shear_threshold_N: float = 7.5
    torque_threshold_Nm: float = 0.15


@dataclass(frozen=True)
class FidelitySummary(Result):
    """The fidelity study (``fidelity.json``): its ``rows``; ``effect_details`` every
    effect (the JSON also lists their names as ``effects``); ``defaults`` the effects on by
    default, with their sizes; the ``speeds`` grid (speed factors), the GP's
    ``gp_locations_m`` (m), ``heuristic_trials`` and ``threshold_trials`` per row; the
    ``thesis``'s figures.  ``commands.fidelity`` adds ``wall_time_s`` (s) and ``backend``."""

    rows: list[FidelityRow]
    effect_details: tuple[Effect, ...]
    defaults: list[DefaultEffect]
    speeds: list[float]
    gp_locations_m: list[float]
    heuristic_trials: int
    threshold_trials: int
    thesis: ThesisFigures = field(default_factory=ThesisFigures)
    wall_time_s: float | None = None
    backend: str | None = None
    defaults_by_world: list[FidelityRow] | None = None  # the defaults row on each drawn world
    worlds: list[dict] | None = None  # those worlds (``world_summary``)

    def as_dict(self) -> dict:
        out = {"rows": [row.as_dict() for row in self.rows],
               "effects": [e.name for e in self.effect_details],
               "effect_details": [e.as_dict() for e in self.effect_details],
               "defaults": [d.as_dict() for d in self.defaults], "speeds": self.speeds,
               "gp_locations_m": self.gp_locations_m, "heuristic_trials": self.heuristic_trials,
               "threshold_trials": self.threshold_trials, "thesis": self.thesis.as_dict()}
        out.update({name: getattr(self, name) for name in ("wall_time_s", "backend")
                    if getattr(self, name) is not None})
        own = next((row for row in self.rows if row.effect == "defaults"), None)
        if self.defaults_by_world:
            out["worlds"] = self.worlds
            out["defaults_by_world"] = [row.as_dict() for row in self.defaults_by_world]
            out["defaults_over_worlds"] = defaults_over_worlds(own, self.defaults_by_world)
        return out


# The defaults row's figures taken over worlds (``FidelityRow.as_dict`` keys).
OVER_WORLD_FIGURES = ("fastest_acceptable_speed", "fastest_acceptable_speed_thesis_limits",
                      "fastest_acceptable_speed_feedforward",
                      "fastest_acceptable_speed_unmeasured",
                      "fastest_acceptable_speed_unmeasured_feedforward",
                      "heuristic_iterations_at_1N", "shear_threshold_N", "torque_threshold_Nm")


def defaults_over_worlds(own: FidelityRow | None, by_world: list[FidelityRow]) -> dict:
    """Per figure of ``OVER_WORLD_FIGURES``: ``by_world`` (None where a world had none: no
    acceptable speed, a failed heuristic trial), the ``mean``, ``std`` (population),
    ``min`` and ``max`` of the worlds that had one (None if none did), how many had
    ``none``, and the scenario's own world's (``own_world``)."""
    out = {}
    for name in OVER_WORLD_FIGURES:
        values = [row.as_dict()[name] for row in by_world]
        have = np.array([v for v in values if v is not None], dtype=float)
        out[name] = {"by_world": values, "none": len(values) - len(have),
                     "own_world": None if own is None else own.as_dict()[name],
                     **({k: None for k in ("mean", "std", "min", "max")} if not len(have) else
                        {"mean": float(have.mean()), "std": float(have.std()),
                         "min": float(have.min()), "max": float(have.max())})}
    return out


def heuristic_at_1N(scenario: Scenario, learned, trials: int) -> HeuristicAt1N:
    """Table 4.2's heuristic cell nearest 1 N (1.03 N): dz from the learning run's mean
    dF_z per metre of its own dz; ``trials`` seeded trials."""
    changes = increment_force_changes(learned.log)
    gain = float(np.mean(changes)) / scenario.heuristic.increment_m
    target = min(HEURISTIC_INCREMENTS_N, key=lambda f: abs(f - 1.0))
    runs = [trial(scenario, "heuristic", target / gain, seed) for seed in range(trials)]
    ok = all(r.succeeded for r in runs)
    return HeuristicAt1N(
        target_increment_N=target,
        normal_force_increment_N=float(np.mean([r.normal_force_increment_N for r in runs])),
        iterations_mean=float(np.mean([r.iterations for r in runs])) if ok else None,
        iterations=[r.iterations for r in runs], all_succeeded=ok,
        failure_reasons=[r.failure_reason for r in runs if not r.succeeded])


def study_row(effect_name: str, size, scenario: Scenario, heuristic_trials: int,
              threshold_trials: int) -> FidelityRow:
    """Every figure of one row (see the module)."""
    learned = run_interaction(scenario, "heuristic")
    limits = replay_speed_limits(scenario, learned, whole_grid=True)
    heuristic = heuristic_at_1N(scenario, learned, heuristic_trials)
    thresholds = threshold_procedure(scenario, threshold_trials)
    e = effect(effect_name) if effect_name in EFFECT_NAMES else None  # None: a whole-station row
    summary = learned.summary
    return FidelityRow(
        effect=effect_name, size=size, unit=e.unit if e else None,
        source=e.source if e else ("the station's defaults" if effect_name == "defaults"
                                   else "every effect off" if effect_name == "ideal"
                                   else "the defaults and every assumption at its middle size"),
        documented=bool(e is not None and e.documented == size),
        learning=LearningRun(summary.succeeded, summary.iterations, summary.duration_s,
                             summary.final_normal_force_N),
        learned_location=limits.learned_location, unmeasured_location=limits.unmeasured_location,
        gp_measurements_succeeded=limits.gp_measurements_succeeded,
        heuristic_at_1N=heuristic, threshold_procedure=thresholds)


def fidelity_study(scenario: Scenario, names=EFFECT_NAMES, heuristic_trials: int = 3,
                   threshold_trials: int | None = None, backend: Backend = LOCAL,
                   worlds: int = 0) -> FidelitySummary:
    """Every row of ``study_cases`` on ``backend`` (one row a task), with every effect, the
    effects on by default and what was swept; with ``worlds``, the defaults row on each of
    that many drawn worlds too (world seeds 1 .. ``worlds``)."""
    unknown = [n for n in names if n not in EFFECT_NAMES]
    if unknown:
        raise UserError(f"unknown effect(s) {', '.join(unknown)}; known: {', '.join(EFFECT_NAMES)}")
    threshold_trials = scenario.compare.threshold_trials if threshold_trials is None else threshold_trials
    require_unmeasured(GP_LOCATIONS_M, scenario.pose_map.replay_location_m,
                       "the fidelity study's unmeasured-location sweep")  # before anything runs
    cases = study_cases(scenario, names)
    drawn = [with_overrides(scenario, {"station.world.tolerances": "published",
                                       "station.world.seed": k}, where=f"world {k}")
             for k in range(1, worlds + 1)]
    cases += [("defaults", None, w) for w in drawn]
    rows = run_tasks(study_row, [(name, size, s, heuristic_trials, threshold_trials)
                                 for name, size, s in cases], backend, "fidelity rows")
    own, on_worlds = rows[:len(rows) - len(drawn)], rows[len(rows) - len(drawn):]
    return FidelitySummary(rows=own, effect_details=EFFECTS, defaults=defaults(scenario),
                           speeds=list(SPEEDS), gp_locations_m=list(GP_LOCATIONS_M),
                           heuristic_trials=heuristic_trials, threshold_trials=threshold_trials,
                           defaults_by_world=on_worlds or None,
                           worlds=[world_summary(w.station) for w in drawn] or None)
