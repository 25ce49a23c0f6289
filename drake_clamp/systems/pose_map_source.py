"""Joint trajectories from a force profile through a learned pose map (thesis 3.1.3).

The map's joint velocity trajectory dTheta/dF * dF_d/dt (Fig. 3.6) is the feed-forward of a
replay on the station's velocity interface, as the thesis's replays commanded joint
velocities; a slow correction on the joint sensor makes the sensed angles end where the map
says (see ``ReplayConfig``), and an optional connection move first takes the arm from the
pose where it was seated to the map's own start pose (``start_pose: map``).
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import LeafSystem

from drake_clamp.learning.profile import SigmoidForceProfile


class PoseMapTrajectorySource(LeafSystem):
    """A replay of ``pose_map`` along ``profile``, tracked on the joint sensor.

    Input ``joint_position_measured`` (rad).  Outputs ``joint_velocity_command`` (rad/s),
    ``joint_position_reference`` (rad: what the sensed angles should be) and
    ``force_desired`` (N).  ``pose_map`` is any object with ``theta(F)`` and
    ``dtheta_dforce(F)`` (e.g. ``LoessPoseMap``); the joints are as many as its ``theta``
    gives (3 on the planar station, 6 on the spatial one).

    Timeline: at ``start_s`` the source latches the sensed angles theta_start (its only
    state).  Over [start_s, start_s + connection_s] it moves by delta on a cosine velocity
    profile: delta = Theta(F_0) - theta_start with ``connect_to_map`` (the map's own start
    pose), 0 without.  The force profile then runs from t_1 = start_s + connection_s:
    Theta_ref(t) = theta_start + delta c(t) + Theta(F_d(t - t_1)) - Theta(F_0), and
    v = d Theta_ref/dt + s dF_d/dt + ``tracking_gain_per_s`` (Theta_ref - theta_sensed).
    Before ``start_s`` it commands nothing.  s = ``setpoint_lead_rad_per_N`` (rad/N per
    joint, default 0): how far the servos' set-point must lead the sensed angles per newton
    of F_z, the joints' own deflection under the load (a link-side sensor reads the angles
    after it, so a map of sensed angles commanded as set-points falls short by it); the
    caller works it out from its nominal model (``experiments.panel_map.setpoint_lead``).

    .. pydrake_system::

        name: PoseMapTrajectorySource
        input_ports:
        - joint_position_measured
        output_ports:
        - joint_velocity_command
        - joint_position_reference
        - force_desired
    """

    def __init__(self, pose_map, profile: SigmoidForceProfile, start_s: float,
                 connection_s: float = 0.0, connect_to_map: bool = False,
                 tracking_gain_per_s: float = 0.0, period_s: float = 0.01,
                 setpoint_lead_rad_per_N=None):
        super().__init__()
        self._map = pose_map
        self._profile = profile
        self._start = float(start_s)
        self._connection = float(connection_s)
        self._connect = bool(connect_to_map)
        self._gain = float(tracking_gain_per_s)
        self._theta_0 = np.asarray(pose_map.theta(profile.force(0.0)), dtype=float)
        n = self._joints = self._theta_0.size
        self._lead = (np.zeros(n) if setpoint_lead_rad_per_N is None
                      else np.asarray(setpoint_lead_rad_per_N, dtype=float).reshape(n))
        self._measured = self.DeclareVectorInputPort("joint_position_measured", n)
        # [latched (0/1), theta_start (n)]
        self._latched = self.DeclareDiscreteState(n + 1)
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._latch)
        self.DeclareVectorOutputPort("joint_velocity_command", n, self._calc_velocity)
        self.DeclareVectorOutputPort("joint_position_reference", n, self._calc_reference)
        self.DeclareVectorOutputPort("force_desired", 1, self._calc_force)

    @property
    def profile_start_s(self) -> float:
        return self._start + self._connection

    def _latch(self, context, discrete_state):
        state = context.get_discrete_state(self._latched).get_value()
        if state[0] == 0 and context.get_time() >= self._start - 1e-9:
            discrete_state.set_value(self._latched,
                                     np.concatenate([[1.0], self._measured.Eval(context)]))

    def _reference(self, context) -> tuple[np.ndarray, np.ndarray] | None:
        """(Theta_ref, dTheta_ref/dt) at the context's time, or None before the start."""
        state = context.get_discrete_state(self._latched).get_value()
        if state[0] == 0:
            return None
        theta_start = state[1:]
        t = context.get_time()
        delta = self._theta_0 - theta_start if self._connect else np.zeros(self._joints)
        if self._connection > 0:
            u = np.clip((t - self._start) / self._connection, 0.0, 1.0)
            c = (1 - np.cos(np.pi * u)) / 2
            dc = (np.pi / (2 * self._connection)) * np.sin(np.pi * u)
        else:
            c, dc = 1.0, 0.0
        local = t - self.profile_start_s
        force = self._profile.force(local)
        theta = theta_start + delta * c + self._map.theta(force) - self._theta_0
        rate = delta * dc + self._map.dtheta_dforce(force) * self._profile.rate(local)
        return theta, rate

    def _setpoint_lead_rate(self, context) -> np.ndarray:
        """s dF_d/dt (rad/s): the set-point's lead over the sensed angles, as a rate."""
        return self._lead * self._profile.rate(context.get_time() - self.profile_start_s)

    def _calc_velocity(self, context, output):
        reference = self._reference(context)
        if reference is None:
            output.SetFromVector(np.zeros(self._joints))
            return
        theta, rate = reference
        output.SetFromVector(rate + self._setpoint_lead_rate(context)
                             + self._gain * (theta - self._measured.Eval(context)))

    def _calc_reference(self, context, output):
        reference = self._reference(context)
        output.SetFromVector(self._measured.Eval(context) if reference is None else reference[0])

    def _calc_force(self, context, output):
        t = context.get_time() - self.profile_start_s
        output.SetFromVector(np.atleast_1d(self._profile.force(t)))


class GpPoseMapTrajectorySource(PoseMapTrajectorySource):
    """The same trajectories through a GP pose map at one location (``PoseMapAtLocation``),
    with the map's predicted standard deviation at the current force on the extra output
    ``predicted_std`` (rad, per joint).

    Guard: construction refuses (ValueError) a map whose predicted std anywhere on the
    profile exceeds ``max_std_rad``; the thesis's epsilon = 0.01 rad is the variation that
    breaks normality (section 5.2).

    .. pydrake_system::

        name: GpPoseMapTrajectorySource
        input_ports:
        - joint_position_measured
        output_ports:
        - joint_velocity_command
        - joint_position_reference
        - force_desired
        - predicted_std
    """

    def __init__(self, pose_map, profile: SigmoidForceProfile, start_s: float,
                 max_std_rad: float = np.inf, **replay):
        worst = float(np.max(pose_map.std_grid_rad))
        if worst > max_std_rad:
            raise ValueError(f"the pose map's predicted std reaches {worst:.4f} rad at "
                             f"X_w = {1e3 * pose_map.location_m:.1f} mm, above the bound "
                             f"{max_std_rad} rad: measure closer to this location first")
        super().__init__(pose_map, profile, start_s, **replay)
        self.DeclareVectorOutputPort("predicted_std", self._joints, self._calc_std)

    def _calc_std(self, context, output):
        output.SetFromVector(self._map.std(self._profile.force(context.get_time()
                                                               - self.profile_start_s)))


def add_pose_map_source(builder, station, pose_map, profile: SigmoidForceProfile,
                        start_s: float, connection_s: float, connect_to_map: bool,
                        tracking_gain_per_s: float, source_class=PoseMapTrajectorySource,
                        name: str = "pose_map_source", drive_station: bool = True,
                        setpoint_lead_rad_per_N=None):
    """Adds a ``source_class`` (``PoseMapTrajectorySource`` or ``GpPoseMapTrajectorySource``)
    of ``pose_map`` along ``profile`` named ``name`` to ``builder``, decides at ``station``'s
    command period and reads the station's ``joint_position_measured`` (rad).  With
    ``drive_station`` its ``joint_velocity_command`` (rad/s) drives the station's (a
    ``ClampStation`` on the velocity interface, already in the builder); without, the
    caller connects it (e.g. as an admittance controller's feed-forward).  Returns the
    source."""
    source = builder.AddNamedSystem(name, source_class(
        pose_map, profile, start_s, connection_s=connection_s, connect_to_map=connect_to_map,
        tracking_gain_per_s=tracking_gain_per_s, period_s=station.config.arm.command_period_s,
        setpoint_lead_rad_per_N=setpoint_lead_rad_per_N))
    if drive_station:
        builder.Connect(source.GetOutputPort("joint_velocity_command"),
                        station.diagram.GetInputPort("joint_velocity_command"))
    builder.Connect(station.diagram.GetOutputPort("joint_position_measured"),
                    source.GetInputPort("joint_position_measured"))
    return source


class JointCommandIntegrator(LeafSystem):
    """A velocity command as a position command: q_cmd += ``period_s`` v each period, from
    ``initial_position`` (rad), so that a velocity source (``PoseMapTrajectorySource``)
    can drive what a position command drives (the drill's admittance and its
    ``JointVelocityStream``).

    .. pydrake_system::

        name: JointCommandIntegrator
        input_ports:
        - joint_velocity_command
        output_ports:
        - joint_position_command

    Input ``joint_velocity_command`` (rad/s); output ``joint_position_command`` (rad), its
    discrete state: the sum of the velocities sampled so far times the period."""

    def __init__(self, initial_position, period_s: float):
        super().__init__()
        q0 = np.asarray(initial_position, dtype=float)
        self._h = float(period_s)
        self._velocity = self.DeclareVectorInputPort("joint_velocity_command", q0.size)
        self._position = self.DeclareDiscreteState(q0)
        self.DeclarePeriodicDiscreteUpdateEvent(self._h, 0.0, self._update)
        self.DeclareStateOutputPort("joint_position_command", self._position)

    def _update(self, context, discrete_state):
        q = context.get_discrete_state(self._position).get_value()
        discrete_state.set_value(self._position, q + self._h * self._velocity.Eval(context))
