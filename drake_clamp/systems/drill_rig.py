"""The drilling end effector's rig around the drill (``systems.drill``): the feed slide
(``SlideFeed``) and the pair that applies the drill's wrench to the plant
(``DrillWrenchApplier``).  Used by ``experiments.drill_through``; docs/spatial.md, "Clamp,
then drill".

The spindle on its feed slide is mounted on the F/T sensor's arm side (the ``ft_sensor``
body), the pressure foot on its tool side: the cut's thrust and torque are a pair between
the spindle's mount and the panel at the hole, so the loop closes around the sensor, which
measures the foot's own force on the panel (the clamp force).
"""

from __future__ import annotations

import numpy as np
from pydrake.common.containers import namedview
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.framework import BasicVector, LeafSystem


class SlideFeed(LeafSystem):
    """The feed slide (m/s, + into the workpiece), sampled every ``period_s``: idle until
    the start time (a numeric parameter, +inf until ``start_at`` sets it), then it feeds at
    ``rate``; once the ``breakthrough`` input is 1 it feeds ``overtravel_m`` further (the
    corners' clearance), then retracts at ``retract_rate`` to where it started, and stops.
    At ``max_travel_m`` (the slide's end of travel) it retracts whether or not a
    breakthrough came.

    .. pydrake_system::

        name: SlideFeed
        input_ports:
        - breakthrough
        output_ports:
        - feed_rate_m_per_s
        - state

    Discrete state ``State``: ``position_m`` (from the start, m), ``phase`` (``IDLE``,
    ``FEED``, ``OVERTRAVEL``, ``RETRACT``, ``DONE``), ``overtravel_end_m`` and ``done_s``
    (the time it was back, s; NaN before).  The output comes from the state (no
    feedthrough); the position is the output's integral (forward Euler, as ``Drill``'s
    depth)."""

    IDLE, FEED, OVERTRAVEL, RETRACT, DONE = range(5)
    State = namedview("SlideFeedState", ("position_m", "phase", "overtravel_end_m", "done_s"))

    def __init__(self, rate: float, max_travel_m: float, period_s: float,
                 overtravel_m: float = 0.0, retract_rate: float | None = None):
        super().__init__()
        self._rate, self._max = float(rate), float(max_travel_m)
        self._over = float(overtravel_m)
        self._back = float(rate if retract_rate is None else retract_rate)
        if not (self._rate > 0 and self._max > 0 and self._back > 0 and self._over >= 0
                and period_s > 0):
            raise ValueError("rate, max_travel_m, retract_rate and period_s must be > 0 and "
                             f"overtravel_m >= 0 (got {rate}, {max_travel_m}, {retract_rate}, "
                             f"{period_s}, {overtravel_m})")
        self._h = float(period_s)
        self.DeclareNumericParameter(BasicVector([np.inf]))
        self._breakthrough = self.DeclareVectorInputPort("breakthrough", 1)
        initial = self.State.Zero()
        initial.done_s = np.nan
        self._state = self.DeclareDiscreteState(np.asarray(initial[:], dtype=float))
        self.DeclarePeriodicDiscreteUpdateEvent(self._h, 0.0, self._update)
        self.DeclareVectorOutputPort("feed_rate_m_per_s", 1, self._calc,
                                     {self.all_state_ticket()})
        self.DeclareStateOutputPort("state", self._state)

    def start_at(self, context, t: float) -> None:
        context.get_mutable_numeric_parameter(0).SetAtIndex(0, t)

    def start(self, context) -> float:
        return float(context.get_numeric_parameter(0).GetAtIndex(0))

    def state(self, context):
        """The slide's state (a copy, as ``State``)."""
        return self.State(context.get_discrete_state(self._state).get_value().copy())

    def _rate_of(self, phase: float) -> float:
        if phase in (self.FEED, self.OVERTRAVEL):
            return self._rate
        return -self._back if phase == self.RETRACT else 0.0

    def _update(self, context, discrete_state):
        s = self.State(discrete_state.get_mutable_value(self._state))
        t = context.get_time()
        s.position_m = s.position_m + self._h * self._rate_of(s.phase)
        if s.phase == self.IDLE and t >= self.start(context):
            s.phase = self.FEED
        elif s.phase == self.FEED and self._breakthrough.Eval(context)[0] >= 0.5:
            s.phase, s.overtravel_end_m = self.OVERTRAVEL, min(s.position_m + self._over,
                                                               self._max)
        if s.phase in (self.FEED, self.OVERTRAVEL) and (
                s.position_m >= self._max - 1e-12
                or (s.phase == self.OVERTRAVEL and s.position_m >= s.overtravel_end_m - 1e-12)):
            s.phase = self.RETRACT
        elif s.phase == self.RETRACT and s.position_m <= 1e-12:
            s.position_m, s.phase, s.done_s = 0.0, self.DONE, t

    def _calc(self, context, output):
        output.SetFromVector([self._rate_of(self.state(context).phase)])


class DrillWrenchApplier(LeafSystem):
    """The drill's load on the plant, as a pair.

    .. pydrake_system::

        name: DrillWrenchApplier
        input_ports:
        - tool_spatial_force
        - body_poses
        output_ports:
        - spatial_forces

    ``tool_spatial_force`` (6: Drake's [torque; force] on the drill, in the tool frame T,
    ``Drill``'s output) becomes ``spatial_forces`` (for the plant's
    ``applied_spatial_force``): that load on ``mount_body`` (the spindle's mount) and its
    opposite on ``panel_body`` (the hole), both at the tool tip, in the world; T's pose
    (``X_BT`` on the tool body) from the plant's ``body_poses``."""

    def __init__(self, tool_body_index, X_BT: RigidTransform, mount_body_index,
                 panel_body_index):
        super().__init__()
        self._tool, self._X_BT = int(tool_body_index), X_BT
        self._bodies = ((BodyIndex(int(mount_body_index)), 1.0),
                        (BodyIndex(int(panel_body_index)), -1.0))
        self._force = self.DeclareVectorInputPort("tool_spatial_force", 6)
        self._poses = self.DeclareAbstractInputPort(
            "body_poses", AbstractValue.Make([RigidTransform()]))
        self.DeclareAbstractOutputPort(
            "spatial_forces", lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._calc)

    def _calc(self, context, output):
        poses = self._poses.Eval(context)
        X_WT = poses[self._tool] @ self._X_BT
        R = X_WT.rotation().matrix()
        f = self._force.Eval(context)
        torque_W, force_W = R @ f[:3], R @ f[3:]
        loads = []
        for index, sign in self._bodies:
            load = ExternallyAppliedSpatialForce()
            load.body_index = index
            load.p_BoBq_B = poses[int(index)].inverse() @ X_WT.translation()
            load.F_Bq_W = SpatialForce(sign * torque_W, sign * force_W)
            loads.append(load)
        output.set_value(loads)


class GuardedApproach(LeafSystem):
    """The foot's approach before the clamp (a guarded move): from ``start_s`` the tool
    advances along its axis at ``speed_m_per_s`` until the measured F_z reaches
    ``force_N``, then holds there.

    .. pydrake_system::

        name: GuardedApproach
        input_ports:
        - wrench_measured
        output_ports:
        - joint_offset

    Input ``wrench_measured`` (6, the station's, F_z at index 2).  Output ``joint_offset``
    (6, rad): the advance (m) times ``dq_per_m`` (the joint change per metre along the
    tool's axis, from the nominal kinematics at the seat), to add to the clamp's command.
    Discrete state: [advance_m, done (0 or 1)], sampled every ``period_s``."""

    def __init__(self, dq_per_m, speed_m_per_s: float, force_N: float, start_s: float,
                 period_s: float):
        super().__init__()
        self._dq = np.asarray(dq_per_m, dtype=float).copy()
        self._speed, self._force, self._start = float(speed_m_per_s), float(force_N), float(start_s)
        self._h = float(period_s)
        self._wrench = self.DeclareVectorInputPort("wrench_measured", 6)
        self._state = self.DeclareDiscreteState(2)
        self.DeclarePeriodicDiscreteUpdateEvent(self._h, 0.0, self._update)
        self.DeclareVectorOutputPort("joint_offset", 6, self._calc, {self.all_state_ticket()})

    def advance_m(self, context) -> float:
        return float(context.get_discrete_state(self._state).get_value()[0])

    def done(self, context) -> bool:
        return bool(context.get_discrete_state(self._state).get_value()[1])

    def _update(self, context, discrete_state):
        x = discrete_state.get_mutable_value(self._state)
        if x[1] or context.get_time() < self._start:
            return
        if self._wrench.Eval(context)[2] >= self._force:
            x[1] = 1.0
        else:
            x[0] += self._h * self._speed

    def _calc(self, context, output):
        output.SetFromVector(self.advance_m(context) * self._dq)
