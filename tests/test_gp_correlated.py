"""Issue 29, items 3 and 7: a per-trial correlated offset in the GP pose map's kernel
(``groups``), the residual's amplitude and X_w length scale bounded in rad and m, and the
map that got worse with a close second location.  Synthetic truths about a known prior mean,
no Drake; small data and few optimizer restarts, so that the file runs in seconds."""

import numpy as np
import pytest
from threadpoolctl import threadpool_limits

from drake_clamp.learning.active import learn_pose_map
from drake_clamp.learning.gp_pose_map import (LOCATION_SCALE_M, GpPoseMap, JointGp,
                                              SameTrial, TabulatedPriorMean, scaled_inputs)

# The prior mean: a smooth pose m(X_w) (3,) rad, tabulated as chapter 5's are.
PRIOR = TabulatedPriorMean.from_function(lambda x: np.array([-2.0 + x, 1.9 - 0.5 * x,
                                                             0.4 + 0.2 * x]),
                                         np.linspace(0.29, 0.44, 16), kind="test")
# Chapter 5's X_w length-scale floor at 315 mm: the free length, 0.315 - 0.031 m.
FLOOR_M = 0.284
OFFSET_STD_RAD = 0.003  # a trial's offset, per joint (re-clamped guide, deadband, drift)
NOISE_STD_RAD = 0.0003  # independent per pose (encoder, settling)


@pytest.fixture(autouse=True)
def one_blas_thread():
    # Tiny matrices: a second BLAS thread only costs (tens of ms per predict under load).
    with threadpool_limits(limits=1, user_api="blas"):
        yield


def _truth(F, X, coefficients):
    """Prior mean plus a smooth residual (n, 3) rad: per joint c0 + c1 x + c2 f + c3 x f +
    c4 x^2 mrad, x = (X_w - 0.365 m) / 0.1 m, f = F_z / 10 N."""
    F = np.atleast_1d(np.asarray(F, dtype=float))
    X = np.broadcast_to(np.asarray(X, dtype=float), F.shape)
    x, f = ((X - 0.365) / 0.1)[:, None], (F / 10.0)[:, None]
    c = np.asarray(coefficients, dtype=float)
    residual = 1e-3 * (c[0] + c[1] * x + c[2] * f + c[3] * x * f + c[4] * x * x)
    return np.asarray(PRIOR(X)) + residual


def _trials(locations, forces, coefficients, offsets, rng):
    """One trial per location: its poses share one offset (3,) rad, plus white noise."""
    F = np.tile(forces, len(locations))
    X = np.repeat(locations, len(forces))
    trial = np.repeat(np.arange(len(locations)), len(forces))
    theta = _truth(F, X, coefficients) + np.asarray(offsets)[trial] \
        + rng.normal(0.0, NOISE_STD_RAD, (len(F), 3))
    return F, X, theta, trial


# ---- coverage on a hand-made case with a known correlated offset ---------------------------

CANDIDATES_M = np.linspace(0.315, 0.415, 6)
EVALUATION_M = np.array([0.325, 0.345, 0.365, 0.385, 0.405])  # none measured
COVERAGE_FORCES = np.arange(0.0, 10.5, 2.0)
# What the caller knows from a tolerance study: the prior's error and a trial's offset each
# lie within 2-6 mrad (the truth's residual is about 2 mrad, the offset std 3 mrad).
KNOWN_BOUNDS_RAD = (0.002, 0.006)
DRAWS = 30


def _coverage(per_trial: bool) -> dict[int, list[float]]:
    """Per J, each draw's fraction of evaluation values (location, force, joint) whose true
    error is within twice the latent std."""
    out = {}
    for seed in range(DRAWS):
        rng = np.random.default_rng(seed)
        J = 2 + seed % 5
        coefficients = rng.normal(0.0, 1.5, (5, 3))
        locations = np.sort(rng.choice(CANDIDATES_M, J, replace=False))
        offsets = rng.normal(0.0, OFFSET_STD_RAD, (J, 3))
        F, X, theta, trial = _trials(locations, COVERAGE_FORCES, coefficients, offsets, rng)
        options = {"trial_offset_bounds_rad": KNOWN_BOUNDS_RAD, "groups": trial} \
            if per_trial else {}
        gp = GpPoseMap.fit(F, X, theta, prior_mean=PRIOR, min_location_length_scale_m=FLOOR_M,
                           residual_amplitude_bounds_rad=KNOWN_BOUNDS_RAD, restarts=0,
                           **options)
        hits = []
        for x in EVALUATION_M:
            mean, std = gp.predict(COVERAGE_FORCES, x)
            hits.append(np.abs(mean - _truth(COVERAGE_FORCES, x, coefficients)) <= 2.0 * std)
        out.setdefault(J, []).append(float(np.mean(hits)))
    return out


def test_the_latent_std_covers_the_map_when_a_trial_moves_its_poses_together():
    # 30 draws of a smooth truth, J = 2..6 locations, each measured in one trial with its
    # own N(0, 3 mrad) offset per joint and 0.3 mrad of white noise.  Measured (2026-12-22):
    # 0.90 with the per-trial term (0.88-0.91 per J), 0.40 without: without it the offsets
    # are either white noise, averaged down over a trial's poses, or signal.  (Over three
    # other sets of 30 draws: 0.88-0.89 with, 0.37-0.47 without.)
    with_term, without = _coverage(True), _coverage(False)
    covered = np.mean([v for values in with_term.values() for v in values])
    plain = np.mean([v for values in without.values() for v in values])
    assert 0.85 <= covered <= 0.99, (covered, with_term)
    assert plain < 0.7 and plain < covered - 0.25, (plain, covered)
    assert sorted(with_term) == [2, 3, 4, 5, 6]


# ---- a map that gets worse with a close second location ------------------------------------

CLOSE_FORCES = np.arange(0.0, 10.5, 1.0)
RANGE_M = np.linspace(0.315, 0.415, 21)
CLOSE_COEFFICIENTS = np.array([[1.5, -1.0, 0.8], [1.0, 0.0, -1.2], [0.8, -0.7, 0.5],
                               [0.0, 0.5, 0.0], [0.0, 0.0, 0.0]])
# The two trials' offsets (rad): 5-6 mrad apart per joint, 10 mm apart, a slope the residual
# does not have.
CLOSE_OFFSETS = {0.315: [0.003, -0.002, 0.0025], 0.325: [-0.003, 0.0025, -0.002]}


def _close_map(locations, **options):
    rng = np.random.default_rng(1)
    parts = [_trials([x], CLOSE_FORCES, CLOSE_COEFFICIENTS, [CLOSE_OFFSETS[x]], rng)
             for x in locations]
    F, X, theta = (np.concatenate([p[i] for p in parts]) for i in range(3))
    trial = np.repeat(np.arange(len(locations)), len(CLOSE_FORCES))
    if options.pop("per_trial", False):
        options["groups"] = trial
    gp = GpPoseMap.fit(F, X, theta, prior_mean=PRIOR, min_location_length_scale_m=FLOOR_M,
                       **options)
    errors, stds = [], []
    for x in RANGE_M:
        mean, std = gp.predict(CLOSE_FORCES, x)
        errors.append(np.abs(mean - _truth(CLOSE_FORCES, x, CLOSE_COEFFICIENTS)).max())
        stds.append(std.max())
    return max(errors), max(stds)  # the true max error, the map's largest stated std


def test_a_close_second_location_makes_an_unbounded_map_worse_and_a_bounded_one_not():
    prior_error = max(np.abs(_truth(CLOSE_FORCES, x, CLOSE_COEFFICIENTS) - PRIOR(x)).max()
                      for x in RANGE_M)
    assert 0.002 < prior_error < 0.003  # the prior's known error: 2.8 mrad
    # Without bounds (chapter 5's fit): the offsets' difference over 10 mm is a residual
    # slope, extrapolated across the beam by the long X_w length scale.  Measured: 3.8 mrad
    # at J = 1, 53 mrad at J = 2, which states 2 sigma = 16 mrad.
    e1, _ = _close_map([0.315])
    e2, s2 = _close_map([0.315, 0.325])
    assert e2 - e1 > 2.0 * s2, (e1, e2, s2)
    # The residual's amplitude bounded at the prior's known error (3 mrad): 3.8 -> 1.8 mrad.
    bounded = {"residual_amplitude_bounds_rad": (1e-4, 0.003)}
    b1, _ = _close_map([0.315], **bounded)
    b2, t2 = _close_map([0.315, 0.325], **bounded)
    assert b2 <= b1 + 2.0 * t2, (b1, b2, t2)
    assert b2 < 0.2 * e2
    # And with the per-trial term as well: 1.6 -> 2.5 mrad, 2 sigma 2.5 mrad.
    g1, _ = _close_map([0.315], per_trial=True, **bounded)
    g2, u2 = _close_map([0.315, 0.325], per_trial=True, **bounded)
    assert g2 <= g1 + 2.0 * u2, (g1, g2, u2)


# ---- what the per-trial term does, exactly -------------------------------------------------

def _one_trial(locations=(0.315,), seed=2):
    rng = np.random.default_rng(seed)
    return _trials(np.asarray(locations), CLOSE_FORCES, CLOSE_COEFFICIENTS,
                   np.zeros((len(locations), 3)), rng)


def test_a_per_trial_term_of_zero_amplitude_is_the_plain_fit():
    # One trial, no offset.  With its amplitude fixed at 1e-9 rad the term adds 1e-18 rad^2
    # to every entry of K: the fit is the plain one to rounding.
    F, X, theta, trial = _one_trial()
    plain = GpPoseMap.fit(F, X, theta, prior_mean=PRIOR, min_location_length_scale_m=FLOOR_M)
    zero = GpPoseMap.fit(F, X, theta, prior_mean=PRIOR, min_location_length_scale_m=FLOOR_M,
                         groups=trial, trial_offset_bounds_rad=(1e-9, 1e-9))
    assert zero.per_trial and not plain.per_trial
    for x in (0.34, 0.39):
        for noisy in (False, True):
            (m0, s0), (m1, s1) = plain.predict(CLOSE_FORCES, x, noisy), \
                zero.predict(CLOSE_FORCES, x, noisy)
            np.testing.assert_allclose(m1, m0, rtol=0, atol=1e-9)
            np.testing.assert_allclose(s1, s0, rtol=1e-6, atol=1e-12)
    np.testing.assert_allclose(zero.trial_offset_variance(), 1e-18, rtol=1e-9)
    assert np.all(plain.trial_offset_variance() == 0.0)


def test_one_trial_without_offset_fits_as_the_plain_map():
    # Free amplitude, one trial at one location, no offset: maximum likelihood leaves the
    # term near its floor (measured 5e-4 of the targets' spread) and the map as it was:
    # means within 1e-6 rad, latent std within 7% (measured).
    F, X, theta, trial = _one_trial()
    plain = GpPoseMap.fit(F, X, theta, prior_mean=PRIOR, min_location_length_scale_m=FLOOR_M)
    grouped = GpPoseMap.fit(F, X, theta, prior_mean=PRIOR, min_location_length_scale_m=FLOOR_M,
                            groups=trial)
    assert np.all(np.sqrt(grouped.trial_offset_variance()) < 0.1 * np.sqrt(
        grouped.noise_variance()))
    for x in (0.34, 0.39):
        (m0, s0), (m1, s1) = plain.predict(CLOSE_FORCES, x), grouped.predict(CLOSE_FORCES, x)
        np.testing.assert_allclose(m1, m0, rtol=0, atol=1e-5)
        np.testing.assert_allclose(s1, s0, rtol=0.2)


def test_the_latent_posterior_is_that_of_the_smooth_map_given_unknown_trial_offsets():
    # Fixed hyperparameters, two trials at 315 and 415 mm, zero-mean GP (targets centred on
    # their mean and scaled by their std).  By hand: K = c RBF + g [same trial] + w I; at a
    # new input (no trial) the latent mean is k_f K^-1 y and the variance
    # c - k_f K^-1 k_f^T, k_f = c RBF(W*, W) (the trial term has no covariance with it);
    # a new measurement adds w + g.
    F, X, theta, trial = _one_trial((0.315, 0.415))
    theta = theta + np.repeat([[0.003, -0.002, 0.001], [-0.002, 0.003, 0.0]], len(CLOSE_FORCES),
                              axis=0)
    c, ls, g, w = 0.8, [1.5, 3.0], 0.3, 0.01
    from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel
    from drake_clamp.learning.gp_pose_map import ColumnRBF
    kernels = [ConstantKernel(c, "fixed") * ColumnRBF(ls, "fixed", columns=(0, 1))
               + ConstantKernel(g, "fixed") * SameTrial(2) + WhiteKernel(w, "fixed")
               for _ in range(3)]
    gp = GpPoseMap.with_kernels(F, X, theta, kernels, groups=[f"trial {t}" for t in trial])
    W = scaled_inputs(F, X) / np.array(ls)
    Wn = scaled_inputs([0.0, 5.0, 10.0], 0.365) / np.array(ls)

    def rbf(A, B):
        return np.exp(-0.5 * ((A[:, None, :] - B[None, :, :]) ** 2).sum(-1))

    K = c * rbf(W, W) + g * (trial[:, None] == trial[None, :]) + w * np.eye(len(W))
    kf = c * rbf(Wn, W)
    mean, std = gp.predict([0.0, 5.0, 10.0], 0.365)
    _, noisy = gp.predict([0.0, 5.0, 10.0], 0.365, include_noise=True)
    cov = gp.covariance([0.0, 5.0, 10.0], 0.365)
    cov_noisy = gp.covariance([0.0, 5.0, 10.0], 0.365, include_noise=True)
    for j in range(3):
        y = theta[:, j]
        offset, scale = y.mean(), y.std()
        expected_mean = offset + scale * kf @ np.linalg.solve(K, (y - offset) / scale)
        expected_cov = scale**2 * (c * rbf(Wn, Wn) - kf @ np.linalg.solve(K, kf.T))
        np.testing.assert_allclose(mean[:, j], expected_mean, rtol=0, atol=1e-10)
        np.testing.assert_allclose(std[:, j] ** 2, np.diag(expected_cov), rtol=1e-9)
        np.testing.assert_allclose(noisy[:, j] ** 2, np.diag(expected_cov) + scale**2 * (w + g),
                                   rtol=1e-9)
        block = slice(3 * j, 3 * j + 3)
        np.testing.assert_allclose(cov[block, block], expected_cov, rtol=1e-9, atol=1e-15)
        np.testing.assert_allclose(cov_noisy[block, block],
                                   expected_cov + scale**2 * (w * np.eye(3) + g), rtol=1e-9)
        assert gp.trial_offset_variance()[j] == pytest.approx(scale**2 * g, rel=1e-12)
    # The plain kernel on the same data (no trial term) claims a smaller latent std: it
    # takes the trial offsets for signal or average noise.
    plain = GpPoseMap.with_kernels(F, X, theta, [ConstantKernel(c, "fixed") * RBF(ls, "fixed")
                                                 + WhiteKernel(w, "fixed") for _ in range(3)])
    assert np.all(plain.predict([0.0, 5.0, 10.0], 0.365)[1] < std)


def test_trial_labels_are_labels():
    F, X, theta, trial = _one_trial((0.315, 0.365))
    a = GpPoseMap.fit(F, X, theta, prior_mean=PRIOR, groups=trial, restarts=0)
    b = GpPoseMap.fit(F, X, theta, prior_mean=PRIOR, groups=np.where(trial == 0, "z", "a"),
                      restarts=0)
    for gp in (a, b):
        assert gp.kernels() == a.kernels()
    np.testing.assert_array_equal(a.predict(CLOSE_FORCES, 0.34)[1], b.predict(CLOSE_FORCES, 0.34)[1])
    with pytest.raises(ValueError, match="labels for"):
        GpPoseMap.fit(F, X, theta, groups=trial[:-1])
    with pytest.raises(ValueError, match="needs groups"):
        GpPoseMap.fit(F, X, theta, trial_offset_bounds_rad=(1e-3, 2e-3))


def _amplitude(model) -> float:
    """A joint's fitted signal amplitude sqrt(C) * scale (rad)."""
    k = model.kernel_.k1
    constant = k.k1.k1 if hasattr(k.k1, "k1") else k.k1  # (C * RBF + C_g * SameTrial) or C * RBF
    return float(np.sqrt(constant.constant_value)) * model.scale


def _location_length_scale_m(model) -> float:
    k = model.kernel_.k1
    rbf = k.k1.k2 if hasattr(k.k1, "k2") else k.k2
    return float(np.atleast_1d(rbf.length_scale)[1]) * LOCATION_SCALE_M


def test_amplitude_and_length_scale_bounds_are_in_rad_and_m():
    F, X, theta, trial = _one_trial((0.315, 0.365, 0.415))
    fixed = GpPoseMap.fit(F, X, theta, prior_mean=PRIOR, restarts=0,
                          residual_amplitude_bounds_rad=(0.002, 0.002))
    assert [_amplitude(m) for m in fixed.models] == pytest.approx([0.002] * 3, rel=1e-9)
    per_joint = [(1e-4, 5e-4), (1e-3, 2e-3), (0.004, 0.004)]
    bounded = GpPoseMap.fit(F, X, theta, prior_mean=PRIOR, restarts=0, groups=trial,
                            residual_amplitude_bounds_rad=per_joint,
                            min_location_length_scale_m=0.1, max_location_length_scale_m=0.3)
    for model, (lo, hi) in zip(bounded.models, per_joint):
        assert lo * (1 - 1e-9) <= _amplitude(model) <= hi * (1 + 1e-9)
        assert 0.1 - 1e-12 <= _location_length_scale_m(model) <= 0.3 + 1e-12
    unbounded = GpPoseMap.fit(F, X, theta, prior_mean=PRIOR, restarts=0)
    assert max(_location_length_scale_m(m) for m in unbounded.models) > 0.3  # the cap binds
    with pytest.raises(ValueError, match="below its floor"):
        GpPoseMap.fit(F, X, theta, min_location_length_scale_m=0.3,
                      max_location_length_scale_m=0.2)
    with pytest.raises(ValueError, match="0 < lo <= hi"):
        GpPoseMap.fit(F, X, theta, residual_amplitude_bounds_rad=(0.0, 0.002))
    with pytest.raises(ValueError, match="per joint"):
        GpPoseMap.fit(F, X, theta, residual_amplitude_bounds_rad=[(1e-3, 2e-3)] * 2)


def test_learn_pose_map_fits_one_trial_per_measurement(tmp_path):
    rng = np.random.default_rng(5)
    offsets = {x: rng.normal(0.0, OFFSET_STD_RAD, 3) for x in CANDIDATES_M}

    def measure(x):
        return _trials([x], COVERAGE_FORCES, CLOSE_COEFFICIENTS, [offsets[x]],
                       np.random.default_rng(round(1e3 * x)))[::2]

    options = {"prior_mean": PRIOR, "min_location_length_scale_m": FLOOR_M,
               "residual_amplitude_bounds_rad": (1e-4, 0.003)}
    run = learn_pose_map(measure, CANDIDATES_M, COVERAGE_FORCES, "linear", 0.0, 2,
                         per_trial_offset=True, trial_offset_bounds_rad=(0.001, 0.006),
                         **options)
    plain = learn_pose_map(measure, CANDIDATES_M, COVERAGE_FORCES, "linear", 0.0, 1, **options)
    assert all(np.all(np.asarray(s) == 0.0) for s in plain.trial_offset_std_rad)
    F, theta = zip(*(measure(x) for x in run.sequence_m))
    X = np.repeat(run.sequence_m, len(COVERAGE_FORCES))
    trial = np.repeat(np.arange(2), len(COVERAGE_FORCES))
    by_hand = GpPoseMap.fit(np.concatenate(F), X, np.vstack(theta), groups=trial,
                            trial_offset_bounds_rad=(0.001, 0.006), **options)
    assert run.maps[-1].kernels() == by_hand.kernels()
    np.testing.assert_array_equal(run.maps[-1].predict(COVERAGE_FORCES, 0.345)[1],
                                  by_hand.predict(COVERAGE_FORCES, 0.345)[1])
    assert all(0.001 * (1 - 1e-9) <= s <= 0.006 * (1 + 1e-9)
               for stds in run.trial_offset_std_rad for s in stds)
    with pytest.raises(ValueError, match="per_trial_offset"):
        learn_pose_map(measure, CANDIDATES_M, COVERAGE_FORCES, "linear", 0.0, 1,
                       trial_offset_bounds_rad=(0.001, 0.006))
    # A per-trial map survives its file (joblib) unchanged.
    import joblib
    saved = by_hand.save(tmp_path / "map.joblib")
    assert joblib.load(saved)["version"] == 5
    assert joblib.load(run.maps[0].save(tmp_path / "first.joblib"))["version"] == 5
    assert joblib.load(plain.maps[0].save(tmp_path / "plain.joblib"))["version"] == 4
    loaded = GpPoseMap.load(saved)
    assert loaded.per_trial
    np.testing.assert_array_equal(loaded.predict(COVERAGE_FORCES, 0.345)[0],
                                  by_hand.predict(COVERAGE_FORCES, 0.345)[0])
    assert JointGp.target_units([1.0, 3.0]) == (2.0, 1.0)
