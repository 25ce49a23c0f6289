"""The admittance controller generalized to six joints and the six-axis wrench (issue 22
item 5; docs/spatial.md, "Clamp, then drill"): it holds the whole wrench
W = [F_x, F_y, F_z, T_x, T_y, T_z] (N, N m, tool frame T) at a reference while something
else loads the tool.

The law: each command period, once engaged,

    theta_offset += gain * K^-1 (W_ref - W),

K (6 x 6, N/rad and N m/rad) the stiffness from the joint commands to W that the clamp has
just learned (``systems.spatial_stiffness``, regressed on its own commands): K^-1 turns the
wrench error into the command change that removes it.  With K right, one period removes
the fraction ``gain`` of the error on every channel (time constant period / gain:
10 ms / 0.1 = 0.1 s); the arm's latency (one period) and servo lag bound the gain.  The
statics' K (``SpatialStation.seated_compliance``: C^-1 J) gives the same figures.  Two
other maps fail on the panel: K regressed on the link-side joint angles (the thesis's
Algorithm 3; its entries come out up to 50x too large) turned an F_z error of 9 N into 27 N
of F_y, and the arm's compliance alone (K_theta^-1 J^T) leaves the panel's soft rotations a
time constant of ~5 s.  The planar admittance baseline (``systems.admittance``) moves the
tool along its own axis by a Cartesian gain; this is its six-axis form.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

JOINTS = 6


class SpatialAdmittance(LeafSystem):
    """The six-axis admittance of the module docstring.

    .. pydrake_system::

        name: SpatialAdmittance
        input_ports:
        - base_command
        - wrench_measured
        output_ports:
        - joint_position_command

    Inputs ``base_command`` (6, rad: the command it adds to, e.g. the finished clamp's)
    and ``wrench_measured`` (6: W, N and N m, T); output ``joint_position_command`` (6, rad)
    = base + offset.  Discrete state: the offset (6, rad), updated once per ``period_s``
    while engaged.  Parameters, set by ``engage``: engaged (0/1), the map A = K^-1
    (6 x 6, rad per N and per N m) and W_ref (6).

    ``gain_per_period``: the fraction of the error the arm alone would remove per period
    (0 < gain <= 1; module docstring)."""

    def __init__(self, period_s: float, gain_per_period: float):
        super().__init__()
        if not 0.0 < gain_per_period <= 1.0:
            raise ValueError(f"gain_per_period must be in (0, 1] (got {gain_per_period})")
        self._gain = float(gain_per_period)
        self._base = self.DeclareVectorInputPort("base_command", JOINTS)
        self._w = self.DeclareVectorInputPort("wrench_measured", 6)
        self._engaged = self.DeclareNumericParameter(BasicVector([0.0]))
        self._map = self.DeclareNumericParameter(BasicVector(np.zeros(JOINTS * 6)))
        self._reference = self.DeclareNumericParameter(BasicVector(np.zeros(6)))
        self._offset = self.DeclareDiscreteState(JOINTS)
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._update)
        self.DeclareVectorOutputPort("joint_position_command", JOINTS, self._calc,
                                     {self.all_state_ticket(), self._base.ticket()})

    def engage(self, context, stiffness, reference, channels=None) -> None:
        """From now on, hold ``reference`` (6: W_ref) through ``stiffness`` (K, 6 x 6: dW per
        joint command change, rows [F_x, F_y, F_z, T_x, T_y, T_z], as the clamp estimates it).
        ``channels``: the wrench channels it holds (indices; None: all six, through K^-1);
        with fewer, the move is the minimum-norm one for those rows of K (their
        pseudo-inverse, as the clamp's own move), and the others' errors are left alone.
        Raises ValueError if K (or its rows) is singular."""
        K = np.asarray(stiffness, dtype=float)
        rows = list(range(6)) if channels is None else sorted(set(channels))
        A = np.zeros((JOINTS, 6))
        try:
            K_c = K[rows]
            A[:, rows] = np.linalg.inv(K) if len(rows) == 6 else \
                K_c.T @ np.linalg.inv(K_c @ K_c.T)
        except np.linalg.LinAlgError:
            raise ValueError("the stiffness is singular: the admittance cannot invert it") from None
        context.get_mutable_numeric_parameter(self._map).SetFromVector(A.reshape(-1))
        context.get_mutable_numeric_parameter(self._reference).SetFromVector(
            np.asarray(reference, dtype=float))
        context.get_mutable_numeric_parameter(self._engaged).SetAtIndex(0, 1.0)

    def disengage(self, context) -> None:
        """From now on, hold the offset so far (no more updates)."""
        context.get_mutable_numeric_parameter(self._engaged).SetAtIndex(0, 0.0)

    def engaged(self, context) -> bool:
        return context.get_numeric_parameter(self._engaged).GetAtIndex(0) > 0.5

    def offset(self, context) -> np.ndarray:
        """The offset added to the base command so far (6, rad)."""
        return context.get_discrete_state(self._offset).get_value().copy()

    def _update(self, context, state):
        if not self.engaged(context):
            return
        A = context.get_numeric_parameter(self._map).get_value().reshape(JOINTS, 6)
        error = context.get_numeric_parameter(self._reference).get_value() - self._w.Eval(context)
        state.get_mutable_vector(self._offset).SetFromVector(
            self.offset(context) + self._gain * A @ error)

    def _calc(self, context, output):
        output.SetFromVector(self._base.Eval(context) + self.offset(context))
