"""A GP pose map whose prior mean knows the robot (issue 10 item 6, beyond the thesis): the
kinematic pose of the unloaded contact at X_w, the residual GP about it, its map files and
the scenario field that chooses it."""

import copy
import json

import numpy as np
import pytest
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

from drake_clamp.experiments.chapter5 import (ground_truth_key, kinematic_pose,
                                              kinematic_prior_mean, prior_grid_m, prior_mean)
from drake_clamp.learning.active import learn_pose_map
from drake_clamp.learning.gp_pose_map import (GpPoseMap, PoseMapFileError, TabulatedPriorMean,
                                              prior_values)
from drake_clamp.scenario import Scenario, ScenarioError, load_scenario
from drake_clamp.station.station import MakeClampStation

FORCES = np.arange(0.0, 10.5, 0.5)


def _mean(x):
    """A smooth made-up prior mean, of the size of the arm's: about 2 rad and curved."""
    return np.array([-2.4 + 0.5 * (x - 0.3) ** 2, 2.4 - 10.0 * (x - 0.3), 0.1 * np.sin(8 * x)])


def _residual(F, X):
    """The load's part: 0 at F = 0, growing with F and with X_w (a softer beam up high)."""
    return np.column_stack([0.004 * F * (1 + 2 * (X - 0.3)), -0.006 * F, 0.002 * F ** 1.2])


def test_the_kinematic_mean_is_the_station_seated_pose():
    scenario = Scenario()
    mean = kinematic_prior_mean(scenario)
    grid = prior_grid_m(scenario)
    assert grid[0] == pytest.approx(0.305) and grid[-1] >= 0.425 - 1e-12
    assert np.allclose(np.diff(grid), 0.002)
    poses = []
    for x in (0.3181, 0.355, 0.4093):  # off the 2 mm grid, and the replay location
        config = copy.deepcopy(scenario.station)
        config.tool_location_m = x
        seated = MakeClampStation(config).initial_joint_angles
        assert mean(x) == pytest.approx(seated, abs=1e-7)
        assert kinematic_pose(scenario, x) == pytest.approx(seated, abs=1e-10)
        poses.append(seated)
    # Not a constant: 9 cm up the beam moves the elbow and the wrist by about 0.4 rad.
    assert np.ptp(np.array(poses), axis=0).max() > 0.3
    # the default (issue 18)
    assert prior_mean(scenario, [0.36, 0.365, 0.37, 0.375]).kind == "loaded"
    scenario.pose_map.prior_mean = "kinematic"
    assert prior_mean(scenario).kind == "kinematic"
    scenario.pose_map.prior_mean = "zero"
    assert prior_mean(scenario) is None  # the thesis's zero-mean GP


def test_a_gp_with_the_mean_predicts_the_data_near_it_and_the_mean_far_from_it():
    # The residual flips sign between 315 and 335 mm, so that it varies with X_w (a short
    # location length scale) and the GP does not carry it far.
    F = np.tile(FORCES, 2)
    X = np.repeat([0.315, 0.335], len(FORCES))
    flip = (1.0 - 100.0 * (X - 0.315))[:, None]
    theta = np.array([_mean(x) for x in X]) + flip * _residual(F, X)
    mean = TabulatedPriorMean.from_function(_mean, np.linspace(0.2, 1.0, 401))
    gp = GpPoseMap.fit(F, X, theta, prior_mean=mean)
    assert gp.prior_mean_kind == "tabulated"
    for x, sign in ((0.315, 1.0), (0.335, -1.0)):
        near, std_near = gp.predict(FORCES, x)
        truth = _mean(x) + sign * _residual(FORCES, np.full(len(FORCES), x))
        assert np.abs(near - truth).max() < 1e-3
    # 0.6 m is almost 3 scaled units from the data: the residual's GP has returned to its zero
    # mean, so the prediction is the prior mean itself, 0.7 rad from the data's pose there (a
    # zero-mean GP on the normalised angles goes back to the data's mean).
    far, std_far = gp.predict(FORCES, 0.6)
    assert np.abs(far - _mean(0.6)).max() < 1e-4
    assert np.all(std_far > 10 * std_near.max())
    plain = GpPoseMap.fit(F, X, theta).predict(FORCES, 0.6)[0]
    assert np.abs(plain - _mean(0.6)).max() > 0.5


def test_residual_fitting_by_hand_with_fixed_hyperparameters():
    # Two points (F = 0 N at X_w = 0.3 and 0.9 m, 6 scaled units apart: uncorrelated) and a
    # linear prior mean; kernel c = 1, RBF 0.5, white n = 0.25, on the residual r scaled by
    # its RMS s (not centred).  At a training point the posterior mean is m + r c/(c + n) =
    # m + 0.8 r and the latent variance s^2 (c - c^2/(c + n)) = 0.2 s^2; far away, m and s^2.
    m = TabulatedPriorMean([0.0, 2.0], [[1.0, -1.0, 0.0], [3.0, 1.0, 0.0]], kind="linear")
    X = np.array([0.3, 0.9])
    r = np.array([[0.1, -0.2, 0.03], [0.3, 0.2, 0.04]])
    theta = m(X) + r
    kernels = [ConstantKernel(1.0, "fixed") * RBF(0.5, "fixed") + WhiteKernel(0.25, "fixed")
               for _ in range(3)]
    gp = GpPoseMap.with_kernels([0.0, 0.0], X, theta, kernels, prior_mean=m)
    s = np.sqrt(np.mean(r ** 2, axis=0))
    assert s == pytest.approx([np.sqrt(0.05), np.sqrt(0.04), np.sqrt(0.00125)])
    mean, latent = gp.predict([0.0], 0.3)
    assert mean[0] == pytest.approx(m(0.3) + 0.8 * r[0], rel=1e-9)
    assert latent[0] ** 2 == pytest.approx(0.2 * s ** 2, rel=1e-9)
    assert gp.noise_variance() == pytest.approx(0.25 * s ** 2, rel=1e-12)
    mean, latent = gp.predict([0.0], 1.5)  # 6 units from 0.9 m, 12 from 0.3 m
    assert mean[0] == pytest.approx(m(1.5), abs=1e-12)
    assert latent[0] == pytest.approx(s, rel=1e-9)
    assert m(1.5) == pytest.approx([2.5, 0.5, 0.0])
    assert m(3.0) == pytest.approx([4.0, 2.0, 0.0])  # beyond the table: its end tangent
    # The covariance (Eq. 5.8) is the residual's: the mean shifts nothing in it.
    assert gp.covariance([0.0], 0.3).diagonal() == pytest.approx(0.2 * s ** 2, rel=1e-9)
    # prior_values: every location, each distinct one evaluated once; zeros without a mean.
    calls = []
    values = prior_values(lambda x: calls.append(x) or m(x), [0.3, 0.9, 0.3])
    assert values == pytest.approx(m(np.array([0.3, 0.9, 0.3]))) and sorted(calls) == [0.3, 0.9]
    assert np.all(prior_values(None, [0.3, 0.9]) == 0.0)


def test_a_map_with_the_mean_round_trips_and_a_bare_callable_is_refused(tmp_path):
    F = np.tile(FORCES, 2)
    X = np.repeat([0.315, 0.415], len(FORCES))
    theta = np.array([_mean(x) for x in X]) + _residual(F, X)
    mean = TabulatedPriorMean.from_function(_mean, np.linspace(0.3, 0.43, 66), kind="kinematic")
    gp = GpPoseMap.fit(F, X, theta, station={"beam": {"thickness_m": 0.00315}}, prior_mean=mean)
    back = GpPoseMap.load(gp.save(tmp_path / "map.joblib"),
                          station={"beam": {"thickness_m": 0.00315}})
    assert back.prior_mean_kind == "kinematic"
    for x in (0.315, 0.36, 0.5):
        assert np.array_equal(back.predict(FORCES, x)[0], gp.predict(FORCES, x)[0])
        assert np.array_equal(back.predict(FORCES, x)[1], gp.predict(FORCES, x)[1])
    # The table through JSON, as a map file would hold it.
    again = TabulatedPriorMean.from_json(json.loads(json.dumps(mean.to_json())))
    assert np.array_equal(again(np.array([0.31, 0.377])), mean(np.array([0.31, 0.377])))
    # Rebuilt from the fitted kernels (what a JSON map file does): the same predictions.
    rebuilt = GpPoseMap.with_kernels(F, X, theta, [m.kernel_ for m in gp.models],
                                     prior_mean=mean)
    assert np.allclose(rebuilt.predict(FORCES, 0.36)[0], gp.predict(FORCES, 0.36)[0],
                       rtol=0, atol=1e-12)
    bare = GpPoseMap.fit(F, X, theta, prior_mean=_mean)
    assert bare.prior_mean_kind == "callable"
    assert np.allclose(bare.predict(FORCES, 0.36)[0], gp.predict(FORCES, 0.36)[0], atol=1e-6)
    with pytest.raises(PoseMapFileError, match="bare callable.*TabulatedPriorMean"):
        bare.save(tmp_path / "bare.joblib")
    assert not (tmp_path / "bare.joblib").exists()
    # A map without a mean still saves and loads as before.
    plain = GpPoseMap.fit(F, X, theta)
    assert GpPoseMap.load(plain.save(tmp_path / "plain.joblib")).prior_mean is None


def test_the_json_map_file_stores_the_prior_mean_and_still_reads_version_1(tmp_path):
    from drake_clamp.learning.map_file import MAP_VERSION, PoseMapError, PoseMapFile, Samples

    F = np.tile(FORCES, 2)
    X = np.repeat([0.315, 0.415], len(FORCES))
    theta = np.array([_mean(x) for x in X]) + _residual(F, X)
    mean = TabulatedPriorMean.from_function(_mean, np.linspace(0.3, 0.43, 66), kind="kinematic")
    gp = GpPoseMap.fit(F, X, theta, prior_mean=mean)
    file = PoseMapFile("gp", gp, Samples(F, X, theta), {}, 93.0, "test")
    back = PoseMapFile.load(file.save(tmp_path / "map.json"))
    assert MAP_VERSION == 3 and back.pose_map.prior_mean_kind == "kinematic"
    for x in (0.315, 0.36):
        for a, b in zip(back.pose_map.predict(FORCES, x), gp.predict(FORCES, x)):
            assert np.allclose(a, b, rtol=0, atol=1e-12)
    # A version-1 file (a zero-mean GP, no "prior_mean" key) is read as before.
    plain = PoseMapFile("gp", GpPoseMap.fit(F, X, theta), Samples(F, X, theta), {}, 93.0, "test")
    data = plain.to_json()
    data["version"] = 1
    del data["gp"]["prior_mean"], data["gp"]["targets"]
    (tmp_path / "v1.json").write_text(json.dumps(data))
    old = PoseMapFile.load(tmp_path / "v1.json")
    assert old.pose_map.prior_mean is None
    assert np.allclose(old.pose_map.predict(FORCES, 0.36)[1], plain.pose_map.predict(FORCES, 0.36)[1],
                       rtol=0, atol=1e-12)
    data["version"] = 9
    (tmp_path / "v9.json").write_text(json.dumps(data))
    with pytest.raises(PoseMapError, match="version 9.*1, 2, 3"):
        PoseMapFile.load(tmp_path / "v9.json")
    bare = PoseMapFile("gp", GpPoseMap.fit(F, X, theta, prior_mean=_mean), Samples(F, X, theta),
                       {}, 93.0, "test")
    with pytest.raises(PoseMapError, match="bare callable"):
        bare.save(tmp_path / "bare.json")


def test_the_learner_records_the_prior_mean_and_the_field_is_checked(tmp_path):
    mean = TabulatedPriorMean.from_function(_mean, np.linspace(0.3, 0.43, 66), kind="kinematic")

    def measure(x):
        return FORCES, _mean(x) + _residual(FORCES, np.full(len(FORCES), x))

    run = learn_pose_map(measure, [0.315, 0.365, 0.415], FORCES, "active", 0.01, 2,
                         prior_mean=mean)
    assert run.prior_mean == "kinematic" and run.maps[-1].prior_mean is mean
    assert learn_pose_map(measure, [0.315, 0.365], FORCES, "linear", 0.01, 1).prior_mean == "zero"
    # The field: loaded by default (issue 18), zero from a file, anything else refused.
    assert Scenario().pose_map.prior_mean == "loaded"
    path = tmp_path / "s.yaml"
    path.write_text("pose_map:\n  prior_mean: zero\n")
    zero = load_scenario(path)
    assert zero.pose_map.prior_mean == "zero"
    # The measurements do not depend on the prior mean: one ground truth serves both.
    assert ground_truth_key(zero) == ground_truth_key(Scenario())
    path.write_text("pose_map:\n  prior_mean: learned\n")
    with pytest.raises(ScenarioError, match=r"pose_map\.prior_mean"):
        load_scenario(path)


# ---- the loaded prior mean m(F_z, X_w) (issue 18 item 4) ------------------------------------

def _loaded(F, X):
    """A made-up loaded mean, cubic in each input (a bicubic spline reproduces it exactly)."""
    F, X = np.broadcast_arrays(np.asarray(F, float), np.asarray(X, float))
    return np.stack([_mean_cubic(X)[..., j] + c * F + 1e-4 * F ** 3 * (1 + X)
                     for j, c in enumerate((0.01, -0.02, 0.015))], axis=-1)


def _mean_cubic(X):
    return np.stack([-2.4 + 3 * (X - 0.3) ** 3, 2.4 - 10.0 * (X - 0.3), 0.1 + X ** 2], axis=-1)


def test_a_tabulated_loaded_mean_interpolates_extrapolates_and_round_trips(tmp_path):
    from drake_clamp.learning.gp_pose_map import TabulatedLoadedPriorMean, prior_mean_from_json
    from drake_clamp.learning.map_file import MAP_VERSION, PoseMapFile, Samples

    xs, fs = np.linspace(0.30, 0.43, 14), np.arange(0.0, 15.5, 0.5)
    table = _loaded(fs[None, :], xs[:, None])
    mean = TabulatedLoadedPriorMean(xs, fs, table, kind="loaded")
    assert mean.uses_force and table.shape == (14, 31, 3)
    # Inside the grid: exact for a cubic; beyond it, the edge tangent (linear).
    assert mean(3.3, 0.3571) == pytest.approx(_loaded(3.3, 0.3571), abs=1e-10)
    assert mean.at([3.3, 7.9], [0.31, 0.42]) == pytest.approx(_loaded([3.3, 7.9], [0.31, 0.42]),
                                                              abs=1e-10)
    slope_f = (_loaded(15.0, 0.36) - _loaded(15.0 - 1e-6, 0.36)) / 1e-6
    assert mean(17.0, 0.36) == pytest.approx(_loaded(15.0, 0.36) + 2.0 * slope_f, abs=1e-5)
    assert mean(-0.5, 0.36) == pytest.approx(
        _loaded(0.0, 0.36) - 0.5 * (_loaded(1e-6, 0.36) - _loaded(0.0, 0.36)) / 1e-6, abs=1e-5)
    # JSON: the dispatcher reads either table back.
    again = prior_mean_from_json(json.loads(json.dumps(mean.to_json())))
    assert isinstance(again, TabulatedLoadedPriorMean) and again.kind == "loaded"
    assert np.array_equal(again.at([2.0, 9.0], [0.33, 0.41]), mean.at([2.0, 9.0], [0.33, 0.41]))
    one_d = TabulatedPriorMean.from_function(_mean, np.linspace(0.3, 0.43, 14), kind="kinematic")
    assert isinstance(prior_mean_from_json(one_d.to_json()), TabulatedPriorMean)
    with pytest.raises(ValueError, match="force_N"):
        prior_values(mean, [0.36])

    # A GP about it models theta - m(F_z, X_w): with data equal to the mean the residual is 0,
    # and the prediction is m at any (F_z, X_w), measured or not.
    F = np.tile(FORCES, 2)
    X = np.repeat([0.315, 0.415], len(FORCES))
    theta = _loaded(F, X)
    gp = GpPoseMap.fit(F, X, theta, prior_mean=mean)
    assert gp.prior_mean_kind == "loaded"
    for x in (0.315, 0.365, 0.9):  # beyond its table (0.43 m) m is linear, and still m
        assert np.abs(gp.predict(FORCES, x)[0] - mean.at(FORCES, x)).max() < 1e-9
    theta = theta + _residual(F, X) * 0.01  # now a residual to fit, for the files
    gp = GpPoseMap.fit(F, X, theta, prior_mean=mean)
    # Through both files, the same predictions.
    back = GpPoseMap.load(gp.save(tmp_path / "map.joblib"))
    file = PoseMapFile("gp", gp, Samples(F, X, theta), {}, 93.0, "test")
    json_back = PoseMapFile.load(file.save(tmp_path / "map.json")).pose_map
    assert MAP_VERSION == 3 and json.loads((tmp_path / "map.json").read_text())["version"] == 3
    for other in (back, json_back):
        assert other.prior_mean_kind == "loaded"
        for x in (0.315, 0.365):
            for a, b in zip(other.predict(FORCES, x), gp.predict(FORCES, x)):
                assert np.allclose(a, b, rtol=0, atol=1e-12)


def test_the_loaded_mean_is_the_kinematic_seat_displaced_by_the_nominal_compliance():
    from drake_clamp.experiments.chapter5 import loaded_pose, loaded_prior_mean
    from drake_clamp.station.arm import ArmKinematics
    from drake_clamp.station.beam import loaded_guide_displacement, tool_frame_stiffness
    from drake_clamp.station.station import arm_joint_stiffness

    scenario = Scenario()
    scenario.pose_map.prior_mean = "loaded"
    kinematics = ArmKinematics()
    beam, x = scenario.station.beam, 0.365
    K = tool_frame_stiffness(beam, x)
    # The guide's displacement: linear, K^-1 [F, 0, 0]; in two steps of F / 2 the second
    # step's force follows the guide's rotation theta_y of the first.
    F = 6.0
    linear = np.linalg.solve(K, [F, 0.0, 0.0])
    assert loaded_guide_displacement(beam, x, [F], "linear")[0] == pytest.approx(linear, rel=1e-12)
    first = np.linalg.solve(K, [F / 2, 0.0, 0.0])
    second = first + np.linalg.solve(K, [F / 2 * np.cos(first[2]), F / 2 * np.sin(first[2]), 0.0])
    assert loaded_guide_displacement(beam, x, [F], "incremental", max_step_N=F / 2)[0] == \
        pytest.approx(second, rel=1e-12)
    assert linear[0] > 0.02 and linear[2] > 0.05  # 2-3 cm into the beam, 0.1 rad at 6 N
    # The elastica: under a small load the linear beam, but for the weight above the guide
    # (about 0.25 N against a buckling load of about 3 EI / L^2 ... 14 N: a few percent
    # softer); under a large one the guide drops as the beam foreshortens, by about
    # 0.6 u^2 / L for a tip-loaded cantilever (u its deflection), where the linear model
    # has the guide rise by the face offset's rotation.
    small = loaded_guide_displacement(beam, x, [0.01], "elastica")[0]
    small_linear = np.linalg.solve(K, [0.01, 0.0, 0.0])
    assert small[[0, 2]] == pytest.approx(small_linear[[0, 2]], rel=0.05)
    assert np.all(small[[0, 2]] >= small_linear[[0, 2]])
    big = loaded_guide_displacement(beam, 0.415, [10.0], "elastica")[0]
    big_linear = np.linalg.solve(tool_frame_stiffness(beam, 0.415), [10.0, 0.0, 0.0])
    drop = 0.6 * big[0] ** 2 / beam.free_length_m(0.415)
    e = beam.thickness_m / 2 + beam.guide_thickness_m
    assert big_linear[1] < 0 < big[1]
    assert big[1] == pytest.approx(drop - e * big[2], rel=0.15)
    with pytest.raises(ValueError, match="elastica"):
        loaded_guide_displacement(beam, x, [F], "cubic")
    # The grid's one shooting over every (location, force) pair is each location's own.
    from drake_clamp.station.beam import loaded_guide_displacement_grid
    grid = loaded_guide_displacement_grid(beam, [0.315, x, 0.415], [0.0, 2.0, F, 10.0])
    for row, location in zip(grid, [0.315, x, 0.415]):
        one = loaded_guide_displacement(beam, location, [0.0, 2.0, F, 10.0])
        assert np.allclose(row, one, rtol=0, atol=1e-12)
    # The tool follows the guide: forward kinematics of the loaded pose is the seat's tool
    # pose + [P_z, -P_x, P_theta] (tool z = world +x, tool x = world -z, both about world y).
    seat_q = kinematic_pose(scenario, x, kinematics)
    seat = kinematics.tool_pose(seat_q)
    for model in ("linear", "incremental", "elastica"):
        q = loaded_pose(scenario, x, [0.0, F], kinematics, model=model)
        assert q[0] == pytest.approx(seat_q, abs=1e-12)
        P = loaded_guide_displacement(beam, x, [F], model)[0]
        assert kinematics.tool_pose(q[1]) == pytest.approx(seat + [P[0], -P[1], P[2]], abs=1e-9)
    # The table: at F = 0 the kinematic pose, at the grid nodes and between them loaded_pose.
    mean = loaded_prior_mean(scenario, [0.355, 0.36, 0.365, 0.37, 0.375])
    assert mean.kind == "loaded"
    assert prior_mean(scenario, [0.355, 0.36, 0.365, 0.37]).kind == "loaded"
    assert mean(0.0, 0.3625) == pytest.approx(kinematic_pose(scenario, 0.3625), abs=1e-6)
    assert mean(F, x) == pytest.approx(loaded_pose(scenario, x, [F], kinematics)[0], abs=1e-9)
    assert mean(4.25, 0.3625) == pytest.approx(loaded_pose(scenario, 0.3625, [4.25])[0], abs=1e-4)
    # A motor-side sensor also reads the joints' deflection K_theta^-1 J^T [F, 0, 0].
    motor = copy.deepcopy(scenario)
    motor.station.arm.joint_sensor = "motor"
    q_link = loaded_pose(scenario, x, [F], kinematics)[0]
    q_motor = loaded_pose(motor, x, [F], kinematics)[0]
    k_theta = arm_joint_stiffness(kinematics, scenario.station)
    assert q_motor - q_link == pytest.approx(
        kinematics.jacobian(q_link).T @ [F, 0.0, 0.0] / k_theta, abs=1e-12)


def test_the_loaded_mean_is_near_a_noise_free_station_run():
    """The signs and sizes against the station itself: the settled poses of a noise-free,
    variation-free stiffness interaction at 365 mm to 10 N (shear under 1 N) are within
    0.006 rad of the loaded mean (measured 0.0040), 0.19 rad of the kinematic one."""
    from drake_clamp.experiments.chapter5 import loaded_pose, measure_location, truth_scenario

    scenario = truth_scenario(Scenario())
    run = measure_location(scenario, 0.365, seed=0)
    assert run["succeeded"] and run["force_N"].max() > 9.5
    error = np.abs(loaded_pose(scenario, 0.365, run["force_N"]) - run["theta_rad"]).max()
    kinematic = np.abs(kinematic_pose(scenario, 0.365) - run["theta_rad"]).max()
    assert error < 0.006 and kinematic > 0.15


def test_a_residual_that_is_all_noise_is_fitted_as_noise():
    # About a prior mean that explains the whole pose, the residual is the measurement's
    # scatter alone (here 5 mrad, independent): its white-noise level, in units of its RMS,
    # is about 1.  Bounded at 0.1 the fit called it signal (amplitude 1.3-2.2, noise 1.5-1.9
    # mrad, the map 0.012 rad off its mean at 325 mm); up to 1 (NOISE_LEVEL_BOUNDS) it is
    # noise, of about 5 mrad, and the signal's variance a few percent of it.
    from drake_clamp.learning.gp_pose_map import NOISE_LEVEL_BOUNDS

    assert NOISE_LEVEL_BOUNDS[1] == 1.0
    rng = np.random.default_rng(3)
    F = np.tile(FORCES, 2)
    X = np.repeat([0.315, 0.335], len(FORCES))
    mean = TabulatedPriorMean.from_function(_mean, np.linspace(0.3, 0.35, 26), kind="kinematic")
    theta = np.array([_mean(x) for x in X]) + rng.normal(0.0, 0.005, (len(F), 3))
    gp = GpPoseMap.fit(F, X, theta, prior_mean=mean)
    assert np.sqrt(gp.noise_variance()) == pytest.approx(0.005, rel=0.3)
    for model in gp.models:
        assert model.kernel_.k1.k1.constant_value < 0.1 * model.kernel_.k2.noise_level
    # and the map stays near its mean between and beyond the data
    for x in (0.325, 0.345):
        assert np.abs(gp.predict(FORCES, x)[0] - _mean(x)).max() < 0.005


def test_a_loaded_table_is_made_once_per_station_and_grid(monkeypatch):
    """The table is a function of the station's config, the locations and the forces alone:
    asked again it is the same numbers without a second tabulation; another beam, another
    location set or another force grid is its own table."""
    from drake_clamp.experiments import chapter5

    monkeypatch.setattr(chapter5, "_LOADED_TABLES", {})  # none made by the tests before
    scenario = Scenario()
    locations = [0.355, 0.36, 0.365, 0.37]
    first = chapter5.loaded_prior_mean(scenario, locations)
    made, real = [], chapter5.loaded_pose

    def counted(scenario, location_m, *args, **kwargs):
        made.append(location_m)
        return real(scenario, location_m, *args, **kwargs)

    monkeypatch.setattr(chapter5, "loaded_pose", counted)
    again = chapter5.loaded_prior_mean(copy.deepcopy(scenario), locations)
    assert made == [] and np.array_equal(again(4.25, 0.3625), first(4.25, 0.3625))
    thick = copy.deepcopy(scenario)
    thick.station.beam.thickness_m = 0.004
    stiffer = chapter5.loaded_prior_mean(thick, locations)
    assert made == locations and not np.allclose(stiffer(8.0, 0.3625), first(8.0, 0.3625))
    chapter5.loaded_prior_mean(scenario, [0.36, 0.365, 0.37, 0.375])
    finer = copy.deepcopy(scenario)
    finer.pose_map.normal_force_increment_N = 0.25
    chapter5.loaded_prior_mean(finer, locations)
    assert made == locations + [0.36, 0.365, 0.37, 0.375] + locations
