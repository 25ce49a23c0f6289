"""examples/plain_diagram.py, the station and the heuristic controller wired in plain view, run
for a short simulated time: the controller moves the arm into the beam and F_z rises, inside
the safety limits."""

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from drake_clamp.scenario import SafetyConfig

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "plain_diagram.py"


@pytest.fixture(scope="module")
def plain_diagram():
    spec = importlib.util.spec_from_file_location("plain_diagram", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_plain_diagram_clamps_towards_the_target(plain_diagram):
    log, station, controller, context, stop = plain_diagram.run(duration_s=15.0)
    assert context.get_time() == pytest.approx(15.0)
    assert stop is None  # the shared safety stop is in the Diagram and never tripped
    wrench = log.data().T  # (n, 3): F_z, F_x, T_y at the command period
    limits = SafetyConfig()
    # The tool is pressed into the beam, well on the way to 10 N, and nothing passed a
    # safety limit on the way (measured: F_z 2.28 N after 15 s, 6 increments).
    assert 1.0 < wrench[-1, 0] < 10.0
    assert np.max(wrench[:, 0]) < limits.normal_N
    assert np.max(np.abs(wrench[:, 1])) < limits.shear_N
    assert np.max(np.abs(wrench[:, 2])) < limits.torque_Nm
    counters = controller.counters(controller.GetMyContextFromRoot(context))
    assert counters["increments"] >= 3 and not counters["failure_reason"]
    # The arm moved: the measured joints left the seat by more than a minimum joint move.
    q = station.diagram.GetOutputPort("joint_position_measured").Eval(
        station.diagram.GetMyContextFromRoot(context))
    assert np.max(np.abs(q - station.initial_joint_angles)) > 0.005
