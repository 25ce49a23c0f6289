"""``drake-clamp panel-map``: the thesis's chapter-5 pipeline over the panel's two
dimensions on the spatial station (issue 31 item 2; docs/panel_map.md): every candidate of
``panel_map``'s grid measured by the slow six-joint clamp and its noise-free truth, the GP
pose map over (F_z, x, y) about the nominal plate's prior mean, and Algorithm 4 against a
raster and random locations, for each of ``panel_map.noise_seeds``.  Its preflight: the
common one (the spatial station only)."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from drake_clamp.report.output import prepare_report_dir, say, write_json
from drake_clamp.scenario import Scenario

STATION_KINDS = ("spatial",)  # the kinds of station it runs on (the preflight checks)


def _spread(values) -> dict:
    """Mean and [min, max] of the defined values (None where none is)."""
    defined = [v for v in values if v is not None]
    if not defined:
        return {"mean": None, "spread": None, "values": list(values)}
    return {"mean": float(np.mean(defined)), "spread": [float(min(defined)), float(max(defined))],
            "values": list(values)}


def panel_map(scenario: Scenario, out: Path) -> dict:
    """The study into ``out``: ``measurements_seed<K>.npz`` (the cache of each noise seed's
    measurements and truths) and ``panel_map.json`` (the returned summary: the first seed's
    study at the top level, every seed's under ``by_seed`` and the mean and spread over
    seeds)."""
    from drake_clamp.experiments.panel_map import (candidates_m, cached_measurements,
                                                   nominal_sensitivity, replays, study)

    start = time.perf_counter()
    out = prepare_report_dir(out)
    c = scenario.panel_map
    deadband = float(np.max(scenario.station.arm.min_joint_move_rad))
    say(f"panel map: {len(candidates_m(scenario))} candidates, noise seeds {c.noise_seeds}, "
        f"the arm's deadband {deadband:g} rad"
        + (" (off)" if deadband == 0 else " (on)"))
    sensitivity = nominal_sensitivity(scenario)
    studies, truth = [], None
    for seed in c.noise_seeds:
        say(f"noise seed {seed}: measuring (cached in {out}/measurements_seed{seed}.npz) ...")
        data = cached_measurements(scenario, seed, out / f"measurements_seed{seed}.npz", say,
                                   truth)
        truth = data
        studies.append({"noise_seed": seed, **study(scenario, data, sensitivity, say)})
    gp, measured = studies[0].pop("active_map_at_stop")
    for other in studies[1:]:
        other.pop("active_map_at_stop")
    replay_locations = [[x, y] for x, y in zip(c.replay_x_m, c.replay_y_m)]
    if c.replay_speeds and replay_locations:
        say(f"replays from active learning's map of J = {len(measured)} (noise seed "
            f"{c.noise_seeds[0]}) at {len(replay_locations)} locations never measured ...")
        studies[0]["replays"] = replays(scenario, gp, replay_locations, c.replay_speeds,
                                        measured, say)
        studies[0]["replay_map_measured_m"] = measured
    summary = {**studies[0], "noise_seeds": list(c.noise_seeds),
               "min_joint_move_rad": deadband,
               "worlds": "none: the spatial station draws no world yet (the scenario refuses "
                         "station.world.tolerances), so the study is repeated over sensor-"
                         "noise seeds",
               "over_seeds": {
                   **{f"{s}_measurements_to_epsilon": _spread(
                       [r[s]["measurements_to_epsilon"] for r in studies])
                      for s in ("active", "raster", "random")},
                   "saving_vs_raster": _spread([r["saving_vs_raster"] for r in studies]),
                   **{f"{p}_saving_vs_raster": _spread(
                       [r["by_prior"][p]["saving_vs_raster"] for r in studies])
                      for p in ("kinematic", "zero") if "by_prior" in studies[0]},
                   **{f"{p}_saving_vs_raster_true": _spread(
                       [(r if p == "plate" else r["by_prior"][p])["saving_vs_raster_true"]
                        for r in studies])
                      for p in ("plate", "kinematic", "zero")
                      if p == "plate" or "by_prior" in studies[0]}},
               "wall_time_s": time.perf_counter() - start}
    if len(studies) > 1:
        summary["by_seed"] = studies
    write_json(out / "panel_map.json", summary)
    for s in ("active", "raster", "random"):
        r = studies[0][s]
        say(f"{s}: epsilon {c.epsilon_rad:g} rad at J = {r['measurements_to_epsilon']}; "
            f"locations {', '.join(f'({1e3 * x:.0f}, {1e3 * y:.0f})' for x, y in r['measured_m'][:4])}"
            " ...")
    for row in summary.get("replays", []):
        say(f"replay at ({1e3 * row['location_m'][0]:.0f}, {1e3 * row['location_m'][1]:.0f}) "
            f"mm: fastest acceptable {row['tracked']['fastest_acceptable_speed']}x tracked, "
            f"{row['feedforward']['fastest_acceptable_speed']}x feed-forward")
    saving = summary["over_seeds"]["saving_vs_raster"]
    say(f"saving against the raster: {saving['values']} % (goal: at least 50%)")
    say(f"wrote {out / 'panel_map.json'} in {summary['wall_time_s']:.0f} s")
    return summary
