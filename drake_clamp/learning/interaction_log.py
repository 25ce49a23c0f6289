"""The interaction log: one row per recorded step of a controlled interaction.

One writer (``write_log``), one reader (``read_log``).  CSV with a JSON sidecar
(``<name>.json``) holding the scenario and summary, so that a log recorded on a real robot
in the same columns can be learned from.  No Drake here.

Columns: ``time_s``, ``tool_location_m`` (X_w), ``F_z_N``, ``F_x_N``, ``T_y_Nm`` (measured,
tool-contact frame), ``theta_1_rad`` .. ``theta_3_rad`` (measured joint angles),
``theta_cmd_1_rad`` .. ``theta_cmd_3_rad`` (commanded), ``kind`` (one of ``STEP_KINDS``;
Algorithm 3 records each joint of an increment: ``joint_move`` for the first two joints and
``increment`` for the last, which completes it),
``accepted`` (1 where |F_x| and |T_y| are within the thresholds: the thesis's red points).
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

STEP_KINDS = ("initial", "increment", "torque_correction", "shear_correction", "probe",
              "correction", "joint_move")
NUMERIC_COLUMNS = ("time_s", "tool_location_m", "F_z_N", "F_x_N", "T_y_Nm",
                   "theta_1_rad", "theta_2_rad", "theta_3_rad",
                   "theta_cmd_1_rad", "theta_cmd_2_rad", "theta_cmd_3_rad")
COLUMNS = NUMERIC_COLUMNS + ("kind", "accepted")


class LogError(ValueError):
    """A log file that cannot be read as an interaction log."""


@dataclass
class InteractionLog:
    """Recorded steps as arrays: ``values`` (n, 11) in NUMERIC_COLUMNS order, ``kinds`` (n,)
    strings, ``accepted`` (n,) bools, and ``metadata`` (the sidecar's contents)."""

    values: np.ndarray
    kinds: np.ndarray
    accepted: np.ndarray
    metadata: dict

    def column(self, name: str) -> np.ndarray:
        return self.values[:, NUMERIC_COLUMNS.index(name)]

    @property
    def time_s(self):
        return self.column("time_s")

    @property
    def wrench(self) -> np.ndarray:
        """(n, 3) [F_z, F_x, T_y]."""
        return self.values[:, 2:5]

    @property
    def settled_poses(self) -> np.ndarray:
        """Rows where a whole step is complete and the thresholds hold: the initial point and
        accepted increments and corrections (not probes, not the first joints of a move)."""
        complete = np.isin(self.kinds, ("initial", "increment", "torque_correction",
                                        "shear_correction", "correction"))
        return complete & self.accepted

    @property
    def theta(self) -> np.ndarray:
        """(n, 3) measured joint angles."""
        return self.values[:, 5:8]

    def __len__(self):
        return len(self.kinds)


def rows_to_log(rows: list[dict], metadata: dict) -> InteractionLog:
    """From a list of row dicts (keys COLUMNS)."""
    values = np.array([[float(r[c]) for c in NUMERIC_COLUMNS] for r in rows]).reshape(-1, len(NUMERIC_COLUMNS))
    return InteractionLog(values, np.array([r["kind"] for r in rows], dtype=object),
                          np.array([bool(r["accepted"]) for r in rows]), metadata)


def write_log(log: InteractionLog, path: str | Path) -> Path:
    """Writes ``path`` (CSV) and its sidecar ``path.with_suffix('.json')``."""
    path = Path(path)
    with path.open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(COLUMNS)
        for values, kind, accepted in zip(log.values, log.kinds, log.accepted):
            writer.writerow([repr(float(v)) for v in values] + [kind, int(accepted)])
    path.with_suffix(".json").write_text(json.dumps(log.metadata, indent=2, sort_keys=True) + "\n")
    return path


def read_log(path: str | Path) -> InteractionLog:
    """Reads a log written by ``write_log`` (or by hand on a robot, same columns).

    Raises LogError naming the file, row and column of the first bad value."""
    path = Path(path)
    if not path.is_file():
        raise LogError(f"log '{path}': file not found")
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        missing = [c for c in COLUMNS if c not in (reader.fieldnames or [])]
        if missing:
            raise LogError(f"log '{path}': missing columns {missing}")
        rows = []
        for number, row in enumerate(reader, start=2):
            for c in NUMERIC_COLUMNS:
                try:
                    value = float(row[c])
                except (TypeError, ValueError):
                    raise LogError(f"log '{path}' line {number}: column {c} is not a number "
                                   f"({row[c]!r})") from None
                if not np.isfinite(value):
                    raise LogError(f"log '{path}' line {number}: column {c} is not finite")
            if row["kind"] not in STEP_KINDS:
                raise LogError(f"log '{path}' line {number}: kind {row['kind']!r} is not one "
                               f"of {STEP_KINDS}")
            row["accepted"] = row["accepted"].strip() in ("1", "true", "True")
            rows.append(row)
    if not rows:
        raise LogError(f"log '{path}': no rows")
    sidecar = path.with_suffix(".json")
    metadata = json.loads(sidecar.read_text()) if sidecar.is_file() else {}
    return rows_to_log(rows, metadata)
