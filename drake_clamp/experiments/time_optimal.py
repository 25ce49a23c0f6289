"""The physical bound on a replay (issue 9): the time-optimal traversal of a pose map.

A replay moves the joints along the map's path theta(F) as the normal force F_z rises from
0 to the target.  Whatever the force profile, the arm cannot run that path faster than its
joint velocity and acceleration limits allow.  This module finds that fastest traversal with
Drake's TOPP-RA (``pydrake.multibody.optimization.Toppra``), rest to rest, with the path
parameter s = F_z (N): the result is s(t), the force the map's pose is at after t seconds,
and its duration is a lower bound on the duration of any replay through the map.  It knows
nothing of the beam (the force is only the path's coordinate): a purely kinematic bound.

Units: joint angles rad (joints 2, 3 and 5 of the MICO, the arm-only plant's order), the
path parameter N, time s, limits rad/s and rad/s^2 per joint.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.multibody.optimization import CalcGridPointsOptions, Toppra
from pydrake.trajectories import PiecewisePolynomial

from drake_clamp.scenario import Scenario
from drake_clamp.station.arm import ArmKinematics

PATH_SAMPLES = 21  # knots of the cubic path over the force range (0.5 N apart over 0-10 N)
GRID_SPACING_N = 0.02  # Toppra's grid: at most this far apart in F_z (500+ points over 10 N)
CHECK_SAMPLES = 2001  # times at which the result's peak velocity and acceleration are found


@dataclass
class TimeOptimalResult:
    """The fastest rest-to-rest traversal of a pose map's path.

    ``duration_s``: the bound (s).  ``s_of_t``: the path parameter, F_z in N, against time in
    s from 0 (Toppra's ``PiecewisePolynomial``).  ``path``: theta(F), rad (3,) against N, the
    cubic through the map that was parameterized.  ``peak_velocity_rad_per_s`` and
    ``peak_acceleration_rad_per_s2``: per joint, max over time of |theta'(s) s'| and
    |theta''(s) s'^2 + theta'(s) s''|, to compare with the ``velocity_limit_rad_per_s`` and
    ``acceleration_limit_rad_per_s2`` used (the binding joint sits at its limit)."""

    duration_s: float
    s_of_t: PiecewisePolynomial
    path: PiecewisePolynomial
    velocity_limit_rad_per_s: np.ndarray
    acceleration_limit_rad_per_s2: np.ndarray
    peak_velocity_rad_per_s: np.ndarray
    peak_acceleration_rad_per_s2: np.ndarray

    def joint_motion(self, times_s) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Joint angles (rad), velocities (rad/s) and accelerations (rad/s^2), each
        (len(times_s), 3), of the traversal at ``times_s`` (s)."""
        q, qd, qdd = [], [], []
        d1, d2 = self.path.derivative(1), self.path.derivative(2)
        sd, sdd = self.s_of_t.derivative(1), self.s_of_t.derivative(2)
        for t in np.asarray(times_s, dtype=float):
            s = self.s_of_t.value(t)[0, 0]
            v, a = sd.value(t)[0, 0], sdd.value(t)[0, 0]
            p1, p2 = d1.value(s)[:, 0], d2.value(s)[:, 0]
            q.append(self.path.value(s)[:, 0])
            qd.append(p1 * v)
            qdd.append(p2 * v * v + p1 * a)
        return np.array(q), np.array(qd), np.array(qdd)


def map_path(pose_map, force_range_N=(0.0, 10.0),
             samples: int = PATH_SAMPLES) -> PiecewisePolynomial:
    """theta(F) as a C2 cubic spline (not-a-knot ends) through ``pose_map.theta`` at
    ``samples`` forces evenly over ``force_range_N`` (N).  Any object with
    ``theta(force_N) -> (n, 3)`` rad will do (``LoessPoseMap``, ``PoseMapAtLocation``).

    Why C2 and coarse knots: Toppra imposes the acceleration limit only at its grid points,
    through theta''(s).  A grid map is piecewise linear between its own points (0.027 N apart
    for LOESS), and a spline through many of its samples, or a C1 shape-preserving cubic,
    has kinks in theta'' that the grid misses: on the default station's LOESS map the result
    then peaked up to 70% above the acceleration limit.  Knots 0.5 N apart keep the smooth fit's
    shape (the spline stays within about 1e-4 rad of the map) and the peaks within ~0.3%."""
    forces = np.linspace(float(force_range_N[0]), float(force_range_N[1]), samples)
    theta = np.asarray(pose_map.theta(forces), dtype=float).reshape(samples, -1)
    return PiecewisePolynomial.CubicWithContinuousSecondDerivatives(forces, theta.T, False)


def time_optimal_traversal(pose_map, force_range_N=(0.0, 10.0),
                           velocity_limit_rad_per_s=None, acceleration_limit_rad_per_s2=None,
                           scenario: Scenario | None = None,
                           grid_options: CalcGridPointsOptions | None = None,
                           path_samples: int = PATH_SAMPLES) -> TimeOptimalResult:
    """The time-optimal rest-to-rest traversal of ``pose_map``'s path over ``force_range_N``
    (N; default 0 to the thesis's 10 N target) under per-joint velocity limits (rad/s, (3,))
    and acceleration limits (rad/s^2, scalar or (3,)).  Unset limits are the station's:
    ``scenario.station.arm.joint_velocity_limit_rad_per_s`` and
    ``joint_acceleration_limit_rad_per_s2`` (thesis defaults if ``scenario`` is None).

    Toppra needs a plant whose positions are the path's: the arm-only plant of
    ``ArmKinematics`` (3 positions, only used for its dimension: no torque or frame limits
    are imposed).  Its grid is ``Toppra.CalcGridPoints`` with ``grid_options`` (default:
    Drake's, but points at most ``GRID_SPACING_N`` apart; Drake's 0.05 N let a curved
    map's acceleration peak ~4% over the limit between grid points, 0.02 N keeps it <1%),
    the source of a ~1% discretization error in the duration.  Raises RuntimeError if
    Toppra finds no parameterization."""
    arm = (scenario or Scenario()).station.arm
    v_max = np.asarray(arm.joint_velocity_limit_rad_per_s if velocity_limit_rad_per_s is None
                       else velocity_limit_rad_per_s, dtype=float) * np.ones(3)
    a_max = np.asarray(arm.joint_acceleration_limit_rad_per_s2 if acceleration_limit_rad_per_s2
                       is None else acceleration_limit_rad_per_s2, dtype=float) * np.ones(3)

    path = map_path(pose_map, force_range_N, path_samples)
    plant = ArmKinematics().plant
    if plant.num_positions() != path.rows():
        raise ValueError(f"the path has {path.rows()} joints, the arm plant "
                         f"{plant.num_positions()} positions")
    grid = Toppra.CalcGridPoints(
        path, grid_options or CalcGridPointsOptions(max_seg_length=GRID_SPACING_N))
    toppra = Toppra(path, plant, grid)
    toppra.AddJointVelocityLimit(-v_max, v_max)
    toppra.AddJointAccelerationLimit(-a_max, a_max)
    s_of_t = toppra.SolvePathParameterization()
    if s_of_t is None:
        raise RuntimeError("Toppra found no time parameterization of the pose map's path")
    s_of_t.shiftRight(-s_of_t.start_time())  # Toppra starts the clock at s0 (N); start at 0 s

    result = TimeOptimalResult(
        duration_s=s_of_t.end_time(), s_of_t=s_of_t, path=path,
        velocity_limit_rad_per_s=v_max, acceleration_limit_rad_per_s2=a_max,
        peak_velocity_rad_per_s=np.zeros(3), peak_acceleration_rad_per_s2=np.zeros(3))
    _, qd, qdd = result.joint_motion(
        np.linspace(0.0, s_of_t.end_time(), CHECK_SAMPLES))
    result.peak_velocity_rad_per_s = np.abs(qd).max(axis=0)
    result.peak_acceleration_rad_per_s2 = np.abs(qdd).max(axis=0)
    return result
