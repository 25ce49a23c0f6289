"""The control comparison: the time-to-target rule and the success rates by hand, every
method on the shifted contact from what its own information gives, and compare_control end
to end on short settings."""

import copy

import numpy as np
import pytest

from drake_clamp.experiments.control import (ControlCase, ControlRow, ControlRun, SeedOverlapError,
                                             compare_control, evaluation_seeds,
                                             evaluation_worlds, judge_hold,
                                             judge_settled_points, replay_run, success_rates,
                                             time_optimal_bound, time_to_target,
                                             training_seeds)
from drake_clamp.experiments.replay import judge, replay_limits
from drake_clamp.experiments.unmeasured import UnmeasuredLocationError, require_unmeasured
from drake_clamp.learning.profile import SigmoidForceProfile
from drake_clamp.experiments.interaction import run_interaction
from drake_clamp.learning.loess import LoessPoseMap
from drake_clamp.scenario import Scenario, ScenarioError
from drake_clamp.station.arm import ArmKinematics
from drake_clamp.station.station import initial_joint_angles
from drake_clamp.systems.admittance import admittance_gains


def test_time_to_target_is_the_last_entry_into_the_band():
    t = np.arange(0.0, 10.0, 1.0)
    force = np.array([0, 5, 9.5, 11.5, 9.2, 10.4, 10.0, 9.9, 10.1, 10.0])
    # last sample outside +/-10% of 10 N is 11.5 N at t = 3: the band holds from t = 4 on.
    assert time_to_target(t, force, 1.0, 10.0, 0.10) == pytest.approx(3.0)
    assert time_to_target(t, force, 1.0, 10.0, 0.02) == pytest.approx(5.0)  # from 10.0 at t = 6
    assert time_to_target(t, np.append(force[:-1], 8.0), 1.0, 10.0, 0.10) is None
    assert time_to_target(t, np.full(10, 10.0), 0.0, 10.0, 0.10) == 0.0


def _run(seed, speed, acceptable, time_s=5.0, thesis=None):
    row = ControlRow(method="map", case="learned", seed=seed, contact_offset_m=0.0, speed=speed,
                     time_to_target_s=time_s if acceptable else None, stopped_on_safety=False,
                     max_abs_shear_N=0.0, max_abs_torque_Nm=0.0, final_normal_force_fraction=1.0,
                     acceptable=acceptable, failed_on=[],
                     acceptable_thesis_judging=acceptable if thesis is None else thesis)
    return ControlRun(row, np.zeros(0), np.zeros((0, 3)))


def test_success_rates_by_hand():
    seeds = [0, 1, 2]
    # Seed 0 passes 1x, 2x, fails 4x; seed 1 passes 1x, fails 2x; seed 2 passes all three.
    runs = [_run(0, 1.0, True, 9.0), _run(0, 2.0, True, 5.0), _run(0, 4.0, False),
            _run(1, 1.0, True, 9.5), _run(1, 2.0, False),
            _run(2, 1.0, True, 8.0), _run(2, 2.0, True, 4.0), _run(2, 4.0, True, 2.5)]
    s = success_rates(runs, seeds, [1, 2, 4])
    assert s.rate_by_speed == {"1": 1.0, "2": pytest.approx(2 / 3), "4": pytest.approx(1 / 3)}
    assert s.speed == 1.0 and s.success_rate == 1.0
    assert s.time_to_target_s == 9.5  # the slowest seed at 1x
    # No speed where every seed passes (seed 0 has no 1x run: its sweep did not reach it):
    # the best rate, at its fastest speed.
    s = success_rates(runs[1:], seeds, [1, 2, 4])
    assert s.rate_by_speed == {"1": pytest.approx(2 / 3), "2": pytest.approx(1 / 3),
                               "4": pytest.approx(1 / 3)}
    assert s.speed is None and s.time_to_target_s is None
    assert s.success_rate == pytest.approx(2 / 3) and s.success_rate_speed == 1.0
    # A seed that fails a slower speed fails every faster one, even if a faster run passed
    # (a velocity deadband can spoil 1x and spare 2x): the sweep stopped there.
    s = success_rates([_run(0, 1.0, False), _run(0, 2.0, True), _run(1, 1.0, True),
                       _run(1, 2.0, True)], [0, 1], [1, 2])
    assert s.rate_by_speed == {"1": 0.5, "2": 0.5}
    # An interaction: one run a seed, no speed.
    once = [_run(0, None, True, 30.0), _run(1, None, False), _run(2, None, True, 31.0)]
    s = success_rates(once, seeds, [1, 2])
    assert s.rate_by_speed == {"once": pytest.approx(2 / 3)}
    assert s.success_rate == pytest.approx(2 / 3) and s.time_to_target_s is None
    # The same runs under the thesis's judging: seed 1 passes there, seed 2 not.
    once = [_run(0, None, True, 30.0), _run(1, None, False, thesis=True),
            _run(2, None, True, 31.0, thesis=False), _run(3, None, False, thesis=False)]
    assert success_rates(once, [0, 1, 2, 3], [1], "hold").success_rate == 0.5
    assert success_rates(once, [0, 1, 2, 3], [1], "thesis").success_rate == 0.5
    assert success_rates(once[:3], [0, 1, 2], [1], "thesis").rate_by_speed == {
        "once": pytest.approx(2 / 3)}
    assert success_rates(once[2:], [2, 3], [1], "thesis").success_rate == 0.0


class _Trace:
    """What ``replay.judge`` reads of a ``Trace``."""

    def __init__(self, t, wrench):
        self.time_s, self._w = t, wrench
        self.stopped_on_safety, self.safety_stop = False, None
        self.safety_channel, self.saturated_channels = None, []

    def safety_keys(self):
        return {"stopped_on_safety": False, "safety_channel": None, "saturated_channels": []}

    def __getitem__(self, name):
        assert name == "wrench_measured"
        return self._w


def _trace(spike_Nm=0.0, spike_at_s=2.0, dip_at_s=None):
    """0.3 s of tare, a 4 s rise to 10 N, a 3 s hold: 100 Hz, [F_z, F_x, T_y]; a torque
    ``spike_Nm`` 0.1 s long at ``spike_at_s``; F_z down to 8 N for 0.1 s at ``dip_at_s``."""
    t = np.arange(0.0, 7.3 + 1e-9, 0.01)
    w = np.zeros((len(t), 3))
    w[:, 0] = np.clip((t - 0.3) / 4.0, 0.0, 1.0) * 10.0
    w[:, 2] = 0.05
    w[(t >= spike_at_s) & (t < spike_at_s + 0.1), 2] = spike_Nm
    if dip_at_s is not None:
        w[(t >= dip_at_s) & (t < dip_at_s + 0.1), 0] = 8.0
    return _Trace(t, w)


def test_one_judging_rule_on_hand_made_traces():
    s = Scenario()
    shear, torque = replay_limits(s)
    assert (shear, torque) == (15.0, 0.3)
    profile = SigmoidForceProfile(10.0, 4.0, s.replay.sigmoid_steepness)
    completed, hold = 4.3, s.replay.hold_s  # the profile ends at 4.3 s; the trace 3 s later

    def both(trace):
        held = judge_hold(trace.time_s, trace["wrench_measured"], completed, hold, 10.0,
                          0.10, shear, torque)
        over_run = judge(s, trace, profile, 0.3, 1.0, 10.0, (shear, torque))
        return held, over_run

    # The heuristic's case: a 0.46 N m transient during the motion, settled after it.
    held, over_run = both(_trace(spike_Nm=0.46, spike_at_s=2.0))
    assert held.acceptable and held.max_abs_torque_Nm == pytest.approx(0.05)
    assert not over_run.acceptable and over_run.failed_on == ["torque"]
    # The same transient inside the hold fails the hold rule as well.
    held, over_run = both(_trace(spike_Nm=0.46, spike_at_s=5.0))
    assert held.failed_on == ["torque over the hold"] and not over_run.acceptable
    # F_z leaves the band for 0.1 s in the hold, 2 s before the end: the last second's mean
    # is on target, so the over-the-run judging passes and the hold rule fails.
    held, over_run = both(_trace(dip_at_s=5.0))
    assert over_run.acceptable
    assert held.failed_on == ["normal force out of the band over the hold"]
    assert held.normal_force_fraction[0] == pytest.approx(0.8)
    # A hold cut short, and a method that never reported completion, fail.
    short = _trace()
    short.time_s, short._w = short.time_s[:-100], short._w[:-100]
    assert both(short)[0].failed_on == ["hold cut short"]
    assert judge_hold(short.time_s, short._w, None, hold, 10.0, 0.1, shear, torque).failed_on \
        == ["never reported completion"]


def test_the_thesis_judging_of_an_interaction_is_at_its_settled_points():
    # Records [F_z, F_x, T_y], each read after a settle: all under 15 N, 0.3 N m.
    records = np.array([[0.0, 0.1, 0.01], [5.0, 2.0, 0.2], [9.8, 1.0, 0.1]])
    ok, failed = judge_settled_points(records, True, None, 10.0, 0.1, 15.0, 0.3)
    assert ok and failed == []
    records[1, 2] = 0.31
    ok, failed = judge_settled_points(records, True, None, 10.0, 0.1, 15.0, 0.3)
    assert failed == ["torque at a settled point"]
    ok, failed = judge_settled_points(records[:2], False, "torque over its safety limit",
                                      10.0, 0.1, 15.0, 0.3)
    assert failed == ["torque over its safety limit", "torque at a settled point",
                      "final normal force"]


def test_training_and_evaluation_seeds_are_disjoint_and_an_overlap_is_refused():
    s = Scenario()
    assert training_seeds(s) == [0, 1, 2, 3]  # the learning run, the GP's four locations
    assert evaluation_seeds(s) == [100, 101, 102]
    assert not set(training_seeds(s)) & set(evaluation_seeds(s))
    overlapping = copy.deepcopy(s)
    overlapping.control.evaluation_first_seed = 2  # 2, 3, 4: the GP map's seeds 2 and 3
    with pytest.raises(SeedOverlapError, match="2, 3"):
        evaluation_seeds(overlapping)
    with pytest.raises(SeedOverlapError):
        compare_control(overlapping)  # refused before anything runs
    # A drawn evaluation world that is the training world is refused too.
    drawn = copy.deepcopy(s)
    drawn.station.world.tolerances, drawn.station.world.seed = "published", 2
    with pytest.raises(SeedOverlapError, match="world seed 2"):
        evaluation_worlds(drawn)
    worlds = evaluation_worlds(s)
    assert [w.station.world.seed for w in worlds] == [1, 2, 3]
    assert {w.station.world.tolerances for w in worlds} == {"published"}


def test_unmeasured_means_unmeasured():
    assert require_unmeasured([0.315, 0.325, 0.335, 0.345], 0.355, "x") == pytest.approx(0.010)
    with pytest.raises(UnmeasuredLocationError, match="355.0 mm"):
        require_unmeasured([0.315, 0.355], 0.3555, "x")
    s = Scenario()
    s.pose_map.replay_measurements = 5  # 315 .. 355 mm, and the replay there: measured
    s.pose_map.replay_location_m = 0.355  # (set past validation, which refuses a candidate)
    assert 0.355 in [round(x, 6) for x in s.pose_map.candidate_locations_m()[:5]]
    with pytest.raises((UnmeasuredLocationError, ScenarioError), match="355"):
        compare_control(s)  # refused before anything runs


@pytest.fixture(scope="module")
def short(learned_4N, contact_stiffness):
    """The map learned at X_w to 4 N; the shifted case (the guide 2.5 mm nearer the mount,
    believed at X_w)."""
    scenario, learned = learned_4N
    assert learned.summary.succeeded, learned.summary.failure_reason
    pose_map = LoessPoseMap.from_log(learned.log)
    case = ControlCase("shifted", 0.415 - scenario.replay.location_offset_m, pose_map,
                       learned.log.duration_s, "map", False, nominal_location_m=0.415)
    gains = admittance_gains(scenario.admittance, contact_stiffness)
    return scenario, case, gains, learned


def test_on_the_shifted_contact_every_method_starts_from_what_it_knows(short):
    scenario, case, gains, _ = short
    # 8x, as the end-to-end run: the profile 2 s, not 8 s.  The preloads are the connection's,
    # the same at any speed (admittance 7.97 N of shear, 1.23 N told the seat, at 2x and 8x);
    # the map alone shears 25.5 N (25.9 N at 2x), the map + admittance holds 9.5 N, 0.05 N m.
    speed = 8.0
    # A method without a map commands the seat at the nominal 415 mm: the heuristic's first
    # record holds that seat as its command, not the true seat it was placed on.
    moved = copy.deepcopy(scenario)
    moved.station.tool_location_m = case.location_m
    moved.heuristic.max_duration_s = 3.0  # the connection and the first record are enough
    result = run_interaction(moved, "heuristic", believed_location_m=0.415)
    nominal = initial_joint_angles(ArmKinematics(), moved.station, 0.415, "x")
    seat = result.trace.station.initial_joint_angles
    assert np.max(np.abs(nominal - seat)) > 1e-3  # 2.5 mm of guide is mrad of joint angle
    assert result.log.kinds[0] == "initial"
    assert np.allclose(result.log.theta_cmd[0], nominal, atol=1e-12)

    rows = {method: replay_run(scenario, case, method, speed, gains).row
            for method in ("map", "admittance", "map_admittance")}
    # The same admittance given the true seat: the connection preload is what it lacks.
    told = copy.deepcopy(case)
    told.nominal_location_m = case.location_m
    given = replay_run(scenario, told, "admittance", speed, gains).row
    assert rows["admittance"].max_abs_shear_N > 3 * given.max_abs_shear_N, (rows, given)
    for method, row in rows.items():
        assert row.method == method and row.case == "shifted" and row.speed == speed
    # Appendix A: the map alone from its own pose shears the beam past the limit; the
    # admittance feedback takes the wrench error out that the feed-forward alone leaves.
    assert "shear over the hold" in rows["map"].failed_on
    assert "shear" in rows["map"].failed_on_thesis_judging
    assert rows["map_admittance"].acceptable, rows["map_admittance"]
    assert rows["map_admittance"].max_abs_torque_Nm < rows["map"].max_abs_torque_Nm
    # No run beats the time-optimal traversal of the map's path to the band's lower edge.
    bound = time_optimal_bound(scenario, case)
    for row in (*rows.values(), given):
        assert row.time_to_target_s is None or row.time_to_target_s > bound


SHORT = {"target_N": 2.0, "hold_s": 1.5}


@pytest.mark.slow  # the keys: test_typed_results; the methods' physics: the shifted contact above
def test_compare_control_end_to_end_on_the_varied_station():
    """One held-out seed at 8x, to 2 N, on the training world and one drawn world (about 50 s
    on a loaded 2-core machine): the keys other tools read and what the physics says."""
    s = Scenario()
    for config in (s.heuristic, s.stiffness):
        config.target_normal_force_N = SHORT["target_N"]
    s.replay.hold_s = SHORT["hold_s"]
    s.control.speeds, s.control.seeds, s.control.worlds = [8.0], 1, 1
    s.pose_map.location_step_m, s.pose_map.replay_location_m = 0.05, 0.34
    s.pose_map.replay_measurements = 2  # 315 and 365 mm around 340
    s.pose_map.measurement_duration_s = 30.0  # the GP case's 1x: shorter runs, the same code
    s.stiffness.probes_per_joint = 1
    s.replay.connection_s = 0.5
    for config in (s.heuristic, s.stiffness):
        config.settle_s = 0.8
    summary = compare_control(s).summary
    out = summary.as_dict()
    assert out["training_seeds"] == [0, 1] and out["evaluation_seeds"] == [100]
    assert summary.variation_enabled is True
    assert {"rows", "fastest", "time_optimal_bound_s", "success_rate",
            "success_rate_thesis_judging", "worlds", "success_rate_over_worlds"} <= set(out)
    assert [w["seed"] for w in out["worlds"]] == [1] and out["world"]["tolerances"] == "none"
    assert out["worlds"][0]["parameters"]  # a drawn world differs from the nominal one
    rows = summary.rows
    assert {r.seed for r in rows} == {100} and {r.world_seed for r in rows} == {None}
    assert {r.world_seed for r in summary.world_rows} == {1}
    # The same trial on another world is other physics: the same method, case and seed
    # measures another wrench.
    same = {(r.method, r.case): r.max_abs_shear_N for r in rows}
    assert all(same[(r.method, r.case)] != r.max_abs_shear_N for r in summary.world_rows)
    shear_limit, torque_limit = summary.shear_limit_N, summary.torque_limit_Nm
    for row in rows + summary.world_rows:
        # the shared safety stop: a run over a limit ends there, and says so
        over = row.max_abs_shear_N > s.safety.shear_N or row.max_abs_torque_Nm > s.safety.torque_Nm
        assert row.stopped_on_safety == over, row
        if row.stopped_on_safety:
            assert not row.acceptable and "safety stop" in row.failed_on
        # the one rule, read back from the hold's own figures
        if row.completed_s is not None and row.acceptable:
            assert row.hold_max_abs_torque_Nm <= torque_limit
            assert row.hold_max_abs_shear_N <= shear_limit
            lo, hi = row.hold_normal_force_fraction
            assert 0.9 <= lo <= hi <= 1.1
        if row.method in ("heuristic", "stiffness") and row.completed_s is None:
            assert not row.acceptable  # an interaction that did not succeed never completed
    # The rates by hand from the rows (one run a seed at one speed): the fraction of seeds.
    for method, by_case in summary.success.items():
        for case, rates in by_case.items():
            mine = [r for r in rows if r.method == method and r.case == case]
            assert rates.success_rate == sum(r.acceptable for r in mine), (method, case)
            thesis = summary.success_thesis_judging[method][case].success_rate
            assert thesis == sum(bool(r.acceptable_thesis_judging) for r in mine)
            over = out["success_rate_over_worlds"]["hold"][method][case]
            drawn = [r for r in summary.world_rows if r.method == method and r.case == case]
            assert over["by_world"] == [sum(r.acceptable for r in drawn)]
    # On a held-out trial at 8x, to 2 N (measured: the map and the map + admittance clamp at
    # the unmeasured location, F_z 0.92-1.07 of the target over the hold); the map alone
    # from its own pose on the moved guide (appendix A) shears the beam, the admittance
    # feedback takes most of its torque out.
    assert summary.success["map_admittance"]["unmeasured"].success_rate == 1.0
    assert summary.success["map_admittance"]["unmeasured"].time_to_target_s > 0.0
    assert summary.success["map"]["shifted"].success_rate == 0.0
    by = {(r.method, r.case): r for r in rows}
    assert "shear over the hold" in by[("map", "shifted")].failed_on
    assert by[("map_admittance", "shifted")].hold_max_abs_torque_Nm < \
        by[("map", "shifted")].hold_max_abs_torque_Nm
