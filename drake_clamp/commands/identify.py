"""``drake-clamp identify``: the station's undocumented parameters fitted to measurements
(``experiments.identify``).  Its preflight: the common one; the problem file is checked by
the command line before anything runs (``cli._check_options``, ``load_problem``).

Writes into ``out``: ``identify.db`` (the Optuna study, SQLite: run the same command again
to resume it or to add trials), ``identify.md``, ``identify.json``, the plots and the
identified scenario (``--scenario``, default ``out/identified.yaml``)."""

from __future__ import annotations

import time
from pathlib import Path

from drake_clamp.experiments.campaign import LOCAL, Backend
from drake_clamp.report.output import prepare_report_dir, say, write_json
from drake_clamp.scenario import Scenario

CHECKS_REACH = False


def identify(scenario: Scenario, problem, out: Path, trials: int, backend: Backend = LOCAL,
             morris: int = 0, scenario_path: Path | None = None, seed: int = 0) -> dict:
    """The identification of ``problem`` (``experiments.identify.Problem``) over
    ``scenario``: ``trials`` search trials (the defaults' evaluation beside them), the
    profile about the best, a Morris screen of ``morris`` trajectories (0: none), all kept
    in ``out/identify.db``; then the report.  Returns ``identify.json``'s content."""
    from drake_clamp.experiments.identify import (morris_screen, open_study, profile, search,
                                                  summary)
    from drake_clamp.report.identify import identify_markdown, identify_plots, scenario_yaml

    out = prepare_report_dir(out)
    storage = out / "identify.db"
    scenario_path = Path(scenario_path) if scenario_path else out / "identified.yaml"
    start = time.perf_counter()
    study = open_study(problem, storage, seed)
    gain = None  # each candidate's heuristic dz from its own pilot run (``run_case``)
    if any(t.run == "heuristic" for t in problem.targets):
        say("pilot: each candidate's heuristic dz = increment / its own dF_z per mm of dz "
            "(one chapter-3 run per candidate)")
    search(problem, scenario, study, trials, gain, backend)
    profiled = profile(problem, scenario, study, gain, backend)
    screen = None
    if morris:
        key = f"morris_{morris}_seed_{seed}"
        screen = study.user_attrs.get(key)
        if screen is None:
            screen = morris_screen(problem, scenario, gain, morris, backend, seed)
            study.set_user_attr(key, screen)
    result = summary(problem, scenario, study, profiled)
    result.update({"sensitivity": screen, "storage": str(storage), "scenario": str(scenario_path),
                   "problem": problem.path, "trials_requested": trials, "seed": seed,
                   "heuristic_dz": "each candidate's own pilot (one chapter-3 run)",
                   "backend": backend.description,
                   "wall_time_s": time.perf_counter() - start})
    scenario_path.write_text(scenario_yaml(problem, scenario, result))
    result["plots"] = [str(p) for p in identify_plots(result, problem, out)]
    text = identify_markdown(result, problem)
    (out / "identify.md").write_text(text + "\n")
    write_json(out / "identify.json", result)
    say(text)
    return result
