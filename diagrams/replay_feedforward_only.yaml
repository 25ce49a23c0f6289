# Replays as pure feed-forward joint velocities (no correction on the joint sensor), to see
# what the tracking term of ReplayConfig does:
#   drake-clamp reproduce --from run --out run_ff --config diagrams/replay_feedforward_only.yaml
replay:
  tracking_gain_per_s: 0.0
  speeds: [1, 8]
