"""The stiffness-based clamp on the spatial station (issue 22 item 5, first half): Algorithm 3
generalized to six joints and the six-axis wrench.  Docs: docs/spatial.md, "Clamping on the
spatial station".

The spatial station's wrench is [F_x, F_y, F_z, T_x, T_y, T_z] in the tool-contact frame.
The controller holds |F_x|, |F_y| and |T_x|, |T_y| under their thresholds while it raises
F_z to the target; T_z is free, so its row is dropped from the move: K's controlled rows (5 x 6) map a joint change
dtheta (rad) to the change of the controlled wrench dW = [F_x, F_y, F_z, T_x, T_y].

* **Estimation.**  Probes: each joint moved by +d then -d, in ``probes_per_joint`` rounds
  (the first of ``probe_move_rad``, the later ones sized by the first's estimate:
  ``probe_amplitudes``), each settled and read; K by least squares over the joint changes of all the probes
  (``kalman.least_squares_estimate``), its covariance and the residual variances R_r.
  After every later move, one update of the matrix Kalman filter
  (``kalman.matrix_kalman_update``: dW = K dtheta with the change of all six joints;
  R_r = s_r^2 + 2 sigma_r^2 of the sensor's resolution; the random walk ``process_noise_per_N``
  of each row's norm per newton of F_z change).  Both are the planar matrix filter's
  functions, sized by their arguments.
* **Which joint change** (``regressor``): ``"command"`` (the default) regresses dW on the
  controller's own command, ``"measured"`` on the joint sensors' change, as the thesis's
  Algorithm 3 does.  Seated on the panel, the arm's compliance lies in its servos, ahead of
  the link-side sensors, and the links hardly move in the panel's stiff (membrane)
  directions: measured, at (375, 0) mm, K's entries came out up to 50x the statics'
  (``SpatialStation.seated_compliance``) and the clamp took 38 iterations, with |F_x| up to
  9 N after the probes; commanded, K is within about 10% of the statics and it takes 10,
  with 0.5 N.  The command is what the moves are made of, so it is K's natural input; it
  is what the arm does on the velocity interface (below), and on the position interface only
  without its minimum move (``station.arm.min_joint_move_rad: 0``) or for moves larger than it.
* **The interface.**  By default (``spatial_clamp.interface: velocity``) each move is
  streamed as joint velocities at 100 Hz (``systems.velocity_stream``), Kinova's joint
  velocity interface, which the arm's 0.005 rad minimum move (thesis appendix B, measured
  for commanded position moves; the station models it on position commands only) does not
  touch; the moves are planned with the stream's smallest move (one period at the arm's
  velocity deadband, 0 by default).  On the position interface they pass through the
  minimum move, and with it on the clamp fails on the panel: the first probes (0.0004 rad)
  are held, and one joint's smallest move is ~24 N of shear.
* **The move.**  At each settled point: within the thresholds and F_z at the target, done;
  within, raise the running target by ``normal_force_increment_N`` (capped at the target
  plus ``final_margin_N``); then solve K dtheta = dW_wanted with
  dW_wanted = [-F_x, -F_y, target - F_z, -T_x, -T_y] (the increment and the correction in
  one move, all six joints synchronized) by damped least squares on the rows scaled by their
  thresholds: dtheta = K_s^T (K_s K_s^T + lambda^2 I)^-1 dW_s, lambda = ``damping`` of K_s's
  largest singular value; with five rows and six joints this is the minimum-norm solution
  (the sixth direction, which only turns T_z, is left alone).  The whole move is scaled
  down, if needed, so that no joint moves more than ``max_joint_step_rad``.
* **Safety.**  F_z over ``safety.normal_N``, |F_x| or |F_y| over ``safety.shear_N``,
  |T_x| or |T_y| over ``safety.torque_Nm`` at any command period after the start: failed
  (the step machine's safety stop).

On the step machine (``systems.step_machine.StepMachineController``, as the planar
controllers): its phases (``Phase``), failure codes (``Failure``; ``PROBES_DID_NOT_SPAN``
is the spatial clamp's own), step kinds (``StepKind``: ``PROBE``, and each move an
``INCREMENT`` where the wrench was within the thresholds, else a ``CORRECTION``), its gate
(wait for ``start_s``, then for each move to travel and settle), its safety stop (the
shared ``safety_violation`` on the six-axis wrench's ``bounded_channels``, the test the
run's ``SafetyStop`` applies) and its move (``_start_move``).  What it does not share, and
why: the ``record`` port and the separate ``StiffnessEstimator`` it feeds (a record is the
planar interaction log's row, [F_z, F_x, T_y] and three joints, and the estimator is sized
for a 3 x 3 K; the six-axis K is estimated inside this system, and the settled readings are
kept in its own log, ``settled_points``); and ``start_from`` (the clamp starts from the
station's seat).
"""

from __future__ import annotations

import numpy as np
from pydrake.common.containers import namedview
from pydrake.systems.framework import DiagramBuilder

from drake_clamp.learning.kalman import least_squares_estimate, matrix_kalman_update
from drake_clamp.learning.record import Failure, Phase, StepKind
from drake_clamp.scenario import SPATIAL_REGRESSORS, SafetyConfig, SpatialClampConfig
from drake_clamp.systems.step_machine import MACHINE_FIELDS, StepMachineController
from drake_clamp.systems.velocity_stream import add_joint_velocity_stream

JOINTS = 6
ROWS = (0, 1, 2, 3, 4, 5)  # the estimated channels: all of [F_x, F_y, F_z, T_x, T_y, T_z]
CONTROLLED = [0, 1, 2, 3, 4]  # the controlled ones (T_z is free)
M = len(ROWS)
FZ = 2  # F_z's row in the controlled wrench
MAX_LOG = 400

REGRESSORS = SPATIAL_REGRESSORS  # the scenario's spatial_clamp.regressor
_PROBE = int(StepKind.PROBE)
_MOVES = (int(StepKind.INCREMENT), int(StepKind.CORRECTION))


def spatial_moves(K: np.ndarray, dW: np.ndarray, scale: np.ndarray, damping: float,
                  max_joint_step_rad: float, min_move_rad: float = 0.0, tz_row=None,
                  tz_now: float = 0.0, tz_cap: float = np.inf) -> np.ndarray:
    """dtheta (6) for the wanted change dW (5) of the controlled wrench through K (5 x 6):
    damped least squares on the rows divided by ``scale`` (5, the thresholds), scaled down as
    a whole so that no joint moves more than ``max_joint_step_rad``.

    With ``min_move_rad`` > 0 (the arm's deadband: a joint moves only for a change of at
    least this much), the move is then chosen along K's null direction n (the last right
    singular vector; it turns only T_z, which is free): dtheta = d0 + alpha n (d0 the move
    that takes T_z back to zero, when ``tz_row`` is given), each joint's
    share under ``min_move_rad`` set to 0 (it would be held), the alpha (0, or where a
    joint's share crosses the deadband) whose move best makes the wanted dW, nearest 0 on a
    tie, every share within ``max_joint_step_rad`` and the predicted T_z (``tz_now`` +
    ``tz_row`` . dtheta, N m) within ``tz_cap`` when ``tz_row`` (K's T_z row) is given.  Without it a small correction is held
    whole, and one joint's smallest move (joint 1: about 24 N of F_y) is larger than the
    threshold.  With ``tz_row``, the null direction first takes T_z back to zero
    (T_z is free of the controller, but the F/T sensor saturates at its full scale, 5 N m
    on T_z, ATI's SI-145-5, and the shared safety stop ends a run at
    ``safety.torque_z_Nm``, 2.5 N m).

    The planned move is K_s's minimum-norm solution before alpha."""
    Ks = np.nan_to_num(np.asarray(K, dtype=float)) / scale[:, None]
    dWs = np.asarray(dW, dtype=float) / scale
    _, sigma, Vt = np.linalg.svd(Ks)
    lam2 = (damping * sigma[0]) ** 2 if sigma[0] > 0 else 1.0
    dtheta = Ks.T @ np.linalg.solve(Ks @ Ks.T + lam2 * np.eye(len(dWs)), dWs)
    n = Vt[-1]
    if tz_row is not None and abs(np.dot(tz_row, n)) > 0:
        # T_z is free, but the sensor saturates (5 N m) and the safety stop ends a run at
        # safety.torque_z_Nm (2.5 N m): the null direction takes it back
        # to zero (it changes the controlled rows by nothing, to first order).
        dtheta = dtheta + (-tz_now - np.dot(tz_row, dtheta)) / np.dot(tz_row, n) * n
    largest = np.max(np.abs(dtheta))
    if largest > max_joint_step_rad:
        dtheta *= max_joint_step_rad / largest
    if min_move_rad <= 0.0:
        return dtheta
    m = min_move_rad * (1.0 + 1e-9)
    candidates = [0.0]
    for d, ni in zip(dtheta, n):
        if abs(ni) > 1e-12:
            candidates += [(m - d) / ni, (-m - d) / ni]
    # holding still is a candidate too: a move the deadband spoils can be worse than none
    best, best_cost = np.zeros_like(dtheta), float(np.linalg.norm(dWs))
    for alpha in sorted(candidates, key=abs):
        move = dtheta + alpha * n
        if np.max(np.abs(move)) > max_joint_step_rad + 1e-12:
            continue
        move[np.abs(move) < min_move_rad] = 0.0
        if tz_row is not None and abs(tz_now + np.dot(tz_row, move)) > tz_cap:
            continue
        cost = np.linalg.norm(Ks @ move - dWs)
        if cost < best_cost - 1e-9:
            best, best_cost = move, cost
    return best


def probe_amplitudes(dW: np.ndarray, dtheta: np.ndarray, first_rad: float, scale: np.ndarray,
                     fraction: float, largest_rad: float) -> np.ndarray:
    """Each joint's probe (rad) for the rounds after the first: from the first round's probes
    (``dW`` n x 6, ``dtheta`` n x 6, each of ``first_rad``), least squares K0; the joint's
    largest response over the controlled channels, scaled by their thresholds ``scale`` (5),
    is s_j = max_r |K0[r, j]| first_rad / scale_r, and its probe is the one that makes it
    ``fraction`` of the thresholds: first_rad * fraction / s_j, within [first_rad,
    largest_rad].  If the first round does not span the joints, every probe stays
    ``first_rad``."""
    try:
        K0, _, _ = least_squares_estimate(dW, dtheta, np.zeros(dW.shape[1]))
    except ValueError:
        return np.full(JOINTS, first_rad)
    response = np.max(np.abs(K0[CONTROLLED]) * first_rad / scale[:, None], axis=0)
    with np.errstate(divide="ignore"):
        wanted = np.where(response > 0, first_rad * fraction / response, largest_rad)
    return np.clip(wanted, first_rad, largest_rad)


class SpatialStiffnessController(StepMachineController):
    """The spatial clamp of the module docstring.

    .. pydrake_system::

        name: SpatialStiffnessController
        input_ports:
        - joint_position_measured
        - wrench_measured
        output_ports:
        - joint_position_command

    ``joint_position_measured`` (6, rad); ``wrench_measured`` (6: [F_x, F_y, F_z, T_x, T_y,
    T_z], N and N m, tool-contact frame); ``joint_position_command`` (6, rad, from
    ``initial_position``).  ``config``: the scenario's ``spatial_clamp`` section;
    ``velocity_limit_rad_per_s``: each joint's speed (rad/s, the station's; None: moves take
    no time); ``min_move_rad``: the smallest joint move the arm's interface makes (the
    position interface's minimum move, or the velocity stream's ``smallest_move_rad``);
    ``safety``: the shared limits.

    Discrete state: ``machine`` (``State``: the step machine's ``phase``, ``decide_at``,
    ``failure``, ``kind``, then the counters), the command (6), K (36, row-major 6 x 6: all
    six wrench rows, T_z's estimated but not controlled), its covariance P (1296, row-major
    36 x 36), the residual variances R (6), the previous settled reading [W (6), theta (6)],
    the probe buffer (12 per probe: dW (6), dtheta (6)), each joint's probe amplitude (6)
    and the log of settled points (``MAX_LOG`` x [t, kind, W (6)], ``settled_points``)."""

    State = namedview("SpatialStiffnessState", MACHINE_FIELDS + (
        "probes", "increments", "corrections", "target", "updates", "have_previous", "logged"))

    def __init__(self, config: SpatialClampConfig, period_s: float, initial_position,
                 min_move_rad: float = 0.0, safety: SafetyConfig = SafetyConfig(),
                 velocity_limit_rad_per_s=None):
        if config.regressor not in REGRESSORS:
            raise ValueError(f"regressor must be one of {REGRESSORS} (got {config.regressor!r})")
        super().__init__(config, safety, period_s, initial_position, joints=JOINTS,
                         wrench_size=6, record=False)
        self._min_move = float(min_move_rad)
        self._c = config
        self._limits = (np.full(JOINTS, np.inf) if velocity_limit_rad_per_s is None
                        else np.asarray(velocity_limit_rad_per_s, dtype=float))
        self._scale = np.array([config.shear_threshold_N] * 2 + [config.shear_threshold_N]
                               + [config.torque_threshold_Nm] * 2)
        self._probes = 2 * JOINTS * config.probes_per_joint
        self._K = self.DeclareDiscreteState(M * JOINTS)
        self._P = self.DeclareDiscreteState((M * JOINTS) ** 2)
        self._R = self.DeclareDiscreteState(M)
        self._previous = self.DeclareDiscreteState(6 + JOINTS)
        self._buffer = self.DeclareDiscreteState(self._probes * (M + JOINTS))
        self._amplitudes = self.DeclareDiscreteState(np.full(JOINTS, config.probe_move_rad))
        self._log = self.DeclareDiscreteState(MAX_LOG * 8)

    # ---- reading ------------------------------------------------------------------------
    def stiffness(self, context) -> np.ndarray:
        """The estimate K (6 x 6; rows F_x, F_y, F_z in N/rad, T_x, T_y, T_z in N m/rad)."""
        return context.get_discrete_state(self._K).get_value().reshape(M, JOINTS).copy()

    def settled_points(self, context) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(t (n,), kind (n,): the ``StepKind`` of the move before it, ``PROBE`` or a move's
        ``INCREMENT`` or ``CORRECTION``, W (n, 6)) at every settled reading."""
        s = self.state(context)
        log = context.get_discrete_state(self._log).get_value().reshape(MAX_LOG, 8)[:int(s.logged)]
        return log[:, 0], log[:, 1].astype(int), log[:, 2:]

    def counters(self, context) -> dict:
        s = self.state(context)
        return {**self._counters(s),
                "iterations": int(s.increments + s.corrections), "increments": int(s.increments),
                "corrections": int(s.corrections), "probes": int(s.probes),
                "filter_updates": int(s.updates)}

    # ---- the step machine ---------------------------------------------------------------
    def _step(self, context, w, s, q_cmd, record, discrete_state) -> None:
        """One decision at a settled point (the base's gate has let ``w`` through)."""
        t = context.get_time()
        q = self._q_in.Eval(context) if self._c.regressor == "measured" else q_cmd.copy()
        self._read(t, w, q, s, discrete_state)
        if int(s.phase) == Phase.FAILED:
            return
        self._decide(t, w, s, q_cmd, discrete_state)

    def _read(self, t, w, q, s, discrete_state):
        """Logs the settled reading and learns from the change since the previous one."""
        log = discrete_state.get_mutable_value(self._log).reshape(MAX_LOG, 8)
        if int(s.logged) < MAX_LOG and int(s.kind) != StepKind.INITIAL:
            log[int(s.logged)] = np.r_[t, s.kind, w]
            s.logged += 1
        previous = discrete_state.get_mutable_value(self._previous)
        dW = (w - previous[:6])[list(ROWS)]
        dtheta = q - previous[6:]
        had = bool(s.have_previous)
        previous[:6], previous[6:] = w, q
        s.have_previous = 1.0
        if not had:
            return
        k = discrete_state.get_mutable_value(self._K)
        P = discrete_state.get_mutable_value(self._P).reshape(M * JOINTS, M * JOINTS)
        R = discrete_state.get_mutable_value(self._R)
        if int(s.kind) == _PROBE:  # a probe's reading: buffered until the last one
            buffer = discrete_state.get_mutable_value(self._buffer).reshape(self._probes, M + JOINTS)
            buffer[int(s.probes) - 1] = np.r_[dW, dtheta]
            if int(s.probes) == self._probes:
                try:
                    K0, P0, R0 = least_squares_estimate(buffer[:, :M], buffer[:, M:], np.zeros(M))
                except ValueError:
                    self._fail(s, Failure.PROBES_DID_NOT_SPAN)
                    return
                k[:], P[:], R[:] = K0.ravel(), P0, R0
        elif int(s.kind) in _MOVES and np.max(np.abs(dtheta)) >= self._c.min_measured_move_rad:
            rows = np.linalg.norm(k.reshape(M, JOINTS), axis=1)
            std = np.asarray(self._c.process_noise_per_N) * rows * abs(dW[FZ])
            noise = 2.0 * np.asarray(self._c.sensor_noise_std, dtype=float) ** 2
            k[:], P[:] = matrix_kalman_update(k, P, dW, dtheta, R + noise, np.repeat(std**2, JOINTS))
            s.updates += 1

    def _decide(self, t, w, s, q_cmd, discrete_state):
        c = self._c
        if s.probes < self._probes:
            p, per_round = int(s.probes), 2 * JOINTS
            amplitudes = discrete_state.get_mutable_value(self._amplitudes)
            if p == per_round:  # the later rounds sized by the first round's estimate
                buffer = discrete_state.get_value(self._buffer).reshape(self._probes, M + JOINTS)
                amplitudes[:] = probe_amplitudes(buffer[:per_round, :M], buffer[:per_round, M:],
                                                 c.probe_move_rad, self._scale,
                                                 c.probe_response_fraction, c.probe_max_rad)
            dq = np.zeros(JOINTS)
            joint = (p % per_round) // 2
            dq[joint] = amplitudes[joint] if p % 2 == 0 else -amplitudes[joint]
            s.probes += 1
            kind = StepKind.PROBE
        else:
            within = max(abs(w[0]), abs(w[1])) < c.shear_threshold_N and \
                max(abs(w[3]), abs(w[4])) < c.torque_threshold_Nm
            if within and w[2] >= c.target_normal_force_N:
                s.phase = Phase.DONE
                return
            if s.increments + s.corrections >= c.max_steps:
                self._fail(s, Failure.NO_CONVERGENCE)
                return
            if within:
                s.target = min(max(s.target, w[2]) + c.normal_force_increment_N,
                               c.target_normal_force_N + c.final_margin_N)
                s.increments += 1
                kind = StepKind.INCREMENT
            else:
                s.corrections += 1
                kind = StepKind.CORRECTION
            W = w[CONTROLLED]
            wanted = -W
            wanted[FZ] = s.target - W[FZ]
            K = self.stiffness_from(discrete_state)
            dq = spatial_moves(K[CONTROLLED], wanted, self._scale, c.damping,
                               c.max_joint_step_rad, self._min_move, K[5], w[5],
                               c.torque_z_cap_Nm)
            if not np.any(dq):
                dq = np.zeros(JOINTS)
        self._start_move(s, q_cmd, t, dq, self._limits, kind)

    def stiffness_from(self, discrete_state) -> np.ndarray:
        return discrete_state.get_value(self._K).reshape(M, JOINTS)


def add_spatial_stiffness_controller(builder: DiagramBuilder, station,
                                     config: SpatialClampConfig,
                                     connect_command: bool = True,
                                     safety: SafetyConfig = SafetyConfig()
                                     ) -> SpatialStiffnessController:
    """Adds the controller named ``controller`` to ``builder`` and wires it to ``station`` (a
    ``SpatialStation``, already in the builder); it starts from the station's seat, moves at
    the station's joint speed limits and decides once per command period.

    The station decides the interface (``run_spatial_clamp`` builds it with
    ``config.interface``, by default ``"velocity"``, and ``drake-clamp drill`` the same).  On
    a station built with ``interface="velocity"`` its moves go through a
    ``JointVelocityStream`` (named ``velocity_stream``) to the station's
    ``joint_velocity_command``, and it plans them with the stream's smallest move (one period
    at the arm's velocity deadband; 0 without one).  On the position interface they go to
    ``joint_position_command``, through the arm's minimum move
    (``station.arm.min_joint_move_rad``), which it plans with.  ``config``: the scenario's
    ``spatial_clamp`` section; ``connect_command=False`` leaves its
    ``joint_position_command`` for the caller (a system in between; on the velocity
    interface the caller adds the stream, ``velocity_stream.add_joint_velocity_stream``);
    ``safety``: the shared limits (the scenario's ``safety`` section)."""
    from drake_clamp.station.spatial_station import per_joint
    arm = station.config.arm
    diagram = station.diagram
    velocity = diagram.HasInputPort("joint_velocity_command")
    stream = add_joint_velocity_stream(builder, station) if velocity and connect_command else None
    min_move = (arm.velocity_deadband_rad_per_s * arm.command_period_s if velocity
                else float(np.max(arm.min_joint_move_rad)))
    controller = builder.AddNamedSystem("controller", SpatialStiffnessController(
        config, arm.command_period_s, station.initial_joint_angles, min_move, safety,
        velocity_limit_rad_per_s=per_joint(arm.joint_velocity_limit_rad_per_s)))
    if stream is not None:
        builder.Connect(controller.GetOutputPort("joint_position_command"),
                        stream.GetInputPort("joint_position_command"))
    elif connect_command:
        builder.Connect(controller.GetOutputPort("joint_position_command"),
                        diagram.GetInputPort("joint_position_command"))
    for name in ("joint_position_measured", "wrench_measured"):
        builder.Connect(diagram.GetOutputPort(name), controller.GetInputPort(name))
    return controller
