"""Joint trajectories from a pose map along a sigmoid force profile (``drake-clamp
trajectory``), and their files.  No Drake here.

At the command rate r, t_k = k / r for k = 0 .. round(T r), T = (the map's 1x duration) /
speed: the desired force F_d(t_k) of ``SigmoidForceProfile`` (0 to the target over T), the
joint positions Theta(F_d(t_k), X_w) and velocities dTheta/dF(F_d) dF_d/dt (thesis Fig. 3.6),
and the map's predicted latent std of each joint at that point (GP, Eq. 5.7; 0 for LOESS).
The positions are the angles of the joint sensor the logs recorded.

Two files, chosen by the suffix:

* ``.csv``: ``# key: value`` header lines (format, version, joint names, location, speed,
  target, duration ...), then columns ``time_s``, ``force_desired_N``, ``position_<i>_rad``,
  ``velocity_<i>_rad_per_s``, ``predicted_std_<i>_rad`` for i = 1..3;
* ``.json``: shaped like ROS ``trajectory_msgs/JointTrajectory``: ``joint_names`` and
  ``points``, each with ``positions``, ``velocities`` and ``time_from_start``
  {``sec``, ``nanosec``}, plus (not ROS fields) ``force_desired_N`` and
  ``predicted_std_rad``; and the same metadata beside them.
"""

from __future__ import annotations

import csv
import io
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from drake_clamp.learning.map_file import PoseMapError, PoseMapFile
from drake_clamp.learning.profile import SigmoidForceProfile

TRAJECTORY_FORMAT = "drake-clamp-joint-trajectory"
TRAJECTORY_VERSION = 1
SUFFIXES = (".csv", ".json")
_CSV_COLUMNS = (("time_s", "force_desired_N")
                + tuple(f"position_{i}_rad" for i in (1, 2, 3))
                + tuple(f"velocity_{i}_rad_per_s" for i in (1, 2, 3))
                + tuple(f"predicted_std_{i}_rad" for i in (1, 2, 3)))


@dataclass
class JointTrajectory:
    """``time_s`` (n,), ``force_desired_N`` (n,), ``positions_rad``, ``velocities_rad_per_s``
    and ``predicted_std_rad`` (n, 3); ``metadata`` (location, speed, target, ...)."""

    time_s: np.ndarray
    force_desired_N: np.ndarray
    positions_rad: np.ndarray
    velocities_rad_per_s: np.ndarray
    predicted_std_rad: np.ndarray
    metadata: dict = field(default_factory=dict)

    @property
    def duration_s(self) -> float:
        return float(self.time_s[-1] - self.time_s[0])

    @property
    def max_predicted_std_rad(self) -> float:
        return float(np.max(self.predicted_std_rad))

    @property
    def peak_joint_velocity_rad_per_s(self) -> list[float]:
        return np.max(np.abs(self.velocities_rad_per_s), axis=0).tolist()

    @property
    def tool_location_m(self) -> float:
        return float(self.metadata["tool_location_m"])

    @property
    def target_N(self) -> float:
        return float(self.metadata["target_normal_force_N"])

    @property
    def speed(self) -> float:
        return float(self.metadata["speed"])

    def summary(self) -> dict:
        """The command's JSON: ``duration_s``, ``points`` (how many), ``max_predicted_std_rad``,
        ``peak_joint_velocity_rad_per_s`` (per joint) and the metadata."""
        return {**self.metadata, "duration_s": self.duration_s, "points": len(self.time_s),
                "max_predicted_std_rad": self.max_predicted_std_rad,
                "peak_joint_velocity_rad_per_s": self.peak_joint_velocity_rad_per_s}


def make_trajectory(map_file: PoseMapFile, location_m: float, speed: float, target_N: float,
                    rate_hz: float, max_std_rad: float, steepness: float = 10.0) -> JointTrajectory:
    """The trajectory at ``location_m`` (see the module).  Refuses (PoseMapError, one
    actionable line) a location outside the map's support, a target above its force range,
    or a predicted std anywhere on the profile above ``max_std_rad``."""
    for name, value in (("--speed", speed), ("--rate", rate_hz), ("--target", target_N),
                        ("--max-std", max_std_rad)):
        if not (math.isfinite(value) and value > 0):
            raise PoseMapError(f"{name}: must be a positive number (got {value:g})")
    map_file.check_request(location_m, target_N)
    duration = map_file.duration_1x_s / speed
    profile = SigmoidForceProfile(target_N, duration, steepness)
    steps = max(1, int(round(duration * rate_hz)))
    t = np.arange(steps + 1) / rate_hz
    t[-1] = duration  # the last point at the profile's end exactly
    force = profile.force(t)
    pose_map, std = map_file.at_location(location_m, target_N)
    positions = pose_map.theta(force)
    velocities = pose_map.dtheta_dforce(force) * profile.rate(t)[:, None]
    stds = np.asarray(std(force), dtype=float)
    worst = float(np.max(stds))
    if worst > max_std_rad:
        k = int(np.argmax(np.max(stds, axis=1)))
        raise PoseMapError(
            f"--location {location_m:g} m: the map's predicted std reaches {worst:.4f} rad "
            f"(joint {int(np.argmax(stds[k])) + 1} at F_z = {force[k]:.1f} N), above --max-std "
            f"{max_std_rad:g} rad; measure nearer this location first (drake-clamp "
            "next-location says where) and fit again, or raise --max-std")
    metadata = {"format": TRAJECTORY_FORMAT, "version": TRAJECTORY_VERSION,
                "joint_names": list(map_file.joint_names), "method": map_file.method,
                "tool_location_m": float(location_m), "speed": float(speed),
                "target_normal_force_N": float(target_N), "rate_hz": float(rate_hz),
                "duration_1x_s": map_file.duration_1x_s, "sigmoid_steepness": float(steepness),
                "max_std_bound_rad": float(max_std_rad), "signature": map_file.signature,
                "map_locations_m": map_file.locations_m}
    return JointTrajectory(t, force, positions, velocities, stds, metadata)


def _time_from_start(t: float) -> dict:
    ns = int(round(t * 1e9))
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def write_trajectory(trajectory: JointTrajectory, path: str | Path) -> Path:
    """``.csv`` or ``.json`` by the suffix (see the module)."""
    path = Path(path)
    tr = trajectory
    if path.suffix == ".json":
        points = [{"positions": tr.positions_rad[k].tolist(),
                   "velocities": tr.velocities_rad_per_s[k].tolist(),
                   "time_from_start": _time_from_start(tr.time_s[k]),
                   "force_desired_N": float(tr.force_desired_N[k]),
                   "predicted_std_rad": tr.predicted_std_rad[k].tolist()}
                  for k in range(len(tr.time_s))]
        data = {**tr.summary(), "points": points}
        path.write_text(json.dumps(data, indent=1) + "\n")
        return path
    with path.open("w", newline="") as f:
        for key, value in tr.summary().items():
            if key != "points":
                f.write(f"# {key}: {json.dumps(value)}\n")
        writer = csv.writer(f)
        writer.writerow(_CSV_COLUMNS)
        for k in range(len(tr.time_s)):
            writer.writerow([repr(float(v)) for v in np.concatenate([
                [tr.time_s[k], tr.force_desired_N[k]], tr.positions_rad[k],
                tr.velocities_rad_per_s[k], tr.predicted_std_rad[k]])])
    return path


def check_trajectory_path(path: str | Path, option: str = "--out") -> None:
    if Path(path).suffix not in SUFFIXES:
        raise PoseMapError(f"{option} '{path}': a trajectory file ends in .csv or .json")


def read_trajectory(path: str | Path) -> JointTrajectory:
    """Reads a file written by ``write_trajectory`` (PoseMapError naming what is wrong)."""
    path = Path(path)
    check_trajectory_path(path, "--trajectory")
    if not path.is_file():
        raise PoseMapError(f"--trajectory '{path}': file not found")
    try:
        text = path.read_text()
        if path.suffix == ".json":
            data = json.loads(text)
            points = data["points"]
            t = np.array([p["time_from_start"]["sec"] + 1e-9 * p["time_from_start"]["nanosec"]
                          for p in points])
            arrays = [np.array([p.get("force_desired_N", np.nan) for p in points]),
                      np.array([p["positions"] for p in points], dtype=float),
                      np.array([p["velocities"] for p in points], dtype=float),
                      np.array([p.get("predicted_std_rad", [0.0] * 3) for p in points],
                               dtype=float)]
            metadata = {k: v for k, v in data.items() if k != "points"}
        else:
            lines = text.splitlines()
            metadata, body = {}, []
            for line in lines:
                if line.startswith("#"):
                    key, value = line.lstrip("#").split(":", 1)
                    metadata[key.strip()] = json.loads(value)
                elif line.strip():
                    body.append(line)
            rows = list(csv.reader(io.StringIO("\n".join(body))))
            header, rows = rows[0], rows[1:]
            missing = [c for c in _CSV_COLUMNS if c not in header]
            if missing:
                raise PoseMapError(f"--trajectory '{path}': missing columns {', '.join(missing)}")
            values = np.array([[float(r[header.index(c)]) for c in _CSV_COLUMNS] for r in rows])
            t = values[:, 0]
            arrays = [values[:, 1], values[:, 2:5], values[:, 5:8], values[:, 8:11]]
        trajectory = JointTrajectory(t, *arrays, metadata=metadata)
        if metadata.get("format") != TRAJECTORY_FORMAT:
            raise PoseMapError(f"--trajectory '{path}': not a drake-clamp trajectory "
                               f"(format is not {TRAJECTORY_FORMAT})")
        if metadata.get("version") != TRAJECTORY_VERSION:
            raise PoseMapError(f"--trajectory '{path}': format version "
                               f"{metadata.get('version')}, this drake-clamp reads "
                               f"version {TRAJECTORY_VERSION}")
        for key in ("tool_location_m", "speed", "target_normal_force_N"):
            float(metadata[key])
        if len(t) < 2 or not np.all(np.diff(t) > 0):
            raise PoseMapError(f"--trajectory '{path}': needs at least 2 points at "
                               "increasing times")
        if not all(np.all(np.isfinite(a)) for a in (t, *arrays[1:])):
            raise PoseMapError(f"--trajectory '{path}': a position, velocity or std is not finite")
        return trajectory
    except PoseMapError:
        raise
    except (KeyError, IndexError, TypeError, ValueError, UnicodeDecodeError) as error:
        raise PoseMapError(f"--trajectory '{path}': damaged ({type(error).__name__}: "
                           f"{error})") from None
