"""The Gaussian-process robot pose map Theta(F_z, X_w) of thesis chapter 5 (Eqs. 5.3-5.7).

One scikit-learn ``GaussianProcessRegressor`` per joint over W = [F_z, X_w].  Choices, and
why:

* inputs scaled to F_z / 10 N and X_w / 0.1 m, so that one length-scale bound fits both;
* kernel C * RBF(anisotropic) + White: the pose varies smoothly with both force and
  location (an RBF), at different rates along each (anisotropic length scales), and the
  measured angles carry encoder and settling noise (the white term is Eq. 5.4's sigma^2);
  hyperparameters by maximum marginal likelihood, with a fixed optimizer seed;
* the X_w length scale no shorter than the beam allows (``location_length_scale_floor_m``:
  the free length at the nearest measured location) when the caller gives that floor; with
  two or three locations maximum likelihood otherwise settles on a length far shorter than
  their spacing, and between them the map falls back to its prior;
* targets normalised as ``normalize_y=True`` would (``JointGp``, done by hand so that only
  scikit-learn's public API is used): the thesis's GP is zero-mean (Eq. 5.4); here the
  zero-mean GP models each joint's angle minus its training mean, scaled by its training
  spread.  A literal zero mean would pull predictions away from the data towards 0 rad, 2 rad
  from the real pose.
* or, beyond the thesis, a prior mean m(X_w) -> (3,) rad that knows the robot (``prior_mean``;
  chapter 5 gives the kinematic pose of the unloaded contact at X_w): each joint's GP is then
  zero-mean on the residual theta - m(X_w), scaled by the residual's RMS (not centred: far
  from the data the prediction is m itself), and ``predict`` adds m back.  A deterministic
  mean leaves the std as it is for the residual's GP.  A map file stores a prior mean only
  as a ``TabulatedPriorMean`` (values on a location grid, cubic-spline interpolated).
* or a prior mean m(F_z, X_w) that also knows the load (``TabulatedLoadedPriorMean``, values
  on a (X_w, F_z) grid, bicubic-spline interpolated; chapter 5's ``loaded``: the pose the
  joint sensor reads with the nominal workpiece deflected by F_z), the GP then modelling
  theta - m(F_z, X_w) the same way.

Beyond the thesis, all opt-in (without them every fit and prediction is bit for bit as
before):

* a per-trial offset (``groups``, (n,): the trial each sample was measured in; chapter 5
  measures each location in one trial).  A trial moves all of its poses together (the
  re-clamped guide, the joints' deadband, F/T drift), which C * RBF + White can only call
  white noise, averaged down over the trial's poses, or signal.  With ``groups`` each joint's
  kernel is C * RBF(F_z, X_w) + C_g * [same trial] + White: the inputs get a third column,
  the trial's code (``trial_codes``), that the RBF ignores (``ColumnRBF``) and
  ``SameTrial`` reads; a prediction belongs to no trial (``NO_TRIAL``, k = 0 with every
  input, itself included).  So the latent std (``include_noise=False``, the stopping rule's)
  is that of the smooth map f alone: without the white noise and without a trial's own
  offset variance C_g, but with the uncertainty about f that the training trials' unknown
  offsets leave (with one trial, the map's level is uncertain by up to its offset).  The
  predictive std (``include_noise=True``) is that of a new trial's measurement: white noise
  and C_g added.  C_g is fitted within ``trial_offset_bounds_rad`` (rad), default a level of
  1e-8 to 1 in units of the targets' spread squared (``TRIAL_OFFSET_LEVEL_BOUNDS``): an
  offset no larger than the targets it is part of.  With two or three trials maximum
  likelihood cannot tell C_g from C well; bounds from the trial variation and the prior's
  error make the std honest.  On tests/test_gp_correlated.py's case (J = 2..6 trials with
  3 mrad offsets, a 2 mrad residual): 2-sigma coverage of the truth 0.90 with both
  amplitudes bounded to 2-6 mrad, 0.84 with the offset's amplitude free, 0.67 with neither bounded;
  without the term 0.40 and 0.22;
* the residual's signal amplitude bounded in rad (``residual_amplitude_bounds_rad``: (lo,
  hi), or one pair per joint; lo == hi fixes it).  The targets are scaled by their RMS (about
  a prior mean; by their std without one), so a bound in rad becomes the level bounds
  ((lo / scale)^2, (hi / scale)^2) of C, scale being that joint's RMS in rad.  For: a prior
  mean whose error is known (a tolerance study) to be at most a few mrad; left free, two
  close locations whose trials differ by a few mrad make a residual slope that the long X_w
  length scale extrapolates across the beam (issue 29: 4.1 -> 38.6 mrad from J = 1 to 2).
  Bounded at the prior's known error, the residual's prior std is at most that error, and
  two close trials can no longer buy a steep slope with a large amplitude: they differ by
  noise instead (tests/test_gp_correlated.py: 3.8 -> 53 mrad unbounded, 3.8 -> 1.8 mrad
  bounded at 3 mrad);
* the X_w length scale's upper bound (``max_location_length_scale_m``, m; default 10 m, the
  generic bound), for a cap the caller can justify (e.g. over how far the prior's error is
  known to stay correlated): a long length scale is what carries a slope fitted between two
  close locations across the beam;
* ``restarts``: the optimizer's restarts per joint (default 2, as before).

A per-trial map is saved (``save``, joblib) as format version 5, other maps still as 4;
``map_file``'s JSON map stores C * RBF + White only and refuses a per-trial one.

Predictions give the mean and standard deviation (Eqs. 5.6-5.7) and, for Eq. 5.8, the joint
covariance over a set of inputs.  Both are of the latent function theta_i(W) by default,
as Eq. 5.7 is: scikit-learn's predictive variance with a ``+ WhiteKernel`` kernel is that of
a new noisy measurement, k(W, W) including the fitted noise level, so the fitted noise
(times the target scale squared) is taken off again; ``include_noise=True`` keeps it (the
predictive std, that of a new measurement).  No Drake here.
"""

from __future__ import annotations

import dataclasses
import json
import warnings
from pathlib import Path

import joblib
import numpy as np
from sklearn.exceptions import ConvergenceWarning
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import (RBF, ConstantKernel, Kernel, Product, Sum,
                                              WhiteKernel)
from threadpoolctl import threadpool_limits

from drake_clamp.errors import UserError
from drake_clamp.learning.force_grid import ForceGridMap

# 2: an optional tabulated prior mean; 3: the joints' GPs are ``JointGp`` (scikit-learn's
# public API only); 4: the prior mean may be over (F_z, X_w) (``TabulatedLoadedPriorMean``).
# Versions 1-3 are still read.  5: a map with a per-trial offset (``groups``; its kernels
# ``ColumnRBF`` and ``SameTrial``), written only for such a map, so that a reader of version
# 4 refuses it by its version instead of failing to unpickle it; other maps are still 4.
FORMAT_VERSION = 4
PER_TRIAL_FORMAT_VERSION = 5
READ_VERSIONS = (1, 2, 3, 4, 5)
FORCE_SCALE_N = 10.0
LOCATION_SCALE_M = 0.1


class PoseMapFileError(UserError):
    """A pose-map file that cannot be used: missing, corrupt, another version, or learned
    for another station."""


def scaled_inputs(force_N, location_m) -> np.ndarray:
    """The GP's inputs (n, 2): [F_z / FORCE_SCALE_N, X_w / LOCATION_SCALE_M], dimensionless;
    a scalar ``location_m`` is broadcast to every force."""
    force = np.atleast_1d(np.asarray(force_N, dtype=float))
    location = np.broadcast_to(np.asarray(location_m, dtype=float), force.shape)
    return np.column_stack([force / FORCE_SCALE_N, location / LOCATION_SCALE_M])


class TabulatedPriorMean:
    """A prior mean m(X_w) -> (3,) rad given by its values on a location grid, interpolated by
    a cubic spline (beyond the grid: the spline's end tangent, linear).  Storable (``to_json``
    / ``from_json``), so a map with it round-trips through a file.

    ``kind``: what the values are (e.g. ``"kinematic"``), kept for the record."""

    def __init__(self, locations_m, theta_rad, kind: str = "tabulated"):
        from scipy.interpolate import CubicSpline

        self.locations_m = np.asarray(locations_m, dtype=float).ravel()
        self.theta_rad = np.asarray(theta_rad, dtype=float).reshape(len(self.locations_m), -1)
        if len(self.locations_m) < 2 or np.any(np.diff(self.locations_m) <= 0):
            raise ValueError("a tabulated prior mean needs at least 2 increasing locations")
        if not np.all(np.isfinite(self.theta_rad)):
            raise ValueError("a tabulated prior mean must be finite")
        self.kind = str(kind)
        self._spline = CubicSpline(self.locations_m, self.theta_rad, axis=0)
        self._slope = self._spline.derivative()

    @classmethod
    def from_function(cls, function, locations_m, kind: str = "tabulated") -> "TabulatedPriorMean":
        """Tabulates ``function(X_w) -> (3,)`` at ``locations_m``."""
        locations = np.asarray(locations_m, dtype=float).ravel()
        return cls(locations, [np.asarray(function(float(x)), dtype=float) for x in locations],
                   kind)

    def __call__(self, location_m) -> np.ndarray:
        """m at ``location_m``: (3,) for a scalar, (n, 3) for n locations."""
        x = np.asarray(location_m, dtype=float)
        flat = x.ravel()
        lo, hi = self.locations_m[0], self.locations_m[-1]
        inside = np.clip(flat, lo, hi)
        values = self._spline(inside) + self._slope(inside) * (flat - inside)[:, None]
        return values[0] if x.ndim == 0 else values.reshape(x.shape + (self.theta_rad.shape[1],))

    def to_json(self) -> dict:
        return {"kind": self.kind, "interpolation": "cubic spline (linear beyond the grid)",
                "locations_m": self.locations_m.tolist(), "theta_rad": self.theta_rad.tolist()}

    @classmethod
    def from_json(cls, data: dict) -> "TabulatedPriorMean":
        return cls(data["locations_m"], data["theta_rad"], data.get("kind", "tabulated"))


class TabulatedLoadedPriorMean:
    """A prior mean m(F_z, X_w) -> (3,) rad given by its values on a (X_w, F_z) grid,
    interpolated by a bicubic spline per joint (``scipy.interpolate.RectBivariateSpline``;
    beyond the grid in either input: the spline's edge tangent, linear).  Storable
    (``to_json`` / ``from_json``) like ``TabulatedPriorMean``; ``uses_force`` tells the GP
    to evaluate it at each input's force too.

    ``theta_rad``: (locations, forces, 3).  ``kind``: what the values are (e.g.
    ``"loaded"``), kept for the record."""

    uses_force = True

    def __init__(self, locations_m, forces_N, theta_rad, kind: str = "tabulated-loaded"):
        from scipy.interpolate import RectBivariateSpline

        self.locations_m = np.asarray(locations_m, dtype=float).ravel()
        self.forces_N = np.asarray(forces_N, dtype=float).ravel()
        nx, nf = len(self.locations_m), len(self.forces_N)
        self.theta_rad = np.asarray(theta_rad, dtype=float).reshape(nx, nf, -1)
        for name, grid in (("locations", self.locations_m), ("forces", self.forces_N)):
            if len(grid) < 4 or np.any(np.diff(grid) <= 0):
                raise ValueError("a tabulated loaded prior mean needs at least 4 increasing "
                                 f"{name}")
        if not np.all(np.isfinite(self.theta_rad)):
            raise ValueError("a tabulated prior mean must be finite")
        self.kind = str(kind)
        self._splines = [RectBivariateSpline(self.locations_m, self.forces_N,
                                             self.theta_rad[:, :, j], kx=3, ky=3, s=0)
                         for j in range(self.theta_rad.shape[2])]

    def at(self, force_N, location_m) -> np.ndarray:
        """m at each input (n, 3); a scalar ``location_m`` is broadcast to every force."""
        force = np.atleast_1d(np.asarray(force_N, dtype=float)).ravel()
        location = np.broadcast_to(np.asarray(location_m, dtype=float), force.shape).ravel()
        x = np.clip(location, self.locations_m[0], self.locations_m[-1])
        f = np.clip(force, self.forces_N[0], self.forces_N[-1])
        dx, df = location - x, force - f
        return np.column_stack([s.ev(x, f) + s.ev(x, f, dx=1) * dx + s.ev(x, f, dy=1) * df
                                for s in self._splines])

    def __call__(self, force_N, location_m) -> np.ndarray:
        """m(F_z, X_w): (3,) for scalars, else (n, 3) (``at``)."""
        values = self.at(force_N, location_m)
        return values[0] if np.ndim(force_N) == 0 and np.ndim(location_m) == 0 else values

    def to_json(self) -> dict:
        return {"kind": self.kind, "inputs": "[F_z, X_w]",
                "interpolation": "bicubic spline (linear beyond the grid)",
                "locations_m": self.locations_m.tolist(), "forces_N": self.forces_N.tolist(),
                "theta_rad": self.theta_rad.tolist()}

    @classmethod
    def from_json(cls, data: dict) -> "TabulatedLoadedPriorMean":
        return cls(data["locations_m"], data["forces_N"], data["theta_rad"],
                   data.get("kind", "tabulated-loaded"))


TABULATED_PRIOR_MEANS = (TabulatedPriorMean, TabulatedLoadedPriorMean)


def prior_mean_from_json(data: dict):
    """A stored prior mean: over X_w alone (``TabulatedPriorMean``) or, with ``forces_N``,
    over (F_z, X_w) (``TabulatedLoadedPriorMean``)."""
    return (TabulatedLoadedPriorMean if "forces_N" in data else TabulatedPriorMean).from_json(data)


def prior_values(prior_mean, location_m, force_N=None) -> np.ndarray:
    """The prior mean at every input (n, 3) rad; zeros without a prior mean (``None``).  A
    prior mean over X_w alone is evaluated once per distinct location; one that
    ``uses_force`` (``TabulatedLoadedPriorMean``) at each (``force_N``, ``location_m``)."""
    location = np.atleast_1d(np.asarray(location_m, dtype=float)).ravel()
    if prior_mean is None:
        return np.zeros((len(location), 3))
    if getattr(prior_mean, "uses_force", False):
        if force_N is None:
            raise ValueError("this prior mean depends on the force: give force_N")
        return prior_mean.at(np.broadcast_to(np.asarray(force_N, dtype=float), location.shape),
                             location)
    distinct, index = np.unique(location, return_inverse=True)
    values = np.array([np.asarray(prior_mean(float(x)), dtype=float).reshape(-1)
                       for x in distinct])
    return values[index.ravel()]


class ResidualGaussianProcessRegressor(GaussianProcessRegressor):
    """Kept only so that map files of format version 2 (which pickled it) still load: a
    plain ``GaussianProcessRegressor`` as scikit-learn restores it.  New maps use
    ``JointGp``; ``GpPoseMap`` wraps a loaded one with ``JointGp.wrap``."""


def _far_point(X_train: np.ndarray) -> np.ndarray:
    """An input so far from every training input that the RBF correlation with each is 0.0
    in floating point (1e6 scaled units against length scales of at most 1e2)."""
    return np.max(np.abs(X_train), axis=0, keepdims=True) + 1e6


class JointGp:
    """One joint's GP: a scikit-learn ``GaussianProcessRegressor`` (``normalize_y=False``)
    on targets made dimensionless here, (y - offset) / scale, and predictions scaled back
    (mean * scale + offset, std * scale, cov * scale^2).  Only scikit-learn's public API.

    * zero prior mean (the thesis's, ``centred=True``): offset = the targets' mean and
      scale = their std, what ``normalize_y=True`` does;
    * about a prior mean (``centred=False``): the targets are the residual theta - m(X_w),
      whose prior mean is 0, so offset = 0 and scale = their RMS: far from the data the
      prediction is m itself.

    ``noise_scale``: what turns the WhiteKernel's noise level into rad^2 (= ``scale``, except
    for a wrapped legacy regressor that normalised its targets inside, see ``wrap``)."""

    def __init__(self, regressor: GaussianProcessRegressor, offset: float = 0.0,
                 scale: float = 1.0, noise_scale: float | None = None):
        self.regressor = regressor
        self.offset = float(offset)
        self.scale = float(scale)
        self.noise_scale = self.scale if noise_scale is None else float(noise_scale)

    @staticmethod
    def target_units(y, centred: bool = True) -> tuple[float, float]:
        """(offset, scale) rad of the targets ``y``: their mean and std (``centred``), or 0
        and their RMS (about a prior mean); a scale of 1 for targets all but constant."""
        y = np.asarray(y, dtype=float).ravel()
        offset = float(np.mean(y)) if centred else 0.0
        spread = float(np.std(y)) if centred else float(np.sqrt(np.mean(y**2)))
        return offset, (spread if spread > 1e-12 else 1.0)

    @classmethod
    def fit(cls, kernel, X, y, centred: bool = True, **options) -> "JointGp":
        y = np.asarray(y, dtype=float).ravel()
        offset, scale = cls.target_units(y, centred)
        regressor = GaussianProcessRegressor(kernel, normalize_y=False, **options)
        return cls(regressor.fit(X, (y - offset) / scale), offset, scale)

    @classmethod
    def wrap(cls, model) -> "JointGp":
        """A ``JointGp`` as it is; a fitted ``GaussianProcessRegressor`` (a map file of
        version 1 or 2, or one built by hand) as one whose predictions are its own.  Its
        target scale, which the fitted noise level is in units of, is read off its public
        ``predict``: far from the data the predictive variance is the prior's,
        scale^2 k(W, W), and ``kernel_.diag`` gives k(W, W)."""
        if isinstance(model, JointGp):
            return model
        far = _far_point(model.X_train_)
        _, std = model.predict(far, return_std=True)
        prior = float(model.kernel_.diag(far)[0])
        return cls(model, 0.0, 1.0, float(std[0]) / np.sqrt(prior) if prior > 0 else 1.0)

    @property
    def kernel_(self):
        """The fitted kernel (in the dimensionless target units)."""
        return self.regressor.kernel_

    def noise_variance(self) -> float:
        """The fitted white-noise variance in rad^2 (Eq. 5.4's sigma^2)."""
        return _white_noise_level(self.kernel_) * self.noise_scale**2

    def trial_offset_variance(self) -> float:
        """The fitted per-trial offset's variance s_g^2 in rad^2 (0 without the term)."""
        return _trial_offset_level(self.kernel_) * self.noise_scale**2

    @property
    def per_trial(self) -> bool:
        """Whether this GP was fitted with a trial column (``TRIAL_COLUMN``)."""
        return self.regressor.X_train_.shape[1] > TRIAL_COLUMN

    def predict(self, X, return_std: bool = False, return_cov: bool = False):
        """As ``GaussianProcessRegressor.predict``, in rad: the predictive (noisy) std or
        covariance, the fitted noise included."""
        if return_cov:
            mean, cov = self.regressor.predict(X, return_cov=True)
            return mean * self.scale + self.offset, cov * self.scale**2
        if return_std:
            mean, std = self.regressor.predict(X, return_std=True)
            return mean * self.scale + self.offset, std * self.scale
        return self.regressor.predict(X) * self.scale + self.offset


def _forces(force_N) -> np.ndarray:
    """Each input's F_z (n,) N."""
    return np.atleast_1d(np.asarray(force_N, dtype=float)).ravel()


def _locations(force_N, location_m) -> np.ndarray:
    """Each input's X_w (n,) m, as given (a scalar broadcast to every force)."""
    force = np.atleast_1d(np.asarray(force_N, dtype=float))
    return np.broadcast_to(np.asarray(location_m, dtype=float), force.shape).ravel()


# The bounds of the RBF length scales, in the scaled units of ``scaled_inputs``: 5e-2 to 1e2
# (0.5 N to 1 kN of F_z, 5 mm to 10 m of X_w); a fit may raise the X_w floor
# (``min_location_length_scale_m``).
LENGTH_SCALE_BOUNDS = (5e-2, 1e2)


# The white noise level's bounds, in units of the targets' spread (their std, or about a
# prior mean their RMS): up to 1, noise as large as the targets.  About a prior mean that
# explains nearly all of the pose (``loaded``) the residual may be mostly noise: the
# controller's settled shear zig-zags it by +/-0.015 rad from one force step to the next at
# 20 N (workpiece cfrp-3), 0.5 of its RMS.  With the old upper bound of 0.1 maximum
# likelihood had to call that signal, at the shortest force length scale (0.5 N), and the
# map was 0.017 rad off at an unmeasured location where its prior alone was 0.005 off; up to
# 1 it fits a noise level of 0.5-0.6, a 1.5-3 (15-30 N) force length scale and is 0.004 off.
# The zero and kinematic maps fit 1e-3 or less and are unchanged.
NOISE_LEVEL_BOUNDS = (1e-8, 1.0)


def location_length_scale_floor_m(clamp_length_m: float, nearest_location_m: float) -> float:
    """The shortest X_w length scale the pose map can physically have (m): the beam's free
    length at the measured location nearest the clamp, L = X_w - clamp length.

    Why: the pose at (F_z, X_w) depends on X_w through the seat of the tool on the guide
    (the arm's inverse kinematics, smooth over its links' lengths, 0.2-0.3 m on the MICO) and
    through the beam's compliance at the load point, Euler-Bernoulli's L^3 / 3EI for the
    deflection and L^2 / 2EI for the guide's rotation.  A power L^n about L0 departs from its
    tangent line by as much as that line changes only over a distance of the order of L0
    itself (the ratio of the second-order to the first-order term is (n - 1) h / 2 L0), so
    no term changes shape over less than the free length; a squared-exponential kernel with
    a shorter length scale claims wiggles the beam cannot make.  With two or three measured
    locations maximum likelihood picks such a length anyway (nothing in the data forbids it)
    and the map collapses to the prior between them (issue 18)."""
    return max(float(nearest_location_m) - float(clamp_length_m), 0.0)


# The per-trial offset's level bounds, in units of the targets' spread squared (as the
# noise's): an offset shared by a trial's poses may be as large as the targets' own spread
# (about a prior mean that explains the pose, the residual may be mostly offset), no larger.
TRIAL_OFFSET_LEVEL_BOUNDS = (1e-8, 1.0)
# The signal amplitude's level bounds without ``residual_amplitude_bounds_rad`` (units of the
# targets' spread squared), as before.
SIGNAL_LEVEL_BOUNDS = (1e-3, 1e3)
# With trials given, each input is [F_z / FORCE_SCALE_N, X_w / LOCATION_SCALE_M, trial]; the
# trial is an integer code 0, 1, ... for a training sample and NO_TRIAL for a prediction.
TRIAL_COLUMN = 2
NO_TRIAL = -1.0


class ColumnRBF(RBF):
    """scikit-learn's ``RBF`` on the input columns ``columns`` only (the others, e.g. the
    trial code, ignored)."""

    def __init__(self, length_scale=1.0, length_scale_bounds=(1e-5, 1e5), columns=(0, 1)):
        super().__init__(length_scale, length_scale_bounds)
        self.columns = columns  # as given: scikit-learn's clone checks it is

    def __call__(self, X, Y=None, eval_gradient=False):
        columns = list(self.columns)
        X = np.atleast_2d(X)[:, columns]
        Y = None if Y is None else np.atleast_2d(Y)[:, columns]
        return super().__call__(X, Y, eval_gradient)

    def diag(self, X):
        return np.ones(np.atleast_2d(X).shape[0])


class SameTrial(Kernel):
    """k(W, W') = 1 if W and W' come from the same trial, else 0, on the trial code in input
    column ``column`` (an integer >= 0); an input of no trial (a negative code,
    ``NO_TRIAL``: every prediction) has k = 0 with everything, itself included, so that a
    prediction is of the smooth map alone.  No hyperparameters: the amplitude is a
    ``ConstantKernel`` factor.  k = Phi Phi^T with Phi the one-hot trial indicator (all zero
    for no trial), so positive semi-definite."""

    def __init__(self, column: int = TRIAL_COLUMN):
        self.column = column

    def _codes(self, X):
        return np.atleast_2d(X)[:, int(self.column)]

    def __call__(self, X, Y=None, eval_gradient=False):
        a = self._codes(X)
        b = a if Y is None else self._codes(Y)
        K = ((a[:, None] == b[None, :]) & (a[:, None] >= 0)).astype(float)
        if eval_gradient:
            if Y is not None:
                raise ValueError("Gradient can only be evaluated when Y is None.")
            return K, np.empty((K.shape[0], K.shape[0], 0))
        return K

    def diag(self, X):
        return (self._codes(X) >= 0).astype(float)

    def is_stationary(self):
        return False

    def __repr__(self):
        return f"SameTrial(column={self.column})"


def _level_bounds(bounds_rad, scale: float, default):
    """A ConstantKernel's (value, bounds) for an amplitude bounded in rad: ((lo / scale)^2,
    (hi / scale)^2) in the targets' units, "fixed" for lo == hi; ``default`` (a level
    range in the targets' units) without bounds.  The start value is 1 clipped into them."""
    if bounds_rad is None:
        lo, hi = default
    else:
        lo_rad, hi_rad = (float(v) for v in bounds_rad)
        if not 0.0 < lo_rad <= hi_rad:
            raise ValueError(f"amplitude bounds must be 0 < lo <= hi rad (got {bounds_rad})")
        lo, hi = (lo_rad / scale) ** 2, (hi_rad / scale) ** 2
        if lo == hi:
            return lo, "fixed"
    return float(np.clip(1.0, lo, hi)), (lo, hi)


def _per_joint(bounds_rad, joints: int, what: str) -> list:
    """``bounds_rad`` as one (lo, hi) or None per joint: None, one (lo, hi) for every joint,
    or (joints, 2)."""
    if bounds_rad is None:
        return [None] * joints
    b = np.asarray(bounds_rad, dtype=float)
    if b.shape == (2,):
        return [tuple(b)] * joints
    if b.shape == (joints, 2):
        return [tuple(row) for row in b]
    raise ValueError(f"{what} must be (lo, hi) or one (lo, hi) per joint, rad (got shape "
                     f"{b.shape})")


def _kernel(min_location_length_scale_m: float | None = None,
            max_location_length_scale_m: float | None = None, amplitude_bounds_rad=None,
            scale: float = 1.0, per_trial: bool = False, trial_offset_bounds_rad=None):
    """C * RBF + White (the default, unchanged), its amplitude and X_w length scale bounded
    when asked, and with ``per_trial`` + C_g * SameTrial on the trial column (the RBF then
    on the first two columns only).  ``scale``: the targets' scale (rad) that amplitude
    bounds in rad are divided by."""
    lo, hi = LENGTH_SCALE_BOUNDS
    floor = lo if min_location_length_scale_m is None else \
        min(max(lo, min_location_length_scale_m / LOCATION_SCALE_M), hi)
    cap = hi if max_location_length_scale_m is None else \
        min(max(lo, max_location_length_scale_m / LOCATION_SCALE_M), hi)
    if cap < floor:
        raise ValueError(f"the X_w length scale's upper bound {max_location_length_scale_m} m "
                         f"is below its floor {floor * LOCATION_SCALE_M:g} m")
    start = min(max(1.0, floor), cap)
    length_bounds = [(lo, hi), (floor, cap)]
    if amplitude_bounds_rad is None:
        signal = ConstantKernel(1.0, SIGNAL_LEVEL_BOUNDS)
    else:
        signal = ConstantKernel(*_level_bounds(amplitude_bounds_rad, scale, SIGNAL_LEVEL_BOUNDS))
    white = WhiteKernel(noise_level=1e-4, noise_level_bounds=NOISE_LEVEL_BOUNDS)
    if not per_trial:
        return signal * RBF(length_scale=[1.0, start], length_scale_bounds=length_bounds) + white
    offset = ConstantKernel(*_level_bounds(trial_offset_bounds_rad, scale,
                                           TRIAL_OFFSET_LEVEL_BOUNDS))
    return (signal * ColumnRBF([1.0, start], length_bounds, columns=(0, 1))
            + offset * SameTrial(TRIAL_COLUMN) + white)


def _trial_offset_level(kernel) -> float:
    """The level of the C_g * SameTrial terms summed into ``kernel`` (0 without any)."""
    if isinstance(kernel, Sum):
        return _trial_offset_level(kernel.k1) + _trial_offset_level(kernel.k2)
    if isinstance(kernel, Product) and isinstance(kernel.k2, SameTrial) \
            and isinstance(kernel.k1, ConstantKernel):
        return float(kernel.k1.constant_value)
    return 0.0


def _white_noise_level(kernel) -> float:
    """The noise level of the WhiteKernel terms summed into ``kernel`` (0 without any); a
    WhiteKernel inside a product is not additive noise and is not counted."""
    if isinstance(kernel, WhiteKernel):
        return float(kernel.noise_level)
    if isinstance(kernel, Sum):
        return _white_noise_level(kernel.k1) + _white_noise_level(kernel.k2)
    return 0.0


def trial_codes(groups, n: int) -> np.ndarray:
    """The trial column (n,): each sample's trial label as an integer code 0, 1, ... in order
    of first appearance (labels of any kind; equal labels, one trial)."""
    labels = np.asarray(groups).ravel()
    if len(labels) != n:
        raise ValueError(f"groups has {len(labels)} labels for {n} samples")
    _, first, inverse = np.unique(labels, return_index=True, return_inverse=True)
    order = np.argsort(np.argsort(first))
    return order[inverse.ravel()].astype(float)


def joint_predictions(models, X, include_noise: bool) -> tuple[np.ndarray, np.ndarray]:
    """(mean (n, joints), std (n, joints)) of one ``JointGp`` per joint at the inputs ``X``:
    the latent std (the fitted white noise taken out), or with ``include_noise`` a new
    measurement's (a per-trial model's new trial offset added)."""
    means, stds = [], []
    for model in models:
        mean, std = model.predict(X, return_std=True)
        if not include_noise:
            std = np.sqrt(np.clip(std**2 - model.noise_variance(), 0.0, None))
        elif model.per_trial:
            std = np.sqrt(std**2 + model.trial_offset_variance())
        means.append(mean)
        stds.append(std)
    return np.column_stack(means), np.column_stack(stds)


class GpPoseMap:
    """theta_i(F_z, X_w) for i = 1..3.  ``fit`` it on measured poses; ``predict`` gives
    means and standard deviations (rad)."""

    def __init__(self, models: list, station: dict | None = None, prior_mean=None):
        self.models = [JointGp.wrap(model) for model in models]
        self.station = station or {}
        self.prior_mean = prior_mean

    @property
    def prior_mean_kind(self) -> str:
        """``"zero"`` without a prior mean, else the prior mean's ``kind`` (``"callable"``
        for a bare function)."""
        if self.prior_mean is None:
            return "zero"
        return getattr(self.prior_mean, "kind", "callable")

    @classmethod
    def fit(cls, force_N, location_m, theta_rad, station: dict | None = None,
            seed: int = 0, prior_mean=None,
            min_location_length_scale_m: float | None = None,
            max_location_length_scale_m: float | None = None,
            residual_amplitude_bounds_rad=None, groups=None,
            trial_offset_bounds_rad=None, restarts: int = 2) -> "GpPoseMap":
        """Trains one GP per joint on samples (F_z, X_w) -> theta (n, 3).  With
        ``prior_mean`` (X_w -> (3,) rad), on the residual theta - prior_mean(X_w).
        ``min_location_length_scale_m``: the floor of the X_w length scale (m; default the
        generic 5 mm bound; ``location_length_scale_floor_m`` gives the physical one), and
        ``max_location_length_scale_m`` its upper bound (m; default the generic 10 m).
        ``residual_amplitude_bounds_rad``: (lo, hi) rad, or one per joint (3, 2), bounding
        each joint's signal amplitude sqrt(C) * scale (lo == hi fixes it); default the
        generic (1e-3, 1e3) level in units of the targets' spread.  ``groups`` (n,): the
        trial each sample was measured in (any labels; equal labels, one trial): adds a
        per-trial offset C_g * [same trial] per joint, its amplitude within
        ``trial_offset_bounds_rad`` ((lo, hi) rad or one per joint; default up to the
        targets' spread).  ``restarts``: the optimizer's restarts per joint (2).  See the
        module for what each is for."""
        X = scaled_inputs(force_N, location_m)
        theta = np.asarray(theta_rad, dtype=float).reshape(len(X), -1)
        if prior_mean is not None:
            theta = theta - prior_values(prior_mean, _locations(force_N, location_m),
                                         _forces(force_N))
        if groups is None and trial_offset_bounds_rad is not None:
            raise ValueError("trial_offset_bounds_rad needs groups (the trial of each sample)")
        if groups is not None:
            X = np.column_stack([X, trial_codes(groups, len(X))])
        joints = theta.shape[1]
        amplitudes = _per_joint(residual_amplitude_bounds_rad, joints,
                                "residual_amplitude_bounds_rad")
        offsets = _per_joint(trial_offset_bounds_rad, joints, "trial_offset_bounds_rad")
        centred = prior_mean is None
        models = []
        # A few hundred samples: one BLAS thread is as fast, and several threads per process
        # thrash when campaigns already run a process per core.
        with warnings.catch_warnings(), threadpool_limits(limits=1, user_api="blas"):
            # Near-linear maps drive length scales to their upper bound and the noise to its
            # lower one; scikit-learn warns about it, and that is the expected answer here.
            warnings.simplefilter("ignore", ConvergenceWarning)
            for j in range(joints):
                _, scale = JointGp.target_units(theta[:, j], centred)
                kernel = _kernel(min_location_length_scale_m, max_location_length_scale_m,
                                 amplitudes[j], scale, groups is not None, offsets[j])
                models.append(JointGp.fit(kernel, X, theta[:, j], centred=centred,
                                          n_restarts_optimizer=restarts, random_state=seed))
        return cls(models, station, prior_mean)

    @classmethod
    def with_kernels(cls, force_N, location_m, theta_rad, kernels, station: dict | None = None,
                     prior_mean=None, groups=None) -> "GpPoseMap":
        """One GP per joint with the given (fixed) kernels on the samples, ``optimizer=None``:
        the posterior of a fitted map rebuilt from its hyperparameters (with ``groups``, the
        samples' trials, for kernels with a per-trial term)."""
        X = scaled_inputs(force_N, location_m)
        theta = np.asarray(theta_rad, dtype=float).reshape(len(X), -1)
        if prior_mean is not None:
            theta = theta - prior_values(prior_mean, _locations(force_N, location_m),
                                         _forces(force_N))
        if groups is not None:
            X = np.column_stack([X, trial_codes(groups, len(X))])
        return cls([JointGp.fit(kernel, X, theta[:, j], centred=prior_mean is None,
                                optimizer=None) for j, kernel in enumerate(kernels)],
                   station, prior_mean)

    @property
    def num_joints(self) -> int:
        return len(self.models)

    @property
    def per_trial(self) -> bool:
        """Whether the map was fitted with ``groups`` (a per-trial offset term)."""
        return any(model.per_trial for model in self.models)

    def _inputs(self, force_N, location_m) -> np.ndarray:
        """The GPs' inputs at new points: ``scaled_inputs``, and for a per-trial map the
        trial column at ``NO_TRIAL`` (a new input belongs to no training trial)."""
        X = scaled_inputs(force_N, location_m)
        return np.column_stack([X, np.full(len(X), NO_TRIAL)]) if self.per_trial else X

    def predict(self, force_N, location_m,
                include_noise: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """(mean (n, 3), std (n, 3)) at the inputs (Eqs. 5.6, 5.7).  The std is that of the
        latent angle (Eq. 5.7; with a per-trial term, of the smooth map alone, the
        uncertainty the training trials' unknown offsets leave included);
        ``include_noise=True`` gives that of a new measurement, the fitted white noise (and
        a new trial's offset variance) added."""
        mean, std = joint_predictions(self.models, self._inputs(force_N, location_m),
                                      include_noise)
        if self.prior_mean is not None:
            mean = mean + prior_values(self.prior_mean, _locations(force_N, location_m),
                                       _forces(force_N))
        return mean, std

    def noise_variance(self) -> np.ndarray:
        """The fitted white-noise variance sigma^2 of Eq. 5.4 per joint, in rad^2 (3,)."""
        return np.array([model.noise_variance() for model in self.models])

    def trial_offset_variance(self) -> np.ndarray:
        """The fitted per-trial offset variance s_g^2 per joint, rad^2 (3,); zeros for a map
        without ``groups``."""
        return np.array([model.trial_offset_variance() for model in self.models])

    def covariance(self, force_N, location_m, include_noise: bool = False) -> np.ndarray:
        """Joint covariance of all joints' predictions at the inputs: block-diagonal over the
        joints (independent GPs), (3n, 3n), joint-major as Eq. 5.9's index map.  Of the latent
        angles unless ``include_noise`` (then the fitted noise variance is on the diagonal,
        and for a per-trial map a new trial's offset variance in every entry: the inputs
        measured in one new trial)."""
        X = self._inputs(force_N, location_m)
        blocks = []
        for model in self.models:
            block = model.predict(X, return_cov=True)[1]
            if not include_noise:
                block = block - model.noise_variance() * np.eye(len(X))
                np.fill_diagonal(block, np.clip(np.diag(block), 0.0, None))
            elif model.per_trial:
                block = block + model.trial_offset_variance()
            blocks.append(block)
        n = len(X)
        cov = np.zeros((self.num_joints * n, self.num_joints * n))
        for j, block in enumerate(blocks):
            cov[j * n:(j + 1) * n, j * n:(j + 1) * n] = block
        return cov

    def kernels(self) -> list[str]:
        return [str(model.kernel_) for model in self.models]

    # ---- files ----------------------------------------------------------------------------
    def save(self, path: str | Path) -> Path:
        """Writes the map (joblib).  A prior mean is stored as its table; a bare callable
        cannot be, and is refused (PoseMapFileError) before anything is written."""
        path = Path(path)
        version = PER_TRIAL_FORMAT_VERSION if self.per_trial else FORMAT_VERSION
        joblib.dump({"format": "drake-clamp-gp-pose-map", "version": version,
                     "num_joints": self.num_joints, "station": self.station,
                     "prior_mean": prior_mean_to_json(self.prior_mean, f"pose map '{path}'"),
                     "models": self.models}, path)
        return path

    @classmethod
    def load(cls, path: str | Path, station: dict | None = None) -> "GpPoseMap":
        """Loads a map file; with ``station`` (``station_signature``), refuses a map learned
        for another station."""
        path = Path(path)
        if not path.is_file():
            raise PoseMapFileError(f"pose map '{path}': file not found")
        try:
            data = joblib.load(path)
        except Exception as error:  # pickle, EOF, zlib ... errors of a damaged file
            raise PoseMapFileError(f"pose map '{path}': cannot be read ({type(error).__name__}); "
                                   "the file is damaged or not a pose map") from None
        if not isinstance(data, dict) or data.get("format") != "drake-clamp-gp-pose-map":
            raise PoseMapFileError(f"pose map '{path}': not a drake-clamp pose map")
        if data.get("version") not in READ_VERSIONS:
            raise PoseMapFileError(f"pose map '{path}': format version {data.get('version')}, "
                                   "this drake-clamp reads versions "
                                   f"{', '.join(map(str, READ_VERSIONS))}")
        if data.get("num_joints") != 3 or len(data.get("models", [])) != 3:
            raise PoseMapFileError(f"pose map '{path}': has {data.get('num_joints')} joints, "
                                   "the station has 3")
        if station is not None and data.get("station") != station:
            differ = sorted(k for k in set(station) | set(data.get("station", {}))
                            if station.get(k) != data.get("station", {}).get(k))
            raise PoseMapFileError(f"pose map '{path}': learned for another station "
                                   f"(differs in {', '.join(differ)})")
        try:
            prior = data.get("prior_mean")
            prior = None if prior is None else prior_mean_from_json(prior)
        except (KeyError, TypeError, ValueError) as error:
            raise PoseMapFileError(f"pose map '{path}': damaged prior mean "
                                   f"({type(error).__name__}: {error})") from None
        return cls(data["models"], data["station"], prior)


def prior_mean_to_json(prior_mean, what: str) -> dict | None:
    """A prior mean as a file stores it (None for none); refuses (PoseMapFileError) one that
    is not a ``TabulatedPriorMean``."""
    if prior_mean is None:
        return None
    if not isinstance(prior_mean, TABULATED_PRIOR_MEANS):
        raise PoseMapFileError(f"{what}: cannot store a prior mean that is a bare callable "
                               f"({type(prior_mean).__name__}); tabulate it on a location grid "
                               "with TabulatedPriorMean.from_function and fit with that")
    return prior_mean.to_json()


def station_signature(station_config) -> dict:
    """What a pose map depends on: the beam, the arm's servo and where the beam stands.
    JSON-clean so that two signatures compare by value."""
    keep = {"beam": dataclasses.asdict(station_config.beam),
            "arm": dataclasses.asdict(station_config.arm)}
    return json.loads(json.dumps(keep, sort_keys=True))


class PoseMapAtLocation(ForceGridMap):
    """A GP pose map restricted to one location, in the form ``PoseMapTrajectorySource``
    reads: the GP mean on a dense force grid over [0, ``max_force_N``], and its predicted
    standard deviation ``std(F)``."""

    def __init__(self, gp: GpPoseMap, location_m: float, max_force_N: float, points: int = 201):
        grid = np.linspace(0.0, max_force_N, points)
        mean, std = gp.predict(grid, location_m)
        super().__init__(grid, mean)
        self.location_m = float(location_m)
        self.std_grid_rad = std

    def std(self, force_N) -> np.ndarray:
        return self._interp(force_N, self.std_grid_rad)
