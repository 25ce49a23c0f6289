"""The interaction log: one row per recorded step of a controlled interaction.

One writer (``write_log``), one reader (``read_log``).  CSV with an optional JSON sidecar
(``<name>.json``) holding the scenario and summary; the columns alone are enough to learn
from, so that a log recorded on a real robot in the same columns can be used.  No Drake here.

Columns: ``time_s``, ``tool_location_m`` (X_w, m; one location per log), then the record's
fields (``drake_clamp.learning.record``): ``F_z_N``, ``F_x_N``, ``T_y_Nm`` (measured,
tool-contact frame), ``theta_1_rad`` .. ``theta_3_rad`` (measured joint angles),
``theta_cmd_1_rad`` .. ``theta_cmd_3_rad`` (commanded), ``kind`` (one of ``STEP_KINDS``;
Algorithm 3 records each joint of an increment: ``joint_move`` for the first two joints and
``increment`` for the last, which completes it), ``accepted`` (1 where |F_x| and |T_y| are
within the thresholds: the thesis's red points).
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drake_clamp.learning.record import (STEP_KINDS, THETA_CMD_FIELDS, THETA_FIELDS,
                                         WRENCH_FIELDS, is_pose)

NUMERIC_COLUMNS = ("time_s", "tool_location_m") + WRENCH_FIELDS + THETA_FIELDS + THETA_CMD_FIELDS
COLUMNS = NUMERIC_COLUMNS + ("kind", "accepted")


class LogError(ValueError):
    """A log file that cannot be read as an interaction log."""


@dataclass
class InteractionLog:
    """Recorded steps as arrays: ``values`` (n, 11) in NUMERIC_COLUMNS order, ``kinds`` (n,)
    strings, ``accepted`` (n,) bools, and ``metadata`` (the sidecar's contents, {} without)."""

    values: np.ndarray
    kinds: np.ndarray
    accepted: np.ndarray
    metadata: dict

    def column(self, name: str) -> np.ndarray:
        return self.values[:, NUMERIC_COLUMNS.index(name)]

    def columns(self, names) -> np.ndarray:
        """(n, len(names)) of the named numeric columns."""
        return self.values[:, [NUMERIC_COLUMNS.index(name) for name in names]]

    @property
    def time_s(self) -> np.ndarray:
        return self.column("time_s")

    @property
    def duration_s(self) -> float:
        """Time (s) from the first record (the initial point, at the controller's start) to
        the last."""
        t = self.time_s
        return float(t[-1] - t[0])

    @property
    def tool_location_m(self) -> float:
        """X_w (m), the log's ``tool_location_m`` column (one location per log)."""
        locations = np.unique(self.column("tool_location_m"))
        if len(locations) != 1:
            raise ValueError(f"the log holds {len(locations)} tool locations, not one")
        return float(locations[0])

    @property
    def wrench(self) -> np.ndarray:
        """(n, 3) measured [F_z, F_x, T_y] (N, N, N m), tool-contact frame."""
        return self.columns(WRENCH_FIELDS)

    @property
    def theta(self) -> np.ndarray:
        """(n, 3) measured joint angles (rad)."""
        return self.columns(THETA_FIELDS)

    @property
    def theta_cmd(self) -> np.ndarray:
        """(n, 3) commanded joint angles (rad)."""
        return self.columns(THETA_CMD_FIELDS)

    @property
    def settled_poses(self) -> np.ndarray:
        """(n,) bools: the rows that are poses, the samples of a pose map
        (``drake_clamp.learning.record.is_pose``): the initial point and accepted increments
        and corrections, not probes, not the first joints of a move."""
        return is_pose(self.kinds, self.accepted)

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
