"""The ``record`` port shared by the controlled-interaction controllers.

A controller publishes its last recorded point as a 12-vector
[time_s, kind, accepted, F_z, F_x, T_y, theta_1..3, theta_cmd_1..3] (kind an index into
``STEP_KINDS``; time -1 before the first record).  A logger on the port at the command period
holds the interaction log; ``records_from_samples`` turns its samples into log rows, and the
stiffness estimator reads the same port to take its measurements.
"""

from __future__ import annotations

import numpy as np

from drake_clamp.learning.interaction_log import STEP_KINDS

RECORD_SIZE = 12
NO_RECORD = np.concatenate([[-1.0], np.zeros(RECORD_SIZE - 1)])


def make_record(t: float, kind: str, accepted: bool, wrench, theta, theta_cmd) -> np.ndarray:
    return np.concatenate([[t, STEP_KINDS.index(kind), float(accepted)], wrench, theta, theta_cmd])


def records_from_samples(samples: np.ndarray, tool_location_m: float) -> list[dict]:
    """Interaction-log rows from logged samples (n, 12) of a ``record`` port: one row per
    distinct record time."""
    rows, last = [], None
    for r in np.asarray(samples):
        if r[0] < 0 or r[0] == last:
            continue
        last = r[0]
        row = {"time_s": r[0], "tool_location_m": tool_location_m, "F_z_N": r[3], "F_x_N": r[4],
               "T_y_Nm": r[5], "kind": STEP_KINDS[int(r[1])], "accepted": bool(r[2])}
        for i in range(3):
            row[f"theta_{i + 1}_rad"] = r[6 + i]
            row[f"theta_cmd_{i + 1}_rad"] = r[9 + i]
        rows.append(row)
    return rows
