"""The GP's three prior means side by side (``pose_map.prior_mean``: zero, kinematic,
loaded), as chapter 5 learns (``pose_map_study``'s learning, without its replays): both
strategies on one ground truth, the true max error against J on the noise-free truth, the
2-sigma coverage, where Algorithm 4 stops; and the prior means alone against the truth.

    python examples/prior_mean_study.py                       # ground truth cached in /tmp
    python examples/prior_mean_study.py --truth out/ground_truth.npz --json /tmp/p.json

The ground truth is ``drake_clamp.experiments.chapter5.cached_ground_truth`` (measured once, about a
minute on two cores; reused while its key matches).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from drake_clamp.experiments.chapter5 import (cached_ground_truth, force_levels_N, gp_fit_options,
                                              true_pose)
from drake_clamp.learning.active import learn_pose_map
from drake_clamp.learning.gp_pose_map import station_signature
from drake_clamp.report.output import say
from drake_clamp.scenario import PRIOR_MEANS, Scenario, with_overrides


def study(scenario: Scenario, truth: dict) -> dict:
    results = {}
    for kind in PRIOR_MEANS:
        s = with_overrides(scenario, {"pose_map.prior_mean": kind})
        c = s.pose_map
        options = gp_fit_options(s, truth["locations"],
                                 truth["evaluation_locations"] + [c.replay_location_m])
        mean = options["prior_mean"]
        prior_error = None
        if mean is not None:
            errors = []
            for x in truth["evaluation_locations"]:
                F, theta = truth["samples"][x]
                m = mean.at(F, x) if getattr(mean, "uses_force", False) else mean(x)
                errors.append(np.abs(m - theta).max())
            prior_error = float(max(errors))
        results[kind] = {"prior_alone_max_error_rad": prior_error}
        for strategy in ("active", "linear"):
            run = learn_pose_map(lambda x: truth["samples"][x], truth["locations"],
                                 force_levels_N(s), strategy, c.epsilon_rad, c.max_measurements,
                                 truth=lambda x, f: true_pose(truth, x, f),
                                 station=station_signature(s.station),
                                 evaluation_m=truth["evaluation_locations"],
                                 stopping_std=c.stopping_std, **options)
            results[kind][strategy] = {
                "sequence_mm": [round(1e3 * x) for x in run.sequence_m],
                "sigma_bar_rad": run.sigma_bar_rad,
                "true_max_error_rad": run.true_max_error_rad,
                "coverage_2sigma": run.coverage_2sigma,
                "coverage_2sigma_predictive": run.coverage_2sigma_predictive,
                "measurements_to_epsilon": run.measurements_to_epsilon}
    return results


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--truth", type=Path, default=Path("/tmp/drake_clamp_ground_truth.npz"))
    parser.add_argument("--json", type=Path)
    args = parser.parse_args(argv)
    scenario = Scenario()
    results = study(scenario, cached_ground_truth(scenario, args.truth, progress=say))
    for kind, r in results.items():
        alone = r["prior_alone_max_error_rad"]
        print(f"{kind}: prior alone {'-' if alone is None else f'{alone:.4f}'} rad")
        for strategy in ("active", "linear"):
            s = r[strategy]
            print(f"  {strategy}: stops at J = {s['measurements_to_epsilon']}; true max error "
                  f"by J {[round(e, 4) for e in s['true_max_error_rad']]}; coverage "
                  f"(predictive) {[round(v, 2) for v in s['coverage_2sigma_predictive']]}")
    if args.json:
        args.json.write_text(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
