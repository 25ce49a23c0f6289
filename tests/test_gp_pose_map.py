"""GP pose map, sigma_bar and Eq. 5.8, the active learner, the map file, the GP source."""

import numpy as np
import pytest

from drake_clamp.learning.active import (accumulated_variance, learn_pose_map, next_location,
                                         sigma_bar)
from drake_clamp.learning.gp_pose_map import (GpPoseMap, PoseMapAtLocation, PoseMapFileError)
from drake_clamp.learning.profile import SigmoidForceProfile
from drake_clamp.systems.pose_map_source import GpPoseMapTrajectorySource

FORCES = np.arange(0, 10.5, 0.5)


def _line_data(locations):
    F = np.tile(FORCES, len(locations))
    X = np.repeat(locations, len(FORCES))
    theta = np.column_stack([-2.3 + 0.02 * F + 1.0 * (X - 0.365), 1.9 - 0.03 * F, 0.4 + 0.01 * F])
    return F, X, theta


def test_gp_reproduces_a_noise_free_plane_between_and_at_its_data():
    F, X, theta = _line_data([0.315, 0.365, 0.415])
    gp = GpPoseMap.fit(F, X, theta)
    mean, std = gp.predict([2.0, 7.5], 0.365)
    assert np.allclose(mean, [[-2.26, 1.84, 0.42], [-2.15, 1.675, 0.475]], atol=2e-3)
    # Between measured locations the prediction interpolates the plane closely...
    mean, _ = gp.predict([5.0], 0.34)
    assert np.allclose(mean, [[-2.3 + 0.1 - 0.025, 1.75, 0.45]], atol=5e-3)
    # ...and it is least sure far from the data.
    _, far = gp.predict([5.0], 0.6)
    assert np.all(far > std.max())


def test_one_training_point_gives_its_value_there_and_the_prior_far_away():
    gp = GpPoseMap.fit([5.0], [0.365], [[-2.0, 1.5, 0.5]])
    mean, std = gp.predict([5.0], 0.365)
    assert np.allclose(mean, [[-2.0, 1.5, 0.5]], atol=1e-3)
    far_mean, far_std = gp.predict([5.0], 5.0)
    assert np.allclose(far_mean, [[-2.0, 1.5, 0.5]], atol=1e-3)  # normalize_y: the data's mean
    assert np.all(far_std >= std)


def test_sigma_bar_and_the_argmax_of_eq_5_8_on_a_fixed_set():
    F, X, theta = _line_data([0.315, 0.325])
    gp = GpPoseMap.fit(F, X, theta)
    unexplored = [0.335, 0.365, 0.415]
    deltas = [accumulated_variance(gp, x, FORCES) for x in unexplored]
    assert deltas[0] < deltas[1] < deltas[2]  # farther from the data, more variance
    assert next_location(gp, unexplored, FORCES) == 0.415
    assert sigma_bar(gp, [], FORCES) == 0.0


def test_sigma_bar_and_eq_5_8_by_hand_on_a_map_with_fixed_hyperparameters(fixed_gp_map):
    # Far from both training points (X_w = 0.6 m, 3 scaled units from each: correlation
    # exp(-18)) the latent variance is the prior's, c = 1 times each joint's target variance
    # (0.1^2, 0.2^2, and 1 for the constant third joint): sigma_bar = 1 rad there.  At a
    # training point (F = 0, X_w = 0.3) it is 1 - 1/1.25 = 0.2 of that: sqrt(0.2) rad.
    gp = fixed_gp_map
    assert sigma_bar(gp, [0.6], [0.0]) == pytest.approx(1.0, rel=1e-6)
    assert sigma_bar(gp, [0.3], [0.0]) == pytest.approx(0.2 ** 0.5, rel=1e-9)
    assert sigma_bar(gp, [0.3, 0.6], [0.0]) == pytest.approx(1.0, rel=1e-6)  # the worst
    # Eq. 5.8 at 0.6 m over F = 0 and 5 N: the trace of the latent covariance, 2 forces x
    # (0.01 + 0.04 + 1) rad^2; at 0.3 m and F = 0 alone, 0.2 x 1.05.
    assert accumulated_variance(gp, 0.6, [0.0, 5.0]) == pytest.approx(2 * 1.05, rel=1e-6)
    assert accumulated_variance(gp, 0.3, [0.0]) == pytest.approx(0.2 * 1.05, rel=1e-9)
    assert next_location(gp, [0.3, 0.6, 0.9], [0.0]) == 0.6


def test_active_learner_stops_at_epsilon_and_never_measures_twice():
    asked = []

    def measure(x):
        asked.append(x)
        F, X, theta = _line_data([x])
        return F, theta

    locations = [0.315 + 0.01 * k for k in range(11)]
    run = learn_pose_map(measure, locations, FORCES, "active", 0.01, 11, continue_to_max=False)
    assert len(asked) == len(set(asked)) == len(run.sequence_m)
    assert run.sequence_m[0] == 0.315
    assert run.measurements_to_epsilon == len(run.sequence_m)  # stopped where it met epsilon
    assert run.sigma_bar_rad[-1] <= 0.01 < run.sigma_bar_rad[0]
    linear = learn_pose_map(measure, locations, FORCES, "linear", 0.01, 3)
    assert linear.sequence_m == pytest.approx([0.315, 0.325, 0.335])
    with pytest.raises(ValueError, match="strategy"):
        learn_pose_map(measure, locations, FORCES, "random", 0.01, 3)


def test_map_file_round_trip_and_refusals(tmp_path):
    F, X, theta = _line_data([0.315, 0.415])
    gp = GpPoseMap.fit(F, X, theta, station={"beam": {"thickness_m": 0.00315}})
    path = gp.save(tmp_path / "map.joblib")
    back = GpPoseMap.load(path, station={"beam": {"thickness_m": 0.00315}})
    assert np.allclose(back.predict(FORCES, 0.36)[0], gp.predict(FORCES, 0.36)[0])
    with pytest.raises(PoseMapFileError, match="another station.*beam"):
        GpPoseMap.load(path, station={"beam": {"thickness_m": 0.004}})
    broken = tmp_path / "broken.joblib"
    broken.write_bytes(path.read_bytes()[:200])
    with pytest.raises(PoseMapFileError, match="damaged"):
        GpPoseMap.load(broken)
    with pytest.raises(PoseMapFileError, match="not found"):
        GpPoseMap.load(tmp_path / "missing.joblib")


def test_gp_source_outputs_the_mean_and_std_and_guards_the_std():
    F, X, theta = _line_data([0.315, 0.415])
    gp = GpPoseMap.fit(F, X, theta)
    at = PoseMapAtLocation(gp, 0.365, 10.0)
    profile = SigmoidForceProfile(10.0, 4.0)
    source = GpPoseMapTrajectorySource(at, profile, start_s=0.0)
    context = source.CreateDefaultContext()
    context.SetTime(2.0)  # F_d = 5 N
    # Latched at the map's own start pose Theta(0): the reference is then the map's mean.
    theta_0 = gp.predict([0.0], 0.365)[0][0]
    source.GetInputPort("joint_position_measured").FixValue(context, theta_0)
    context.SetDiscreteState(np.concatenate([[1.0], theta_0]))
    assert np.allclose(source.GetOutputPort("joint_position_reference").Eval(context),
                       gp.predict([5.0], 0.365)[0][0], atol=1e-6)
    assert np.allclose(source.GetOutputPort("predicted_std").Eval(context),
                       gp.predict([5.0], 0.365)[1][0], atol=1e-6)
    with pytest.raises(ValueError, match="predicted std"):
        GpPoseMapTrajectorySource(PoseMapAtLocation(gp, 0.9, 10.0), profile, 0.0, max_std_rad=1e-3)
