"""Integration: the stiffness-based interaction (our synchronized variant) reaches 10 N at
415 mm inside the thresholds in fewer iterations and less time than the heuristic on the same
seed, under the same safety limits; the threshold procedure; the table's statistics."""

import pytest

from drake_clamp.experiments.chapter4 import threshold_procedure, trial
from drake_clamp.scenario import Scenario


def test_stiffness_estimation_needs_fewer_iterations_and_less_time_than_the_heuristic():
    scenario = Scenario()
    heuristic = trial(scenario, "heuristic", 0.0012, seed=4)  # about 1 N per increment
    stiffness = trial(scenario, "stiffness", 1.0, seed=4, variant="synchronized")
    for result in (heuristic, stiffness):
        assert result["succeeded"], result["failure_reason"]
        assert result["final_normal_force_N"] >= 10.0
        assert result["final_abs_shear_N"] <= 7.5 and result["final_abs_torque_Nm"] <= 0.15
        # the one shared set of safety limits held over the whole run
        assert result["peak_abs_shear_N"] <= scenario.safety.shear_N
        assert result["peak_abs_torque_Nm"] <= scenario.safety.torque_Nm
    assert 0.7 < heuristic["normal_force_increment_N"] < 1.3
    # Table 4.2's claim is about 4x in iterations; ask for 2x of each, a margin for the seed.
    assert heuristic["iterations"] >= 2 * stiffness["iterations"]
    assert heuristic["duration_s"] >= 2 * stiffness["duration_s"]


def test_threshold_procedure_measures_the_minimum_move_effect():
    result = threshold_procedure(Scenario(), trials=2)
    # Section 4.1.2: thresholds are the |F_x| and |T_y| that one minimum joint move produces;
    # the thesis measured 7.5 N and 0.15 N m on the real robot.
    assert 3.0 < result["shear_threshold_N"] < 15.0
    assert 0.05 < result["torque_threshold_Nm"] < 0.4
    assert result["shear_threshold_N"] == max(result["per_joint_shear_N"])


def test_table_rows_are_means_and_sample_deviations_and_the_ratios_use_the_nearest_1N():
    from drake_clamp.experiments.chapter4 import _row, ratios_at_1N, table_markdown

    def fake(algorithm, increment, iterations, corrections, duration, succeeded=True, final=10.1):
        return {"algorithm": algorithm, "normal_force_increment_N": increment,
                "iterations": iterations, "correction_share_percent": 100 * corrections / iterations,
                "final_normal_force_N": final, "peak_abs_shear_N": 5.0 + iterations / 100,
                "peak_abs_torque_Nm": 0.1, "duration_s": duration, "succeeded": succeeded,
                "failure_reason": "" if succeeded else "shear force over its safety limit"}

    heuristic = _row("heuristic", "as_written", 1.03,
                     [fake("heuristic", 1.0, 46, 34, 60.0, final=10.0),
                      fake("heuristic", 1.1, 50, 38, 64.0, final=10.4)])
    assert heuristic["iterations_mean"] == 48 and heuristic["iterations_std"] == pytest.approx(2 ** 1.5)
    assert heuristic["correction_share_percent_mean"] == pytest.approx((34 / 46 + 38 / 50) * 50)
    assert heuristic["duration_s_mean"] == 62.0 and heuristic["duration_s_std"] == pytest.approx(2 ** 1.5)
    assert heuristic["final_normal_force_N_std"] == pytest.approx(0.4 / 2 ** 0.5)
    assert heuristic["peak_abs_shear_N"] == pytest.approx(5.5) and heuristic["success_rate"] == 1.0
    far = _row("heuristic", "as_written", 1.62, [fake("heuristic", 1.6, 40, 20, 50.0)] * 2)
    synchronized = _row("stiffness", "synchronized", 1.0, [fake("stiffness", 1.0, 12, 1, 15.5)] * 2)
    written = _row("stiffness", "joint_by_joint", 1.0,
                   [fake("stiffness", 1.0, 3, 0, 9.0, succeeded=False), fake("stiffness", 1.0, 11, 0, 14.0)])
    rows = [heuristic, far, synchronized, written]
    ratios = ratios_at_1N(rows, "synchronized")
    assert ratios["iteration_ratio_at_1N"] == pytest.approx(4.0)
    assert ratios["time_ratio_at_1N"] == pytest.approx(4.0)
    # A cell with a failed trial has no ratio: a failed run's count is not a clamping's cost.
    assert written["success_rate"] == 0.5
    assert ratios_at_1N(rows, "joint_by_joint")["time_ratio_at_1N"] is None
    text = table_markdown({"rows": [heuristic, synchronized]})
    assert "48.0 ± 2.8" in text and "| stiffness, synchronized | 1.00 | 12.0 ± 0.0" in text
    assert "| 5.5 (5.5 ± 0.0) |" in text  # peak shear: the worst trial, then mean ± std
