"""Chapter 5 on one yardstick: the latent (noise-free) std of Eq. 5.7, the fixed evaluation
set disjoint from the candidates, and the true errors learn_pose_map records on it."""

import numpy as np
import pytest

from drake_clamp.learning.active import learn_pose_map, sigma_bar
from drake_clamp.learning.gp_pose_map import GpPoseMap
from drake_clamp.scenario import Scenario, ScenarioError, load_scenario, validate


def test_latent_std_by_hand_on_a_map_with_fixed_hyperparameters(fixed_gp_map):
    # At a training point, in normalised units: latent var = c - c^2/(c + n) = 1 - 1/1.25 =
    # 0.2, and a new measurement's var = 0.2 + n = 0.45; times the targets' std^2 (0.1^2,
    # 0.2^2, and 1 for the constant third joint, whose zero std scikit-learn takes as 1).
    gp = fixed_gp_map
    mean, latent = gp.predict([0.0], 0.3)
    _, total = gp.predict([0.0], 0.3, include_noise=True)
    assert mean[0] == pytest.approx([0.1 - 0.1 * 0.8, 1.2 - 0.2 * 0.8, -0.5])
    assert latent[0] ** 2 == pytest.approx([0.002, 0.008, 0.2], rel=1e-9)
    assert total[0] ** 2 == pytest.approx([0.0045, 0.018, 0.45], rel=1e-9)
    assert gp.noise_variance() == pytest.approx([0.0025, 0.01, 0.25], rel=1e-12)
    # The covariance at F = 0 and 5 N (0.5 scaled units apart, correlation e^-0.5): the
    # latent one has 0.01 (1 - e^-1 / 1.25) on the diagonal at 5 N and the noise only on
    # the diagonal, nowhere else.
    latent_cov = gp.covariance([0.0, 5.0], 0.3)
    total_cov = gp.covariance([0.0, 5.0], 0.3, include_noise=True)
    r = np.exp(-0.5)
    assert latent_cov[0, 0] == pytest.approx(0.002, rel=1e-9)
    assert latent_cov[1, 1] == pytest.approx(0.01 * (1 - r**2 / 1.25), rel=1e-9)
    assert latent_cov[0, 1] == pytest.approx(0.01 * r * (1 - 1 / 1.25), rel=1e-9)
    assert np.allclose(total_cov - latent_cov,
                       np.diag(np.repeat([0.0025, 0.01, 0.25], 2)), rtol=0, atol=1e-15)


def test_fitted_noise_is_taken_off_the_std_and_nothing_else():
    # A plane measured with 0.01 rad noise at 5 locations x 21 forces (105 samples): the
    # fitted noise variance is near 1e-4 rad^2, and at a training point the latent variance
    # (the mean's uncertainty, of order 1e-4 x a few parameters / 105) is far below it.
    rng = np.random.default_rng(1)
    F = np.tile(np.arange(0, 10.5, 0.5), 5)
    X = np.repeat([0.315, 0.34, 0.365, 0.39, 0.415], 21)
    plane = np.column_stack([-2.3 + 0.02 * F + 1.0 * (X - 0.365), 1.9 - 0.03 * F, 0.4 + 0.01 * F])
    theta = plane + rng.normal(0.0, 0.01, plane.shape)
    gp = GpPoseMap.fit(F, X, theta)
    _, latent = gp.predict([5.0], 0.365)
    _, total = gp.predict([5.0], 0.365, include_noise=True)
    assert np.all((0.5e-4 < gp.noise_variance()) & (gp.noise_variance() < 2e-4))
    assert np.all(latent[0] ** 2 < 0.1 * total[0] ** 2)
    # total - latent = the WhiteKernel's noise level x the training targets' variance.
    noise = [m.kernel_.k2.noise_level * np.var(theta[:, j]) for j, m in enumerate(gp.models)]
    assert total[0] ** 2 - latent[0] ** 2 == pytest.approx(noise, rel=1e-9)
    # Eq. 5.11 reads the latent std: at the training location it is well under 0.01 rad,
    # which the noisy std (about 0.009) would nearly reach.
    assert sigma_bar(gp, [0.365], [5.0]) == pytest.approx(latent.max(), rel=1e-12)
    assert sigma_bar(gp, [0.365], [5.0]) < 0.3 * total.max()


def test_the_default_evaluation_set_is_the_midpoints_and_validation_refuses_a_candidate(tmp_path):
    scenario = Scenario()
    c = scenario.pose_map
    assert c.evaluation_locations_m == pytest.approx([0.320 + 0.010 * k for k in range(10)])
    candidates = c.candidate_locations_m()
    assert len(candidates) == 11 and candidates[0] == 0.315 and candidates[-1] == 0.415
    assert min(abs(x - y) for x in c.evaluation_locations_m for y in candidates) \
        == pytest.approx(0.005)
    validate(scenario)
    c.evaluation_locations_m = [0.3205, 0.335]
    with pytest.raises(ScenarioError, match=r"pose_map\.evaluation_locations_m.*0\.335") as error:
        validate(scenario)
    assert error.value.field_name == "pose_map.evaluation_locations_m"
    assert "0.3205" not in str(error.value)
    c.evaluation_locations_m = []
    with pytest.raises(ScenarioError, match="at least one"):
        validate(scenario)
    # From a file too, where the field is read as a list of floats.
    path = tmp_path / "s.yaml"
    path.write_text("pose_map:\n  evaluation_locations_m: [0.3205, 0.4075]\n")
    assert load_scenario(path).pose_map.evaluation_locations_m == [0.3205, 0.4075]
    path.write_text("pose_map:\n  location_step_m: 0.005\n")  # now 320 mm is a candidate
    with pytest.raises(ScenarioError, match=r"pose_map\.evaluation_locations_m"):
        load_scenario(path)


FORCES = np.arange(0.0, 10.5, 2.5)
CANDIDATES = [0.315, 0.34, 0.365, 0.39, 0.415]
EVALUATION = [0.3275, 0.3525, 0.3775, 0.4025]


def _plane(x, forces):
    F = np.asarray(forces, dtype=float)
    return np.column_stack([-2.3 + 0.02 * F + 1.0 * (x - 0.365), 1.9 - 0.03 * F,
                            0.4 + 0.01 * F + 0.0 * x])


def test_learning_scores_every_J_on_the_evaluation_set_only():
    def measure(x):
        return FORCES, _plane(x, FORCES)

    asked = []

    def truth(x, forces):
        # The truth is the plane plus 0.03 rad on every angle at 377.5 mm, which no
        # measurement shows: once the map has the plane, the max error there is 0.03 rad and
        # the RMS over 4 locations x 5 forces x 3 joints is 0.03 / sqrt(4) = 0.015 rad.
        asked.append(x)
        return _plane(x, forces) + (0.03 if x == 0.3775 else 0.0)

    for strategy in ("active", "linear"):
        asked.clear()
        run = learn_pose_map(measure, CANDIDATES, FORCES, strategy, 0.01, 5, truth=truth,
                             evaluation_m=EVALUATION)
        assert sorted(set(asked)) == EVALUATION  # the truth is asked nowhere else
        assert sorted(run.sequence_m) == pytest.approx(CANDIDATES)
        for values in (run.true_max_error_rad, run.true_rms_error_rad,
                       run.sigma_bar_evaluation_rad, run.within_2sigma, run.sigma_bar_rad):
            assert len(values) == 5  # J = 1..M, the last J included
        assert run.evaluation_m == EVALUATION
        # A noise-free plane: the fitted white noise is tiny at every J.
        assert len(run.noise_std_rad) == 5 and np.all(np.array(run.noise_std_rad) < 1e-3)
        # From J = 2 (two locations span the plane) the map is the plane to < 0.5 mrad.
        assert run.true_max_error_rad[1:] == pytest.approx([0.03] * 4, abs=5e-4)
        assert run.true_rms_error_rad[1:] == pytest.approx([0.015] * 4, abs=5e-4)
        assert run.true_max_error_rad[0] > 0.05  # one location cannot know the X_w slope
        # At J = M no candidate is unexplored (Eq. 5.11 gives 0), the evaluation set is.
        assert run.sigma_bar_rad[-1] == 0.0 < run.sigma_bar_evaluation_rad[-1]
        # The step is invisible to the GP: it claims far less than 0.015 rad, so its max
        # error is not within 2 sigma; at J = 1 it is unsure (std >> the 0.1 rad error).
        assert run.within_2sigma == [True, False, False, False, False]
        assert all(type(ok) is bool for ok in run.within_2sigma)
        assert max(run.sigma_bar_evaluation_rad[1:]) < 0.005 < 0.5 < run.sigma_bar_evaluation_rad[0]


def test_an_honest_truth_is_within_2_sigma_and_bad_evaluation_sets_are_refused():
    def measure(x):
        return FORCES, _plane(x, FORCES)

    run = learn_pose_map(measure, CANDIDATES, FORCES, "linear", 0.01, 2,
                         truth=_plane, evaluation_m=EVALUATION)
    assert len(run.true_max_error_rad) == 2
    assert run.true_max_error_rad[1] < 1e-3  # the plane, interpolated
    assert run.true_max_error_rad[1] < run.true_max_error_rad[0]
    assert run.within_2sigma == [True, True]  # a truth the map can know: honest
    with pytest.raises(ValueError, match="disjoint"):
        learn_pose_map(measure, CANDIDATES, FORCES, "linear", 0.01, 2, truth=_plane,
                       evaluation_m=[0.3275, 0.34])
    with pytest.raises(ValueError, match="evaluation set"):
        learn_pose_map(measure, CANDIDATES, FORCES, "linear", 0.01, 2, truth=_plane)
    with pytest.raises(ValueError, match="empty"):
        learn_pose_map(measure, CANDIDATES, FORCES, "linear", 0.01, 2, truth=_plane,
                       evaluation_m=[])
