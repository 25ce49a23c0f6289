"""``drake-clamp drill``: clamp, then drill through the panel on the spatial station, with and
without force feedback, at ``drill.locations_*``.  Its preflight: the common one
(``commands.preflight``)."""

from __future__ import annotations

import time
from pathlib import Path

from drake_clamp.report.output import offline_meshcat, prepare_report_dir, say, write_json, write_meshcat_html
from drake_clamp.scenario import Scenario


# What ``drill`` sets on the scenario's station, and why (said on the console and in the JSON).
DRILL_STATION = {"kind": "spatial", "spatial.workpiece": "panel",
                 "arm.min_joint_move_rad": 0.0}
DRILL_STATION_WHY = ("the spatial station's panel; the joint deadband off: with Kinova's "
                     "0.005 rad one joint's smallest move puts ~24 N of shear on the panel "
                     "(docs/spatial.md)")


def drill(scenario: Scenario, out: Path, meshcat=None) -> dict:
    """Clamp, then drill, at each of ``drill.locations_*`` with each method
    (``experiments.drill_through.METHODS``) into ``out``: ``drill.json``, ``drill.md`` (the
    table), ``drill_<k>.png`` per location and ``drill.html`` (the Meshcat replay of the
    first location's admittance run; into ``meshcat`` instead when one is given, a live
    session or the command line's ``--html``).  The station is
    the scenario's with ``DRILL_STATION`` set.  JSON: per location (``locations``) the
    ``clamp`` (the spatial clamp's summary), ``methods`` (each: ``breakthrough`` with
    ``peak_abs_shear_N`` [F_x, F_y], ``peak_abs_torque_Nm`` [T_x, T_y],
    ``normal_force_dip_N``, ...; ``succeeded``, ``failure_reason``) and ``succeeded``; the
    ``drill``'s figures; ``succeeded`` (every run)."""
    from drake_clamp.experiments.drill_through import METHODS, run_drill_through
    from drake_clamp.methods import drill_method
    from drake_clamp.report.markdown import drill_table
    from drake_clamp.report.plots import plot_drill
    from drake_clamp.scenario import with_overrides
    from drake_clamp.systems.spatial_stiffness import SpatialStiffnessConfig

    out = prepare_report_dir(out)
    c = scenario.drill
    bounds = SpatialStiffnessConfig()
    station = with_overrides(scenario.station, DRILL_STATION)
    say(f"clamp, then drill: the station with {DRILL_STATION} ({DRILL_STATION_WHY})")
    start = time.perf_counter()
    recorder = meshcat or offline_meshcat()
    locations = []
    for k, (x, y) in enumerate(zip(c.locations_x_m, c.locations_y_m)):
        here = with_overrides(station, {"spatial.location_x_m": x, "spatial.location_y_m": y})
        runs = {}
        for method in METHODS:
            say(f"  ({1e3 * x:.0f}, {1e3 * y:.0f}) mm, {method} ...")
            runs[method] = run_drill_through(
                here, c, method, meshcat=recorder if (k == 0 and drill_method(method).feedback)
                else None, safety=scenario.safety)
            summary = runs[method].summary
            if not summary["succeeded"]:
                say(f"    failed: {summary['failure_reason']}")
        first = runs[METHODS[0]].summary
        locations.append({
            "location_m": [x, y], "clamp": first["clamp"],
            "methods": {m: {key: r.summary[key] for key in ("breakthrough", "succeeded",
                                                            "failure_reason", "safety_stop")
                            if key in r.summary} for m, r in runs.items()},
            "succeeded": all(r.summary["succeeded"] for r in runs.values())})
        plot_drill(runs, out / f"drill_{k}.png",
                   f"Clamp, then drill at ({1e3 * x:.0f}, {1e3 * y:.0f}) mm: "
                   f"{first['drill']['diameter_mm']:g} mm drill, "
                   f"{first['drill']['feed_mm_per_rev']:.3f} mm/rev",
                   c.target_normal_force_N, bounds.shear_threshold_N,
                   bounds.torque_threshold_Nm)
    summary = {"locations": locations, "drill": locations and first["drill"],
               "station_overrides": DRILL_STATION, "station_overrides_why": DRILL_STATION_WHY,
               "succeeded": all(loc["succeeded"] for loc in locations),
               "wall_time_s": time.perf_counter() - start}
    write_json(out / "drill.json", summary)
    (out / "drill.md").write_text(drill_table(summary))
    say(drill_table(summary))
    if meshcat is None:
        write_meshcat_html(recorder, out / "drill.html")
    return summary
