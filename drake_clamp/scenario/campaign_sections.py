"""The campaigns' sections of a scenario: what ``drake-clamp demo`` runs, the control
comparison, chapter 4's comparison and threshold procedure, the variation from trial to
trial, and the Meshcat views.
"""


# no "from __future__ import annotations": Drake's YAML reads the real types
from dataclasses import dataclass

from drake_clamp.scenario.fields import (PER_CHANNEL, ScenarioError, flag, integer,
                                         non_negative, positive)
from drake_clamp.scenario.station_sections import after_tare

@dataclass
class DemoConfig:
    """What ``drake-clamp demo`` runs of the campaigns: ``compare_trials`` seeded trials per
    cell of the chapter-4 comparison (``--full`` runs the thesis's 7), at the
    ``compare_cells`` increments per method nearest 1 N (of Table 4.2's six), on ``jobs``
    processes; the control comparison at ``control_speeds`` only (``control.speeds`` for
    ``drake-clamp compare-control``).  ``compare_worlds``: the drawn worlds the chapter-4
    campaign also runs (``compare.worlds`` for ``--full``), 3, the fewest that give a spread;
    ``compare_world_trials``: trials per cell on each of them (``compare.trials`` for
    ``--full``), 1, with only the cells nearest 1 N (``compare.world_cells_per_method``):
    the three worlds then add about a third to the short campaign's time (docs/chapter4.md
    gives the cost).  The control comparison runs on ``control_seeds`` held-out trials on
    the training world and on each of ``control_worlds`` drawn worlds.  Its cost is set by the simulated
    time: an interaction to 10 N about 100 s, a sweep at 1x, 4x and 16x about 140 s, at 4x
    and 16x about 40 s; 1 seed on 1 + 3 worlds at 4x and 16x is about 3,800 s of simulated
    time, against the 5,600 s of the previous demo's 3 seeds on one world at 1x, 4x and
    16x (4 worlds at 1x, 4x and 16x would be 7,400 s).  So the demo's success rates are
    each 0 or 1 per world, and their spread is over the worlds.  Chapter 5 runs on the zero
    world and the first ``pose_map_worlds`` of ``pose_map.world_seeds`` (2: three worlds in
    all, the fewest that give a spread), without learning about the other priors
    (``pose_map.compare_priors`` off; ``--full`` runs the pose-map command's own settings)."""

    compare_trials: int = integer(2, minimum=2, why="a standard deviation needs two trials")
    compare_cells: int = integer(6, minimum=1, maximum=6, why="Table 4.2 has six increments per method")
    compare_worlds: int = integer(3, minimum=0)
    compare_world_trials: int = integer(1, minimum=1)
    jobs: int = integer(2, minimum=1)
    control_speeds: list[float] = positive(factory=lambda: [4.0, 16.0],
                                           at_least_one="speed factor")
    control_seeds: int = integer(1, minimum=1)
    control_worlds: int = integer(3, minimum=0)
    pose_map_worlds: int = integer(2, minimum=0)


@dataclass
class ControlConfig:
    """The comparison with what practitioners use (``drake-clamp compare-control``,
    ``drake_clamp.experiments.control``).

    ``speeds``: the speed factors each swept method (map, admittance, map + admittance) is
    run at, in order, until one is unacceptable; s means a force profile of (the case's 1x
    duration) / s.  Doubling from 1x to 128x brackets the replays' fastest (64x at X_w) and
    the time-optimal bound of the map's joint path (about 120x the learning run's time).
    ``seeds``: how many seeded trials (sensor noise and trial variation, seeds
    ``station.sensor.seed`` + 0, 1, ...) every method runs on every case, for its success
    rate; 3 by default, the fewest that say more than "it worked once" at a cost the demo
    can carry (the demo runs the same count).
    ``evaluation_first_seed``: the first evaluation trial's seed (seeds
    ``evaluation_first_seed`` + 0, 1, ...); 100, far from the trials the maps are learned
    on (``station.sensor.seed`` + 0 .. J-1); a scenario that makes the two overlap is
    refused (``experiments.control.evaluation_seeds``).
    ``worlds``: how many drawn worlds (``station.world.tolerances: published``, world seeds
    ``first_world_seed`` + 0, 1, ...) every method is evaluated on besides the scenario's
    own world, with the maps learned on the scenario's own world (0: its world only); 3, the
    fewest with a spread.  ``first_world_seed``: 1; a drawn world that is the training world
    (the scenario's own, when it is drawn) is refused.
    """

    speeds: list[float] = positive(factory=lambda: [1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0, 128.0],
                                   at_least_one="speed factor")
    seeds: int = integer(3, minimum=1, why="a success rate needs at least one seeded trial")
    evaluation_first_seed: int = integer(100, minimum=0)
    worlds: int = integer(3, minimum=0)
    first_world_seed: int = integer(1, minimum=0)


@dataclass
class CompareConfig:
    """The chapter-4 comparison (``drake-clamp compare-stiffness``, Table 4.2) and its
    threshold procedure (section 4.1.2).

    ``trials``: seeded trials per cell of Table 4.2 (a count); the thesis's 7.  At least 2,
    for a standard deviation.  ``cells_per_method``: how many of Table 4.2's increments per
    method are run (a count, 1 to 6); all six by default, as in the thesis.
    ``threshold_trials``: trials of the threshold procedure of section 4.1.2 (a count); 5,
    the thesis's.  ``worlds``: how many drawn worlds (``station.world.tolerances:
    published``, world seeds 1, 2, ...) the campaign runs besides the zero-tolerance world
    (``tolerances: none``), for the ratios' mean and spread over worlds; 5.  0 runs the
    scenario's own world only, as before.  ``world_cells_per_method``: how many increments
    per method nearest 1 N each drawn world runs (1 to 6); 1, the cells the ratios at 1 N
    are taken from (the zero-tolerance world runs ``cells_per_method``).
    ``threshold_settle_s``: how long, s, the procedure waits after each
    minimum joint move before it reads the sensor; 1.5 s, longer than an interaction's
    1.2 s ``settle_s`` so that the reading is of the settled wrench it measures.
    ``threshold_start_s``: when the procedure starts, s of simulated time; 0.3 s, 0.2 s after
    the sensor's tare, which it must follow.
    """

    trials: int = integer(7, minimum=2, why="a standard deviation needs two trials")
    cells_per_method: int = integer(6, minimum=1, maximum=6, why="Table 4.2 has six increments per method")
    worlds: int = integer(5, minimum=0)
    world_cells_per_method: int = integer(1, minimum=1, maximum=6,
                                          why="Table 4.2 has six increments per method")
    threshold_trials: int = integer(5, minimum=1)
    threshold_settle_s: float = positive(1.5)
    threshold_start_s: float = non_negative(0.3)

    def check(self, scenario, prefix: str) -> None:
        after_tare(scenario, f"{prefix}threshold_start_s", self.threshold_start_s)


@dataclass
class VisualizationConfig:
    """What the Meshcat views record (``--meshcat``).

    ``recording_fps``: the frame rate of a Meshcat recording, frames per s of simulated
    time; 16 is smooth enough for the arm's slow moves (a move lasts 0.3 s or more) and
    keeps the recording of a several-minute interaction small enough for a browser.
    """

    recording_fps: float = positive(16.0)


@dataclass
class TrialVariationConfig:
    """What makes one trial differ from the next, each from a named physical source, drawn
    from the trial's seed (``drake_clamp.station.variation``).  A real cell never repeats
    exactly; identical simulated trials would claim a robustness that was never tested.

    * ``contact_location_tolerance_m``: the guide is re-clamped on the beam between trials,
      and the tool seated on it, within +/- this (uniform) of the nominal X_w.  0.5 mm is
      our assumption: a guide set by hand against a scale with millimetre marks.
    * ``min_joint_move_spread_rad``: the minimum-move deadband of each joint (appendix B:
      "approximately +/- 0.005 rad") is drawn uniform within +/- this of
      ``station.arm.min_joint_move_rad``: backlash and stiction differ from joint to joint
      and from day to day.  1 mrad (20%) is our assumption, the resolution to which
      appendix B's figures give the deadband.
    * ``ft_drift_std_per_s``: after the tare, the F/T offset drifts at a constant rate per
      channel [F_z N/s, F_x N/s, T_y N m/s], drawn Gaussian with this standard deviation.
      Our assumption: 2 mN/s and 20 uN m/s, a strain-gauge sensor's thermal drift for a few
      tenths of a kelvin of warming over a two-minute run (0.2 N, 2 mN m over 100 s).

    ``enabled: false`` (or the CLI's ``--no-variation``) gives trials that differ
    only by the sensor noise, for debugging.  Replays run on the nominal station.
    """

    enabled: bool = flag(True)
    contact_location_tolerance_m: float = non_negative(0.0005)
    min_joint_move_spread_rad: float = non_negative(0.001)
    ft_drift_std_per_s: list[float] = non_negative(
        factory=lambda: [0.002, 0.002, 2e-5], length3=PER_CHANNEL)

    def check(self, scenario, prefix: str) -> None:
        min_move = scenario.station.arm.min_joint_move_rad
        if self.min_joint_move_spread_rad > min_move:
            raise ScenarioError(f"{prefix}min_joint_move_spread_rad",
                                f"must not exceed station.arm.min_joint_move_rad = {min_move} "
                                f"(got {self.min_joint_move_spread_rad})")


