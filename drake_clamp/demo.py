"""``drake-clamp demo``: everything that exists so far, at the default scenario, as a report.

Now: the calibration (four probe loads) and the scripted 10 N push along the tool axis,
with its plots, a Meshcat replay (``push.html``) and ``summary.json``.  Later experiments add
their sections here.
"""

from __future__ import annotations

from pathlib import Path

from drake_clamp.experiments.calibration import calibration_table, measure_stiffness
from drake_clamp.experiments.push import push_summary, run_push
from drake_clamp.report import plot_deflection, plot_wrench, prepare_report_dir, write_json
from drake_clamp.scenario import Scenario


def run_demo(scenario: Scenario, out: Path, meshcat=None) -> dict:
    out = prepare_report_dir(out)
    print("[1/2] calibration: four probe simulations ...", flush=True)
    calibration = measure_stiffness(scenario.station)
    print(calibration_table(calibration))

    print("[2/2] scripted push along the tool axis ...", flush=True)
    if meshcat is None:
        from pydrake.geometry import Meshcat, MeshcatParams
        meshcat = Meshcat(MeshcatParams(host="localhost", port=0))
    trace = run_push(scenario.station, scenario.push, meshcat)
    (out / "push.html").write_text(meshcat.StaticHtml())
    push = push_summary(trace, scenario.push)
    plot_wrench(trace, out / "push_wrench.png",
                f"Scripted push of {1e3 * scenario.push.distance_m:.1f} mm along the tool axis, "
                f"X_w = {1e3 * scenario.station.tool_location_m:.0f} mm (no corrections)",
                bands=[10.0, None, None])
    plot_deflection(trace, out / "push_deflection.png", "Guide displacement during the push")

    summary = {"calibration": calibration, "push": push}
    write_json(out / "summary.json", summary)
    (out / "report.md").write_text(_report(scenario, calibration, push))
    print(f"push: F_z {push['final_normal_force_N']:.2f} N, max |F_x| {push['max_abs_shear_N']:.2f} N, "
          f"max |T_y| {push['max_abs_torque_Nm']:.3f} N m, real-time factor {push['realtime_factor']:.1f}")
    print(f"wrote report {out / 'report.md'}")
    return summary


def _report(scenario, calibration, push) -> str:
    station = scenario.station
    return f"""# drake-clamp demo report

Scenario: guide at X_w = {1e3 * station.tool_location_m:.0f} mm, beam of {station.beam.num_links} links,
time step {1e3 * station.time_step_s:.1f} ms, sensor seed {station.sensor.seed}.

## Calibration (thesis section 3.1.1)

Probe loads in simulation at the initial pose, tool free of the guide
(`drake-clamp calibrate`):

{calibration_table(calibration)}

## Scripted push along the tool axis

The tool moves {1e3 * scenario.push.distance_m:.1f} mm along its own axis over
{scenario.push.duration_s:.1f} s (joint command through the Jacobian at the initial pose), then
holds for {scenario.push.hold_s:.1f} s. There is no correction: the beam's tip rotates while the
tool keeps its orientation, so torque and shear build up, and each 0.005 rad step of the
minimum-move deadband shows as a jump in F_x. This is what the controlled interactions of
chapters 3 and 4 correct.

| final F_z (N) | max abs F_x (N) | max abs T_y (N m) | guide deflection (mm) | real-time factor |
|---|---|---|---|---|
| {push['final_normal_force_N']:.2f} | {push['max_abs_shear_N']:.2f} | {push['max_abs_torque_Nm']:.3f} | {1e3 * push['final_beam_deflection_m']:.1f} | {push['realtime_factor']:.1f} |

![wrench](push_wrench.png)

![deflection](push_deflection.png)

Meshcat replay: [push.html](push.html) (self-contained, opens offline; red arrow F_z,
green arrow F_x, 1 cm per newton).
"""
