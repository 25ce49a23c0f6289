"""The typed results write the JSON other tools read: key for key today's.

``tests/data/*.keys`` are the key skeletons of the JSON the untyped code wrote (commit
69bda36; sorted dotted key paths, list items merged under ``[]``, numeric dict keys as
``<n>``; the learn summaries of ``drake-clamp learn --set heuristic.target_normal_force_N=4``
and of ``--algorithm stiffness --set stiffness.target_normal_force_N=4``, one entry of
``reproduce_summary.json``'s ``speeds`` and the whole of it, ``--set replay.speeds=1/8``;
``compare_stiffness.json`` of ``compare-stiffness --trials 2 --cells 1``;
``compare_control.json`` of ``compare-control`` on test_control.py's short settings (two
seeds at 8x to 2 N); ``pose_map_summary.json`` of ``pose-map`` on test_pose_map_study.py's
short settings; ``calibrate`` and ``push`` on the defaults).  Each test builds the typed
result, on short settings or, where a run takes minutes (chapters 4 and 5, the control
comparison), from hand-made inputs through the same functions and constructors, and
compares its ``as_dict()``."""

import json
from dataclasses import FrozenInstanceError, replace
from pathlib import Path

import pytest

import numpy as np

from drake_clamp.experiments.calibration import Calibration
from drake_clamp.experiments.chapter3 import reproduce
from drake_clamp.experiments.chapter4 import (CampaignSummary, ExampleEstimate,
                                              ThresholdProcedure, Trial, WorldCampaign, cell_key,
                                              cell_row, ratios_at_1N)
from drake_clamp.experiments.chapter5 import (PRIOR_ONLY_KINDS, CampaignStrategy, GpReplay,
                                              PoseMapCampaign, PoseMapSummary, StrategyResult)
from drake_clamp.experiments.control import (CASES, JUDGINGS, CaseSummary, ControlRow, ControlRun,
                                             spread,
                                             ControlSummary, success_rates)
from drake_clamp.experiments.control import METHODS as CONTROL_METHODS
from drake_clamp.methods import CAMPAIGN_SETUPS
from drake_clamp import hardware
from drake_clamp.experiments.fidelity import (EFFECTS, FidelityRow, FidelitySummary,
                                              HeuristicAt1N, LearningRun, defaults)
from drake_clamp.experiments.interaction import run_interaction
from drake_clamp.experiments.push import push_summary, run_push
from drake_clamp.experiments.replay import replay
from drake_clamp.experiments.sensitivity import (LatencyRow, LatencyStudy, ReplaySpeedLimits,
                                                 SpeedSweep)
from drake_clamp.learning.bag_import import write_bag
from drake_clamp.learning.loess import LoessPoseMap
from drake_clamp.learning.map_file import JOINT_NAMES
from drake_clamp.report.output import write_json
from drake_clamp.scenario import START_POSES, Scenario, with_overrides
from drake_clamp.station.variation import nominal_draw
from drake_clamp.systems.admittance import admittance_gains

DATA = Path(__file__).parent / "data"


# The world key of a run on the nominal station (world.tolerances: none).
NOMINAL_WORLD = {"tolerances": "none", "seed": 0, "parameters": {}}


def skeleton(value, prefix: str = "", out: set | None = None) -> list[str]:
    """The sorted dotted key paths of a JSON value (as /tmp/tools/skeleton.py makes them)."""
    out = set() if out is None else out
    if isinstance(value, dict):
        for key, item in value.items():
            try:
                float(key)
                key = "<n>"
            except ValueError:
                pass
            name = f"{prefix}.{key}" if prefix else key
            out.add(name)
            skeleton(item, name, out)
    elif isinstance(value, list):
        for item in value:
            skeleton(item, prefix + "[]", out)
    return sorted(out)


def stored(name: str) -> list[str]:
    return (DATA / f"{name}.keys").read_text().split()


def as_json(result) -> dict:
    """``result`` through ``write_json``'s encoder and back: plain JSON values only."""
    return json.loads(json.dumps(result.as_dict()))


def test_the_heuristic_learn_summary_has_todays_keys(learned_4N, tmp_path):
    _, result = learned_4N
    summary = replace(result.summary, log_path="interaction_log.csv")  # as commands.learn adds it
    assert skeleton(as_json(summary)) == stored("learn_summary_heuristic")
    path = write_json(tmp_path / "learn_summary.json", summary)
    assert json.loads(path.read_text()) == as_json(summary)
    with pytest.raises(FrozenInstanceError):
        summary.succeeded = False


def test_the_stiffness_learn_summary_has_todays_keys():
    scenario = Scenario()
    scenario.stiffness.target_normal_force_N = 2.0  # a short run: the same keys as to 4 N
    result = run_interaction(scenario, "stiffness", reference="ends")
    summary = replace(result.summary, log_path="interaction_log.csv")
    assert skeleton(as_json(summary)) == stored("learn_summary_stiffness")
    # The log's metadata carries the same summary (without the log's path).
    assert result.log.metadata["summary"] == replace(summary, log_path=None).as_dict()


@pytest.fixture(scope="module")
def replayed(learned_4N):
    """One replay of the 4 N map at 8x (4.5 s simulated): a real ``ReplaySummary``."""
    scenario, learned = learned_4N
    pose_map = LoessPoseMap.from_log(learned.log)
    return replay(scenario, pose_map, learned.summary.duration_s, 8.0, 0.415).summary


def test_a_replay_summary_has_todays_keys(replayed):
    assert skeleton(as_json(replayed)) == stored("replay_summary")


def test_the_reproduce_summary_has_todays_keys(learned_4N, reproduced_4N):
    scenario, learned = learned_4N
    scenario = with_overrides(scenario, {"replay.speeds": [8]})  # 6 short replays, 4.5 s each
    # The JSON ``reproduce`` wrote (conftest's reproduced_4N, shared with test_chapter3).
    assert skeleton(reproduced_4N[1]) == stored("reproduce_summary")
    assert "appendix_a" not in reproduce(scenario, learned.log, appendix_a=False).summary.as_dict()


def _trial(method: str, seed: int, succeeded: bool = True) -> Trial:
    return Trial(algorithm="heuristic" if method == "as_written" else "stiffness",
                 variant=method, method=method, seed=seed, increment=1.0, kalman_updates=3,
                 start=None, normal_force_increment_N=1.0, iterations=20 + seed, corrections=2,
                 correction_share_percent=10.0, succeeded=succeeded,
                 failure_reason="" if succeeded else "shear force over its safety limit",
                 final_normal_force_N=10.1, final_abs_shear_N=1.0, final_abs_torque_Nm=0.01,
                 peak_abs_shear_N=5.0, peak_abs_torque_Nm=0.1, duration_s=30.0 + seed,
                 trial_variation=nominal_draw(Scenario().station), target_increment_N=1.03)


def test_the_compare_stiffness_summary_has_todays_keys():
    """Table 4.2 from hand-made trials (a campaign takes minutes) through ``cell_row`` and
    ``ratios_at_1N``, with what ``commands.compare_stiffness`` adds, over two drawn worlds
    (the keys today's and, since the world/nominal split, ``worlds``, the ratios by world,
    their spread and ``nominal_world``)."""
    scenario = Scenario()
    rows, trials = [], []
    for algorithm, variant, start, probes in CAMPAIGN_SETUPS:
        key = cell_key(algorithm, variant, start, probes)
        cell = [_trial(key, seed, succeeded=seed == 0 or key != "joint_by_joint")
                for seed in (0, 1)]
        trials += cell
        rows.append(cell_row(algorithm, variant, 1.03, cell, key, start))
    by_variant = {row.method: ratios_at_1N(rows, row.method) for row in rows[1:]}
    safety = scenario.safety
    summary = CampaignSummary(
        rows=rows, trials=trials, trials_per_cell=2, ratio_variant="synchronized_6_probes",
        ratios_by_variant=by_variant, safety_normal_limit_N=safety.normal_N,
        safety_shear_limit_N=safety.shear_N, safety_torque_limit_Nm=safety.torque_Nm,
        joint_sensor="link", trial_variation=scenario.variation,
        heuristic_force_gain_N_per_mm=0.9,
        thresholds=ThresholdProcedure([4.0, 5.0, 6.0], [0.1, 0.12, 0.13], 6.0, 0.13, 2),
        example_estimates=[ExampleEstimate("synchronized_6_probes", 0, 12, 6, 0.1, None)],
        wall_time_s=1.0, backend="joblib, 1 local process(es)", world=NOMINAL_WORLD,
        worlds=[WorldCampaign({"tolerances": "published", "seed": seed,
                               "parameters": {"station.beam.thickness_m": {
                                   "true": 0.00316, "nominal": 0.00315}}},
                              rows, by_variant, 0.9, trials) for seed in (1, 2)])
    assert skeleton(as_json(summary)) == stored("compare_stiffness")
    assert summary.as_dict()["time_ratio_at_1N_by_world"] == [summary.ratios.time_ratio_at_1N] * 2
    assert summary.as_dict()["iteration_ratio_at_1N"] == pytest.approx(
        summary.ratios.iteration_ratio_at_1N)
    assert "trials" not in summary.as_dict()


def test_the_compare_control_summary_has_todays_keys():
    """The control comparison from hand-made runs (a real one takes minutes) through
    ``success_rates``: every method on every case, two seeds, swept at 8x."""
    scenario = Scenario()
    seeds, speeds = [0, 1], [8.0]

    def run(method, case, seed):
        row = ControlRow(method=method, case=case, seed=seed, contact_offset_m=1e-4,
                         speed=None if method in ("heuristic", "stiffness") else 8.0,
                         time_to_target_s=3.0, stopped_on_safety=False, max_abs_shear_N=1.0,
                         max_abs_torque_Nm=0.01, final_normal_force_fraction=1.0,
                         acceptable=seed == 0, failed_on=[] if seed == 0 else ["shear"],
                         completed_s=2.5, hold_max_abs_shear_N=0.5, hold_max_abs_torque_Nm=0.01,
                         hold_normal_force_fraction=[0.95, 1.02],
                         acceptable_thesis_judging=True, failed_on_thesis_judging=[],
                         world_seed=None)
        return ControlRun(row, np.zeros(0), np.zeros((0, 3)))

    runs = {(m, c): [run(m, c, seed) for seed in seeds] for m in CONTROL_METHODS for c in CASES}
    by_world = {j: [{m: {c: 0.5 for c in CASES} for m in CONTROL_METHODS}] for j in JUDGINGS}
    summary = ControlSummary(
        training_seeds=[0, 1], worlds=[NOMINAL_WORLD], world_rows=[runs[key][0].row for key in runs],
        success_thesis_judging={m: {c: success_rates(runs[(m, c)], seeds, speeds, "thesis")
                                    for c in CASES} for m in CONTROL_METHODS},
        success_by_world=by_world,
        success_rate_over_worlds={j: {m: {c: {**spread([0.5]), "speed_by_world": [8.0]}
                                          for c in CASES}
                                      for m in CONTROL_METHODS} for j in JUDGINGS},
        rows=[r.row for key in runs for r in runs[key]],
        time_optimal_bound_s={case: 1.0 for case in CASES},
        success={m: {c: success_rates(runs[(m, c)], seeds, speeds) for c in CASES}
                 for m in CONTROL_METHODS},
        seeds=seeds, variation_enabled=True,
        cases={case: CaseSummary(0.415, 0.415, "map", 16.0, "loess") for case in CASES},
        speeds=speeds, shear_limit_N=7.5, torque_limit_Nm=0.15, final_force_tolerance=0.1,
        safety_normal_limit_N=30.0, safety_shear_limit_N=30.0, safety_torque_limit_Nm=1.0,
        contact_stiffness_tool=np.eye(3).tolist(),
        gains=admittance_gains(scenario.admittance, np.diag([5e3, 6e3, 10.0])),
        learning_duration_s=16.0, wall_time_s=1.0, backend="joblib, 1 local process(es)", world=NOMINAL_WORLD)
    assert skeleton(as_json(summary)) == stored("compare_control")
    from drake_clamp.report.markdown import control_judgings, control_rows
    table = control_judgings(summary)
    assert "| heuristic | learned | 50% | 100% | 50% +/- 0% [50-50%] at 8x | 50% +/- 0% [50-50%] at 8x |" in table
    assert "| training | 0 |" in control_rows(summary)


def test_the_pose_map_summary_has_todays_keys(replayed):
    """Chapter 5's summary from hand-made learning figures (a study takes minutes) and a
    real replay summary, from both start poses, tracked and feed-forward."""
    by_pose = {pose: [GpReplay(replayed, 0.004)] for pose in START_POSES}
    fastest = {pose: 8.0 for pose in START_POSES}
    per_J = [0.01, 0.005, 0.002]
    strategy = StrategyResult(
        prior_mean="loaded", sequence_mm=[335.0, 365.0, 395.0], sigma_bar_rad=per_J,
        measurements_to_epsilon=2, measurements_to_epsilon_one_location=1,
        prior_only_max_error_rad=0.004, trial_offset_std_rad=[[1e-3] * 3] * 3,
        true_max_error_rad=per_J, true_rms_error_rad=per_J,
        sigma_bar_evaluation_rad=per_J, within_2sigma=[True] * 3,
        true_max_error_at_epsilon_rad=0.005, coverage_2sigma=[0.9] * 3,
        coverage_2sigma_predictive=[0.95] * 3, stopping_std="predictive",
        noise_std_rad=[1e-3] * 3, replay_map_measurements=2, replay_location_measured=False,
        start_pose="kinematic", replays_by_start_pose=by_pose,
        fastest_acceptable_speed_by_start_pose=fastest, tracking_gain_per_s=2.0,
        fastest_acceptable_speed_thesis_limits_by_start_pose=fastest,
        replays_feedforward_only_by_start_pose=by_pose,
        fastest_acceptable_speed_feedforward_only_by_start_pose=fastest,
        fastest_acceptable_speed_thesis_limits_feedforward_only_by_start_pose=fastest,
        velocity_limit_speed=20.0, kernels=["1**2 * RBF(length_scale=[1, 1])"] * 3)
    summary = PoseMapSummary(
        strategies={"active": strategy, "linear": strategy}, replay_location_m=0.36,
        replay_start_pose="kinematic", evaluation_locations_mm=[350.0, 380.0],
        ground_truth_all_succeeded=True, truth="noise-free", stopping_std="predictive",
        prior_mean="loaded", min_location_length_scale_m=0.28, measurement_saving_percent=0.0,
        measurement_saving_percent_one_location=0.0, min_measurements_to_stop=2,
        prior_only_max_error_by_prior_rad={kind: 0.004 for kind in PRIOR_ONLY_KINDS},
        per_trial_offset=True, amplitude_bounds="tolerance_study",
        residual_amplitude_bounds_rad=[[1e-4, 0.03]] * 3, trial_offset_bounds_rad=[[1e-4, 0.01]] * 3,
        true_max_error_by_prior_rad={"loaded": {"active": per_J, "linear": per_J}},
        world=NOMINAL_WORLD)
    assert as_json(strategy)["replay"] == as_json(strategy)["replays_by_start_pose"]["kinematic"]
    # The command's JSON: the campaign over worlds, each world's summary in ``by_world``.
    over_worlds = CampaignStrategy(
        true_max_error_rad=per_J, true_max_error_spread_rad=[[e, e] for e in per_J],
        true_max_error_by_world_rad=[per_J], prior_only_max_error_rad=[0.004],
        coverage_2sigma=[0.9] * 3, coverage_2sigma_predictive=[0.95] * 3,
        coverage_2sigma_by_world=[[0.9] * 3], coverage_2sigma_predictive_by_world=[[0.95] * 3],
        measurements_to_epsilon_by_world=[2], sequence_mm_by_world=[[335.0, 365.0, 395.0]],
        stopping_std="latent")
    campaign = PoseMapCampaign(
        worlds=[NOMINAL_WORLD], world_seeds=[], strategies={"active": over_worlds,
                                                            "linear": over_worlds},
        saving_by_world=[0.0], saving_mean=0.0, saving_spread=[0.0, 0.0],
        saving_one_location_by_world=[0.0], saving_one_location_mean=0.0,
        min_measurements_to_stop=2,
        prior_only_max_error_by_prior_rad={kind: [0.004] for kind in PRIOR_ONLY_KINDS},
        true_max_error_by_prior_rad={"loaded": {"active": per_J, "linear": per_J}},
        tolerance_study={"worlds": [1000], "prior_mean": "loaded",
                         "prior_error_rad": [0.03] * 3, "trial_offset_rad": [0.01] * 3},
        replay_location_m=0.36, by_world=[summary], wall_time_s=1.0,
        backend="joblib, 1 local process(es)")
    assert skeleton(as_json(campaign)) == stored("pose_map_summary")


def test_the_calibration_and_push_summaries_have_todays_keys():
    """The push on short settings (a 1 mm push); the calibration's figures by hand (its four
    probes take 30 s): both are flat, every field by its name."""
    scenario = with_overrides(Scenario(), {"push.distance_m": 0.001, "push.duration_s": 0.5,
                                           "push.hold_s": 0.2})
    pushed = push_summary(run_push(scenario.station, scenario.push, safety=scenario.safety),
                          scenario.push)
    assert skeleton(as_json(pushed)) == stored("push_summary")
    assert as_json(pushed)["safety_channel"] is None and as_json(pushed)["safety_limits"]
    calibration = Calibration(5.17, 6.30, 0.18, 10.12, 0.18, 0.17, 0.415)
    assert skeleton(as_json(calibration)) == stored("calibration")


def _sweep(replays, feedforward=None) -> SpeedSweep:
    """A tracked sweep (with ``feedforward``) or a feed-forward one of ``replays``."""
    return SpeedSweep(tracking_gain_per_s=0.0 if feedforward is None else 2.0,
                      fastest_acceptable_speed=8.0, fastest_acceptable_speed_thesis_limits=None,
                      acceptable_speeds=[8.0], acceptable_speeds_thesis_limits=[],
                      failed_at_speed=16.0, failed_on=["torque"], stopped_on_safety_at=[],
                      replays=replays, feedforward_only=feedforward,
                      velocity_limit_speed=None if feedforward is None else 20.0)


@pytest.fixture(scope="module")
def speed_limits(replayed) -> ReplaySpeedLimits:
    """Both locations' sweeps from a real replay summary and a failed copy (a study takes
    minutes)."""
    failed = replace(replayed, speed=16.0, torque_ok=False, acceptable=False, failed_on=["torque"])
    sweep = _sweep([replayed, failed], feedforward=_sweep([replayed, failed]))
    return ReplaySpeedLimits(sweep, sweep, learning_succeeded=True, gp_measurements_succeeded=True)


def test_the_fidelity_summary_has_todays_keys(speed_limits):
    """``fidelity.json`` (of ``fidelity --effects ft_noise --heuristic-trials 1``) from
    hand-made rows with what ``commands.fidelity`` adds."""
    limits = speed_limits
    row = FidelityRow(
        effect="ft_noise", size=1.0, unit="x resolution", source="ATI", documented=True,
        learning=LearningRun(True, 12, 16.0, 4.1), learned_location=limits.learned_location,
        unmeasured_location=limits.unmeasured_location, gp_measurements_succeeded=True,
        heuristic_at_1N=HeuristicAt1N(1.03, 1.0, None, [40], False, ["shear"]),
        threshold_procedure=ThresholdProcedure([4.0, 5.0, 6.0], [0.1, 0.12, 0.13], 6.0, 0.13, 1))
    own = replace(row, effect="defaults", size=None, unit=None, documented=False)
    summary = FidelitySummary(rows=[row, own], effect_details=EFFECTS, defaults=defaults(),
                              speeds=[16, 64], gp_locations_m=[0.315], heuristic_trials=1,
                              threshold_trials=1, wall_time_s=1.0, backend="joblib",
                              defaults_by_world=[own, own], worlds=[NOMINAL_WORLD] * 2)
    assert skeleton(as_json(summary)) == stored("fidelity")
    over = as_json(summary)["defaults_over_worlds"]
    assert over["fastest_acceptable_speed"] == {"by_world": [8.0, 8.0], "none": 0,
                                                "own_world": 8.0, "mean": 8.0, "std": 0.0,
                                                "min": 8.0, "max": 8.0}
    assert over["heuristic_iterations_at_1N"]["none"] == 2  # its trial failed on each world
    assert over["heuristic_iterations_at_1N"]["mean"] is None
    from drake_clamp.report.markdown import fidelity_markdown
    assert "| fastest_acceptable_speed | 8 | 8 +/- 0 | 8-8 | 8, 8 | 0 |" in fidelity_markdown(summary)
    out = as_json(summary)
    assert out["effects"] == [e.name for e in EFFECTS]
    assert out["rows"][0]["fastest_acceptable_speed_unmeasured_feedforward"] == 8.0
    assert out["rows"][0]["shear_threshold_N"] == 6.0


def test_the_latency_study_has_todays_keys(speed_limits):
    """The latency study's JSON (``examples/latency_sensitivity.py --json``) from the
    hand-made speed limits."""
    study = LatencyStudy([LatencyRow(0.0, speed_limits), LatencyRow(0.02, speed_limits)],
                         speeds=[16, 64], gp_locations_m=[0.315])
    assert skeleton(as_json(study)) == stored("latency")


def test_the_robot_commands_summaries_have_todays_keys(tmp_path, replayed):
    """``fit`` (GP and LOESS), ``next-location``, ``trajectory`` and ``import-bag`` on
    hand-written robot logs and a bag of five still steps (each under a second); on a robot,
    ``replay``'s summary is the replay's with the robot's two keys."""
    from test_hardware import hand_written_log
    scenario = Scenario()
    logs = [hand_written_log(tmp_path / f"robot_{i}.csv", x, seed=i)
            for i, x in enumerate((0.335, 0.395))]
    fitted = hardware.fit(scenario, logs, tmp_path / "gp.json")
    assert skeleton(as_json(fitted)) == stored("fit_gp")
    assert as_json(fitted)["prior_mean"] == fitted.fitted["prior_mean"]
    assert skeleton(as_json(hardware.fit(scenario, logs[:1], tmp_path / "loess.json"))) == \
        stored("fit_loess")
    nl = hardware.next_location(scenario, logs, candidates="0.315:0.415:0.010")
    assert skeleton(as_json(nl)) == stored("next_location")
    tr = hardware.trajectory(scenario, tmp_path / "gp.json", 0.365, 4.0, tmp_path / "t.json",
                             rate_hz=50.0)
    assert skeleton(as_json(tr)) == stored("trajectory")
    t = np.arange(0.0, 10.0, 0.01)
    step = np.floor(t / 2.0)
    q = np.column_stack([-2.3 + 0.001 * step, 1.9 + 0.002 * step, 0.44 - 0.001 * step])
    zero = 0 * t
    wrench = np.column_stack([0.1 + zero, zero, -(1.0 + step), zero, 0.01 + zero, zero])
    bag = write_bag(tmp_path / "bag", t, list(JOINT_NAMES), q, wrench)
    imported = hardware.import_bag(scenario, bag, "/joint_states", ",".join(JOINT_NAMES),
                                   "/wrench", tmp_path / "bag.csv", location_m=0.415)
    assert imported.settled_steps == 5
    assert skeleton(as_json(imported)) == stored("import_bag")
    streams = {"late_messages": 3, "longest_gap_s": 0.066, "stopped_on_stream_loss": False}
    on_robot = hardware.RobotReplay(replayed, "lcm", "udpm://239.255.76.67:7667?ttl=0", streams)
    assert as_json(on_robot) == {**as_json(replayed), "robot": "lcm",
                                 "lcm_url": "udpm://239.255.76.67:7667?ttl=0", **streams}


def _drill_run(method: str, through: bool):
    """A ``DrillRun`` of ``method`` by hand (a run takes 15 s): with the breakthrough, or
    one whose clamp failed (no breakthrough, no wall time)."""
    from drake_clamp.experiments.drill_through import (Breakthrough, DrillFigures, DrillRun,
                                                       DrillRunSummary)
    from drake_clamp.experiments.spatial_clamp import ClampCounters
    clamp = ClampCounters(succeeded=through, failure_reason="" if through else "x",
                          iterations=10, increments=10, corrections=0, probes=24,
                          filter_updates=10)
    figures = DrillFigures(0.5, 6000.0, 2.54, 0.0254, [0.0254, 0.0762], True, 3.15, 8.49,
                           0.0017, "ISCAR", 8.49, 0.0017)
    summary = DrillRunSummary(method=method, clamp=clamp, drill=figures, succeeded=False,
                              failure_reason="the clamp failed: x", safety_stop=None)
    if through:
        b = Breakthrough([0.3, 0.3], [0.005, 0.02], 10.1, [0.0] * 6, 10.0, 1.1, 9.0, 11.2,
                         [0.3, 0.3], [0.005, 0.02], [6.5, 8.0], 0.9, False, 9.0, 1.36, 1.36,
                         0.0, True)
        summary = replace(summary, breakthrough=b, succeeded=True, failure_reason="",
                          wall_s=12.0, clamp_time_s=21.1, cycle_time_s=25.5)
    return DrillRun(summary, np.zeros(1), np.zeros((1, 6)), np.zeros(1), np.zeros(6))


def test_the_drill_summary_has_todays_keys():
    """``drill.json`` (``DrillCampaign``: tests/data/drill.keys, the untyped ``jobs.drill``'s
    at commit 40ac13b with issue 31's keys added) from hand-made runs through the same constructors;
    a run without a breakthrough leaves it (and its wall time) out, keeps ``safety_stop``."""
    from drake_clamp.experiments.drill_through import (DRILL_STATION, DRILL_STATION_WHY,
                                                       METHODS, DrillCampaign, DrillLocation)
    runs = {m: _drill_run(m, True) for m in METHODS}
    location = DrillLocation(location_m=[0.375, 0.0], clamp=runs[METHODS[0]].summary.clamp,
                             runs=runs, succeeded=True)
    campaign = DrillCampaign(locations=(location,), drill=runs[METHODS[0]].summary.drill,
                             station_overrides=DRILL_STATION,
                             station_overrides_why=DRILL_STATION_WHY, succeeded=True,
                             wall_time_s=1.0)
    assert skeleton(as_json(campaign)) == stored("drill")
    failed = _drill_run(METHODS[0], False).summary
    guard = {"safety_stop", "stopped_on_safety", "safety_channel", "saturated_channels"}
    assert set(as_json(failed)) == {"method", "clamp", "drill", "succeeded", "failure_reason",
                                    *guard}
    issue31 = {"clamp_force_min_fraction", "lifted_off", "breakthrough_detected_s",
               "breakthrough_geometric_s", "feed_mm_per_rev", "drill_diameter_mm", "thrust_N",
               "thrust_model_source"}
    assert set(failed.outcome()) == {"succeeded", "failure_reason", *guard, *issue31}
    assert failed.outcome()["lifted_off"] is None  # no drilling, nothing to say
    assert issue31 <= set(as_json(campaign)["locations"][0])  # per location, flat
    assert as_json(failed)["safety_channel"] is None and as_json(failed)["saturated_channels"] == []
    empty = replace(campaign, locations=(), drill=None, succeeded=True)
    assert as_json(empty)["drill"] == [] and as_json(empty)["locations"] == []
    with pytest.raises(FrozenInstanceError):
        campaign.succeeded = False


def test_the_spatial_clamp_result_has_the_keys_of_the_untyped_dict(spatial_clamp_3N):
    """``run_spatial_clamp``'s result (tests/data/spatial_clamp.keys: the keys of the dict
    it returned at commit 40ac13b, less ``settled``, its traces for plots) on a short clamp
    (to 3 N, shared with test_spatial_clamp)."""
    _, result = spatial_clamp_3N
    assert result.succeeded, result.failure_reason
    assert skeleton(as_json(result)) == stored("spatial_clamp")
    assert np.asarray(as_json(result)["stiffness"]).shape == (6, 6)
    times, kinds, W = result.settled
    assert len(times) == len(kinds) == len(W) == result.probes + result.iterations
