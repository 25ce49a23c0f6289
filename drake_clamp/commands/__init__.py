"""The commands the command line runs, one module each (``learn``, ``reproduce``,
``compare_stiffness``, ``pose_map``, ``compare_control``, ``sweep``, ``fidelity``,
``calibrate``, ``push``, ``bench``, ``diagram``, ``demo``, ``drill``): each runs experiments
(``drake_clamp.experiments``, which return results and write nothing), hands their results to
``drake_clamp.report`` and writes what a user reads into a report folder, printing progress as
it goes.  Each job returns the JSON summary that ``--json`` writes.

Before any job starts, ``commands.preflight.preflight`` checks everything the command was
given (its options, the scenario's locations, every path it will write) and makes its report
folder; what it refuses is a ``drake_clamp.errors.UserError`` (one line, exit status 2).
Each command's module says what its preflight adds to the common one: ``CHECKS_REACH`` (the
scenario's chapter-5 locations on the beam and within reach), ``REPORT_FOLDER`` (``"made"``,
the default; ``"checked"``: made by the job; None: any folder) and, for the sweep, ``plan``
(the grid, validated).  A new command is one module here and its parser in ``cli.py``.

The hardware commands (``fit``, ``next-location``, ``trajectory``, ``replay``,
``import-bag``, ``sim-driver``) are ``drake_clamp.hardware``, which imports nothing from here.
"""

from __future__ import annotations

import importlib
from types import ModuleType


def module(command: str) -> ModuleType | None:
    """The module of the command called ``command`` (``compare-stiffness`` ->
    ``commands.compare_stiffness``), or None for a command without one (the hardware
    commands)."""
    name = command.replace("-", "_")
    if name in ("preflight", "module"):
        return None
    try:
        return importlib.import_module(f"{__name__}.{name}")
    except ModuleNotFoundError as error:
        if error.name != f"{__name__}.{name}":
            raise
        return None
