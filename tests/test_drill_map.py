"""Clamp, then drill, from the map (issue 31 item 3; docs/spatial.md, "From the map"): the
velocity-to-position integrator, the map clamp's judgement, the cycle comparison, the
scenario's refusal of a hole that was measured, the map's clamp under the foot from the
nominal model's map, and one slow ``drake-clamp drill --set drill.clamp=map``."""

import json

import numpy as np
import pytest

from drake_clamp.cli import main
from drake_clamp.experiments import drill_through
from drake_clamp.experiments.drill_through import (DrillFigures, DrillLocation, DrillRun,
                                                   DrillRunSummary, compare_cycles,
                                                   drill_station, judge_map_clamp)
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


def _location(cycles: dict, succeeded=True, location_m=(0.3, 0.0)) -> DrillLocation:
    counters = ClampCounters(True, "", 0, 0, 0, 0, 0)
    figures = DrillFigures(0.5, 6000.0, 2.54, 0.0254, [0.0254, 0.0762], True, 3.15, 8.49,
                           0.0017, "ISCAR", 8.49, 0.0017)
    runs = {m: DrillRun(DrillRunSummary(method=m, clamp=counters, drill=figures,
                                        succeeded=succeeded, failure_reason="",
                                        safety_stop=None, clamp_time_s=c - 3.0,
                                        cycle_time_s=c), None, None, None, None)
            for m, c in cycles.items()}
    return DrillLocation(location_m=list(location_m), clamp=counters, runs=runs,
                         succeeded=succeeded)


def test_the_drill_report_says_how_the_map_clamped():
    """drill.md's map lines name the learning and how the profile ran: with the shear's hold,
    feed-forward and the shear held by the admittance; without, tracked, no force feedback."""
    from types import SimpleNamespace

    from drake_clamp.report.markdown import _drill_map_lines

    for hold, how in ((True, "feed-forward, the shear held at zero by the admittance"),
                      (False, "tracked on the joint sensor, no force feedback")):
        m = drill_through.DrillMap(locations_m=[[0.275, 0.0]], succeeded=[True], poses=[65],
                                   learning_runs=1, map_learning_time_s=112.4,
                                   learning_wall_s=62.0, replay_speed=16.0,
                                   profile_duration_s=93.0 / 16, shear_hold=hold)
        assert "shear_hold" in m.as_dict() and "gp" not in m.as_dict()
        summary = SimpleNamespace(map_learning=m, locations=[_location({"hold": 8.89})],
                                  comparison=None)
        text = "\n".join(_drill_map_lines(summary))
        assert ("Clamped by the map: 1 learning runs under the foot at (275, 0) mm, 112.4 s "
                f"simulated (62 s wall); the sigmoid at 16x, 5.81 s, {how}.") in text
        assert "| (300, 0) | hold | 5.89 | 8.89 |" in text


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
    assert [loc["location_m"] for loc in c["spatial_locations"]] == [[0.3, 0.0]] * 2
    assert hold["paired_holes"] == 2
    undrilled = _location({"hold": 9.0, "admittance": 9.0})
    for run in undrilled.runs.values():  # a map clamp that failed: no cycle
        object.__setattr__(run.summary, "cycle_time_s", None)
    # Only the holes drilled both ways are compared: the first hole, 9 s against 30 s.
    c = compare_cycles([mapped[0], undrilled], spatial, 100.0)
    assert c["hold"]["paired_holes"] == 1 and c["hold"]["map_cycle_time_s"] == [9.0, None]
    assert c["hold"]["map_cycle_time_per_hole_s"] == 9.0
    assert c["hold"]["spatial_cycle_time_per_hole_s"] == 30.0
    assert c["hold"]["saving_per_hole_s"] == 21.0 and c["hold"]["payoff_holes"] == 5
    c = compare_cycles([undrilled], spatial[:1], 100.0)
    assert c["hold"]["map_cycle_time_per_hole_s"] is None and c["hold"]["payoff_holes"] is None
    assert c["hold"]["paired_holes"] == 0
    assert ("no hole drilled both ways; the map clamp no cycle, the spatial clamp 30.0 s a "
            "hole") in c["summary"]
    with pytest.raises(ValueError, match="must be the same"):
        compare_cycles([undrilled], spatial, 100.0)
    elsewhere = _location({"hold": 30.0, "admittance": 30.0}, location_m=(0.25, -0.05))
    with pytest.raises(ValueError, match=r"\[\[0.25, -0.05\]\] must be the same"):
        compare_cycles([undrilled], [elsewhere], 100.0)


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


def test_a_map_with_no_successful_learning_run_exits_1_in_one_line(tmp_path, capsys,
                                                                    monkeypatch):
    """Every learning run of the drill's map failed (here: the measurement replaced by a
    failed one): no map, so no hole is drilled; one line naming why, exit 1 (a run that
    fails), not a traceback."""
    from drake_clamp.experiments import panel_map

    def failed(scenario, location_m, seed, learn=None):
        return {"succeeded": False, "failure_reason": "the foot left the panel",
                "location_m": list(location_m), "force_N": np.zeros(0), "duration_s": 2.0,
                "wall_s": 0.0}

    monkeypatch.setattr(panel_map, "measure", failed)
    assert main(["drill", "--out", str(tmp_path / "drill"), "--set", "drill.clamp=map"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no learning run of the drill's map succeeded" in err[0]
    assert "the foot left the panel" in err[0]


def _prior_map_clamper(scenario, xy, speed):
    """A ``MapClamp`` at ``xy`` from the nominal model's map alone (``drill.map_prior_only``:
    the plate prior, no learning run)."""
    from drake_clamp.learning.force_grid import ForceGridMap

    # the prior on a 50 mm grid (5 x 5 compliances, not 9 x 9: 3 s, not 10)
    scenario = with_overrides(scenario, {"drill.clamp": "map", "drill.map_prior_only": True,
                                         "drill.map_replay_speed": speed,
                                         "panel_map.prior_grid_step_m": 0.05})
    learned = drill_through.learn_drill_map(scenario)
    assert learned.learning_runs == 0 and learned.map_learning_time_s == 0.0
    assert learned.profile_duration_s == pytest.approx(93.0 / speed)
    clamper = drill_through.map_clamper(scenario, learned, xy)
    prior = learned.gp.prior
    assert prior.kind == "plate" and len(prior.x_m) == 5
    forces = np.array([0.0, 10.0, 20.0])
    assert isinstance(clamper.pose_map, ForceGridMap)
    assert np.allclose(clamper.pose_map.theta(forces), prior.at(forces, xy), atol=1e-12)
    return clamper


def test_the_map_clamp_alone_pushes_the_foot_along_the_sigmoid_with_no_probes():
    """The clamp phase alone (``MapClamp.add``, streamed as the drill streams it) under the
    foot at (300, 25) mm from the nominal model's map at 32x (2.9 s): F_z follows the
    sigmoid (half the target at its middle, within 25%), the phase finishes at the
    profile's end and is judged on the mean wrench of its last 0.5 s, with no probe and no
    iteration; the foot stays down.  The phase alone runs the profile feed-forward (with
    ``drill.map_shear_hold``, the default, untracked); the shear's hold is the drill's
    admittance, not wired here."""
    from pydrake.systems.primitives import LogVectorOutput

    from drake_clamp.experiments.runner import run_station
    from drake_clamp.systems.velocity_stream import add_joint_velocity_stream

    scenario = Scenario()
    xy = [0.3, 0.025]
    clamper = _prior_map_clamper(scenario, xy, 32.0)
    station = with_overrides(drill_station(scenario.station),
                             {"spatial.location_x_m": xy[0], "spatial.location_y_m": xy[1]})
    clamp = drill_through.drill_clamp_config(station, scenario.drill, scenario.spatial_clamp)

    def add_commander(builder, plant_station):
        phase = clamper.add(builder, plant_station, scenario.drill, clamp, scenario.safety)
        stream = add_joint_velocity_stream(builder, plant_station)
        builder.Connect(phase.command, stream.GetInputPort("joint_position_command"))
        return phase, LogVectorOutput(plant_station.diagram.GetOutputPort("foot_contact"),
                                      builder, 0.01)

    trace = run_station(station, add_commander, 10.0,
                        stop=lambda root, handles: handles[0].finished(root),
                        check_period_s=0.1, safety=scenario.safety, interface="velocity")
    phase, foot_log = trace.handles
    end = clamper.start_s + clamper.profile.duration_s
    assert phase.end_s == pytest.approx(end)
    assert end <= trace.time_s[-1] <= end + 0.11 and not trace.stopped_on_safety
    t, W = trace.time_s, trace["wrench_measured"]
    middle = W[np.argmin(np.abs(t - (clamper.start_s + clamper.profile.duration_s / 2))), 2]
    assert middle == pytest.approx(10.0, rel=0.25)
    counters = phase.counters(trace.context)
    assert counters["probes"] == 0 and counters["iterations"] == 0
    held = phase.held_wrench(trace.context)
    assert np.allclose(held, np.mean(W[t >= t[-1] - 0.5 + 1e-9], axis=0), atol=1e-9)
    assert counters == {**counters, **judge_map_clamp(held, 20.0, 0.1, 7.5, 0.15)}
    assert held[2] == pytest.approx(20.0, rel=0.1)
    foot = foot_log.FindLog(trace.context)
    assert np.all(foot.data()[1][foot.sample_times() > end - 1.0] >= 1)  # the foot is down


@pytest.mark.parametrize("clamp", ["map", pytest.param("spatial", marks=pytest.mark.slow)])
def test_the_shared_safety_stop_ends_a_drilling_run_whose_admittance_diverges(clamp):
    """After the clamp (``map``: the nominal model's map at 32x under the foot at (300, 25)
    mm, 2.9 s; ``spatial``, in the slow set: the spatial clamp to 3 N, its 24 probes 34 s
    simulated), an admittance that removes the whole error each period (gain 1, past its
    margin of 2 over the arm's lag) diverges once it is engaged; the shared safety stop (the
    scenario's limits, on the six-axis wrench) ends the run at the first sample over one,
    within the second between the clamp's end and the feed's start, and the run fails with
    it.  The map's shear hold is off: the admittance engages at the clamp's end, as after
    the spatial clamp (on, it would diverge in the clamp, from the profile's start)."""
    scenario = with_overrides(Scenario(), {"drill.admittance_gain_per_period": 1.0,
                                           "drill.map_shear_hold": False})
    xy = [0.3, 0.025]
    if clamp == "map":
        extra = {"clamper": _prior_map_clamper(scenario, xy, 32.0)}
    else:
        scenario, extra = with_overrides(scenario, {"drill.target_normal_force_N": 3.0}), {}
    station = with_overrides(drill_station(scenario.station),
                             {"spatial.location_x_m": xy[0], "spatial.location_y_m": xy[1]})
    run = drill_through.run_drill_through(station, scenario.drill, "admittance",
                                          max_duration_s=80.0, safety=scenario.safety, **extra)
    s = run.summary
    assert s.clamp.succeeded and not s.succeeded
    assert s.safety_stop is not None and "safety stop" in s.failure_reason
    limits = scenario.safety
    limit = {"F_z": limits.normal_N, "F_x": limits.shear_N, "F_y": limits.shear_N,
             "T_x": limits.torque_Nm, "T_y": limits.torque_Nm, "T_z": limits.torque_z_Nm}
    channel, value = s.safety_stop["channel"], s.safety_stop["value"]
    assert abs(value) > limit[channel] or (channel == "F_z" and value < limits.normal_floor_N)
    assert -scenario.drill.settle_s < run.time_s[-1] < 0.0  # from the feed's start: never fed
    assert s.breakthrough is None and "breakthrough" not in s.as_dict()


def test_a_safety_stop_in_the_map_clamp_is_the_run_s_reason():
    """With the shear's hold on, the admittance runs from the profile's start: at gain 1 it
    diverges in the clamp itself, the shared safety stop ends the run there, and the run's
    reason says so (not that the clamp ran out of time)."""
    scenario = with_overrides(Scenario(), {"drill.admittance_gain_per_period": 1.0})
    xy = [0.3, 0.025]
    clamper = _prior_map_clamper(scenario, xy, 32.0)
    station = with_overrides(drill_station(scenario.station),
                             {"spatial.location_x_m": xy[0], "spatial.location_y_m": xy[1]})
    run = drill_through.run_drill_through(station, scenario.drill, "hold", max_duration_s=20.0,
                                          safety=scenario.safety, clamper=clamper)
    s = run.summary
    assert not s.clamp.succeeded and s.safety_stop is not None
    assert s.safety_stop["time_s"] < clamper.start_s + clamper.profile.duration_s
    assert s.failure_reason == f"safety stop in the clamp: {s.safety_stop['reason']}"


@pytest.mark.slow  # one learning run (40 s) and two map-clamped drills (12 s each)
def test_drill_command_clamps_from_the_map(tmp_path):
    """``drake-clamp drill --set drill.clamp=map`` on short settings: one learning run at
    (275, 0) mm, one hole at (300, 25) mm never measured; the JSON says the clamp, the
    map's learning (its simulated time, its run) and each run's clamp and cycle times: the
    clamp is the profile (6 s at 16x, to the first check after it), the cycle more."""
    out = tmp_path / "drill"
    status = main(["drill", "--out", str(out), "--set", "drill.clamp=map",
                   "--set", "drill.map_locations_x_m=0.275", "--set", "drill.map_locations_y_m=0",
                   "--set", "drill.locations_x_m=0.3", "--set", "drill.locations_y_m=0.025",
                   "--set", "drill.map_compare_spatial=false"])
    d = json.loads((out / "drill.json").read_text())
    assert status == (0 if d["succeeded"] else 1)
    assert d["clamp_method"] == "map" and d["comparison"] is None
    m = d["map_learning"]
    assert m["learning_runs"] == 1 and m["succeeded"] == [True] and m["poses"][0] >= 10
    assert 20.0 < m["map_learning_time_s"] < 120.0
    assert m["profile_duration_s"] == pytest.approx(93.0 / 16) and m["shear_hold"] is True
    location = d["locations"][0]
    assert location["clamp"]["probes"] == 0 and location["location_m"] == [0.3, 0.025]
    end = 0.3 + 93.0 / 16 - 0.1  # the profile's end from the sensor's tare (s)
    for run in location["methods"].values():
        if "clamp_time_s" in run:  # the clamp judged at the first check after its end
            assert end - 1e-9 <= run["clamp_time_s"] <= end + 0.1 + 1e-9
            assert run["cycle_time_s"] > run["clamp_time_s"] + 2.0
    assert "Clamped by the map" in (out / "drill.md").read_text()
    assert "the shear held at zero by the admittance" in (out / "drill.md").read_text()
