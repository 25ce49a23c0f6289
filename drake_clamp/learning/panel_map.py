"""The GP pose map over the panel's two dimensions: theta_i(F_z, x, y) for the six joints of
the spatial station (issue 31 item 2; docs/panel_map.md).  The planar map
(``learning.gp_pose_map``) with a second location input; no Drake here.

* One scikit-learn GP per joint (``JointGp``) over W = [F_z / 10 N, x / 0.1 m, y / 0.1 m]
  and, with ``groups``, the trial's code: kernel C * RBF(F_z, x, y; anisotropic) +
  C_g * [same trial] + White, as the planar map's honest one (``GpPoseMap.fit`` with
  ``groups``): each measurement is one clamping, whose poses share an offset (here the F/T
  sensor's tare, taken once per run on a noisy reading, which every later reading keeps),
  which C * RBF + White could only call white noise and average away.
* The latent std (``include_noise=False``) is that of the smooth map, the uncertainty the
  trials' unknown offsets leave included; the predictive std (``include_noise=True``)
  that of a new clamping's pose: the fitted white noise and a new trial's offset added.
  Algorithm 4's stopping rule uses the predictive one, as the planar map's default.
* About a prior mean m(F_z, x, y) -> (6,) rad (``PanelPriorMean``): the GP models the
  residual theta - m, scaled by its RMS, not centred, so far from the data the map is m.
* Both location length scales have a floor (``min_location_length_scale_m``) and the
  residual's amplitude and the per-trial offset's have bounds in rad
  (``residual_amplitude_bounds_rad``, ``trial_offset_bounds_rad``: one (lo, hi) or one per
  joint), as the planar map's.
"""

from __future__ import annotations

import warnings

import numpy as np
from sklearn.exceptions import ConvergenceWarning
from sklearn.gaussian_process.kernels import ConstantKernel, WhiteKernel

from drake_clamp.learning.gp_pose_map import (FORCE_SCALE_N, LENGTH_SCALE_BOUNDS,
                                              LOCATION_SCALE_M, NO_TRIAL, NOISE_LEVEL_BOUNDS,
                                              SIGNAL_LEVEL_BOUNDS, TRIAL_OFFSET_LEVEL_BOUNDS,
                                              ColumnRBF, JointGp, SameTrial, joint_predictions,
                                              trial_codes)

TRIAL_COLUMN = 3  # inputs [F_z, x, y, trial]
_BLAS = []  # the process's ThreadpoolController, made once (finding the libraries takes 20 ms)


def one_blas_thread():
    """A context with one BLAS thread: a GP's solves are small, and several threads thrash
    on a shared machine (30 ms an 18 x 18 triangular solve with two, 0.2 ms with one)."""
    if not _BLAS:
        from threadpoolctl import ThreadpoolController
        _BLAS.append(ThreadpoolController())
    return _BLAS[0].limit(limits=1, user_api="blas")


def panel_inputs(force_N, location_m) -> np.ndarray:
    """The GP's inputs (n, 3): [F_z / FORCE_SCALE_N, x / LOCATION_SCALE_M, y /
    LOCATION_SCALE_M]; one [x, y] ``location_m`` is broadcast to every force, or give one
    per force (n, 2)."""
    force = np.atleast_1d(np.asarray(force_N, dtype=float)).ravel()
    location = np.broadcast_to(np.asarray(location_m, dtype=float), (len(force), 2))
    return np.column_stack([force / FORCE_SCALE_N, location / LOCATION_SCALE_M])


class PanelPriorMean:
    """m(F_z, x, y) = theta_0 + F_z g(x, y) (rad): the seated pose ``theta0_rad`` (6,) and
    the pose's change per newton of normal force ``g`` (rad/N), given on the grid
    ``x_m`` x ``y_m`` as ``g_rad_per_N`` (nx, ny, 6) and interpolated by a bicubic spline
    per joint (``scipy.interpolate.RectBivariateSpline``; beyond the grid, clamped to its
    edge).  Linear in F_z: the first-order statics of a linear panel through the arm's
    Jacobian (``experiments.panel_map.plate_prior_mean`` makes it)."""

    def __init__(self, theta0_rad, x_m, y_m, g_rad_per_N, kind: str = "plate"):
        from scipy.interpolate import RectBivariateSpline

        self.theta0_rad = np.asarray(theta0_rad, dtype=float).ravel()
        self.x_m, self.y_m = (np.asarray(v, dtype=float).ravel() for v in (x_m, y_m))
        self.g_rad_per_N = np.asarray(g_rad_per_N, dtype=float).reshape(
            len(self.x_m), len(self.y_m), len(self.theta0_rad))
        order = min(3, len(self.x_m) - 1), min(3, len(self.y_m) - 1)
        self.kind = kind
        self._splines = [RectBivariateSpline(self.x_m, self.y_m, self.g_rad_per_N[:, :, j],
                                             kx=order[0], ky=order[1], s=0)
                         for j in range(len(self.theta0_rad))]

    def g(self, location_m) -> np.ndarray:
        """g at each location (n, 6) rad/N; ``location_m`` (2,) or (n, 2)."""
        xy = np.atleast_2d(np.asarray(location_m, dtype=float))
        x = np.clip(xy[:, 0], self.x_m[0], self.x_m[-1])
        y = np.clip(xy[:, 1], self.y_m[0], self.y_m[-1])
        return np.column_stack([s.ev(x, y) for s in self._splines])

    def at(self, force_N, location_m) -> np.ndarray:
        """m at each input (n, 6): one location for every force, or one per force."""
        force = np.atleast_1d(np.asarray(force_N, dtype=float)).ravel()
        xy = np.broadcast_to(np.asarray(location_m, dtype=float), (len(force), 2))
        return self.theta0_rad + force[:, None] * self.g(xy)


def _level(bounds_rad, scale: float, default) -> tuple:
    """A ConstantKernel's (value, bounds) for an amplitude within ``bounds_rad`` (lo, hi)
    rad, in the targets' units (scale^2), or ``default`` (a level range) without bounds."""
    if bounds_rad is None:
        lo, hi = default
    else:
        lo, hi = ((float(v) / scale) ** 2 for v in bounds_rad)
    return float(np.clip(1.0, lo, hi)), (lo, hi)


def _per_joint(bounds, joints: int) -> list:
    if bounds is None:
        return [None] * joints
    b = np.asarray(bounds, dtype=float)
    return [tuple(b)] * joints if b.shape == (2,) else [tuple(row) for row in b.reshape(joints, 2)]


class PanelGpMap:
    """theta_i(F_z, x, y), i = 1..6 (``fit``; ``predict`` gives means and stds in rad)."""

    def __init__(self, models: list, prior_mean: PanelPriorMean | None = None,
                 per_trial: bool = False):
        self.models = models
        self.prior_mean = prior_mean
        self.per_trial = per_trial  # fitted with ``groups``: inputs carry the trial column

    @property
    def num_joints(self) -> int:
        return len(self.models)

    @classmethod
    def fit(cls, force_N, location_m, theta_rad, prior_mean: PanelPriorMean | None = None,
            groups=None, min_location_length_scale_m: float | None = None,
            residual_amplitude_bounds_rad=None, trial_offset_bounds_rad=None,
            seed: int = 0, restarts: int = 2) -> "PanelGpMap":
        """One GP per joint on samples (F_z (n,) N, [x, y] (n, 2) m) -> theta (n, J) rad;
        about ``prior_mean`` if given; ``groups`` (n,): each sample's trial (a per-trial
        offset term).  See the module for the bounds."""
        X = panel_inputs(force_N, location_m)
        theta = np.asarray(theta_rad, dtype=float).reshape(len(X), -1)
        if prior_mean is not None:
            theta = theta - prior_mean.at(force_N, location_m)
        per_trial = groups is not None
        if per_trial:
            X = np.column_stack([X, trial_codes(groups, len(X))])
        lo, hi = LENGTH_SCALE_BOUNDS
        floor = lo if min_location_length_scale_m is None else \
            min(max(lo, min_location_length_scale_m / LOCATION_SCALE_M), hi)
        start = max(1.0, floor)
        joints = theta.shape[1]
        amplitudes = _per_joint(residual_amplitude_bounds_rad, joints)
        offsets = _per_joint(trial_offset_bounds_rad, joints)
        centred = prior_mean is None
        models = []
        with warnings.catch_warnings(), one_blas_thread():
            warnings.simplefilter("ignore", ConvergenceWarning)
            for j in range(joints):
                _, scale = JointGp.target_units(theta[:, j], centred)
                kernel = ConstantKernel(*_level(amplitudes[j], scale, SIGNAL_LEVEL_BOUNDS)) * \
                    ColumnRBF([1.0, start, start], [(lo, hi), (floor, hi), (floor, hi)],
                              columns=(0, 1, 2)) + \
                    WhiteKernel(noise_level=1e-4, noise_level_bounds=NOISE_LEVEL_BOUNDS)
                if per_trial:
                    kernel = kernel + ConstantKernel(
                        *_level(offsets[j], scale, TRIAL_OFFSET_LEVEL_BOUNDS)) * \
                        SameTrial(TRIAL_COLUMN)
                models.append(JointGp.fit(kernel, X, theta[:, j], centred=centred,
                                          n_restarts_optimizer=restarts, random_state=seed))
        return cls(models, prior_mean, per_trial)

    def _inputs(self, force_N, location_m) -> np.ndarray:
        X = panel_inputs(force_N, location_m)
        return np.column_stack([X, np.full(len(X), NO_TRIAL)]) if self.per_trial else X

    def predict(self, force_N, location_m,
                include_noise: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """(mean (n, J), std (n, J)) rad at the inputs: the latent std, or with
        ``include_noise`` the predictive one (a new clamping's pose)."""
        with one_blas_thread():
            mean, std = joint_predictions(self.models, self._inputs(force_N, location_m),
                                          include_noise)
        if self.prior_mean is not None:
            mean = mean + self.prior_mean.at(force_N, location_m)
        return mean, std

    def noise_std_rad(self) -> list[float]:
        return [float(np.sqrt(m.noise_variance())) for m in self.models]

    def trial_offset_std_rad(self) -> list[float]:
        return [float(np.sqrt(m.trial_offset_variance())) for m in self.models]

    def kernels(self) -> list[str]:
        return [str(m.kernel_) for m in self.models]
