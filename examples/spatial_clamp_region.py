"""The spatial clamp over the panel's work region (docs/spatial.md, "Clamping on the spatial
station"): the default panel, the 5 x 5 grid x in {175, ..., 375} mm, y in {-100, ..., 100}
mm, and the three calibration locations, to 10 N, with the arm's documented defaults (its
0.005 rad minimum move on; the clamp streams its moves as joint velocities).  Prints one
table row each and the peaks over all of them (about 6 minutes on 2 cores).

    PYTHONPATH=. python examples/spatial_clamp_region.py
"""

import numpy as np

from drake_clamp.experiments.spatial_clamp import run_spatial_clamp
from drake_clamp.scenario import Scenario, with_overrides

GRID_X_M = (0.175, 0.225, 0.275, 0.325, 0.375)
GRID_Y_M = (-0.1, -0.05, 0.0, 0.05, 0.1)

scenario = with_overrides(Scenario(), {"station.kind": "spatial",
                                       "spatial_clamp.target_normal_force_N": 10.0})
base = scenario.station
locations = [(x, y) for x in GRID_X_M for y in GRID_Y_M]
locations += list(zip(base.spatial.calibration_x_m, base.spatial.calibration_y_m))
print(f"minimum joint move {base.arm.min_joint_move_rad:g} rad, velocity deadband "
      f"{base.arm.velocity_deadband_rad_per_s:g} rad/s, interface "
      f"{scenario.spatial_clamp.interface}\n")
print("| (x, y) mm | succeeded | iterations | final F_z N | max abs F_x, F_y N after probes | "
      "max abs T_x, T_y N m after probes | max abs F_x, F_y N all | max abs T_x, T_y N m all | "
      "simulated s | wall s |")
print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
after, every, rows = [], [], []
for x, y in locations:
    station = with_overrides(base, {"spatial.location_x_m": x, "spatial.location_y_m": y})
    r = run_spatial_clamp(station, scenario.spatial_clamp, 200.0, scenario.safety)
    a, e = r.max_abs_after_probes, r.max_abs_all
    after.append(a)
    every.append(e)
    rows.append(r)
    ok = "yes" if r.succeeded else f"no: {r.failure_reason}"
    print(f"| ({x * 1e3:.0f}, {y * 1e3:.0f}) | {ok} | {r.iterations} | {r.final_F_z_N:.2f} | "
          f"{a[0]:.2f}, {a[1]:.2f} | {a[2]:.3f}, {a[3]:.3f} | {e[0]:.2f}, {e[1]:.2f} | "
          f"{e[2]:.3f}, {e[3]:.3f} | {r.duration_s:.1f} | {r.wall_s:.1f} |", flush=True)
a, e = np.max(after, axis=0), np.max(every, axis=0)
iterations = [r.iterations for r in rows]
print(f"\n{sum(r.succeeded for r in rows)} of {len(rows)} succeeded; iterations "
      f"{min(iterations)}-{max(iterations)}; simulated {min(r.duration_s for r in rows):.1f}-"
      f"{max(r.duration_s for r in rows):.1f} s; wall {sum(r.wall_s for r in rows):.0f} s in all")
print(f"peaks after the probes: |F_x| {a[0]:.2f} N, |F_y| {a[1]:.2f} N, |T_x| {a[2]:.3f} N m, "
      f"|T_y| {a[3]:.3f} N m; over all settled points: |F_x| {e[0]:.2f} N, |F_y| {e[1]:.2f} N, "
      f"|T_x| {e[2]:.3f} N m, |T_y| {e[3]:.3f} N m")
