"""Thesis chapter 4: the heuristic against the stiffness-based interaction (Table 4.2,
Figs. 4.3-4.6), and the threshold procedure of section 4.1.2.

Cells: each algorithm at six normal-force increments, ``trials`` seeded trials per cell (the
trials differ by the sensor noise seed).  The heuristic's dz is chosen per cell so that its
dF_z comes out near the thesis's 0.67 ... 1.62 N: a pilot run at the default dz measures the
mean dF_z per metre of dz.  N_i = increments + corrections (probes not counted), N_c = the
corrections' share of N_i in percent, both exactly as Table 4.2 defines them.
"""

from __future__ import annotations

import copy

import numpy as np
from joblib import Parallel, delayed
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from drake_clamp.experiments.interaction import run_interaction
from drake_clamp.learning.interaction_log import InteractionLog
from drake_clamp.scenario import Scenario
from drake_clamp.station.station import MakeClampStation

HEURISTIC_INCREMENTS_N = (0.67, 0.88, 1.03, 1.20, 1.35, 1.62)  # Table 4.2, without estimation
STIFFNESS_INCREMENTS_N = (0.5, 0.75, 1.00, 1.25, 1.50, 1.62)  # Table 4.2, with estimation
THRESHOLD_TRIALS = 5


def increment_force_changes(log: InteractionLog) -> np.ndarray:
    """dF_z of each forward increment of a heuristic log (N): the change from the accepted
    point to the record after the increment."""
    kinds, f_z = log.kinds, log.wrench[:, 0]
    return np.array([f_z[k] - f_z[k - 1] for k in range(1, len(log))
                     if kinds[k] == "increment" and log.accepted[k - 1]])


def trial(scenario: Scenario, algorithm: str, increment: float, seed: int) -> dict:
    """One trial: ``increment`` is dz (m) for the heuristic, dF_z (N) for the stiffness one."""
    scenario = copy.deepcopy(scenario)
    if algorithm == "heuristic":
        scenario.heuristic.increment_m = increment
    else:
        scenario.stiffness.normal_force_increment_N = increment
    result = run_interaction(scenario, algorithm, seed=seed)
    s = result.summary
    changes = increment_force_changes(result.log) if algorithm == "heuristic" else None
    return {"algorithm": algorithm, "seed": seed, "increment": increment,
            "normal_force_increment_N": float(np.mean(changes)) if algorithm == "heuristic"
            else increment,
            "iterations": s["iterations"], "corrections": s["corrections"],
            "correction_share_percent": 100.0 * s["corrections"] / max(s["iterations"], 1),
            "succeeded": s["succeeded"], "failure_reason": s["failure_reason"],
            "final_normal_force_N": s["final_normal_force_N"],
            "final_abs_shear_N": abs(result.log.wrench[-1, 1]),
            "final_abs_torque_Nm": abs(result.log.wrench[-1, 2]),
            "max_abs_shear_N": s["max_abs_shear_N"], "max_abs_torque_Nm": s["max_abs_torque_Nm"],
            "duration_s": s["duration_s"]}


def heuristic_force_gain_N_per_m(scenario: Scenario) -> float:
    """Mean dF_z per metre of dz, from one heuristic run at the scenario's dz."""
    result = run_interaction(scenario, "heuristic")
    return float(np.mean(increment_force_changes(result.log)) / scenario.heuristic.increment_m)


def campaign(scenario: Scenario, trials: int = 7, jobs: int = 2, progress=None) -> dict:
    """Table 4.2 in simulation: rows per algorithm and increment, and the iteration ratio."""
    progress = progress or (lambda line: print(line, flush=True))
    gain = heuristic_force_gain_N_per_m(scenario)
    cells = [("heuristic", target / gain, target) for target in HEURISTIC_INCREMENTS_N] + \
            [("stiffness", target, target) for target in STIFFNESS_INCREMENTS_N]
    tasks = [(algorithm, increment, target, seed)
             for algorithm, increment, target in cells for seed in range(trials)]
    progress(f"  pilot: heuristic dF_z per mm of dz = {1e-3 * gain:.3f} N/mm; "
             f"{len(tasks)} trials on {jobs} jobs")
    results = []
    runner = Parallel(n_jobs=jobs, return_as="generator")(
        delayed(trial)(scenario, algorithm, increment, seed)
        for algorithm, increment, _, seed in tasks)
    for done, (result, task) in enumerate(zip(runner, tasks), start=1):
        result["target_increment_N"] = task[2]
        results.append(result)
        if done % max(1, len(tasks) // 12) == 0 or done == len(tasks):
            progress(f"  [{done}/{len(tasks)}] trials done")
    rows = []
    for algorithm, _, target in cells:
        cell = [r for r in results if r["algorithm"] == algorithm and r["target_increment_N"] == target]
        rows.append(_row(algorithm, target, cell))
    ratio = _ratio_at_1N(rows)
    return {"rows": rows, "iteration_ratio_at_1N": ratio, "trials_per_cell": trials,
            "heuristic_force_gain_N_per_mm": 1e-3 * gain, "trials": results}


def _row(algorithm: str, target: float, cell: list[dict]) -> dict:
    def stat(key):
        values = np.array([r[key] for r in cell], dtype=float)
        return float(values.mean()), float(values.std(ddof=1)) if len(values) > 1 else 0.0

    n_mean, n_std = stat("iterations")
    c_mean, c_std = stat("correction_share_percent")
    f_mean, f_std = stat("normal_force_increment_N")
    return {"algorithm": algorithm, "target_increment_N": target,
            "normal_force_increment_N": f_mean, "normal_force_increment_std_N": f_std,
            "iterations_mean": n_mean, "iterations_std": n_std,
            "correction_share_percent_mean": c_mean, "correction_share_percent_std": c_std,
            "final_normal_force_N_mean": stat("final_normal_force_N")[0],
            "max_abs_shear_N_mean": stat("max_abs_shear_N")[0],
            "max_abs_torque_Nm_mean": stat("max_abs_torque_Nm")[0],
            "trials": len(cell), "all_succeeded": all(r["succeeded"] for r in cell),
            "failures": sorted({r["failure_reason"] for r in cell if not r["succeeded"]})}


def _ratio_at_1N(rows: list[dict]) -> float:
    def nearest(algorithm):
        candidates = [r for r in rows if r["algorithm"] == algorithm]
        return min(candidates, key=lambda r: abs(r["normal_force_increment_N"] - 1.0))
    return nearest("heuristic")["iterations_mean"] / nearest("stiffness")["iterations_mean"]


def table_markdown(summary: dict) -> str:
    """Table 4.2 as Markdown."""
    lines = ["| algorithm | dF_z (N) | N_i | N_c (% of N_i) | final F_z (N) | max abs F_x (N) | "
             "max abs T_y (N m) | trials | all succeeded |", "|---|---|---|---|---|---|---|---|---|"]
    for r in summary["rows"]:
        increment = (f"{r['normal_force_increment_N']:.2f} ± {r['normal_force_increment_std_N']:.2f}"
                     if r["algorithm"] == "heuristic" else f"{r['normal_force_increment_N']:.2f}")
        lines.append(
            f"| {r['algorithm']} | {increment} | {r['iterations_mean']:.2f} ± {r['iterations_std']:.2f} | "
            f"{r['correction_share_percent_mean']:.1f} ± {r['correction_share_percent_std']:.1f} | "
            f"{r['final_normal_force_N_mean']:.2f} | {r['max_abs_shear_N_mean']:.1f} | "
            f"{r['max_abs_torque_Nm_mean']:.3f} | {r['trials']} | {r['all_succeeded']} |")
    return "\n".join(lines)


def threshold_procedure(scenario: Scenario, trials: int = THRESHOLD_TRIALS,
                        settle_s: float = 1.5) -> dict:
    """Section 4.1.2: move each joint by the smallest command from the initial pose (and
    back), and average the resulting |F_x| and |T_y| over ``trials`` seeded trials.

    Returns per-joint means and the thresholds: the largest per-joint mean, so that after
    any single minimum move a correction can land inside the band."""
    eps = scenario.station.arm.min_joint_move_rad
    station_cfg = scenario.station
    shear = np.zeros((trials, 3))
    torque = np.zeros((trials, 3))
    for k in range(trials):
        builder = DiagramBuilder()
        station = MakeClampStation(station_cfg)
        builder.AddNamedSystem("station", station.diagram)
        q0 = station.initial_joint_angles
        start = station_cfg.sensor.tare_time_s + 0.2
        times, knots = [0.0], [q0]
        for i in range(3):
            moved = q0.copy()
            moved[i] += eps
            t = start + 2 * i * settle_s
            times += [t, t + settle_s]
            knots += [moved, q0]
        times.append(times[-1] + settle_s)
        knots.append(q0)
        source = builder.AddNamedSystem("probe_moves", TrajectorySource(
            PiecewisePolynomial.ZeroOrderHold(times, np.column_stack(knots))))
        builder.Connect(source.get_output_port(), station.diagram.GetInputPort("joint_position_command"))
        logger = LogVectorOutput(station.diagram.GetOutputPort("wrench_measured"), builder,
                                 station_cfg.arm.command_period_s)
        diagram = builder.Build()
        simulator = Simulator(diagram)
        station.set_initial_state(simulator.get_mutable_context(), seed=station_cfg.sensor.seed + k)
        simulator.AdvanceTo(times[-1])
        log = logger.FindLog(simulator.get_context())
        t, w = log.sample_times(), log.data().T
        for i in range(3):
            before = w[np.argmin(np.abs(t - (start + 2 * i * settle_s - 0.02)))]
            after = w[np.argmin(np.abs(t - (start + (2 * i + 1) * settle_s - 0.02)))]
            shear[k, i] = abs(after[1] - before[1])
            torque[k, i] = abs(after[2] - before[2])
    return {"per_joint_shear_N": shear.mean(axis=0).tolist(),
            "per_joint_torque_Nm": torque.mean(axis=0).tolist(),
            "shear_threshold_N": float(shear.mean(axis=0).max()),
            "torque_threshold_Nm": float(torque.mean(axis=0).max()),
            "trials": trials, "thesis_shear_threshold_N": 7.5, "thesis_torque_threshold_Nm": 0.15}


def run_compare(scenario: Scenario, out, trials: int = 7, jobs: int = 2) -> dict:
    """``drake-clamp compare-stiffness``: the campaign, Table 4.2 (Markdown and JSON), the
    threshold procedure, and Figs. 4.3-4.6 in ``out``."""
    from drake_clamp.report import plot_campaign, plot_wrench, prepare_report_dir, write_json

    out = prepare_report_dir(out)
    print("threshold procedure (section 4.1.2): each joint moved by the smallest command, "
          f"{THRESHOLD_TRIALS} trials ...", flush=True)
    thresholds = threshold_procedure(scenario)
    print(f"  thresholds: |F_x| {thresholds['shear_threshold_N']:.2f} N (thesis 7.5), "
          f"|T_y| {thresholds['torque_threshold_Nm']:.3f} N m (thesis 0.15)")
    print(f"campaign: 2 algorithms x 6 increments x {trials} trials ...", flush=True)
    summary = campaign(scenario, trials, jobs)
    summary["thresholds"] = thresholds
    plot_campaign(summary, "iterations", "iterations N_i", out / "iterations.png",
                  "Iterations to reach 10 N (Fig. 4.3)")
    plot_campaign(summary, "correction_share_percent", "correction steps N_c (% of N_i)",
                  out / "correction_share.png", "Share of correction steps (Fig. 4.6)")
    for algorithm, figure in (("heuristic", "4.4"), ("stiffness", "4.5")):
        row = min((r for r in summary["rows"] if r["algorithm"] == algorithm),
                  key=lambda r: abs(r["normal_force_increment_N"] - 1.0))
        cell = [t for t in summary["trials"] if t["algorithm"] == algorithm
                and t["target_increment_N"] == row["target_increment_N"]]
        closest = min(cell, key=lambda t: abs(t["iterations"] - row["iterations_mean"]))
        config = copy.deepcopy(scenario)
        if algorithm == "heuristic":
            config.heuristic.increment_m = closest["increment"]
        else:
            config.stiffness.normal_force_increment_N = closest["increment"]
        result = run_interaction(config, algorithm, seed=closest["seed"])
        c = config.heuristic if algorithm == "heuristic" else config.stiffness
        plot_wrench(result.trace, out / f"trial_{algorithm}.png",
                    f"Fig. {figure}: {algorithm}, dF_z = {row['normal_force_increment_N']:.2f} N, "
                    f"N_i = {closest['iterations']} (trial closest to the mean)",
                    bands=[c.target_normal_force_N, c.shear_threshold_N, c.torque_threshold_Nm],
                    log=result.log)
    (out / "table_4_2.md").write_text(table_markdown(summary) + "\n")
    public = {k: v for k, v in summary.items() if k != "trials"}
    write_json(out / "compare_stiffness.json", public)
    print(table_markdown(summary))
    print(f"iteration ratio at 1 N (heuristic / stiffness): {summary['iteration_ratio_at_1N']:.2f}")
    return public
