"""The status and F/T streams' inter-arrival times on this machine, as a run on the arm sees
them: ``drake-clamp sim-driver`` and ``drake-clamp learn --robot lcm`` (the heuristic to
``--target`` N) on one LCM bus, with a listener in a third process that stamps every message
of ``KINOVA_JACO_STATUS`` and ``FT_SENSOR`` by the monotonic clock, and ``--busy N``
processes spinning beside them (``python -c 'while True: pass'``).  It prints, per stream,
the distribution of the gaps between messages (median, p99, p99.9, max, how many over
15, 25, 50 and 100 ms) and the client's own ``late_messages`` and ``longest_gap_s``.

Run: ``python examples/stream_timing.py [--busy 2] [--target 6] [--port 7790] [--set F=V]``
(about a minute: the heuristic to 6 N is 46 s of the wall clock).  docs/hardware.md has
its figures.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from pydrake.lcm import DrakeLcm

from drake_clamp.scenario import RobotConfig

OVER_MS = (15, 25, 50, 100)


def distribution(arrivals_s) -> dict:
    """The gaps between successive arrivals (ms): count, median, p99, p99.9, max, and how
    many exceed each of ``OVER_MS``."""
    gaps = 1e3 * np.diff(np.asarray(arrivals_s))
    out = {"messages": len(arrivals_s), "median_ms": float(np.median(gaps)),
           "p99_ms": float(np.percentile(gaps, 99)), "p99.9_ms": float(np.percentile(gaps, 99.9)),
           "max_ms": float(gaps.max())}
    out.update({f"over_{ms}_ms": int(np.sum(gaps > ms)) for ms in OVER_MS})
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--busy", type=int, default=0, help="busy processes beside them")
    parser.add_argument("--target", type=float, default=6.0, help="the heuristic's F_z goal, N")
    parser.add_argument("--port", type=int, default=7790)
    parser.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE",
                        help="a scenario field for the driver and the client, e.g. "
                        "robot.stream_timeout_s=10 to see the whole distribution")
    args = parser.parse_args()
    url = f"udpm://239.255.76.67:{args.port}?ttl=0"
    robot = RobotConfig()
    settings = ["--no-variation", "--set", f"heuristic.target_normal_force_N={args.target:g}",
                *(part for field in args.set for part in ("--set", field))]
    busy = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(args.busy)]
    driver = subprocess.Popen([sys.executable, "-m", "drake_clamp.cli", "sim-driver", "--lcm-url",
                               url, "--duration", "600", *settings],
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        for line in driver.stdout:
            if "waiting for the first command" in line:
                break
        lcm = DrakeLcm(url)
        arrivals = {robot.status_channel: [], robot.ft_channel: []}
        for channel, times in arrivals.items():
            lcm.Subscribe(channel, lambda data, times=times: times.append(time.monotonic()))
        with tempfile.TemporaryDirectory() as folder:
            summary_path = Path(folder) / "learn.json"
            client = subprocess.Popen(
                [sys.executable, "-m", "drake_clamp.cli", "learn", "--robot", "lcm", "--lcm-url",
                 url, *settings, "--out", str(Path(folder) / "out"), "--json", str(summary_path)],
                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
            while client.poll() is None:
                lcm.HandleSubscriptions(5)
            err = client.stderr.read()
            summary = json.loads(summary_path.read_text()) if summary_path.exists() else {}
    finally:
        driver.kill()
        driver.wait()
        for p in busy:
            p.kill()
            p.wait()
    print(f"busy processes: {args.busy}; learn --robot lcm exit {client.returncode}"
          f"{': ' + err.strip().splitlines()[-1] if err.strip() else ''}")
    for channel, times in arrivals.items():
        d = distribution(times)
        print(f"{channel}: {d['messages']} messages over {times[-1] - times[0]:.1f} s; gaps median "
              f"{d['median_ms']:.1f} ms, p99 {d['p99_ms']:.1f}, p99.9 {d['p99.9_ms']:.1f}, max "
              f"{d['max_ms']:.1f}; over " + ", ".join(
                  f"{ms} ms: {d[f'over_{ms}_ms']}" for ms in OVER_MS))
    keys = ("succeeded", "iterations", "duration_s", "late_messages", "longest_gap_s",
            "stopped_on_stream_loss")
    print("client: " + ", ".join(f"{k} {summary.get(k)}" for k in keys))


if __name__ == "__main__":
    main()
