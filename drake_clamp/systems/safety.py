"""The shared safety stop: one set of limits (``SafetyConfig``) that ends every run.

``safety_violation`` is the one definition of "over a safety limit" (F_z above
``normal_N``, |F_x| above ``shear_N``, |T_y| above ``torque_Nm``, on the measured wrench in
the tool-contact frame; on the spatial station's six-axis wrench the larger of |F_x|, |F_y|
and of |T_x|, |T_y|, T_z free: ``bounded_channels``).  ``SafetyStop`` applies it to every run of the station, whatever
drives it (the interaction controllers, map replays, admittance, map + admittance):
``experiments.runner.run_station`` adds one to every run given a ``SafetyConfig``.  In each
command period after the sensor's tare it reads ``wrench_measured``; the first sample over a
limit latches the failure in its state and its update returns ``EventStatus::
ReachedTermination``, so the Simulator stops at that sample: nothing is commanded after it
(the arm holds where the trip found it) and the run's trace ends there.  The step machine of
the interaction controllers uses the same ``safety_violation`` on the same samples to mark
its run as failed (its ``failure_reason``).
"""

from __future__ import annotations

import numpy as np
from pydrake.common.containers import namedview
from pydrake.systems.framework import EventStatus, LeafSystem

from drake_clamp.learning.record import Failure
from drake_clamp.scenario import SafetyConfig


def bounded_channels(wrench) -> tuple[float, float, float]:
    """(F_z, shear, torque) of a measured wrench: the planar [F_z, F_x, T_y] as it is; the
    spatial [F_x, F_y, F_z, T_x, T_y, T_z] as F_z, the larger in size of F_x and F_y, and of
    T_x and T_y (each with its sign; T_z is free)."""
    w = [float(v) for v in wrench]
    if len(w) == 3:
        return w[0], w[1], w[2]
    if len(w) != 6:
        raise ValueError(f"a wrench has 3 or 6 channels (got {len(w)})")
    return w[2], max(w[0], w[1], key=abs), max(w[3], w[4], key=abs)


def safety_violation(f_z: float, f_x: float, t_y: float, limits: SafetyConfig) -> Failure:
    """Which limit the measured wrench (N, N, N m) passes (checked in this order), or
    ``Failure.NONE``."""
    if f_z > limits.normal_N:
        return Failure.NORMAL_LIMIT
    if abs(f_x) > limits.shear_N:
        return Failure.SHEAR_LIMIT
    if abs(t_y) > limits.torque_Nm:
        return Failure.TORQUE_LIMIT
    return Failure.NONE


class SafetyStop(LeafSystem):
    """Input ``wrench_measured`` (``wrench_size`` 3: [F_z, F_x, T_y], N, N, N m; 6: the
    spatial station's [F_x, F_y, F_z, T_x, T_y, T_z], read through ``bounded_channels``).
    Discrete state ``Trip``: ``tripped`` (0/1), ``failure`` (a ``Failure`` code), ``time_s``
    and the bounded channels (F_z, shear, torque) at the trip.
    Checks every ``period_s`` from ``active_after_s`` (s, exclusive: the sensor's tare);
    the update that trips returns ReachedTermination, which ends ``Simulator.AdvanceTo``.

    .. pydrake_system::

        name: SafetyStop
        input_ports:
        - wrench_measured
        output_ports:
        - trip
    """

    Trip = namedview("SafetyTrip", ("tripped", "failure", "time_s", "F_z_N", "F_x_N", "T_y_Nm"))

    def __init__(self, limits: SafetyConfig, period_s: float, active_after_s: float = 0.0,
                 wrench_size: int = 3):
        super().__init__()
        self._limits = limits
        self._active_after = float(active_after_s)
        self._wrench = self.DeclareVectorInputPort("wrench_measured", wrench_size)
        self._trip = self.DeclareDiscreteState(np.zeros(6))
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._update)
        self.DeclareStateOutputPort("trip", self._trip)

    def _update(self, context, discrete_state):
        trip = context.get_discrete_state(self._trip).get_value()
        t = context.get_time()
        if trip[0] or t <= self._active_after + 1e-12:
            return EventStatus.DidNothing()
        f_z, f_x, t_y = bounded_channels(self._wrench.Eval(context))
        failure = safety_violation(f_z, f_x, t_y, self._limits)
        if failure == Failure.NONE:
            return EventStatus.DidNothing()
        discrete_state.set_value(self._trip, [1.0, float(failure), t, f_z, f_x, t_y])
        return EventStatus.ReachedTermination(self, f"safety stop: {failure.reason}")

    def stop(self, context) -> dict | None:
        """None if the run never tripped, else ``reason`` (``Failure.reason``), ``time_s``
        and ``wrench`` ([F_z, F_x, T_y] at the trip)."""
        trip = self.Trip(context.get_discrete_state(self._trip).get_value().copy())
        if not trip.tripped:
            return None
        return {"reason": Failure(int(trip.failure)).reason, "time_s": float(trip.time_s),
                "wrench": [float(trip.F_z_N), float(trip.F_x_N), float(trip.T_y_Nm)]}
