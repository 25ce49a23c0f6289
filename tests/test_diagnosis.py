"""The failure advice alone (drake_clamp.diagnosis, no Drake): a log's rows and a
stand-in for the run's trace."""

from types import SimpleNamespace

import numpy as np

from drake_clamp import methods
from drake_clamp.diagnosis import (explain_heuristic_failure,
                                               explain_stiffness_failure)
from drake_clamp.scenario import Scenario


class _Trace(dict):
    """What the advice reads of a Trace: the measured wrench, the times, the kinematics."""

    def __init__(self, wrench, time_s):
        super().__init__(wrench_measured=np.asarray(wrench, dtype=float))
        self.time_s = np.asarray(time_s, dtype=float)
        self.station = SimpleNamespace(kinematics=SimpleNamespace(jacobian=lambda q: np.eye(3)))


def _rows(forces, kinds):
    return [{"F_z_N": f, "F_x_N": 0.0, "T_y_Nm": 0.0, "kind": kind, "time_s": float(i),
             **{f"theta_{j}_rad": 0.0 for j in (1, 2, 3)},
             **{f"theta_cmd_{j}_rad": 0.0 for j in (1, 2, 3)}}
            for i, (f, kind) in enumerate(zip(forces, kinds))]


def test_a_run_out_of_steps_is_told_the_steps_it_needs_in_scenario_fields():
    scenario = Scenario()
    rows = _rows([0.0, 1.0, 2.0], ["start", "increment", "increment"])
    counters = {"increments": 2, "corrections": 0, "iterations": 20}
    trace = _Trace([[2.0, 0.0, 0.0]], [2.0])
    args = ("no convergence within max_steps", counters, rows, trace, np.zeros(3), scenario)
    heuristic = explain_heuristic_failure(*args)
    # 20 steps reached 2 N of 10 N: 1.2 x 20 x 10 / 2 = 120 steps would reach it (+20%).
    assert scenario.heuristic.target_normal_force_N == scenario.stiffness.target_normal_force_N == 10
    assert heuristic == ("no convergence within max_steps after 2 increments and 0 corrections "
                         "(F_z 2.0 N of 10 N): try heuristic.max_steps >= 120")
    assert methods.HEURISTIC.explain_failure(*args) == heuristic
    stiffness = explain_stiffness_failure(*args)
    assert stiffness.endswith("(F_z 2.0 N of 10 N): try stiffness.max_steps >= 120")
    assert methods.STIFFNESS.explain_failure(*args) == stiffness
    assert "--" not in heuristic + stiffness  # scenario fields, never flags
    assert explain_heuristic_failure("x", counters, [], trace, np.zeros(3), scenario) == "x"



def test_a_run_whose_clamp_force_fell_away_is_told_what_to_change():
    """The safety stop's floor (F_z below it after contact) is no channel over its limit; the
    advice names the field of each controller's move and the floor itself."""
    scenario = Scenario()
    rows = _rows([0.0, 4.0, 8.3, 0.23], ["start", "increment", "increment", "correction"])
    counters = {"increments": 2, "corrections": 1, "iterations": 3}
    trace = _Trace([[8.3, 0.0, 0.0], [0.23, 0.0, 0.0]], [2.0, 3.0])
    reason = ("normal force fell below its floor after contact (F_z 0.23 N < 0.25 N: the tool "
              "left the workpiece)")
    args = (reason, counters, rows, trace, np.zeros(3), scenario)
    stiffness = explain_stiffness_failure(*args)
    assert "F_z up to 8.30 N before" in stiffness
    assert "try a smaller stiffness.normal_force_increment_N" in stiffness
    assert "safety.normal_floor_N: 0" in stiffness
    assert "try a smaller heuristic.increment_m" in explain_heuristic_failure(*args)
