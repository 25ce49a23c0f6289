"""The README's latency table: the fastest acceptable replay at the learned location (LOESS,
chapter 3) and at 355 mm (GP, chapter 5) for command latencies of 0, 10, 20 and 50 ms.

    python examples/latency_sensitivity.py [--jobs 2] [--json latency.json]

About 10 minutes on 2 cores."""

import argparse
import json

from drake_clamp.experiments.sensitivity import latency_sensitivity
from drake_clamp.report.markdown import sensitivity_markdown
from drake_clamp.scenario import Scenario

parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
parser.add_argument("--jobs", type=int, default=2)
parser.add_argument("--json", help="write the whole result here")
args = parser.parse_args()
summary = latency_sensitivity(Scenario(), jobs=args.jobs)
print(sensitivity_markdown(summary))
if args.json:
    with open(args.json, "w") as f:
        json.dump(summary, f, indent=2)
