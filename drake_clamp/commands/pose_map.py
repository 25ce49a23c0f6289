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
    from drake_clamp.experiments.chapter5 import PoseMapCampaign

CHECKS_REACH = True  # every chapter-5 location on the beam and within reach
GROUND_TRUTH_NAME = "ground_truth.npz"  # the ground truth's cache in the report folder


def ground_truth_name(world: int, tolerances: str) -> str:
    """The ground truth's cache file of one world: ``ground_truth.npz`` for the
    zero-tolerance world (as before), ``ground_truth_world<seed>.npz`` for a drawn one."""
    return GROUND_TRUTH_NAME if tolerances == "none" else f"ground_truth_world{world}.npz"


def pose_map(scenario: Scenario, out: Path, backend: Backend = LOCAL) -> PoseMapCampaign:
    """Chapter 5 over worlds into ``out``: the zero-tolerance world and one drawn world per
    ``pose_map.world_seeds`` (``chapter5.world_scenarios``), each world's ground truth
    (cached; every uncached location of every world measured together on ``backend``), both
    strategies and every prior's learning in each world (one world a task on ``backend``),
    ``true_error_against_J.png`` (every prior and strategy, the mean over worlds),
    the zero-tolerance world's ``sigma_bar.png`` (Fig. 5.4), J-measurement maps
    (``pose_map_<strategy>_J<J>.joblib``) and replay plots at the unmeasured location, and
    ``pose_map_summary.json`` (``PoseMapCampaign``), whose ``wall_time_s`` is the ground
    truths' (read from the caches or measured) and the studies' together, and ``backend``
    where they ran."""
    from drake_clamp.experiments.chapter5 import ground_truths, pose_map_campaign, world_scenarios
    from drake_clamp.report.plots import plot_replays, plot_sigma_bar, plot_true_error_against_J
    from drake_clamp.station.station import check_reach

    check_reach(scenario)  # every location reachable and on the beam, before any simulation
    out = prepare_report_dir(out)
    start = time.perf_counter()
    worlds = world_scenarios(scenario)
    truths = ground_truths(worlds, [out / ground_truth_name(w.station.world.seed,
                                                            w.station.world.tolerances)
                                    for w in worlds], backend, say)
    campaign, studies = pose_map_campaign(scenario, truths, backend, say)
    campaign = replace(campaign, wall_time_s=time.perf_counter() - start,
                       backend=backend.description)
    c = scenario.pose_map
    plot_true_error_against_J(campaign, out / "true_error_against_J.png", c.epsilon_rad)
    study, summary = studies[0], campaign.zero_world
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
    write_json(out / "pose_map_summary.json", campaign)
    return campaign
