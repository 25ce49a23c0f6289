"""``drake-clamp bench``: real-time factors of the bare plant, the station and the closed
loop, planar and spatial side by side.  Its preflight: the common one and ``--repeats``
(``commands.preflight``)."""

from __future__ import annotations

from drake_clamp.report.output import say
from drake_clamp.scenario import Scenario


STATION_KINDS = ("planar", "spatial")  # the kinds of station it runs on (the preflight checks)


def bench(scenario: Scenario, repeats: int):
    """Real-time factors of the bare plant, the station and the closed loop, side by side,
    and the closed loop's cost breakdown (``experiments.bench.BenchSummary``), on the planar
    station and, in the same run, on the spatial one."""
    from drake_clamp.experiments.bench import COST_UNIT, RUNS, WITHOUT_SAFETY_STOP, benchmark

    say(f"benchmarking: bare plant, station and closed loop, planar and spatial, {repeats} "
        f"runs each ...")
    say(f"bench: {WITHOUT_SAFETY_STOP}")
    summary = benchmark(scenario, repeats=repeats)
    spatial = summary.spatial
    say(f"{'real-time factor':30s} {'planar':>7s} {'spatial':>8s}  cost ratio spatial/planar "
        f"(spatial: {spatial.workpiece})")
    rows = (("bare plant (C++ only)", "realtime_factor_bare_plant"),
            ("station (scripted push)", "realtime_factor_station"),
            ("Python controller in loop", "realtime_factor_closed_loop"))
    for (label, field), run in zip(rows, RUNS):
        say(f"  {label:28s} {getattr(summary, field):7.1f} {getattr(spatial, field):8.1f}  "
            f"{summary.spatial_to_planar_cost_ratio[run]:5.2f}")
    say(f"closed-loop cost ratio to the bare plant: {summary.closed_loop_cost_ratio:.2f} planar, "
        f"{spatial.closed_loop_cost_ratio:.2f} spatial; the spatial closed loop at "
        f"{spatial.realtime_factor_closed_loop:.1f}x real time ({spatial.time_step_s * 1e3:g} ms "
        f"step)")
    load = summary.load_average
    say(f"{summary.machine}; one-minute load average {load['before']:.2f} before, "
        f"{load['after']:.2f} after")
    say(f"where the closed loop's time goes ({COST_UNIT}, and the share of the total):")
    say(f"  {'':24s} {'planar':>7s} {'share':>7s} {'spatial':>7s} {'share':>7s}")
    planar_share, spatial_share = (station.cost_breakdown.fractions()
                                  for station in (summary, spatial))
    for (name, value), (_, spatial_value) in zip(summary.cost_breakdown.parts(),
                                                 spatial.cost_breakdown.parts()):
        shares = ("", "") if name == "total" else (f"{planar_share[name]:5.0%}",
                                                   f"{spatial_share[name]:5.0%}")
        say(f"  {name:24s} {value:7.1f} {shares[0]:>7s} {spatial_value:7.1f} {shares[1]:>7s}")
    return summary
