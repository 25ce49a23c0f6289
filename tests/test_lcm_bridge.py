"""The Kinova LCM bridge: the joint mapping and the F/T weight compensation by hand, the
position interface streamed as velocities, the streams' watchdog alone on a fake clock,
the driver's plant sensor against the bridge's conversion (a turned sensor, a wrong
mounting, a wrong tool mass), the loopback against ``sim-driver`` (a short target, 1 N with
0.8 s settles, through a relay that injects jitter, here; without it and the full one in
the slow set), and the safety behaviour on a fake arm: a lost stream, the start-pose
refusal, the safety stop, Ctrl-C (and, in the slow set, the mounting check), each with its
line and the zero-velocity command."""

import json
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from drake import lcmt_force_torque, lcmt_jaco_command, lcmt_jaco_status
from pydrake.lcm import DrakeLcm
from pydrake.math import RotationMatrix
from pydrake.systems.analysis import Simulator

from drake_clamp.cli import main
from drake_clamp.learning.interaction_log import read_log
from drake_clamp.scenario import RobotConfig, Scenario, with_overrides
from drake_clamp.station.arm import ArmKinematics
from drake_clamp.station.kinova.messages import (contact_wrench, robot_angles, robot_velocities,
                                                 sensor_reading, station_angles)
from drake_clamp.station.kinova.systems import PositionStreamer
from drake_clamp.station.station import initial_joint_angles

G = 9.81


def url(port: int) -> str:
    return f"udpm://239.255.76.67:{port}?ttl=0"


# ---- by hand --------------------------------------------------------------------------------

def test_joint_mapping_round_trip_and_held_joints():
    robot = with_overrides(Scenario(), {"robot.joint_signs": [1.0, -1.0, 1.0],
                                        "robot.joint_offsets_rad": [0.1, 0.0, -3.14]}).robot
    theta = np.array([-2.3, 1.87, 0.44])
    q = robot_angles(theta, robot, others=[0.5, 0, 0, 0.7, 0, 0.9])
    assert q[[0, 3, 5]].tolist() == [0.5, 0.7, 0.9]  # MICO joints 1, 4, 6 untouched
    assert np.allclose(q[[1, 2, 4]], [-2.4, -1.87, 3.58])
    assert np.allclose(station_angles(q, robot), theta)
    v = robot_velocities([0.1, 0.2, 0.3], robot)
    assert v.tolist() == [0.0, 0.1, -0.2, 0.0, 0.3, 0.0]


def test_weight_compensation_by_hand():
    """The tool horizontal (tool axis along world +x): gravity is +x in the sensor frame.
    Its weight reads f = [m g, 0, 0] and tau = c x f = [0, m g c_z, 0]; compensated, zero;
    uncompensated (mass 0), F_x = -m g and T_y = m g (p_z - c_z) at the contact point."""
    robot = RobotConfig()
    R_WT = RotationMatrix.MakeYRotation(np.pi / 2).matrix()
    weight = 0.040 * G
    reading = [weight, 0, 0, 0, weight * 0.030, 0]
    assert np.allclose(contact_wrench(reading, R_WT, robot), 0, atol=1e-12)
    massless = with_overrides(Scenario(), {"robot.tool_mass_kg": 0.0}).robot
    assert np.allclose(contact_wrench(reading, R_WT, massless),
                       [0.0, -weight, weight * (0.060 - 0.030)])
    # Pushing 5 N into the workpiece: the contact loads the sensor by -5 N along its z.
    R_down = RotationMatrix.MakeYRotation(np.pi).matrix()  # tool axis pointing down
    push = [0, 0, -5.0 + 0.040 * G, 0, 0, 0]  # the weight along +z_S with the axis down
    assert np.allclose(contact_wrench(push, R_down, robot), [5.0, 0, 0], atol=1e-12)


def test_sensor_reading_inverts_contact_wrench_at_any_pose_and_mount():
    robot = with_overrides(Scenario(), {"robot.sensor_to_contact_rpy_rad": [0.0, 0.0, 0.7],
                                        "robot.tool_center_of_mass_m": [0.004, -0.002, 0.031]}).robot
    for pitch in (-0.4, 0.3, 1.2):
        R_WT = RotationMatrix.MakeYRotation(pitch).matrix()
        w = np.array([4.2, -1.3, 0.07])
        assert np.allclose(contact_wrench(sensor_reading(w, R_WT, robot), R_WT, robot), w)


def test_position_streamer_moves_to_the_command_within_the_limits():
    q0, period = np.array([-2.3, 1.87, 0.44]), 0.01
    limits = [0.628, 0.628, 0.838]
    streamer = PositionStreamer(q0, period, limits, 2.0, 0.005)
    context = streamer.CreateDefaultContext()
    target = q0 + [0.03, -0.01, 0.004]  # the wrist's 0.004 rad is under the minimum move
    streamer.get_input_port().FixValue(context, target)
    simulator = Simulator(streamer, context)
    q, velocity_out = q0.copy(), streamer.GetOutputPort("joint_velocity_command")
    for k in range(1, 200):
        simulator.AdvanceTo(k * period)
        v = velocity_out.Eval(context)
        assert np.all(np.abs(v) <= np.asarray(limits) + 1e-9)
        q += v * period
    assert np.allclose(q, q0 + [0.03, -0.01, 0.0], atol=1e-12)
    assert np.allclose(velocity_out.Eval(context), 0)


# ---- the watchdog on a fake clock -----------------------------------------------------------

class FakeClock:
    """A wall clock the test sets (s)."""

    def __init__(self):
        self.now = 100.0

    def __call__(self):
        return self.now


def test_the_watch_alone_counts_late_messages_and_stops_on_loss():
    """Bounds 0.05 s (late) and 0.15 s (lost).  Gaps of 0.01, 0.04 (not late), 0.07 and
    0.12 s (late): 2 late, the longest 0.12 s; then silence: a check at 0.149 s still
    rides, the one at 0.16 s stops with the gap and the run's time in its line."""
    from drake_clamp.station.kinova.watchdog import LATE, LONGEST, StreamWatch
    clock = FakeClock()
    watch_of = StreamWatch("status stream (S)", 0.05, 0.15, 2.0, clock)
    watch = watch_of.new_watch()
    stamp = 0
    for gap in (0.0, 0.01, 0.04, 0.07, 0.12):
        clock.now += gap
        stamp += 1
        assert watch_of.fresh(watch, stamp, True) == (True, None)
        assert watch_of.fresh(watch, stamp, True) == (False, None)  # the same message again
    assert watch[LATE] == 2 and watch[LONGEST] == pytest.approx(0.12)
    clock.now += 0.149
    assert watch_of.fresh(watch, stamp, True, t=3.0) == (False, None)
    clock.now += 0.011
    new, stopped = watch_of.fresh(watch, stamp, True, t=3.01)
    assert not new and stopped == ("the status stream (S) was lost: no new message for 160 ms "
                                   "(more than 150 ms, robot.stream_timeout_s) at t = 3.01 s")
    assert watch[LONGEST] == pytest.approx(0.16) and watch[LATE] == 2


def test_the_watch_waits_connect_timeout_for_the_first_message():
    from drake_clamp.station.kinova.watchdog import StreamWatch
    clock = FakeClock()
    watch_of = StreamWatch("F/T stream (F)", 0.05, 0.15, 2.0, clock)
    watch = watch_of.new_watch()
    assert watch_of.fresh(watch, 0, False) == (False, None)
    clock.now += 1.9
    assert watch_of.fresh(watch, 0, False) == (False, None)
    clock.now += 0.2
    assert watch_of.fresh(watch, 0, False)[1] == "the F/T stream (F) sent nothing for 2.1 s"


def test_a_late_bound_not_below_the_loss_bound_is_refused():
    from drake_clamp.scenario import ScenarioError
    with pytest.raises(ScenarioError, match="'robot.late_message_s': 0.2 s must be below "
                                            "robot.stream_timeout_s = 0.15 s"):
        with_overrides(Scenario(), {"robot.late_message_s": 0.2})


def _status(stamp: int, theta, robot) -> lcmt_jaco_status:
    msg = lcmt_jaco_status()
    msg.utime, msg.num_joints = stamp, robot.num_joints
    msg.joint_position = robot_angles(theta, robot).tolist()
    return msg


def test_the_status_reader_holds_the_last_message_while_late_and_stops_when_lost():
    """The reader alone, its input fixed, on the fake clock paced with its 10 ms periods:
    messages every period to t = 0.1 s, one 0.1 s late (counted, the angles held meanwhile),
    then none: the simulation ends (ReachedTermination) at the first period more than
    robot.stream_timeout_s (0.155 s here, off the 10 ms grid) after the last message,
    with the reader's line."""
    from pydrake.systems.analysis import SimulatorStatus

    from drake_clamp.station.kinova.systems import JacoStatusReader
    from drake_clamp.station.kinova.watchdog import LATE, LONGEST
    robot = with_overrides(Scenario(), {"robot.stream_timeout_s": 0.155}).robot
    clock, period = FakeClock(), 0.01
    q0 = np.array([-2.3, 1.87, 0.44])
    reader = JacoStatusReader(robot, q0, period, clock)
    context = reader.CreateDefaultContext()
    port = reader.get_input_port()
    simulator = Simulator(reader, context)
    start = clock.now
    arrivals = [0.01 * k for k in range(11)] + [0.21]  # a 0.1 s gap before the last
    status = None
    for k in range(60):
        t = k * period
        clock.now = start + t
        arrived = [a for a in arrivals if a <= t + 1e-9]
        port.FixValue(context, _status(len(arrived), q0 + 0.001 * len(arrived), robot))
        status = simulator.AdvanceTo(t + 1e-6)  # this period's update
        if status.reason() == SimulatorStatus.ReturnReason.kReachedTerminationCondition:
            break
        if 0.11 <= t < 0.21:  # late: the last message's angles held
            assert np.allclose(reader.GetOutputPort("joint_position_measured").Eval(context),
                               q0 + 0.011)
    assert k == 37  # t = 0.37 s: 0.16 s after the last message at 0.21 s
    assert "no new message for 160 ms" in status.message() and "at t = 0.37 s" in status.message()
    watch = reader.watch(context)
    assert watch[LATE] == 1 and watch[LONGEST] == pytest.approx(0.16)
    assert reader.stopped(context).startswith("the status stream (KINOVA_JACO_STATUS) was lost")


# ---- the conventions from both sides ---------------------------------------------------------

TURNED = {"robot.sensor_to_contact_rpy_rad": [0.3, 0.0, 0.7]}  # tilted 17 deg, turned 40 deg


def _driver_against_bridge(driver_fields: dict, bridge_fields: dict):
    """``sim-driver``'s diagram (noise-free sensor, in-memory LCM) moved along the pure-F_z
    direction of K_m at 4 N/s from 0.3 to 0.8 s and held to 1.2 s, its F/T messages read by
    the bridge's ``ForceTorqueReader`` (its own robot section, inputs fixed every period):
    (bridge's wrench, the station's own, the reader, its context, the station's measured
    angles at the seat and at the end, the reader's last status, and the history of the
    three: (n, 3) each)."""
    from drake_clamp.experiments.contact_stiffness import noise_free
    from drake_clamp.station.kinova.messages import jaco_command
    from drake_clamp.station.kinova.sim_driver import MakeSimDriver
    from drake_clamp.station.kinova.systems import ForceTorqueReader

    scenario = with_overrides(Scenario(), {"variation.enabled": False, **driver_fields})
    scenario.station = noise_free(scenario.station)
    bridge = with_overrides(Scenario(), bridge_fields).robot
    lcm = DrakeLcm("memq://")
    driver, station = MakeSimDriver(scenario, lcm)
    simulator = Simulator(driver)
    context = simulator.get_mutable_context()
    station.set_initial_state(context)
    simulator.Initialize()
    reader = ForceTorqueReader(bridge, ArmKinematics(), 0.01, scenario.station.sensor.tare_time_s,
                               clock=lambda: 0.0)  # a clock that stands still: never lost
    reader_context = reader.CreateDefaultContext()
    reading = Simulator(reader, reader_context)
    ft = driver.GetSubsystemByName("ft_writer").get_output_port()
    inner = driver.GetSubsystemByName("station")
    v = 4.0 * np.linalg.solve(  # rad/s: K_m^-1 [4 N/s, 0, 0] at the seat (docs/hardware.md)
        [[76.6, -77.04, -138.83], [2075.34, 3866.91, 2214.89], [7.57, 48.89, 49.89]], [1.0, 0, 0])
    history = []
    for k in range(1, 121):
        t = 0.01 * k
        lcm.Publish(scenario.robot.command_channel, jaco_command(
            scenario.robot, k, robot_velocities(v if 0.3 <= t < 0.8 else np.zeros(3),
                                                scenario.robot)).encode())
        simulator.AdvanceTo(t)
        inner_context = inner.GetMyContextFromRoot(context)
        q = inner.GetOutputPort("joint_position_measured").Eval(inner_context)
        if k == 1:
            q_seat = q.copy()
        reader.GetInputPort("ft").FixValue(reader_context, ft.Eval(
            ft.get_system().GetMyContextFromRoot(context)))
        reader.GetInputPort("joint_position_measured").FixValue(reader_context, q)
        status = reading.AdvanceTo(t)
        if reader.mounting_error(reader_context):
            break
        history.append((reader.GetOutputPort("wrench_measured").Eval(reader_context).copy(),
                        inner.GetOutputPort("wrench_measured").Eval(inner_context).copy(), q))
    ours = inner.GetOutputPort("wrench_measured").Eval(inner_context)
    theirs = reader.GetOutputPort("wrench_measured").Eval(reader_context)
    return (theirs, ours, reader, reader_context, q_seat, q, status,
            [np.array(column) for column in zip(*history)])


def test_the_bridge_reads_the_plant_sensor_as_the_station_does_turned_and_weighed():
    """A sensor tilted and turned on the tool (both sides told so) and the plant's 40 g
    tool: settled at about 2 N, the bridge's [F_z, F_x, T_y] is the in-process station's
    but for the tool's weight, which the bridge removes and the station's tared sensor
    keeps: its change over the clamp's tool pitch change dphi, m g dphi on F_z (by hand,
    the tool horizontal: the weight's component along the tool axis).  At every sample,
    moving and settled, F_x and T_y agree to 1 mN and 0.1 mN m (the driver samples the
    plant's reaction as the station's sensor does)."""
    theirs, ours, reader, context, q_seat, q, _, (bridge, station, angles) = \
        _driver_against_bridge(TURNED, TURNED)
    assert reader.mounting_error(context) is None
    assert 1.5 < ours[0] < 2.5 and np.ptp(station[:, 1]) > 1.0  # loaded, F_x swinging
    dphi = np.sum(angles - q_seat, axis=1)  # the planar tool's pitch is the joints' sum
    assert 0.03 < abs(dphi[-1]) < 0.06
    assert np.allclose(bridge[:, 0] - station[:, 0], 0.040 * G * np.abs(dphi), atol=1e-3)
    assert np.max(np.abs(bridge[:, 1] - station[:, 1])) < 1e-3
    assert np.max(np.abs(bridge[:, 2] - station[:, 2])) < 1e-4


def test_on_a_drawn_world_the_driver_turns_the_sensor_as_the_station_does():
    """World 3's F/T sensor sits 1.78 mrad off its drawing (``station.world``); the bridge
    is not told (it reads the nominal mounting).  The driver adds the station's sensor errors
    (its ``wrench_measured`` less its ``wrench_true``), the turn of
    ``devices.sensor_mounting_map`` among them, so the bridge's F_x and T_y are the
    in-process station's to 1 mN and 0.1 mN m at every sample; the turn itself,
    sin(1.78 mrad) F_z, is several mN by the end."""
    world = {"station.world.tolerances": "published", "station.world.seed": 3}
    *_, (bridge, station, _) = _driver_against_bridge(world, {})
    assert np.max(np.abs(bridge[:, 1] - station[:, 1])) < 1e-3
    assert np.max(np.abs(bridge[:, 2] - station[:, 2])) < 1e-4
    assert abs(np.sin(0.0017767) * station[-1, 0]) > 2e-3  # the turn is larger than the match


def test_a_mounting_set_wrong_in_the_bridge_is_caught_before_the_clamp():
    """The driver's sensor turned, the bridge told it is not: the in-plane load leaks into
    F_y, and the reader stops the run with the line naming the field while F_z is still a
    fraction of the 10 N clamp."""
    theirs, ours, reader, context, *_, status, _ = _driver_against_bridge(TURNED, {})
    line = reader.mounting_error(context)
    assert line is not None and "robot.sensor_to_contact_rpy_rad" in line
    assert "robot.out_of_plane_fraction" in line and line in status.message()
    assert ours[0] < 2.0


def test_a_tool_mass_set_wrong_in_the_bridge_moves_f_z_by_the_weight_change_only():
    """Twice the tool's mass in the bridge: the tare removes the weight at the seat, so the
    error is the extra mass's weight change over the clamp's pitch change, m g dphi (by
    hand), at 2 N under one count of the sensor (1/16 N; RobotConfig says what it is at
    10 N)."""
    right, *_ = _driver_against_bridge({}, {})
    wrong, _, reader, context, q_seat, q, *_ = _driver_against_bridge({}, {"robot.tool_mass_kg": 0.080})
    dphi = abs(float(np.sum(q - q_seat)))
    assert wrong[0] - right[0] == pytest.approx(0.040 * G * dphi, abs=2e-3)
    assert abs(wrong[0] - right[0]) < 1 / 16


# ---- the loopback ---------------------------------------------------------------------------

def _driver(lcm_url: str, duration_s: float, *settings):
    process = subprocess.Popen(
        [sys.executable, "-m", "drake_clamp.cli", "sim-driver", "--lcm-url", lcm_url,
         "--duration", str(duration_s), "--no-variation", *settings],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    for line in process.stdout:  # built and publishing
        if "waiting for the first command" in line:
            return process
    raise AssertionError(f"sim-driver did not start (status {process.wait()})")


# On a 2-core machine shared with other work the Python driver is at times descheduled for
# longer than the default robot.stream_timeout_s (0.15 s, for a lab's control PC: what it is
# and why is in RobotConfig), once 230 ms here; the loopbacks relax it to 1 s, which
# tests the same logic.  The bounds themselves have their own tests below.
RELAXED = ("--set", "robot.late_message_s=0.15", "--set", "robot.stream_timeout_s=1.0")


def _relay(lcm_url: str, duration_s: float, every_s: float, hold_s: float):
    """tests/lcm_jitter_relay.py from the driver's channels (SIM_STATUS, SIM_FT) to the
    client's (the defaults), holding both every ``every_s`` for ``hold_s``."""
    robot = RobotConfig()
    process = subprocess.Popen(
        [sys.executable, str(Path(__file__).with_name("lcm_jitter_relay.py")), lcm_url,
         f"SIM_STATUS:{robot.status_channel}", f"SIM_FT:{robot.ft_channel}",
         "--every", str(every_s), "--hold", str(hold_s), "--duration", str(duration_s)],
        stdout=subprocess.PIPE, text=True)
    assert process.stdout.readline().strip() == "relaying"
    return process


def _loopback(tmp_path, port: int, target_N: float, jitter=None, **heuristic):
    """``learn --robot lcm`` against ``sim-driver`` and the same run in process: (status,
    the robot's JSON, the in-process summary).  ``jitter`` (every_s, hold_s): the driver's
    status and F/T go through the jitter relay."""
    from drake_clamp.experiments.interaction import run_interaction

    fields = {"heuristic.target_normal_force_N": target_N,
              **{f"heuristic.{name}": value for name, value in heuristic.items()}}
    settings = [part for field, value in fields.items() for part in ("--set", f"{field}={value}")]
    scenario = with_overrides(Scenario(), {"variation.enabled": False, **fields})
    in_process = run_interaction(scenario, "heuristic").summary.as_dict()
    duration = in_process["duration_s"] + 10
    channels = [] if jitter is None else ["--set", "robot.status_channel=SIM_STATUS",
                                          "--set", "robot.ft_channel=SIM_FT"]
    driver = _driver(url(port), duration, *settings, *channels)
    relay = None if jitter is None else _relay(url(port), duration, *jitter)
    try:
        status = main(["learn", "--robot", "lcm", "--lcm-url", url(port), "--no-variation",
                       *settings, *RELAXED, "--out", str(tmp_path / "robot"),
                       "--json", str(tmp_path / "robot.json")])
    finally:
        for process in (driver, relay):
            if process is not None:
                process.kill()
                process.wait()
    summary = json.loads((tmp_path / "robot.json").read_text())
    return status, summary, in_process


def _same_run(summary, in_process):
    """The loopback's result is the in-process run's: 10% of the iterations, 0.5 N."""
    assert summary["succeeded"]
    assert abs(summary["iterations"] - in_process["iterations"]) <= 0.1 * in_process["iterations"]
    assert abs(summary["final_normal_force_N"] - in_process["final_normal_force_N"]) <= 0.5


def _robot_keys(summary, in_process, port: int):
    """A robot's summary has every in-process key but the simulated world's, the
    watchdog's, and a log in the simulated runs' format."""
    assert (set(in_process) - {"world"}) | {"log_path", "robot", "lcm_url", "late_messages",
                                            "longest_gap_s", "stopped_on_stream_loss"} <= set(summary)
    assert "world" not in summary
    assert summary["robot"] == "lcm" and summary["lcm_url"] == url(port)


@pytest.mark.slow  # wall-clock paced, so it needs an unloaded machine; the logic: the watch
# and the status reader alone (test_the_watch_alone_..., test_the_status_reader_holds_...)
def test_late_messages_within_the_bound_are_ridden_through_to_the_same_result(tmp_path):
    """The short loopback (to 1 N with 0.8 s settles: 7 steps in 5.7 s of the wall clock,
    where 10% of the iterations means the same count) with both streams held 0.3 s every
    1.5 s by the jitter relay (late: over 0.15 s; lost: over 1 s): the run completes with
    the in-process result, each hold counted as a late message on both streams, the
    longest gap the hold's.  (Without the relay: the next test, in the slow set.)"""
    status, summary, in_process = _loopback(tmp_path, 7733, 1.0, jitter=(1.5, 0.3), settle_s=0.8)
    assert status == 0
    _same_run(summary, in_process)
    _robot_keys(summary, in_process, 7733)
    holds = int(summary["duration_s"] // 1.5) - 1  # the holds inside the run, at least
    assert summary["late_messages"] >= 2 * holds >= 4
    assert 0.3 <= summary["longest_gap_s"] < 1.0
    assert summary["stopped_on_stream_loss"] is False
    log = read_log(tmp_path / "robot" / "interaction_log.csv")  # the simulated runs' format
    assert len(log.time_s) == summary["recorded_steps"]


@pytest.mark.slow
def test_loopback_reproduces_the_in_process_interaction_short(tmp_path):
    """The same short loopback without the relay."""
    status, summary, in_process = _loopback(tmp_path, 7731, 1.0, settle_s=0.8)
    assert status == 0
    _same_run(summary, in_process)
    _robot_keys(summary, in_process, 7731)
    assert summary["stopped_on_stream_loss"] is False and summary["longest_gap_s"] < 1.0


@pytest.mark.slow
def test_loopback_reproduces_the_in_process_interaction_full(tmp_path):
    status, summary, in_process = _loopback(tmp_path, 7732, Scenario().heuristic.target_normal_force_N)
    assert status == 0
    _same_run(summary, in_process)


# ---- the safety behaviour on a fake arm ------------------------------------------------------

class FakeArm:
    """Publishes status (the seat, or ``offset_rad`` off it) and F/T (``wrench(t)``) at
    100 Hz until ``status_for_s`` / ``ft_for_s``, and records the commands it receives.
    Its t is the run's: from the first command received (0 before it), so a stream stops
    or a load comes at the same point of the run however long the driver took to start."""

    def __init__(self, port, offset_rad=(0.0, 0.0, 0.0), wrench=lambda t: (0.0, 0.0, 0.0),
                 status_for_s=60.0, ft_for_s=60.0, mounting=None):
        self.lcm = DrakeLcm(url(port))
        self.robot = RobotConfig()
        # its sensor's mounting (``robot`` fields); the reading is made with messages'
        # inverse conversion, so a client told otherwise misreads it
        self.sensor = with_overrides(Scenario(), mounting or {}).robot
        station = Scenario().station
        self.kinematics = ArmKinematics()
        self.seat = initial_joint_angles(self.kinematics, station, station.tool_location_m, "x")
        self.theta = self.seat + np.asarray(offset_rad)
        self.wrench, self.status_for, self.ft_for = wrench, status_for_s, ft_for_s
        self.commands, self.command_times, self.first_command = [], [], None
        self.lcm.Subscribe(self.robot.command_channel, self._command)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _command(self, data):
        if self.first_command is None:
            self.first_command = time.monotonic()
        self.commands.append(lcmt_jaco_command.decode(data))
        self.command_times.append(time.monotonic())

    def _run(self):
        from drake_clamp.station.kinova.messages import contact_rotation
        start = time.monotonic()
        while not self._stop.is_set():
            now = time.monotonic()
            stamp = int(1e6 * (now - start)) + 1
            t = 0.0 if self.first_command is None else now - self.first_command
            if t < self.status_for:
                msg = lcmt_jaco_status()
                msg.utime, msg.num_joints = stamp, 6
                msg.joint_position = robot_angles(self.theta, self.robot).tolist()
                msg.joint_velocity = msg.joint_torque = [0.0] * 6
                msg.joint_torque_external = msg.joint_current = [0.0] * 6
                msg.num_fingers = 2
                msg.finger_position = msg.finger_velocity = msg.finger_torque = [0.0] * 2
                msg.finger_torque_external = msg.finger_current = [0.0] * 2
                self.lcm.Publish(self.robot.status_channel, msg.encode())
            if t < self.ft_for:
                r = sensor_reading(self.wrench(t), contact_rotation(self.kinematics, self.theta),
                                   self.sensor)
                ft = lcmt_force_torque()
                ft.timestamp = stamp
                ft.fx, ft.fy, ft.fz, ft.tx, ft.ty, ft.tz = (float(x) for x in r)
                self.lcm.Publish(self.robot.ft_channel, ft.encode())
            self.lcm.HandleSubscriptions(10)

    def __enter__(self):
        self._thread.start()
        time.sleep(0.2)
        return self

    def __exit__(self, *exc):
        time.sleep(0.1)  # the last commands
        self._stop.set()
        self._thread.join()

    def last_velocity(self):
        return list(self.commands[-1].joint_velocity)


# The fake arm is a Python thread on a shared test machine, where a gap of 0.15 s (the
# default robot.stream_timeout_s, for a lab's control PC) can come from the scheduler
# alone; the stops tested here are seconds apart, so a 0.5 s bound tests the same logic.
LOSS_S = 0.5
SHARED_MACHINE = ("--set", "robot.late_message_s=0.15", "--set", f"robot.stream_timeout_s={LOSS_S}")


def _learn(tmp_path, port, *extra):
    """``learn --robot lcm`` in a process of its own (the fake arm's thread then has this
    one's interpreter to itself): (status, stdout, stderr)."""
    done = subprocess.run(
        [sys.executable, "-m", "drake_clamp.cli", "learn", "--robot", "lcm", "--lcm-url",
         url(port), *SHARED_MACHINE, "--no-variation", "--out", str(tmp_path / "out"),
         "--json", str(tmp_path / "s.json"), *extra], capture_output=True, text=True, timeout=120)
    return done.returncode, done.stdout, done.stderr


def test_a_lost_ft_stream_stops_the_run_within_the_bound_with_zero_velocity(tmp_path):
    """The F/T stream ends 1.5 s into the run: the run stops after robot.stream_timeout_s
    (its watchdog checks every 10 ms period; 0.1 s allowed for it and a shared machine),
    its last commands zero velocity, exit 1 with one line, and the JSON says so."""
    with FakeArm(7741, ft_for_s=1.5) as arm:
        status, _, err = _learn(tmp_path, 7741)
    assert status == 1, err
    line = err.strip().splitlines()[-1]
    assert line.startswith("drake-clamp: the F/T stream (FT_SENSOR) was lost: no new message for")
    assert "commanded zero velocity" in line
    assert arm.last_velocity() == [0.0] * 6
    summary = json.loads((tmp_path / "s.json").read_text())
    assert summary["stopped_on_stream_loss"] is True and summary["succeeded"] is False
    assert LOSS_S < summary["longest_gap_s"] < LOSS_S + 0.1
    assert summary["failure_reason"] in line
    # the stop: the last command (the third zero-velocity one, 20 ms after the first)
    lost_at = arm.first_command + 1.5
    assert arm.command_times[-1] - lost_at < LOSS_S + 0.1 + 0.02 + 0.1


@pytest.mark.slow  # the check itself: test_a_mounting_set_wrong_in_the_bridge_is_caught...
def test_a_wrong_mounting_stops_the_run_at_the_first_load_with_exit_2(tmp_path):
    """The arm's sensor is turned a quarter turn about the tool axis (a bolt pattern off by
    one hole pair), the client's robot section says it is not: at the first load, 2 N of
    F_z and F_x, the client reads the F_x as F_y and the run stops with the mounting check's
    line naming the field (exit 2, a user's setting) and commands zero velocity."""
    load = lambda t: (0.0, 0.0, 0.0) if t < 1.5 else (2.0, 2.0, 0.0)  # noqa: E731
    quarter = {"robot.sensor_to_contact_rpy_rad": [0.0, 0.0, np.pi / 2]}
    with FakeArm(7746, wrench=load, mounting=quarter) as arm:
        status, _, err = _learn(tmp_path, 7746)
    assert status == 2, err
    line = err.strip().splitlines()[-1]
    assert line.startswith("drake-clamp: the F/T reading has F_y = ")
    assert "robot.sensor_to_contact_rpy_rad" in line and "commanded zero velocity" in line
    assert arm.last_velocity() == [0.0] * 6


def test_a_driver_that_sends_nothing_is_refused(tmp_path):
    status, _, err = _learn(tmp_path, 7742, "--set", "robot.connect_timeout_s=0.3")
    assert status == 1
    assert "the status stream (KINOVA_JACO_STATUS) and the F/T stream (FT_SENSOR) sent nothing" in err


def test_a_start_pose_off_the_seat_is_refused_before_anything_moves(tmp_path):
    with FakeArm(7743, offset_rad=(0.0, 0.05, 0.0)) as arm:
        status, _, err = _learn(tmp_path, 7743)
    assert status == 2, err
    assert "the arm's start pose is 0.0500 rad from the seated pose at joint 3" in err
    assert "robot.start_tolerance_rad" in err
    assert arm.commands == []  # nothing was commanded


def test_the_safety_stop_ends_the_run_and_commands_zero_velocity(tmp_path):
    with FakeArm(7744, wrench=lambda t: (0.0, 0.0, 0.0) if t < 1.5 else (0.0, 40.0, 0.0)) as arm:
        status, out, err = _learn(tmp_path, 7744)
    assert status == 1, err
    summary = json.loads((tmp_path / "s.json").read_text())
    assert summary["stopped_on_safety"] and not summary["succeeded"]
    assert "shear" in summary["failure_reason"]
    assert arm.last_velocity() == [0.0] * 6
    assert "FAILED" in out


def test_ctrl_c_commands_zero_velocity_and_exits_130(tmp_path):
    with FakeArm(7745) as arm:
        process = subprocess.Popen(
            [sys.executable, "-m", "drake_clamp.cli", "learn", "--robot", "lcm", "--lcm-url",
             url(7745), *SHARED_MACHINE, "--no-variation", "--out", str(tmp_path / "out")],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        while not arm.commands and process.poll() is None:
            time.sleep(0.05)
        time.sleep(0.5)
        process.send_signal(signal.SIGINT)
        out, err = process.communicate(timeout=30)
    assert process.returncode == 130, err
    assert err.strip().endswith("drake-clamp: interrupted; commanded zero velocity")
    assert arm.last_velocity() == [0.0] * 6
