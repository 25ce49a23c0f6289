"""Breakthrough detection from the spindle's torque (docs/spatial.md, "Clamp, then drill").

A drilling cell knows when the drill is through from the signals it has: the F/T wrench and
the spindle drive's torque (from its motor current).  The torque is the cleaner of the two:
the pair of the cut closes around the F/T sensor, so the wrench shows the thrust only as the
clamp's answer to it (the held clamp's F_z falls by it, the admittance's hardly moves), while
the spindle's torque is the cut's own.  Through a plate the torque rises as the lips enter,
stays at the full cut's and falls to zero as the lips leave (``physics.cutting``: the
engaged share is (r_out^2 - r_in^2) / R^2, so the last tenth of it goes in the last 5% of the
point's length).

The rule: the detector arms once the torque has reached ``arm_torque_Nm`` (a share of the
torque the cell expects of the cut, from the catalogue), keeps the peak it has seen since,
and reports the breakthrough at the first sample, once armed, at which the torque is at or
below ``release_fraction`` of that peak.  It latches: a breakthrough is reported once.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.containers import namedview
from pydrake.systems.framework import LeafSystem


class BreakthroughDetector(LeafSystem):
    """The detector of the module docstring, sampled every ``period_s``.

    .. pydrake_system::

        name: BreakthroughDetector
        input_ports:
        - spindle_torque_Nm
        output_ports:
        - breakthrough
        - state

    Input ``spindle_torque_Nm`` (1): the spindle's cutting torque (N m, >= 0).  Output
    ``breakthrough`` (1): 1 from the sample that detected it, else 0 (from state, no
    feedthrough).  Discrete state ``State``: ``peak_Nm`` (the largest torque seen),
    ``armed`` and ``detected`` (0 or 1), ``detected_s`` (the time it was detected, s; NaN
    before).  Raises ValueError unless ``period_s`` > 0, ``arm_torque_Nm`` > 0 and
    0 < ``release_fraction`` < 1."""

    State = namedview("BreakthroughState", ("peak_Nm", "armed", "detected", "detected_s"))

    def __init__(self, period_s: float, arm_torque_Nm: float, release_fraction: float = 0.1):
        super().__init__()
        if not period_s > 0:
            raise ValueError(f"period_s must be > 0 (got {period_s})")
        if not arm_torque_Nm > 0:
            raise ValueError(f"arm_torque_Nm must be > 0 (got {arm_torque_Nm})")
        if not 0 < release_fraction < 1:
            raise ValueError(f"release_fraction must be in (0, 1) (got {release_fraction})")
        self._arm, self._release = float(arm_torque_Nm), float(release_fraction)
        self._torque = self.DeclareVectorInputPort("spindle_torque_Nm", 1)
        initial = self.State.Zero()
        initial.detected_s = np.nan
        self._state = self.DeclareDiscreteState(np.asarray(initial[:], dtype=float))
        self.DeclarePeriodicDiscreteUpdateEvent(float(period_s), 0.0, self._update)
        self.DeclareVectorOutputPort("breakthrough", 1, self._calc, {self.all_state_ticket()})
        self.DeclareStateOutputPort("state", self._state)

    def state(self, context):
        """The detector's state (a copy, as ``State``)."""
        return self.State(context.get_discrete_state(self._state).get_value().copy())

    def _update(self, context, discrete_state):
        s = self.State(discrete_state.get_mutable_value(self._state))
        if s.detected:
            return
        torque = float(self._torque.Eval(context)[0])
        s.peak_Nm = max(s.peak_Nm, torque)
        if s.peak_Nm >= self._arm:
            s.armed = 1.0
        if s.armed and torque <= self._release * s.peak_Nm:
            s.detected, s.detected_s = 1.0, context.get_time()

    def _calc(self, context, output):
        output.SetFromVector([self.state(context).detected])
