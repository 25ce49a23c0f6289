"""Issue 18, items 3 and 4: the noise-free truth, the coverage of the GP's std, the std of the
stopping rule, and a GP fit that does not collapse between two measured locations."""

import json

import numpy as np
import pytest

from drake_clamp.cli import main
from drake_clamp.experiments.interaction import run_interaction
from drake_clamp.experiments.chapter5 import (TRUTH, gp_fit_options, ground_truth_key,
                                              measure_location, truth_scenario)
from drake_clamp.learning.active import coverage, learn_pose_map, sigma_bar
from drake_clamp.learning.gp_pose_map import GpPoseMap, location_length_scale_floor_m
from drake_clamp.learning.interaction_log import write_log
from drake_clamp.scenario import Scenario, ScenarioError, load_scenario

FORCES = np.arange(0, 10.5, 0.5)


def test_coverage_on_a_worked_example():
    # |error| <= 2 std: 0.01 <= 0.02 yes; 0.03 <= 0.02 no; 0.05 <= 0.06 yes; 0 <= 0 yes.
    errors = [0.01, -0.03, 0.05, 0.0]
    stds = [0.01, 0.01, 0.03, 0.0]
    assert coverage(errors, stds) == 0.75
    assert coverage(errors, stds, k=3.0) == 1.0  # 0.03 <= 0.03
    assert coverage(np.zeros((2, 3)), np.ones((2, 3))) == 1.0
    with pytest.raises(ValueError, match="shape"):
        coverage([0.1, 0.2], [0.1])


def test_the_stopping_rule_uses_the_configured_std(fixed_gp_map):
    # fixed_gp_map: c = 1, white noise n = 0.25 (normalised units).  Far from the data
    # (X_w = 0.6 m) the latent std is sqrt(c) times the target scale, the predictive one
    # sqrt(c + n): for the constant third joint (scale 1) 1 and sqrt(1.25) rad.
    gp = fixed_gp_map
    assert sigma_bar(gp, [0.6], [0.0], "latent") == pytest.approx(1.0, rel=1e-6)
    assert sigma_bar(gp, [0.6], [0.0], "predictive") == pytest.approx(1.25 ** 0.5, rel=1e-6)
    with pytest.raises(ValueError, match="stopping_std"):
        sigma_bar(gp, [0.6], [0.0], "noisy")

    def measure(x):  # a plane with 4 mrad of measurement noise, seeded by the location
        rng = np.random.default_rng(round(1e3 * x))
        theta = np.column_stack([-2.3 + 0.02 * FORCES + (x - 0.365), 1.9 - 0.03 * FORCES,
                                 0.4 + 0.01 * FORCES]) + rng.normal(0, 0.004, (len(FORCES), 3))
        return FORCES, theta

    locations = [0.315, 0.34, 0.365, 0.39, 0.415]
    runs = {std: learn_pose_map(measure, locations, FORCES, "linear", 0.0045, 5,
                                stopping_std=std) for std in ("latent", "predictive")}
    for std, run in runs.items():
        assert run.stopping_std == std
        for J, gp in enumerate(run.maps, start=1):
            unexplored = locations[J:]
            assert run.sigma_bar_rad[J - 1] == pytest.approx(sigma_bar(gp, unexplored, FORCES, std))
            # the predictive std is the latent one with the fitted noise added
            assert sigma_bar(gp, unexplored, FORCES, "predictive") >= \
                sigma_bar(gp, unexplored, FORCES, "latent")
        reached = [J for J, s in enumerate(run.sigma_bar_rad, start=1) if s <= 0.0045]
        assert run.measurements_to_epsilon == (reached[0] if reached else None)
    # The same measurements either way; only the stopping std differs.
    assert np.array_equal(runs["latent"].noise_std_rad, runs["predictive"].noise_std_rad)
    # With 4 mrad of noise the predictive std of an unexplored location stays above about
    # 4 mrad: epsilon = 4.5 mrad is met by the latent std while a location is unexplored, by
    # the predictive one only when none is (sigma_bar = 0 at J = 5).
    latent, predictive = (runs[s].measurements_to_epsilon for s in ("latent", "predictive"))
    assert latent < 5 and predictive == 5
    with pytest.raises(ValueError, match="stopping_std"):
        learn_pose_map(measure, locations, FORCES, "linear", 0.01, 2, stopping_std="noisy")


def test_the_learner_reports_coverage_for_both_stds():
    def measure(x):
        return FORCES, np.column_stack([-2.3 + 0.02 * FORCES + (x - 0.365) ** 2 * 8,
                                        1.9 - 0.03 * FORCES, 0.4 + 0.01 * FORCES])

    def truth(x, forces):
        return measure(x)[1][np.searchsorted(FORCES, forces)]

    run = learn_pose_map(measure, [0.315, 0.365, 0.415], FORCES, "linear", 0.01, 3,
                         truth=truth, evaluation_m=[0.34])
    assert len(run.coverage_2sigma) == len(run.coverage_2sigma_predictive) == 3
    # 21 force levels x 3 joints at one evaluation location: 63 values, each coverage a whole
    # number of them, counted here by hand (not with ``coverage``).
    for J, gp in enumerate(run.maps):
        mean, latent = gp.predict(FORCES, 0.34)
        noisy = gp.predict(FORCES, 0.34, include_noise=True)[1]
        error = np.abs(mean - truth(0.34, FORCES))
        assert run.coverage_2sigma[J] == sum(int(e <= 2 * s) for e, s in
                                             zip(error.ravel(), latent.ravel())) / 63
        assert run.coverage_2sigma_predictive[J] == sum(int(e <= 2 * s) for e, s in
                                                        zip(error.ravel(), noisy.ravel())) / 63
    # Worked by hand: joints 2 and 3 are planes in F_z alone, measured without noise, so the
    # map has them at every J (to 1 mrad); joint 1 at 0.34 m is 8 (0.025)^2 = 5 mrad above
    # its value at 0.365 m and 15 mrad below that at 0.315 m, so the chord between the two
    # logs is 5 mrad above the truth there; the fit of all three logs (through a parabola's
    # three points) is no further off than that chord, with 2.5 mrad of margin.
    final = run.maps[-1].predict(FORCES, 0.34)[0] - truth(0.34, FORCES)
    assert np.abs(final[:, 1:]).max() < 1e-3
    assert run.true_max_error_rad[-1] < 0.0075


def test_the_truth_has_no_noise_and_no_variation():
    scenario = Scenario()
    scenario.stiffness.target_normal_force_N = 2.0
    noise_free = truth_scenario(scenario)
    assert noise_free.variation.enabled is False
    assert noise_free.station.sensor.accuracy_95_fraction == [0.0, 0.0, 0.0]
    assert noise_free.station.sensor.resolution == [0.0, 0.0, 0.0]
    # The measurements stay noisy and varied: the scenario itself is untouched.
    assert scenario.variation.enabled and scenario.station.sensor.resolution[0] > 0
    one, two = (measure_location(noise_free, 0.365, seed=s) for s in (1, 2))
    assert one["succeeded"] and len(one["force_N"]) >= 3
    assert np.array_equal(one["force_N"], two["force_N"])
    assert np.array_equal(one["theta_rad"], two["theta_rad"])
    noisy = measure_location(scenario, 0.365, seed=1)
    assert not (len(noisy["force_N"]) == len(one["force_N"])
                and np.array_equal(noisy["force_N"], one["force_N"]))
    # A truth of another kind is another ground truth: the cache key names it.
    assert json.loads(ground_truth_key(scenario))["truth"] == TRUTH == "noise-free"


def test_the_length_scale_floor_is_the_free_length_and_the_stopping_std_a_field(tmp_path):
    scenario = Scenario()
    beam = scenario.station.beam
    # 315 mm from the base of the mount, the clamp holding the lowest 31 mm: 284 mm free.
    assert location_length_scale_floor_m(beam.clamp_length_m, 0.315) == pytest.approx(0.284)
    options = gp_fit_options(scenario, [0.415, 0.315], [0.355])
    assert options["min_location_length_scale_m"] == pytest.approx(0.284)
    gp = GpPoseMap.fit(np.tile(FORCES, 2), np.repeat([0.315, 0.415], len(FORCES)),
                       np.column_stack([np.tile(FORCES, 2) * 0.01] * 3), **options)
    for model in gp.models:  # the X_w length scale stays at or above the floor
        assert model.kernel_.k1.k2.length_scale[1] >= 2.84 - 1e-9
    path = tmp_path / "s.yaml"
    path.write_text("pose_map:\n  stopping_std: predictive\n")
    assert load_scenario(path).pose_map.stopping_std == "predictive"
    path.write_text("pose_map:\n  stopping_std: noisy\n")
    with pytest.raises(ScenarioError, match=r"pose_map\.stopping_std"):
        load_scenario(path)


def test_two_station_logs_give_a_usable_map_at_their_midpoint(tmp_path):
    """Issue 18: ``fit`` on stiffness logs at 315 and 415 mm, ``trajectory`` at 365 mm.
    Before the length-scale floor and the kinematic prior mean the std there reached 0.1-0.33
    rad and ``trajectory`` refused it; about the kinematic mean it is 0.016 rad (0.021 with the
    previous sensor model), and about the loaded mean (the default) 0.0008 rad.

    The logs are the interaction logs that ``learn --algorithm stiffness`` writes, written
    here by the same ``run_interaction`` and ``write_log`` without the command's true-K_m
    reference at every record (a plot's input, 90% of the command's time, not read by
    ``fit``); ``test_cli`` runs the command itself.  Checked when this was changed: the
    same CSV and the same trajectory, number for number."""
    logs = []
    for x in (0.315, 0.415):
        config = tmp_path / f"learn_{1e3 * x:.0f}.yaml"
        config.write_text(f"station:\n  tool_location_m: {x}\nstiffness:\n"
                          "  target_normal_force_N: 10\n  normal_force_increment_N: 0.5\n")
        result = run_interaction(load_scenario(config), "stiffness")
        assert result.summary.succeeded, result.summary.failure_reason
        folder = tmp_path / f"learn_{1e3 * x:.0f}"
        folder.mkdir()
        log = write_log(result.log, folder / "interaction_log.csv")
        logs += ["--log", str(log)]
    assert main(["fit", *logs, "--out", str(tmp_path / "map.json"),
                 "--json", str(tmp_path / "fit.json")]) == 0
    assert json.loads((tmp_path / "fit.json").read_text())["prior_mean"] == "loaded"
    assert main(["trajectory", "--map", str(tmp_path / "map.json"), "--location", "0.365",
                 "--speed", "8", "--out", str(tmp_path / "trajectory.json"),
                 "--json", str(tmp_path / "trajectory_summary.json")]) == 0
    worst = json.loads((tmp_path / "trajectory_summary.json").read_text())["max_predicted_std_rad"]
    assert np.isfinite(worst) and 0.0 < worst <= 0.02


def test_the_chapter_5_table_shows_the_truth_and_both_coverages():
    from drake_clamp.report.markdown import chapter5_section

    from drake_clamp.experiments.chapter5 import PoseMapSummary, StrategyResult

    run = StrategyResult(
        prior_mean="kinematic", sequence_mm=[315.0, 415.0], sigma_bar_rad=[0.02, 0.005],
        true_max_error_rad=[0.1, 0.01], true_rms_error_rad=[0.05, 0.004],
        within_2sigma=[False, True], coverage_2sigma=[0.25, 0.5],
        coverage_2sigma_predictive=[0.5, 0.96], measurements_to_epsilon=2,
        measurements_to_epsilon_one_location=2, prior_only_max_error_rad=0.2,
        trial_offset_std_rad=[[0.0] * 3] * 2,
        replay_map_measurements=2, replays_by_start_pose={"kinematic": []},
        true_max_error_at_epsilon_rad=0.01, sigma_bar_evaluation_rad=[0.01, 0.004],
        stopping_std="predictive", noise_std_rad=[0.001] * 3, replay_location_measured=False,
        start_pose="kinematic", fastest_acceptable_speed_by_start_pose={"kinematic": None},
        tracking_gain_per_s=2.0,
        fastest_acceptable_speed_thesis_limits_by_start_pose={"kinematic": None},
        replays_feedforward_only_by_start_pose={},
        fastest_acceptable_speed_feedforward_only_by_start_pose={},
        fastest_acceptable_speed_thesis_limits_feedforward_only_by_start_pose={},
        velocity_limit_speed=10.0, kernels=[])
    summary = PoseMapSummary(
        strategies={"active": run, "linear": run}, measurement_saving_percent=0.0,
        evaluation_locations_mm=[365.0], prior_mean="kinematic", truth="noise-free",
        stopping_std="predictive", min_location_length_scale_m=0.284, replay_location_m=0.365,
        replay_start_pose="kinematic", ground_truth_all_succeeded=True,
        measurement_saving_percent_one_location=0.0, min_measurements_to_stop=2,
        prior_only_max_error_by_prior_rad={"kinematic": 0.2}, per_trial_offset=False,
        amplitude_bounds="none", residual_amplitude_bounds_rad=None,
        trial_offset_bounds_rad=None, true_max_error_by_prior_rad={})
    text = chapter5_section(Scenario(), summary)
    assert "coverage 2 sigma, latent | coverage 2 sigma, predictive |" in text
    assert "| active | 2 (stops) | 415 | 0.0050 | 0.0100 | 0.0040 | yes | 50% | 96% |" in text
    assert "epsilon at J = 2 (true max error there 0.0100 rad)" in text
    assert "**noise-free** truth" in text and "**predictive** std" in text and "284 mm" in text
