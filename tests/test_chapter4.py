"""Integration: the stiffness-based interaction reaches 10 N at 415 mm inside the thresholds
in fewer iterations than the heuristic on the same seed; the threshold procedure."""

import pytest

from drake_clamp.experiments.chapter4 import threshold_procedure, trial
from drake_clamp.scenario import Scenario


def test_stiffness_estimation_needs_fewer_iterations_than_the_heuristic():
    scenario = Scenario()
    heuristic = trial(scenario, "heuristic", 0.0012, seed=4)  # about 1 N per increment
    stiffness = trial(scenario, "stiffness", 1.0, seed=4)
    for result in (heuristic, stiffness):
        assert result["succeeded"], result["failure_reason"]
        assert result["final_normal_force_N"] >= 10.0
        assert result["final_abs_shear_N"] <= 7.5 and result["final_abs_torque_Nm"] <= 0.15
    assert 0.7 < heuristic["normal_force_increment_N"] < 1.3
    assert stiffness["iterations"] < heuristic["iterations"]


def test_threshold_procedure_measures_the_minimum_move_effect():
    result = threshold_procedure(Scenario(), trials=2)
    # Section 4.1.2: thresholds are the |F_x| and |T_y| that one minimum joint move produces;
    # the thesis measured 7.5 N and 0.15 N m on the real robot.
    assert 3.0 < result["shear_threshold_N"] < 15.0
    assert 0.05 < result["torque_threshold_Nm"] < 0.4
    assert result["shear_threshold_N"] == max(result["per_joint_shear_N"])


def test_table_rows_are_means_and_sample_deviations_and_the_ratio_uses_the_nearest_1N():
    from drake_clamp.experiments.chapter4 import _ratio_at_1N, _row, table_markdown

    def fake(algorithm, increment, iterations, corrections):
        return {"algorithm": algorithm, "normal_force_increment_N": increment,
                "iterations": iterations, "correction_share_percent": 100 * corrections / iterations,
                "final_normal_force_N": 10.1, "max_abs_shear_N": 5.0, "max_abs_torque_Nm": 0.1,
                "succeeded": True, "failure_reason": ""}

    heuristic = _row("heuristic", 1.03, [fake("heuristic", 1.0, 46, 34), fake("heuristic", 1.1, 50, 38)])
    assert heuristic["iterations_mean"] == 48 and heuristic["iterations_std"] == pytest.approx(2 ** 1.5)
    assert heuristic["correction_share_percent_mean"] == pytest.approx((34 / 46 + 38 / 50) * 50)
    far = _row("heuristic", 1.62, [fake("heuristic", 1.6, 40, 20), fake("heuristic", 1.6, 40, 20)])
    stiffness = _row("stiffness", 1.0, [fake("stiffness", 1.0, 12, 1), fake("stiffness", 1.0, 12, 1)])
    assert _ratio_at_1N([heuristic, far, stiffness]) == pytest.approx(4.0)
    text = table_markdown({"rows": [heuristic, stiffness]})
    assert "48.00 ± 2.83" in text and "| stiffness | 1.00 | 12.00 ± 0.00" in text
