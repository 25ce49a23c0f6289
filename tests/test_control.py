"""The control comparison: the time-to-target rule and the success rates by hand, every
method on the shifted contact from what its own information gives, and compare_control end
to end on short settings."""

import copy

import numpy as np
import pytest

from drake_clamp.experiments.control import (ControlCase, ControlRow, ControlRun, compare_control,
                                             replay_run, success_rates, time_optimal_bound,
                                             time_to_target)
from drake_clamp.experiments.interaction import run_interaction
from drake_clamp.learning.loess import LoessPoseMap
from drake_clamp.scenario import Scenario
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


def _run(seed, speed, acceptable, time_s=5.0):
    row = ControlRow(method="map", case="learned", seed=seed, contact_offset_m=0.0, speed=speed,
                     time_to_target_s=time_s if acceptable else None, stopped_on_safety=False,
                     max_abs_shear_N=0.0, max_abs_torque_Nm=0.0, final_normal_force_fraction=1.0,
                     acceptable=acceptable, failed_on=[])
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
    # No speed where every seed passes: the best rate, at its fastest speed.
    s = success_rates(runs[1:], seeds, [1, 2, 4])
    assert s.speed is None and s.time_to_target_s is None
    assert s.success_rate == pytest.approx(2 / 3) and s.success_rate_speed == 2.0
    # An interaction: one run a seed, no speed.
    once = [_run(0, None, True, 30.0), _run(1, None, False), _run(2, None, True, 31.0)]
    s = success_rates(once, seeds, [1, 2])
    assert s.rate_by_speed == {"once": pytest.approx(2 / 3)}
    assert s.success_rate == pytest.approx(2 / 3) and s.time_to_target_s is None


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
    assert "shear" in rows["map"].failed_on
    assert rows["map_admittance"].acceptable, rows["map_admittance"]
    assert rows["map_admittance"].max_abs_torque_Nm < rows["map"].max_abs_torque_Nm
    # No run beats the time-optimal traversal of the map's path to the band's lower edge.
    bound = time_optimal_bound(scenario, case)
    for row in (*rows.values(), given):
        assert row.time_to_target_s is None or row.time_to_target_s > bound


SHORT = {"target_N": 2.0, "hold_s": 1.5}


def test_compare_control_end_to_end_on_the_varied_station():
    """Two seeds at 8x, to 2 N (about 20 s on a quiet 2-core machine): the keys other tools
    read and what the physics says."""
    s = Scenario()
    for config in (s.heuristic, s.stiffness):
        config.target_normal_force_N = SHORT["target_N"]
    s.replay.hold_s = SHORT["hold_s"]
    s.control.speeds, s.control.seeds = [8.0], 2
    s.pose_map.location_step_m, s.pose_map.replay_location_m = 0.05, 0.34
    s.pose_map.replay_measurements = 2  # 315 and 365 mm around 340
    s.pose_map.measurement_duration_s = 30.0  # the GP case's 1x: shorter runs, the same code
    s.stiffness.probes_per_joint = 1
    s.replay.connection_s = 0.5
    for config in (s.heuristic, s.stiffness):
        config.settle_s = 0.8
    summary = compare_control(s).summary
    assert summary.seeds == [0, 1] and summary.variation_enabled is True
    assert {"rows", "fastest", "time_optimal_bound_s", "success_rate"} <= set(summary.as_dict())
    for method, by_case in summary.success.items():
        assert set(by_case) == {"learned", "unmeasured", "shifted"}
        assert all(0.0 <= rates.success_rate <= 1.0 for rates in by_case.values())
    rows = summary.rows
    assert {r.seed for r in rows} == {0, 1}
    # Each seed re-clamps the guide: the seeds' stations differ.
    assert len({r.contact_offset_m for r in rows}) == 2
    for row in rows:  # the shared safety stop: a run over a limit ends there, and says so
        over = row.max_abs_shear_N > s.safety.shear_N or row.max_abs_torque_Nm > s.safety.torque_Nm
        assert row.stopped_on_safety == over, row
        if row.stopped_on_safety:
            assert not row.acceptable and "safety stop" in row.failed_on or \
                row.method in ("heuristic", "stiffness")
    # The map with admittance feedback clamps where it was learned in every seed; the map
    # alone from its own pose on the moved guide (appendix A) in none.
    assert summary.success["map_admittance"]["learned"].success_rate == 1.0
    assert summary.success["map"]["shifted"].success_rate == 0.0
    assert summary.success["map_admittance"]["learned"].time_to_target_s > 0.0
