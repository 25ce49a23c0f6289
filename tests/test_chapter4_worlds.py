"""Table 4.2 over worlds: the ratios at 1 N are each drawn world's own and their mean, the
worlds are distinct draws of the same nominal scenario, and a campaign over them really runs
on different physics (while its zero-tolerance world is today's station)."""

import json

import numpy as np
import pytest

from drake_clamp.experiments.campaign import Backend
from drake_clamp.experiments.chapter4 import (CampaignSummary, Trial, WorldCampaign, _table,
                                              campaign, cell_key, ratios_at_1N, spread, trial,
                                              world_scenarios)
from drake_clamp.methods import CAMPAIGN_SETUPS
from drake_clamp.report.markdown import worlds_markdown
from drake_clamp.scenario import Scenario, with_overrides
from drake_clamp.scenario.world import draw_world
from drake_clamp.station.variation import nominal_draw

SHORT = {"heuristic.target_normal_force_N": 2.0, "heuristic.settle_s": 0.8,
         "stiffness.target_normal_force_N": 2.0, "stiffness.settle_s": 0.8}


def _trial(method, seed, iterations, duration_s, succeeded=True, target=1.03):
    return Trial(algorithm="heuristic" if method == "as_written" else "stiffness",
                 variant=method, method=method, seed=seed, increment=1.0, kalman_updates=0,
                 start=None, normal_force_increment_N=1.0, iterations=iterations,
                 corrections=1, correction_share_percent=10.0, succeeded=succeeded,
                 failure_reason="" if succeeded else "shear force over its safety limit",
                 final_normal_force_N=10.1, final_abs_shear_N=1.0, final_abs_torque_Nm=0.01,
                 peak_abs_shear_N=5.0, peak_abs_torque_Nm=0.1, duration_s=duration_s,
                 trial_variation=nominal_draw(Scenario().station), target_increment_N=target)


def _world(heuristic, stiffness, failed=False):
    """The five setups' cells, one trial each: the heuristic's (N_i, s), every stiffness
    setup's (N_i, s); ``failed``: the default setup's trial fails."""
    cells, trials = [], []
    for setup in CAMPAIGN_SETUPS:
        key = cell_key(*setup)
        n, d = heuristic if key == "as_written" else stiffness
        trials.append(_trial(key, 0, n, d, succeeded=not (failed and key == "synchronized_6_probes")))
        cells.append((setup, 1.0, 1.03))
    return _table(cells, trials) + (trials,)


def test_the_ratios_by_world_are_each_worlds_own_and_the_top_level_is_their_mean():
    scenario = Scenario()
    rows, by_variant, trials = _world((40, 100.0), (10, 20.0))  # 4x, 5x on the zero world
    worlds = []
    for seed, (h, k, failed) in enumerate([((60, 90.0), (10, 30.0), False),   # 6x, 3x
                                           ((30, 60.0), (10, 20.0), False),   # 3x, 3x
                                           ((50, 50.0), (10, 10.0), True)],   # failed: None
                                          start=1):
        w_rows, w_ratios, w_trials = _world(h, k, failed)
        worlds.append(WorldCampaign({"tolerances": "published", "seed": seed, "parameters": {}},
                                    w_rows, w_ratios, 0.9, w_trials))
    safety = scenario.safety
    summary = CampaignSummary(
        rows=rows, trials=trials, trials_per_cell=1, ratio_variant="synchronized_6_probes",
        ratios_by_variant=by_variant, safety_normal_limit_N=safety.normal_N,
        safety_shear_limit_N=safety.shear_N, safety_torque_limit_Nm=safety.torque_Nm,
        joint_sensor="link", trial_variation=scenario.variation,
        heuristic_force_gain_N_per_mm=0.9,
        world={"tolerances": "none", "seed": 0, "parameters": {}}, worlds=worlds)
    out = json.loads(json.dumps(summary.as_dict()))
    assert out["iteration_ratio_at_1N_by_world"] == [6.0, 3.0, None]
    assert out["time_ratio_at_1N_by_world"] == [3.0, 3.0, None]
    assert out["iteration_ratio_at_1N"] == pytest.approx(4.5)  # the failed world left out
    assert out["iteration_ratio_at_1N_std"] == pytest.approx(np.std([6.0, 3.0], ddof=1))
    assert out["time_ratio_at_1N"] == pytest.approx(3.0) and out["time_ratio_at_1N_std"] == 0.0
    assert out["nominal_world"]["iteration_ratio_at_1N"] == pytest.approx(4.0)
    assert out["nominal_world"]["time_ratio_at_1N"] == pytest.approx(5.0)
    assert out["nominal_world"]["world"]["tolerances"] == "none"
    assert [w["seed"] for w in out["worlds"]] == [1, 2, 3]
    assert out["ratio_spread_by_variant"]["synchronized_model_start"]["time_ratio_at_1N"][
        "count"] == 3  # only the default setup failed on world 3
    assert "| 3 | 1.00 | 50.0 | 50.0 | 10.0 | 10.0 | n/a | n/a |" in worlds_markdown(summary)
    assert spread([None, None])["mean"] is None


def test_the_worlds_are_distinct_draws_of_the_same_nominal_scenario():
    scenario = Scenario()
    scenarios = world_scenarios(scenario, 3)
    assert scenarios[0].station.world.tolerances == "none"
    assert [s.station.world.tolerances for s in scenarios[1:]] == ["published"] * 3
    assert [s.station.world.seed for s in scenarios[1:]] == [1, 2, 3]
    for s in scenarios:  # only the world differs: the learners' nominal model is one
        assert s.station.beam == scenario.station.beam and s.stiffness == scenario.stiffness
        assert s.heuristic == scenario.heuristic
    thicknesses = {draw_world(s.station, s.station.world).station.beam.thickness_m
                   for s in scenarios}
    assert len(thicknesses) == 4
    assert world_scenarios(scenario, 0) == [scenario]


def test_a_campaign_over_worlds_runs_on_each_worlds_physics():
    """To 2 N, one trial of the cell nearest 1 N per setup on the zero world and one drawn
    world: the world's pilot and heuristic trial differ from the zero world's, the ratios by
    world are the world's rows', and the zero world is today's station."""
    scenario = with_overrides(Scenario(), SHORT)
    summary = campaign(scenario, trials=1, backend=Backend("joblib", 1), cells_per_method=1,
                       worlds=1, world_trials=1)
    gains = [summary.heuristic_force_gain_N_per_mm] + [
        w.heuristic_force_gain_N_per_mm for w in summary.worlds]
    assert len(set(gains)) == 2, gains
    heuristic = [summary.trials[0]] + [w.trials[0] for w in summary.worlds]
    assert all(t.method == "as_written" and t.seed == 0 for t in heuristic)
    assert len({(t.iterations, t.final_normal_force_N) for t in heuristic}) == 2
    assert [w.world["seed"] for w in summary.worlds] == [1]
    for w, by_world in zip(summary.worlds, summary.ratios_by_world("time_ratio_at_1N")):
        assert ratios_at_1N(w.rows, summary.ratio_variant).time_ratio_at_1N == by_world
    # The zero world is today's station: its heuristic trial is a trial on the scenario.
    today = trial(scenario, "heuristic", summary.trials[0].increment, 0)
    assert summary.trials[0].iterations == today.iterations
    assert summary.trials[0].final_normal_force_N == today.final_normal_force_N
