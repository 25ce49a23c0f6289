"""The stiffness-based clamp on the spatial station at three panel locations (the scenario's
``station.spatial`` calibration locations), to 10 N, without retuning, with the arm's
documented defaults: its 0.005 rad minimum move on, the clamp streaming its moves as joint
velocities (``spatial_clamp.interface: velocity``; docs/spatial.md, "Clamping on the spatial
station").  The whole work region: ``examples/spatial_clamp_region.py``.

    PYTHONPATH=. python examples/spatial_clamp.py
"""

from drake_clamp.experiments.spatial_clamp import run_spatial_clamp
from drake_clamp.scenario import Scenario, with_overrides

scenario = with_overrides(Scenario(), {"spatial_clamp.target_normal_force_N": 10.0})
base = scenario.station
for x, y in zip(base.spatial.calibration_x_m, base.spatial.calibration_y_m):
    station = with_overrides(base, {"kind": "spatial", "spatial.location_x_m": x,
                                    "spatial.location_y_m": y})
    r = run_spatial_clamp(station, scenario.spatial_clamp, 200.0, scenario.safety)
    f_x, f_y, t_x, t_y = r.max_abs_after_probes
    print(f"| ({x * 1e3:.0f}, {y * 1e3:.0f}) | {r.succeeded} | {r.iterations} | "
          f"{r.final_F_z_N:.2f} | {f_x:.2f} | {f_y:.2f} | {t_x:.3f} | {t_y:.3f} | "
          f"{r.duration_s:.1f} | {r.wall_s:.1f} |")
