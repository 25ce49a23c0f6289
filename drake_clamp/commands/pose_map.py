"""``drake-clamp pose-map``: chapter 5, the GP pose map by active and linear positioning and
its replays where nothing was measured.  Its preflight: the common one and the reach of
chapter 5's locations (``CHECKS_REACH``)."""

from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

from drake_clamp.experiments.campaign import LOCAL, Backend
from drake_clamp.report.output import prepare_report_dir, say, write_json
from drake_clamp.scenario import Scenario

if TYPE_CHECKING:
    from drake_clamp.experiments.chapter5 import PoseMapSummary

CHECKS_REACH = True  # every chapter-5 location on the beam and within reach
GROUND_TRUTH_NAME = "ground_truth.npz"  # the ground truth's cache in the report folder


def pose_map(scenario: Scenario, out: Path, backend: Backend = LOCAL) -> PoseMapSummary:
    """Chapter 5 into ``out``: the ground truth (cached; measured on ``backend``), both
    strategies, ``sigma_bar.png`` (Fig. 5.4), the J-measurement maps
    (``pose_map_<strategy>_J<J>.joblib``), their replays at the unmeasured location and
    ``pose_map_summary.json``, whose ``wall_time_s`` is the ground truth's (read from the
    cache or measured) and the study's together, and ``backend`` where the ground truth ran."""
    from drake_clamp.experiments.chapter5 import cached_ground_truth, pose_map_study
    from drake_clamp.report.plots import plot_replays, plot_sigma_bar
    from drake_clamp.station.station import check_reach

    check_reach(scenario)  # every location reachable and on the beam, before any simulation
    out = prepare_report_dir(out)
    start = time.perf_counter()
    truth = cached_ground_truth(scenario, out / GROUND_TRUTH_NAME, backend, say)
    study = pose_map_study(scenario, truth, say)
    summary = replace(study.summary, wall_time_s=time.perf_counter() - start,
                      backend=backend.description)
    c = scenario.pose_map
    plot_sigma_bar(study.runs, c.epsilon_rad, out / "sigma_bar.png")
    for strategy, gp in study.replay_maps.items():
        J = summary.strategies[strategy].replay_map_measurements
        gp.save(out / f"pose_map_{strategy}_J{J}.joblib")
        for start_pose, replays in study.replays[strategy].items():
            suffix = "" if start_pose == scenario.replay.start_pose else f"_{start_pose}"
            plot_replays(replays, out / f"replay_{strategy}{suffix}.png",
                         scenario.stiffness.target_normal_force_N,
                         scenario.replay.final_force_tolerance, c.shear_limit_N, c.torque_limit_Nm,
                         f"{strategy} map (J = {J}) replayed at X_w = "
                         f"{1e3 * c.replay_location_m:.0f} mm, {start_pose} start pose")
    write_json(out / "pose_map_summary.json", summary)
    return summary
