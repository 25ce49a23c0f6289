"""The drake-clamp command line: robots clamping flexible beams, the thesis's three chapters
on a simulated station.

Every command takes --config FILE.yaml (a scenario; see drake_clamp.scenario), --json PATH
(its summary, snake_case keys with units in the names), --no-variation and --set FIELD=VALUE
(repeatable: a scenario field by its dotted name, set after --config and --no-variation;
VALUE read as in a scenario file, a list's elements separated by /).  Commands that
simulate the arm also take --meshcat (a live Meshcat session; waits for Enter at the end)
and --html FILE (a self-contained Meshcat replay).  Bad input (a scenario field, an output
path, an option: a drake_clamp.errors.UserError) exits with status 2 and one line naming it
and the reason, before anything is simulated; a run that fails exits 1, a simulation that
diverges 3 (one line, its reason), a Dask scheduler lost during a campaign 2 (one line).
On a robot (learn and replay with --robot lcm): a status or F/T stream that stops exits 1
(one line naming it), and Ctrl-C commands zero velocity and exits 130.
"""

from __future__ import annotations

import argparse
import difflib
import os
import re
import sys
import time
from pathlib import Path

from drake_clamp import __version__
from drake_clamp.errors import OptionError, RunFailed, UserError
from drake_clamp.experiments.campaign import Backend, SchedulerError
from drake_clamp.diagnosis import STIFFNESS_CONTROLLER
from drake_clamp.experiments.sweep import RUNS
from drake_clamp.methods import INTERACTIONS, MAPS
from drake_clamp.scenario import Scenario, load_scenario, parse_value, with_overrides

DEFAULT_JOBS = 2  # --jobs when not given (demo: the scenario's demo.jobs)

# The choices the library's messages name in words (they name scenario fields, never flags),
# each with the command and the flag that makes it on the command line.  ``with_flags`` adds
# the flag after the phrase on the lines the command line prints: its error line and a failed
# run's reason.
FLAGS = ((STIFFNESS_CONTROLLER, "learn", "--algorithm stiffness"),  # drake_clamp.diagnosis
         ("a GP map", "fit", "--method gp"))  # learning.map_file


def with_flags(text: str, command: str) -> str:
    """``text`` with each ``FLAGS`` phrase followed by its flag: inside the phrase's closing
    parenthesis if it ends in one ("the stiffness-based controller (Algorithm 3, --algorithm
    stiffness)"), else in its own ("a GP map (--method gp)"); a flag of another command is
    named with it ("drake-clamp fit --method gp")."""
    for phrase, owner, flag in FLAGS:
        named = flag if command == owner else f"drake-clamp {owner} {flag}"
        text = text.replace(phrase, f"{phrase[:-1]}, {named})" if phrase.endswith(")")
                            else f"{phrase} ({named})")
    return text


def resolve_jobs(jobs: int) -> int:
    """``--jobs``: a positive count, or -1 for every core (said on the console)."""
    if jobs == -1:
        cores = os.cpu_count() or 1
        print(f"--jobs -1: all {cores} cores", flush=True)
        return cores
    if jobs < 1:
        raise OptionError(f"--jobs: must be a positive number of parallel simulations, or -1 "
                         f"for all cores (got {jobs})")
    return jobs


def campaign_options(parser) -> None:
    """A campaign command's ``--jobs``, ``--backend`` and ``--scheduler``; ``_check_options``
    checks them and makes them one ``Backend``, ``args.backend_spec``."""
    parser.add_argument("--jobs", type=int,
                        help=f"parallel simulations (default {DEFAULT_JOBS}; demo: demo.jobs; "
                             "-1: all cores): local processes, or the worker processes of "
                             "--backend dask's local cluster")
    parser.add_argument("--backend", choices=("joblib", "dask"),
                        help="where the simulations run: joblib (the default: local processes) "
                             "or dask (Dask distributed: the cluster at --scheduler, or a local "
                             "cluster of --jobs single-threaded workers)")
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help="run on an existing Dask cluster through its scheduler, e.g. "
                             "tcp://host:8786 (implies --backend dask; the cluster's workers "
                             "replace --jobs)")


def campaign_backend(args, scenario) -> Backend:
    """``--jobs``, ``--backend`` and ``--scheduler`` as one ``Backend`` (``--jobs`` resolved
    into ``args.jobs``); nothing is contacted yet (``commands.preflight.reach_scheduler`` does)."""
    default = scenario.demo.jobs if args.command == "demo" else DEFAULT_JOBS
    args.jobs = resolve_jobs(default if args.jobs is None else args.jobs)
    if args.scheduler is not None and args.backend == "joblib":
        raise OptionError("--scheduler: a Dask scheduler's address needs --backend dask "
                          "(or no --backend), not --backend joblib")
    kind = args.backend or ("dask" if args.scheduler is not None else "joblib")
    try:
        return Backend(kind, args.jobs, args.scheduler)
    except ValueError as error:
        raise OptionError(f"--scheduler: {error}") from None


def parse_overrides(texts) -> dict:
    """``--set FIELD=VALUE`` (each text ``FIELD=VALUE``) as {field: value}, each VALUE read as
    a sweep's ``--values`` are (``scenario.parse_value``: a YAML scalar, a list field's
    elements separated by ``/``)."""
    overrides = {}
    for text in texts or []:
        name, equals, value = text.partition("=")
        name = name.strip()
        if not equals or not name:
            raise OptionError(f"--set {text!r}: give FIELD=VALUE, e.g. "
                              "--set station.tool_location_m=0.355")
        if name in overrides:
            raise OptionError(f"--set {name}: given twice")
        overrides[name] = parse_value(name, value.strip())
    return overrides


def scenario_from_args(args) -> Scenario:
    """The command's scenario: ``--config`` (default the thesis's), then ``--no-variation``,
    then each ``--set``, validated as a scenario file is (ScenarioError naming the field)."""
    scenario = load_scenario(args.config)
    overrides = {"variation.enabled": False} if args.no_variation else {}
    overrides.update(parse_overrides(args.overrides))
    return with_overrides(scenario, overrides) if overrides else scenario


def _check_options(args, scenario) -> None:
    """The command line's part of the preflight: ``--jobs`` resolved and the campaign options
    made one ``Backend`` (``args.backend_spec``), ``--effects`` defaulted; then the commands'
    ``preflight`` (``commands.preflight``) checks every option, the scenario's reach and every path the
    command will write (a ``--scheduler`` reached, the report folder made) before anything
    is simulated, and gives a sweep its plan (``args.plan``)."""
    from drake_clamp.commands.preflight import preflight

    if hasattr(args, "scheduler"):
        args.backend_spec = campaign_backend(args, scenario)
    if args.command in ("learn", "replay"):  # robot_options
        if args.robot is None and args.lcm_url is not None:
            raise OptionError("--lcm-url: needs --robot lcm")
        if args.robot and (getattr(args, "meshcat", False) or getattr(args, "html", None)):
            raise OptionError("--meshcat/--html: a run on a robot has no simulated scene to show")
    if args.command == "fidelity":
        from drake_clamp.experiments.fidelity import EFFECT_NAMES
        args.effects = EFFECT_NAMES if args.effects is None else args.effects
    if args.command == "identify":
        from drake_clamp.experiments.identify import load_problem
        if args.search_trials < 1 or args.morris < 0:
            raise OptionError(f"--search-trials: must be at least 1 (got {args.search_trials})"
                              if args.search_trials < 1 else
                              f"--morris: must be 0 or more trajectories (got {args.morris})")
        if args.scenario:
            from drake_clamp.report.output import check_output_file
            check_output_file(args.scenario, "--scenario")
        args.problem = load_problem(args.targets, scenario)
    sweep = (dict(params=args.param, values=args.values, run=args.run, plot_key=args.plot)
             if args.command == "sweep" else None)
    out = (args.out or args.from_dir) if args.command == "reproduce" else getattr(args, "out", None)
    args.plan = preflight(args.command, scenario, out=out, json_path=args.json,
                          html_path=getattr(args, "html", None),
                          trials=getattr(args, "trials", None),
                          heuristic_trials=getattr(args, "heuristic_trials", None),
                          repeats=getattr(args, "repeats", None),
                          backend=getattr(args, "backend_spec", None), sweep=sweep)


def _meshcat(args):
    """A live Meshcat for ``--meshcat``, an offline one for ``--html`` alone, else None."""
    if getattr(args, "meshcat", False):
        from pydrake.geometry import Meshcat
        meshcat = Meshcat()
        print(f"Meshcat: {meshcat.web_url()}", flush=True)
        return meshcat
    if getattr(args, "html", None):
        from drake_clamp.report.output import offline_meshcat
        return offline_meshcat()
    return None


def _finish_meshcat(args, meshcat) -> None:
    if meshcat is None:
        return
    if args.html:
        from drake_clamp.report.output import write_meshcat_html
        print(f"wrote Meshcat replay {write_meshcat_html(meshcat, args.html)}")
    if args.meshcat and sys.stdin is not None and sys.stdin.isatty():
        input("Meshcat is showing the replay; press Enter to quit. ")


def run(args, scenario) -> tuple[object, int]:
    """Runs ``args.command`` (its module in ``drake_clamp.commands``, or ``drake_clamp.hardware``);
    returns (the JSON summary, a dict or a typed result with ``as_dict()``, or None; the exit
    status)."""
    command = args.command
    if command in ("fit", "next-location", "trajectory", "replay", "import-bag", "sim-driver"):
        from drake_clamp import hardware
    if command == "sim-driver":
        return hardware.sim_driver(scenario, args.lcm_url, args.duration), 0
    if command == "import-bag":
        return hardware.import_bag(scenario, args.bag, args.joint_topic, args.joints,
                                   args.wrench_topic, args.out_file, args.location,
                                   args.sensor_rpy, args.sensor_offset, args.window,
                                   args.still_rad, args.noise_multiple, args.robot,
                                   args.sensor, args.json), 0
    if command == "fit":
        return hardware.fit(scenario, args.log, args.out_file, args.method), 0
    if command == "next-location":
        return hardware.next_location(scenario, args.log, args.candidates, args.range,
                                      args.epsilon, args.target), 0
    if command == "trajectory":
        return hardware.trajectory(scenario, args.map, args.location, args.speed, args.out_file,
                                   args.target, args.rate, args.max_std), 0
    if command == "replay":
        return hardware.replay(scenario, args.trajectory, args.robot, args.lcm_url, args.record)
    if command == "calibrate":
        from drake_clamp.commands.calibrate import calibrate
        return calibrate(scenario), 0
    if command == "bench":
        from drake_clamp.commands.bench import bench
        return bench(scenario, args.repeats), 0
    if command == "diagram":
        from drake_clamp.commands.diagram import diagram
        diagram(scenario, Path(args.out))
        return None, 0
    if command == "compare-stiffness":
        from drake_clamp.commands.compare_stiffness import compare_stiffness
        cells = args.cells or scenario.compare.cells_per_method
        return compare_stiffness(scenario, Path(args.out), args.trials or scenario.compare.trials,
                                 args.backend_spec, cells, args.worlds, args.world_trials), 0
    if command == "compare-control":
        from drake_clamp.commands.compare_control import compare_control
        return compare_control(scenario, Path(args.out), args.backend_spec), 0
    if command == "pose-map":
        from drake_clamp.commands.pose_map import pose_map
        return pose_map(scenario, Path(args.out), args.backend_spec), 0
    if command == "panel-map":
        from drake_clamp.commands.panel_map import panel_map
        return panel_map(scenario, Path(args.out)), 0
    if command == "sweep":
        from drake_clamp.commands.sweep import sweep
        return sweep(args.plan, Path(args.out), args.backend_spec), 0
    if command == "fidelity":
        from drake_clamp.commands.fidelity import fidelity
        return fidelity(scenario, Path(args.out), args.effects, args.heuristic_trials,
                        args.backend_spec, args.worlds), 0
    if command == "identify":
        from drake_clamp.commands.identify import identify
        return identify(scenario, args.problem, Path(args.out), args.search_trials, args.backend_spec,
                        args.morris, args.scenario, args.seed), 0
    if command == "reproduce":
        from drake_clamp.commands.reproduce import read_learned_log, reproduce
        log = read_learned_log(Path(args.from_dir))
        return reproduce(scenario, log, Path(args.out or args.from_dir)), 0
    meshcat = _meshcat(args)
    if command == "push":
        from drake_clamp.commands.push import push
        summary, status = push(scenario, meshcat), 0
    elif command == "drill":
        from drake_clamp.commands.drill import drill
        summary = drill(scenario, Path(args.out), meshcat)
        status = 0 if summary.succeeded else 1
    elif command == "learn":
        from drake_clamp.commands.learn import learn
        summary = learn(scenario, Path(args.out), args.algorithm, meshcat,
                        wording=lambda text: with_flags(text, command),
                        robot=args.robot, lcm_url=args.lcm_url)
        status = 0 if summary.succeeded else 1
    else:
        from drake_clamp.commands.demo import demo
        summary, status = demo(scenario, Path(args.out), meshcat, full=args.full,
                               backend=args.backend_spec), 0
    _finish_meshcat(args, meshcat)
    return summary, status


def _effect_names(text: str) -> tuple[str, ...]:
    """``--effects``: comma-separated names from ``experiments.fidelity.EFFECT_NAMES``, or
    ``none`` (no effect's rows: the ideal, defaults and all-together rows alone)."""
    from drake_clamp.experiments.fidelity import EFFECT_NAMES
    if text.strip() == "none":
        return ()
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    unknown = [n for n in names if n not in EFFECT_NAMES]
    if unknown or not names:
        raise argparse.ArgumentTypeError(
            f"unknown effect {', '.join(unknown) or '(none given)'}; known: {', '.join(EFFECT_NAMES)}")
    return names


def robot_options(parser) -> None:
    """``--robot lcm`` and ``--lcm-url`` (``learn``, ``replay``)."""
    parser.add_argument("--robot", choices=("lcm",),
                        help="run on a real arm instead of the simulated station: lcm, a "
                             "Kinova Gen2 behind Drake's Kinova LCM driver (or drake-clamp "
                             "sim-driver), paced by the wall clock")
    parser.add_argument("--lcm-url", help="with --robot lcm: the LCM URL (default "
                        "robot.lcm_url, udpm://239.255.76.67:7667?ttl=0)")


class _Parser(argparse.ArgumentParser):
    """argparse's parser, whose errors are one line like every other bad input:
    ``drake-clamp <command>: <what is wrong>``, with a "did you mean" for a misspelt command,
    option or choice when one is close, and exit status 2 (argparse's own prints the usage
    first and names no subcommand for an unknown option)."""

    root: "_Parser | None" = None  # a subcommand's parser: the top-level one

    def parse_known_args(self, args=None, namespace=None):
        if self.root is None:
            self.given = list(sys.argv[1:] if args is None else args)
        return super().parse_known_args(args, namespace)

    def _subcommand(self) -> "_Parser":
        """The subcommand's parser the arguments name (self if none)."""
        for action in self._actions:
            if isinstance(action, argparse._SubParsersAction):
                for word in self.given:
                    if word in action.choices:
                        return action.choices[word]
        return self

    def error(self, message):
        parser = self
        choice = re.search(r"invalid choice: '([^']*)' \(choose from (.*)\)", message)
        if choice:
            known = re.findall(r"'([^']*)'", choice.group(2))
            close = difflib.get_close_matches(choice.group(1), known, n=1, cutoff=0.6)
            if close:
                message += f"; did you mean {close[0]}?"
        else:
            if self.root is None and message.startswith("unrecognized arguments"):
                parser = self._subcommand()
            known = [o for action in parser._actions for o in action.option_strings]
            given = (self.root or self).given
            for word in (w.split("=", 1)[0] for w in given if w.startswith("--")):
                close = difflib.get_close_matches(word, known, n=1, cutoff=0.6)
                if word not in known and close:
                    message += f" (unknown option {word}; did you mean {close[0]}?)"
                    break
        self.exit(2, f"{parser.prog}: {message} (see {parser.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="drake-clamp", description=__doc__.split("\n\n")[0].replace("\n", " "),
        epilog=__doc__.split("\n\n")[1].replace("\n", " "))
    parser.add_argument("--version", action="version", version=f"drake-clamp {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="command")

    def add(name, help_text, simulates_arm=False):
        p = sub.add_parser(name, help=help_text, description=help_text)
        p.root = parser
        p.add_argument("--config", help="scenario YAML file (default: the thesis's setup)")
        p.add_argument("--json", help="write the JSON summary to this file")
        p.add_argument("--no-variation", action="store_true",
                       help="trials that differ only by the sensor noise "
                            "(sets variation.enabled: false)")
        p.add_argument("--set", action="append", dest="overrides", metavar="FIELD=VALUE",
                       help="set a scenario field by its dotted name after --config and "
                            "--no-variation, e.g. --set station.tool_location_m=0.355; VALUE "
                            "as in a scenario file, a list's elements separated by /, e.g. "
                            "0.6/0.6/0.8 (repeat for several fields)")
        if simulates_arm:
            p.add_argument("--meshcat", action="store_true", help="open a live Meshcat session")
            p.add_argument("--html", help="write a self-contained Meshcat replay (HTML) here")
        return p

    p = add("demo", "every chapter as one report folder: calibration, the scripted push, "
            "chapter 3 (learn, LOESS map, replays, appendix A), chapter 4 (Table 4.2, short "
            "campaigns), chapter 5 (GP pose map, active learning, replays) and the control "
            "comparison (admittance, time-optimal bound)", True)
    p.add_argument("--out", default="report", help="report folder (default: report)")
    p.add_argument("--full", action="store_true",
                   help="chapter 4 with the thesis's 7 trials a cell over all 6 increments")
    campaign_options(p)
    add("calibrate", "measure the station's four stiffnesses by probe loads")
    p = add("learn", "one controlled interaction at X_w (chapter 3 or 4), logged; "
            "exits 1 if it fails", True)
    p.add_argument("--out", required=True, help="folder for the log, summary and plots")
    p.add_argument("--algorithm", choices=tuple(INTERACTIONS), default="heuristic",
                   help="heuristic (Algorithms 1/2, the default) or stiffness (Algorithm 3, "
                        "in the scenario's stiffness.variant)")
    robot_options(p)
    p = add("reproduce", "fit the LOESS map of a learned log and replay it faster (chapter 3)")
    p.add_argument("--from", dest="from_dir", required=True,
                   help="folder written by 'drake-clamp learn'")
    p.add_argument("--out", help="folder for the plots (default: the --from folder)")
    add("push", "the scripted push along the tool axis", True)
    p = add("drill", "clamp, then drill through the panel on the spatial station, with and "
            "without force feedback, at drill.locations_*; exits 1 if a run fails", True)
    p.add_argument("--out", default="drill", help="report folder (default: drill)")
    p = add("compare-stiffness",
            "the heuristic against stiffness estimation over Table 4.2's trials (chapter 4)")
    p.add_argument("--out", default="compare_stiffness", help="folder for the table and plots")
    p.add_argument("--trials", type=int, help="seeded trials per cell (default compare.trials, 7)")
    p.add_argument("--cells", type=int, choices=range(1, 7), metavar="1-6",
                   help="increments per method, nearest 1 N first (default compare.cells_per_method, 6)")
    p.add_argument("--worlds", type=int, help="drawn worlds beside the zero-tolerance one "
                   "(default compare.worlds, 5; 0: the scenario's own world only)")
    p.add_argument("--world-trials", type=int, help="seeded trials per cell on each drawn "
                   "world (default --trials)")
    campaign_options(p)
    p = add("pose-map", "GP pose map, active against linear positioning, replays where "
            "nothing was measured (chapter 5)")
    p.add_argument("--out", default="pose_map", help="folder for the maps, plots and cache")
    campaign_options(p)
    p = add("panel-map", "the GP pose map over the panel's (x, y) on the spatial station: "
            "Algorithm 4 against a raster and random locations (issue 31)")
    p.add_argument("--out", default="panel_map", help="folder for the summary and cache")
    p = add("compare-control", "heuristic, stiffness, map replay, admittance and map + "
            "admittance at the learned, an unmeasured and a shifted contact, against the "
            "time-optimal bound")
    p.add_argument("--out", default="compare_control", help="folder for the table and plots")
    campaign_options(p)
    p = add("sweep", "a grid over scenario fields (the Cartesian product of each --param's "
            "--values), one --run at every point, in parallel: sweep.json, the sweep.md table "
            "and a plot of --plot against the first field")
    p.add_argument("--param", action="append", required=True, metavar="FIELD",
                   help="a scenario field by its dotted name, e.g. station.beam.thickness_m "
                        "(repeat, each with its --values, for a grid)")
    p.add_argument("--values", action="append", required=True, metavar="V1,V2,...",
                   help="the values of the --param before it, comma-separated, read as in a "
                        "scenario file; a list field's elements separated by /, e.g. "
                        "0.6/0.6/0.8 (a first value starting with - needs --values=-1,...)")
    p.add_argument("--run", required=True, choices=tuple(RUNS),
                   help="what runs at each point: learn (the chapter-3 learning run), stiffness "
                        "(one Algorithm-3 run), reproduce (learn, then replays of its map at "
                        "replay.speeds) or pose-map (the chapter-5 study)")
    p.add_argument("--plot", metavar="KEY", help="the summary key plotted against the first "
                   "field (default: duration_s for learn and stiffness, fastest_acceptable_speed "
                   "for reproduce, active.fastest_acceptable_speed for pose-map)")
    p.add_argument("--out", default="sweep", help="folder for sweep.json, sweep.md and the plot")
    campaign_options(p)
    p = add("fidelity", "the arm and the F/T sensor as their makers document them: each "
            "effect alone at three sizes, the defaults and all together, against the fastest "
            "acceptable replays, the heuristic's iterations at about 1 N and the threshold "
            "procedure")
    p.add_argument("--out", default="fidelity", help="folder for fidelity.md and fidelity.json")
    p.add_argument("--effects", type=_effect_names, metavar="NAME,...",
                   help="only these effects' rows (default: every effect; none: the "
                        "ideal, defaults and all-together rows alone)")
    p.add_argument("--heuristic-trials", type=int, default=3, metavar="N",
                   help="seeded trials of the heuristic at about 1 N per row (default 3)")
    p.add_argument("--worlds", type=int, default=3, metavar="N",
                   help="the defaults row also on N drawn worlds (published tolerances, world "
                        "seeds 1..N), its mean and spread beside the scenario's own world "
                        "(default 3; 0: none)")
    campaign_options(p)
    p = add("identify", "fit the station's undocumented parameters (a problem file's, at most "
            "five, each in its plausible range) to published figures or recorded interaction "
            "logs and replay recordings with Optuna, resumable from its SQLite study; the fit and validation "
            "targets, a Morris sensitivity screen and the identified scenario file")
    p.add_argument("--targets", required=True, metavar="PROBLEM.yaml",
                   help="the parameters and the fit and validation targets or logs, e.g. "
                        "diagrams/identify/thesis_targets.yaml (docs/identify.md)")
    p.add_argument("--out", default="identify", help="folder for identify.db (the study), "
                   "identify.md, identify.json and the plots (default: identify)")
    p.add_argument("--search-trials", type=int, default=20, metavar="N",
                   help="the optimizer's trials in all, counting those of a resumed study "
                        "(default 20; the defaults and the profile come on top)")
    p.add_argument("--morris", type=int, default=0, metavar="R",
                   help="a Morris sensitivity screen of R trajectories, R x (parameters + 1) "
                        "candidates (default 0: none)")
    p.add_argument("--scenario", metavar="FILE.yaml", help="where to write the identified "
                   "scenario (default OUT/identified.yaml)")
    p.add_argument("--seed", type=int, default=0, help="the optimizer's and the screen's seed")
    campaign_options(p)
    p = add("bench", "real-time factor of the station alone and with a Python controller")
    p.add_argument("--repeats", type=int, default=3, help="runs of each (the median is kept)")
    p = add("diagram", "write the station Diagram's Graphviz picture")
    p.add_argument("--out", default="diagrams", help="folder (default: diagrams)")
    # With a real robot (drake_clamp.hardware): logs in, maps and joint trajectories out.
    p = add("fit", "learn a pose map from interaction logs (a robot's or drake-clamp's): "
            "LOESS at one location, a GP over several; writes a versioned JSON map file")
    p.add_argument("--log", action="append", required=True, metavar="LOG.csv",
                   help="an interaction log (repeat for several)")
    p.add_argument("--out", dest="out_file", required=True, metavar="MAP.json",
                   help="the map file to write")
    p.add_argument("--method", choices=tuple(MAPS),
                   help="default: loess for one location, gp for several")
    p = add("next-location", "where to measure next (Algorithm 4) from the logs so far, "
            "with sigma_bar and whether epsilon is met")
    p.add_argument("--log", action="append", required=True, metavar="LOG.csv",
                   help="an interaction log (repeat for several)")
    where = p.add_mutually_exclusive_group(required=True)
    where.add_argument("--candidates", metavar="FIRST:LAST:STEP",
                       help="discrete candidate locations in m, e.g. 0.315:0.415:0.010")
    where.add_argument("--range", metavar="LOW,HIGH",
                       help="a continuous range in m, e.g. 0.315,0.415 (thesis 6.2); on the "
                            "panel (six-joint logs) a region x0,x1:y0,y1, e.g. "
                            "0.175,0.375:-0.1,0.1")
    p.add_argument("--epsilon", type=float, help="sigma_bar threshold in rad "
                   "(default pose_map.epsilon_rad, 0.01)")
    p.add_argument("--target", type=float, help="the highest force level in N (default "
                   "stiffness.target_normal_force_N; levels every pose_map.normal_force_increment_N)")
    p = add("trajectory", "joint positions and velocities at the command rate along a "
            "sigmoid force profile, from a map file, for a robot (CSV or ROS-shaped JSON)")
    p.add_argument("--map", required=True, metavar="MAP.json", help="written by drake-clamp fit")
    p.add_argument("--location", type=float, required=True, help="X_w in m")
    p.add_argument("--speed", type=float, required=True,
                   help="speed factor: a profile of (the map's 1x duration) / speed")
    p.add_argument("--target", type=float, help="final normal force in N (default the "
                   "scenario's target)")
    p.add_argument("--rate", type=float, help="points per second (default the command rate, 100)")
    p.add_argument("--max-std", type=float, default=0.02,
                   help="refuse if the map's predicted std exceeds this, rad (default 0.02)")
    p.add_argument("--out", dest="out_file", required=True, metavar="TRAJ.csv|TRAJ.json",
                   help="the trajectory file to write")
    p = add("replay", "play a trajectory file on the simulated station and judge it as the "
            "replays are; exits 1 if it is unacceptable")
    p.add_argument("--trajectory", required=True, metavar="TRAJ.csv|TRAJ.json",
                   help="written by drake-clamp trajectory")
    p.add_argument("--record", metavar="LOG.csv", help="write the replay's recording here: "
                   "time, commanded and measured joint angles and the measured wrench every "
                   "command period (identify re-simulates it: kind: replay)")
    robot_options(p)
    p = add("import-bag", "an interaction log from a ROS 2 bag (sqlite3 or MCAP): the settled "
            "steps of its JointState and WrenchStamped streams, for fit")
    p.add_argument("bag", metavar="BAG", help="a rosbag2 directory, or its .db3 or .mcap file")
    p.add_argument("--joint-topic", required=True, metavar="TOPIC",
                   help="the sensor_msgs/msg/JointState topic, e.g. /joint_states")
    p.add_argument("--joints", required=True, metavar="NAME,NAME,NAME",
                   help="the names of MICO joints 2, 3 and 5 in that topic, in that order")
    p.add_argument("--wrench-topic", required=True, metavar="TOPIC",
                   help="the geometry_msgs/msg/WrenchStamped topic (force.z = F_z, force.x = "
                        "F_x, torque.y = T_y in the tool-contact frame)")
    p.add_argument("--location", type=float, metavar="X_M",
                   help="X_w in m (default the scenario's station.tool_location_m)")
    p.add_argument("--out", dest="out_file", required=True, metavar="LOG.csv",
                   help="the interaction log to write (and its .json sidecar)")
    p.add_argument("--sensor-rpy", metavar="R,P,Y", help="a wrench in the sensor's own frame: "
                   "its roll, pitch, yaw in the tool-contact frame, degrees (fixed axes x, y, z)")
    p.add_argument("--sensor-offset", metavar="X,Y,Z", help="the sensor frame's origin from "
                   "the tool-contact point, in the contact frame, m (moves the torque)")
    p.add_argument("--window", type=float, metavar="S",
                   help="the settled-step window, s (default 0.5)")
    p.add_argument("--still-rad", type=float, metavar="RAD",
                   help="a joint is still if its range over the window is within this "
                        "(default 1e-4 rad)")
    p.add_argument("--noise-multiple", type=float, metavar="K", help="the wrench is steady "
                   "if each channel's std over the window is within K times the sensor's "
                   "noise std, station.sensor.resolution (default 2)")
    p.add_argument("--robot", help="the log's robot metadata (default 'ROS 2 robot')")
    p.add_argument("--sensor", help="the log's sensor metadata (default the wrench topic "
                   "and its frame_id)")
    p = add("sim-driver", "the simulated station behind Drake's Kinova LCM protocol, in real "
            "time: status and F/T out at 100 Hz, joint velocity commands in, as the arm's "
            "driver (run learn or replay with --robot lcm against it)")
    p.add_argument("--lcm-url", help="the LCM URL (default robot.lcm_url, "
                   "udpm://239.255.76.67:7667?ttl=0)")
    p.add_argument("--duration", type=float, metavar="S",
                   help="run this many seconds (default: until Ctrl-C)")
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    from drake_clamp.experiments.runner import SimulationDiverged
    from drake_clamp.station.kinova import StreamStopped
    from drake_clamp.report.output import write_json
    try:
        scenario = scenario_from_args(args)
        _check_options(args, scenario)
        start = time.perf_counter()
        summary, status = run(args, scenario)
        if args.json and summary is not None:
            print(f"wrote {write_json(args.json, summary)}")
        print(f"done in {time.perf_counter() - start:.1f} s")
        return status
    except UserError as error:  # bad input, a file, an option: the user's to change
        return _report(error, 2, args.command)
    except SchedulerError as error:  # the --scheduler's cluster lost during the run
        return _report(error, 2, args.command)
    except SimulationDiverged as error:  # not the user's input: the simulation's state
        return _report(error, 3, args.command)
    except RunFailed as error:  # a run that could not make its result, like one that fails
        return _report(error, 1, args.command)
    except KeyboardInterrupt:  # a robot's run has commanded zero velocity by now
        robot = args.command in ("learn", "replay", "sim-driver") and \
            (args.command == "sim-driver" or args.robot is not None)
        print(f"drake-clamp: interrupted{'; commanded zero velocity' if robot else ''}",
              file=sys.stderr)
        return 130
    except StreamStopped as error:  # a robot's status or F/T stream was lost: the run stopped
        if args.json and error.summary is not None:
            print(f"wrote {write_json(args.json, error.summary)}")
        return _report(error, 1, args.command)


def _report(error: Exception, status: int, command: str) -> int:
    """``drake-clamp: <the error's one line>`` (its flags named, ``with_flags``) on stderr;
    returns ``status``."""
    print(f"drake-clamp: {with_flags(str(error), command)}", file=sys.stderr)
    return status


if __name__ == "__main__":
    sys.exit(main())
