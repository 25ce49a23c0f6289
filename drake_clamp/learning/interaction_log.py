"""The interaction log: one row per recorded step of a controlled interaction.

One writer (``write_log``), one reader (``read_log``).  A CSV whose columns alone are enough
to learn from, so that a log recorded on a real robot can be used as it is; metadata is
optional, in a JSON sidecar (``<name>.json``) or in ``# key: value`` lines before the
column header.  No Drake here.

**The format** (what a hardware logger writes):

* optional header lines ``# key: value`` before the column row: ``robot``, ``sensor`` (free
  text, recorded in a pose map's signature) and ``X_w`` (m, the tool location; stands in
  for the ``tool_location_m`` column).  Other keys are kept as text; a line ``# text``
  without a colon is a comment.  Lines starting with ``#`` after the column row are
  comments.
* one column row, then one row per recorded step.  Columns, in any order (extra columns are
  ignored):

  ===================================== ======== ==========================================
  column                                unit     meaning
  ===================================== ======== ==========================================
  ``time_s``                            s        when the step was recorded (settled)
  ``tool_location_m``                   m        X_w, one value per log (may be left out if
                                                 the metadata gives ``X_w``)
  ``F_z_N``, ``F_x_N``                  N        measured normal / shear force, tool frame
  ``T_y_Nm``                            N m      measured torque about the tool's y axis
  ``theta_1_rad`` .. ``theta_3_rad``    rad      measured joint angles (MICO joints 2, 3, 5)
  ``theta_cmd_1_rad`` ..                rad      commanded angles; optional (NaN if absent:
  ``theta_cmd_3_rad``                            no pose map reads them)
  ``kind``                                       the move that led to the row, one of
                                                 ``STEP_KINDS``: ``initial``, ``increment``,
                                                 ``torque_correction``, ``shear_correction``,
                                                 ``probe``, ``correction``, ``joint_move``,
                                                 ``step`` (a settled pose found in a
                                                 recording: ``learning.bag_import``)
  ``accepted``                                   ``1``/``0`` (or ``true``/``false``): |F_x|
                                                 and |T_y| within the thresholds (the
                                                 thesis's red points)
  ===================================== ======== ==========================================

  **The six-joint station's columns** (``station.kind: spatial``; all optional, a planar
  log has none and reads and writes exactly as before): ``location_y_m`` (m, the panel
  location's y; ``tool_location_m`` is then its x, from the clamped edge), ``F_y_N``,
  ``T_x_Nm``, ``T_z_Nm`` (the rest of the six-axis wrench, tool frame) and
  ``theta_4_rad`` .. ``theta_6_rad``; in such a log ``theta_1_rad`` .. ``theta_6_rad`` are
  the six DH joints (not MICO joints 2, 3, 5), and ``accepted`` means |F_x|, |F_y| and
  |T_x|, |T_y| within the thresholds.  The three joint columns come together or not at all.

  The settled poses (the samples of a pose map) are the accepted rows of kind ``initial``,
  ``increment``, ``torque_correction``, ``shear_correction``, ``correction`` or ``step``
  (``InteractionLog.settled_poses``).  Algorithm 3 records each joint of an increment:
  ``joint_move`` for the first two joints and ``increment`` for the last, which completes it.

Every cell is checked: a missing column, a cell that is not a finite number, an unknown
kind, an accepted flag that is not 0/1, a second tool location in one log or an ``X_w`` that
disagrees with the column raise ``LogError`` naming the file, the line and the column.
"""

from __future__ import annotations

import csv
import io
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drake_clamp.errors import UserError
from drake_clamp.learning.record import (STEP_KINDS, THETA_CMD_FIELDS, THETA_FIELDS,
                                         WRENCH_FIELDS, is_pose)

# The six-joint station's columns (appended, so a planar log's arrays are as before).
SPATIAL_WRENCH_FIELDS = ("F_y_N", "T_x_Nm", "T_z_Nm")
SPATIAL_THETA_FIELDS = ("theta_4_rad", "theta_5_rad", "theta_6_rad")
SPATIAL_COLUMNS = ("location_y_m",) + SPATIAL_WRENCH_FIELDS + SPATIAL_THETA_FIELDS
NUMERIC_COLUMNS = ("time_s", "tool_location_m") + WRENCH_FIELDS + THETA_FIELDS + THETA_CMD_FIELDS
ALL_NUMERIC_COLUMNS = NUMERIC_COLUMNS + SPATIAL_COLUMNS
COLUMNS = ALL_NUMERIC_COLUMNS + ("kind", "accepted")
OPTIONAL_COLUMNS = THETA_CMD_FIELDS + SPATIAL_COLUMNS
REQUIRED_COLUMNS = tuple(c for c in COLUMNS if c not in OPTIONAL_COLUMNS)
LOCATION_KEYS = ("X_w", "tool_location_m")  # metadata keys that give the tool location (m)
TRUE_FLAGS, FALSE_FLAGS = ("1", "true"), ("0", "false")
SAME_LOCATION_M = 1e-6  # one log, one tool location: every row's X_w within 1 um


class LogError(UserError):
    """A log file that cannot be read as an interaction log."""


@dataclass
class InteractionLog:
    """Recorded steps as arrays: ``values`` (n, 11) in NUMERIC_COLUMNS order, ``kinds`` (n,)
    strings, ``accepted`` (n,) bools, and ``metadata`` (the sidecar's and header lines'
    contents, {} without)."""

    values: np.ndarray
    kinds: np.ndarray
    accepted: np.ndarray
    metadata: dict
    spatial: np.ndarray | None = None  # (n, 7) in SPATIAL_COLUMNS order; None: a planar log

    def all_values(self) -> np.ndarray:
        """(n, 18) in ALL_NUMERIC_COLUMNS order (NaN in the spatial columns of a planar log)."""
        extra = self.spatial if self.spatial is not None else \
            np.full((len(self.values), len(SPATIAL_COLUMNS)), np.nan)
        return np.column_stack([self.values, extra])

    def column(self, name: str) -> np.ndarray:
        if name in SPATIAL_COLUMNS:
            return self.all_values()[:, ALL_NUMERIC_COLUMNS.index(name)]
        return self.values[:, NUMERIC_COLUMNS.index(name)]

    def columns(self, names) -> np.ndarray:
        """(n, len(names)) of the named numeric columns."""
        return np.column_stack([self.column(name) for name in names]) if names else \
            np.zeros((len(self.values), 0))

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
        locations = self.column("tool_location_m")
        if np.ptp(locations) > SAME_LOCATION_M:
            raise ValueError(f"the log holds {len(np.unique(locations))} tool locations, not one")
        return float(np.median(locations))

    @property
    def wrench(self) -> np.ndarray:
        """(n, 3) measured [F_z, F_x, T_y] (N, N, N m), tool-contact frame."""
        return self.columns(WRENCH_FIELDS)

    @property
    def joints(self) -> int:
        """6 for a six-joint (spatial) log, with ``theta_4_rad`` .. ``theta_6_rad``; else 3."""
        return 6 if not np.all(np.isnan(self.columns(SPATIAL_THETA_FIELDS))) else 3

    @property
    def location_m(self) -> list[float]:
        """The panel location [x, y] (m): ``tool_location_m`` and ``location_y_m`` (0 when
        the log has no ``location_y_m``, as a planar log)."""
        y = self.column("location_y_m")
        if np.all(np.isnan(y)):
            return [self.tool_location_m, 0.0]
        if np.ptp(y) > SAME_LOCATION_M:
            raise ValueError(f"the log holds {len(np.unique(y))} y locations, not one")
        return [self.tool_location_m, float(np.median(y))]

    @property
    def theta(self) -> np.ndarray:
        """(n, 3) measured joint angles (rad); (n, 6) for a six-joint log (``joints``)."""
        names = THETA_FIELDS + (SPATIAL_THETA_FIELDS if self.joints == 6 else ())
        return self.columns(names)

    @property
    def theta_cmd(self) -> np.ndarray:
        """(n, 3) commanded joint angles (rad); NaN where the log did not record them."""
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
    """From a list of row dicts (keys COLUMNS; the optional columns may be left out)."""
    def table(names):
        return np.array([[float(r[c]) if c in r else np.nan for c in names]
                         for r in rows]).reshape(-1, len(names))

    spatial = table(SPATIAL_COLUMNS) if any(c in r for r in rows for c in SPATIAL_COLUMNS) \
        else None
    return InteractionLog(table(NUMERIC_COLUMNS), np.array([r["kind"] for r in rows], dtype=object),
                          np.array([bool(r["accepted"]) for r in rows]), metadata, spatial)


def write_log(log: InteractionLog, path: str | Path) -> Path:
    """Writes ``path`` (CSV) and its sidecar ``path.with_suffix('.json')``.  An optional
    column that no row has (NaN throughout: commanded angles a recording lacks) is left out,
    as ``read_log`` reads a log without it."""
    path = Path(path)
    table = log.all_values()
    keep = [i for i, c in enumerate(ALL_NUMERIC_COLUMNS)
            if c not in OPTIONAL_COLUMNS or not np.all(np.isnan(table[:, i]))]
    with path.open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow([ALL_NUMERIC_COLUMNS[i] for i in keep] + ["kind", "accepted"])
        for values, kind, accepted in zip(table, log.kinds, log.accepted):
            writer.writerow([repr(float(values[i])) for i in keep] + [kind, int(accepted)])
    path.with_suffix(".json").write_text(json.dumps(log.metadata, indent=2, sort_keys=True) + "\n")
    return path


def _header_value(value: str):
    """A header line's value: a number where it reads as one, else the text."""
    try:
        return float(value)
    except ValueError:
        return value


def read_header(lines: list[str]) -> tuple[list[tuple[str, object, int]], int]:
    """The ``# key: value`` lines before a CSV's column row: [(key, value (a number where it
    reads as one), line number from 1)], and the index in ``lines`` of the column row (blank
    lines and ``# text`` comments skipped; ``len(lines)`` if there is none)."""
    header, number = [], 0
    while number < len(lines) and (lines[number].startswith("#") or not lines[number].strip()):
        text = lines[number].lstrip("#").strip()
        number += 1
        if ":" not in text:
            continue
        key, value = (part.strip() for part in text.split(":", 1))
        if key:
            header.append((key, _header_value(value), number))
    return header, number


def _read_sidecar(path: Path) -> dict:
    sidecar = path.with_suffix(".json")
    if not sidecar.is_file():
        return {}
    try:
        metadata = json.loads(sidecar.read_text())
    except (UnicodeDecodeError, json.JSONDecodeError) as error:
        raise LogError(f"log '{path}': sidecar '{sidecar}' is not JSON ({error})") from None
    if not isinstance(metadata, dict):
        raise LogError(f"log '{path}': sidecar '{sidecar}' is not a JSON object")
    return metadata


def _location_from_metadata(path: Path, metadata: dict, where: dict) -> float | None:
    """X_w (m) from the metadata's ``X_w`` or ``tool_location_m``, if any; both must agree."""
    found = {}
    for key in LOCATION_KEYS:
        if key in metadata:
            value = metadata[key]
            try:
                value = float(value)
            except (TypeError, ValueError):
                value = float("nan")
            if not np.isfinite(value) or value <= 0:
                raise LogError(f"log '{path}' {where.get(key, 'metadata')}: {key} must be a "
                               f"positive tool location in m (got {metadata[key]!r})")
            found[key] = value
    if len(found) == 2 and abs(found["X_w"] - found["tool_location_m"]) > SAME_LOCATION_M:
        raise LogError(f"log '{path}': metadata X_w = {found['X_w']} m and tool_location_m = "
                       f"{found['tool_location_m']} m disagree")
    return next(iter(found.values()), None)


def read_log(path: str | Path) -> InteractionLog:
    """Reads a log written by ``write_log`` or by a robot's logger (the module's format;
    the sidecar is optional).

    Raises LogError naming the file, line and column of the first bad value."""
    path = Path(path)
    if not path.is_file():
        raise LogError(f"log '{path}': file not found")
    try:
        lines = path.read_text().splitlines()
    except UnicodeDecodeError:
        raise LogError(f"log '{path}': not a text (CSV) file") from None
    # Header lines (# key: value) before the column row.
    metadata, where = _read_sidecar(path), {}
    sidecar = dict(metadata)
    header, number = read_header(lines)
    for key, value, line in header:
        if key in sidecar and sidecar[key] != value:
            raise LogError(f"log '{path}' line {line}: header {key} = {value!r} disagrees "
                           f"with the sidecar's {sidecar[key]!r}")
        metadata[key] = value
        where[key] = f"line {line}"
    if number == len(lines):
        raise LogError(f"log '{path}': no column row (expected {', '.join(REQUIRED_COLUMNS)})")
    header_line = number + 1
    fieldnames = next(csv.reader([lines[number]]))
    fieldnames = [name.strip() for name in fieldnames]
    duplicated = sorted({c for c in fieldnames if fieldnames.count(c) > 1 and c in COLUMNS})
    if duplicated:
        raise LogError(f"log '{path}' line {header_line}: column {duplicated[0]} appears twice")
    location = _location_from_metadata(path, metadata, where)
    missing = [c for c in REQUIRED_COLUMNS if c not in fieldnames
               and not (c == "tool_location_m" and location is not None)]
    if missing:
        hint = (" (or give the location as a '# X_w: <m>' header line or in the sidecar)"
                if "tool_location_m" in missing else "")
        raise LogError(f"log '{path}' line {header_line}: missing column"
                       f"{'s' if len(missing) > 1 else ''} {', '.join(missing)}{hint}; "
                       f"a log needs {', '.join(REQUIRED_COLUMNS)}")
    spatial_theta = [c for c in SPATIAL_THETA_FIELDS if c in fieldnames]
    if spatial_theta and len(spatial_theta) != len(SPATIAL_THETA_FIELDS):
        absent = [c for c in SPATIAL_THETA_FIELDS if c not in fieldnames]
        raise LogError(f"log '{path}' line {header_line}: missing column {', '.join(absent)}; "
                       f"a six-joint log has all of {', '.join(SPATIAL_THETA_FIELDS)}")
    numeric = [c for c in ALL_NUMERIC_COLUMNS if c in fieldnames]
    index = {c: fieldnames.index(c) for c in fieldnames if c in COLUMNS}
    rows = []
    for line_number, text in enumerate(lines[number + 1:], start=header_line + 1):
        if not text.strip() or text.startswith("#"):
            continue
        cells = next(csv.reader(io.StringIO(text)))
        if len(cells) < len(fieldnames):
            raise LogError(f"log '{path}' line {line_number}: {len(cells)} cells, the column "
                           f"row has {len(fieldnames)} (column {fieldnames[len(cells)]} is missing)")
        if len(cells) > len(fieldnames):
            raise LogError(f"log '{path}' line {line_number}: {len(cells)} cells, the column "
                           f"row has {len(fieldnames)}")
        row = {}
        for c in numeric:
            cell = cells[index[c]].strip()
            try:
                value = float(cell)
            except ValueError:
                raise LogError(f"log '{path}' line {line_number}: column {c} is not a number "
                               f"({cell!r})") from None
            if not np.isfinite(value):
                raise LogError(f"log '{path}' line {line_number}: column {c} is not finite "
                               f"({cell!r})")
            row[c] = value
        kind = cells[index["kind"]].strip()
        if kind not in STEP_KINDS:
            raise LogError(f"log '{path}' line {line_number}: column kind: {kind!r} is not one "
                           f"of {', '.join(STEP_KINDS)}")
        row["kind"] = kind
        flag = cells[index["accepted"]].strip().lower()
        if flag not in TRUE_FLAGS + FALSE_FLAGS:
            raise LogError(f"log '{path}' line {line_number}: column accepted: {flag!r} is not "
                           "1/0 (or true/false)")
        row["accepted"] = flag in TRUE_FLAGS
        if "tool_location_m" in row:
            if row["tool_location_m"] <= 0:
                raise LogError(f"log '{path}' line {line_number}: column tool_location_m must "
                               f"be a positive location in m (got {row['tool_location_m']})")
            reference = location if location is not None else rows[0]["tool_location_m"] \
                if rows else row["tool_location_m"]
            if abs(row["tool_location_m"] - reference) > SAME_LOCATION_M:
                said = "the metadata's X_w" if location is not None else "the first row's"
                raise LogError(f"log '{path}' line {line_number}: column tool_location_m = "
                               f"{row['tool_location_m']} m differs from {said} {reference} m; "
                               "one log holds one tool location")
        else:
            row["tool_location_m"] = location
        if "location_y_m" in row and rows and \
                abs(row["location_y_m"] - rows[0]["location_y_m"]) > SAME_LOCATION_M:
            raise LogError(f"log '{path}' line {line_number}: column location_y_m = "
                           f"{row['location_y_m']} m differs from the first row's "
                           f"{rows[0]['location_y_m']} m; one log holds one location")
        rows.append(row)
    if not rows:
        raise LogError(f"log '{path}': no rows")
    return rows_to_log(rows, metadata)
