"""Chapter 5 end to end on short settings: the ground truth, both strategies, coverage and
the replays at the unmeasured location, with the JSON keys other tools read; the J = 0 row
by hand; the scenario's guards on the replay location and the world seeds."""

import numpy as np
import pytest

from drake_clamp.experiments.chapter5 import (MODEL_ERROR_ALLOWANCE_RAD, PRIOR_ONLY_KINDS,
                                              force_levels_N, gp_bounds, ground_truth,
                                              kinematic_pose, loaded_pose, pose_map_study,
                                              prior_only_errors, tolerance_study,
                                              world_scenarios)
from drake_clamp.scenario import Scenario, ScenarioError, validate, with_overrides


def short_scenario() -> Scenario:
    scenario = Scenario()
    scenario.stiffness.target_normal_force_N = 4.0
    c = scenario.pose_map
    c.first_location_m, c.last_location_m, c.location_step_m = 0.335, 0.395, 0.03
    c.evaluation_locations_m = [0.35, 0.38]
    # The replay location is an evaluation location: never a candidate, so never measured.
    c.replay_location_m, c.replay_measurements, c.replay_speeds = 0.35, 2, [16]
    c.max_measurements = 3
    c.tolerance_study_seeds = [1000, 1001, 1002, 1003]  # a short study: 4 reserved worlds
    # The replays' 1x profile and hold shortened, as test_control's end-to-end run does:
    # shorter runs, the same code (what is checked of the replays is that they ran and say
    # whether the safety stop ended them).
    c.measurement_duration_s, scenario.replay.hold_s = 30.0, 1.5
    validate(scenario)
    return scenario


def test_pose_map_study_end_to_end_on_short_settings():
    scenario = short_scenario()
    c = scenario.pose_map
    truth = ground_truth(scenario)
    assert truth["truth"] == "noise-free" and all(truth["succeeded"])
    study = pose_map_study(scenario, truth)
    s = study.summary
    assert s.truth == "noise-free" and s.stopping_std == "predictive" and s.per_trial_offset
    forces = force_levels_N(scenario)
    # 2 evaluation locations x 9 force levels (0-4 N every 0.5 N) x 3 joints = 54 values:
    # every coverage is a whole number of them.
    values = len(c.evaluation_locations_m) * len(forces) * 3
    assert values == 54
    bounds = study.summary.trial_offset_bounds_rad
    for name in ("active", "linear"):
        run = s.strategies[name]
        assert len(run.coverage_2sigma) == len(run.coverage_2sigma_predictive) == 3
        for v in run.coverage_2sigma + run.coverage_2sigma_predictive:
            assert v * values == pytest.approx(round(v * values), abs=1e-9)
        # With every candidate measured, the map is within a few mrad of the noise-free truth.
        assert run.true_max_error_rad[-1] < 0.02
        # The stopping rule by hand: the first J >= 2 whose sigma_bar is within epsilon.
        by_hand = next((J for J, v in enumerate(run.sigma_bar_rad, start=1)
                        if v <= c.epsilon_rad and J >= 2), None)
        assert run.measurements_to_epsilon == by_hand
        # The fitted per-trial offsets stay within the tolerance study's bounds.
        for J_offsets in run.trial_offset_std_rad:
            for j, std in enumerate(J_offsets):
                assert bounds[j][0] * (1 - 1e-6) <= std <= bounds[j][1] * (1 + 1e-6)
        # Unmeasured means unmeasured: the replayed map never measured the replay location.
        J = run.replay_map_measurements
        assert all(abs(1e-3 * x - c.replay_location_m) > 1e-6 for x in run.sequence_mm[:J])
        assert run.replay_location_measured is False
        for pose, replays in study.replays[name].items():
            assert all(isinstance(r.summary.stopped_on_safety, bool) for r in replays)
        # J = 0, the loaded prior alone, against the truth by hand.
        by_hand = max(np.abs(loaded_pose(scenario, x, forces) - np.column_stack(
            [np.interp(forces, *_sorted(truth["samples"][x], j)) for j in range(3)])).max()
            for x in truth["evaluation_locations"])
        assert run.prior_only_max_error_rad == pytest.approx(by_hand, abs=1e-12)
    assert s.strategies["linear"].sequence_mm == [335.0, 365.0, 395.0]
    active, linear = (s.strategies[n].measurements_to_epsilon for n in ("active", "linear"))
    assert s.measurement_saving_percent == pytest.approx(100.0 * (linear - active) / linear)


def _sorted(sample, j):
    F, theta = sample
    order = np.argsort(F)
    return F[order], theta[order, j]


def test_the_prior_alone_against_a_hand_made_truth():
    """J = 0 on a truth made by hand at one evaluation location: the loaded pose with 3 mrad
    added to joint 2 at every force.  The loaded prior is then 3 mrad off, to rounding; the
    zero prior is off by the largest angle itself; the kinematic one by the load's motion."""
    scenario = short_scenario()
    forces = force_levels_N(scenario)
    x = 0.35
    theta = loaded_pose(scenario, x, forces) + np.array([0.0, 0.003, 0.0])
    truth = {"evaluation_locations": [x], "samples": {x: (forces, theta)}}
    errors = prior_only_errors(scenario, truth)
    assert set(errors) == set(PRIOR_ONLY_KINDS)
    assert errors["loaded"] == pytest.approx(0.003, abs=1e-9)
    assert errors["zero"] == pytest.approx(np.abs(theta).max(), abs=1e-12)
    seat = kinematic_pose(scenario, x)
    assert errors["kinematic"] == pytest.approx(np.abs(theta - seat).max(), abs=1e-12)
    # At 0 N every prior but zero is the seat: the kinematic prior's error there is 3 mrad.
    assert np.abs(theta[0] - seat).max() == pytest.approx(0.003, abs=1e-9)


def test_the_tolerance_study_bounds_the_gp_from_reserved_worlds():
    scenario = short_scenario()
    study = tolerance_study(scenario)
    assert study["worlds"] == [1000, 1001, 1002, 1003]
    # Each bound at least the model's own error on the nominal station, and within what a
    # 0.1 mm / 2% / 20% / 1 mm tolerance can move a pose at 4 N (well under 0.1 rad).
    for e in study["prior_error_rad"]:
        assert MODEL_ERROR_ALLOWANCE_RAD < e < 0.1
    # The trial offset: at least the deadband spread (1 mrad), under 0.05 rad.
    for o in study["trial_offset_rad"]:
        assert 0.001 <= o < 0.05
    bounds = gp_bounds(scenario, study)
    assert bounds["residual_amplitude_bounds_rad"] == [(1e-4, e) for e in study["prior_error_rad"]]
    assert gp_bounds(with_overrides(scenario, {"pose_map.amplitude_bounds": "none"})) == {}
    zero = gp_bounds(with_overrides(scenario, {"pose_map.prior_mean": "zero"}))
    assert "residual_amplitude_bounds_rad" not in zero and "trial_offset_bounds_rad" in zero


def test_the_campaign_worlds_and_the_guards_on_unmeasured_and_reserved():
    scenario = short_scenario()
    worlds = world_scenarios(with_overrides(scenario, {"pose_map.world_seeds": [1, 2]}))
    assert [w.station.world.tolerances for w in worlds] == ["none", "published", "published"]
    assert [w.station.world.seed for w in worlds] == [0, 1, 2]
    assert len({w.station.sensor.seed for w in worlds}) == 3  # each world its own noise draw
    # Every learner reads the nominal station: the worlds differ in nothing else.
    assert all(w.station.beam == scenario.station.beam for w in worlds)
    with pytest.raises(ScenarioError, match=r"pose_map\.replay_location_m"):
        with_overrides(scenario, {"pose_map.replay_location_m": 0.365})  # a candidate
    with pytest.raises(ScenarioError, match=r"pose_map\.world_seeds"):
        with_overrides(scenario, {"pose_map.world_seeds": [1000]})  # a reserved study world
    default = Scenario().pose_map
    assert default.replay_location_m in default.evaluation_locations_m
    assert default.replay_location_m not in default.candidate_locations_m()
