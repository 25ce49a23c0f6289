"""The Gaussian-process robot pose map Theta(F_z, X_w) of thesis chapter 5 (Eqs. 5.3-5.7).

One scikit-learn ``GaussianProcessRegressor`` per joint over W = [F_z, X_w].  Choices, and
why:

* inputs scaled to F_z / 10 N and X_w / 0.1 m, so that one length-scale bound fits both;
* kernel C * RBF(anisotropic) + White: the pose varies smoothly with both force and
  location (an RBF), at different rates along each (anisotropic length scales), and the
  measured angles carry encoder and settling noise (the white term is Eq. 5.4's sigma^2);
  hyperparameters by maximum marginal likelihood, with a fixed optimizer seed;
* ``normalize_y=True``: the thesis's GP is zero-mean (Eq. 5.4); here the zero-mean GP models
  each joint's angle minus its training mean, scaled by its training spread.  A literal zero
  mean would pull predictions away from the data towards 0 rad, 2 rad from the real pose.

Predictions give the mean and standard deviation (Eqs. 5.6-5.7) and, for Eq. 5.8, the joint
covariance over a set of inputs.  No Drake here.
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
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

from drake_clamp.learning.force_grid import ForceGridMap

FORMAT_VERSION = 1
FORCE_SCALE_N = 10.0
LOCATION_SCALE_M = 0.1


class PoseMapFileError(ValueError):
    """A pose-map file that cannot be used: missing, corrupt, another version, or learned
    for another station."""


def _inputs(force_N, location_m) -> np.ndarray:
    force = np.atleast_1d(np.asarray(force_N, dtype=float))
    location = np.broadcast_to(np.asarray(location_m, dtype=float), force.shape)
    return np.column_stack([force / FORCE_SCALE_N, location / LOCATION_SCALE_M])


def _kernel():
    return (ConstantKernel(1.0, (1e-3, 1e3))
            * RBF(length_scale=[1.0, 1.0], length_scale_bounds=(5e-2, 1e2))
            + WhiteKernel(noise_level=1e-4, noise_level_bounds=(1e-8, 1e-1)))


class GpPoseMap:
    """theta_i(F_z, X_w) for i = 1..3.  ``fit`` it on measured poses; ``predict`` gives
    means and standard deviations (rad)."""

    def __init__(self, models: list[GaussianProcessRegressor], station: dict | None = None):
        self.models = models
        self.station = station or {}

    @classmethod
    def fit(cls, force_N, location_m, theta_rad, station: dict | None = None,
            seed: int = 0) -> "GpPoseMap":
        """Trains one GP per joint on samples (F_z, X_w) -> theta (n, 3)."""
        X = _inputs(force_N, location_m)
        theta = np.asarray(theta_rad, dtype=float).reshape(len(X), -1)
        models = []
        with warnings.catch_warnings():
            # Near-linear maps drive length scales to their upper bound and the noise to its
            # lower one; scikit-learn warns about it, and that is the expected answer here.
            warnings.simplefilter("ignore", ConvergenceWarning)
            for j in range(theta.shape[1]):
                model = GaussianProcessRegressor(_kernel(), normalize_y=True,
                                                 n_restarts_optimizer=2, random_state=seed)
                models.append(model.fit(X, theta[:, j]))
        return cls(models, station)

    @property
    def num_joints(self) -> int:
        return len(self.models)

    def predict(self, force_N, location_m) -> tuple[np.ndarray, np.ndarray]:
        """(mean (n, 3), std (n, 3)) at the inputs (Eqs. 5.6, 5.7)."""
        X = _inputs(force_N, location_m)
        out = [model.predict(X, return_std=True) for model in self.models]
        return np.column_stack([m for m, _ in out]), np.column_stack([s for _, s in out])

    def covariance(self, force_N, location_m) -> np.ndarray:
        """Joint covariance of all joints' predictions at the inputs: block-diagonal over the
        joints (independent GPs), (3n, 3n), joint-major as Eq. 5.9's index map."""
        X = _inputs(force_N, location_m)
        blocks = [model.predict(X, return_cov=True)[1] for model in self.models]
        n = len(X)
        cov = np.zeros((self.num_joints * n, self.num_joints * n))
        for j, block in enumerate(blocks):
            cov[j * n:(j + 1) * n, j * n:(j + 1) * n] = block
        return cov

    def kernels(self) -> list[str]:
        return [str(model.kernel_) for model in self.models]

    # ---- files ----------------------------------------------------------------------------
    def save(self, path: str | Path) -> Path:
        path = Path(path)
        joblib.dump({"format": "drake-clamp-gp-pose-map", "version": FORMAT_VERSION,
                     "num_joints": self.num_joints, "station": self.station,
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
        if data.get("version") != FORMAT_VERSION:
            raise PoseMapFileError(f"pose map '{path}': format version {data.get('version')}, "
                                   f"this drake-clamp reads version {FORMAT_VERSION}")
        if data.get("num_joints") != 3 or len(data.get("models", [])) != 3:
            raise PoseMapFileError(f"pose map '{path}': has {data.get('num_joints')} joints, "
                                   "the station has 3")
        if station is not None and data.get("station") != station:
            differ = sorted(k for k in set(station) | set(data.get("station", {}))
                            if station.get(k) != data.get("station", {}).get(k))
            raise PoseMapFileError(f"pose map '{path}': learned for another station "
                                   f"(differs in {', '.join(differ)})")
        return cls(data["models"], data["station"])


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
