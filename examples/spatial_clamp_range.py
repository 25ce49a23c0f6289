"""The spatial clamp beyond the default panel (docs/spatial.md, "Clamping on the spatial
station"), with the arm's documented defaults (its 0.005 rad minimum move on) unless a
column says otherwise: panels of 2, 3.15, 4 and 6 mm at three locations, targets of 5 and
15 N, the moves as position commands (through the minimum move, and without it), a joint
velocity deadband of 0.005 and 0.02 rad/s (assumptions: no joint-level figure is
published), and K regressed on the measured joints; then smaller first probes on the
stiffer panels; prints one table row each (about 12 minutes on 2 shared cores).

    PYTHONPATH=. python examples/spatial_clamp_range.py
"""

from drake_clamp.experiments.spatial_clamp import run_spatial_clamp
from drake_clamp.scenario import Scenario, StationConfig, with_overrides

MIN_MOVE = StationConfig().arm.min_joint_move_rad  # the documented 0.005 rad


def clamp(**fields):
    """The scenario's ``spatial_clamp`` section with ``fields`` set (the validated overlay)."""
    return with_overrides(Scenario(), {f"spatial_clamp.{k}": v for k, v in fields.items()}
                          ).spatial_clamp


DEFAULT = clamp()
POSITION = clamp(interface="position")
# (panel thickness m, x m, y m, minimum move rad, velocity deadband rad/s, clamp section)
CASES = [(t, x, y, MIN_MOVE, 0.0, DEFAULT) for t in (0.002, 0.00315, 0.004, 0.006)
         for x, y in ((0.375, 0.0), (0.3, 0.05), (0.2, -0.05))]
CASES += [(0.00315, 0.375, 0.0, MIN_MOVE, 0.0, clamp(target_normal_force_N=5.0)),
          (0.00315, 0.375, 0.0, MIN_MOVE, 0.0, clamp(target_normal_force_N=15.0)),
          (0.00315, 0.375, 0.0, MIN_MOVE, 0.0, POSITION),
          (0.00315, 0.3, 0.05, MIN_MOVE, 0.0, POSITION),
          (0.00315, 0.375, 0.0, 0.0, 0.0, POSITION)]
CASES += [(0.00315, x, y, MIN_MOVE, deadband, DEFAULT) for deadband in (0.005, 0.02)
          for x, y in ((0.375, 0.0), (0.3, 0.05))]
CASES += [(0.004, 0.3, 0.05, MIN_MOVE, 0.0, clamp(regressor="measured")),
          (0.004, 0.3, 0.05, 0.0, 0.0, clamp(regressor="measured", interface="position"))]

print("| panel mm | (x, y) mm | interface | minimum move rad | velocity deadband rad/s | "
      "target N | regressor | succeeded | iterations | final F_z N | max abs F_x, F_y N | "
      "max abs T_x, T_y N m | all settled points: max abs F_x, F_y N; T_x, T_y N m |")
print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
for thickness, x, y, min_move, deadband, config in CASES:
    station = with_overrides(StationConfig(), {
        "kind": "spatial", "arm.min_joint_move_rad": min_move,
        "arm.velocity_deadband_rad_per_s": deadband, "spatial.location_x_m": x,
        "spatial.location_y_m": y, "spatial.panel.thickness_m": thickness})
    r = run_spatial_clamp(station, config, 200.0)
    f_x, f_y, t_x, t_y = r.max_abs_after_probes
    a_x, a_y, b_x, b_y = r.max_abs_all
    ok = "yes" if r.succeeded else f"no: {r.failure_reason}"
    figures = (f"{r.final_F_z_N:.2f} | {f_x:.2f}, {f_y:.2f} | {t_x:.3f}, {t_y:.3f} | "
               f"{a_x:.2f}, {a_y:.2f}; {b_x:.3f}, {b_y:.3f}" if r.succeeded else " | | | ")
    print(f"| {thickness * 1e3:g} | ({x * 1e3:.0f}, {y * 1e3:.0f}) | {config.interface} | "
          f"{min_move:g} | {deadband:g} | {config.target_normal_force_N:g} | "
          f"{config.regressor} | {ok} | {r.iterations} | {figures} |", flush=True)

# Smaller first probes on the stiffer panels: (panel thickness m, x m, y m, probe_move_rad)
PROBES = [(0.004, 0.3, 0.05, 0.0002), (0.006, 0.3, 0.05, 0.0001)]
print("\n| panel mm | (x, y) mm | probe_move_rad | succeeded | iterations | final F_z N | "
      "max abs F_x, F_y N; T_x, T_y N m after probes | all settled points |")
print("| --- | --- | --- | --- | --- | --- | --- | --- |")
for thickness, x, y, probe in PROBES:
    station = with_overrides(StationConfig(), {
        "kind": "spatial", "spatial.location_x_m": x, "spatial.location_y_m": y,
        "spatial.panel.thickness_m": thickness})
    r = run_spatial_clamp(station, clamp(probe_move_rad=probe), 200.0)
    a, e = r.max_abs_after_probes, r.max_abs_all
    print(f"| {thickness * 1e3:g} | ({x * 1e3:.0f}, {y * 1e3:.0f}) | {probe:g} | "
          f"{'yes' if r.succeeded else 'no: ' + r.failure_reason} | {r.iterations} | "
          f"{r.final_F_z_N:.2f} | {a[0]:.2f}, {a[1]:.2f}; {a[2]:.3f}, {a[3]:.3f} | "
          f"{e[0]:.2f}, {e[1]:.2f}; {e[2]:.3f}, {e[3]:.3f} |", flush=True)
