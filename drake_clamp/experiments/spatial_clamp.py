"""One stiffness-based clamp on the spatial station (``systems.spatial_stiffness``), run
until the controller finishes, and its figures."""

from __future__ import annotations

import numpy as np

from drake_clamp.experiments.runner import run_station
from drake_clamp.scenario import SafetyConfig
from drake_clamp.systems.spatial_stiffness import (SpatialStiffnessConfig,
                                                   add_spatial_stiffness_controller)

_SHEAR_AND_TORQUES = [0, 1, 3, 4]  # F_x, F_y, T_x, T_y (T_z is free)


def run_spatial_clamp(station_config, config: SpatialStiffnessConfig = SpatialStiffnessConfig(),
                      max_duration_s: float = 200.0, safety: SafetyConfig = SafetyConfig()) -> dict:
    """Runs the controller on the spatial station of ``station_config`` (a ``StationConfig``
    with ``kind: spatial``) until it finishes (or ``max_duration_s`` of simulated time) and
    summarizes: the counters, the final wrench [F_x, F_y, F_z, T_x, T_y, T_z] (N, N m, tool
    frame), the largest |F_x|, |F_y|, |T_x|, |T_y| over the settled points after the probes
    (``max_abs_after_probes``) and over all of them (``max_abs_all``), the duration (s,
    simulated, from the start), the wall time (s), the settled points and the final K.
    ``safety``: the shared safety stop's limits (the scenario's ``safety``), for the
    controller and the run alike."""
    held = {}

    def add_commander(builder, station):
        held["controller"] = add_spatial_stiffness_controller(builder, station, config,
                                                              safety=safety)

    def finished(root_context, _handles=None):
        controller = held["controller"]
        return controller.finished(controller.GetMyContextFromRoot(root_context))

    trace = run_station(station_config, add_commander, max_duration_s, stop=finished,
                        check_period_s=1.0, safety=safety)
    controller = held["controller"]
    controller_context = controller.GetMyContextFromRoot(trace.context)
    times, kinds, W = controller.settled_points(controller_context)
    after = W[kinds == 2] if np.any(kinds == 2) else np.zeros((1, 6))
    final = trace["wrench_measured"][-1]
    return {**controller.counters(controller_context),
            "final_wrench": final.tolist(),
            "final_F_z_N": float(W[-1, 2]) if len(W) else float(final[2]),
            "max_abs_after_probes": np.max(np.abs(after[:, _SHEAR_AND_TORQUES]), axis=0).tolist(),
            "max_abs_all": np.max(np.abs(W[:, _SHEAR_AND_TORQUES]), axis=0).tolist(),
            "duration_s": float(trace.context.get_time() - config.start_s),
            "wall_s": trace.wall_s, "settled": (times, kinds, W),
            "stiffness": controller.stiffness(controller_context)}
