"""Per-element scalar Kalman filters of the robot-workpiece stiffness K_m (thesis Eqs.
4.7-4.17).  No Drake here: ``StiffnessEstimator`` wraps this in a LeafSystem.

K_m maps joint-angle changes to changes of [F_z, F_x, T_y] (Eq. 4.7): element (r, i) is
k = dF_r / dtheta_i (Eq. 4.8), rows in N/rad, N/rad, N m/rad.  Each element has its own
filter with A = 1 and C = 1:

* prediction (4.10-4.11): k~[t] = k^[t-1]; P~[t] = sigma^2 at t = 1, P^[t-1] after;
* measurement (4.13): y = dF / dtheta_i from the change since the previous record;
* innovation (4.16): e = y - k~ (the predicted output is k~; Q enters through the gain);
* gain (4.17): alpha = P~ / (P~ + Q), Q = sigma^2 from the initialization probes;
* update (4.14-4.15): k^ = k~ + alpha e, P^ = (1 - alpha) P~.
"""

from __future__ import annotations

import numpy as np


def initial_estimate(samples: np.ndarray, joints: np.ndarray, variance_floor: np.ndarray):
    """K_m and sigma^2 from initialization probes (the procedure of Table 4.1).

    ``samples`` (n, 3): the measurements y = dF / dtheta of n probe moves, each of one joint
    (``joints`` (n,), its index); returns (K0 (3, 3), sigma2 (3, 3)): the mean and the
    variance of each element's samples, the variance at least ``variance_floor`` (3,) per row
    (a single probe has no spread).  Raises ValueError for a joint with no probe."""
    samples = np.asarray(samples, dtype=float)
    joints = np.asarray(joints, dtype=int)
    K0 = np.zeros((3, 3))
    sigma2 = np.zeros((3, 3))
    for i in range(3):
        column = samples[joints == i]
        if len(column) == 0:
            raise ValueError(f"no initialization probe measured joint {i + 1}")
        K0[:, i] = column.mean(axis=0)
        spread = column.var(axis=0, ddof=1) if len(column) > 1 else np.zeros(3)
        sigma2[:, i] = np.maximum(spread, variance_floor)
    return K0, sigma2


def kalman_update(k_hat: float, P_hat: float, y: float, Q: float) -> tuple[float, float]:
    """One step of an element's filter (Eqs. 4.10-4.17) from the previous posterior."""
    k_pred, P_pred = k_hat, P_hat  # A = 1 (4.10); P~[t] = P^[t-1] (4.11)
    innovation = y - k_pred  # (4.16)
    alpha = P_pred / (P_pred + Q)  # (4.17)
    return k_pred + alpha * innovation, (1.0 - alpha) * P_pred  # (4.14), (4.15)


def column_measurements(dF: np.ndarray, dtheta_sensed: np.ndarray, dtheta_commanded: np.ndarray,
                        min_move_rad: float) -> dict:
    """The column one record measures: {joint i: dF / dtheta_i} when the move was commanded
    on joint i alone (Algorithm 3 moves and records each joint in turn; a move of several
    joints at once, line 26, confounds the columns) and joint i's sensed change reaches
    ``min_move_rad``; otherwise nothing.

    dtheta_i is the sensed change (Eq. 4.8: "obtained from robot joint encoders"), never the
    commanded one: a command that the minimum-move deadband held moves nothing, and the
    move that finally goes through carries the held remainder with it, so only the sensor
    knows what the joint did.  The other joints' sensed angles may move a little too (the
    joints are compliant and coupled through the workpiece); Eq. 4.8 attributes the change
    to the commanded joint."""
    commanded = np.flatnonzero(np.abs(dtheta_commanded) > 1e-12)
    if len(commanded) != 1:
        return {}
    i = int(commanded[0])
    if abs(dtheta_sensed[i]) < min_move_rad:
        return {}
    return {i: np.asarray(dF, dtype=float) / dtheta_sensed[i]}
