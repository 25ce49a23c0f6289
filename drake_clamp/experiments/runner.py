"""Running the station with a command source or controller, and what a run records.

``run_station`` builds a Diagram of the station plus whatever ``add_commander`` adds (a
trajectory source or a controller LeafSystem wired to the station's ports), logs every
station output at the command period, simulates, and returns a ``Trace``.  A check every
``check_period_s`` ends the run early when the caller's ``stop`` says so, and a run whose
state becomes non-finite raises ``SimulationDiverged`` instead of returning NaN tables.
Every run has the shared safety stop (``systems.safety``): given a ``SafetyConfig``, the
first command-period sample after the sensor's tare with a measured channel over its limit
(or F_z below its floor after contact) ends the simulation there; with or without one, so
does a saturated reading of the F/T sensor (a station with ``wrench_saturated``).
``Trace.safety_stop`` says so (``stopped_on_safety``, ``safety_channel``,
``saturated_channels``), and ``Trace.limits_guarded`` whether the run had the limits.

``make_station`` builds something else with the station's ports in its place, such as the
twin that talks to a real arm (``station.kinova.MakeClampStationInterface``): the
run logs the ``LOGGED_PORTS`` it has (the others NaN, and no plant state), runs at its
``realtime_rate`` (the wall clock's pace: 1) and calls its ``finish(context, failed)``
however the run ends (the interface commands zero velocity there, Ctrl-C included).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np
from pydrake.geometry import Meshcat
from pydrake.systems.analysis import Simulator, SimulatorStatus
from pydrake.systems.framework import Context, Diagram, DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput, Multiplexer

from drake_clamp.scenario import SafetyConfig, StationConfig, VisualizationConfig
from drake_clamp.station.base import READOUT_PORTS, StationBase
from drake_clamp.station.kinds import station_kind
from drake_clamp.station.variation import TrialDraw
from drake_clamp.systems.safety import SafetyStop

# Logged every command period, through one Multiplexer into one logger (each logger is an
# event of its own in every period), with the plant's state when the caller asks for it.
LOGGED_PORTS = ("wrench_measured", "wrench_true", "joint_position_measured", "joint_setpoint")


class SimulationDiverged(RuntimeError):
    """The simulation's state went non-finite (or past a physical bound)."""


@dataclass
class Trace:
    """Time series of one run, sampled at the station's command period.

    ``time_s`` (n,); each of ``LOGGED_PORTS`` as an (n, 3) array, and the station's read-outs
    (``READOUT_PORTS``: ``tool_pose``, ``beam_deflection``), computed from ``plant_state``
    (n, plant positions + velocities) the first time they are asked for; ``plant_state`` is
    None unless the run was asked for it (``run_station(..., record_positions=True)``: a
    1500 s run holds 34 MB of it), and a read-out of a run without it raises; ``wall_s`` the wall
    time the simulation took; ``station`` the station that ran, ``diagram`` the run's root
    Diagram (station, commander, logger) and ``context`` its context at the end of the run
    (read the commander's state or loggers from it); ``safety_stop`` None, or where the shared
    safety stop ended the run (``SafetyStop.stop``: ``reason``, ``time_s``, ``channel``,
    ``value``, ``saturated_channels``, ``wrench``); ``limits_guarded`` whether the run had
    the safety limits (False: saturation alone, or no stop at all);
    ``handles`` what the run's ``add_commander`` returned (its systems' handles)."""

    time_s: np.ndarray
    signals: dict[str, np.ndarray]
    wall_s: float
    station: StationBase
    context: Context
    diagram: Diagram
    plant_state: np.ndarray | None
    safety_stop: dict | None = None
    handles: object = None
    limits_guarded: bool = False

    @property
    def stopped_on_safety(self) -> bool:
        return self.safety_stop is not None

    @property
    def safety_channel(self) -> str | None:
        """The channel that stopped the run (``"T_z"``, ``"F_z"``, ...), or None."""
        return None if self.safety_stop is None else self.safety_stop["channel"]

    @property
    def saturated_channels(self) -> list[str]:
        """The F/T sensor's channels saturated when the run stopped (a saturated reading
        stops every run, so none if it did not stop on one)."""
        return [] if self.safety_stop is None else list(self.safety_stop["saturated_channels"])

    def safety_keys(self) -> dict:
        """The JSON keys every controlled run reports: ``stopped_on_safety``,
        ``safety_channel``, ``saturated_channels``."""
        return {"stopped_on_safety": self.stopped_on_safety,
                "safety_channel": self.safety_channel,
                "saturated_channels": self.saturated_channels}

    def __getitem__(self, name: str) -> np.ndarray:
        if name in READOUT_PORTS and name not in self.signals:
            if self.plant_state is None:
                raise KeyError(f"{name!r} is computed from the plant's state, which this run did "
                               f"not record: run it with run_station(..., record_positions=True)")
            positions = self.plant_state[:, : self.station.plant.num_positions()]
            self.signals.update(self.station.readouts(positions))
        return self.signals[name]

    @property
    def plant_context(self) -> Context:
        """The station plant's context at the end of the run."""
        return self.station.plant.GetMyContextFromRoot(self.context)

    @property
    def realtime_factor(self) -> float:
        return float(self.time_s[-1] / self.wall_s) if self.wall_s > 0 else float("inf")


def run_station(config: StationConfig, add_commander: Callable[[DiagramBuilder, StationBase], Any],
                duration_s: float, meshcat: Meshcat | None = None, seed: int | None = None,
                check_period_s: float = 0.5, interface: str = "position",
                recording_fps: float | None = None,
                stop: Callable[[Context, Any], bool] | None = None,
                trial: TrialDraw | None = None, safety: SafetyConfig | None = None,
                make_station: Callable[..., StationBase] | None = None,
                record_positions: bool = False, saturation_stop: bool = True) -> Trace:
    """Builds station + commander, simulates ``duration_s`` (s) and returns the trace.

    ``add_commander(builder, station)`` adds the system(s) that drive the station's command
    input (the station, built with ``interface``, is already in the builder, named
    ``station``); their initial state is their construction default, and what it returns (the
    handles of what it added) is kept as ``Trace.handles``.  Every ``check_period_s`` (s) of
    simulated time the run checks that the plant's state is finite and asks
    ``stop(root_context, handles)`` whether to end the run early.
    ``seed`` seeds the sensor noise (default the scenario's); ``trial``: the station's trial
    variation (default nominal); ``safety``: the shared safety stop's limits (None: the run
    runs without them, stopped only by the sensor's saturation: the scripted runs that
    say so, the push with ``push.stop_at_limits`` off, the benchmark);
    ``make_station(config, meshcat=, interface=, trial=)``: the station's factory (default
    the one of ``config.kind``, ``station.kinds.station_kind``; see the module's docstring); ``record_positions``: also log the
    plant's state every period (``Trace.plant_state``), for the read-outs ``tool_pose`` and
    ``beam_deflection`` (off: the trace holds none); ``saturation_stop`` False (with
    ``safety`` None): no safety stop at all, the sensor's saturated readings clipped but the
    run carried to its end (the benchmark, which measures the cost of a whole run)."""
    builder = DiagramBuilder()
    make_station = make_station or station_kind(config).make_station
    station = make_station(config, meshcat=meshcat, interface=interface, trial=trial)
    builder.AddNamedSystem("station", station.diagram)
    handles = add_commander(builder, station)
    period = config.arm.command_period_s
    guard = None
    saturates = saturation_stop and station.diagram.HasOutputPort("wrench_saturated")
    if safety is not None or saturates:
        wrench = station.diagram.GetOutputPort("wrench_measured")
        full_scale = station.diagram.GetSubsystemByName("sensors").full_scale \
            if saturates else None
        guard = builder.AddNamedSystem("safety_stop", SafetyStop(
            safety, period, active_after_s=config.sensor.tare_time_s,
            wrench_size=wrench.size(), full_scale=full_scale))
        builder.Connect(wrench, guard.GetInputPort("wrench_measured"))
        if saturates:
            builder.Connect(station.diagram.GetOutputPort("wrench_saturated"),
                            guard.GetInputPort("wrench_saturated"))
    wanted = (*LOGGED_PORTS, "plant_state") if record_positions else LOGGED_PORTS
    logged = [name for name in wanted if station.diagram.HasOutputPort(name)]
    ports = [station.diagram.GetOutputPort(name) for name in logged]
    mux = builder.AddNamedSystem("logged_signals", Multiplexer([p.size() for p in ports]))
    for k, port in enumerate(ports):
        builder.Connect(port, mux.get_input_port(k))
    logger = LogVectorOutput(mux.get_output_port(), builder, period)
    diagram = builder.Build()
    diagram.set_name("clamp_run")

    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    station.set_initial_state(context, seed)
    plant = station.plant
    simulator.set_target_realtime_rate(getattr(station, "realtime_rate", 0.0))
    finish = getattr(station, "finish", None)

    def diverged_at(t: float) -> str | None:
        if plant is None:  # a robot: no simulated state
            return None
        state = plant.GetPositionsAndVelocities(plant.GetMyContextFromRoot(context))
        if np.all(np.isfinite(state)):
            return None
        return (f"the simulation diverged at t = {t:.2f} s (non-finite plant state); try a "
                f"smaller time_step_s")

    if meshcat is not None:
        meshcat.StartRecording(recording_fps or VisualizationConfig().recording_fps,
                               set_visualizations_while_recording=False)
    simulator.Initialize()
    start = time.perf_counter()
    # Advanced in chunks of check_period_s rather than through a Simulator monitor, which
    # would call back into Python after every plant step.  The steps and events are the
    # same: a chunk ends on a check time, where the next chunk resumes.
    try:
        checked = 0.0
        while checked < duration_s - 1e-9:
            checked = min(checked + check_period_s, duration_s)
            try:
                status = simulator.AdvanceTo(checked)
            except RuntimeError:
                reason = diverged_at(checked)
                if reason:
                    raise SimulationDiverged(reason) from None
                raise
            reason = diverged_at(checked)
            if reason:
                raise SimulationDiverged(reason)
            if status.reason() == SimulatorStatus.ReturnReason.kReachedTerminationCondition:
                break  # the safety stop ended the run at its sample
            if stop is not None and stop(context, handles):
                break
    except BaseException:
        if finish is not None:
            finish(context, failed=True)
        raise
    if finish is not None:
        finish(context)
    wall = time.perf_counter() - start
    if meshcat is not None:
        meshcat.StopRecording()
        meshcat.PublishRecording()
    log = logger.FindLog(context)
    data = log.data().T
    columns = dict(zip(logged, np.split(data, np.cumsum([p.size() for p in ports])[:-1], axis=1)))
    signals = {name: columns[name].copy() if name in columns else np.full((len(data), 3), np.nan)
               for name in LOGGED_PORTS}
    plant_state = columns["plant_state"].copy() if "plant_state" in columns else None
    tripped = guard.stop(guard.GetMyContextFromRoot(context)) if guard is not None else None
    return Trace(log.sample_times().copy(), signals, wall, station, context, diagram, plant_state,
                 tripped, handles, limits_guarded=safety is not None)
