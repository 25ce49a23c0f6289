"""A drill as a LeafSystem: the thrust and torque of ``drake_clamp.physics.cutting`` on a
tool that feeds into a plate, with the drill's depth in the Context.

The design: the input is the feed rate, the tool's velocity along its own axis relative to
the workpiece (m/s, + into the plate), and the depth of the point is its integral, a
discrete state updated once per ``period_s`` (forward Euler, depth+ = depth + h v_f).  A
drilling end effector feeds the drill on its own slide while the arm holds the clamp, so the
feed is a command; on the spatial station it will be the relative axial velocity of tool and
workpiece at the hole (the slide's feed plus the workpiece's deflection), from the plant.
The depth is negative while the tip is above the entry surface (the gap), so the contact
starts where the integral crosses zero.  The drill cuts only at the bottom of its hole: the
state keeps the deepest point reached, and a drill that has been backed off cuts nothing
until it is back there (the hole it left is empty), nor while it retracts (v_f <= 0).

Frames: the tool frame T has +z along the drill's axis into the workpiece, the spindle
turning about +z (right-handed).  The plate pushes the drill back along -z and resists its
rotation with a torque about -z; the spindle's motor reacts that torque into its housing, so
the tool as a whole (drill, spindle, housing) carries both.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.containers import namedview
from pydrake.systems.framework import LeafSystem

from drake_clamp.physics.cutting import DrillParameters, drill_wrench


class Drill(LeafSystem):
    """The drill of the module docstring.

    .. pydrake_system::

        name: Drill
        input_ports:
        - feed_rate_m_per_s
        output_ports:
        - drill_wrench
        - tool_spatial_force
        - state

    Input ``feed_rate_m_per_s`` (1): the tool's axial velocity relative to the workpiece
    (m/s, + into it).  Outputs, with direct feedthrough of the feed rate (the chip thickness
    is the feed per revolution) and the depth from state:

    * ``drill_wrench`` (2): [F_thrust N, T_spindle N m], magnitudes, as
      ``drilling.drill_wrench`` gives them at the state's depth;
    * ``tool_spatial_force`` (6): the same on the tool, as a Drake spatial force in T
      (torque first): [0, 0, -T_spindle, 0, 0, -F_thrust] (N m, N); the workpiece takes the
      opposite, at the hole;
    * ``state`` (2): the discrete state.

    ``params``: the drill and plate (``DrillParameters``); ``period_s``: the update period
    h (s); ``initial_depth_m``: the tip's depth at t = 0 (m, negative: a gap above the entry
    surface).  Discrete state ``State``: ``depth_m`` (the tip below the entry surface, m) and
    ``deepest_m`` (the deepest it has been, m), both ``initial_depth_m`` at construction.
    Raises ValueError unless ``period_s`` > 0 and ``initial_depth_m`` is finite."""

    State = namedview("DrillState", ("depth_m", "deepest_m"))

    def __init__(self, params: DrillParameters, period_s: float, initial_depth_m: float = 0.0):
        super().__init__()
        if not np.isfinite(period_s) or period_s <= 0:
            raise ValueError(f"period_s must be finite and > 0 (got {period_s})")
        if not np.isfinite(initial_depth_m):
            raise ValueError(f"initial_depth_m must be finite (got {initial_depth_m})")
        self._params = params
        self._h = float(period_s)
        self._feed = self.DeclareVectorInputPort("feed_rate_m_per_s", 1)
        initial = self.State.Zero()
        initial.depth_m = initial.deepest_m = float(initial_depth_m)
        self._state = self.DeclareDiscreteState(np.asarray(initial[:], dtype=float))
        self.DeclarePeriodicDiscreteUpdateEvent(self._h, 0.0, self._update)
        self.DeclareVectorOutputPort("drill_wrench", 2, self._calc_wrench,
                                     {self.all_state_ticket(), self._feed.ticket()})
        self.DeclareVectorOutputPort("tool_spatial_force", 6, self._calc_spatial_force,
                                     {self.all_state_ticket(), self._feed.ticket()})
        self.DeclareStateOutputPort("state", self._state)

    @property
    def params(self) -> DrillParameters:
        return self._params

    def state(self, context):
        """The drill's state (a copy, as ``State``: read ``.depth_m``, ``.deepest_m``)."""
        return self.State(context.get_discrete_state(self._state).get_value().copy())

    def wrench(self, context) -> np.ndarray:
        """[F_thrust N, T_spindle N m] in ``context`` (the ``drill_wrench`` output)."""
        s = self.state(context)
        v = float(self._feed.Eval(context)[0])
        if s.depth_m < s.deepest_m:  # backed off: the hole above the bottom is empty
            return np.zeros(2)
        return drill_wrench(self._params, s.depth_m, v)

    def _update(self, context, discrete_state):
        s = self.State(discrete_state.get_mutable_value(self._state))
        s.depth_m = s.depth_m + self._h * float(self._feed.Eval(context)[0])
        s.deepest_m = max(s.deepest_m, s.depth_m)

    def _calc_wrench(self, context, output):
        output.SetFromVector(self.wrench(context))

    def _calc_spatial_force(self, context, output):
        thrust, torque = self.wrench(context)
        output.SetFromVector([0.0, 0.0, -torque, 0.0, 0.0, -thrust])
