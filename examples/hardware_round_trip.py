"""The round trip a lab with a real arm makes, with simulated logs standing in for the
robot's: record controlled interactions at a few locations (``drake-clamp learn``), learn the
pose map from the logs (``fit``), ask where to measure next (``next-location``), export the
joint trajectory at a location never measured (``trajectory``), and play that file on the
simulated station (``replay``), which judges it as the chapter-3 and chapter-5 replays are.

    python examples/hardware_round_trip.py [--out DIR] [--target 10] [--locations 0.335,0.375,0.415]
        [--at 0.355] [--speed 8]

Each step is one command line (printed before it runs), so the same commands work on a
robot's CSV logs (the format: ``drake_clamp.learning.interaction_log``).  The logs are the
stiffness-based interaction (Algorithm 3) in 0.5 N steps, as chapter 5 measures; about a
minute on 2 cores with the defaults.
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
import tempfile
from pathlib import Path

from drake_clamp.cli import main


def drake_clamp(*argv) -> int:
    print("$ drake-clamp " + " ".join(shlex.quote(str(a)) for a in argv), flush=True)
    status = main([str(a) for a in argv])
    if status not in (0, 1):
        sys.exit(f"drake-clamp {argv[0]} exited with status {status}")
    return status


def round_trip(out: Path, locations: list[float], at: float, speed: float, target: float) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    logs = []
    for x in locations:
        config = out / f"learn_{1e3 * x:.0f}.yaml"
        config.write_text(f"station:\n  tool_location_m: {x}\nstiffness:\n"
                          f"  target_normal_force_N: {target}\n  normal_force_increment_N: 0.5\n")
        folder = out / f"learn_{1e3 * x:.0f}"
        if drake_clamp("learn", "--out", folder, "--algorithm", "stiffness",
                       "--config", config) != 0:
            sys.exit(f"the interaction at {x} m failed; see {folder}")
        logs += ["--log", folder / "interaction_log.csv"]
    drake_clamp("fit", *logs, "--out", out / "map.json", "--json", out / "fit.json")
    drake_clamp("next-location", *logs, "--candidates", "0.315:0.415:0.010",
                "--target", target, "--json", out / "next_location.json")
    drake_clamp("next-location", *logs, "--range", "0.315,0.415", "--target", target,
                "--json", out / "next_location_range.json")
    drake_clamp("trajectory", "--map", out / "map.json", "--location", at, "--speed", speed,
                "--target", target, "--out", out / "trajectory.json",
                "--json", out / "trajectory_summary.json")
    status = drake_clamp("replay", "--trajectory", out / "trajectory.json",
                         "--json", out / "replay.json")
    results = {name: json.loads((out / f"{name}.json").read_text())
               for name in ("fit", "next_location", "next_location_range",
                            "trajectory_summary", "replay")}
    results["replay_status"] = status
    return results


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, help="folder for the logs, map and trajectory "
                        "(default: a temporary folder)")
    parser.add_argument("--target", type=float, default=10.0, help="normal force, N")
    parser.add_argument("--locations", default="0.335,0.375,0.415",
                        help="where the logs are recorded, m")
    parser.add_argument("--at", type=float, default=0.355, help="trajectory location, m")
    parser.add_argument("--speed", type=float, default=8.0, help="trajectory speed factor")
    args = parser.parse_args()
    out = args.out or Path(tempfile.mkdtemp(prefix="hardware_round_trip_"))
    r = round_trip(out, [float(v) for v in args.locations.split(",")], args.at, args.speed,
                   args.target)
    nl, tr, rp = r["next_location"], r["trajectory_summary"], r["replay"]
    print(f"\nmap over {r['fit']['locations_m']} m; next location "
          f"{nl['next_location_m']} m (sigma_bar {nl['sigma_bar_rad']:.4f} rad, epsilon met: "
          f"{nl['epsilon_met']}); continuous range: {r['next_location_range']['next_location_m']:.4f} m")
    print(f"trajectory at {args.at} m, {args.speed:g}x: {tr['points']} points over "
          f"{tr['duration_s']:.2f} s, max predicted std {tr['max_predicted_std_rad']:.4f} rad")
    print(f"replay: max |F_x| {rp['max_abs_shear_N']:.2f} N, max |T_y| "
          f"{rp['max_abs_torque_Nm']:.3f} N m, F_z {100 * rp['final_normal_force_fraction']:.0f}% "
          f"-> {'acceptable' if rp['acceptable'] else 'unacceptable'}; files in {out}")
