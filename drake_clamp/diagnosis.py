"""Why a controlled interaction failed, in one actionable line: what stopped the run, what
its interaction log measured about the moves that led there, and the setting to change (or
why none would help).

The advice names scenario fields (``heuristic.increment_m``, ``station.tool_location_m``) and
choices in words (``STIFFNESS_CONTROLLER``), never command-line flags: the command line adds
the flag where one exists (``drake_clamp.cli.FLAGS``).  No Drake here: the trace and the
scenario are read, not built.

It sits just below the registry (``drake_clamp.methods``), whose interaction records carry
its ``explain_*`` functions, and above the scenario: at run time it imports numpy alone, and
it imports nothing from ``experiments`` even for its annotations (a run's trace is anything
shaped as ``TraceLike``, as ``experiments.runner.Trace`` is).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np

if TYPE_CHECKING:
    from drake_clamp.scenario import Scenario


class TraceLike(Protocol):
    """What the advice reads of a run's trace (``experiments.runner.Trace``): the sample
    times and a logged port's samples by its name (``trace["wrench_measured"]``)."""

    time_s: np.ndarray

    def __getitem__(self, port: str) -> np.ndarray: ...

# How the advice names the other controller (the command line adds its flag).
STIFFNESS_CONTROLLER = "the stiffness-based controller (Algorithm 3)"

_CHANNELS = ("F_z", "F_x", "T_y")
_UNITS = ("N", "N", "N m")
_SAFETY_CHANNEL = {"normal force over its safety limit": 0, "shear force over its safety limit": 1,
                   "torque over its safety limit": 2}


def _plural(n: int, word: str) -> str:
    return f"{n} {word}{'' if n == 1 else 's'}"


def _floor_to(x: float, step: float) -> float:
    return math.floor(x / step + 1e-9) * step


def _ceil_to(x: float, step: float) -> float:
    return math.ceil(x / step - 1e-9) * step


@dataclass(frozen=True)
class _Measured:
    """What the log and the trace measured about the moves before a stop."""

    head: str  # the reason, the counts and F_z against the target
    channel: int | None  # the channel over its safety limit (0 F_z, 1 F_x, 2 T_y), if one
    limits: tuple  # the safety limits of [F_z, F_x, T_y]
    deltas: dict  # kind of move -> the change of [F_z, F_x, T_y] across each such step
    w: np.ndarray  # [F_z, F_x, T_y] at each record
    dq: np.ndarray  # the move under way: the last command against the last record's
    trip: np.ndarray  # each channel's largest change since the last record (signed)
    theta_last: np.ndarray  # the joint angles at the last record


def _measure(reason: str, counters: dict, rows: list[dict], trace: TraceLike, command,
             scenario: Scenario, target_N: float) -> _Measured:
    """Measured from the interaction log: the change of [F_z, F_x, T_y] across each recorded
    step, by the kind of move; for a safety stop, the move under way (the controller's last
    command against the last record's) and its change up to the stop, from the trace."""
    w = np.array([[r["F_z_N"], r["F_x_N"], r["T_y_Nm"]] for r in rows])
    kinds = [r["kind"] for r in rows]
    deltas = {}
    for i in range(1, len(rows)):
        deltas.setdefault(kinds[i], []).append(w[i] - w[i - 1])
    last = rows[-1]
    theta_last = np.array([last[f"theta_{i}_rad"] for i in (1, 2, 3)])
    command_last = np.array([last[f"theta_cmd_{i}_rad"] for i in (1, 2, 3)])
    dq = np.asarray(command, dtype=float) - command_last
    after = trace["wrench_measured"][trace.time_s > last["time_s"] + 1e-9]
    trip = np.zeros(3)
    if len(after):  # the largest change of each channel since the last record (signed)
        change = after - w[-1]
        trip = change[np.argmax(np.abs(change), axis=0), [0, 1, 2]]
    head = (f"{reason} after {_plural(counters['increments'], 'increment')} and "
            f"{_plural(counters['corrections'], 'correction')} (F_z {round(w[-1, 0], 1) + 0.0:.1f} N of "
            f"{target_N:g} N)")
    safety = scenario.safety
    return _Measured(head, _SAFETY_CHANNEL.get(reason),
                     (safety.normal_N, safety.shear_N, safety.torque_Nm), deltas, w, dq, trip,
                     theta_last)


def explain_heuristic_failure(reason: str, counters: dict, rows: list[dict], trace: TraceLike,
                              command, scenario: Scenario) -> str:
    """One line on why a run of the heuristic (Algorithms 1/2, ``scenario.heuristic``)
    stopped: ``reason`` (the controller's), the controller's ``counters``, the log's
    ``rows``, the run's ``trace`` and the controller's last joint ``command``."""
    if not rows:
        return reason
    c = scenario.heuristic
    m = _measure(reason, counters, rows, trace, command, scenario, c.target_normal_force_N)
    return _explain_heuristic(m.head, reason, m.channel, c, m.limits, m.deltas, m.w, m.dq,
                              m.trip, trace.station.kinematics.jacobian(m.theta_last),
                              scenario.station.arm.min_joint_move_rad, counters)


def explain_stiffness_failure(reason: str, counters: dict, rows: list[dict], trace: TraceLike,
                              command, scenario: Scenario) -> str:
    """One line on why a run of the stiffness-based controller (Algorithm 3,
    ``scenario.stiffness``) stopped; the arguments as ``explain_heuristic_failure``'s."""
    if not rows:
        return reason
    c = scenario.stiffness
    m = _measure(reason, counters, rows, trace, command, scenario, c.target_normal_force_N)
    return _explain_stiffness(m.head, reason, m.channel, c, m.limits, m.deltas, m.w, m.dq,
                              m.trip, counters, scenario.station.arm.min_joint_move_rad)


def _steps_text(changes: np.ndarray, channels=(0, 1, 2)) -> str:
    """'F_z by +10.1 N, F_x by -1.9 N and T_y by -2.01 N m' (the largest change of each)."""
    worst = changes[np.argmax(np.abs(changes), axis=0), [0, 1, 2]]
    parts = [f"{_CHANNELS[k]} by {worst[k]:+.{2 if k == 2 else 1}f} {_UNITS[k]}" for k in channels]
    return ", ".join(parts[:-1]) + " and " + parts[-1] if len(parts) > 1 else parts[0]


def _band_advice(name: str, step: float, threshold: float, limit: float, unit: str,
                 field: str) -> str | None:
    """When one correction moves a channel by more than its band is wide (2 x threshold), the
    corrections overshoot and limit-cycle (thesis 4.1.2): the threshold must be at least half
    a correction's step (with 10% margin), and below the safety limit."""
    if step <= 2 * threshold:
        return None
    needed = _ceil_to(0.55 * step, 0.01)
    text = (f"each {name} moves {unit[0]} by {step:.2f} {unit[1]}, more than the "
            f"+/-{threshold:g} {unit[1]} band is wide, so the corrections overshoot it")
    if needed < limit:
        return text + f"; try {field} >= {needed:g} (thesis 4.1.2)"
    return (text + f", and no band below the {limit:g} {unit[1]} safety limit would hold it: the "
            "workpiece is too stiff for the arm's minimum joint move; try a longer free length "
            "(station.tool_location_m) or a softer workpiece")


def _explain_heuristic(head, reason, channel, c, limits, deltas, w, dq, trip, J, min_move,
                       counters) -> str:
    move = J @ dq  # the move under way, in the tool frame [dz, dx, dtheta_y]
    moving = ("increment" if abs(move[0]) >= 0.5 * c.increment_m else
              "shear_correction" if abs(move[1]) >= 0.5 * c.correction_distance_m else
              "torque_correction" if abs(move[2]) >= 0.5 * c.correction_angle_rad else None)
    torque_steps = np.abs([d[2] for d in deltas.get("torque_correction", [])])
    shear_steps = np.abs([d[1] for d in deltas.get("shear_correction", [])])
    if moving == "torque_correction":
        torque_steps = np.append(torque_steps, abs(trip[2]))
    if moving == "shear_correction":
        shear_steps = np.append(shear_steps, abs(trip[1]))
    band = (_band_advice(f"{c.correction_angle_rad:g} rad torque correction",
                         float(np.median(torque_steps)), c.torque_threshold_Nm, limits[2],
                         ("T_y", "N m"), "heuristic.torque_threshold_Nm")
            if len(torque_steps) else None) or \
           (_band_advice(f"{1e3 * c.correction_distance_m:g} mm shear correction",
                         float(np.median(shear_steps)), c.shear_threshold_N, limits[1],
                         ("F_x", "N"), "heuristic.shear_threshold_N")
            if len(shear_steps) else None)
    dz_mm = 1e3 * c.increment_m
    if channel is not None and moving == "increment":
        increments = np.array(deltas.get("increment", []) + [trip])
        rise = float(np.max(np.abs(increments[:, channel])))
        start = (c.target_normal_force_N if channel == 0 else
                 c.shear_threshold_N if channel == 1 else c.torque_threshold_Nm)
        suggested = _floor_to(c.increment_m * (limits[channel] - start)
                              / (2 * max(rise, 1e-9)), 1e-4)
        # Below this increment no joint's share reaches the minimum move: the deadband holds
        # the increments back and lets them through together.
        per_m = np.abs(np.linalg.solve(J, [1.0, 0.0, 0.0]))
        lumped = min_move / float(np.max(per_m))
        text = f"{head}: a {dz_mm:g} mm increment changed {_steps_text(increments)}"
        if suggested >= lumped and suggested > 0:
            return text + f"; try heuristic.increment_m <= {suggested:.4g} ({1e3 * suggested:.1f} mm)"
        return (text + f"; a smaller heuristic.increment_m cannot help (below {1e3 * lumped:.1f} mm "
                f"the arm's {min_move:g} rad minimum joint move lumps increments together): the "
                "workpiece is too stiff for the heuristic here; try "
                f"{STIFFNESS_CONTROLLER}, a longer free length (station.tool_location_m) or "
                "a softer workpiece")
    if channel is not None and moving is not None:
        name = moving.replace("_", " ")
        text = f"{head}: a {name} changed {_steps_text(trip[None, :])}"
        return text + (f"; {band}" if band else
                       f"; try {STIFFNESS_CONTROLLER}, which corrects all channels in one "
                       "move")
    if band:
        return f"{head}: {band}"
    if reason.startswith(("no convergence", "not finished")) and w[-1, 0] > 0:
        steps = counters["iterations"]
        needed = int(_ceil_to(1.2 * steps * c.target_normal_force_N / w[-1, 0], 10))
        return f"{head}: try heuristic.max_steps >= {needed}"
    if FLOOR_REASON in reason:
        return f"{head}: {_floor_advice(w, 'a smaller heuristic.increment_m')}"
    return head


# The shared safety stop's reason when F_z falls below its floor after contact
# (``systems.safety``); not a channel over its limit, so it has advice of its own.
FLOOR_REASON = "fell below its floor"


def _floor_advice(w, smaller: str) -> str:
    """What to change when a run's F_z fell away after contact (the safety stop's floor)."""
    return (f"the moves took back the clamp force the run had built (F_z up to "
            f"{np.max(w[:, 0]):.2f} N before); try {smaller}, a longer free length "
            "(station.tool_location_m), or safety.normal_floor_N: 0 if the tool cannot lift "
            "off this workpiece")


def _explain_stiffness(head, reason, channel, c, limits, deltas, w, dq, trip, counters,
                       min_move) -> str:
    if reason.startswith("an initialization probe"):
        return reason
    moved = np.flatnonzero(np.abs(dq) > 1e-12)
    probing = counters["increments"] + counters["corrections"] == 0
    if channel is not None and probing and len(moved) == 1:
        joint = int(moved[0])
        rise = abs(trip[channel])
        text = (f"{reason} during the initialization probes: a {c.probe_move_rad:g} rad probe of "
                f"joint {joint + 1} changed {_CHANNELS[channel]} by {trip[channel]:+.2f} "
                f"{_UNITS[channel]} (limit {limits[channel]:g})")
        smaller = _floor_to(c.probe_move_rad * limits[channel] / (2 * max(rise, 1e-9)), 1e-4)
        if smaller >= min_move:
            return text + f"; try stiffness.probe_move_rad <= {smaller:g}"
        return (text + f": the arm's smallest move ({min_move:g} rad) already twists this workpiece "
                "past the safety limit; try a longer free length (station.tool_location_m) or a "
                "softer workpiece")
    # What the smallest move does here: the probes are single-joint moves of probe_move_rad.
    probes = np.abs(np.array(deltas.get("probe", []) or [np.zeros(3)]))
    probe_step = probes.max(axis=0)
    bands = (np.inf, 2 * c.shear_threshold_N, 2 * c.torque_threshold_Nm)
    coarse = [k for k in (1, 2) if probe_step[k] > bands[k]]

    def too_coarse(k):
        return (f"each probe ({c.probe_move_rad:g} rad of one joint) moved {_CHANNELS[k]} by up to "
                f"{probe_step[k]:.2f} {_UNITS[k]}, more than its +/-{bands[k] / 2:g} {_UNITS[k]} band "
                f"is wide: the arm's {min_move:g} rad minimum joint move is too coarse for this "
                "workpiece; try a longer free length (station.tool_location_m) or a softer workpiece")

    if channel is not None:
        if c.variant == "joint_by_joint":
            return (f"{head}: one joint's share of a move changed {_steps_text(trip[None, :])}; "
                    "try stiffness.variant: synchronized")
        text = f"{head}: a K^-1 move changed {_steps_text(trip[None, :])}"
        if coarse:
            return f"{text}; {too_coarse(channel if channel in coarse else coarse[0])}"
        if channel == 0:  # the move overshot the (capped) force target
            rise = abs(trip[0])
            smaller = _floor_to(c.normal_force_increment_N
                                * max(limits[0] - c.target_normal_force_N, 0.0)
                                / (2 * max(rise, 1e-9)), 0.05)
            if smaller >= 0.05:
                return text + f"; try stiffness.normal_force_increment_N <= {smaller:g}"
        estimate = "the probes' estimate of K" if c.filter == "elementwise" else \
            "the Kalman-filtered K (probes and every move since)"
        return (text + f" where it planned to bring F_x and T_y to zero: {estimate} did not "
                "predict this move; try a smaller stiffness.normal_force_increment_N, "
                f"stiffness.probes_per_joint > {c.probes_per_joint} or a longer free length "
                "(station.tool_location_m)")
    if reason.startswith(("no convergence", "not finished")):
        changes = np.array(deltas.get("correction", []) or [np.zeros(3)])
        over = [k for k, thr in ((1, c.shear_threshold_N), (2, c.torque_threshold_Nm))
                if np.max(np.abs(w[-10:, k])) > thr]
        if counters["corrections"] > counters["increments"] and over:
            k = over[0]
            if k in coarse:
                return f"{head}: {too_coarse(k)}"
            return (f"{head}: the corrections left |{_CHANNELS[k]}| "
                    f"up to {np.max(np.abs(w[-10:, k])):.2f} {_UNITS[k]} outside its "
                    f"{(c.shear_threshold_N, c.torque_threshold_Nm)[k - 1]:g} {_UNITS[k]} band "
                    f"(each moved it by up to {np.max(np.abs(changes[:, k])):.2f} {_UNITS[k]}); "
                    "try a lower target or a shorter free length (station.tool_location_m)")
        if w[-1, 0] > 0:
            needed = int(_ceil_to(1.2 * counters["iterations"] * c.target_normal_force_N / w[-1, 0], 10))
            return f"{head}: try stiffness.max_steps >= {needed}"
    if FLOOR_REASON in reason:
        return f"{head}: {_floor_advice(w, 'a smaller stiffness.normal_force_increment_N')}"
    return head
