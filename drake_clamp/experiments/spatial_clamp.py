"""One stiffness-based clamp on the spatial station (``systems.spatial_stiffness``), run
until the controller finishes, and its figures (``SpatialClampResult``)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from drake_clamp.experiments.results import Result
from drake_clamp.experiments.runner import run_station
from drake_clamp.learning.record import StepKind
from drake_clamp.scenario import SafetyConfig, SpatialClampConfig
from drake_clamp.systems.spatial_stiffness import add_spatial_stiffness_controller

_SHEAR_AND_TORQUES = [0, 1, 3, 4]  # F_x, F_y, T_x, T_y (T_z is free)


@dataclass(frozen=True)
class ClampCounters(Result):
    """The spatial clamp's counters (``SpatialStiffnessController.counters``; the drill's
    JSON carries them as ``clamp``)."""

    succeeded: bool
    failure_reason: str
    iterations: int
    increments: int
    corrections: int
    probes: int
    filter_updates: int


@dataclass(frozen=True)
class SpatialClampResult(ClampCounters):
    """A spatial clamp's counters (``ClampCounters``) and figures: the final wrench
    ``final_wrench`` [F_x, F_y, F_z, T_x, T_y, T_z] (N, N m, tool frame, measured), the
    last settled F_z (``final_F_z_N``), the largest |F_x|, |F_y|, |T_x|, |T_y| over the
    settled points after the probes (``max_abs_after_probes``) and over all of them
    (``max_abs_all``), the duration (s, simulated, from the start), the wall time (s), the
    final K (``stiffness``, 6 x 6), the shared safety stop's ``stopped_on_safety``,
    ``safety_channel`` (the channel that stopped it, or None) and ``saturated_channels``
    (a stop the controller's own test does not make, on T_z, the normal floor or the
    sensor's saturation, is its ``failure_reason``) and, for plots and not in ``as_dict()``, the settled
    points (``settled``: t, kind, W as ``settled_points`` gives them)."""

    final_wrench: list
    final_F_z_N: float
    max_abs_after_probes: list
    max_abs_all: list
    duration_s: float
    wall_s: float
    stopped_on_safety: bool
    safety_channel: str | None
    saturated_channels: list
    stiffness: np.ndarray = field(repr=False)
    settled: tuple = field(repr=False)

    def as_dict(self) -> dict:
        d = super().as_dict()
        del d["settled"]
        d["stiffness"] = self.stiffness.tolist()
        return d


def run_spatial_clamp(station_config, config: SpatialClampConfig = SpatialClampConfig(),
                      max_duration_s: float = 200.0,
                      safety: SafetyConfig = SafetyConfig()) -> SpatialClampResult:
    """Runs the controller with ``config`` (the scenario's ``spatial_clamp`` section) on the
    spatial station of ``station_config`` (a ``StationConfig`` with ``kind: spatial``)
    on the arm's interface ``config.interface`` (default ``"velocity"``: each move streamed as
    joint velocities, ``systems.velocity_stream``) until it finishes (or ``max_duration_s``
    of simulated time) and summarizes it
    (``SpatialClampResult``).  ``safety``: the shared safety stop's limits (the scenario's
    ``safety``), for the controller and the run alike."""

    def add_commander(builder, station):
        return add_spatial_stiffness_controller(builder, station, config, safety=safety)

    def finished(root_context, controller) -> bool:
        return controller.finished(controller.GetMyContextFromRoot(root_context))

    trace = run_station(station_config, add_commander, max_duration_s, stop=finished,
                        check_period_s=1.0, safety=safety, interface=config.interface)
    controller = trace.handles
    controller_context = controller.GetMyContextFromRoot(trace.context)
    times, kinds, W = controller.settled_points(controller_context)
    moves = kinds != int(StepKind.PROBE)
    after = W[moves] if np.any(moves) else np.zeros((1, 6))
    final = trace["wrench_measured"][-1]
    counters = controller.counters(controller_context)
    if trace.stopped_on_safety and not counters["succeeded"] and not counters["failure_reason"]:
        counters["failure_reason"] = f"safety stop: {trace.safety_stop['reason']}"
    return SpatialClampResult(
        **counters, **trace.safety_keys(),
        final_wrench=final.tolist(),
        final_F_z_N=float(W[-1, 2]) if len(W) else float(final[2]),
        max_abs_after_probes=np.max(np.abs(after[:, _SHEAR_AND_TORQUES]), axis=0).tolist(),
        max_abs_all=np.max(np.abs(W[:, _SHEAR_AND_TORQUES]), axis=0).tolist(),
        duration_s=float(trace.context.get_time() - config.start_s),
        wall_s=trace.wall_s, stiffness=controller.stiffness(controller_context),
        settled=(times, kinds, W))
