"""The admittance controller generalized to six joints and the six-axis wrench (issue 22
item 5; docs/spatial.md, "Clamp, then drill"): it holds the whole wrench
W = [F_x, F_y, F_z, T_x, T_y, T_z] (N, N m, tool frame T) at a reference while something
else loads the tool.

The law: each command period, once engaged,

    theta_offset += gain * J^-1 C (W_ref - W),

J (6 x 6) the tool frame's Jacobian and C the seated tool's compliance (the arm's servos
and the workpiece in series, ``SpatialStation.seated_compliance``), both at the pose where
it was engaged: C turns the wrench error into the tool displacement that removes it, J^-1
into joints.  With the model right, one period removes the fraction ``gain`` of the error
on every channel (time constant period / gain: 10 ms / 0.3 = 33 ms); the arm's latency (one
period) and servo lag bound the gain.  Two simpler maps fail on the panel: the clamp's
stiffness estimate, good along its own moves only, turned an F_z error of 9 N into 27 N of
F_y (least squares on five channels), and the
arm's compliance alone (J^-1 C_arm = K_theta^-1 J^T) leaves the panel's soft rotations
with a time constant of ~5 s.  The planar admittance baseline (``systems.admittance``)
moves the tool along its own axis by a Cartesian gain; this is its six-axis form.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

JOINTS = 6


class SpatialAdmittance(LeafSystem):
    """Inputs ``base_command`` (6, rad: the command it adds to, e.g. the finished clamp's)
    and ``wrench_measured`` (6: W, N and N m, T); output ``joint_position_command`` (6, rad)
    = base + offset.  Discrete state: the offset (6, rad), updated once per ``period_s``
    while engaged.  Parameters, set by ``engage``: engaged (0/1), the map A = J^-1 C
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

    def engage(self, context, jacobian, compliance, reference) -> None:
        """From now on, hold ``reference`` (6: W_ref) with J = ``jacobian`` (6 x 6, rows
        [v; omega] of T in T, as ``arm6.jacobian``) and C = ``compliance`` (6 x 6, [dp; dphi]
        per [F; T] in T)."""
        A = np.linalg.solve(np.asarray(jacobian, dtype=float), np.asarray(compliance, float))
        context.get_mutable_numeric_parameter(self._map).SetFromVector(A.reshape(-1))
        context.get_mutable_numeric_parameter(self._reference).SetFromVector(
            np.asarray(reference, dtype=float))
        context.get_mutable_numeric_parameter(self._engaged).SetAtIndex(0, 1.0)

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
