"""The stiffness-based clamp on the spatial station at three panel locations (the scenario's
``station.spatial`` calibration locations), to 10 N, without retuning (docs/spatial.md,
"Clamping on the spatial station").  The arm's deadband is off (``min_joint_move_rad = 0``):
with the thesis's 0.005 rad one joint's smallest move is about 24 N of shear on the panel."""

from drake_clamp.experiments.spatial_clamp import run_spatial_clamp
from drake_clamp.scenario import Scenario, with_overrides

scenario = with_overrides(Scenario(), {"spatial_clamp.target_normal_force_N": 10.0})
base = scenario.station
for x, y in zip(base.spatial.calibration_x_m, base.spatial.calibration_y_m):
    station = with_overrides(base, {"kind": "spatial", "arm.min_joint_move_rad": 0.0,
                                    "spatial.location_x_m": x, "spatial.location_y_m": y})
    r = run_spatial_clamp(station, scenario.spatial_clamp, 200.0, scenario.safety)
    f_x, f_y, t_x, t_y = r.max_abs_after_probes
    print(f"| ({x * 1e3:.0f}, {y * 1e3:.0f}) | {r.succeeded} | {r.iterations} | "
          f"{r.final_F_z_N:.2f} | {f_x:.2f} | {f_y:.2f} | {t_x:.3f} | {t_y:.3f} | "
          f"{r.duration_s:.1f} | {r.wall_s:.1f} |")
