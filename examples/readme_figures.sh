#!/usr/bin/env bash
# Regenerates every figure the README's results table and the pages in docs/ quote, into one
# folder (default readme_figures/):
#   bash examples/readme_figures.sh [OUT]
# Several hours on 2 cores (it was 2.5 before the campaigns ran over drawn worlds; not timed
# since).  Each step's JSON (and report folder) is named after the
# section that quotes it; the comment above each step names its page in docs/.  Nothing
# outside OUT is written (docs/workpieces.md included: its table goes to OUT too).
set -euo pipefail
OUT=${1:-readme_figures}
HERE="$(cd "$(dirname "$0")/.." && pwd)"
mkdir -p "$OUT"
run() { echo "== $*"; "$@"; }

# docs/station.md (Measured figures): the calibration and the scripted push.
run drake-clamp calibrate --json "$OUT/calibrate.json"
run drake-clamp push --json "$OUT/push.json"
# docs/station.md (The world and the nominal model): the stiffnesses of five drawn worlds.
for K in 1 2 3 4 5; do
    run drake-clamp calibrate --set station.world.tolerances=published --set station.world.seed=$K \
        --json "$OUT/calibrate_world_$K.json"
done
# docs/benchmarks.md: speed, and the discretization study.
run drake-clamp bench --repeats 5 --json "$OUT/bench.json"
run python "$HERE/examples/discretization_study.py" > "$OUT/discretization.md"
# docs/chapter3.md: learning at the defaults, the replays, and chapter 3's own thresholds (this
# run fails by design: exit status 1 is expected and reported in its JSON).
run drake-clamp learn --out "$OUT/chapter3" --json "$OUT/learn.json"
run drake-clamp reproduce --from "$OUT/chapter3" --json "$OUT/reproduce.json"
# docs/chapter3.md and the README (over worlds): learning and the replays on three drawn worlds.
for K in 1 2 3; do
    W="--set station.world.tolerances=published --set station.world.seed=$K"
    run drake-clamp learn $W --out "$OUT/chapter3_world_$K" --json "$OUT/learn_world_$K.json"
    run drake-clamp reproduce $W --from "$OUT/chapter3_world_$K" --json "$OUT/reproduce_world_$K.json"
done
drake-clamp learn --config "$HERE/diagrams/heuristic_chapter3.yaml" --out "$OUT/chapter3_thesis_thresholds" \
    --json "$OUT/learn_chapter3_thresholds.json" || echo "(failed, as docs/chapter3.md says)"
# docs/chapter4.md: Table 4.2 for both placements of the joint sensor.
run drake-clamp compare-stiffness --out "$OUT/chapter4_link" --json "$OUT/compare_stiffness_link.json"
run drake-clamp compare-stiffness --config "$HERE/diagrams/joint_sensor_motor.yaml" \
    --out "$OUT/chapter4_motor" --json "$OUT/compare_stiffness_motor.json"
# docs/chapter4.md and the README: the short Table 4.2 over three drawn worlds, and why the
# heuristic needs its iterations.
run drake-clamp compare-stiffness --trials 2 --cells 6 --worlds 3 --world-trials 1 \
    --out "$OUT/chapter4_worlds" --json "$OUT/compare_stiffness_worlds.json"
# The README's threshold and heuristic rows: seven trials of the cell nearest 1 N on the zero
# world and two on each of three drawn worlds; the threshold procedure on each drawn world.
run drake-clamp compare-stiffness --trials 7 --cells 1 --worlds 3 --world-trials 2 \
    --out "$OUT/chapter4_worlds_7" --json "$OUT/compare_stiffness_worlds_7.json"
for K in 1 2 3; do
    run drake-clamp compare-stiffness --set station.world.tolerances=published --set station.world.seed=$K \
        --trials 2 --cells 1 --worlds 0 --out "$OUT/chapter4_world_$K" --json "$OUT/compare_stiffness_world_$K.json"
done
run python "$HERE/examples/heuristic_corrections.py" 1.16 0 | tee "$OUT/heuristic_corrections.txt"
# docs/chapter4.md: how the true K_m changes along a clamping (the filter's process noise).
run python "$HERE/examples/stiffness_drift.py" | tee "$OUT/stiffness_drift.md"
# docs/chapter5.md: the GP pose map and the three prior means.
run drake-clamp pose-map --out "$OUT/chapter5" --json "$OUT/pose_map.json"
# docs/chapter5.md and the README: the replays at 360 mm in the drawn worlds too.
run drake-clamp pose-map --set pose_map.replay_worlds=all --set pose_map.compare_priors=false \
    --out "$OUT/chapter5_replay_worlds" --json "$OUT/pose_map_replay_worlds.json"
run python "$HERE/examples/prior_mean_study.py" --truth "$OUT/chapter5/ground_truth.npz" \
    --json "$OUT/prior_mean_study.json"
# docs/control.md: admittance control, map + admittance, the time-optimal bound.
run drake-clamp compare-control --out "$OUT/control" --json "$OUT/compare_control.json"
# docs/control.md and the README: one held-out trial on the training world and three drawn worlds.
run drake-clamp compare-control --set control.speeds=1/4/16 --set control.seeds=1 --set control.worlds=3 \
    --out "$OUT/control_worlds" --json "$OUT/compare_control_worlds.json"
# docs/chapter4.md: the trial spread with the variation off.
run python "$HERE/examples/trial_spread.py" | tee "$OUT/trial_spread.txt"
# docs/latency.md: the latency table.
run python "$HERE/examples/latency_sensitivity.py" --json "$OUT/latency.json"
# docs/fidelity.md: each effect alone, the defaults, all together.
run drake-clamp fidelity --out "$OUT/fidelity" --json "$OUT/fidelity.json"
# docs/fidelity.md: the defaults row over three drawn worlds, at the least cost.
run drake-clamp fidelity --effects none --worlds 3 --out "$OUT/fidelity_worlds" \
    --json "$OUT/fidelity_worlds.json"
# docs/studies.md (Other workpieces) and docs/workpieces.md, the full table.
run python "$HERE/examples/workpiece_range.py" --heuristic --out "$OUT/workpieces.md"
# docs/hardware.md: the four commands on three stiffness logs.
run python "$HERE/examples/hardware_round_trip.py" | tee "$OUT/hardware_round_trip.txt"
# docs/hardware.md (the streams' timing): the watchdog's evidence, idle and under load.
run python "$HERE/examples/stream_timing.py" | tee "$OUT/stream_timing_idle.txt"
run python "$HERE/examples/stream_timing.py" --busy 2 | tee "$OUT/stream_timing_busy.txt"
# docs/chapter5.md: a two-log map's largest predicted std at the midpoint, for each prior mean.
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
# docs/studies.md (Parameter sweeps): both variants of Algorithm 3 against the beam's thickness.
run drake-clamp sweep --run stiffness --param station.beam.thickness_m --values 0.0025,0.00315,0.004,0.005 \
    --param stiffness.variant --values joint_by_joint,synchronized --out "$OUT/sweep_thickness" \
    --json "$OUT/sweep_thickness.json"
# docs/spatial.md and the README's "Beyond the plane": the spatial station's calibration, its
# clamp at the three locations and beyond, and clamp-then-drill.
run drake-clamp calibrate --set station.kind=spatial --json "$OUT/calibrate_spatial.json"
run python "$HERE/examples/spatial_clamp.py" > "$OUT/spatial_clamp.md"
run python "$HERE/examples/spatial_clamp_range.py" > "$OUT/spatial_clamp_range.md"
# (the drill exits 1: under the foot the admittance fails at (375, 0) mm)
drake-clamp drill --out "$OUT/drill" --json "$OUT/drill.json" \
    || echo "(exit 1: the admittance fails at (375, 0) mm, as docs/spatial.md says)"
run drake-clamp drill --out "$OUT/drill_more" --json "$OUT/drill_more.json" \
    --set drill.locations_x_m=0.275/0.325 --set drill.locations_y_m=-0.05/0.1
# docs/spatial.md (From the map): the clamp by a map learned under the foot with the shear's
# hold, by the nominal model's map alone, on the 4 mm panel, on drawn worlds, and without the
# hold (that one exits 1: every clamp fails).
run drake-clamp drill --set drill.clamp=map --out "$OUT/drill_map" --json "$OUT/drill_map.json"
run drake-clamp drill --set drill.clamp=map --set drill.map_prior_only=true --set drill.map_compare_spatial=false \
    --out "$OUT/drill_map_prior" --json "$OUT/drill_map_prior.json"
run drake-clamp drill --set drill.clamp=map --set drill.map_prior_only=true --set drill.map_compare_spatial=false \
    --set station.spatial.panel.thickness_m=0.004 --set drill.locations_x_m=0.3 --set drill.locations_y_m=0.0 \
    --out "$OUT/drill_map_4mm" --json "$OUT/drill_map_4mm.json"
for k in 1 2 3; do
    drake-clamp drill --set drill.clamp=map --set drill.map_prior_only=true --set drill.map_compare_spatial=false \
        --set station.world.tolerances=published --set station.world.seed=$k \
        --out "$OUT/drill_map_prior_world$k" --json "$OUT/drill_map_prior_world$k.json" \
        || echo "(exit 1: as docs/spatial.md says)"
done
drake-clamp drill --set drill.clamp=map --set drill.map_compare_spatial=false \
    --set station.world.tolerances=published --set station.world.seed=1 \
    --out "$OUT/drill_map_world1" --json "$OUT/drill_map_world1.json" || echo "(exit 1: as docs/spatial.md says)"
drake-clamp drill --set drill.clamp=map --set drill.map_shear_hold=false --set drill.map_compare_spatial=false \
    --out "$OUT/drill_map_no_hold" --json "$OUT/drill_map_no_hold.json" \
    || echo "(exit 1: without the shear's hold the learned map fails its clamps, as docs/spatial.md says)"
# docs/panel_map.md: chapter 5 over the panel, on the zero world over three noise seeds, and
# on three drawn worlds.
run drake-clamp panel-map --set station.kind=spatial --set panel_map.noise_seeds=0/1/2 \
    --out "$OUT/panel_map" --json "$OUT/panel_map.json"
run drake-clamp panel-map --set station.kind=spatial --set panel_map.world_seeds=1/2/3 \
    --out "$OUT/panel_map_worlds" --json "$OUT/panel_map_worlds.json"
# The README's "identified twin" column: the same commands on diagrams/thesis_identified.yaml.
ID="--config $HERE/diagrams/thesis_identified.yaml"
run drake-clamp calibrate $ID --json "$OUT/identified_calibrate.json"
run drake-clamp learn $ID --out "$OUT/identified_chapter3" --json "$OUT/identified_learn.json"
run drake-clamp reproduce $ID --from "$OUT/identified_chapter3" --json "$OUT/identified_reproduce.json"
run drake-clamp compare-stiffness $ID --trials 2 --cells 1 --worlds 0 --out "$OUT/identified_chapter4" \
    --json "$OUT/identified_compare_stiffness.json"
run drake-clamp pose-map $ID --out "$OUT/identified_chapter5" --json "$OUT/identified_pose_map.json"
