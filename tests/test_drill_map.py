"""Clamp, then drill, from the map (issue 31 item 3; docs/spatial.md, "From the map"): the
velocity-to-position integrator, the map clamp's judgement, the cycle comparison, the
scenario's refusal of a hole that was measured, the map's clamp under the foot from the
nominal model's map, and one slow ``drake-clamp drill --set drill.clamp=map``."""

import json
from dataclasses import replace

import numpy as np
import pytest

from drake_clamp.cli import main
from drake_clamp.experiments import drill_through
from drake_clamp.experiments.drill_through import (DrillLocation, DrillRun, DrillRunSummary,
                                                   MapClamp, compare_cycles, drill_station,
                                                   judge_map_clamp, run_drill_through)
from drake_clamp.experiments.spatial_clamp import ClampCounters
from drake_clamp.scenario import Scenario, ScenarioError, with_overrides
from drake_clamp.systems.pose_map_source import JointCommandIntegrator


def test_joint_command_integrator_sums_the_velocities_times_the_period():
    """From q0, one period of v = [1, -2, 0.5] rad/s at 0.01 s: q0 + [0.01, -0.02, 0.005];
    the output is the state (what it has summed, not this period's input)."""
    system = JointCommandIntegrator([0.1, 0.2, 0.3], 0.01)
    context = system.CreateDefaultContext()
    system.get_input_port().FixValue(context, [1.0, -2.0, 0.5])
    assert np.allclose(system.get_output_port().Eval(context), [0.1, 0.2, 0.3])
    update = system.EvalUniquePeriodicDiscreteUpdate(context).get_vector().get_value()
    assert np.allclose(update, [0.11, 0.18, 0.305])
    context.SetDiscreteState(update)
    assert np.allclose(system.get_output_port().Eval(context), [0.11, 0.18, 0.305])


def test_the_map_clamp_is_judged_by_the_target_and_the_clamps_thresholds():
    """20 N within 10%: 18.5 N is, 17.9 N is not; |F_x|, |F_y| under 7.5 N, |T_x|, |T_y|
    under 0.15 N m; T_z is free."""
    ok = judge_map_clamp([1.0, -7.4, 18.5, 0.1, -0.14, 5.0], 20.0, 0.1, 7.5, 0.15)
    assert ok == {"succeeded": True, "failure_reason": ""}
    bad = judge_map_clamp([7.6, 0.0, 17.9, 0.0, 0.16, 0.0], 20.0, 0.1, 7.5, 0.15)
    assert not bad["succeeded"]
    assert bad["failure_reason"] == ("F_z 17.90 N is not within 10% of 20 N; shear 7.60 N "
                                     "over 7.5 N; torque 0.160 N m over 0.15 N m")


def _location(cycles: dict, succeeded=True) -> DrillLocation:
    counters = ClampCounters(True, "", 0, 0, 0, 0, 0)
    runs = {m: DrillRun(DrillRunSummary(method=m, clamp=counters, drill=None,
                                        succeeded=succeeded, failure_reason="",
                                        safety_stop=None, clamp_time_s=c - 3.0,
                                        cycle_time_s=c), None, None, None)
            for m, c in cycles.items()}
    return DrillLocation(location_m=[0.3, 0.0], clamp=counters, runs=runs, succeeded=succeeded)


def test_compare_cycles_by_hand():
    """hold: the map 9 and 11 s a hole (mean 10), the spatial clamp 30 and 34 (mean 32):
    22 s saved a hole, 100 s of learning paid after ceil(100 / 22) = 5 holes.  admittance:
    the map slower, no payoff."""
    mapped = [_location({"hold": 9.0, "admittance": 40.0}),
              _location({"hold": 11.0, "admittance": 40.0}, succeeded=False)]
    spatial = [_location({"hold": 30.0, "admittance": 30.0}),
               _location({"hold": 34.0, "admittance": 30.0})]
    c = compare_cycles(mapped, spatial, 100.0)
    hold = c["hold"]
    assert hold["map_cycle_time_per_hole_s"] == 10.0 and hold["spatial_cycle_time_per_hole_s"] == 32.0
    assert hold["saving_per_hole_s"] == 22.0 and hold["payoff_holes"] == 5
    assert hold["map_clamp_time_s"] == [6.0, 8.0] and hold["map_succeeded"] == 1
    assert hold["spatial_succeeded"] == 2 and hold["holes"] == 2
    assert c["admittance"]["saving_per_hole_s"] == -10.0 and c["admittance"]["payoff_holes"] is None
    assert "paid after 5 holes" in c["summary"] and "saves nothing" in c["summary"]


def test_the_map_clamp_refuses_a_hole_it_measured_naming_the_field(tmp_path, capsys):
    with pytest.raises(ScenarioError, match=r"drill\.map_locations_x_m.*\(375, 0\) mm is a "
                                            r"drill hole"):
        with_overrides(Scenario(), {"drill.clamp": "map", "drill.map_locations_x_m": [0.375],
                                    "drill.map_locations_y_m": [0.0]})
    # the spatial clamp measures nothing: the same locations are no error there
    with_overrides(Scenario(), {"drill.map_locations_x_m": [0.375],
                                "drill.map_locations_y_m": [0.0]})
    with pytest.raises(ScenarioError, match=r"drill\.map_locations_y_m"):
        with_overrides(Scenario(), {"drill.map_locations_y_m": [0.0]})
    out = tmp_path / "drill"
    assert main(["drill", "--out", str(out), "--set", "drill.clamp=map",
                 "--set", "drill.map_locations_x_m=0.225", "--set",
                 "drill.map_locations_y_m=0.025"]) == 2
    assert "drill.map_locations_x_m" in capsys.readouterr().err
    assert not out.exists()
