"""The fidelity study's effects (``experiments.fidelity``): defaults by evidence, the cases
it runs, and its command's input checks.  Each effect's device model is tested by hand in
``test_devices.py`` (streaming, velocity deadband, encoders, calibration error, noise and
tare) and ``test_station_model.py`` (joint friction)."""

import copy

import pytest

from drake_clamp.cli import main
from drake_clamp.experiments.fidelity import (EFFECT_NAMES, EFFECTS, defaults, effect, ideal,
                                              study_cases)
from drake_clamp.scenario import Scenario


def test_the_issue_s_effects_are_all_studied():
    for name in ("velocity_deadband", "command_streaming", "joint_friction",
                 "encoder_resolution", "ft_calibration_error"):
        assert name in EFFECT_NAMES
    for e in EFFECTS:
        assert len(e.sizes) == 3 and len(set(e.sizes)) == 3, e.name
        assert e.off not in e.sizes or e.off == e.documented, e.name


def test_defaults_by_evidence_documented_effects_on_at_their_size_assumptions_off():
    scenario = Scenario()
    for e in EFFECTS:
        if e.documented is not None:
            assert e.size_of(scenario) == pytest.approx(e.documented), e.name
            assert not e.source.startswith("assumption"), e.name
        else:
            assert e.size_of(scenario) == e.off, e.name
            assert e.source.startswith("assumption"), e.name
    on = {d.effect for d in defaults()}
    assert on == {e.name for e in EFFECTS if e.documented is not None}
    assert scenario.station.arm.encoder_counts_per_turn == [3686400.0, 3686400.0, 2534400.0]


def test_each_effect_alone_differs_from_the_ideal_station_only_in_that_effect():
    scenario = Scenario()
    cases = study_cases(scenario)
    assert [c[0] for c in cases][0] == "ideal" and [c[0] for c in cases][-2:] == ["defaults", "all"]
    assert len(cases) == 1 + sum(len(e.sizes) for e in EFFECTS) + 2
    base = ideal(scenario)
    for e in EFFECTS:
        assert e.size_of(base) == e.off
    for name, size, s in cases[1:-2]:
        for e in EFFECTS:
            assert e.size_of(s) == pytest.approx(size if e.name == name else e.off), (name, e.name)
    together = cases[-1][2]
    for e in EFFECTS:
        expected = e.documented if e.documented is not None else e.sizes[1]
        assert e.size_of(together) == pytest.approx(expected), e.name
    # Nothing else of the scenario changes.
    s = copy.deepcopy(cases[1][2])
    assert s.heuristic == scenario.heuristic and s.station.beam == scenario.station.beam


def test_friction_sizes_the_wrist_at_half_the_large_actuators():
    s = effect("joint_friction").apply(Scenario(), 0.3)
    assert s.station.arm.joint_coulomb_friction_Nm == [0.3, 0.3, 0.15]
    assert s.station.arm.joint_viscous_friction_Nm_s_per_rad == pytest.approx([0.06, 0.06, 0.03])


def test_the_command_refuses_an_unknown_effect(capsys, tmp_path):
    with pytest.raises(SystemExit) as exit_info:
        main(["fidelity", "--effects", "gravity_wells", "--out", str(tmp_path / "f")])
    assert exit_info.value.code == 2
    assert "unknown effect gravity_wells" in capsys.readouterr().err
    assert not (tmp_path / "f").exists()


def test_effects_none_runs_the_ideal_and_defaults_rows_alone():
    """``--effects none``: no effect's rows and no all-together row (it would be the
    defaults again); one documented effect alone adds its three sizes and no all row."""
    from drake_clamp.cli import build_parser

    args = build_parser().parse_args(["fidelity", "--effects", "none"])
    assert args.effects == ()
    assert [name for name, _, _ in study_cases(Scenario(), ())] == ["ideal", "defaults"]
    documented = next(e for e in EFFECTS if e.documented is not None)
    rows = [name for name, _, _ in study_cases(Scenario(), (documented.name,))]
    assert rows == ["ideal"] + [documented.name] * len(documented.sizes) + ["defaults"]


def test_the_table_says_where_slow_replays_fail_and_fast_ones_pass():
    from drake_clamp.experiments.chapter4 import ThresholdProcedure
    from drake_clamp.experiments.fidelity import (FidelityRow, FidelitySummary, HeuristicAt1N,
                                                  LearningRun)
    from drake_clamp.experiments.sensitivity import SpeedSweep
    from drake_clamp.report.markdown import fidelity_markdown

    def sweep(speeds, thesis, feedforward=None):
        return SpeedSweep(tracking_gain_per_s=0.0 if feedforward is None else 2.0,
                          fastest_acceptable_speed=max(speeds),
                          fastest_acceptable_speed_thesis_limits=max(thesis, default=None),
                          acceptable_speeds=speeds, acceptable_speeds_thesis_limits=thesis,
                          failed_at_speed=None, failed_on=[], stopped_on_safety_at=[],
                          replays=[], feedforward_only=feedforward,
                          velocity_limit_speed=None if feedforward is None else 20.0)

    location = sweep([4.0, 8.0, 16.0], [], feedforward=sweep([1.0, 2.0], [1.0]))
    row = FidelityRow(
        effect="velocity_deadband", size=0.005, unit="rad/s", source="assumption",
        documented=False, learning=LearningRun(True, 60, 30.0, 10.1),
        learned_location=location, unmeasured_location=location, gp_measurements_succeeded=True,
        heuristic_at_1N=HeuristicAt1N(1.03, 1.0, None, [40, 41, 90], False, ["shear"]),
        threshold_procedure=ThresholdProcedure([7.7, 1.0, 1.0], [0.196, 0.1, 0.1], 7.7, 0.196, 1))
    summary = FidelitySummary(rows=[row], effect_details=(), defaults=[], speeds=[1, 2, 4, 8, 16],
                              gp_locations_m=[0.315], heuristic_trials=3, threshold_trials=1)
    line = fidelity_markdown(summary).splitlines()[2]
    assert line.startswith("| velocity_deadband | 0.005 rad/s | 16x (from 4x) / none | 2x / 1x |")
    assert "fails 1/3" in line and "7.70 / 0.196" in line


def test_the_unmeasured_sweep_refuses_a_measured_location():
    """Unmeasured means unmeasured: the GP map of the unmeasured-location sweep is measured
    at 315, 415, 365 and 335 mm; a replay location at one of them is refused before
    anything runs."""
    from drake_clamp.experiments.fidelity import fidelity_study
    from drake_clamp.experiments.sensitivity import GP_LOCATIONS_M, replay_speed_limits
    from drake_clamp.experiments.unmeasured import UnmeasuredLocationError
    from drake_clamp.scenario import Scenario, with_overrides

    # the default replay location (360 mm) is 5 mm from the nearest measured one (365 mm)
    assert min(abs(x - Scenario().pose_map.replay_location_m) for x in GP_LOCATIONS_M) \
        == pytest.approx(0.005)
    measured = with_overrides(Scenario(), {"pose_map.replay_location_m": 0.3355})
    with pytest.raises(UnmeasuredLocationError, match="0.50 mm"):
        replay_speed_limits(measured)
    with pytest.raises(UnmeasuredLocationError):
        fidelity_study(measured)
