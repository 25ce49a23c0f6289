"""The ``drake-clamp`` command line.

Every command takes ``--config FILE.yaml`` (a scenario, see ``drake_clamp.scenario``) and
``--json PATH`` (a summary with snake_case keys, units in the names).  Commands that simulate
also take ``--meshcat`` (a live Meshcat session; waits for Enter at the end) and
``--html FILE`` (a self-contained Meshcat replay).  A bad scenario or output path exits with
status 2 and one line naming the field and the reason.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from drake_clamp.scenario import ScenarioError, load_scenario


def _meshcat(args):
    if not (args.meshcat or args.html):
        return None
    from pydrake.geometry import Meshcat, MeshcatParams
    meshcat = Meshcat(MeshcatParams(host="localhost", port=0) if not args.meshcat
                      else MeshcatParams())
    if args.meshcat:
        print(f"Meshcat: {meshcat.web_url()}", flush=True)
    return meshcat


def _finish_meshcat(args, meshcat):
    if meshcat is None:
        return
    if args.html:
        Path(args.html).write_text(meshcat.StaticHtml())
        print(f"wrote Meshcat replay {args.html}")
    if args.meshcat and sys.stdin is not None and sys.stdin.isatty():
        input("Meshcat is showing the replay; press Enter to quit. ")


def _write_json(args, summary):
    if args.json:
        from drake_clamp.report import write_json
        write_json(args.json, summary)
        print(f"wrote {args.json}")


def cmd_calibrate(args, scenario):
    from drake_clamp.experiments.calibration import calibration_table, measure_stiffness
    print("calibrating: four probe simulations ...", flush=True)
    summary = measure_stiffness(scenario.station)
    print(calibration_table(summary))
    _write_json(args, summary)
    return 0


def cmd_bench(args, scenario):
    from drake_clamp.experiments.bench import benchmark
    print("benchmarking: station alone and with a Python controller, "
          f"{args.repeats} runs each ...", flush=True)
    summary = benchmark(scenario.station, repeats=args.repeats)
    print(f"real-time factor, station alone:           {summary['realtime_factor_station']:.1f}")
    print(f"real-time factor, Python controller in loop: {summary['realtime_factor_closed_loop']:.1f}")
    print(f"closed-loop cost ratio: {summary['closed_loop_cost_ratio']:.2f}  ({summary['machine']})")
    _write_json(args, summary)
    return 0


def cmd_push(args, scenario):
    from drake_clamp.experiments.push import push_summary, run_push
    meshcat = _meshcat(args)
    trace = run_push(scenario.station, scenario.push, meshcat)
    summary = push_summary(trace, scenario.push)
    for key, value in summary.items():
        print(f"{key}: {value:.4g}")
    _finish_meshcat(args, meshcat)
    _write_json(args, summary)
    return 0


def cmd_learn(args, scenario):
    from drake_clamp.experiments.chapter3 import run_learn
    meshcat = _meshcat(args)
    summary = run_learn(scenario, Path(args.out), meshcat, algorithm=args.algorithm)
    _finish_meshcat(args, meshcat)
    _write_json(args, summary)
    return 0 if summary["succeeded"] else 1


def cmd_reproduce(args, scenario):
    from drake_clamp.experiments.chapter3 import run_reproduce
    summary = run_reproduce(scenario, Path(args.from_dir), Path(args.out) if args.out else None)
    _write_json(args, summary)
    return 0


def cmd_compare_stiffness(args, scenario):
    from drake_clamp.experiments.chapter4 import run_compare
    if args.trials < 2:
        from drake_clamp.report import OutputError
        raise OutputError(f"--trials: must be at least 2 for a standard deviation (got {args.trials})")
    summary = run_compare(scenario, Path(args.out), args.trials, args.jobs)
    _write_json(args, summary)
    return 0


def cmd_pose_map(args, scenario):
    from drake_clamp.experiments.chapter5 import run_pose_map
    summary = run_pose_map(scenario, Path(args.out), args.jobs)
    _write_json(args, summary)
    return 0


def cmd_diagram(args, scenario):
    from drake_clamp.diagrams import write_station_diagram
    for path in write_station_diagram(scenario.station, Path(args.out)):
        print(f"wrote {path}")
    return 0


def cmd_demo(args, scenario):
    from drake_clamp.demo import run_demo
    meshcat = _meshcat(args)
    summary = run_demo(scenario, Path(args.out), meshcat, full=args.full)
    _write_json(args, summary)
    _finish_meshcat(args, meshcat)
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="drake-clamp", description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)

    def add(name, func, help_text, simulates=False):
        p = sub.add_parser(name, help=help_text)
        p.add_argument("--config", help="scenario YAML file (defaults: the thesis's setup)")
        p.add_argument("--json", help="write a JSON summary to this path")
        p.add_argument("--no-variation", action="store_true",
                       help="trials that differ only by the sensor noise "
                            "(sets variation.enabled: false)")
        if simulates:
            p.add_argument("--meshcat", action="store_true", help="open a live Meshcat session")
            p.add_argument("--html", help="write a self-contained Meshcat replay (HTML)")
        p.set_defaults(func=func)
        return p

    p = add("demo", cmd_demo, "calibration and a scripted 10 N push, as a report folder", True)
    p.add_argument("--out", default="report", help="report folder (default: report)")
    p.add_argument("--full", action="store_true",
                   help="the thesis's complete campaigns (7 trials a cell) instead of short ones")
    add("calibrate", cmd_calibrate, "measure the four stiffnesses by probe loads")
    p = add("learn", cmd_learn, "one controlled interaction at X_w (chapter 3 or 4), logged; "
            "exits 1 if it fails", True)
    p.add_argument("--out", required=True, help="folder for the log, summary and plots")
    p.add_argument("--algorithm", choices=("heuristic", "stiffness"), default="heuristic",
                   help="heuristic (Algorithms 1/2, the default) or stiffness (Algorithm 3, "
                        "in the scenario's stiffness.variant)")
    p = add("reproduce", cmd_reproduce, "fit the LOESS map of a learned log and replay it faster")
    p.add_argument("--from", dest="from_dir", required=True, help="folder written by `learn`")
    p.add_argument("--out", help="folder for the plots (default: the --from folder)")
    add("push", cmd_push, "the scripted push along the tool axis", True)
    p = add("compare-stiffness", cmd_compare_stiffness,
            "heuristic against stiffness estimation over Table 4.2's trials (chapter 4)")
    p.add_argument("--out", default="compare_stiffness", help="folder for the table and plots")
    p.add_argument("--trials", type=int, default=7, help="seeded trials per cell (default 7)")
    p.add_argument("--jobs", type=int, default=2, help="parallel simulations (default 2)")
    p = add("pose-map", cmd_pose_map,
            "GP pose map, active against linear positioning, replays where nothing was measured")
    p.add_argument("--out", default="pose_map", help="folder for the maps, plots and cache")
    p.add_argument("--jobs", type=int, default=2, help="parallel measurements (default 2)")
    p = add("bench", cmd_bench, "real-time factor of the station alone and with a controller")
    p.add_argument("--repeats", type=int, default=3, help="runs of each (median kept)")
    p = add("diagram", cmd_diagram, "write the station Diagram's Graphviz picture")
    p.add_argument("--out", default="diagrams", help="folder (default: diagrams)")
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    from drake_clamp.learning.interaction_log import LogError
    from drake_clamp.report import OutputError
    from drake_clamp.experiments.runner import SimulationDiverged
    try:
        scenario = load_scenario(args.config)
        if args.no_variation:
            scenario.variation.enabled = False
        if args.json and Path(args.json).is_dir():
            raise OutputError(f"--json '{args.json}': is a folder, not a file")
        if getattr(args, "html", None) and Path(args.html).is_dir():
            raise OutputError(f"--html '{args.html}': is a folder, not a file")
        start = time.perf_counter()
        status = args.func(args, scenario)
        print(f"done in {time.perf_counter() - start:.1f} s")
        return status
    except (ScenarioError, OutputError, LogError) as error:
        print(f"drake-clamp: {error}", file=sys.stderr)
        return 2
    except SimulationDiverged as error:
        print(f"drake-clamp: {error}", file=sys.stderr)
        return 3


if __name__ == "__main__":
    sys.exit(main())
