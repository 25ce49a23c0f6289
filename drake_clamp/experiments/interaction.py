"""One controlled interaction on the station: the heuristic (Algorithms 1/2) or the
stiffness-based controller with its estimator (Algorithm 3), run until it finishes, with its
interaction log and summary."""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np
from pydrake.systems.primitives import LogVectorOutput

from drake_clamp.experiments.runner import Trace, run_station
from drake_clamp.learning.interaction_log import InteractionLog, rows_to_log
from drake_clamp.scenario import Scenario
from drake_clamp.systems.heuristic import HeuristicInteractionController
from drake_clamp.systems.records import records_from_samples
from drake_clamp.systems.stiffness import StiffnessBasedController, StiffnessEstimator

ALGORITHMS = ("heuristic", "stiffness")


@dataclass
class InteractionResult:
    trace: Trace
    log: InteractionLog
    summary: dict


def run_interaction(scenario: Scenario, algorithm: str = "heuristic",
                    max_duration_s: float = 1500.0, meshcat=None,
                    seed: int | None = None) -> InteractionResult:
    """Runs ``algorithm`` at ``scenario.station.tool_location_m`` until it succeeds, fails or
    ``max_duration_s`` passes.  ``seed`` overrides the sensor noise seed."""
    if algorithm not in ALGORITHMS:
        raise ValueError(f"algorithm must be one of {ALGORITHMS} (got {algorithm!r})")
    station_cfg = scenario.station
    period = station_cfg.arm.command_period_s
    limits = station_cfg.arm.joint_velocity_limit_rad_per_s
    config = scenario.heuristic if algorithm == "heuristic" else scenario.stiffness
    held = {}

    def add_commander(builder, station):
        if algorithm == "heuristic":
            controller = builder.AddNamedSystem("controller", HeuristicInteractionController(
                station.kinematics, config, scenario.safety, limits, period))
        else:
            controller = builder.AddNamedSystem("controller", StiffnessBasedController(
                config, scenario.safety, limits, period))
            estimator = builder.AddNamedSystem("stiffness_estimator", StiffnessEstimator(
                controller.probe_records, config.min_measured_move_rad, config.variance_floor,
                period))
            builder.Connect(controller.GetOutputPort("record"), estimator.GetInputPort("record"))
            builder.Connect(estimator.GetOutputPort("stiffness_estimate"),
                            controller.GetInputPort("stiffness_estimate"))
            held["estimator"] = estimator
        builder.Connect(controller.GetOutputPort("joint_position_command"),
                        station.diagram.GetInputPort("joint_position_command"))
        for name in ("joint_position_measured", "wrench_measured"):
            builder.Connect(station.diagram.GetOutputPort(name), controller.GetInputPort(name))
        held["controller"] = controller
        held["records"] = LogVectorOutput(controller.GetOutputPort("record"), builder, period)

        def initialize(root_context):
            controller.initialize(controller.GetMyMutableContextFromRoot(root_context),
                                  station.initial_joint_angles)
        return initialize

    def finished(root_context):
        controller = held["controller"]
        return controller.finished(controller.GetMyContextFromRoot(root_context))

    trace = run_station(station_cfg, add_commander, max_duration_s, meshcat, seed=seed,
                        stop=finished, check_period_s=1.0, recording_fps=16)
    context = trace.extra["context"]
    controller = held["controller"]
    counters = controller.counters(controller.GetMyContextFromRoot(context))
    rows = records_from_samples(held["records"].FindLog(context).data().T,
                                station_cfg.tool_location_m)
    if not counters["succeeded"] and not counters["failure_reason"]:
        counters["failure_reason"] = f"not finished within {max_duration_s:.0f} s"
    measured = trace["wrench_measured"][trace.time_s >= config.start_s]
    summary = {"algorithm": algorithm, **counters,
               "duration_s": float(rows[-1]["time_s"] - config.start_s),
               "final_normal_force_N": float(rows[-1]["F_z_N"]),
               "max_abs_shear_N": float(np.max(np.abs(measured[:, 1]))),
               "max_abs_torque_Nm": float(np.max(np.abs(measured[:, 2]))),
               "recorded_steps": len(rows),
               "accepted_points": int(sum(r["accepted"] for r in rows)),
               "tool_location_m": station_cfg.tool_location_m}
    if "estimator" in held:
        estimator = held["estimator"]
        estimator_context = estimator.GetMyContextFromRoot(context)
        summary["stiffness_estimate"] = estimator.GetOutputPort("stiffness_estimate") \
            .Eval(estimator_context).reshape(3, 3).tolist()
        summary["stiffness_variance"] = estimator.GetOutputPort("stiffness_variance") \
            .Eval(estimator_context).reshape(3, 3).tolist()
    log = rows_to_log(rows, {"summary": summary, algorithm: copy.deepcopy(vars(config)),
                             "tool_location_m": station_cfg.tool_location_m})
    return InteractionResult(trace, log, summary)
