"""What the station's configuration and trial draw really do to a running station: the F/T
drift reaches the measured wrench, each joint's own deadband reaches the arm interface, and
gravity compensation holds the unloaded arm still."""

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from drake_clamp.experiments.contact_stiffness import noise_free
from drake_clamp.experiments.runner import run_station
from drake_clamp.scenario import StationConfig
from drake_clamp.station.station import MakeClampStation
from drake_clamp.station.variation import TrialDraw


def _hold(builder, station):
    source = builder.AddNamedSystem("hold", ConstantVectorSource(station.initial_joint_angles))
    builder.Connect(source.get_output_port(), station.diagram.GetInputPort("joint_position_command"))


def test_the_trial_drift_reaches_the_measured_wrench_after_the_tare():
    """Noise-free sensor, arm held at the seat: measured - true = drift (t - tare) exactly."""
    config = noise_free(StationConfig())
    drift = (0.05, -0.02, 0.001)  # N/s, N/s, N m/s
    trial = TrialDraw(0.0, (config.arm.min_joint_move_rad,) * 3, drift)
    trace = run_station(config, _hold, 2.0, trial=trial)
    offset = trace["wrench_measured"] - trace["wrench_true"]
    after = trace.time_s > config.sensor.tare_time_s + 0.02
    expected = np.outer(trace.time_s[after] - config.sensor.tare_time_s, drift)
    assert np.allclose(offset[after], expected, atol=np.abs(drift).max() * 0.011)  # one period
    assert offset[-1, 0] > 0.09 and offset[-1, 1] < -0.035  # it is there, with its sign


def test_each_joints_own_deadband_reaches_the_arm_interface():
    """Deadbands 4, 6 and 5 mrad drawn per joint: a 5.5 mrad command moves joints 1 and 3 and
    leaves joint 2 where it was."""
    config = StationConfig()
    trial = TrialDraw(0.0, (0.004, 0.006, 0.005), (0.0, 0.0, 0.0))
    station = MakeClampStation(config, trial=trial)
    q0 = station.initial_joint_angles

    def command(builder, station):
        source = builder.AddNamedSystem("step", TrajectorySource(PiecewisePolynomial.ZeroOrderHold(
            [0.0, 0.3, 2.0], np.column_stack([q0, q0 + 0.0055, q0 + 0.0055]))))
        builder.Connect(source.get_output_port(), station.diagram.GetInputPort("joint_position_command"))

    trace = run_station(config, command, 1.5, trial=trial)
    moved = trace["joint_setpoint"][-1] - q0
    assert np.allclose(moved, [0.0055, 0.0, 0.0055], atol=1e-9)


def test_gravity_compensation_holds_the_unloaded_arm_still():
    """The tool free of the guide, the servo holding the seat for 2 s: the links stay within
    20 urad of it, where gravity uncompensated would sag them by K_theta^-1 tau_g (from the
    arm's model: more than 100 times that)."""
    config = noise_free(StationConfig())
    station = MakeClampStation(config, attach_tool=False)
    builder = DiagramBuilder()
    builder.AddNamedSystem("station", station.diagram)
    _hold(builder, station)
    simulator = Simulator(builder.Build())
    station.set_initial_state(simulator.get_mutable_context())
    simulator.AdvanceTo(2.0)
    plant_context = station.plant.GetMyContextFromRoot(simulator.get_context())
    q = station.plant.GetPositions(plant_context, station.plant.GetModelInstanceByName("mico_planar"))
    assert np.abs(q - station.initial_joint_angles).max() < 2e-5
    model = station.kinematics.plant
    context = model.CreateDefaultContext()
    model.SetPositions(context, station.initial_joint_angles)
    sag = np.abs(model.CalcGravityGeneralizedForces(context) / station.joint_stiffness_Nm_per_rad)
    assert sag.max() > 100 * 2e-5
