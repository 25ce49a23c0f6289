"""``drake-clamp panel-map``: the thesis's chapter-5 pipeline over the panel's two
dimensions on the spatial station (issue 31 item 2; docs/panel_map.md): every candidate of
``panel_map``'s grid measured by the slow six-joint clamp and its noise-free truth, the GP
pose map over (F_z, x, y) about the nominal plate's prior mean, and Algorithm 4 against a
raster and random locations, on the scenario's world and each of ``panel_map.world_seeds``, for
each of ``panel_map.noise_seeds``.  Its preflight: the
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


def world_scenarios(scenario: Scenario) -> list[tuple[str, Scenario]]:
    """(tag, scenario) of every world the study runs on: the scenario's own (tag ``nominal``
    for the zero-tolerance world, else ``world<seed>``), then one per ``panel_map.world_seeds``
    (published tolerances)."""
    from drake_clamp.scenario import with_overrides

    def tag(s: Scenario) -> str:
        w = s.station.world
        return "nominal" if w.tolerances == "none" else f"world{w.seed}"

    drawn = [with_overrides(scenario, {"station.world.tolerances": "published",
                                       "station.world.seed": int(k)},
                            where="the panel map's drawn world, with")
             for k in scenario.panel_map.world_seeds]
    return [(tag(s), s) for s in [scenario, *drawn]]


def panel_map(scenario: Scenario, out: Path) -> dict:
    """The study into ``out``: ``measurements_<world>_seed<K>.npz`` (the cache of each world's
    and noise seed's measurements and truths) and ``panel_map.json`` (the returned summary:
    the first world's first seed's study at the top level, every study under ``by_study``
    (with its ``world`` and ``noise_seed``) and the mean and spread over them under
    ``over_studies``)."""
    from drake_clamp.experiments.panel_map import (candidates_m, cached_measurements,
                                                   nominal_sensitivity, replays, study)
    from drake_clamp.report.plots import plot_panel_map
    from drake_clamp.scenario.world import world_summary

    start = time.perf_counter()
    out = prepare_report_dir(out)
    c = scenario.panel_map
    deadband = float(np.max(scenario.station.arm.min_joint_move_rad))
    worlds = world_scenarios(scenario)
    say(f"panel map: {len(candidates_m(scenario))} candidates, worlds "
        f"{[tag for tag, _ in worlds]}, noise seeds {c.noise_seeds}, the arm's deadband "
        f"{deadband:g} rad" + (" (off)" if deadband == 0 else " (on)"))
    sensitivity = nominal_sensitivity(scenario)  # the nominal model's: the same on every world
    studies = []
    for tag, world in worlds:
        truth = None
        for seed in c.noise_seeds:
            path = out / f"measurements_{tag}_seed{seed}.npz"
            say(f"{tag}, noise seed {seed}: measuring (cached in {path}) ...")
            data = cached_measurements(world, seed, path, say, truth)
            truth = data
            studies.append({"world": world_summary(world.station), "noise_seed": seed,
                            **study(world, data, sensitivity, say)})
    gp, measured = studies[0].pop("active_map_at_stop")
    for other in studies[1:]:
        other.pop("active_map_at_stop")
    replay_locations = [[x, y] for x, y in zip(c.replay_x_m, c.replay_y_m)]
    if c.replay_speeds and replay_locations:
        say(f"replays from active learning's map of J = {len(measured)} ({worlds[0][0]}, noise "
            f"seed {c.noise_seeds[0]}) at {len(replay_locations)} locations never measured ...")
        studies[0]["replays"] = replays(worlds[0][1], gp, replay_locations, c.replay_speeds,
                                        measured, say)
        studies[0]["replay_map_measured_m"] = measured
    summary = {**studies[0], "noise_seeds": list(c.noise_seeds),
               "worlds": [tag for tag, _ in worlds],
               "min_joint_move_rad": deadband,
               "over_studies": {
                   "studies": [{"world": tag, "noise_seed": seed} for tag, _ in worlds
                               for seed in c.noise_seeds],
                   "prior_only_max_error_rad": _spread(
                       [float(np.max(r["prior_only_max_error_rad"])) for r in studies]),
                   **{f"{s}_measurements_to_epsilon": _spread(
                       [r[s]["measurements_to_epsilon"] for r in studies])
                      for s in ("active", "raster", "random")},
                   **{f"{s}_measurements_to_true_epsilon": _spread(
                       [r[s]["measurements_to_true_epsilon"] for r in studies])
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
        summary["by_study"] = studies
    write_json(out / "panel_map.json", summary)
    say(f"wrote {plot_panel_map(studies, c.epsilon_rad, out / 'panel_map_error.png')}")
    for s in ("active", "raster", "random"):
        r = studies[0][s]
        say(f"{s}: epsilon {c.epsilon_rad:g} rad at J = {r['measurements_to_epsilon']}; "
            f"locations {', '.join(f'({1e3 * x:.0f}, {1e3 * y:.0f})' for x, y in r['measured_m'][:4])}"
            " ...")
    for row in summary.get("replays", []):
        say(f"replay at ({1e3 * row['location_m'][0]:.0f}, {1e3 * row['location_m'][1]:.0f}) "
            f"mm: fastest acceptable {row['tracked']['fastest_acceptable_speed']}x tracked, "
            f"{row['feedforward']['fastest_acceptable_speed']}x feed-forward")
    saving = summary["over_studies"]["saving_vs_raster"]
    say(f"saving against the raster: {saving['values']} % (goal: at least 50%)")
    say(f"wrote {out / 'panel_map.json'} in {summary['wall_time_s']:.0f} s")
    return summary
