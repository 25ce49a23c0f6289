"""Speed benchmark: real-time factor of the station alone and with a Python controller.

Both runs simulate the same duration at the same scenario, side by side in one process:
the station under the scripted push (a C++ TrajectorySource drives it), and the station with
``NormalForcePush`` (a Python LeafSystem reading the sensors every command period) in the
loop.  Each is repeated and the median wall time is kept, since the machine is shared.
"""

from __future__ import annotations

import os
import platform
import statistics

from drake_clamp.experiments.push import run_push
from drake_clamp.experiments.runner import run_station
from drake_clamp.scenario import PushConfig, Scenario, StationConfig
from drake_clamp.systems.force_push import NormalForcePush


def run_closed_loop(config: StationConfig, duration_s: float, start_s: float,
                    target_N: float = 10.0):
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


def benchmark(scenario: Scenario, duration_s: float = 10.0, repeats: int = 3) -> dict:
    """Median real-time factors over ``repeats`` runs of ``duration_s`` simulated seconds
    each: the scripted push (starting at ``push.start_s``) and the closed loop."""
    config = scenario.station
    push = PushConfig(start_s=scenario.push.start_s, duration_s=duration_s * 0.6,
                      hold_s=duration_s * 0.4 - scenario.push.start_s)
    station_runs, loop_runs = [], []
    for _ in range(repeats):
        station_runs.append(run_push(config, push))
        loop_runs.append(run_closed_loop(config, duration_s, scenario.push.start_s))
    station_rtf = statistics.median(t.realtime_factor for t in station_runs)
    loop_rtf = statistics.median(t.realtime_factor for t in loop_runs)
    return {
        "realtime_factor_station": station_rtf,
        "realtime_factor_closed_loop": loop_rtf,
        "closed_loop_cost_ratio": station_rtf / loop_rtf,
        "simulated_s": duration_s,
        "repeats": repeats,
        "time_step_s": config.time_step_s,
        "beam_links": config.beam.num_links,
        "closed_loop_final_normal_force_N": float(loop_runs[0]["wrench_true"][-1, 0]),
        "machine": f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}",
    }
