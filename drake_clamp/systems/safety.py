"""The shared safety stop: one set of limits (``SafetyConfig``) that ends every run.

Every channel the station reads is guarded (``over_limit``, by channel name):

* the planar [F_z, F_x, T_y]: F_z above ``normal_N``, |F_x| above ``shear_N``, |T_y| above
  ``torque_Nm``;
* the spatial [F_x, F_y, F_z, T_x, T_y, T_z]: F_z above ``normal_N``, |F_x|, |F_y| above
  ``shear_N``, |T_x|, |T_y| above ``torque_Nm``, |T_z| above ``torque_z_Nm``;
* on both, F_z below ``normal_floor_N`` once the run has been in contact (F_z above
  ``normal_floor_N + normal_floor_margin_N``): the tool has left the workpiece;
* and the F/T sensor's saturation (``StationSensors``' ``wrench_saturated``: a raw reading
  at the Mini45's calibrated full scale, ``SensorConfig.full_scale``), which stops any run,
  with limits or without.

``safety_violation`` is the test the interaction controllers' step machine applies on its
own samples to mark its run as failed (its ``failure_reason``): F_z, |shear|, |torque|
(``bounded_channels``) against the first three limits, as a ``Failure``.

``SafetyStop`` applies all of them to every run of the station, whatever drives it (the
interaction controllers, map replays, admittance, map + admittance, the spatial clamp, the
push): ``experiments.runner.run_station`` adds one to every run, with the limits of a
``SafetyConfig`` or (``limits=None``, the scripted runs that run without them) the
saturation alone.  In each command period after the sensor's tare it reads
``wrench_measured``; the first sample over a limit latches the trip in its state and its
update returns ``EventStatus::ReachedTermination``, so the Simulator stops at that sample:
nothing is commanded after it (the arm holds where the trip found it) and the run's trace
ends there.  ``SafetyStop.stop`` says which channel and why, in one line (``reason``).
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import EventStatus, LeafSystem

from drake_clamp.learning.record import Failure
from drake_clamp.scenario import SafetyConfig

PLANAR_CHANNELS = ("F_z", "F_x", "T_y")
SPATIAL_CHANNELS = ("F_x", "F_y", "F_z", "T_x", "T_y", "T_z")
UNITS = {"F": "N", "T": "N m"}

# Why a SafetyStop tripped (its state's ``cause``); the reasons of the first three are the
# step machine's ``Failure`` reasons, which the summaries already report.
OVER_LIMIT, BELOW_FLOOR, SATURATED = 1, 2, 3


def channel_names(size: int) -> tuple[str, ...]:
    """The names of a measured wrench's channels: 3, the planar [F_z, F_x, T_y]; 6, the
    spatial [F_x, F_y, F_z, T_x, T_y, T_z]."""
    if size == 3:
        return PLANAR_CHANNELS
    if size == 6:
        return SPATIAL_CHANNELS
    raise ValueError(f"a wrench has 3 or 6 channels (got {size})")


def bounded_channels(wrench) -> tuple[float, float, float]:
    """(F_z, shear, torque) of a measured wrench: the planar [F_z, F_x, T_y] as it is; the
    spatial [F_x, F_y, F_z, T_x, T_y, T_z] as F_z, the larger in size of F_x and F_y, and of
    T_x and T_y (each with its sign; T_z has a limit of its own, ``over_limit``)."""
    w = [float(v) for v in wrench]
    if len(w) == 3:
        return w[0], w[1], w[2]
    if len(w) != 6:
        raise ValueError(f"a wrench has 3 or 6 channels (got {len(w)})")
    return w[2], max(w[0], w[1], key=abs), max(w[3], w[4], key=abs)


def safety_violation(f_z: float, f_x: float, t_y: float, limits: SafetyConfig) -> Failure:
    """Which of the normal, shear and torque limits the measured wrench (N, N, N m) passes
    (checked in this order), or ``Failure.NONE``."""
    if f_z > limits.normal_N:
        return Failure.NORMAL_LIMIT
    if abs(f_x) > limits.shear_N:
        return Failure.SHEAR_LIMIT
    if abs(t_y) > limits.torque_Nm:
        return Failure.TORQUE_LIMIT
    return Failure.NONE


def channel_limits(size: int, limits: SafetyConfig) -> np.ndarray:
    """Each channel's bound on its size (F_z's is its upper limit ``normal_N``), in the
    order of ``channel_names(size)``."""
    bound = {"F_z": limits.normal_N, "F_x": limits.shear_N, "F_y": limits.shear_N,
             "T_x": limits.torque_Nm, "T_y": limits.torque_Nm, "T_z": limits.torque_z_Nm}
    return np.array([bound[name] for name in channel_names(size)])


def over_limit(wrench, limits: SafetyConfig) -> str | None:
    """The name of the first channel (F_z, then the shears, the torques, T_z) over its
    limit, or None.  F_z is bounded above only (its floor needs the run's history:
    ``SafetyStop``)."""
    w = np.asarray(wrench, dtype=float)
    names = channel_names(len(w))
    bounds = channel_limits(len(w), limits)
    order = ("F_z", "F_x", "F_y", "T_x", "T_y", "T_z")
    for name in order:
        if name not in names:
            continue
        k = names.index(name)
        value = w[k] if name == "F_z" else abs(w[k])
        if value > bounds[k]:
            return name
    return None


def _over_limit_reason(channel: str) -> str:
    if channel == "F_z":
        return Failure.NORMAL_LIMIT.reason
    if channel in ("F_x", "F_y"):
        return Failure.SHEAR_LIMIT.reason
    if channel in ("T_x", "T_y"):
        return Failure.TORQUE_LIMIT.reason
    return "torque about the tool axis (T_z) over its safety limit"


class SafetyStop(LeafSystem):
    """Input ``wrench_measured`` (``wrench_size`` 3: [F_z, F_x, T_y], N, N, N m; 6: the
    spatial station's [F_x, F_y, F_z, T_x, T_y, T_z]) and, with ``full_scale`` given (the
    sensor's range per channel, N and N m), ``wrench_saturated`` (1 where the sensor's raw
    reading is at its full scale).  ``limits`` None: the saturation alone (a run without
    the safety limits).

    Discrete state ``trip``: ``tripped`` (0/1), ``cause`` (``OVER_LIMIT``, ``BELOW_FLOOR``,
    ``SATURATED``), ``time_s``, ``channel`` (its index, -1 none), ``in_contact`` (0/1: F_z
    has been above ``normal_floor_N + normal_floor_margin_N``), the wrench at the trip
    (``wrench_size``) and the saturated flags at the trip (``wrench_size``).
    Checks every ``period_s`` from ``active_after_s`` (s, exclusive: the sensor's tare);
    the update that trips returns ReachedTermination, which ends ``Simulator.AdvanceTo``.

    .. pydrake_system::

        name: SafetyStop
        input_ports:
        - wrench_measured
        - wrench_saturated
        output_ports:
        - trip
    """

    TRIPPED, CAUSE, TIME, CHANNEL, IN_CONTACT, WRENCH = 0, 1, 2, 3, 4, 5

    def __init__(self, limits: SafetyConfig | None, period_s: float, active_after_s: float = 0.0,
                 wrench_size: int = 3, full_scale=None):
        super().__init__()
        self._limits = limits
        self._names = channel_names(wrench_size)
        self._m = m = wrench_size
        self._fz = self._names.index("F_z")
        self._active_after = float(active_after_s)
        self._wrench = self.DeclareVectorInputPort("wrench_measured", m)
        self._full_scale = None if full_scale is None else np.asarray(full_scale, dtype=float)
        self._saturated = None if full_scale is None \
            else self.DeclareVectorInputPort("wrench_saturated", m)
        if limits is not None:  # the fast test of every period: any channel over its bound
            self._bounds = channel_limits(m, limits)
            self._signed = np.array([name == "F_z" for name in self._names])
            self._floor = limits.normal_floor_N
            self._contact = limits.normal_floor_N + limits.normal_floor_margin_N
        initial = np.zeros(self.WRENCH + 2 * m)
        initial[self.CHANNEL] = -1.0
        self._trip = self.DeclareDiscreteState(initial)
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._update)
        self.DeclareStateOutputPort("trip", self._trip)

    @property
    def guards_limits(self) -> bool:
        """Whether it stops at the safety limits (not only on saturation)."""
        return self._limits is not None

    def _update(self, context, discrete_state):
        state = context.get_discrete_state(self._trip).get_value()
        t = context.get_time()
        if state[self.TRIPPED] or t <= self._active_after + 1e-12:
            return EventStatus.DidNothing()
        w = np.asarray(self._wrench.Eval(context), dtype=float)
        m = self._m
        saturated = np.zeros(m) if self._saturated is None \
            else (np.asarray(self._saturated.Eval(context)) > 0.5).astype(float)
        cause, channel = 0, -1
        in_contact = state[self.IN_CONTACT]
        limits = self._limits
        if saturated.any():
            cause, channel = SATURATED, int(np.flatnonzero(saturated)[0])
        elif limits is not None:
            f_z = w[self._fz]
            if np.any(np.where(self._signed, w, np.abs(w)) > self._bounds):
                cause, channel = OVER_LIMIT, self._names.index(over_limit(w, limits))
            elif in_contact and self._floor > 0 and f_z < self._floor:
                cause, channel = BELOW_FLOOR, self._fz
            elif not in_contact and f_z > self._contact:
                new = state.copy()
                new[self.IN_CONTACT] = 1.0
                discrete_state.set_value(self._trip, new)
                return EventStatus.Succeeded()
        if not cause:
            return EventStatus.DidNothing()
        new = np.concatenate([[1.0, cause, t, channel, in_contact], w, saturated])
        discrete_state.set_value(self._trip, new)
        return EventStatus.ReachedTermination(self, f"safety stop: {self._reason(new)}")

    def _reason(self, state) -> str:
        cause, k = int(state[self.CAUSE]), int(state[self.CHANNEL])
        name = self._names[k]
        unit = UNITS[name[0]]
        if cause == SATURATED:
            names = [n for n, s in zip(self._names, state[self.WRENCH + self._m:]) if s > 0.5]
            return (f"the F/T sensor saturated on {', '.join(names)} (its full scale "
                    f"{self._full_scale[k]:g} {unit} on {name})")
        if cause == BELOW_FLOOR:
            return (f"normal force fell below its floor after contact (F_z "
                    f"{state[self.WRENCH + k]:.2f} N < {self._limits.normal_floor_N:g} N: "
                    f"the tool left the workpiece)")
        return _over_limit_reason(name)

    def stop(self, context) -> dict | None:
        """None if the run never tripped, else ``reason`` (one line), ``time_s``,
        ``channel`` (the channel that stopped it, e.g. ``"T_z"``), ``value`` (that channel's
        reading, N or N m), ``saturated_channels`` (the channels saturated at the trip) and
        ``wrench`` ([F_z, shear, torque] at the trip, ``bounded_channels``)."""
        state = context.get_discrete_state(self._trip).get_value().copy()
        if not state[self.TRIPPED]:
            return None
        m = self._m
        w = state[self.WRENCH:self.WRENCH + m]
        k = int(state[self.CHANNEL])
        return {"reason": self._reason(state), "time_s": float(state[self.TIME]),
                "channel": self._names[k], "value": float(w[k]),
                "saturated_channels": [n for n, s in zip(self._names, state[self.WRENCH + m:])
                                       if s > 0.5],
                "wrench": [float(v) for v in bounded_channels(w)]}
