#!/usr/bin/env bash
# Regenerates every figure the README quotes, into one folder (default readme_figures/):
#   bash examples/readme_figures.sh [OUT]
# About 2.5 hours on 2 cores.  Each step's JSON (and report folder) is named after the
# README section that quotes it; nothing outside OUT is written.
set -euo pipefail
OUT=${1:-readme_figures}
HERE="$(cd "$(dirname "$0")/.." && pwd)"
mkdir -p "$OUT"
run() { echo "== $*"; "$@"; }

run drake-clamp calibrate --json "$OUT/calibrate.json"
run drake-clamp push --json "$OUT/push.json"
run drake-clamp bench --repeats 5 --json "$OUT/bench.json"
run python "$HERE/examples/discretization_study.py" > "$OUT/discretization.md"
# Chapter 3: learning at the defaults, the replays, and chapter 3's own thresholds (this
# run fails by design: exit status 1 is expected and reported in its JSON).
run drake-clamp learn --out "$OUT/chapter3" --json "$OUT/learn.json"
run drake-clamp reproduce --from "$OUT/chapter3" --json "$OUT/reproduce.json"
drake-clamp learn --config "$HERE/diagrams/heuristic_chapter3.yaml" --out "$OUT/chapter3_thesis_thresholds" \
    --json "$OUT/learn_chapter3_thresholds.json" || echo "(failed, as the README says)"
# Chapter 4: Table 4.2 for both placements of the joint sensor.
run drake-clamp compare-stiffness --out "$OUT/chapter4_link" --json "$OUT/compare_stiffness_link.json"
run drake-clamp compare-stiffness --config "$HERE/diagrams/joint_sensor_motor.yaml" \
    --out "$OUT/chapter4_motor" --json "$OUT/compare_stiffness_motor.json"
# Chapter 4: how the true K_m changes along a clamping (the filter's process noise).
run python "$HERE/examples/stiffness_drift.py" | tee "$OUT/stiffness_drift.md"
# Chapter 5, the latency table and the workpiece table.
run drake-clamp pose-map --out "$OUT/chapter5" --json "$OUT/pose_map.json"
run python "$HERE/examples/prior_mean_study.py" --truth "$OUT/chapter5/ground_truth.npz" \
    --json "$OUT/prior_mean_study.json"
# Against what practitioners use: admittance control, map + admittance, the time-optimal bound.
run drake-clamp compare-control --out "$OUT/control" --json "$OUT/compare_control.json"
run python "$HERE/examples/trial_spread.py" | tee "$OUT/trial_spread.txt"
run python "$HERE/examples/latency_sensitivity.py" --json "$OUT/latency.json"
# The arm and the sensor as their makers document them: each effect alone, the defaults, all.
run drake-clamp fidelity --out "$OUT/fidelity" --json "$OUT/fidelity.json"
run python "$HERE/examples/workpiece_range.py" --heuristic --out "$OUT/workpieces.md"
# With a real robot: the four commands on three stiffness logs.
run python "$HERE/examples/hardware_round_trip.py" | tee "$OUT/hardware_round_trip.txt"
# Chapter 5: a two-log map's largest predicted std at the midpoint, for each prior mean.
for x in 315 415; do
  run drake-clamp learn --algorithm stiffness --out "$OUT/midpoint/learn_$x" --set station.tool_location_m=0.$x \
      --set stiffness.target_normal_force_N=10 --set stiffness.normal_force_increment_N=0.5
done
for prior in loaded kinematic zero; do
  run drake-clamp fit --log "$OUT/midpoint/learn_315/interaction_log.csv" --log "$OUT/midpoint/learn_415/interaction_log.csv" \
      --out "$OUT/midpoint/map_$prior.json" --set pose_map.prior_mean=$prior
  run drake-clamp trajectory --map "$OUT/midpoint/map_$prior.json" --location 0.365 --speed 8 --max-std 1 \
      --out "$OUT/midpoint/trajectory_$prior.json" --json "$OUT/midpoint/trajectory_summary_$prior.json"
done
# Parameter sweeps: both variants of Algorithm 3 against the beam's thickness.
run drake-clamp sweep --run stiffness --param station.beam.thickness_m --values 0.0025,0.00315,0.004,0.005 \
    --param stiffness.variant --values joint_by_joint,synchronized --out "$OUT/sweep_thickness" \
    --json "$OUT/sweep_thickness.json"
