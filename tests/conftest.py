"""Shared fixtures."""

import pytest
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

from drake_clamp.experiments.calibration import measure_stiffness
from drake_clamp.experiments.chapter3 import learn
from drake_clamp.experiments.contact_stiffness import tool_contact_stiffness
from drake_clamp.learning.gp_pose_map import GpPoseMap, scaled_inputs
from drake_clamp.scenario import Scenario, StationConfig


@pytest.fixture
def fixed_gp_map() -> GpPoseMap:
    """Three GPs with fixed hyperparameters (c = 1, RBF length 0.5, white noise n = 0.25 in
    normalised units) on two points (F = 0 N at X_w = 0.3 and 0.9 m), 6 scaled units apart
    (uncorrelated: exp(-72)); targets [0, 0.2], [1, 1.4] and [-0.5, -0.5] rad."""
    X = scaled_inputs([0.0, 0.0], [0.3, 0.9])
    models = []
    for y in ([0.0, 0.2], [1.0, 1.4], [-0.5, -0.5]):
        kernel = ConstantKernel(1.0, "fixed") * RBF(0.5, "fixed") + WhiteKernel(0.25, "fixed")
        models.append(GaussianProcessRegressor(kernel, normalize_y=True, optimizer=None).fit(X, y))
    return GpPoseMap(models)


@pytest.fixture(scope="session")
def learned_4N():
    """(scenario, InteractionResult): the heuristic learning run at X_w = 415 mm to 4 N
    (30 steps, 36.5 s simulated), the thresholds and everything else the defaults."""
    scenario = Scenario()
    for config in (scenario.heuristic, scenario.stiffness):
        config.target_normal_force_N = 4.0
    scenario.heuristic.max_duration_s = 120.0
    return scenario, learn(scenario)


REPRODUCE_4N = """
heuristic:
  target_normal_force_N: 4.0
  max_duration_s: 120.0
stiffness:
  target_normal_force_N: 4.0
replay:
  speeds: [8]
"""


@pytest.fixture(scope="session")
def reproduced_4N(learned_4N, tmp_path_factory):
    """(folder, summary): ``reproduce --config REPRODUCE_4N --from`` a folder holding
    ``learned_4N``'s log (REPRODUCE_4N is that fixture's scenario with ``replay.speeds``
    [8]: six short replays, 4.5 s each, and the 8x one again for the Meshcat page), and its
    ``--json`` summary as read back.  Shared by test_chapter3 (the physics) and
    test_typed_results (the keys)."""
    import json

    from drake_clamp.cli import main
    from drake_clamp.commands.learn import LOG_NAME
    from drake_clamp.learning.interaction_log import write_log
    from drake_clamp.report.output import prepare_report_dir

    base = tmp_path_factory.mktemp("reproduced_4N")
    config = base / "short.yaml"
    config.write_text(REPRODUCE_4N)
    run = prepare_report_dir(base / "run")  # the report folder, as ``learn`` makes it
    write_log(learned_4N[1].log, run / LOG_NAME)
    out = base / "reproduce.json"
    assert main(["reproduce", "--config", str(config), "--from", str(run), "--json", str(out)]) == 0
    return run, json.loads(out.read_text())


@pytest.fixture(scope="session")
def contact_stiffness():
    """The tool-frame contact stiffness dW/dP (3x3) of the default station at X_w = 415 mm,
    read by a sensor without calibration error (the physics; a real sensor's error E makes
    the measured matrix (I + E) K, off symmetric by up to a few percent)."""
    scenario = Scenario()
    scenario.station.sensor.accuracy_95_fraction = [0.0, 0.0, 0.0]
    return tool_contact_stiffness(scenario)


@pytest.fixture(scope="session")
def default_calibration() -> dict:
    """``measure_stiffness`` of the default station (the four probe simulations)."""
    return measure_stiffness(StationConfig())


@pytest.fixture(scope="session")
def spatial_clamp_3N():
    """``run_spatial_clamp`` on the six-joint station to 3 N (60 s at most, the shared safety
    limits, the arm's defaults: its minimum joint move on, the clamp on the velocity
    interface): (station config, SpatialClampResult).  Shared by
    test_spatial_clamp (the physics) and test_typed_results (the keys)."""
    from drake_clamp.experiments.spatial_clamp import run_spatial_clamp
    from drake_clamp.scenario import with_overrides
    scenario = with_overrides(Scenario(), {"spatial_clamp.target_normal_force_N": 3.0})
    station = with_overrides(scenario.station, {"kind": "spatial"})
    return station, run_spatial_clamp(station, scenario.spatial_clamp, 60.0, scenario.safety)
