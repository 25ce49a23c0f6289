"""Clamp, then drill, on a panel of your own (docs/spatial.md, "Clamp, then drill"): the
spatial clamp to 10 N at one location, then the 2 mm drill through the panel, held still and
with the six-axis admittance; prints each method's breakthrough figures.

    PYTHONPATH=. python examples/drill_through.py [THICKNESS_MM [X_MM Y_MM]]

(default a 4 mm panel at (300, 50) mm; ``drake-clamp drill`` runs the scenario's three
locations on the 3.15 mm panel and writes the report)."""

import sys

from drake_clamp.experiments.drill_through import DRILL_STATION, METHODS, run_drill_through
from drake_clamp.scenario import Scenario, with_overrides

args = [float(v) for v in sys.argv[1:]]
thickness_mm = args[0] if args else 4.0
x_mm, y_mm = args[1:3] if len(args) >= 3 else (300.0, 50.0)
scenario = with_overrides(Scenario(), {"station.spatial.panel.thickness_m": thickness_mm / 1e3})
station = with_overrides(scenario.station, {**DRILL_STATION, "spatial.location_x_m": x_mm / 1e3,
                                            "spatial.location_y_m": y_mm / 1e3})
print(f"{thickness_mm:g} mm panel at ({x_mm:g}, {y_mm:g}) mm")
for method in METHODS:
    run = run_drill_through(station, scenario.drill, method, safety=scenario.safety,
                            clamp=scenario.spatial_clamp)
    s = run.summary
    b = s.breakthrough.as_dict() if s.breakthrough is not None else {}
    print(f"{method:>10s}: succeeded {s.succeeded} {s.failure_reason}; thrust "
          f"{s.drill.peak_thrust_N:.2f} N; F_z {b.get('normal_force_before_N', 0):.2f} N, "
          f"dip {b.get('normal_force_dip_N', 0):.2f} N; peak |F_x|, |F_y| "
          f"{[round(v, 2) for v in b.get('peak_abs_shear_N', [])]} N; peak |T_x|, |T_y| "
          f"{[round(v, 3) for v in b.get('peak_abs_torque_Nm', [])]} N m", flush=True)
