"""Choosing where to measure: active learning (Algorithm 4) and linear positioning (thesis
5.1.4-5.1.5).  No Drake here: a measurement is any callable X_w -> (F_z samples, theta
samples), so the same code runs on simulated or recorded data.

* sigma_bar (Eq. 5.11): the largest predicted standard deviation over the unexplored
  locations, all joints and all force levels k dF_n, k = 0..K; of the latent joint angles
  (Eq. 5.7, the fitted measurement noise excluded, the thesis's) or, with
  ``stopping_std='predictive'``, of a new measurement (the fitted white noise added);
* the next location (Eq. 5.8): the unexplored location whose predicted latent joint angles
  at the force levels have the largest summed variance, trace(Sigma_u);
* stop when sigma_bar <= epsilon, from the second measurement on (``MIN_MEASUREMENTS_TO_STOP``),
  or after M measurements.  Algorithm 4 as written always takes a second measurement before
  it first tests sigma_bar (it starts with sigma_bar = +inf and tests at the top of the loop
  whose body measures), and rightly: a GP fitted at one location has seen no change along
  X_w at all, so its X_w length scale and amplitude are guesses, and its std along X_w is
  the force direction's.  Measured on the station (chapter 5's default study): sigma_bar
  9-12 mrad at J = 1, where the true max error is 0.15-0.63 rad.  ``learn_pose_map`` goes on
  measuring to M anyway when asked (``continue_to_max``), so that sigma_bar and the true
  error can be plotted against J for every J; ``measurements_to_epsilon`` is where Algorithm 4
  itself stops.

Which std (``stopping_std``): ``latent`` is Eq. 5.7's, the std of the map's mean, and right
if the measurement noise were independent from pose to pose as Eq. 5.4 models it.  On this
station much of it is not: a trial's re-clamped guide (+/- 0.5 mm), its joints' deadband
draws and its F/T drift move every pose of that measurement together, so the GP averages
down as noise what is a trial-to-trial offset, and its latent std falls to 1-2 mrad while the
true error at unmeasured locations stays at 8-10 mrad (coverage at 2 sigma 0.3-0.65 from
J = 3 on, against a noise-free truth; the default study, 2026-12-15).  The predictive std adds the fitted noise back, i.e.
claims what a new trial's pose would be known to, and covers 0.96-1.0 there: the honest one
here, and the default (``pose_map.stopping_std``).  ``per_trial_offset`` models that offset
instead (each measurement one trial, ``GpPoseMap.fit``'s ``groups``): the latent std is then
that of the map itself, the uncertainty that the trials' unknown offsets leave included, and
the predictive one adds a new trial's offset and the white noise.  The residual's amplitude
and X_w length scale may be bounded by what the prior mean's error can be
(``residual_amplitude_bounds_rad``, ``max_location_length_scale_m``), so that a map does not
get worse when a close location is added.  All default off: the fits as before.

The true error is scored on one yardstick: a fixed evaluation set of locations, disjoint
from the candidates and so never measured for training, the same for every strategy and
every J.  (Over each strategy's own unexplored candidates, the sets would differ between
strategies and shrink to nothing at J = M.)  Beside it, the GP's own claim there:
``sigma_bar_evaluation_rad``, the largest predicted latent std over the evaluation set,
``within_2sigma``, whether the true max error there is <= twice that claim, and the coverage
(``coverage``): the fraction of the evaluation values (every location, force level and joint)
whose true error is within twice their own predicted std, for the latent std
(``coverage_2sigma``) and the predictive one (``coverage_2sigma_predictive``).  An honest
Gaussian std covers about 95% at 2 sigma.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from drake_clamp.learning.gp_pose_map import GpPoseMap

STRATEGIES = ("active", "linear")
STOPPING_STDS = ("latent", "predictive")
MIN_MEASUREMENTS_TO_STOP = 2  # see the module: one location says nothing along X_w


def force_levels_N(target_N: float, step_N: float) -> np.ndarray:
    """The force levels k dF_n, k = 0..K, of Eqs. 5.8 and 5.11 (N): K dF_n is the largest
    level not above the target (to 1e-9 of a step), for the measurements of Algorithm 4
    rise to the required force F~_z and no further, and a level above it would ask the map
    for a force never measured.  10 N in 0.5 N steps: 0, 0.5, ..., 10 N; 10.3 N: to 10 N."""
    K = int(np.floor(target_N / step_N + 1e-9))
    return np.arange(K + 1) * step_N


def stopping_measurements(sigma_bar_rad, epsilon_rad: float, min_measurements: int,
                          candidates: int | None = None) -> int | None:
    """Where the stopping rule stops on a run's sigma_bar per J = 1, 2, ... (None: never):
    the first J >= ``min_measurements`` with sigma_bar <= ``epsilon_rad``, or J =
    ``candidates`` (nothing left unexplored) whatever the rule."""
    for J, s in enumerate(sigma_bar_rad, start=1):
        if s <= epsilon_rad and (J >= min_measurements or J == candidates):
            return J
    return None


def sigma_bar(gp: GpPoseMap, unexplored, forces, stopping_std: str = "latent") -> float:
    """Eq. 5.11 (rad): the largest predicted std over the unexplored locations and the force
    levels, of the latent angles (``stopping_std='latent'``, noise excluded, Eq. 5.7) or of
    a new measurement (``'predictive'``, the fitted noise added); 0 when nothing is
    unexplored."""
    if stopping_std not in STOPPING_STDS:
        raise ValueError(f"stopping_std must be one of {STOPPING_STDS} (got {stopping_std!r})")
    if len(unexplored) == 0:
        return 0.0
    noisy = stopping_std == "predictive"
    return float(max(gp.predict(forces, x, include_noise=noisy)[1].max() for x in unexplored))


def coverage(errors, stds, k: float = 2.0) -> float:
    """The fraction of values whose absolute error is within ``k`` times their own std
    (errors and stds of the same shape; NaN for none)."""
    errors, stds = np.abs(np.asarray(errors, dtype=float)), np.asarray(stds, dtype=float)
    if errors.shape != stds.shape:
        raise ValueError(f"errors {errors.shape} and stds {stds.shape} differ in shape")
    return float(np.mean(errors <= k * stds)) if errors.size else float("nan")


def accumulated_variance(gp: GpPoseMap, location: float, forces) -> float:
    """delta(X_w) of Eq. 5.8: trace of the joint covariance Sigma_u of all joints' angles at
    the force levels at ``location`` (rad^2), of the latent angles (noise excluded)."""
    return float(np.trace(gp.covariance(forces, location, include_noise=False)))


def next_location(gp: GpPoseMap, unexplored, forces) -> float:
    """argmax of Eq. 5.8 over the unexplored locations (the first of equal maxima)."""
    unexplored = list(unexplored)
    scores = [accumulated_variance(gp, x, forces) for x in unexplored]
    return unexplored[int(np.argmax(scores))]


@dataclass
class LearningRun:
    """One strategy's run: per J = 1, 2, ...: the sequence measured so far, sigma_bar over
    the unexplored candidates and, with an evaluation set and its truth, the true max and RMS
    error over the evaluation set, the largest predicted latent std there, and whether the
    max error is within twice that; and the fitted white-noise std per joint (Eq. 5.4's
    sigma, what the latent std leaves out) and, with ``per_trial_offset``, the fitted
    per-trial offset std s_g per joint (zeros without).  ``prior_mean``: the GP's prior mean, ``zero`` or
    its ``kind`` (``GpPoseMap.prior_mean_kind``).  ``coverage_2sigma`` and
    ``coverage_2sigma_predictive``: per J, the fraction of evaluation values within twice
    the latent and the predictive std; ``stopping_std``: the std sigma_bar is of."""

    strategy: str
    prior_mean: str = "zero"
    sequence_m: list[float] = field(default_factory=list)
    sigma_bar_rad: list[float] = field(default_factory=list)
    true_max_error_rad: list[float] = field(default_factory=list)
    true_rms_error_rad: list[float] = field(default_factory=list)
    sigma_bar_evaluation_rad: list[float] = field(default_factory=list)
    within_2sigma: list[bool] = field(default_factory=list)
    coverage_2sigma: list[float] = field(default_factory=list)
    coverage_2sigma_predictive: list[float] = field(default_factory=list)
    stopping_std: str = "latent"
    evaluation_m: list[float] = field(default_factory=list)
    noise_std_rad: list[list[float]] = field(default_factory=list)
    trial_offset_std_rad: list[list[float]] = field(default_factory=list)
    maps: list[GpPoseMap] = field(default_factory=list)
    measurements_to_epsilon: int | None = None


def learn_pose_map(measure: Callable[[float], tuple[np.ndarray, np.ndarray]], candidates_m,
                   forces_N, strategy: str, epsilon_rad: float, max_measurements: int,
                   truth: Callable[[float, np.ndarray], np.ndarray] | None = None,
                   station: dict | None = None, continue_to_max: bool = True,
                   evaluation_m=None, prior_mean=None, stopping_std: str = "latent",
                   min_location_length_scale_m: float | None = None,
                   max_location_length_scale_m: float | None = None,
                   residual_amplitude_bounds_rad=None, per_trial_offset: bool = False,
                   trial_offset_bounds_rad=None,
                   min_measurements_to_stop: int = MIN_MEASUREMENTS_TO_STOP) -> LearningRun:
    """Algorithm 4 (``strategy='active'``) or linear positioning (``'linear'``: the
    candidates in increasing order) from the first candidate.  With ``evaluation_m`` (fixed
    locations, none of them a candidate) and ``truth(X_w, forces)``, the true angles
    (len(forces), 3) there, each J also records the error columns over the evaluation set.
    ``prior_mean`` (X_w -> (3,) rad, default none: the zero-mean GP): every map's GP models
    the residual about it (``GpPoseMap.fit``).  ``stopping_std``: the std of sigma_bar and
    so of the stopping rule (``sigma_bar``); ``min_location_length_scale_m`` and
    ``max_location_length_scale_m``: the floor and the cap of every map's X_w length scale,
    ``residual_amplitude_bounds_rad`` the bounds of its signal amplitude (rad;
    ``GpPoseMap.fit``).  ``per_trial_offset``: each measurement is one trial, and every map
    is fitted with ``groups`` = the index of the measurement each sample came from (a
    per-trial offset, its std within ``trial_offset_bounds_rad``, rad), so that the latent
    std is that of the map alone; default off, the fits as before.
    ``min_measurements_to_stop``: the least J at which sigma_bar <= epsilon stops
    (``MIN_MEASUREMENTS_TO_STOP``, 2, Algorithm 4's own loop; ``stopping_measurements`` gives
    it for another rule from the same run)."""
    if stopping_std not in STOPPING_STDS:
        raise ValueError(f"stopping_std must be one of {STOPPING_STDS} (got {stopping_std!r})")
    if strategy not in STRATEGIES:
        raise ValueError(f"strategy must be one of {STRATEGIES} (got {strategy!r})")
    candidates = sorted(float(x) for x in candidates_m)
    if (evaluation_m is None) != (truth is None):
        raise ValueError("the true error needs both an evaluation set and its truth")
    evaluation = [] if evaluation_m is None else sorted(float(x) for x in evaluation_m)
    if evaluation_m is not None and not evaluation:
        raise ValueError("the evaluation set is empty")
    shared = [x for x in evaluation if any(abs(x - c) < 1e-9 for c in candidates)]
    if shared:
        raise ValueError(f"evaluation locations {shared} m are also candidates; the "
                         "evaluation set must be disjoint from the candidates")
    forces = np.asarray(forces_N, dtype=float)
    run = LearningRun(strategy, evaluation_m=evaluation, stopping_std=stopping_std)
    true_at = {x: np.asarray(truth(x, forces), dtype=float) for x in evaluation}
    if trial_offset_bounds_rad is not None and not per_trial_offset:
        raise ValueError("trial_offset_bounds_rad needs per_trial_offset=True")
    fit_options = {"prior_mean": prior_mean,
                   "min_location_length_scale_m": min_location_length_scale_m}
    if max_location_length_scale_m is not None:
        fit_options["max_location_length_scale_m"] = max_location_length_scale_m
    if residual_amplitude_bounds_rad is not None:
        fit_options["residual_amplitude_bounds_rad"] = residual_amplitude_bounds_rad
    if trial_offset_bounds_rad is not None:
        fit_options["trial_offset_bounds_rad"] = trial_offset_bounds_rad
    data_F, data_X, data_theta, data_trial = [], [], [], []
    location = candidates[0]
    while True:
        if location in run.sequence_m:
            raise RuntimeError(f"location {location} m was already measured")
        F, theta = measure(location)
        data_F.append(np.asarray(F, dtype=float))
        data_X.append(np.full(len(F), location))
        data_theta.append(np.asarray(theta, dtype=float))
        data_trial.append(np.full(len(F), len(run.sequence_m)))
        run.sequence_m.append(location)
        groups = np.concatenate(data_trial) if per_trial_offset else None
        gp = GpPoseMap.fit(np.concatenate(data_F), np.concatenate(data_X),
                           np.concatenate(data_theta), station, groups=groups, **fit_options)
        run.prior_mean = gp.prior_mean_kind
        run.maps.append(gp)
        run.noise_std_rad.append([float(v) for v in np.sqrt(gp.noise_variance())])
        run.trial_offset_std_rad.append([float(v) for v in
                                         np.sqrt(gp.trial_offset_variance())])
        unexplored = [x for x in candidates if x not in run.sequence_m]
        run.sigma_bar_rad.append(sigma_bar(gp, unexplored, forces, stopping_std))
        if evaluation:
            errors, stds, noisy = [], [], []
            for x in evaluation:
                mean, std = gp.predict(forces, x, include_noise=False)
                errors.append((mean - true_at[x]).ravel())
                stds.append(std.ravel())
                noisy.append(gp.predict(forces, x, include_noise=True)[1].ravel())
            errors, stds, noisy = (np.concatenate(v) for v in (errors, stds, noisy))
            run.coverage_2sigma.append(coverage(errors, stds))
            run.coverage_2sigma_predictive.append(coverage(errors, noisy))
            max_error, claimed = float(np.max(np.abs(errors))), float(np.max(stds))
            run.true_max_error_rad.append(max_error)
            run.true_rms_error_rad.append(float(np.sqrt(np.mean(errors**2))))
            run.sigma_bar_evaluation_rad.append(claimed)
            run.within_2sigma.append(bool(max_error <= 2.0 * claimed))
        J = len(run.sequence_m)
        if run.measurements_to_epsilon is None and run.sigma_bar_rad[-1] <= epsilon_rad \
                and (J >= min_measurements_to_stop or not unexplored):
            run.measurements_to_epsilon = J
        stop = J >= max_measurements or not unexplored or \
            (run.measurements_to_epsilon is not None and not continue_to_max)
        if stop:
            return run
        location = next_location(gp, unexplored, forces) if strategy == "active" else unexplored[0]


# ---- over the panel's two dimensions (issue 31; docs/panel_map.md) ------------------------
# The same Algorithm 4 on a ``learning.panel_map.PanelGpMap``: a location is [x, y] (m), the
# map has six joints.  The 1-D functions above are unchanged.

PANEL_STRATEGIES = ("active", "raster", "random")
REGION_GRID_POINTS = 21  # the continuous search's first grid, per axis


def _panel_stds(gp, locations, forces, include_noise: bool) -> np.ndarray:
    """The std (len(locations), len(forces), joints) rad at every location and force level,
    in one prediction."""
    locations = np.atleast_2d(np.asarray(locations, dtype=float))
    forces = np.asarray(forces, dtype=float)
    _, std = gp.predict(np.tile(forces, len(locations)), np.repeat(locations, len(forces), axis=0),
                        include_noise=include_noise)
    return std.reshape(len(locations), len(forces), -1)


def panel_accumulated_variance(gp, locations_m, forces) -> np.ndarray:
    """delta(x, y) of Eq. 5.8 (rad^2) at each [x, y] of ``locations_m`` (n,): trace(Sigma_u),
    the summed latent variance of every joint's angle at the force levels (the trace needs
    only the diagonal: each variance)."""
    return np.sum(_panel_stds(gp, locations_m, forces, False) ** 2, axis=(1, 2))


def panel_sigma_bar(gp, unexplored, forces, stopping_std: str = "predictive") -> float:
    """Eq. 5.11 (rad) over the unexplored [x, y] locations: the largest std of every joint
    at every force level (``stopping_std``: ``latent`` or ``predictive``); 0 for none."""
    if stopping_std not in STOPPING_STDS:
        raise ValueError(f"stopping_std must be one of {STOPPING_STDS} (got {stopping_std!r})")
    if len(unexplored) == 0:
        return 0.0
    return float(_panel_stds(gp, unexplored, forces, stopping_std == "predictive").max())


def panel_next_location(gp, unexplored, forces) -> list[float]:
    """argmax of Eq. 5.8 over the unexplored [x, y] candidates (the first of equal maxima)."""
    unexplored = [list(map(float, xy)) for xy in unexplored]
    return unexplored[int(np.argmax(panel_accumulated_variance(gp, unexplored, forces)))]


def search_region(gp, x_range_m, y_range_m, forces,
                  stopping_std: str = "predictive") -> tuple[list[float], float]:
    """The continuous search over the rectangle ``x_range_m`` x ``y_range_m`` (m; thesis
    6.2): the maximum of delta(x, y) (Eq. 5.8) by a ``REGION_GRID_POINTS`` grid per axis and
    a bounded L-BFGS-B refinement from its best point (scipy); returns ([x, y], sigma_bar
    of ``stopping_std`` over that grid)."""
    from scipy.optimize import minimize

    xs = np.linspace(*x_range_m, REGION_GRID_POINTS)
    ys = np.linspace(*y_range_m, REGION_GRID_POINTS)
    grid = [[x, y] for x in xs for y in ys]
    scores = panel_accumulated_variance(gp, grid, forces)
    start = grid[int(np.argmax(scores))]
    scale = np.array([np.ptp(xs), np.ptp(ys)])
    scale[scale == 0] = 1.0
    result = minimize(lambda u: -panel_accumulated_variance(gp, [u * scale], forces)[0],
                      np.asarray(start) / scale, method="L-BFGS-B",
                      bounds=[tuple(np.asarray(x_range_m) / scale[0]),
                              tuple(np.asarray(y_range_m) / scale[1])])
    best = result.x * scale if -result.fun >= max(scores) else np.asarray(start)
    return [float(v) for v in best], panel_sigma_bar(gp, grid, forces, stopping_std)


def raster_order(candidates_m) -> list[list[float]]:
    """The 2-D linear positioning: the candidates row by row in x, y rising in the first row,
    falling in the next (a serpentine, so that each next location is a neighbour, as linear
    positioning's constant increment is)."""
    rows: dict[float, list[float]] = {}
    for x, y in candidates_m:
        rows.setdefault(round(float(x), 9), []).append(float(y))
    order = []
    for k, x in enumerate(sorted(rows)):
        ys = sorted(rows[x], reverse=bool(k % 2))
        order += [[x, y] for y in ys]
    return order


@dataclass
class PanelLearningRun:
    """One strategy's run over the panel, per J = 1, 2, ...: ``measured_m`` ([x, y]),
    sigma_bar over the unexplored candidates (``stopping_std``), the true max error over the
    yardstick per joint (``true_max_error_rad``, J x 6) and over all joints
    (``true_max_error_all_rad``), the 2-sigma coverage of the latent and the predictive std,
    the fitted noise and per-trial offset stds; ``measurements_to_epsilon`` where Algorithm 4
    stops (None: never within the run)."""

    strategy: str
    measured_m: list = field(default_factory=list)
    sigma_bar_rad: list[float] = field(default_factory=list)
    true_max_error_rad: list[list[float]] = field(default_factory=list)
    true_max_error_all_rad: list[float] = field(default_factory=list)
    coverage_2sigma: list[float] = field(default_factory=list)
    coverage_2sigma_predictive: list[float] = field(default_factory=list)
    noise_std_rad: list[list[float]] = field(default_factory=list)
    trial_offset_std_rad: list[list[float]] = field(default_factory=list)
    measurements_to_epsilon: int | None = None
    stopping_std: str = "predictive"
    maps: list = field(default_factory=list)


def learn_panel_map(measure: Callable, candidates_m, forces_N, strategy: str, epsilon_rad: float,
                    max_measurements: int, fit: Callable, truth: Callable | None = None,
                    evaluation_m=None, seed: int = 0, stopping_std: str = "predictive",
                    min_measurements_to_stop: int = MIN_MEASUREMENTS_TO_STOP,
                    continue_to_max: bool = True, keep_maps: bool = False) -> PanelLearningRun:
    """Algorithm 4 (``active``), the raster (``raster_order``) or random locations
    (``random``: a uniform draw without replacement, ``seed``) over the [x, y] candidates,
    every strategy from the first raster location.  ``measure([x, y]) -> (F (n,), theta
    (n, 6))``; ``fit(F, XY, theta, groups) -> PanelGpMap`` (each measurement its own trial).
    With ``evaluation_m`` and ``truth([x, y], forces) -> (len(forces), 6)``, each J scores
    the map's true error and coverage there."""
    if strategy not in PANEL_STRATEGIES:
        raise ValueError(f"strategy must be one of {PANEL_STRATEGIES} (got {strategy!r})")
    order = raster_order(candidates_m)
    if strategy == "random":
        rest = order[1:]
        pick = np.random.default_rng(seed).permutation(len(rest))
        order = [order[0]] + [rest[i] for i in pick]
    forces = np.asarray(forces_N, dtype=float)
    evaluation = [] if evaluation_m is None else [list(map(float, xy)) for xy in evaluation_m]
    true_at = [np.asarray(truth(xy, forces), dtype=float) for xy in evaluation]
    run = PanelLearningRun(strategy, stopping_std=stopping_std)
    F_all, XY_all, theta_all, trial_all = [], [], [], []
    location = order[0]
    while True:
        F, theta = measure(location)
        F_all.append(np.asarray(F, dtype=float))
        XY_all.append(np.tile(location, (len(F), 1)))
        theta_all.append(np.asarray(theta, dtype=float))
        trial_all.append(np.full(len(F), len(run.measured_m)))
        run.measured_m.append(location)
        gp = fit(np.concatenate(F_all), np.vstack(XY_all), np.vstack(theta_all),
                 np.concatenate(trial_all))
        if keep_maps:
            run.maps.append(gp)
        run.noise_std_rad.append(gp.noise_std_rad())
        run.trial_offset_std_rad.append(gp.trial_offset_std_rad())
        unexplored = [xy for xy in order if xy not in run.measured_m]
        run.sigma_bar_rad.append(panel_sigma_bar(gp, unexplored, forces, stopping_std))
        if evaluation:
            errors, latent, noisy = [], [], []
            for xy, true in zip(evaluation, true_at):
                mean, std = gp.predict(forces, xy, include_noise=False)
                errors.append(mean - true)
                latent.append(std)
                noisy.append(gp.predict(forces, xy, include_noise=True)[1])
            errors, latent, noisy = (np.vstack(v) for v in (errors, latent, noisy))
            run.true_max_error_rad.append(np.max(np.abs(errors), axis=0).tolist())
            run.true_max_error_all_rad.append(float(np.max(np.abs(errors))))
            run.coverage_2sigma.append(coverage(errors, latent))
            run.coverage_2sigma_predictive.append(coverage(errors, noisy))
        J = len(run.measured_m)
        if run.measurements_to_epsilon is None and run.sigma_bar_rad[-1] <= epsilon_rad \
                and (J >= min_measurements_to_stop or not unexplored):
            run.measurements_to_epsilon = J
        if J >= max_measurements or not unexplored or \
                (run.measurements_to_epsilon is not None and not continue_to_max):
            return run
        if strategy == "active":
            location = panel_next_location(gp, unexplored, forces)
        else:
            location = unexplored[0]
