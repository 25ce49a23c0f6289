"""An admittance-control baseline on the station's velocity interface (issue 9).

What a practitioner would run for this task (ros2_control's admittance_controller, FZI's
cartesian_controllers): per tool axis k in (z, x, theta_y) a mass-damper(-spring)

    M_k dv_k/dt + D_k v_k + K_k x_k = -e_k,   e = [F_z - F_d(t), F_x, T_y]

in the tool-contact frame, whose twist v = [v_z, v_x, omega_y] becomes joint velocities
through J(theta_measured)^-1.  Signs, as the heuristic's corrections (Algorithms 1/2): F_z
below the reference moves the tool forward along +z (which raises F_z, as the heuristic's
forward increment +dz); F_x > 0 moves it along -x (dx = -sign(F_x) mu); T_y > 0 rotates
it by -theta_y (dtheta_y = -sign(T_y) eps).

Tuning rule (``admittance_gains``), once, not per case.  On the velocity interface the
servo integrates the commanded twist, dP/dt = v, and the contact answers quasi-statically,
W = W_0 + K_c P, so while F_d is constant each axis sees de_k/dt = k_k v_k, with k_k the
diagonal of the tool-frame contact stiffness K_c (robot and beam in series, measured by
``drake_clamp.experiments.contact_stiffness``).  With K_k = 0 the admittance
M_k dv_k/dt + D_k v_k = -e_k and v_k = (de_k/dt) / k_k give

    (M_k / k_k) d^2e_k/dt^2 + (D_k / k_k) de_k/dt + e_k = 0,

so M_k = k_k / omega^2 and D_k = 2 k_k / omega make every axis d^2e/dt^2 + 2 omega de/dt
+ omega^2 e = 0: critically damped, a double pole at -omega.  Its open loop
omega^2 / (s (s + 2 omega)) crosses over at 0.49 omega with 76 degrees of phase margin;
the loop's lag (one command period of latency, the motor's 0.04 s velocity lag, one F/T
sample and one controller period, about 0.07 s) takes little of it at omega = 4 rad/s
(``AdmittanceConfig.bandwidth_rad_per_s``): 69 degrees and an 18.6 dB gain margin.  The
loop has one integrator (the robot), so a ramp reference of rate r is tracked with a lag
e = -2 r / omega.

What the per-axis rule leaves out: the beam couples z and theta_y strongly (pushing along
z raises T_y, and relaxing T_y lowers F_z), so the three axes are not independent loops.
With the gains on the diagonal of K_c the coupled loop's modes are those of
K_c diag(1 / k_k), whose eigenvalues on the thesis's beam are about 1.9, 1.0 (x) and 0.13:
a faster, still well-damped mode, and a slow one (F_z tracking with T_y held near zero sees the
stiffness of the beam free to rotate, about a quarter of k_z), which sets how fast F_z
reaches a held target.

Discretization: backward Euler in v and x over each period h, with e held over the period,
(M + h D + h^2 K) v+ = M v - h (e + K x), x+ = x + h v+: stable for any period.

Joint velocity limits: the total joint velocity (admittance plus any feed-forward) is
scaled by one common factor so that every |qdot_i| <= limit_i, which keeps the direction of
the motion; anti-windup: the state stores the twist actually commanded (the admittance
twist times that factor), so it does not grow while saturated.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.common.containers import namedview
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import Adder, Gain

from drake_clamp.learning.profile import SigmoidForceProfile
from drake_clamp.scenario import AdmittanceConfig
from drake_clamp.station.arm import ArmKinematics

AXES = ("z", "x", "theta_y")


@dataclass(frozen=True)
class AdmittanceGains:
    """Per tool axis (z, x, theta_y): ``mass`` M (kg, kg, kg m^2), ``damping`` D (N s/m,
    N s/m, N m s/rad), ``spring`` K (N/m, N/m, N m/rad); ``stiffness`` the contact stiffness
    k they were tuned on (N/m, N/m, N m/rad) and ``bandwidth_rad_per_s`` omega."""

    mass: tuple[float, float, float]
    damping: tuple[float, float, float]
    spring: tuple[float, float, float]
    stiffness: tuple[float, float, float]
    bandwidth_rad_per_s: float


def admittance_gains(config: AdmittanceConfig, contact_stiffness_tool) -> AdmittanceGains:
    """The tuning rule: critically damped at ``config.bandwidth_rad_per_s`` = omega per axis,
    M_k = k_k / omega^2, D_k = 2 k_k / omega, K_k = ``config.spring_stiffness`` (0 by default).

    ``contact_stiffness_tool``: the 3x3 tool-frame stiffness dW/dP (of which the diagonal is
    used) or its 3 diagonal elements k = [k_z N/m, k_x N/m, k_theta N m/rad].  Raises
    ValueError unless every k_k is finite and > 0 (a non-positive diagonal would push the
    wrong way)."""
    k = np.asarray(contact_stiffness_tool, dtype=float)
    if k.shape == (3, 3):
        k = np.diag(k).copy()
    if k.shape != (3,) or not np.all(np.isfinite(k)) or np.any(k <= 0):
        raise ValueError(f"contact stiffness must be 3 finite positive diagonal values "
                         f"(z, x, theta_y) or a 3x3 matrix with them (got {k.tolist()})")
    omega = float(config.bandwidth_rad_per_s)
    return AdmittanceGains(tuple(float(v) for v in k / omega**2),
                           tuple(float(v) for v in 2.0 * k / omega),
                           tuple(float(v) for v in config.spring_stiffness),
                           tuple(float(v) for v in k), omega)


def saturation_scale(joint_velocity, limits) -> float:
    """The one factor s in (0, 1] that brings every |s qdot_i| within ``limits[i]``."""
    qdot = np.abs(np.asarray(joint_velocity, dtype=float))
    limits = np.asarray(limits, dtype=float)
    over = qdot > limits
    return float(np.min(limits[over] / qdot[over])) if np.any(over) else 1.0


class ForceReferenceSource(LeafSystem):
    """Output ``wrench_reference`` = [F_d(t - start_s), 0, 0] (N, N, N m): the profile's
    normal force from ``start_s`` (0 before), zero shear and torque.  No inputs, no state.

    .. pydrake_system::

        name: ForceReferenceSource
        output_ports:
        - wrench_reference
    """

    def __init__(self, profile: SigmoidForceProfile, start_s: float):
        super().__init__()
        self._profile = profile
        self._start = float(start_s)
        self.DeclareVectorOutputPort("wrench_reference", 3, self._calc)

    def force(self, t: float) -> float:
        """F_d at simulated time ``t`` (s), N."""
        return float(self._profile.force(t - self._start)) if t >= self._start else 0.0

    def _calc(self, context, output):
        output.SetFromVector([self.force(context.get_time()), 0.0, 0.0])


class AdmittanceController(LeafSystem):
    """The admittance law of the module docstring, discrete at ``period_s``.

    Inputs: ``wrench_error`` (3) = [F_z - F_d, F_x, T_y] in the tool-contact frame (N, N,
    N m); ``joint_position_measured`` (3, rad), for J(theta)^-1 (``kinematics.jacobian``);
    with ``feedforward=True`` also ``joint_velocity_feedforward`` (3, rad/s), added to the
    admittance's joint velocities before the saturation (a learned map's joint velocities
    plus the admittance's correction).  Output: ``joint_velocity_command`` (3, rad/s), from
    state (no direct feedthrough): before ``config.start_s`` the admittance is idle and the
    command is the feed-forward alone (scaled into the limits; zero without one), so a
    connection move on the feed-forward (the arm going to the pose a map or the nominal
    seat gives, ``pose_map_source``) happens before the admittance starts.

    ``gains``: an ``AdmittanceGains`` (``admittance_gains``); ``velocity_limit_rad_per_s``:
    the joint speed limits (3, rad/s) that the command is scaled into.

    Discrete state, initialized at construction: ``state`` (``State``: the commanded twist
    ``v_z`` (m/s), ``v_x`` (m/s), ``omega_y`` (rad/s); its integral ``z``, ``x`` (m),
    ``theta_y`` (rad), the springs' stretch; ``scale``, the last saturation factor, 1 =
    unsaturated), all zero but ``scale``; and the command (3, rad/s), zero.

    .. pydrake_system::

        name: AdmittanceController
        input_ports:
        - wrench_error
        - joint_position_measured
        - joint_velocity_feedforward (when declared)
        output_ports:
        - joint_velocity_command
    """

    State = namedview("AdmittanceState", ("v_z", "v_x", "omega_y", "z", "x", "theta_y", "scale"))

    def __init__(self, kinematics: ArmKinematics, config: AdmittanceConfig,
                 gains: AdmittanceGains, velocity_limit_rad_per_s, period_s: float,
                 feedforward: bool = False):
        super().__init__()
        self._kinematics = kinematics
        self._start = float(config.start_s)
        self._h = float(period_s)
        self._M = np.asarray(gains.mass, dtype=float)
        self._D = np.asarray(gains.damping, dtype=float)
        self._K = np.asarray(gains.spring, dtype=float)
        if np.any(self._M + self._h * self._D + self._h**2 * self._K <= 0):
            raise ValueError("every axis needs M + h D + h^2 K > 0")
        self._limits = np.asarray(velocity_limit_rad_per_s, dtype=float)
        self._error = self.DeclareVectorInputPort("wrench_error", 3)
        self._q = self.DeclareVectorInputPort("joint_position_measured", 3)
        self._feedforward = self.DeclareVectorInputPort("joint_velocity_feedforward", 3) \
            if feedforward else None
        initial = self.State.Zero()
        initial.scale = 1.0
        self._state = self.DeclareDiscreteState(np.asarray(initial[:], dtype=float))
        self._command = self.DeclareDiscreteState(np.zeros(3))
        self.DeclarePeriodicDiscreteUpdateEvent(self._h, 0.0, self._update)
        self.DeclareStateOutputPort("joint_velocity_command", self._command)

    def state(self, context):
        """The admittance state (a copy, as ``State``: read ``.v_z``, ``.scale``, ...)."""
        return self.State(context.get_discrete_state(self._state).get_value().copy())

    def twist(self, context) -> np.ndarray:
        """The last commanded tool twist [v_z, v_x, omega_y] (m/s, m/s, rad/s)."""
        s = self.state(context)
        return np.array([s.v_z, s.v_x, s.omega_y])

    def _update(self, context, discrete_state):
        if context.get_time() < self._start - 1e-9:
            if self._feedforward is not None:
                qdot = self._feedforward.Eval(context)
                discrete_state.set_value(self._command,
                                         saturation_scale(qdot, self._limits) * qdot)
            return
        s = self.State(discrete_state.get_mutable_value(self._state))
        h, M, D, K = self._h, self._M, self._D, self._K
        v = np.array([s.v_z, s.v_x, s.omega_y])
        x = np.array([s.z, s.x, s.theta_y])
        e = self._error.Eval(context)
        v_new = (M * v - h * (e + K * x)) / (M + h * D + h * h * K)
        qdot = np.linalg.solve(self._kinematics.jacobian(self._q.Eval(context)), v_new)
        if self._feedforward is not None:
            qdot = qdot + self._feedforward.Eval(context)
        scale = saturation_scale(qdot, self._limits)
        v_new *= scale
        x_new = x + h * v_new
        s.v_z, s.v_x, s.omega_y = v_new
        s.z, s.x, s.theta_y = x_new
        s.scale = scale
        discrete_state.set_value(self._command, scale * qdot)


@dataclass(frozen=True)
class AdmittanceHandles:
    """What ``add_admittance`` added: the controller and its force reference F_d."""

    controller: AdmittanceController
    reference: ForceReferenceSource


def add_admittance(builder: DiagramBuilder, station, config: AdmittanceConfig,
                   gains: AdmittanceGains, profile: SigmoidForceProfile,
                   feedforward: bool = False) -> AdmittanceHandles:
    """Adds the reference, the error and the controller to ``builder`` and wires them to
    ``station`` (a ``ClampStation`` built with ``interface="velocity"`` and already in the
    builder): ``force_reference`` -> ``reference_negation`` (Gain -1) and the station's
    ``wrench_measured`` -> ``wrench_error`` (Adder) -> ``admittance`` ->
    ``joint_velocity_command``; the station's ``joint_position_measured`` -> the
    controller; ``profile`` is F_d, from ``config.start_s``.  With ``feedforward``, the
    controller's ``joint_velocity_feedforward`` input is left for the caller to connect.
    Returns the controller and the reference (``AdmittanceHandles``)."""
    if station.interface != "velocity":
        raise ValueError("the admittance controller drives the velocity interface "
                         f"(the station was built with interface={station.interface!r})")
    arm = station.config.arm
    diagram = station.diagram
    reference = builder.AddNamedSystem("force_reference", ForceReferenceSource(
        profile, config.start_s))
    negation = builder.AddNamedSystem("reference_negation", Gain(-1.0, 3))
    error = builder.AddNamedSystem("wrench_error", Adder(2, 3))
    controller = builder.AddNamedSystem("admittance", AdmittanceController(
        station.kinematics, config, gains, arm.joint_velocity_limit_rad_per_s,
        arm.command_period_s, feedforward=feedforward))
    builder.Connect(reference.get_output_port(), negation.get_input_port())
    builder.Connect(diagram.GetOutputPort("wrench_measured"), error.get_input_port(0))
    builder.Connect(negation.get_output_port(), error.get_input_port(1))
    builder.Connect(error.get_output_port(), controller.GetInputPort("wrench_error"))
    builder.Connect(diagram.GetOutputPort("joint_position_measured"),
                    controller.GetInputPort("joint_position_measured"))
    builder.Connect(controller.GetOutputPort("joint_velocity_command"),
                    diagram.GetInputPort("joint_velocity_command"))
    return AdmittanceHandles(controller, reference)
