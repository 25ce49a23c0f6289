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
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.framework import BasicVector, LeafSystem


class SlideFeed(LeafSystem):
    """The slide's feed (m/s): ``rate`` from the start time (a numeric parameter, +inf
    until ``start_at`` sets it) for ``travel_m / rate`` seconds, then 0.

    .. pydrake_system::

        name: SlideFeed
        output_ports:
        - feed_rate_m_per_s
    """

    def __init__(self, rate: float, travel_m: float):
        super().__init__()
        self._rate, self._duration = float(rate), float(travel_m) / float(rate)
        self.DeclareNumericParameter(BasicVector([np.inf]))
        self.DeclareVectorOutputPort("feed_rate_m_per_s", 1, self._calc)

    def start_at(self, context, t: float) -> None:
        context.get_mutable_numeric_parameter(0).SetAtIndex(0, t)

    def start(self, context) -> float:
        return float(context.get_numeric_parameter(0).GetAtIndex(0))

    def _calc(self, context, output):
        t0 = self.start(context)
        output.SetFromVector([self._rate if t0 <= context.get_time() < t0 + self._duration
                              else 0.0])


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
