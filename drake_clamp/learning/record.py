"""One recorded step of a controlled interaction, and the codes the controllers share.

The record is the vector a controller publishes on its ``record`` port, the stiffness
estimator reads and the interaction log stores one row of.  Its fields (``RECORD_FIELDS``,
the log's column names) are: ``time_s`` (s; -1 before the first record), ``kind`` (a
``StepKind`` code), ``accepted`` (1 where |F_x| and |T_y| were within the thresholds),
``F_z_N``, ``F_x_N``, ``T_y_Nm`` (measured, tool-contact frame), ``theta_1_rad`` ..
``theta_3_rad`` (measured joint angles) and ``theta_cmd_1_rad`` .. ``theta_cmd_3_rad``
(commanded).  No Drake here (``drake_clamp.systems.records`` names it with ``namedview``).

``StepKind``, ``Phase`` and ``Failure`` are the integer codes of both controllers' state.
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np


class StepKind(IntEnum):
    """The move that led to a record (the log's ``kind`` is its ``label``).  Algorithm 3
    records each joint of an increment: JOINT_MOVE for the first two, INCREMENT for the last.
    STEP: a settled pose found in a recording by ``learning.bag_import``, whose move is not
    in the recording; a pose like an increment or a correction."""

    INITIAL = 0
    INCREMENT = 1
    TORQUE_CORRECTION = 2  # heuristic: d theta_y = -sign(T_y) eps
    SHEAR_CORRECTION = 3  # heuristic: dx = -sign(F_x) mu
    PROBE = 4  # Algorithm 3's initialization probes
    CORRECTION = 5  # Algorithm 3: one K^-1 move of all joints
    JOINT_MOVE = 6
    STEP = 7  # a settled step found in a recording (import-bag): the move is not known

    @property
    def label(self) -> str:
        return self.name.lower()


STEP_KINDS = tuple(kind.label for kind in StepKind)


class Phase(IntEnum):
    """Where a controller's step machine is."""

    WAITING = 0  # for start_s (the sensor's tare)
    SETTLING = 1  # a move is travelling and settling
    DONE = 2
    FAILED = 3


class Failure(IntEnum):
    """Why a run failed (``reason`` is the summary's ``failure_reason``)."""

    NONE = 0
    NORMAL_LIMIT = 1
    SHEAR_LIMIT = 2
    TORQUE_LIMIT = 3
    NO_CONVERGENCE = 4
    PROBE_DID_NOT_MOVE = 5
    PROBES_DID_NOT_SPAN = 6  # the spatial clamp: its probes' least squares has no solution

    @property
    def reason(self) -> str:
        return _REASONS[self]


_REASONS = {
    Failure.NONE: "",
    Failure.NORMAL_LIMIT: "normal force over its safety limit",
    Failure.SHEAR_LIMIT: "shear force over its safety limit",
    Failure.TORQUE_LIMIT: "torque over its safety limit",
    Failure.NO_CONVERGENCE: "no convergence within max_steps",
    Failure.PROBE_DID_NOT_MOVE: "an initialization probe did not move its joint (is "
                                "stiffness.probe_move_rad above the joint's minimum move?)",
    Failure.PROBES_DID_NOT_SPAN: "the probes did not span the joints",
}

WRENCH_FIELDS = ("F_z_N", "F_x_N", "T_y_Nm")
THETA_FIELDS = ("theta_1_rad", "theta_2_rad", "theta_3_rad")
THETA_CMD_FIELDS = ("theta_cmd_1_rad", "theta_cmd_2_rad", "theta_cmd_3_rad")
RECORD_FIELDS = ("time_s", "kind", "accepted") + WRENCH_FIELDS + THETA_FIELDS + THETA_CMD_FIELDS
RECORD_SIZE = len(RECORD_FIELDS)
TIME, KIND, ACCEPTED = 0, 1, 2
WRENCH, THETA, THETA_CMD = slice(3, 6), slice(6, 9), slice(9, 12)
NO_RECORD = np.concatenate([[-1.0], np.zeros(RECORD_SIZE - 1)])

# Which records are poses: a whole step complete (not a probe, not the first joints of a
# move) and accepted.
POSE_KINDS = (StepKind.INITIAL, StepKind.INCREMENT, StepKind.TORQUE_CORRECTION,
              StepKind.SHEAR_CORRECTION, StepKind.CORRECTION, StepKind.STEP)


def is_pose(kinds, accepted) -> np.ndarray:
    """Where records are settled poses (the samples of a pose map): a whole step is complete
    (``kinds``, labels, in ``POSE_KINDS``) and the thresholds hold (``accepted``)."""
    return np.isin(np.asarray(kinds, dtype=object), [k.label for k in POSE_KINDS]) \
        & np.asarray(accepted, dtype=bool)


def make_record(t: float, kind: StepKind, accepted: bool, wrench, theta, theta_cmd) -> np.ndarray:
    """A record vector: ``t`` (s), ``wrench`` [F_z, F_x, T_y] (N, N, N m), measured and
    commanded joint angles (rad)."""
    return np.concatenate([[t, int(kind), float(accepted)], wrench, theta, theta_cmd])


def records_from_samples(samples: np.ndarray, tool_location_m: float) -> list[dict]:
    """Interaction-log rows (dicts keyed by the log's columns) from samples (n, RECORD_SIZE)
    of a ``record`` port: one row per distinct record time, none before the first record."""
    rows, last = [], None
    for r in np.asarray(samples):
        if r[TIME] < 0 or r[TIME] == last:
            continue
        last = r[TIME]
        row = {"time_s": r[TIME], "tool_location_m": tool_location_m}
        for fields, part in ((WRENCH_FIELDS, WRENCH), (THETA_FIELDS, THETA),
                             (THETA_CMD_FIELDS, THETA_CMD)):
            row.update(zip(fields, r[part]))
        row["kind"] = StepKind(int(r[KIND])).label
        row["accepted"] = bool(r[ACCEPTED])
        rows.append(row)
    return rows
