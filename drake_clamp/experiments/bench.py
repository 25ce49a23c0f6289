"""Speed benchmark: real-time factors of the bare plant, the station and the closed loop,
side by side in one process, and where the time goes.

Three runs of the same duration at the same scenario, each repeated (the median is kept,
since the machine is shared):

* the bare plant (``MakeBarePlant``: the MultibodyPlant with its C++ gravity compensation,
  driven by a C++ TrajectorySource with the scripted push's joint motion as the servo
  set-point): the floor that the Python systems add to;
* the station under the scripted push (``run_push``: arm interface, sensors, loggers);
* the closed loop: the station with ``NormalForcePush`` (a Python LeafSystem reading the
  sensors every command period) in the loop.

``cost_breakdown`` gives wall milliseconds per simulated second: the plant from the bare
run; each Python LeafSystem's own update, timed by calling it on the closed loop's final
context (``EvalUniquePeriodicDiscreteUpdate``, through Drake's event dispatch, as the
Simulator calls it) times its updates per second; and the rest of the closed loop's time
(the Simulator's event handling and the C++ loggers and sources).
"""

from __future__ import annotations

import os
import platform
import statistics
import time

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import TrajectorySource

from drake_clamp.experiments.push import push_command, run_push
from drake_clamp.experiments.runner import Trace, run_station
from drake_clamp.scenario import PushConfig, Scenario, StationConfig
from drake_clamp.station.station import MakeBarePlant
from drake_clamp.systems.force_push import NormalForcePush

PYTHON_SYSTEMS = ("arm_interface", "sensors", "controller")  # timed one by one
CALLS_TIMED = 200


def run_closed_loop(config: StationConfig, duration_s: float, start_s: float,
                    target_N: float = 10.0) -> Trace:
    """The station with the NormalForcePush controller in the loop."""

    def add_commander(builder, station):
        controller = builder.AddNamedSystem("controller", NormalForcePush(
            station.kinematics, target_N, config.arm.command_period_s,
            start_s=start_s, initial_position=station.initial_joint_angles))
        builder.Connect(controller.get_output_port(),
                        station.diagram.GetInputPort("joint_position_command"))
        for name in ("joint_position_measured", "wrench_measured"):
            builder.Connect(station.diagram.GetOutputPort(name), controller.GetInputPort(name))

    return run_station(config, add_commander, duration_s)


def run_bare_plant(config: StationConfig, push: PushConfig) -> float:
    """Simulates the bare plant through the scripted push's joint motion (the command fed
    straight to the servos' set-point, position and velocity); returns the wall time (s)."""
    bare = MakeBarePlant(config)
    builder = DiagramBuilder()
    builder.AddNamedSystem("bare_plant", bare.diagram)
    source = builder.AddNamedSystem("push_command", TrajectorySource(
        push_command(bare, push, push.start_s), output_derivative_order=1))
    builder.Connect(source.get_output_port(), bare.diagram.GetInputPort("desired_state"))
    simulator = Simulator(builder.Build())
    simulator.Initialize()
    start = time.perf_counter()
    simulator.AdvanceTo(push.start_s + push.duration_s + push.hold_s)
    return time.perf_counter() - start


def find_subsystem(diagram, name: str):
    """The subsystem called ``name`` anywhere inside ``diagram`` (depth first), or None."""
    for system in diagram.GetSystems():
        if system.get_name() == name:
            return system
        if hasattr(system, "GetSystems"):
            found = find_subsystem(system, name)
            if found is not None:
                return found
    return None


def update_cost_us(trace: Trace, name: str) -> float | None:
    """Wall microseconds of one periodic update of the run's subsystem ``name`` (the best
    of five batches of ``CALLS_TIMED``), on the run's final context, with its inputs
    already computed; None for a system that is not there or has no unique periodic
    update."""
    system = find_subsystem(trace.diagram, name)
    if system is None or system.GetUniquePeriodicDiscreteUpdateAttribute() is None:
        return None
    context = system.GetMyMutableContextFromRoot(trace.context)
    state = context.get_discrete_state().Clone()
    best = float("inf")
    for _ in range(5):
        start = time.perf_counter()
        for _ in range(CALLS_TIMED):
            # Rewriting the system's own state invalidates its cached update (and only what
            # depends on that state, downstream of the system) without changing anything.
            context.SetDiscreteState(state)
            system.EvalUniquePeriodicDiscreteUpdate(context)
        best = min(best, (time.perf_counter() - start) / CALLS_TIMED)
    return 1e6 * best


def benchmark(scenario: Scenario, duration_s: float = 10.0, repeats: int = 3) -> dict:
    """Median real-time factors over ``repeats`` runs of ``duration_s`` simulated seconds
    each (the push starts at ``push.start_s``) and the cost breakdown (see the module)."""
    config = scenario.station
    push = PushConfig(start_s=scenario.push.start_s, duration_s=duration_s * 0.6,
                      hold_s=duration_s * 0.4 - scenario.push.start_s)
    bare_walls, station_runs, loop_runs = [], [], []
    for _ in range(repeats):
        bare_walls.append(run_bare_plant(config, push))
        station_runs.append(run_push(config, push))
        loop_runs.append(run_closed_loop(config, duration_s, scenario.push.start_s))
    bare_rtf = duration_s / statistics.median(bare_walls)
    station_rtf = statistics.median(t.realtime_factor for t in station_runs)
    loop_rtf = statistics.median(t.realtime_factor for t in loop_runs)
    final = loop_runs[-1]
    if not np.all(np.isfinite(final["wrench_true"])):
        raise RuntimeError("the closed-loop benchmark run diverged")
    per_second = 1.0 / config.arm.command_period_s  # every Python system updates each period
    updates_us = {name: update_cost_us(final, name) for name in PYTHON_SYSTEMS}
    plant_ms = 1e3 / bare_rtf
    python_ms = {name: (us * per_second / 1e3 if us is not None else None)
                 for name, us in updates_us.items()}
    total_ms = 1e3 / loop_rtf
    rest_ms = total_ms - plant_ms - sum(v for v in python_ms.values() if v is not None)
    return {
        "realtime_factor_bare_plant": bare_rtf,
        "realtime_factor_station": station_rtf,
        "realtime_factor_closed_loop": loop_rtf,
        "closed_loop_cost_ratio": bare_rtf / loop_rtf,
        "station_cost_ratio": bare_rtf / station_rtf,
        "cost_breakdown": {
            "unit": "wall ms per simulated s (closed loop)",
            "total": total_ms,
            "plant": plant_ms,
            **{name: ms for name, ms in python_ms.items()},
            "simulator_and_loggers": rest_ms,
            "update_us_per_call": updates_us,
        },
        "simulated_s": duration_s,
        "repeats": repeats,
        "time_step_s": config.time_step_s,
        "command_period_s": config.arm.command_period_s,
        "beam_links": config.beam.num_links,
        "closed_loop_final_normal_force_N": float(final["wrench_true"][-1, 0]),
        "machine": f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}",
    }
