"""The station's default discretization (time step 5 ms, 10 beam links) pins the calibration, the
scripted push and the learning run to the figures docs/station.md and docs/benchmarks.md
report, within the F/T sensor's own noise.

A change that makes the simulation faster (a coarser step, fewer links, cheaper devices)
must leave these figures where they are; the discretization table (docs/benchmarks.md) shows
that a 10 ms step or 6 links would not (the push's final F_z moves by 0.2-0.3 N, four to five
noise standard deviations).  The tolerances are one standard deviation of the sensor noise at the
reading (its resolution), two steps and two seconds of the learning run, and 0.5 %
of a probed stiffness.
"""

import pytest

from drake_clamp.experiments.interaction import run_interaction
from drake_clamp.experiments.push import push_summary, run_push
from drake_clamp.scenario import Scenario, StationConfig

# Measured at the default scenario (docs/station.md, "Measured figures").
CALIBRATION_N_PER_MM = {"robot_normal_N_per_mm": 5.178, "robot_shear_N_per_mm": 6.291,
                        "beam_normal_N_per_mm": 0.1777, "beam_axial_N_per_mm": 9.529}
PUSH = {"final_normal_force_N": 9.844, "max_abs_shear_N": 7.696, "max_abs_torque_Nm": 1.885}
LEARN = {"iterations": 78, "duration_s": 94.9, "final_normal_force_N": 10.79}
# The conftest's ``learned_4N`` run (the same heuristic to 4 N at 120 s), measured 2026-12-22.
LEARN_4N = {"iterations": 30, "duration_s": 36.54, "final_normal_force_N": 4.447}


def test_the_default_discretization_keeps_the_calibration(default_calibration):
    scenario = Scenario()
    assert (scenario.station.time_step_s, scenario.station.beam.num_links) == (0.005, 10)
    assert repr(scenario.station) == repr(StationConfig())  # what the fixture measured
    measured = default_calibration  # measure_stiffness(scenario.station)
    for name, value in CALIBRATION_N_PER_MM.items():
        assert getattr(measured, name) == pytest.approx(value, rel=0.005), name


def test_the_default_discretization_keeps_the_push():
    scenario = Scenario()
    sensor = scenario.station.sensor
    push = push_summary(run_push(scenario.station, scenario.push), scenario.push)
    for (name, value), std in zip(PUSH.items(), sensor.resolution):
        assert getattr(push, name) == pytest.approx(value, abs=std), name


def assert_learning_run(summary, figures, noise_N):
    assert summary.succeeded
    assert summary.iterations == pytest.approx(figures["iterations"], abs=2)
    assert summary.duration_s == pytest.approx(figures["duration_s"], abs=2.0)
    assert summary.final_normal_force_N == pytest.approx(figures["final_normal_force_N"],
                                                         abs=noise_N)


def test_the_default_discretization_keeps_the_learning_run_to_4N(learned_4N):
    """The first 30 steps of the learning run (to 4 N), shared with test_chapter3; the whole
    run to 10 N is the slow set's."""
    scenario, result = learned_4N
    assert_learning_run(result.summary, LEARN_4N, scenario.station.sensor.resolution[0])


@pytest.mark.slow
def test_the_default_discretization_keeps_the_learning_run_to_10N():
    scenario = Scenario()
    assert_learning_run(run_interaction(scenario, "heuristic").summary, LEARN,
                        scenario.station.sensor.resolution[0])
