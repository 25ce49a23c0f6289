"""The tool-frame contact stiffness dW/dP of the seated station, identified by probe moves.

What an admittance (or any force) controller on the velocity interface sees: the measured
wrench W = [F_z, F_x, T_y] (N, N, N m) against the commanded tool displacement
P = [z, x, theta_y] (m, m, rad), both in the tool-contact frame at the seated initial pose.
The slope K = dW/dP is the robot's compliance (its series-elastic joints) in series with
the workpiece (the beam's bending and its mount), coupled through the weld: a (z, z)
element near 1 / (1/k_robot_normal + 1/k_beam_normal) and an (x, x) element near
1 / (1/k_robot_shear + 1/k_beam_axial), with off-diagonal terms where the beam couples its
deflection and rotation.

The probe, as one would run it on the robot: after the sensor's tare, three small tool-frame
moves per axis (+h, -2h, +h along that axis, each mapped through J(theta_0)^-1 to joint
velocities on the station's velocity interface, so the position interface's minimum-move
deadband plays no part), each held until the beam has settled, and the measured wrench
(with its noise) averaged over a window at the end of each hold.  The commanded
displacement of each hold is read from the servo's set-point (``joint_setpoint``) and
mapped by J(theta_0), so the fit needs no assumption about how the command is sampled.
K and the preload W_0 are then the least-squares fit W = W_0 + K P over the 10 settled
windows (the rest pose and the nine holds).

The probes run without the shared safety limits: they move the seated tool +h, -2h, +h
about its rest, through F_z = 0 by design, so the normal force's floor after contact would
stop them, and their moves are small and fixed (far inside the shear and torque limits).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from drake_clamp.experiments.runner import run_station
from drake_clamp.scenario import Scenario, StationConfig, with_overrides
from drake_clamp.station.station import MakeClampStation
from drake_clamp.station.variation import TrialDraw, nominal_draw

# Probe sizes along z (m), x (m) and theta_y (rad): large enough for the wrench change to
# stand well above the averaged sensor noise (a few mN, 0.4 mN m), small enough to stay
# in the linear range (the beam deflects < 3 mm, the shear stays below its 7.5 N band).
PROBE_TOOL_MOVE = (0.002, 0.0005, 0.005)
MOVE_S = 0.5      # each move at constant joint speed over this time, s
SETTLE_S = 2.0    # each hold, s: the coupled robot-beam modes have died out by its end
AVERAGE_S = 0.5   # the wrench and set-point are averaged over the hold's last AVERAGE_S, s
PROBE_START_S = 0.3  # the first averaging window starts here, 0.2 s after the tare


def probe_plan(tool_move=PROBE_TOOL_MOVE) -> list[np.ndarray]:
    """The tool-frame moves dP (m, m, rad) in order: per axis +h, -2h, +h (back to rest)."""
    moves = []
    for axis, h in enumerate(tool_move):
        for factor in (1.0, -2.0, 1.0):
            dP = np.zeros(3)
            dP[axis] = factor * h
            moves.append(dP)
    return moves


def tool_contact_stiffness(scenario: Scenario, tool_move=PROBE_TOOL_MOVE,
                           seed: int | None = None, details: bool = False):
    """The 3x3 tool-frame stiffness K = dW/dP at the seated initial pose of
    ``scenario.station``: element (i, j) = dW_i / dP_j, rows F_z, F_x, T_y, columns z, x,
    theta_y; N/m in the force rows' z and x columns, N/rad in their theta_y column, N (= N m/m)
    in the T_y row's z and x columns and N m/rad at (theta_y, theta_y).

    ``tool_move``: the probe sizes (m, m, rad).  ``seed``: the sensor noise (default the
    scenario's).  With ``details``, returns ``(K, info)`` where info holds the settled
    windows (``tool_displacement``, ``wrench``), the fit's preload ``wrench_0`` and its
    residual RMS per channel (``residual_rms``)."""
    config = scenario.station
    if PROBE_START_S <= config.sensor.tare_time_s:
        raise ValueError("the probe must start after the sensor's tare")
    station = MakeClampStation(config, interface="velocity")
    q0 = station.initial_joint_angles
    J_inv = np.linalg.inv(station.kinematics.jacobian(q0))
    J0 = station.kinematics.jacobian(q0)

    # Joint-velocity schedule (zero-order hold): rest window, then move/hold per probe.
    t = PROBE_START_S + AVERAGE_S
    times, velocities, windows = [0.0], [np.zeros(3)], [(PROBE_START_S, t)]
    for dP in probe_plan(tool_move):
        times += [t, t + MOVE_S]
        velocities += [J_inv @ dP / MOVE_S, np.zeros(3)]
        t += MOVE_S + SETTLE_S
        windows.append((t - AVERAGE_S, t))
    times.append(t + 1.0)
    velocities.append(np.zeros(3))

    builder = DiagramBuilder()
    builder.AddNamedSystem("station", station.diagram)
    source = builder.AddNamedSystem("probe_moves", TrajectorySource(
        PiecewisePolynomial.ZeroOrderHold(times, np.column_stack(velocities))))
    builder.Connect(source.get_output_port(),
                    station.diagram.GetInputPort("joint_velocity_command"))
    period = config.arm.command_period_s
    wrench_log = LogVectorOutput(station.diagram.GetOutputPort("wrench_measured"), builder, period)
    setpoint_log = LogVectorOutput(station.diagram.GetOutputPort("joint_setpoint"), builder, period)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    station.set_initial_state(simulator.get_mutable_context(), seed)
    simulator.AdvanceTo(windows[-1][1] + 1e-6)

    context = simulator.get_context()
    w_log, q_log = wrench_log.FindLog(context), setpoint_log.FindLog(context)
    sample_t, W_all, Q_all = w_log.sample_times(), w_log.data().T, q_log.data().T
    P, W = [], []
    for start, end in windows:
        inside = (sample_t > start + 1e-9) & (sample_t <= end + 1e-9)
        W.append(W_all[inside].mean(axis=0))
        P.append(J0 @ (Q_all[inside].mean(axis=0) - q0))
    P, W = np.array(P), np.array(W)
    A = np.column_stack([np.ones(len(P)), P])
    coefficients, *_ = np.linalg.lstsq(A, W, rcond=None)
    K = coefficients[1:].T
    if not details:
        return K
    residual = W - A @ coefficients
    return K, {"tool_displacement": P, "wrench": W, "wrench_0": coefficients[0],
               "residual_rms": np.sqrt(np.mean(residual**2, axis=0)),
               "times_s": sample_t, "wrench_trace": W_all}


# ---- the joint-space contact stiffness K_m = dW/dtheta of the station's joint sensor ------
REFERENCE_SETTLE_S = 2.0  # hold after reaching a pose before its probes, s
REFERENCE_HOLD_S = 1.5    # each +/- probe hold, s (the coupled modes have died out by its end)
REFERENCE_AVERAGE_S = 0.2  # the end of each hold averaged over this window, s


def noise_free(config: StationConfig) -> StationConfig:
    """A copy of ``config`` whose sensors are exact: no F/T noise or calibration error, no
    encoder rounding (the trial's F/T drift is removed by the caller's ``TrialDraw``)."""
    return with_overrides(config, {"sensor.accuracy_95_fraction": [0.0, 0.0, 0.0],
                                   "sensor.resolution": [0.0, 0.0, 0.0],
                                   "arm.encoder_counts_per_turn": [0.0, 0.0, 0.0]})


def reference_joint_stiffness(scenario: Scenario, poses, trial: TrialDraw | None = None,
                              probe_rad: float | None = None) -> np.ndarray:
    """The true K_m (Eq. 4.7) of the station at each settled pose: (n, 3, 3), element (r, i)
    = dW_r / dtheta_i, rows [F_z, F_x, T_y] (N/rad, N/rad, N m/rad), columns the joints, with
    theta the station's own joint sensor (``arm.joint_sensor``), as the estimator sees it.

    Measured on a noise-free copy of the station (``noise_free``, the trial's drift removed,
    its guide and deadbands kept): the arm is commanded to each of ``poses`` (n, 3: joint
    position commands, rad) in turn and held ``REFERENCE_SETTLE_S``, then each joint is moved
    to +h and -h about the pose (``probe_rad``, default ``stiffness.probe_move_rad``, above
    every joint's deadband) and held ``REFERENCE_HOLD_S``.  Central differences of the
    settled wrench and the settled sensed angles give dW = K dTheta for three moves, each of
    which moves every joint a little (the joints are coupled through the workpiece), so
    K = dW dTheta^-1 with the full sensed dTheta.  The station is elastic, so a settled
    wrench depends only on the set-point, not on the path to it."""
    h = scenario.stiffness.probe_move_rad if probe_rad is None else float(probe_rad)
    config = noise_free(scenario.station)
    trial = trial or nominal_draw(config)
    trial = replace(trial, ft_drift_per_s=(0.0, 0.0, 0.0))
    poses = np.atleast_2d(np.asarray(poses, dtype=float))
    times, knots, windows = [], [], []
    t = 0.0  # the tare's offset cancels in the differences below
    for pose in poses:
        times.append(t), knots.append(pose)
        t += REFERENCE_SETTLE_S
        for j in range(3):
            for sign in (1.0, -1.0):
                moved = pose.copy()
                moved[j] += sign * h
                times.append(t), knots.append(moved)
                t += REFERENCE_HOLD_S
                windows.append((t - REFERENCE_AVERAGE_S, t))
    times.append(t), knots.append(poses[-1])
    times, knots = np.array(times), np.column_stack(knots)

    def add_commander(builder, station):
        source = builder.AddNamedSystem("reference_moves", TrajectorySource(
            PiecewisePolynomial.ZeroOrderHold(times, knots)))
        builder.Connect(source.get_output_port(),
                        station.diagram.GetInputPort("joint_position_command"))
        return source

    trace = run_station(config, add_commander, t + 1e-6, trial=trial)
    W, theta = trace["wrench_measured"], trace["joint_position_measured"]
    settled = []
    for start, end in windows:
        inside = (trace.time_s > start + 1e-9) & (trace.time_s <= end + 1e-9)
        settled.append((W[inside].mean(axis=0), theta[inside].mean(axis=0)))
    K = np.empty((len(poses), 3, 3))
    for p in range(len(poses)):
        dW = np.column_stack([settled[6 * p + 2 * j][0] - settled[6 * p + 2 * j + 1][0]
                              for j in range(3)])
        dtheta = np.column_stack([settled[6 * p + 2 * j][1] - settled[6 * p + 2 * j + 1][1]
                                  for j in range(3)])
        K[p] = dW @ np.linalg.inv(dtheta)
    return K
