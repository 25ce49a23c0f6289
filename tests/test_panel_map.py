"""The pose map over the panel's two dimensions (issue 31 item 2; docs/panel_map.md): the
six-joint log, the 2-D GP and its prior mean, the acquisition over candidates and over a
region, the strategies' orders, the plate prior against the panel's statics, and one slow
learning run on the spatial station."""

import numpy as np
import pytest

from drake_clamp.learning.active import (learn_panel_map, panel_next_location, raster_order,
                                         search_region)
from drake_clamp.learning.interaction_log import LogError, read_log, rows_to_log, write_log
from drake_clamp.learning.panel_map import PanelGpMap, PanelPriorMean, one_blas_thread


def _six_joint_rows(x=0.275, y=0.05):
    rows = []
    for k, (kind, F) in enumerate((("initial", 0.0), ("probe", 0.1), ("increment", 0.5))):
        row = {"time_s": float(k), "tool_location_m": x, "location_y_m": y, "F_z_N": F,
               "F_x_N": 0.1, "F_y_N": -0.2, "T_x_Nm": 0.001, "T_y_Nm": -0.002, "T_z_Nm": 0.01,
               "kind": kind, "accepted": True}
        row.update({f"theta_{i}_rad": 0.1 * i + 0.01 * k for i in range(1, 7)})
        rows.append(row)
    return rows


def test_six_joint_log_round_trip(tmp_path):
    log = rows_to_log(_six_joint_rows(), {"station_kind": "spatial"})
    back = read_log(write_log(log, tmp_path / "log.csv"))
    assert back.joints == 6 and back.location_m == [0.275, 0.05]
    assert np.array_equal(back.theta, log.theta) and back.theta.shape == (3, 6)
    assert back.theta[2, 5] == pytest.approx(0.6 + 0.02)
    assert list(back.settled_poses) == [True, False, True]  # a probe is no pose
    assert np.array_equal(back.column("F_y_N"), [-0.2] * 3)


def test_six_joint_log_refuses_a_missing_joint_and_a_second_y(tmp_path):
    path = write_log(rows_to_log(_six_joint_rows(), {}), tmp_path / "log.csv")
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    drop = header.index("theta_5_rad")
    cut = [",".join(c for i, c in enumerate(line.split(",")) if i != drop) for line in lines]
    path.write_text("\n".join(cut) + "\n")
    with pytest.raises(LogError, match="missing column theta_5_rad"):
        read_log(path)
    rows = _six_joint_rows()
    rows[2]["location_y_m"] = 0.06
    path = write_log(rows_to_log(rows, {}), tmp_path / "two.csv")
    with pytest.raises(LogError, match="location_y_m"):
        read_log(path)


def test_planar_log_has_no_spatial_columns(tmp_path):
    rows = [{"time_s": 0.0, "tool_location_m": 0.415, "F_z_N": 0.0, "F_x_N": 0.0, "T_y_Nm": 0.0,
             "theta_1_rad": 1.0, "theta_2_rad": 2.0, "theta_3_rad": 3.0, "kind": "initial",
             "accepted": True}]
    log = rows_to_log(rows, {})
    assert log.spatial is None and log.values.shape == (1, 11) and log.joints == 3
    text = write_log(log, tmp_path / "log.csv").read_text()
    assert "location_y_m" not in text and "theta_4" not in text
    assert read_log(tmp_path / "log.csv").location_m == [0.415, 0.0]


def test_prior_mean_is_linear_in_force_and_reproduces_a_bilinear_g():
    """g(x, y) = 1 + 2x + 3y (rad/N) on a 4 x 3 grid: a bicubic spline reproduces it exactly,
    so at (0.2, 0.05) m and 2 N: theta_0 + 2 (1 + 0.4 + 0.15) = theta_0 + 3.1 rad."""
    xs, ys = np.array([0.1, 0.2, 0.3, 0.4]), np.array([-0.1, 0.0, 0.1])
    g = (1 + 2 * xs[:, None] + 3 * ys[None, :])[..., None] * np.ones(6)
    prior = PanelPriorMean(np.arange(6.0), xs, ys, g)
    m = prior.at([0.0, 2.0], [0.25, 0.05])
    assert np.allclose(m[0], np.arange(6.0))
    assert np.allclose(m[1], np.arange(6.0) + 2 * (1 + 0.5 + 0.15), atol=1e-12)
    assert np.allclose(prior.at([2.0], [0.2, 0.05]), np.arange(6.0) + 3.1, atol=1e-12)


def _known(F, xy):
    """A known smooth pose map (rad), six joints: theta_j = 0.01 j F/10 (1 + x/0.4) cos(y/0.2)."""
    F = np.atleast_1d(F)
    xy = np.broadcast_to(xy, (len(F), 2))
    base = (F / 10) * (1 + xy[:, 0] / 0.4) * np.cos(xy[:, 1] / 0.2)
    return np.column_stack([0.01 * (j + 1) * base for j in range(6)])


def _samples(locations, noise=1e-5, seed=0):
    rng = np.random.default_rng(seed)
    F = np.tile(np.linspace(0, 10, 6), len(locations))
    xy = np.repeat(np.asarray(locations, dtype=float), 6, axis=0)
    return F, xy, _known(F, xy) + noise * rng.standard_normal((len(F), 6))


def _fixed_map(F, xy, theta, groups=None):
    """A map with a fixed kernel (no fit): unit amplitude, an isotropic 0.1 m (1 scaled unit)
    RBF over [F_z / 10 N, x / 0.1 m, y / 0.1 m] and 1e-6 noise: its variance grows with the
    distance from the data alike in every direction."""
    from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

    from drake_clamp.learning.gp_pose_map import JointGp
    from drake_clamp.learning.panel_map import panel_inputs

    X = panel_inputs(F, xy)
    kernel = ConstantKernel(1.0, "fixed") * RBF(1.0, "fixed") + WhiteKernel(1e-6, "fixed")
    with one_blas_thread():
        models = [JointGp.fit(kernel, X, theta[:, j], optimizer=None) for j in range(6)]
    return PanelGpMap(models)


def test_gp_recovers_a_known_function_between_its_locations():
    corners = [[x, y] for x in (0.2, 0.3, 0.4) for y in (-0.1, 0.0, 0.1)]
    F, xy, theta = _samples(corners)
    gp = PanelGpMap.fit(F, xy, theta, min_location_length_scale_m=0.05, restarts=0)
    forces = np.linspace(0, 10, 5)
    mean, std = gp.predict(forces, [0.25, 0.05])
    true = _known(forces, [0.25, 0.05])
    assert np.max(np.abs(mean - true)) < 1e-3  # the largest value is 0.06 * 1.6 rad
    assert np.all(np.abs(mean - true) <= 3 * std + 1e-4)
    # Far from every location the std is larger than between them.
    assert gp.predict([10.0], [0.9, 0.5])[1].min() > std.max()


def test_next_location_is_the_unexplored_candidate_farthest_from_the_data():
    """Measured at (0.2, -0.1) and (0.2, 0.1): among (0.2, 0.0), (0.3, 0.0) and (0.4, 0.0) the
    largest variance is at (0.4, 0.0), the farthest from both."""
    F, xy, theta = _samples([[0.2, -0.1], [0.2, 0.1]])
    gp = _fixed_map(F, xy, theta)
    forces = np.linspace(0, 10, 5)
    assert panel_next_location(gp, [[0.2, 0.0], [0.3, 0.0], [0.4, 0.0]], forces) == [0.4, 0.0]


def test_the_continuous_search_finds_the_empty_corner():
    """Measured at three corners of [0.2, 0.4] x [-0.1, 0.1]: the fourth is where nothing is
    known."""
    F, xy, theta = _samples([[0.2, -0.1], [0.4, -0.1], [0.2, 0.1]])
    gp = _fixed_map(F, xy, theta)
    chosen, sigma = search_region(gp, (0.2, 0.4), (-0.1, 0.1), np.linspace(0, 10, 5))
    assert chosen == pytest.approx([0.4, 0.1], abs=0.011)
    assert sigma > 0


def test_raster_is_a_serpentine():
    grid = [[x, y] for x in (0.1, 0.2) for y in (-0.1, 0.0, 0.1)]
    assert raster_order(grid) == [[0.1, -0.1], [0.1, 0.0], [0.1, 0.1],
                                  [0.2, 0.1], [0.2, 0.0], [0.2, -0.1]]


def test_strategies_on_a_known_function():
    """Active learning's second location on a 3 x 3 grid is the corner opposite the first
    (the farthest); the raster's is the first's neighbour; every run measures each candidate
    at most once, and random differs from the raster."""
    grid = [[x, y] for x in (0.2, 0.3, 0.4) for y in (-0.1, 0.0, 0.1)]
    forces = np.linspace(0, 10, 5)

    def measure(location):
        F, xy, theta = _samples([location])
        return F, theta

    fit = _fixed_map

    def truth(location, F):
        return _known(F, location)

    runs = {s: learn_panel_map(measure, grid, forces, s, 1e-3, 3, fit, truth, grid, seed=1)
            for s in ("active", "raster", "random")}
    assert runs["active"].measured_m[:2] == [[0.2, -0.1], [0.4, 0.1]]
    assert runs["raster"].measured_m == [[0.2, -0.1], [0.2, 0.0], [0.2, 0.1]]
    assert runs["random"].measured_m != runs["raster"].measured_m
    for run in runs.values():
        assert len({tuple(xy) for xy in run.measured_m}) == len(run.measured_m) == 3
        assert len(run.true_max_error_rad[0]) == 6 and 0 <= run.coverage_2sigma[-1] <= 1
    # Three spread locations know the map better than three along one edge.
    assert runs["active"].true_max_error_all_rad[-1] < runs["raster"].true_max_error_all_rad[-1]


def test_plate_prior_is_the_panel_compliance_through_the_jacobian():
    """The prior's pose change per newton at (375, 0) mm, mapped back through the arm's
    Jacobian, moves the tool along its axis by the panel's compliance there: 1 / 3.160 N/mm,
    the lattice's point stiffness (docs/spatial.md)."""
    from drake_clamp.experiments.panel_map import panel_compliances, pose_sensitivity
    from drake_clamp.scenario import Scenario, with_overrides
    from drake_clamp.station import arm6

    station = with_overrides(Scenario(), {"station.kind": "spatial"}).station
    C = panel_compliances(station.spatial.panel, [[0.375, 0.0]])
    q0, M = pose_sensitivity(station, C)
    twist = arm6.jacobian(q0) @ M[0][:, 2]
    assert 1 / twist[2] / 1e3 == pytest.approx(3.160, rel=2e-3)
    assert abs(twist[0]) < 0.05 * twist[2] and abs(twist[1]) < 0.05 * twist[2]


@pytest.mark.slow
def test_a_learning_run_on_the_six_joint_station(tmp_path):
    """The slow clamp at (325, -50) mm (the deadband off, as the spatial clamp needs today):
    a six-joint log whose settled poses rise to the target and end within 1 mrad of the plate
    prior's pose there."""
    from drake_clamp.experiments.panel_map import plate_prior_mean
    from drake_clamp.experiments.spatial_learn import run_spatial_learn
    from drake_clamp.scenario import Scenario, with_overrides

    scenario = with_overrides(Scenario(), {
        "station.kind": "spatial", "station.arm.min_joint_move_rad": 0.0,
        "variation.min_joint_move_spread_rad": 0.0, "station.spatial.location_x_m": 0.325,
        "station.spatial.location_y_m": -0.05})
    log, summary = run_spatial_learn(scenario)
    assert summary.succeeded and summary.location_m == [0.325, -0.05]
    back = read_log(write_log(log, tmp_path / "log.csv"))
    poses = back.settled_poses
    F = back.column("F_z_N")[poses]
    assert back.joints == 6 and np.sum(poses) >= 15 and F[-1] >= 10.0
    assert np.all(np.diff(F) > 0)
    prior = plate_prior_mean(scenario).at([F[-1]], [0.325, -0.05])[0]
    assert np.max(np.abs(back.theta[poses][-1] - prior)) < 1e-3


def test_learn_on_the_spatial_station_needs_the_stiffness_clamp(capsys, tmp_path):
    from drake_clamp.cli import main

    assert main(["learn", "--out", str(tmp_path / "x"), "--set", "station.kind=spatial"]) == 2
    assert capsys.readouterr().err.strip().splitlines() == [
        "drake-clamp: --algorithm heuristic: the spatial station has only the stiffness-based "
        "clamp (the six-joint Algorithm 3): use --algorithm stiffness"]


def test_next_location_region_refuses_a_half_region_and_planar_logs(tmp_path):
    from drake_clamp.errors import OptionError
    from drake_clamp.hardware import next_location, parse_region
    from drake_clamp.scenario import Scenario

    assert parse_region("0.175,0.375:-0.1,0.1") == ((0.175, 0.375), (-0.1, 0.1))
    with pytest.raises(OptionError, match="expected x0,x1:y0,y1"):
        parse_region("0.175,0.375:-0.1")
    with pytest.raises(OptionError, match="needs 0 < x0 < x1 and y0 < y1"):
        parse_region("0.375,0.175:-0.1,0.1")
    rows = [{"time_s": 0.0, "tool_location_m": 0.415, "F_z_N": 0.0, "F_x_N": 0.0, "T_y_Nm": 0.0,
             "theta_1_rad": 1.0, "theta_2_rad": 2.0, "theta_3_rad": 3.0, "kind": "initial",
             "accepted": True}]
    path = write_log(rows_to_log(rows, {}), tmp_path / "planar.csv")
    with pytest.raises(OptionError, match="a 3-joint log"):
        next_location(Scenario(), [path], location_range="0.175,0.375:-0.1,0.1")


def test_the_replay_source_on_six_joints():
    """``PoseMapTrajectorySource`` sized by its map: six joints.  A map theta(F) = F * s
    (s_j = 0.001 j rad/N), latched at the start on a sensed pose of 0: at t, the reference is
    s F_d(t) and the command dTheta/dF * dF_d/dt + gain (reference - sensed)."""
    from drake_clamp.learning.force_grid import ForceGridMap
    from drake_clamp.learning.profile import SigmoidForceProfile
    from drake_clamp.systems.pose_map_source import PoseMapTrajectorySource

    slope = 0.001 * np.arange(1, 7)
    grid = np.linspace(0, 10, 11)
    profile = SigmoidForceProfile(10.0, 10.0)
    source = PoseMapTrajectorySource(ForceGridMap(grid, grid[:, None] * slope), profile,
                                     start_s=0.0, tracking_gain_per_s=2.0)
    from pydrake.systems.analysis import Simulator

    simulator = Simulator(source)
    context = simulator.get_mutable_context()
    source.GetInputPort("joint_position_measured").FixValue(context, np.zeros(6))
    simulator.AdvanceTo(5.0)  # the latch at t = 0, then nothing changes the state
    reference = source.GetOutputPort("joint_position_reference").Eval(context)
    velocity = source.GetOutputPort("joint_velocity_command").Eval(context)
    assert reference.shape == (6,) and np.allclose(reference, slope * 5.0)  # F_d(T/2) = 5 N
    assert np.allclose(velocity, slope * profile.rate(5.0) + 2.0 * slope * 5.0)


def test_true_epsilon_is_where_the_error_stays_within():
    from drake_clamp.experiments.panel_map import saving_percent, true_epsilon_measurements

    assert true_epsilon_measurements([0.02, 0.009, 0.011, 0.008, 0.007], 0.01) == 4
    assert true_epsilon_measurements([0.02, 0.03], 0.01) is None
    assert saving_percent(5, 11) == pytest.approx(100 * 6 / 11)
    assert saving_percent(None, 4) is None


@pytest.mark.slow
def test_panel_map_command_over_a_drawn_world(tmp_path):
    """``drake-clamp panel-map`` end to end on a 2 x 2 grid to 2 N, on the zero world and
    one drawn world: a study per world with the issue's keys, the drawn world's truth its
    own (the prior, the nominal model's, is the same on both, its error is not), and the
    measurements cached: a second run measures nothing."""
    import json

    from drake_clamp.cli import main
    config = tmp_path / "small.yaml"
    config.write_text("station: {kind: spatial}\n"
                      "spatial_clamp: {target_normal_force_N: 2.0}\n"
                      "panel_map: {candidate_x_m: [0.275, 0.375], candidate_y_m: [-0.05, 0.05],\n"
                      "  world_seeds: [1], replay_speeds: [], max_measurements: 3,\n"
                      "  compare_priors: false}\n")
    args = ["panel-map", "--config", str(config), "--out", str(tmp_path / "pm"),
            "--json", str(tmp_path / "pm.json")]
    assert main(args) == 0
    summary = json.loads((tmp_path / "pm.json").read_text())
    assert summary["worlds"] == ["nominal", "world1"]
    assert {"candidates_m", "active", "raster", "random", "saving_vs_raster"} <= set(summary)
    assert {"measured_m", "measurements_to_epsilon", "true_max_error_rad",
            "coverage_2sigma"} <= set(summary["active"])
    nominal, drawn = summary["by_study"]
    assert drawn["world"]["tolerances"] == "published" and drawn["world"]["parameters"]
    assert nominal["prior_only_max_error_rad"] != drawn["prior_only_max_error_rad"]
    cached = sorted(p.name for p in (tmp_path / "pm").glob("measurements_*.npz"))
    assert cached == ["measurements_nominal_seed0.npz", "measurements_world1_seed0.npz"]
    stamp = {p: p.stat().st_mtime_ns for p in (tmp_path / "pm").glob("*.npz")}
    assert main(args) == 0
    assert {p: p.stat().st_mtime_ns for p in stamp} == stamp


def test_the_panel_map_plot_draws_every_prior_and_strategy(tmp_path):
    """``plot_panel_map`` on two hand-made studies: one panel per prior, a PNG written."""
    from drake_clamp.report.plots import plot_panel_map

    def run(scale):
        return {s: {"true_max_error_all_rad": [scale * 0.02 / J for J in (1, 2, 3)],
                    "sigma_bar_rad": [scale * 0.01 / J for J in (1, 2, 3)]}
                for s in ("active", "raster", "random")} | {"prior_only_max_error_rad": [scale * 0.03]}

    studies = [{**run(k), "by_prior": {"kinematic": run(2 * k), "zero": run(3 * k)}} for k in (1, 2)]
    path = plot_panel_map(studies, 0.01, tmp_path / "panel_map_error.png")
    assert path.is_file() and path.stat().st_size > 10_000


def test_the_replay_source_leads_its_setpoint_by_the_joints_deflection():
    """``PoseMapTrajectorySource`` with ``setpoint_lead_rad_per_N`` s (FixValue): the
    velocity is the map's rate plus s dF_d/dt, and the reference (what the sensed angles
    should be) is the map's, unchanged; before the start it commands nothing."""
    from drake_clamp.learning.force_grid import ForceGridMap
    from drake_clamp.learning.profile import SigmoidForceProfile
    from drake_clamp.systems.pose_map_source import PoseMapTrajectorySource

    grid = np.linspace(0.0, 11.0, 12)
    gmap = ForceGridMap(grid, np.outer(grid, np.arange(1, 7) * 1e-3))
    profile = SigmoidForceProfile(10.0, 4.0, 10.0)
    lead = np.array([0.0, -6e-4, 0.0, 1e-5, 0.0, 2e-4])
    plain = PoseMapTrajectorySource(gmap, profile, start_s=0.5)
    led = PoseMapTrajectorySource(gmap, profile, start_s=0.5, setpoint_lead_rad_per_N=lead)
    out = {}
    for name, source in (("plain", plain), ("led", led)):
        context = source.CreateDefaultContext()
        source.get_input_port().FixValue(context, np.zeros(6))
        context.SetDiscreteState(np.r_[1.0, np.zeros(6)])  # latched at the seat
        context.SetTime(2.5)  # mid-profile
        out[name] = (source.GetOutputPort("joint_velocity_command").Eval(context).copy(),
                     source.GetOutputPort("joint_position_reference").Eval(context).copy())
    rate = float(profile.rate(2.0))
    assert rate > 1.0
    np.testing.assert_allclose(out["led"][0] - out["plain"][0], lead * rate, rtol=1e-12)
    np.testing.assert_array_equal(out["led"][1], out["plain"][1])
