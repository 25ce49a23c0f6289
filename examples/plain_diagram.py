"""The clamping station and the heuristic controller (Algorithms 1/2) in a plain Drake Diagram.

    python examples/plain_diagram.py                # until the controller is done (~90 s simulated)
    python examples/plain_diagram.py --duration 20  # or stop after 20 s
    python examples/plain_diagram.py --meshcat      # and replay it in Meshcat

What `drake-clamp learn` does, without the experiment layer: DiagramBuilder, the station's
Diagram, a controller LeafSystem, Connect by port name, a logger, Simulator.AdvanceTo.  The
station is nominal (no trial variation) and the run has the shared safety stop every run
has (``SafetyStop``: the scenario's ``safety`` limits on every wrench channel, the normal
force's floor after contact, the F/T sensor's saturation), which ends the simulation at the
first sample over a limit and says which channel; at the defaults it reaches 10 N in about
90 s without touching a limit.
"""

import argparse

from pydrake.geometry import StartMeshcat
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from drake_clamp.scenario import Scenario
from drake_clamp.station.station import MakeClampStation
from drake_clamp.systems.heuristic import HeuristicInteractionController
from drake_clamp.systems.safety import SafetyStop


def run(duration_s=None, meshcat=None, seed=0):
    """Builds and simulates the Diagram; returns (wrench log, station, controller, context)."""
    scenario = Scenario()  # the thesis's setup: 6061-T6 beam, guide at X_w = 415 mm, 10 N
    arm = scenario.station.arm
    builder = DiagramBuilder()
    station = MakeClampStation(scenario.station, meshcat=meshcat)
    builder.AddNamedSystem("station", station.diagram)
    controller = builder.AddNamedSystem("controller", HeuristicInteractionController(
        station.kinematics, scenario.heuristic, scenario.safety,
        arm.joint_velocity_limit_rad_per_s, arm.command_period_s, station.initial_joint_angles))
    builder.Connect(controller.GetOutputPort("joint_position_command"),
                    station.diagram.GetInputPort("joint_position_command"))
    for name in ("joint_position_measured", "wrench_measured"):
        builder.Connect(station.diagram.GetOutputPort(name), controller.GetInputPort(name))
    logger = LogVectorOutput(station.diagram.GetOutputPort("wrench_measured"), builder,
                             arm.command_period_s)
    sensors = station.diagram.GetSubsystemByName("sensors")
    guard = builder.AddNamedSystem("safety_stop", SafetyStop(
        scenario.safety, arm.command_period_s, active_after_s=scenario.station.sensor.tare_time_s,
        full_scale=sensors.full_scale))
    for name in ("wrench_measured", "wrench_saturated"):
        builder.Connect(station.diagram.GetOutputPort(name), guard.GetInputPort(name))
    diagram = builder.Build()

    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    station.set_initial_state(context, seed)  # arm on the guide, beam unloaded, noise seeded
    if meshcat is not None:
        meshcat.StartRecording(set_visualizations_while_recording=False)
    end = scenario.heuristic.max_duration_s if duration_s is None else duration_s
    controller_context = controller.GetMyContextFromRoot(context)
    guard_context = guard.GetMyContextFromRoot(context)
    while context.get_time() < end - 1e-9 and not controller.finished(controller_context):
        simulator.AdvanceTo(min(context.get_time() + 1.0, end))  # check once a second
        if guard.stop(guard_context) is not None:  # the safety stop ended the simulation
            break
    if meshcat is not None:
        meshcat.StopRecording()
        meshcat.PublishRecording()
    return logger.FindLog(context), station, controller, context, guard.stop(guard_context)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, help="simulated seconds (default: until done)")
    parser.add_argument("--meshcat", action="store_true", help="show the run in Meshcat")
    args = parser.parse_args()
    meshcat = StartMeshcat() if args.meshcat else None  # prints its URL
    log, station, controller, context, stop = run(args.duration, meshcat)
    f_z, f_x, t_y = log.data()[:, -1]
    counters = controller.counters(controller.GetMyContextFromRoot(context))
    print(f"t = {context.get_time():.1f} s: F_z {f_z:.2f} N, F_x {f_x:.2f} N, T_y {t_y:.3f} N m")
    print(f"{counters['iterations']} steps ({counters['increments']} increments, "
          f"{counters['corrections']} corrections); succeeded: {counters['succeeded']}")
    if stop is not None:
        print(f"safety stop at t = {stop['time_s']:.2f} s on {stop['channel']}: {stop['reason']}")
    if meshcat is not None:
        input("press Enter to quit ")


if __name__ == "__main__":
    main()
