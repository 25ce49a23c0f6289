"""The speed benchmark's report: its keys, its cost breakdown and the timing hook."""

import math

import numpy as np
import pytest

from drake_clamp.experiments.bench import RUNS, TIMED_CALLBACKS, benchmark, timed_updates
from drake_clamp.scenario import Scenario
from drake_clamp.station.devices import ArmInterface


def test_benchmark_reports_the_keys_other_tools_read_and_a_breakdown_that_adds_up():
    """A short benchmark (one run of each, 1.5 s): ``drake-clamp bench --json``'s keys
    (test_typed_results' skeleton of today's JSON) and its figures' relations."""
    from test_typed_results import as_json, skeleton, stored

    summary = benchmark(Scenario(), duration_s=1.5, repeats=1)
    assert skeleton(as_json(summary)) == stored("bench")
    # The cost ratios are the real-time factors' ratios (a speed is never asserted here).
    assert summary.closed_loop_cost_ratio == pytest.approx(
        summary.realtime_factor_bare_plant / summary.realtime_factor_closed_loop)
    assert summary.station_cost_ratio == pytest.approx(
        summary.realtime_factor_bare_plant / summary.realtime_factor_station)
    cost = summary.cost_breakdown
    assert list(cost.python_ms) == list(TIMED_CALLBACKS)
    assert sum(value for name, value in cost.parts() if name != "total") == pytest.approx(
        cost.total_ms)
    assert cost.plant_ms > 0 and all(ms > 0 for ms in cost.python_ms.values())
    assert summary.closed_loop_final_normal_force_N > 1.0  # the controller pushed
    # The spatial station's figures, measured in the same run, under the planar names.
    spatial = summary.spatial
    figures = ("realtime_factor_bare_plant", "realtime_factor_station",
               "realtime_factor_closed_loop", "closed_loop_cost_ratio", "station_cost_ratio")
    for name in figures:
        value = getattr(spatial, name)
        assert math.isfinite(value) and value > 0, name
    assert spatial.closed_loop_cost_ratio == pytest.approx(
        spatial.realtime_factor_bare_plant / spatial.realtime_factor_closed_loop)
    spatial_cost = spatial.cost_breakdown
    assert list(spatial_cost.python_ms) == list(TIMED_CALLBACKS)
    assert all(math.isfinite(ms) and ms > 0 for name, ms in spatial_cost.parts()
               if name != "simulator_and_loggers")
    assert spatial.workpiece == "panel" and spatial.joints == 6
    assert spatial.closed_loop_final_normal_force_N > 1.0  # six joints pushed too
    ratios = summary.spatial_to_planar_cost_ratio
    assert list(ratios) == list(RUNS)
    assert ratios["closed_loop"] == pytest.approx(
        summary.realtime_factor_closed_loop / spatial.realtime_factor_closed_loop)
    assert all(math.isfinite(r) and r > 0 for r in ratios.values())
    # The JSON: every planar key as before, the spatial section beside them.
    data = summary.as_dict()
    assert set(figures) | {"cost_breakdown"} <= set(data["spatial"])
    assert data["spatial"]["cost_breakdown"]["unit"] == data["cost_breakdown"]["unit"]
    assert np.isfinite(data["spatial_to_planar_cost_ratio"]["station"])
    # Issue 30's names for the closed loop's figures, in both sections.
    for section, station in ((data, summary), (data["spatial"], spatial)):
        assert section["closed_loop_to_bare_cost_ratio"] == station.closed_loop_cost_ratio
        assert section["closed_loop_rtf"] == station.realtime_factor_closed_loop
        # Each part's share of the closed loop's cost: the parts, over the total.
        share = section["cost_breakdown"]["fraction"]
        assert list(share) == [name for name, _ in station.cost_breakdown.parts()][1:]
        assert sum(share.values()) == pytest.approx(1.0)
        assert share["plant"] == pytest.approx(
            section["cost_breakdown"]["plant"] / section["cost_breakdown"]["total"])
    assert set(data["load_average"]) == {"before", "after"}
    assert all(load >= 0 for load in data["load_average"].values())


def test_timed_updates_restores_the_methods_it_patches():
    original = ArmInterface._update
    with timed_updates({"arm_interface": (ArmInterface, ("_update",))}) as totals:
        assert ArmInterface._update is not original
        assert totals == {"arm_interface": 0.0}
    assert ArmInterface._update is original
