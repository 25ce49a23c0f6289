"""The replay recording: one row per command period of a trajectory file played on the
station (``drake-clamp replay --record LOG.csv``), what ``identify`` re-simulates.  One
writer (``write_replay_log``), one reader (``read_replay_log``).  No Drake here.

**The format** (CSV): ``# key: value`` header lines, then one column row, then one row per
command period (the station's ``arm.command_period_s``, 100 Hz).

Header lines: ``recording: replay`` (what marks the file as a replay recording), ``source``
and ``robot`` (free text), ``trajectory`` (the trajectory file as given to ``replay``),
``speed`` (its speed factor), ``X_w`` (m, its tool location), ``target_N`` (N, its final
F_z), ``duration_s`` (s, its profile), and the replay settings it ran with (``start_pose``,
``start_s``, ``connection_s``, ``hold_s`` in s, ``tracking_gain_per_s`` in 1/s: the
``replay`` section's fields, which a re-simulation takes from here).

Columns (the interaction log's names where they mean the same; any order):

  ===================================== ======== ==========================================
  column                                unit     meaning
  ===================================== ======== ==========================================
  ``time_s``                            s        simulated (or the run's) time of the sample
  ``theta_cmd_1_rad`` .. ``theta_cmd_3_rad`` rad the trajectory source's commanded joint
                                                 positions Theta_ref (MICO joints 2, 3, 5;
                                                 before ``start_s`` the measured angles)
  ``theta_1_rad`` .. ``theta_3_rad``    rad      measured joint angles (joint sensor)
  ``F_z_N``, ``F_x_N``                  N        measured normal / shear force, tool frame
  ``T_y_Nm``                            N m      measured torque about the tool's y axis
  ===================================== ======== ==========================================

A file without the ``recording: replay`` line, a missing column or header key, a cell that
is not a finite number, or times that do not increase raise ``ReplayLogError`` naming the
file (and the line).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drake_clamp.errors import UserError
from drake_clamp.learning.interaction_log import read_header
from drake_clamp.learning.record import THETA_CMD_FIELDS, THETA_FIELDS, WRENCH_FIELDS

RECORDING_KIND = "replay"  # the header line ``recording: replay``
COLUMNS = ("time_s",) + THETA_CMD_FIELDS + THETA_FIELDS + WRENCH_FIELDS
REPLAY_SETTINGS = ("start_pose", "start_s", "connection_s", "hold_s", "tracking_gain_per_s")
REQUIRED_KEYS = ("X_w", "speed", "target_N", "duration_s") + REPLAY_SETTINGS


class ReplayLogError(UserError):
    """A file that cannot be read as a replay recording."""


@dataclass
class ReplayRecording:
    """A replay's samples: ``time_s`` (n,) s, ``theta_cmd`` and ``theta`` (n, 3) rad,
    ``wrench`` (n, 3) [F_z, F_x, T_y] (N, N, N m, tool frame); ``metadata`` its header
    (see the module)."""

    time_s: np.ndarray
    theta_cmd: np.ndarray
    theta: np.ndarray
    wrench: np.ndarray
    metadata: dict

    @property
    def tool_location_m(self) -> float:
        """X_w (m), the trajectory's tool location."""
        return float(self.metadata["X_w"])

    @property
    def replay_settings(self) -> dict:
        """The ``replay`` section's fields the recording ran with ({field: value})."""
        return {k: self.metadata[k] for k in REPLAY_SETTINGS}

    def __len__(self):
        return len(self.time_s)


def write_replay_log(recording: ReplayRecording, path: str | Path) -> Path:
    """Writes ``path`` (CSV): the header lines, then the columns (see the module)."""
    path = Path(path)
    table = np.column_stack([recording.time_s, recording.theta_cmd, recording.theta,
                             recording.wrench])
    with path.open("w", newline="") as f:
        f.write(f"# recording: {RECORDING_KIND}\n")
        for key, value in recording.metadata.items():
            if key != "recording":
                f.write(f"# {key}: {value}\n")
        writer = csv.writer(f)
        writer.writerow(COLUMNS)
        for row in table:
            writer.writerow([repr(float(v)) for v in row])
    return path


def read_replay_log(path: str | Path) -> ReplayRecording:
    """Reads a file written by ``write_replay_log`` (``ReplayLogError`` naming what is
    wrong)."""
    path = Path(path)
    if not path.is_file():
        raise ReplayLogError(f"replay recording '{path}': file not found")
    try:
        lines = path.read_text().splitlines()
    except UnicodeDecodeError:
        raise ReplayLogError(f"replay recording '{path}': not a text (CSV) file") from None
    header, number = read_header(lines)
    metadata = {key: value for key, value, _ in header}
    if metadata.get("recording") != RECORDING_KIND:
        raise ReplayLogError(f"'{path}': not a replay recording (no '# recording: "
                             f"{RECORDING_KIND}' line; drake-clamp replay --record writes one)")
    missing = [k for k in REQUIRED_KEYS if k not in metadata]
    if missing:
        raise ReplayLogError(f"replay recording '{path}': missing header line "
                             f"{', '.join(missing)}")
    for key in REQUIRED_KEYS:
        if key != "start_pose" and not isinstance(metadata[key], float):
            raise ReplayLogError(f"replay recording '{path}': header {key} must be a number "
                                 f"(got {metadata[key]!r})")
    if number == len(lines):
        raise ReplayLogError(f"replay recording '{path}': no column row")
    names = [c.strip() for c in next(csv.reader([lines[number]]))]
    absent = [c for c in COLUMNS if c not in names]
    if absent:
        raise ReplayLogError(f"replay recording '{path}' line {number + 1}: missing column"
                             f"{'s' if len(absent) > 1 else ''} {', '.join(absent)}")
    index = [names.index(c) for c in COLUMNS]
    rows = []
    for line_number, text in enumerate(lines[number + 1:], start=number + 2):
        if not text.strip() or text.startswith("#"):
            continue
        cells = next(csv.reader([text]))
        try:
            row = [float(cells[i]) for i in index]
        except (IndexError, ValueError):
            raise ReplayLogError(f"replay recording '{path}' line {line_number}: a cell is "
                                 "missing or not a number") from None
        if not all(np.isfinite(row)):
            raise ReplayLogError(f"replay recording '{path}' line {line_number}: a cell is "
                                 "not finite")
        rows.append(row)
    if len(rows) < 2:
        raise ReplayLogError(f"replay recording '{path}': fewer than two rows")
    table = np.array(rows)
    if not np.all(np.diff(table[:, 0]) > 0):
        raise ReplayLogError(f"replay recording '{path}': times do not increase")
    return ReplayRecording(table[:, 0], table[:, 1:4], table[:, 4:7], table[:, 7:10], metadata)
