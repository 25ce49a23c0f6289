"""``drake-clamp demo``: every chapter as one report folder, each part by its command's job
(``calibrate``, ``learn``, ``reproduce``, ``compare_stiffness``, ``pose_map``,
``compare_control``), with ``report.md`` and ``summary.json``.  Its preflight: the common one
and the reach of chapter 5's locations (``CHECKS_REACH``)."""

from __future__ import annotations

from pathlib import Path

from drake_clamp.commands.calibrate import calibrate
from drake_clamp.commands.compare_control import compare_control
from drake_clamp.commands.compare_stiffness import compare_stiffness
from drake_clamp.commands.learn import learn
from drake_clamp.commands.pose_map import pose_map
from drake_clamp.commands.push import push_line
from drake_clamp.commands.reproduce import read_learned_log, reproduce
from drake_clamp.experiments.campaign import Backend
from drake_clamp.report.output import (offline_meshcat, prepare_report_dir, say, write_json,
                                       write_meshcat_html)
from drake_clamp.scenario import Scenario, with_overrides

CHECKS_REACH = True  # every chapter-5 location on the beam and within reach


def demo(scenario: Scenario, out: Path, meshcat=None, full: bool = False,
         backend: Backend | None = None) -> dict:
    """Every chapter as one report folder: calibration, the scripted push, chapter 3 (learn,
    reproduce), chapter 4 (short campaigns over ``demo.compare_worlds`` drawn worlds; ``full``:
    ``compare.trials`` a cell over ``compare.cells_per_method`` increments and
    ``compare.worlds`` drawn worlds), chapter 5 and the control comparison (at
    ``demo.control_speeds``), with ``report.md`` and ``summary.json``.  The campaigns run on
    ``backend`` (default ``demo.jobs`` local processes)."""
    backend = backend or Backend("joblib", scenario.demo.jobs)
    from drake_clamp.experiments.push import safety_line
    from drake_clamp.experiments.push import push_safety, push_summary, run_push
    from drake_clamp.report import markdown
    from drake_clamp.report.plots import plot_deflection, plot_wrench

    out = prepare_report_dir(out)
    say("[1/7] calibration: four probe simulations ...")
    calibration = calibrate(scenario)

    say("[2/7] scripted push along the tool axis ...")
    meshcat = meshcat or offline_meshcat()
    trace = run_push(scenario.station, scenario.push, meshcat,
                     recording_fps=scenario.visualization.recording_fps,
                     safety=push_safety(scenario))
    write_meshcat_html(meshcat, out / "push.html")
    pushed = push_summary(trace, scenario.push)
    say(push_line(pushed))
    say(safety_line(pushed))
    plot_wrench(trace, out / "push_wrench.png",
                f"Scripted push of {1e3 * scenario.push.distance_m:.1f} mm along the tool axis, "
                f"X_w = {1e3 * scenario.station.tool_location_m:.0f} mm (no corrections)",
                bands=[scenario.heuristic.target_normal_force_N, None, None])
    plot_deflection(trace, out / "push_deflection.png", "Guide displacement during the push")

    say("[3/7] chapter 3: learning with the heuristic controller ...")
    learned = learn(scenario, out)
    say("[4/7] chapter 3: LOESS map and replays ...")
    reproduced = reproduce(scenario, read_learned_log(out), out)

    trials = scenario.compare.trials if full else scenario.demo.compare_trials
    cells = scenario.compare.cells_per_method if full else scenario.demo.compare_cells
    say(f"[5/7] chapter 4: heuristic against stiffness estimation, {trials} trials a cell ...")
    worlds = scenario.compare.worlds if full else scenario.demo.compare_worlds
    world_trials = trials if full else scenario.demo.compare_world_trials
    compared = compare_stiffness(scenario, out / "chapter4", trials, backend, cells, worlds,
                                 world_trials)

    say("[6/7] chapter 5: GP pose map, active learning, replays where nothing was measured ...")
    short = {"pose_map.world_seeds": scenario.pose_map.world_seeds[:scenario.demo.pose_map_worlds],
             "pose_map.compare_priors": False}
    mapped = pose_map(scenario if full else with_overrides(scenario, short), out / "chapter5",
                      backend)

    say(f"[7/7] against what practitioners use: admittance control and the time-optimal bound, "
        f"at {', '.join(f'{s:g}x' for s in scenario.demo.control_speeds)}, "
        f"{scenario.demo.control_seeds} held-out seed(s) on the training world and "
        f"{scenario.demo.control_worlds} drawn world(s) ...")
    controlled = compare_control(
        with_overrides(scenario, {"control.seeds": scenario.demo.control_seeds},
                       where="demo.control_seeds"),
        out / "control", backend, scenario.demo.control_speeds, scenario.demo.control_worlds)

    summary = {"calibration": calibration, "push": pushed, "learn": learned,
               "reproduce": reproduced, "compare_stiffness": compared, "pose_map": mapped,
               "compare_control": controlled}
    write_json(out / "summary.json", summary)
    (out / "report.md").write_text(markdown.demo_header(scenario, calibration, pushed)
                                   + markdown.chapter3_section(scenario, learned, reproduced)
                                   + markdown.chapter4_section(compared, trials)
                                   + markdown.chapter5_section(scenario, mapped.zero_world)
                                   + markdown.control_section(controlled))
    say(f"wrote report {out / 'report.md'}")
    return summary
