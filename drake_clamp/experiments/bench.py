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

``cost_breakdown`` gives wall milliseconds per simulated second of one more closed-loop
run: the plant (from the bare run), each Python LeafSystem's periodic updates, timed in the
run (``timed_updates``; a system's time includes the plant outputs that it reads), and the
rest (the Simulator's event handling, the C++ loggers and sources, and any plant work
that the bare run does not do); and each part's share of the total (``fraction``).  The
summary records the machine's one-minute load average before and after (``load_average``):
on a shared machine every figure moves with it.

The spatial station (``station.kind: spatial``, issue 22 item 6; docs/spatial.md, "Speed")
runs the same three runs and breakdown in the same process, each run right after its planar
counterpart, so that the ratios ``spatial_to_planar_cost_ratio`` (planar real-time factor /
spatial) compare runs made under the same load.  Its bare plant is ``MakeSpatialBarePlant``;
its scripted push moves ``SPATIAL_PUSH_DISTANCE_M`` along the tool (the panel is about ten
times as stiff as the beam at 415 mm: about 13 N); its closed loop is ``NormalForcePush``
on six joints at ``SPATIAL_FORCE_PUSH_GAIN_M_PER_N`` (a loop gain per period near the
planar one's; at the planar gain the loop goes unstable on the panel).

The benchmark's runs run without the safety stop (``WITHOUT_SAFETY_STOP``, which
``drake-clamp bench`` prints): it measures what a whole run of ``duration_s`` costs, and
the spatial push and closed loop pass the Mini45's 5 N m T_z range (the sensor's reading is
clipped there, the run carried on), which would end them early (at 3.4 s and 0.54 s of
10 s).
"""

from __future__ import annotations

import os
import platform
import statistics
import time
from contextlib import contextmanager
from dataclasses import dataclass, replace

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import TrajectorySource

from drake_clamp.experiments.push import push_command, run_push
from drake_clamp.experiments.results import Result
from drake_clamp.experiments.runner import Trace, run_station
from drake_clamp.scenario import PushConfig, Scenario, StationConfig
from drake_clamp.station.devices import ArmInterface, StationSensors
from drake_clamp.station.kinds import PLANAR, SPATIAL, station_kind
from drake_clamp.systems.force_push import NormalForcePush, add_force_push

# The Python LeafSystems of the closed loop and their periodic update methods.
TIMED_CALLBACKS = {"arm_interface": (ArmInterface, ("_update",)),
                   "sensors": (StationSensors, ("_update_encoders", "_update_wrench")),
                   "controller": (NormalForcePush, ("_update",))}


COST_UNIT = "wall ms per simulated s"

# The spatial station's scripted push (m along the tool) and closed-loop gain (m/N).
SPATIAL_PUSH_DISTANCE_M = 0.002
WITHOUT_SAFETY_STOP = ("the benchmark's runs run without the safety stop (limits and the "
                       "sensor's saturation): it measures the cost of a whole run, and the "
                       "spatial push and closed loop pass the Mini45's 5 N m T_z range, which "
                       "would end them early")
SPATIAL_FORCE_PUSH_GAIN_M_PER_N = 1e-5
PLANAR_FORCE_PUSH_GAIN_M_PER_N = 2e-4  # NormalForcePush's default
# The runs' names in ``spatial_to_planar_cost_ratio``.
RUNS = ("bare_plant", "station", "closed_loop")


@dataclass(frozen=True)
class CostBreakdown(Result):
    """Where one closed-loop run's wall time goes, in wall ms per simulated s: the
    ``total``, the ``plant`` (from the bare run), each timed Python LeafSystem's updates
    (``python_ms``, by the names of ``TIMED_CALLBACKS``) and the rest
    (``simulator_and_loggers_ms``).  The JSON names each part without ``_ms`` and gives the
    ``unit``."""

    total_ms: float
    plant_ms: float
    python_ms: dict[str, float]
    simulator_and_loggers_ms: float

    def parts(self) -> list[tuple[str, float]]:
        """(name, wall ms per simulated s) of the total and each part, in order."""
        return [("total", self.total_ms), ("plant", self.plant_ms), *self.python_ms.items(),
                ("simulator_and_loggers", self.simulator_and_loggers_ms)]

    def fractions(self) -> dict[str, float]:
        """Each part's share of the total (the parts sum to 1; the remainder can come out
        negative when the machine's load changes between the runs)."""
        return {name: ms / self.total_ms for name, ms in self.parts()[1:]}

    def as_dict(self) -> dict:
        return {"unit": COST_UNIT, **dict(self.parts()), "fraction": self.fractions()}


@dataclass(frozen=True)
class StationSpeed(Result):
    """One station's figures in the benchmark, the planar (``BenchSummary``) and the spatial
    (``SpatialBench``) under the same names: median real-time factors (simulated s per wall
    s) of the bare plant, the station under the scripted push and the closed loop; the
    closed loop's and the station's cost ratios to the bare plant; the ``cost_breakdown``;
    the closed loop's final true F_z (N, tool frame).  The JSON also gives the closed loop's
    figures under issue 30's names: ``closed_loop_rtf`` (its real-time factor) and
    ``closed_loop_to_bare_cost_ratio`` (its cost per simulated s over the bare plant's)."""

    realtime_factor_bare_plant: float
    realtime_factor_station: float
    realtime_factor_closed_loop: float
    closed_loop_cost_ratio: float
    station_cost_ratio: float
    cost_breakdown: CostBreakdown
    closed_loop_final_normal_force_N: float

    def as_dict(self) -> dict:
        return {**super().as_dict(), "cost_breakdown": self.cost_breakdown.as_dict(),
                "closed_loop_rtf": self.realtime_factor_closed_loop,
                "closed_loop_to_bare_cost_ratio": self.closed_loop_cost_ratio}


@dataclass(frozen=True)
class SpatialBench(StationSpeed):
    """The spatial station's figures in the benchmark (``benchmark``'s ``spatial``): the
    ``StationSpeed`` ones, its scripted push moving ``push_distance_m`` along the tool and
    its closed loop ``NormalForcePush`` on six joints at ``force_push_gain_m_per_N``; the
    ``workpiece`` (``panel`` or ``beam``), the ``joints`` and its plant's ``time_step_s``
    (``station.spatial.time_step_s``; the summary's own is the planar station's)."""

    workpiece: str
    joints: int
    time_step_s: float
    push_distance_m: float
    force_push_gain_m_per_N: float


@dataclass(frozen=True)
class BenchSummary(StationSpeed):
    """The benchmark (``benchmark``): the planar station's ``StationSpeed`` figures; what
    ran: ``simulated_s`` (s) each, ``repeats``, the plant's ``time_step_s`` and the arm's
    ``command_period_s`` (s), ``beam_links``; the ``machine`` and its one-minute
    ``load_average`` before and after the benchmark (``os.getloadavg``: the machine may be
    shared, and every figure moves with it).  Then the spatial station's
    figures, measured in the same run (``spatial``, a ``SpatialBench``), and
    ``spatial_to_planar_cost_ratio``: per run (``RUNS``) the planar real-time factor over
    the spatial one (above 1: the spatial station costs more)."""

    simulated_s: float
    repeats: int
    time_step_s: float
    command_period_s: float
    beam_links: int
    machine: str
    load_average: dict[str, float]
    spatial: SpatialBench
    spatial_to_planar_cost_ratio: dict[str, float]

    def as_dict(self) -> dict:
        return {**super().as_dict(), "spatial": self.spatial.as_dict()}


def run_closed_loop(config: StationConfig, duration_s: float, start_s: float,
                    target_N: float = 10.0,
                    gain_m_per_N: float = PLANAR_FORCE_PUSH_GAIN_M_PER_N) -> Trace:
    """The station (planar or spatial) with the NormalForcePush controller in the loop."""

    return run_station(config, lambda builder, station: add_force_push(
        builder, station, target_N, start_s, gain_m_per_N), duration_s, saturation_stop=False)


def run_bare_plant(config: StationConfig, push: PushConfig) -> float:
    """Simulates the bare plant through the scripted push's joint motion (the command fed
    straight to the servos' set-point, position and velocity); returns the wall time (s).
    The bare plant of the station's kind (``station_kind(config).make_bare_plant``:
    ``MakeBarePlant`` or ``MakeSpatialBarePlant``)."""
    bare = station_kind(config).make_bare_plant(config)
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


@contextmanager
def timed_updates(callbacks: dict[str, tuple[type, tuple[str, ...]]]):
    """Within the block, the named update methods of each class add their wall time to a
    total per name (s); yields the totals.  Patched on the class before the systems are
    built (a LeafSystem binds its update callbacks when it declares them), restored after.
    A callback's time includes the input ports it evaluates (for the sensors: the plant's
    reaction forces)."""
    totals = {name: 0.0 for name in callbacks}
    originals = []
    for name, (cls, methods) in callbacks.items():
        for method in methods:
            original = getattr(cls, method)
            originals.append((cls, method, original))

            def timed(self, *args, _original=original, _name=name):
                start = time.perf_counter()
                try:
                    return _original(self, *args)
                finally:
                    totals[_name] += time.perf_counter() - start
            setattr(cls, method, timed)
    try:
        yield totals
    finally:
        for cls, method, original in originals:
            setattr(cls, method, original)


@dataclass(frozen=True)
class _Kind:
    """One station's runs in ``benchmark``: its config, push and closed-loop gain."""

    config: StationConfig
    push: PushConfig
    gain_m_per_N: float

    @property
    def normal_axis(self) -> int:
        """F_z's index in its wrench."""
        return station_kind(self.config).normal_axis


def _median_figures(kind: _Kind, duration_s: float, start_s: float, bare_walls, station_runs,
                    loop_runs) -> dict:
    """The figures that ``BenchSummary`` and ``SpatialBench`` share, by field name, of one
    station's runs, with one more closed-loop run timed for the breakdown."""
    bare_rtf = duration_s / statistics.median(bare_walls)
    station_rtf = statistics.median(t.realtime_factor for t in station_runs)
    loop_rtf = statistics.median(t.realtime_factor for t in loop_runs)
    final = loop_runs[-1]
    if not np.all(np.isfinite(final["wrench_true"])):
        raise RuntimeError(f"the closed-loop benchmark run diverged "
                           f"({station_kind(kind.config).name})")
    # One more closed-loop run with the Python systems' updates timed (not one of the
    # runs above, so that the timing's own small cost stays out of the real-time factors).
    with timed_updates(TIMED_CALLBACKS) as python_s:
        timed = run_closed_loop(kind.config, duration_s, start_s, gain_m_per_N=kind.gain_m_per_N)
    python_ms = {name: 1e3 * seconds / duration_s for name, seconds in python_s.items()}
    plant_ms = 1e3 / bare_rtf
    total_ms = 1e3 * timed.wall_s / duration_s
    return dict(
        realtime_factor_bare_plant=bare_rtf,
        realtime_factor_station=station_rtf,
        realtime_factor_closed_loop=loop_rtf,
        closed_loop_cost_ratio=bare_rtf / loop_rtf,
        station_cost_ratio=bare_rtf / station_rtf,
        cost_breakdown=CostBreakdown(total_ms, plant_ms, python_ms,
                                     total_ms - plant_ms - sum(python_ms.values())),
        closed_loop_final_normal_force_N=float(final["wrench_true"][-1, kind.normal_axis]))


def benchmark(scenario: Scenario, duration_s: float = 10.0, repeats: int = 3) -> BenchSummary:
    """Median real-time factors over ``repeats`` runs of ``duration_s`` simulated seconds
    each (the push starts at ``push.start_s``) and the cost breakdown (see the module), of
    the planar station and, run by run beside it, of the spatial one (``scenario.station``
    with ``kind`` planar, then spatial: its ``spatial`` section chooses the workpiece)."""
    planar_config = replace(scenario.station, kind=PLANAR.name)
    push = PushConfig(start_s=scenario.push.start_s, duration_s=duration_s * 0.6,
                      hold_s=duration_s * 0.4 - scenario.push.start_s)
    kinds = (_Kind(planar_config, push, PLANAR_FORCE_PUSH_GAIN_M_PER_N),
             _Kind(replace(scenario.station, kind=SPATIAL.name),
                   replace(push, distance_m=SPATIAL_PUSH_DISTANCE_M),
                   SPATIAL_FORCE_PUSH_GAIN_M_PER_N))
    start_s = scenario.push.start_s
    load_before = os.getloadavg()[0]
    runs = [([], [], []) for _ in kinds]
    # Each run right after its counterpart on the other station, under the same load.
    for _ in range(repeats):
        for kind, (bare_walls, _, _) in zip(kinds, runs):
            bare_walls.append(run_bare_plant(kind.config, kind.push))
        for kind, (_, station_runs, _) in zip(kinds, runs):
            station_runs.append(run_push(kind.config, kind.push, saturation_stop=False))
        for kind, (_, _, loop_runs) in zip(kinds, runs):
            loop_runs.append(run_closed_loop(kind.config, duration_s, start_s,
                                             gain_m_per_N=kind.gain_m_per_N))
    planar, spatial = (_median_figures(kind, duration_s, start_s, *kind_runs)
                       for kind, kind_runs in zip(kinds, runs))
    config = planar_config
    return BenchSummary(
        **planar,
        simulated_s=duration_s,
        repeats=repeats,
        time_step_s=config.time_step_s,
        command_period_s=config.arm.command_period_s,
        beam_links=config.beam.num_links,
        machine=f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}",
        load_average={"before": load_before, "after": os.getloadavg()[0]},
        spatial=SpatialBench(
            **spatial,
            workpiece=kinds[1].config.spatial.workpiece,
            joints=SPATIAL.joints,
            time_step_s=kinds[1].config.spatial.time_step_s,
            push_distance_m=SPATIAL_PUSH_DISTANCE_M,
            force_push_gain_m_per_N=SPATIAL_FORCE_PUSH_GAIN_M_PER_N),
        spatial_to_planar_cost_ratio={
            run: planar[name] / spatial[name] for run, name in zip(RUNS, (
                "realtime_factor_bare_plant", "realtime_factor_station",
                "realtime_factor_closed_loop"))})
