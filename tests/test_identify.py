"""drake-clamp identify: the problem file's checks, the fit/validation split, the study's
resumption from SQLite, the re-simulation of a recorded log, the recovery of a hidden world
parameter from the station's own recordings, and the identified scenario file."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from drake_clamp.cli import main
from drake_clamp.experiments import identify as ident
from drake_clamp.experiments.identify import (Evaluation, IdentifyError, load_problem,
                                              log_sigma, open_study, resimulate_log, search)
from drake_clamp.experiments.interaction import run_interaction
from drake_clamp.learning.interaction_log import write_log
from drake_clamp.report.identify import scenario_yaml
from drake_clamp.scenario import Scenario, load_scenario, with_overrides
from drake_clamp.scenario.world import draw_world

DIAGRAMS = Path(__file__).resolve().parents[1] / "diagrams"
PARAMETER = {"name": "damping", "field": "station.arm.joint_damping_ratio", "range": [0.3, 1.5],
             "reason": "unpublished servo tuning"}
TARGET = {"name": "n_i", "source": "Table 4.2", "role": "fit", "run": "heuristic",
          "increment_N": 1.03, "figure": "iterations", "value": 47.42, "tolerance": 3.95}


def _problem(tmp_path, parameters=None, targets=None, **extra):
    data = {"parameters": parameters if parameters is not None else [PARAMETER],
            "targets": targets if targets is not None else
            [TARGET, {**TARGET, "name": "v", "role": "validation"}], **extra}
    path = tmp_path / "problem.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize("change, where", [
    (lambda p, t: p[0].update(field="station.arm.joint_damping"), "parameters[0].field"),
    (lambda p, t: p[0].update(range=[1.5, 0.3]), "parameters[0].range"),
    (lambda p, t: p[0].update(range=[0.8, 1.5]), "parameters[0].range"),  # misses 0.7
    (lambda p, t: p[0].update(reason=" "), "parameters[0].reason"),
    (lambda p, t: p[0].update(field="station.arm.velocity_time_constant_s", range=[0.01, 0.1]),
     "parameters[0].scale"),
    (lambda p, t: p[0].update(field="station.arm.velocity_time_constant_s", range=[0.01, 0.1],
                              scale=[1.0, 1.0, 1.0]), "parameters[0].scale"),  # not 0.027
    (lambda p, t: p.extend([{**PARAMETER, "name": f"p{k}"} for k in range(5)]), "parameters"),
    (lambda p, t: p.append(dict(PARAMETER)), "parameters[].name"),
    (lambda p, t: t[0].update(role="train"), "targets[0].role"),
    (lambda p, t: t[0].update(tolerance=0.0), "targets[0].tolerance"),
    (lambda p, t: t[0].update(figure="speed"), "targets[0].figure"),
    (lambda p, t: t[0].pop("source"), "targets[0].source"),
    (lambda p, t: t[0].update(units="count"), "targets[0].units"),
    (lambda p, t: t[1].update(role="fit"), "targets[].role"),  # two fit, no validation
])
def test_a_bad_problem_file_is_one_line_naming_the_field(tmp_path, change, where):
    parameters = [dict(PARAMETER)]
    targets = [dict(TARGET), {**TARGET, "name": "v", "role": "validation"}]
    change(parameters, targets)
    path = _problem(tmp_path, parameters, targets)
    with pytest.raises(IdentifyError) as error:
        load_problem(path, Scenario())
    message = str(error.value)
    assert message.startswith(f"{path}: {where}: ") and "\n" not in message


def test_the_command_line_refuses_a_bad_problem_before_anything_runs(tmp_path, capsys):
    path = _problem(tmp_path, targets=[{**TARGET, "role": "train"}])
    assert main(["identify", "--targets", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "targets[0].role: one of fit, validation" in err
    assert not (tmp_path / "out" / "identify.db").exists()


def test_a_log_without_commanded_angles_is_refused(tmp_path):
    log = tmp_path / "bag.csv"
    log.write_text("time_s,tool_location_m,F_z_N,F_x_N,T_y_Nm,theta_1_rad,theta_2_rad,"
                   "theta_3_rad,kind,accepted\n0.3,0.415,0,0,0,-2.31,1.87,0.44,step,1\n")
    path = _problem(tmp_path, targets=[], logs=[{"path": "bag.csv", "role": "fit"}])
    with pytest.raises(IdentifyError, match=r"logs\[0\]\.path: .*no commanded angles"):
        load_problem(path, Scenario())


def test_only_the_fit_targets_enter_the_misfit(tmp_path):
    targets = [TARGET, {**TARGET, "name": "share", "figure": "correction_share_percent",
                        "value": 75.3, "tolerance": 6.64},
               {**TARGET, "name": "v1", "role": "validation", "increment_N": 0.67,
                "value": 59.85, "tolerance": 7.49},
               {**TARGET, "name": "v2", "role": "validation", "run": "stiffness",
                "increment_N": 1.0, "value": 11.42, "tolerance": 0.53}]
    problem = load_problem(_problem(tmp_path, targets=targets), Scenario())
    assert problem.runs == [("heuristic", 1.03), ("heuristic", 0.67), ("stiffness", 1.0)]
    run = {"succeeded": True, "failure_reason": "", "normal_force_increment_N": 1.0}
    results = [{**run, "iterations": 50.0, "correction_share_percent": 70.0},
               {**run, "iterations": 500.0, "correction_share_percent": 0.0},  # far off
               {**run, "iterations": 40.0, "correction_share_percent": 0.0}]
    e = ident._figures(problem, Scenario(), results)
    by_hand = ((50 - 47.42) / 3.95) ** 2 + ((70 - 75.3) / 6.64) ** 2  # 0.4266 + 0.6371
    assert e.misfit == pytest.approx(by_hand) and e.misfit == pytest.approx(1.0637, abs=1e-3)
    assert e.targets == {"n_i": 50.0, "share": 70.0, "v1": 500.0, "v2": 40.0}
    failed = [{**results[0], "succeeded": False, "failure_reason": "T_y"}, *results[1:]]
    assert ident._figures(problem, Scenario(), failed).misfit == math.inf


def test_a_study_resumes_from_its_sqlite_file(tmp_path, monkeypatch):
    """The optimizer's bookkeeping, on an analytic misfit (the damping ratio's distance
    from 1.1) in place of the simulations: a second run adds only the trials missing, an
    interrupted trial is run again, another problem's study is refused."""
    problem = load_problem(_problem(tmp_path), Scenario())
    asked = []

    def fake(problem, base, candidates, gain, backend=None, description="", show_progress=True):
        asked.extend(c["damping"] for c in candidates)
        return [Evaluation({"n_i": c["damping"], "v": 0.0}, {}, {}, (c["damping"] - 1.1) ** 2, [])
                for c in candidates]

    monkeypatch.setattr(ident, "evaluate_many", fake)
    storage = tmp_path / "identify.db"
    search(problem, Scenario(), open_study(problem, storage), 3, 1.0)
    assert len(asked) == 4 and asked[0] == pytest.approx(0.7)  # the defaults, then 3 trials
    interrupted = open_study(problem, storage).ask(ident._distributions(problem))
    left = interrupted.params["damping"]
    study = open_study(problem, storage)  # fails the interrupted trial and queues it again
    search(problem, Scenario(), study, 5, 1.0)
    assert len(asked) == 6 and asked[4] == pytest.approx(left)
    assert len(ident.evaluated(study, "search")) == 5 and len(ident.evaluated(study, "default")) == 1
    other = load_problem(_problem(tmp_path, [{**PARAMETER, "range": [0.3, 1.4]}]), Scenario())
    with pytest.raises(IdentifyError, match="another problem"):
        open_study(other, storage)


def _hidden_world(location_m: float, duration_s: float, free=("beam_thickness_tolerance_m",)):
    """A station whose world draws only the ``free`` tolerances (seed 11), logging a
    heuristic run of ``duration_s`` at ``location_m`` with its own sensor seed (7)."""
    zero = {f"station.world.{n}": 0.0 for n in (
        "beam_thickness_tolerance_m", "beam_width_tolerance_m",
        "youngs_modulus_tolerance_fraction", "mount_stiffness_tolerance_fraction",
        "clamp_length_tolerance_m", "guide_position_tolerance_m",
        "servo_stiffness_tolerance_fraction", "link_length_tolerance_m",
        "joint_zero_offset_tolerance_rad", "sensor_mounting_tolerance_rad",
        "tool_mass_tolerance_fraction") if n not in free}
    return with_overrides(Scenario(), {
        "variation.enabled": False, "station.world.tolerances": "published",
        "station.world.seed": 11, "station.sensor.seed": 7, "station.tool_location_m": location_m,
        "heuristic.max_duration_s": duration_s, **zero})


def test_a_re_simulated_log_is_its_recording_up_to_the_sensor_noise():
    """The log's commands, held from the previous row's time, reproduce the run: exactly
    on the same noise seed, within the sensor's noise on another."""
    recorded = _hidden_world(0.415, 3.8, free=())
    log = run_interaction(recorded, "heuristic").log
    assert len(log) == 3 and len(set(log.kinds)) == 3  # the seat, increments, corrections
    same = resimulate_log(recorded, log)
    np.testing.assert_allclose(same, log.wrench, atol=1e-6)
    other = resimulate_log(with_overrides(recorded, {"station.sensor.seed": 0}), log)
    z = (other - log.wrench) / log_sigma(recorded)
    assert 0.3 < np.sqrt(np.mean(z ** 2)) < 2.0  # noise of std 1 in these units


def _record(tmp_path, scenario_at):
    for name, location in (("fit", 0.415), ("validation", 0.365)):
        write_log(run_interaction(scenario_at(location), "heuristic").log, tmp_path / f"{name}.csv")
    return [{"path": "fit.csv", "role": "fit"}, {"path": "validation.csv", "role": "validation"}]


THICKNESS = {"name": "beam_thickness_m", "field": "station.beam.thickness_m",
             "range": [0.00305, 0.00325], "reason": "the bar's +/- 0.1 mm"}
MOUNT = {"name": "mount_N_per_m", "field": "station.beam.mount_axial_stiffness_N_per_m",
         "range": [8096.0, 12144.0], "reason": "+/- 20%"}


def _identify(tmp_path, parameters, logs, trials):
    from drake_clamp.commands.identify import identify

    path = _problem(tmp_path, parameters, targets=[], logs=logs)
    base = with_overrides(Scenario(), {"variation.enabled": False})
    return identify(base, load_problem(path, base), tmp_path / "out", trials), base


@pytest.mark.slow  # the command's own round trip below (default set) recovers the same value
def test_the_misfit_of_a_recording_is_least_at_its_hidden_thickness(tmp_path):
    """The quick version of the round trip: a short log (three rows) of a station whose
    beam thickness is drawn from its world, and the fit log's chi-square at three
    thicknesses across the range; the parabola through them (chi-square is quadratic in
    the thickness where the wrench is linear in it) resolves it to under 0.01 mm (a
    range of 0.2 mm) and has its vertex within twice that width of the hidden value."""
    logs = _record(tmp_path, lambda x: _hidden_world(x, 3.8))
    base = with_overrides(Scenario(), {"variation.enabled": False})
    problem = load_problem(_problem(tmp_path, [THICKNESS], targets=[], logs=logs), base)
    x = np.array([0.00307, 0.00315, 0.00323])
    misfits = [e.misfit for e in ident.evaluate_many(
        problem, base, [{"beam_thickness_m": v} for v in x], None, show_progress=False)]
    a, b, _ = np.polyfit(x - x[1], misfits, 2)
    truth = draw_world(base.station, _hidden_world(0.415, 3.8).station.world).station.beam.thickness_m
    uncertainty = 1 / math.sqrt(a)  # Delta chi-square 1
    assert abs(truth - 0.00315) > 2e-5 and uncertainty < 1e-5  # resolved to 0.01 mm
    assert abs(x[1] - b / (2 * a) - truth) <= 2 * uncertainty


def test_the_hidden_thickness_is_recovered_from_the_station_s_own_logs(tmp_path):
    """Two short logs (three rows each, at 415 and 365 mm) of a station whose beam thickness
    is drawn from its world; ``drake-clamp identify`` sees only the logs and the nominal
    scenario.  One search trial and the profile about the better of it and the defaults: the
    short identification of the default set (a few evaluations, the lab's round trip)."""
    import json

    logs = _record(tmp_path, lambda x: _hidden_world(x, 3.8))
    path = _problem(tmp_path, [THICKNESS], targets=[], logs=logs)
    out = tmp_path / "out"
    assert main(["identify", "--targets", str(path), "--out", str(out), "--search-trials", "1",
                 "--jobs", "1", "--no-variation", "--json", str(tmp_path / "id.json")]) == 0
    result = json.loads((tmp_path / "id.json").read_text())
    assert result == json.loads((out / "identify.json").read_text())
    for key in ("parameters", "targets", "validation_within_tolerance", "evaluations",
                "wall_time_s", "storage", "scenario"):
        assert key in result, key
    base = with_overrides(Scenario(), {"variation.enabled": False})
    truth = draw_world(base.station, _hidden_world(0.415, 3.8).station.world).station.beam.thickness_m
    found = result["parameters"]["beam_thickness_m"]
    assert set(found) >= {"value", "uncertainty", "range", "reason"}
    assert abs(truth - 0.00315) > 2e-5  # the drawn world is not the nominal one
    assert found["uncertainty"] is not None and found["uncertainty"] < 1e-5  # 0.01 mm
    assert abs(found["value"] - truth) <= 2 * found["uncertainty"]
    validation = next(t for t in result["targets"] if t["role"] == "validation")
    assert set(validation) >= {"name", "source", "role", "measured", "simulated_default",
                               "simulated_identified", "tolerance", "within_tolerance"}
    assert validation["within_tolerance"] and not validation["simulated_default"] < 2.0
    loaded = load_scenario(result["scenario"])  # usable with --config
    assert loaded.station.beam.thickness_m == pytest.approx(found["value"], rel=1e-12)
    assert not loaded.variation.enabled


@pytest.mark.slow
def test_two_hidden_world_parameters_are_recovered_and_predict_another_location(tmp_path):
    """The lab's round trip: a world drawing the beam's thickness and the mount's stiffness,
    its two full-length logs (415 mm fitted, 365 mm held out), ten search trials."""
    free = ("beam_thickness_tolerance_m", "mount_stiffness_tolerance_fraction")
    logs = _record(tmp_path, lambda x: _hidden_world(x, 30.0, free))
    result, base = _identify(tmp_path, [THICKNESS, MOUNT], logs, trials=10)
    true = draw_world(base.station, _hidden_world(0.415, 30.0, free).station.world).station.beam
    for name, value in (("beam_thickness_m", true.thickness_m),
                        ("mount_N_per_m", true.mount_axial_stiffness_N_per_m)):
        found = result["parameters"][name]
        assert found["uncertainty"] is not None
        assert abs(found["value"] - value) <= 2 * found["uncertainty"], (name, found, value)
    assert result["validation_within_tolerance"] == 1.0


def test_the_identified_scenario_file_loads_with_config(tmp_path):
    problem = load_problem(_problem(tmp_path, [PARAMETER, {
        "name": "tau", "field": "station.arm.velocity_time_constant_s", "scale": [1, 1, 0.675],
        "range": [0.01, 0.16], "log": True, "reason": "unpublished bandwidth"}]), Scenario())
    base = with_overrides(Scenario(), {"station.tool_location_m": 0.365})
    result = {"parameters": {"damping": {"value": 1.2, "uncertainty": 0.1, "range": [0.3, 1.5],
                                         "field": PARAMETER["field"]},
                             "tau": {"value": 0.08, "uncertainty": None, "range": [0.01, 0.16],
                                     "field": "station.arm.velocity_time_constant_s"}},
              "evaluations": 3, "misfit_default": 2.0, "misfit_identified": 1.0}
    path = tmp_path / "identified.yaml"
    path.write_text(scenario_yaml(problem, base, result))
    loaded = load_scenario(path)
    assert loaded.station.arm.joint_damping_ratio == 1.2
    assert loaded.station.arm.velocity_time_constant_s == pytest.approx([0.08, 0.08, 0.054])
    assert loaded.station.tool_location_m == 0.365  # the base scenario's own changes kept
    assert loaded.station.beam == Scenario().station.beam  # nothing else


def test_the_shipped_problem_and_identified_scenario_load():
    problem = load_problem(DIAGRAMS / "identify" / "thesis_targets.yaml", Scenario())
    roles = [t.role for t in problem.targets]
    assert len(problem.parameters) <= 5 and roles.count("validation") >= roles.count("fit") >= 1
    assert all(t.source.startswith("Table 4.2") for t in problem.targets)
    load_scenario(DIAGRAMS / "thesis_identified.yaml")


def test_the_profile_reads_a_bracketed_minimum_only():
    """chi2 = 4 (x - 1.2)^2 + 3: the vertex 1.2 and 1/sqrt(4) = 0.5, worked by hand; points
    that do not bracket the minimum give the vertex (a step towards it) and no uncertainty;
    a flat side (a misfit of integer counts) or a straight line give neither."""
    f = lambda x: 4 * (x - 1.2) ** 2 + 3  # noqa: E731
    got = ident.parabola([[1.15, f(1.15)], [1.0, f(1.0)], [1.3, f(1.3)]])  # bracketed
    assert got["vertex"] == pytest.approx(1.2) and got["uncertainty"] == pytest.approx(0.5)
    at_end = ident.parabola([[1.4, f(1.4)], [1.5, f(1.5)], [1.6, f(1.6)]])  # rising away
    assert at_end["vertex"] == pytest.approx(1.2) and at_end["uncertainty"] == pytest.approx(0.5)
    step = ident.parabola([[1.0, f(1.0)], [0.9, f(0.9)], [1.1, f(1.1)]])  # falling: a step
    assert step["vertex"] == pytest.approx(1.2) and step["uncertainty"] is None
    assert ident.parabola([[1.0, 157.5], [0.9, 157.5], [1.1, 182.2]]) == \
        {"vertex": None, "uncertainty": None}
    assert ident.parabola([[1.0, 3.0], [0.9, 2.0], [1.1, 4.0]]) == \
        {"vertex": None, "uncertainty": None}


def test_a_problem_file_error_is_a_user_error():
    from drake_clamp.errors import UserError
    assert issubclass(IdentifyError, UserError) and issubclass(IdentifyError, ValueError)


def test_the_profile_s_cross_terms_give_the_marginal_uncertainty(tmp_path, monkeypatch):
    """On an analytic misfit, chi2 = dx' A dx with A = [[400, 150], [150, 100]] about
    (1.0, 1.5): the conditional profile gives 1/sqrt(400) = 0.05 and 1/sqrt(100) = 0.1, the
    cross terms the marginal sqrt(diag(A^-1)) = sqrt(100/17500) = 0.0756 and
    sqrt(400/17500) = 0.1512 (worked by hand)."""
    settle = {"name": "settle", "field": "heuristic.settle_s", "range": [0.5, 3.0],
              "reason": "a test's second parameter"}
    problem = load_problem(_problem(tmp_path, [PARAMETER, settle]), Scenario())
    A = np.array([[400.0, 150.0], [150.0, 100.0]])

    def fake(problem, base, candidates, gain, backend=None, description="", show_progress=True):
        out = []
        for c in candidates:
            dx = np.array([c["damping"] - 1.0, c["settle"] - 1.5])
            out.append(Evaluation({"n_i": 0.0, "v": 0.0}, {}, {}, float(dx @ A @ dx), []))
        return out

    monkeypatch.setattr(ident, "evaluate_many", fake)
    study = open_study(problem, tmp_path / "identify.db")
    study.enqueue_trial({"damping": 1.0, "settle": 1.5})
    search(problem, Scenario(), study, 1, 1.0)
    profiled = ident.profile(problem, Scenario(), study, 1.0)
    conditional = {n: profiled["parameters"][n]["uncertainty"] for n in ("damping", "settle")}
    assert conditional == pytest.approx({"damping": 0.05, "settle": 0.1})
    assert profiled["marginal"]["uncertainty"] == pytest.approx(
        {"damping": math.sqrt(100 / 17500), "settle": math.sqrt(400 / 17500)})
    found = ident.summary(problem, Scenario(), study, profiled)["parameters"]
    assert found["settle"]["uncertainty"] == pytest.approx(0.1512, abs=1e-4)
    assert "cross terms" in found["settle"]["uncertainty_method"]


def test_each_candidate_runs_the_heuristic_at_the_dz_of_its_own_pilot(monkeypatch):
    """Table 4.2's cells are the dF_z the hardware gave: a candidate runs the heuristic at
    dz = increment / its own pilot gain (one pilot for its two cells), not at the defaults'
    dz; Algorithm 3 takes dF_z itself."""
    pilots, dz = [], []
    monkeypatch.setattr(ident, "pilot_gain", lambda s: pilots.append(s) or
                        (1000.0 if s.station.arm.tool_contact_compliance_rad_per_Nm else 500.0))

    class Result:
        iterations, correction_share_percent, normal_force_increment_N = 3, 0.0, 1.0
        succeeded, failure_reason = True, ""

    monkeypatch.setattr(ident, "trial", lambda s, run, step, seed: dz.append((run, step)) or Result())
    ident._last_pilot[:] = [None, None]
    compliant = with_overrides(Scenario(), {"station.arm.tool_contact_compliance_rad_per_Nm": 0.1})
    for scenario in (Scenario(), compliant):
        for case in (("heuristic", 1.0), ("heuristic", 0.5), ("stiffness", 1.0)):
            ident.run_case(scenario, case)
    assert len(pilots) == 2 and pilots[1] is compliant
    assert dz == [("heuristic", 1.0 / 500), ("heuristic", 0.5 / 500), ("stiffness", 1.0),
                  ("heuristic", 1.0 / 1000), ("heuristic", 0.5 / 1000), ("stiffness", 1.0)]


def _short_trajectory(path, location_m=0.415):
    """A hand-made trajectory file: 1 s of a steady joint velocity (rad/s) at X_w =
    ``location_m``, relative to the pose at the start (``replay.start_pose: kinematic``)."""
    from drake_clamp.learning.trajectory import (TRAJECTORY_FORMAT, TRAJECTORY_VERSION,
                                                 JointTrajectory, write_trajectory)
    t = np.arange(101) / 100.0
    velocity = np.array([0.003, -0.002, 0.0])
    metadata = {"format": TRAJECTORY_FORMAT, "version": TRAJECTORY_VERSION,
                "tool_location_m": location_m, "speed": 1.0, "target_normal_force_N": 2.0}
    return write_trajectory(JointTrajectory(t, 2.0 * t, np.outer(t, velocity),
                                            np.tile(velocity, (len(t), 1)),
                                            np.zeros((len(t), 3)), metadata), path)


def test_a_re_simulated_replay_recording_is_its_recording_up_to_the_sensor_noise(tmp_path):
    """``replay --record`` on a station (its own sensor seed, 7): the recording, read back
    through a problem file's ``kind: replay`` entry and replayed again on the same station,
    gives its wrench back exactly; on another noise seed, within the sensor's noise."""
    from drake_clamp.hardware import replay
    from drake_clamp.learning.replay_log import read_replay_log

    recorded = _hidden_world(0.415, 3.8, free=())
    traj = _short_trajectory(tmp_path / "traj.csv")
    replay(recorded, traj, record=tmp_path / "replay.csv")
    recording = read_replay_log(tmp_path / "replay.csv")
    period = recorded.station.arm.command_period_s
    assert np.allclose(np.diff(recording.time_s), period)  # one row per command period
    assert recording.metadata["trajectory"] == str(traj) and recording.tool_location_m == 0.415
    assert np.ptp(recording.wrench[:, 0]) > 0.1  # the replay moved the beam
    latched = recording.theta_cmd[recording.time_s >= recorded.replay.start_s + period][0]
    np.testing.assert_allclose(recording.theta_cmd[-1] - latched, [0.003, -0.002, 0.0],
                               atol=1e-9)  # Theta_ref's travel: the file's, from the start
    entry = {"path": "replay.csv", "role": "fit", "kind": "replay", "trajectory": "traj.csv"}
    (tmp_path / "held_out.csv").write_text((tmp_path / "replay.csv").read_text())
    logs = [entry, {**entry, "path": "held_out.csv", "role": "validation"}]
    problem = load_problem(_problem(tmp_path, targets=[], logs=logs), Scenario())
    r = problem.recordings[0]
    assert r.kind == "replay" and ident.cases(problem)[0][0] == "replay"
    same = ident.resimulate_replay(recorded, r.log, r.trajectory)
    np.testing.assert_allclose(same, recording.wrench, atol=1e-6)
    other = ident.resimulate_replay(with_overrides(recorded, {"station.sensor.seed": 0}),
                                    r.log, r.trajectory)
    z = (other - recording.wrench) / log_sigma(recorded)
    z = z[recording.time_s >= recorded.station.sensor.tare_time_s]
    assert 0.3 < np.sqrt(np.mean((z - z.mean(axis=0)) ** 2)) < 2.0  # noise of std 1


def test_a_replay_entry_without_its_trajectory_or_recording_is_refused(tmp_path):
    """A ``kind: replay`` entry needs ``trajectory``; its ``path`` must be a replay
    recording (an interaction log is not); the trajectory must be the one replayed."""
    _short_trajectory(tmp_path / "traj.csv")
    _short_trajectory(tmp_path / "elsewhere.csv", 0.365)
    write_log(run_interaction(_hidden_world(0.415, 0.5, free=()), "heuristic").log,
              tmp_path / "interaction.csv")
    cases = [({"path": "interaction.csv", "kind": "replay"}, r"logs\[0\]\.trajectory: missing"),
             ({"path": "interaction.csv", "kind": "replay", "trajectory": "traj.csv"},
              r"logs\[0\]\.path: .*not a replay recording"),
             ({"path": "interaction.csv", "kind": "replays"}, r"logs\[0\]\.kind: one of"),
             ({"path": "interaction.csv", "trajectory": "traj.csv"},
              r"logs\[0\]\.trajectory: only a kind: replay")]
    from drake_clamp.hardware import replay
    replay(with_overrides(Scenario(), {"replay.hold_s": 0.1}), tmp_path / "traj.csv",
           record=tmp_path / "replay.csv")
    text = (tmp_path / "replay.csv").read_text()
    (tmp_path / "bad.csv").write_text(text.replace("# start_pose: kinematic", "# start_pose: x"))
    replay_entry = {"path": "replay.csv", "kind": "replay", "trajectory": "traj.csv"}
    cases += [({**replay_entry, "trajectory": "elsewhere.csv"},
               r"logs\[0\]\.trajectory: .*elsewhere.csv is not the trajectory .*X_w 0.365"),
              ({**replay_entry, "path": "bad.csv"}, r"logs\[0\]\.path: .*start_pose")]
    for entry, message in cases:
        path = _problem(tmp_path, targets=[], logs=[{**entry, "role": "fit"}])
        with pytest.raises(IdentifyError, match=message) as error:
            load_problem(path, Scenario())
        assert str(error.value).startswith(f"{path}: ") and "\n" not in str(error.value)


def test_replay_record_refuses_a_bad_path_in_one_line(tmp_path, capsys):
    traj = str(_short_trajectory(tmp_path / "traj.csv"))
    for bad, why in ((tmp_path / "none" / "r.csv", "does not exist"),
                     (tmp_path / "r.txt", "must end in .csv"), (tmp_path / "d.csv", "is a folder")):
        (tmp_path / "d.csv").mkdir(exist_ok=True)
        assert main(["replay", "--trajectory", traj, "--record", str(bad)]) == 2
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and "--record" in err and why in err, err


@pytest.mark.slow
def test_the_identified_thickness_predicts_a_replay_it_was_not_fitted_on(tmp_path):
    """The lab's round trip with a replay held out: a station whose world draws the beam's
    thickness (seed 11) logs a 60 s heuristic run at 415 mm (the fit log); ``fit`` maps it,
    ``trajectory`` makes the 8x file to 7 N and ``replay --record`` records it on the same
    station (the validation log, ``kind: replay``).  ``identify`` (one search trial and the
    profile) sees the logs and the nominal scenario; the held-out replay's RMS residual
    falls from the nominal station's (1.74 noise stds, measured) to about 1 (0.97 at the
    true thickness)."""
    from drake_clamp import hardware

    hidden = _hidden_world(0.415, 60.0)
    write_log(run_interaction(hidden, "heuristic").log, tmp_path / "fit.csv")
    hardware.fit(hidden, [tmp_path / "fit.csv"], tmp_path / "map.json")
    hardware.trajectory(hidden, tmp_path / "map.json", 0.415, 8.0, tmp_path / "traj.csv",
                        target_N=7.0)
    hardware.replay(hidden, tmp_path / "traj.csv", record=tmp_path / "replay.csv")
    logs = [{"path": "fit.csv", "role": "fit"},
            {"path": "replay.csv", "role": "validation", "kind": "replay",
             "trajectory": "traj.csv"}]
    result, base = _identify(tmp_path, [THICKNESS], logs, trials=1)
    truth = draw_world(base.station, hidden.station.world).station.beam.thickness_m
    found = result["parameters"]["beam_thickness_m"]
    assert abs(truth - 0.00315) > 2e-5 and found["uncertainty"] is not None
    assert abs(found["value"] - truth) <= 2 * found["uncertainty"], (found, truth)
    fit, held_out = result["targets"]
    assert (fit["log_kind"], held_out["log_kind"]) == ("interaction", "replay")
    assert held_out["role"] == "validation" and held_out["simulated_default"] > 1.5
    assert abs(held_out["simulated_identified"] - 1.0) < 0.2 and held_out["within_tolerance"]
