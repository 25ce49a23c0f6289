"""Shared fixtures.

The session fixtures that run a simulation are made once per test run, not once per
pytest-xdist worker (``shared``: the first worker to ask makes the value and pickles it
beside the workers' temporary folders, under a file lock; the others read it)."""

import pickle

import pytest
from filelock import FileLock
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

from drake_clamp.experiments.calibration import measure_stiffness
from drake_clamp.experiments.chapter3 import learn
from drake_clamp.experiments.contact_stiffness import tool_contact_stiffness
from drake_clamp.learning.gp_pose_map import GpPoseMap, scaled_inputs
from drake_clamp.scenario import Scenario, StationConfig


@pytest.fixture(scope="session")
def shared(tmp_path_factory, worker_id):
    """``shared(name, make)``: ``make()``'s value, made by the first worker that asks for
    ``name`` and read from its pickle by the others (pytest-xdist's own recipe for a
    session fixture made once); ``make`` gets the folder shared by every worker."""
    root = tmp_path_factory.getbasetemp() if worker_id == "master" \
        else tmp_path_factory.getbasetemp().parent

    def get(name: str, make):
        path = root / f"{name}.pickle"
        with FileLock(str(path) + ".lock"):
            if path.is_file():
                return pickle.loads(path.read_bytes())
            folder = root / name
            folder.mkdir(exist_ok=True)
            value = make(folder)
            path.write_bytes(pickle.dumps(value))
            return value

    return get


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
def learned_4N(shared):
    """(scenario, InteractionResult): the heuristic learning run at X_w = 415 mm to 4 N
    (30 steps, 36.5 s simulated), the thresholds and everything else the defaults.  Made
    once per test run: its ``trace`` is dropped (None; it holds the Diagram, which does not
    pickle), its log and summary kept."""
    from dataclasses import replace

    scenario = Scenario()
    for config in (scenario.heuristic, scenario.stiffness):
        config.target_normal_force_N = 4.0
    scenario.heuristic.max_duration_s = 120.0
    return scenario, shared("learned_4N", lambda _: replace(learn(scenario), trace=None))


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
def reproduced_4N(request, shared):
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

    def make(base):
        config = base / "short.yaml"
        config.write_text(REPRODUCE_4N)
        run = prepare_report_dir(base / "run")  # the report folder, as ``learn`` makes it
        learned = request.getfixturevalue("learned_4N")  # only where it is made here
        write_log(learned[1].log, run / LOG_NAME)
        out = base / "reproduce.json"
        assert main(["reproduce", "--config", str(config), "--from", str(run),
                     "--json", str(out)]) == 0
        return run, json.loads(out.read_text())

    return shared("reproduced_4N", make)


@pytest.fixture(scope="session")
def contact_stiffness(shared):
    """The tool-frame contact stiffness dW/dP (3x3) of the default station at X_w = 415 mm,
    read by a sensor without calibration error (the physics; a real sensor's error E makes
    the measured matrix (I + E) K, off symmetric by up to a few percent)."""
    def make(_):
        scenario = Scenario()
        scenario.station.sensor.accuracy_95_fraction = [0.0, 0.0, 0.0]
        return tool_contact_stiffness(scenario)

    return shared("contact_stiffness", make)


@pytest.fixture(scope="session")
def default_calibration(shared) -> dict:
    """``measure_stiffness`` of the default station (the four probe simulations)."""
    return shared("default_calibration", lambda _: measure_stiffness(StationConfig()))


@pytest.fixture(scope="session")
def spatial_clamp_3N(shared):
    """``run_spatial_clamp`` on the six-joint station to 3 N (60 s at most, the shared safety
    limits, the arm's defaults: its minimum joint move on, the clamp on the velocity
    interface): (station config, SpatialClampResult).  Shared by
    test_spatial_clamp (the physics) and test_typed_results (the keys)."""
    from drake_clamp.experiments.spatial_clamp import run_spatial_clamp
    from drake_clamp.scenario import with_overrides
    def make(_):
        scenario = with_overrides(Scenario(), {"spatial_clamp.target_normal_force_N": 3.0})
        station = with_overrides(scenario.station, {"kind": "spatial"})
        return station, run_spatial_clamp(station, scenario.spatial_clamp, 60.0, scenario.safety)

    return shared("spatial_clamp_3N", make)
