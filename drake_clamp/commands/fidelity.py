"""``drake-clamp fidelity``: the arm and the F/T sensor as their makers document them
(``experiments.fidelity``).  Its preflight: the common one, ``--heuristic-trials`` and the
reach of chapter 5's locations (``CHECKS_REACH``: the GP's measured locations and 355 mm)."""

from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

from drake_clamp.experiments.campaign import LOCAL, Backend
from drake_clamp.report.output import prepare_report_dir, say, write_json
from drake_clamp.scenario import Scenario

if TYPE_CHECKING:
    from drake_clamp.experiments.fidelity import FidelitySummary

CHECKS_REACH = True  # the GP's measured locations and 355 mm on the beam and within reach


def fidelity(scenario: Scenario, out: Path, names, heuristic_trials: int,
             backend: Backend = LOCAL, worlds: int = 0) -> FidelitySummary:
    """The fidelity study (``experiments.fidelity``) into ``out``: ``fidelity.md`` and
    ``fidelity.json``; the rows on ``backend``.  Its ``FidelitySummary`` with
    ``wall_time_s`` and ``backend``; ``worlds``: the defaults row on that many drawn worlds
    too (``defaults_over_worlds``)."""
    from drake_clamp.experiments.fidelity import fidelity_study
    from drake_clamp.report.markdown import fidelity_markdown

    out = prepare_report_dir(out)
    start = time.perf_counter()
    summary = replace(fidelity_study(scenario, names, heuristic_trials, backend=backend,
                                     worlds=worlds),
                      wall_time_s=time.perf_counter() - start, backend=backend.description)
    text = fidelity_markdown(summary)
    (out / "fidelity.md").write_text(text + "\n")
    write_json(out / "fidelity.json", summary)
    say(text)
    return summary
