"""Why the heuristic (Algorithm 2) needs about 88 iterations at about 1 N where the thesis's
needed 47.4 (Table 4.2): one heuristic trial at dz = DZ (default 1.16 mm, the cell nearest
1 N of Table 4.2 on the zero-tolerance world), instrumented per increment.

    python examples/heuristic_corrections.py [DZ_MM] [SEED ...]

For each seed: increments, torque and shear corrections, corrections per increment (the
thesis's Fig. 4.4: two to three), the mean change of F_z and T_y per increment and per
torque correction, and the net F_z gained per increment cycle (accepted point to accepted
point).  Then the workpiece model's prediction (``tool_frame_stiffness`` through the arm's
nominal compliance, ``ClampStation``): dF_z and dT_y per dz and per torque correction, and
the F_z per dz once T_y is corrected back to zero (the Schur complement), whose ratio to the
increment's is what an increment cycle keeps.
"""

import sys

import numpy as np

from drake_clamp.experiments.interaction import run_interaction
from drake_clamp.scenario import Scenario, with_overrides
from drake_clamp.station.beam import tool_frame_stiffness
from drake_clamp.station.station import MakeClampStation


def instrument(log):
    kinds, w, accepted = log.kinds, log.wrench, log.accepted
    change = {"increment": [], "torque_correction": [], "shear_correction": []}
    per_increment, cycles, last_accepted, count = [], [], 0, None
    for k in range(1, len(log)):
        change.setdefault(kinds[k], []).append(w[k] - w[k - 1])
        if kinds[k] == "increment":
            if count is not None:
                per_increment.append(count)
            count = 0
        elif count is not None:
            count += 1
        if accepted[k] and kinds[k] != "initial":
            cycles.append(w[k, 0] - w[last_accepted, 0])
            last_accepted = k
    if count is not None:
        per_increment.append(count)
    return change, np.array(per_increment), np.array(cycles)


def main(argv):
    dz = 1e-3 * float(argv[0]) if argv else 1.16e-3
    seeds = [int(s) for s in argv[1:]] or [0, 1]
    scenario = with_overrides(Scenario(), {"heuristic.increment_m": dz})
    eps = scenario.heuristic.correction_angle_rad
    print(f"heuristic, dz = {1e3 * dz:.2f} mm, eps = {eps} rad, bands |F_x| "
          f"{scenario.heuristic.shear_threshold_N} N, |T_y| {scenario.heuristic.torque_threshold_Nm} N m")
    for seed in seeds:
        result = run_interaction(scenario, "heuristic", seed=seed)
        s = result.summary
        change, per_increment, cycles = instrument(result.log)
        inc, tor = np.array(change["increment"]), np.array(change["torque_correction"])
        she = np.array(change["shear_correction"]) if change["shear_correction"] else np.zeros((0, 3))
        print(f"\nseed {seed}: N_i = {s.iterations} ({s.increments} increments, {len(tor)} torque "
              f"and {len(she)} shear corrections; {100 * s.corrections / s.iterations:.0f}% "
              f"corrections), final F_z {s.final_normal_force_N:.2f} N, {s.duration_s:.1f} s, "
              + ("succeeded" if s.succeeded else f"failed: {s.failure_reason}")
              + f"; peaks |F_x| {s.max_abs_shear_N:.1f} N, |T_y| {s.max_abs_torque_Nm:.2f} N m")
        print(f"  corrections per increment: mean {per_increment.mean():.2f}, histogram "
              f"{dict(zip(*np.unique(per_increment, return_counts=True)))}")
        print(f"  per increment:         dF_z {inc[:, 0].mean():+.3f} N, dF_x {inc[:, 1].mean():+.2f} N, "
              f"dT_y {inc[:, 2].mean():+.3f} N m (dF_z range {inc[:, 0].min():+.2f} .. {inc[:, 0].max():+.2f})")
        print(f"  per torque correction: dF_z {tor[:, 0].mean():+.3f} N, dF_x {tor[:, 1].mean():+.2f} N, "
              f"dT_y {np.abs(tor[:, 2]).mean():.3f} N m (|.|)")
        if len(she):
            print(f"  per shear correction:  dF_z {she[:, 0].mean():+.3f} N, |dF_x| {np.abs(she[:, 1]).mean():.2f} N")
        print(f"  net F_z per accepted point: {cycles.mean():+.3f} N; "
              f"F_z gained by increments {inc[:, 0].sum():.1f} N, given back by corrections "
              f"{-tor[:, 0].sum() - (she[:, 0].sum() if len(she) else 0):.1f} N")
    station = MakeClampStation(scenario.station)
    q0 = station.initial_joint_angles
    J = station.kinematics.jacobian(q0)
    K_wp = tool_frame_stiffness(scenario.station.beam, scenario.station.tool_location_m)
    C = J @ np.diag(1.0 / station.joint_stiffness_Nm_per_rad) @ J.T  # the arm's compliance
    K = np.linalg.solve(np.eye(3) + K_wp @ C, K_wp)  # commanded tool move -> wrench
    pinned = K[0, 0] - K[0, 2] * K[2, 0] / K[2, 2]
    print(f"\nmodel (Euler-Bernoulli guided tip, mount spring, the arm's joint compliance), per "
          f"dz = {1e3 * dz:.2f} mm: dF_z {K[0, 0] * dz:+.3f} N, dT_y {K[2, 0] * dz:+.3f} N m; "
          f"per torque correction of {eps} rad: dF_z {-np.sign(K[2, 0]) * K[0, 2] * eps:+.3f} N, "
          f"|dT_y| {K[2, 2] * eps:.3f} N m")
    print(f"  dF_z per dz with T_y corrected back to 0: {pinned * dz:+.3f} N, "
          f"{pinned / K[0, 0]:.2f} of the increment's")


if __name__ == "__main__":
    main(sys.argv[1:])
