"""Clamp, then drill, on the spatial station (docs/spatial.md, "Clamp, then drill"): the
spatial clamp to 10 N at the three panel locations, then a 2 mm drill at 0.005 mm/rev
through the 3.15 mm panel, per method and per reaction side; prints the drill.json keys."""

import json
import sys
from dataclasses import replace

from drake_clamp.experiments.drill_through import DrillThroughConfig, METHODS, run_drill_through
from drake_clamp.scenario import StationConfig, with_overrides
from drake_clamp.systems.spatial_stiffness import SpatialStiffnessConfig

base = StationConfig()
reactions = sys.argv[1:] or ["tool", "arm"]
report = []
for x, y in zip(base.spatial.calibration_x_m, base.spatial.calibration_y_m):
    station = with_overrides(base, {"kind": "spatial", "arm.min_joint_move_rad": 0.0,
                                    "spatial.location_x_m": x, "spatial.location_y_m": y})
    for reaction in reactions:
        methods = {}
        for method in METHODS:
            r = run_drill_through(station, method, SpatialStiffnessConfig(target_normal_force_N=10.0),
                                  replace(DrillThroughConfig(), reaction=reaction), 200.0)
            r.pop("trace")
            methods[method] = r
            b = r.get("breakthrough", {})
            print(f"| ({x * 1e3:.0f}, {y * 1e3:.0f}) | {reaction} | {method} | {r['succeeded']} | "
                  f"{r['clamp'].get('F_z_before_drill_N', float('nan')):.2f} | "
                  + " | ".join(f"{v:.2f}" for v in b.get("peak_abs_shear_N", [])) + " | "
                  + " | ".join(f"{v:.3f}" for v in b.get("peak_abs_torque_Nm", [])) + " | "
                  f"{b.get('normal_force_dip_N', float('nan')):.2f} | "
                  f"{b.get('foot_force_min_N') if b.get('foot_force_min_N') is None else round(b['foot_force_min_N'], 2)} | "
                  f"{r['drill']['peak_thrust_N']:.2f} |", flush=True)
        report.append({"location_m": [x, y], "reaction": reaction,
                       "clamp": methods["hold"]["clamp"],
                       "methods": {m: {"breakthrough": v.get("breakthrough"),
                                       "succeeded": v["succeeded"]} for m, v in methods.items()},
                       "succeeded": all(v["succeeded"] for v in methods.values())})
with open("drill.json", "w") as f:
    json.dump({"runs": report, "succeeded": all(r["succeeded"] for r in report)}, f, indent=2)
