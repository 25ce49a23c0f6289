"""Markdown: the tables of every chapter and the demo's ``report.md``, from the results'
JSON summaries (the same dictionaries the ``--json`` files hold)."""

from __future__ import annotations

import numpy as np

from drake_clamp.experiments.calibration import TARGETS_LOCATION_M, TARGETS_N_PER_MM
from drake_clamp.experiments.push import safety_line
from drake_clamp.methods import interaction

CALIBRATION_LABELS = {
    "robot_normal_N_per_mm": "robot, along the tool (normal to the beam)",
    "robot_shear_N_per_mm": "robot, across the tool (shear)",
    "beam_normal_N_per_mm": "beam, normal to it at the guide",
    "beam_axial_N_per_mm": "beam, along its axis (mount)",
}


def calibration_table(summary) -> str:
    """The four measured stiffnesses (a ``Calibration``) beside the thesis's (measured at
    X_w = 415 mm; the error column is only given at that location) and Euler-Bernoulli's
    3EI/L^3."""
    location = summary.tool_location_m
    at_thesis = abs(location - TARGETS_LOCATION_M) < 1e-9
    lines = [f"| stiffness at X_w = {1e3 * location:.0f} mm | measured (N/mm) | "
             f"thesis at X_w = 415 mm (N/mm) | measured vs thesis |", "|---|---|---|---|"]
    for key, target in TARGETS_N_PER_MM.items():
        value = getattr(summary, key)
        error = f"{100 * (value / target - 1):+.1f}%" if at_thesis else "n/a (other X_w)"
        lines.append(f"| {CALIBRATION_LABELS[key]} | {value:.3f} | {target:.2f} | {error} |")
    lines.append(f"| beam normal, Euler-Bernoulli 3EI/L^3 on the free length | "
                 f"{summary.beam_normal_analytic_N_per_mm:.3f} | | |")
    lines.append(f"| beam normal, Euler-Bernoulli 3EI/X_w^3 | "
                 f"{summary.beam_normal_analytic_nominal_length_N_per_mm:.3f} | | |")
    return "\n".join(lines)


def table_markdown(rows) -> str:
    """Table 4.2 as Markdown (``CellRow``s), with durations, success rates and whole-run
    peaks."""
    lines = ["| method | dF_z (N) | N_i | N_c (% of N_i) | duration (s) | success | "
             "final F_z (N) | peak abs F_x (N): max (mean ± std) | peak abs T_y (N m) | "
             "Kalman updates |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        algorithm = interaction(r.algorithm)
        increment = (f"{r.normal_force_increment_N:.2f}" if algorithm.increment_sets_force
                     else f"{r.normal_force_increment_N:.2f} ± "
                          f"{r.normal_force_increment_std_N:.2f}")
        method = (algorithm.name if algorithm.variant_field is None
                  else f"{algorithm.name}, {r.method}")
        lines.append(
            f"| {method} | {increment} | {r.iterations_mean:.1f} ± {r.iterations_std:.1f} | "
            f"{r.correction_share_percent_mean:.0f} ± {r.correction_share_percent_std:.0f} | "
            f"{r.duration_s_mean:.1f} ± {r.duration_s_std:.1f} | "
            f"{100 * r.success_rate:.0f}% | "
            f"{r.final_normal_force_N_mean:.2f} ± {r.final_normal_force_N_std:.2f} | "
            f"{r.peak_abs_shear_N:.1f} ({r.peak_abs_shear_N_mean:.1f} ± "
            f"{r.peak_abs_shear_N_std:.1f}) | {r.peak_abs_torque_Nm:.2f} | "
            f"{r.kalman_updates_mean:.1f} |")
    return "\n".join(lines)


def sensitivity_markdown(summary) -> str:
    """The latency study (``experiments.sensitivity.LatencyStudy``) as one table: per
    latency and location, the tracked and the pure feed-forward replays, each fastest under
    our limits and the thesis's, what failed first and whether the safety stop ended a run."""
    speeds = summary.speeds

    def cell(sweep):
        if sweep.failed_at_speed is None:
            binds = f"none up to {speeds[-1]}x"
        else:
            binds = f"{', '.join(sweep.failed_on)} at {sweep.failed_at_speed:g}x"
        return (f"{_speed(sweep.fastest_acceptable_speed)} | "
                f"{_speed(sweep.fastest_acceptable_speed_thesis_limits)} | {binds} | "
                f"{', '.join(f'{s:g}x' for s in sweep.stopped_on_safety_at) or 'none'}")

    lines = ["| latency (ms) | location | replay | fastest: our limits | thesis's limits "
             "| first failure | stopped on safety | velocity-limit speed |",
             "|---|---|---|---|---|---|---|---|"]
    for row in summary.rows:
        for name, sweep in (("learned (LOESS)", row.limits.learned_location),
                            ("355 mm (GP)", row.limits.unmeasured_location)):
            for kind, s in (("tracked", sweep), ("feed-forward only", sweep.feedforward_only)):
                lines.append(f"| {1e3 * row.latency_s:.0f} | {name} | {kind} | {cell(s)} | "
                             f"{sweep.velocity_limit_speed:.0f}x |")
    return "\n".join(lines)


def demo_header(scenario, calibration, push) -> str:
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
chapters 3 and 4 correct. `{safety_line(push)}`{" (the figures below are at the stop)" if push.safety_stop else ""}.

| final F_z (N) | max abs F_x (N) | max abs T_y (N m) | guide deflection (mm) | real-time factor |
|---|---|---|---|---|
| {push.final_normal_force_N:.2f} | {push.max_abs_shear_N:.2f} | {push.max_abs_torque_Nm:.3f} | {1e3 * push.final_beam_deflection_m:.1f} | {push.realtime_factor:.1f} |

![wrench](push_wrench.png)

![deflection](push_deflection.png)

Meshcat replay: [push.html](push.html) (self-contained, opens offline; red arrow F_z,
green arrow F_x, 1 cm per newton).
"""


def replay_rows(results) -> str:
    """One row per replay (``ReplaySummary``s)."""
    lines = ["| speed | duration (s) | max abs F_x (N) | max abs T_y (N m) | final F_z (% of target) "
             "| stopped on safety | acceptable | within the thesis's limits |",
             "|---|---|---|---|---|---|---|---|"]
    for r in results:
        lines.append(f"| {r.speed:g}x | {r.duration_s:.1f} | {r.max_abs_shear_N:.2f} | "
                     f"{r.max_abs_torque_Nm:.3f} | {100 * r.final_normal_force_fraction:.0f} | "
                     f"{'yes' if r.stopped_on_safety else 'no'} | "
                     f"{'yes' if r.acceptable else 'no'} | "
                     f"{'yes' if r.acceptable_thesis_limits else 'no'} |")
    return "\n".join(lines)


def _speed(value) -> str:
    return "none" if value is None else f"{value:g}x"


def feedforward_rows(sweeps: dict) -> str:
    """Tracked against pure feed-forward replays, under our limits and the thesis's: one row
    per sweep (``sweeps``: label -> a ``chapter3.ReplaySweep`` with ``feedforward_only``, as
    ``chapter3.with_feedforward`` returns)."""
    lines = ["| replays | tracking gain (1/s) | fastest acceptable: our limits | thesis's limits "
             "| 1x: max abs F_x (N) | 1x: final F_z (% of target) | stopped on safety (speeds) |",
             "|---|---|---|---|---|---|---|"]
    for label, sweep in sweeps.items():
        for name, s in (("tracked", sweep), ("feed-forward only", sweep.feedforward_only)):
            first = s.speeds[0] if s.speeds else None
            stopped = [f"{row.speed:g}x" for row in s.speeds if row.stopped_on_safety]
            lines.append(
                f"| {label}, {name} | {s.tracking_gain_per_s:g} | "
                f"{_speed(s.fastest_acceptable_speed)} | "
                f"{_speed(s.fastest_acceptable_speed_thesis_limits)} | "
                + (f"{first.max_abs_shear_N:.2f} | {100 * first.final_normal_force_fraction:.0f} | "
                   if first else "- | - | ")
                + f"{', '.join(stopped) or 'none'} |")
    return "\n".join(lines)


def chapter3_section(scenario, learned, reproduced) -> str:
    h = scenario.heuristic
    swept = reproduced.learned
    fastest = swept.fastest_acceptable_speed
    learning = reproduced.learning_duration_s
    shear_limit, torque_limit = 2 * h.shear_threshold_N, 2 * h.torque_threshold_Nm
    appendix = reproduced.appendix_a
    fastest_line = ("no replay was acceptable" if fastest is None else
                    f"the fastest acceptable replay is **{fastest:g}x ({learning / fastest:.1f} s "
                    f"against {learning:.1f} s of learning, {reproduced.time_saved_s:.1f} s saved)**")
    return f"""
## Chapter 3: learn the interaction, replay it faster

### Learning run (Algorithm 2)

Target {h.target_normal_force_N:g} N, dz = {1e3 * h.increment_m:g} mm, eps = {h.correction_angle_rad} rad,
mu = {1e3 * h.correction_distance_m:g} mm, thresholds |F_x| {h.shear_threshold_N} N and |T_y| {h.torque_threshold_Nm} N m;
each move travels at the joint speed limits and settles {h.settle_s} s before the sensor is read.

| succeeded | steps | increments | corrections | duration (s) | final F_z (N) | max abs F_x (N) | max abs T_y (N m) |
|---|---|---|---|---|---|---|---|
| {learned.succeeded} | {learned.iterations} | {learned.increments} | {learned.corrections} | {learned.duration_s:.1f} | {learned.final_normal_force_N:.2f} | {learned.max_abs_shear_N:.2f} | {learned.max_abs_torque_Nm:.3f} |

The maxima are over the whole run, 100 Hz, including the transients of each move; the
thresholds apply to the settled points. Log: `interaction_log.csv` (+ `.json`).
Meshcat replay: [learn.html](learn.html).

![learning](learn_wrench.png)

![LOESS](loess_fit.png)

### Replays (joint velocity commands from a sigmoid profile through the LOESS map)

Acceptable while |F_x| <= {shear_limit:g} N and |T_y| <= {torque_limit:g} N m throughout (twice the
learning thresholds) and F_z ends within {100 * scenario.replay.final_force_tolerance:.0f}% of the target;
1x is the learning run's {learning:.1f} s. {fastest_line}. Under the thesis's own chapter-3 limits
(|F_x| <= {swept.thesis_shear_limit_N:g} N, |T_y| <= {swept.thesis_torque_limit_Nm:g} N m):
{f"fastest acceptable {swept.fastest_acceptable_speed_thesis_limits:g}x" if swept.fastest_acceptable_speed_thesis_limits else swept.thesis_limits_reason}.
Start pose: {swept.start_pose}. The commanded joint velocity reaches a joint's
limit at {reproduced.velocity_limit_speed:.1f}x: beyond it the velocity interface clips the command
and the arm leaves the learned path. Every run stops at the shared safety limits.

Tracked (the map's velocity plus {swept.tracking_gain_per_s:g} /s of joint-sensor tracking) against pure
feed-forward (gain 0, as the thesis commanded); the feed-forward-only replays under the thesis's
limits are the like-for-like comparison with the thesis's 3x (learned location):

{feedforward_rows({"learned location": swept,
                   **{f"appendix A, {pose} start": s for pose, s in appendix.start_poses.items()}})}

Tracked:

{replay_rows(swept.speeds)}

Feed-forward only:

{replay_rows(swept.feedforward_only.speeds)}

![profiles](profiles.png)

![joint velocities](joint_velocity.png)

![replays](replay_wrench.png)

Meshcat replay of the fastest acceptable speed: [replay.html](replay.html).

### Appendix A: the map learned at {1e3 * swept.tool_location_m:.1f} mm, contact {1e3 * appendix.location_offset_m:.1f} mm towards the mount

Started from the exact kinematic pose on the moved guide (only the map's dTheta/dF reaches the robot),
tracked, then feed-forward only:

{replay_rows(appendix.start_poses['kinematic'].speeds)}

{replay_rows(appendix.start_poses['kinematic'].feedforward_only.speeds)}

![appendix A, kinematic start](appendix_a_kinematic_wrench.png)

Started from the map's own pose, the tool connected to the moved guide from there (the thesis's
situation: the robot went to the learned pose), tracked, then feed-forward only:

{replay_rows(appendix.start_poses['map'].speeds)}

{replay_rows(appendix.start_poses['map'].feedforward_only.speeds)}

![appendix A, map start](appendix_a_map_wrench.png)
"""


def chapter4_section(compared, trials) -> str:
    t = compared.thresholds
    return f"""
## Chapter 4: stiffness estimation against the heuristic

Threshold procedure (section 4.1.2, each joint moved by the smallest command, {t.trials} trials):
|F_x| per joint {', '.join(f'{v:.2f}' for v in t.per_joint_shear_N)} N, |T_y| per joint
{', '.join(f'{v:.3f}' for v in t.per_joint_torque_Nm)} N m; thresholds (the largest)
**{t.shear_threshold_N:.2f} N and {t.torque_threshold_Nm:.3f} N m** against the thesis's 7.5 N and 0.15 N m.

Table 4.2 in simulation, {trials} seeded trials per cell (`drake-clamp compare-stiffness
--trials 7` for the thesis's seven){", on the zero-tolerance world" if compared.worlds else ""}:

{table_markdown(compared.rows)}

Safety limits shared by every controller: F_z {compared.safety_normal_limit_N:g} N,
|F_x| {compared.safety_shear_limit_N:g} N, |T_y| {compared.safety_torque_limit_Nm:g} N m;
joint sensor on the {compared.joint_sensor} side.

{ratio_lines(compared)}

![iterations](chapter4/iterations.png)

![duration](chapter4/duration.png)

![correction share](chapter4/correction_share.png)

{estimate_lines(compared)}

![heuristic trial](chapter4/trial_heuristic_as_written.png)

![stiffness trial, as written](chapter4/trial_stiffness_joint_by_joint.png)

![stiffness trial, synchronized, 6 probes](chapter4/trial_stiffness_synchronized_6_probes.png)

![stiffness trial, synchronized, model start](chapter4/trial_stiffness_synchronized_model_start.png)

![K_m over the synchronized trial](chapter4/stiffness_synchronized_6_probes.png)

![K_m over the synchronized trial, model start](chapter4/stiffness_synchronized_model_start.png)
"""


def estimate_lines(compared) -> str:
    """How good the Kalman-filtered K_m of each Fig. 4.5 trial is, against the station's."""
    lines = ["The estimate against the station's true K_m (settled moves on a noise-free copy "
             "of the trial's station), in the Fig. 4.5 trial of each setup (relative Frobenius "
             "error):", ""]
    for e in compared.example_estimates or []:
        start, final = e.stiffness_relative_error_after_probes, e.stiffness_relative_error_final
        lines.append(f"- {e.method}: {e.probes} probes, {e.kalman_updates} filter "
                     f"updates after them; error at the start "
                     f"{'n/a' if start is None else f'{start:.3f}'}, at the end "
                     f"{'n/a' if final is None else f'{final:.3f}'}.")
    return "\n".join(lines)


def _ratio(value, digits=2) -> str:
    return "n/a" if value is None else f"{value:.{digits}f}x"


def _spread(sp) -> str:
    if not sp["count"]:
        return "n/a (a cell failed on every world)"
    return (f"{sp['mean']:.2f}x ± {sp['std']:.2f} ({sp['min']:.2f}-{sp['max']:.2f}, "
            f"{sp['count']} world(s))")


def worlds_markdown(compared) -> str:
    """The ratios at about 1 N over the drawn worlds (a ``CampaignSummary`` with ``worlds``):
    per setup, the zero-tolerance world's beside the mean ± sample deviation (min-max) over
    the drawn worlds; then each drawn world's heuristic and ``ratio_variant`` cells."""
    lines = [f"Ratios at about 1 N (heuristic / stiffness estimation) over {len(compared.worlds)} "
             "drawn worlds (`station.world.tolerances: published`, world seeds "
             f"{', '.join(str(w.world['seed']) for w in compared.worlds)}) beside the "
             "zero-tolerance world (mean ± std (min-max) over worlds; n/a where a cell had a "
             "failed trial):", "",
             "| setup | zero world: iterations | zero world: time | worlds: iterations | "
             "worlds: time |", "|---|---|---|---|---|"]
    for variant, r in compared.ratios_by_variant.items():
        lines.append(f"| {variant} | {_ratio(r.iteration_ratio_at_1N)} | "
                     f"{_ratio(r.time_ratio_at_1N)} | "
                     f"{_spread(compared.ratio_spread('iteration_ratio_at_1N', variant))} | "
                     f"{_spread(compared.ratio_spread('time_ratio_at_1N', variant))} |")
    v = compared.ratio_variant
    lines += ["", f"Per world (`{v}`; N_i and durations are cell means):", "",
              "| world seed | heuristic dF_z (N) | heuristic N_i | heuristic duration (s) | "
              f"{v} N_i | {v} duration (s) | iterations | time |", "|---|---|---|---|---|---|---|---|"]

    def near(rows, method):
        return min((r for r in rows if r.method == method),
                   key=lambda r: abs(r.normal_force_increment_N - 1.0))
    for label, rows, ratios in ([("0 (zero tolerances)", compared.rows, compared.ratios)]
                                + [(str(w.world["seed"]), w.rows, w.ratios_by_variant[v])
                                   for w in compared.worlds]):
        h, k = near(rows, "as_written"), near(rows, v)
        lines.append(f"| {label} | {h.normal_force_increment_N:.2f} | {h.iterations_mean:.1f} | "
                     f"{h.duration_s_mean:.1f} | {k.iterations_mean:.1f} | {k.duration_s_mean:.1f} | "
                     f"{_ratio(ratios.iteration_ratio_at_1N)} | {_ratio(ratios.time_ratio_at_1N)} |")
    return "\n".join(lines)


def ratio_lines(compared) -> str:
    if compared.worlds:
        return worlds_markdown(compared)
    lines = []
    for variant, r in compared.ratios_by_variant.items():
        if r.all_succeeded:
            lines.append(f"- heuristic over stiffness estimation ({variant}) at the cells nearest 1 N: "
                         f"**{r.iteration_ratio_at_1N:.2f}x** fewer iterations, "
                         f"**{r.time_ratio_at_1N:.2f}x** less time (the thesis: 4.2x, "
                         "\"approximately four times fewer iterations\").")
        else:
            lines.append(f"- stiffness estimation ({variant}): not every trial at about 1 N succeeded "
                         "under the shared limits, so no ratio.")
    return "\n".join(lines)


def chapter5_worlds(campaign) -> str:
    """Chapter 5 over worlds (a ``PoseMapCampaign``): per world the J = 0 row, where each
    strategy stops and the saving; per J the true max error and the latent coverage, mean
    over worlds."""
    def n(v, f="{:.4f}"):
        return "-" if v is None else f.format(v)

    rows = []
    for k, w in enumerate(campaign.worlds):
        a, l = (campaign.strategies[s] for s in ("active", "linear"))
        priors = " / ".join(n(campaign.prior_only_max_error_by_prior_rad[kind][k])
                            for kind in ("loaded", "linear_compliance", "kinematic"))
        rows.append(f"| {w['tolerances']} {w['seed']} | {priors} | "
                    f"{n(a.measurements_to_epsilon_by_world[k], '{}')} | "
                    f"{n(l.measurements_to_epsilon_by_world[k], '{}')} | "
                    f"{n(campaign.saving_by_world[k], '{:.0f}%')} | "
                    f"{n(campaign.saving_one_location_by_world[k], '{:.0f}%')} |")
    per_J = []
    a, l = campaign.strategies["active"], campaign.strategies["linear"]
    for J in range(len(a.true_max_error_rad)):
        per_J.append(f"| {J + 1} | {a.true_max_error_rad[J]:.4f} | {100 * a.coverage_2sigma[J]:.0f}% | "
                     f"{100 * a.coverage_2sigma_predictive[J]:.0f}% | {l.true_max_error_rad[J]:.4f} | "
                     f"{100 * l.coverage_2sigma[J]:.0f}% | {100 * l.coverage_2sigma_predictive[J]:.0f}% |")
    mean = campaign.saving_mean
    return f"""
Over {len(campaign.worlds)} worlds (the zero-tolerance world and drawn ones, `pose_map.world_seeds`):
saving of active learning, mean **{n(mean, '{:.0f}%')}** (Algorithm 4 may stop from
measurement {campaign.min_measurements_to_stop} on; if one location may stop:
{n(campaign.saving_one_location_mean, '{:.0f}%')}).

| world | J = 0, prior alone: loaded / linear compliance / kinematic (rad) | active stops at | linear stops at | saving | saving, one location may stop |
|---|---|---|---|---|---|
{chr(10).join(rows)}

| J | active: true max error (rad), mean | latent coverage | predictive coverage | linear: true max error (rad), mean | latent coverage | predictive coverage |
|---|---|---|---|---|---|---|
{chr(10).join(per_J)}

![true error against J](chapter5/true_error_against_J.png)
"""


def chapter5_section(scenario, summary) -> str:
    """The demo report's chapter 5: a ``PoseMapSummary``, or a ``PoseMapCampaign`` (its
    zero-tolerance world in full, then ``chapter5_worlds``)."""
    campaign = summary if hasattr(summary, "by_world") else None
    if campaign is not None:
        summary = campaign.zero_world
    c = scenario.pose_map
    lines = []
    for name, s in summary.strategies.items():
        for J, (sigma, error, rms, honest, cover, cover_noisy) in enumerate(zip(
                s.sigma_bar_rad, s.true_max_error_rad, s.true_rms_error_rad,
                s.within_2sigma, s.coverage_2sigma, s.coverage_2sigma_predictive), start=1):
            stop = " (stops)" if J == s.measurements_to_epsilon else ""
            lines.append(f"| {name} | {J}{stop} | {s.sequence_mm[J - 1]:.0f} | {sigma:.4f} | "
                         f"{error:.4f} | {rms:.4f} | {'yes' if honest else 'no'} | "
                         f"{100 * cover:.0f}% | {100 * cover_noisy:.0f}% |")
    replays = []
    for name, s in summary.strategies.items():
        kinds = [(f"tracked ({s.tracking_gain_per_s:g} /s)", s.replays_by_start_pose),
                 ("feed-forward only", s.replays_feedforward_only_by_start_pose)]
        for kind, by_pose in kinds:
            for pose, results in by_pose.items():
                for gp_replay in results:
                    r = gp_replay.replay
                    replays.append(f"| {name} (J = {s.replay_map_measurements}) | {kind} | {pose} | "
                                   f"{r.speed:g}x | {r.duration_s:.1f} | {r.max_abs_shear_N:.2f} | "
                                   f"{r.max_abs_torque_Nm:.3f} | {100 * r.final_normal_force_fraction:.0f} | "
                                   f"{'yes' if r.stopped_on_safety else 'no'} | "
                                   f"{'yes' if r.acceptable else 'no'} | "
                                   f"{'yes' if r.acceptable_thesis_limits else 'no'} |")
    saving = summary.measurement_saving_percent
    def at_epsilon(s):
        error = s.true_max_error_at_epsilon_rad
        return "" if error is None else f" (true max error there {error:.4f} rad)"

    sequences = "; ".join(f"{name}: {', '.join(f'{x:.0f}' for x in s.sequence_mm)} mm, epsilon at "
                          f"J = {s.measurements_to_epsilon}{at_epsilon(s)}"
                          for name, s in summary.strategies.items())
    evaluation = ", ".join(f"{x:.0f}" for x in summary.evaluation_locations_mm)
    stopping = summary.stopping_std
    stopping_what = ("the latent function, noise excluded" if stopping == "latent" else
                     "a new measurement: the latent variance plus the fitted white noise")
    truth = summary.truth
    truth_what = {"noise-free": "each evaluation location's interaction run once without sensor "
                                "noise and without trial variation; the training measurements "
                                "stay noisy and varied"}.get(truth, "one measured trial each")
    floor_m = summary.min_location_length_scale_m
    floor = "-" if floor_m is None else f"{1e3 * floor_m:.0f} mm"
    return f"""
## Chapter 5: a GP pose map over force and location

Candidates {1e3 * c.first_location_m:.0f}-{1e3 * c.last_location_m:.0f} mm every {1e3 * c.location_step_m:.0f} mm, each
measured by the stiffness-based interaction in {c.normal_force_increment_N} N steps; epsilon = {c.epsilon_rad} rad;
GP prior mean: {summary.prior_mean} (`pose_map.prior_mean`); X_w length scale at least
{floor} (the beam's free length nearest the clamp). Stopping rule: sigma_bar of the
**{stopping}** std <= epsilon (`pose_map.stopping_std`), from location {summary.min_measurements_to_stop} on.
Sequences: {sequences}. Measurement saving of active learning:
**{'n/a' if saving is None else f'{saving:.1f}%'}** (the thesis: 77.8%).

sigma_bar is Eq. 5.11 over the unexplored candidates, of the {stopping} std ({stopping_what}).
The true errors are over one fixed evaluation set that is never a candidate ({evaluation} mm),
against a **{truth}** truth ({truth_what}); "honest" says whether the true max error there is within
twice the largest predicted latent std there; the coverage columns give the fraction of all
evaluation values (locations x force levels x joints) whose true error is within twice their
own predicted std, latent (Eq. 5.7) and predictive (with the fitted white noise); an honest
std covers about 95%.

| strategy | J | measured (mm) | sigma_bar (rad) | true max error (rad) | true RMS error (rad) | honest | coverage 2 sigma, latent | coverage 2 sigma, predictive |
|---|---|---|---|---|---|---|---|---|
{chr(10).join(lines)}

![sigma bar](chapter5/sigma_bar.png)

Replays at X_w = {1e3 * c.replay_location_m:.0f} mm (1x = a {c.measurement_duration_s:g} s sigmoid), limits
|F_x| < {c.shear_limit_N:g} N, |T_y| < {c.torque_limit_Nm:g} N m, and the thesis's chapter-3 limits beside
them, from both start poses, tracked and pure feed-forward (tracking gain 0, as the thesis
commanded; the like-for-like comparison with the thesis's 8x is feed-forward only under its limits);
every run stops at the shared safety limits:

| map | replay | start pose | speed | duration (s) | max abs F_x (N) | max abs T_y (N m) | final F_z (%) | stopped on safety | acceptable | within the thesis's limits |
|---|---|---|---|---|---|---|---|---|---|---|
{chr(10).join(replays)}

![active replays](chapter5/replay_active.png)

![linear replays](chapter5/replay_linear.png)
""" + ("" if campaign is None else chapter5_worlds(campaign))


def control_table(summary) -> str:
    """The control comparison (a ``ControlSummary``): per method and case, the time to target
    (s) that every seed achieved at the fastest speed at which every seed was acceptable,
    beside the time-optimal bound of the case's map path, and the success rate over the
    seeds."""
    cases = list(summary.time_optimal_bound_s)
    lines = ["| method | " + " | ".join(f"{case}: time (s) | success" for case in cases) + " |",
             "|---|" + "---|---|" * len(cases)]
    for method, by_case in summary.success.items():
        cells = []
        for case in cases:
            runs = [r for r in summary.rows if r.method == method and r.case == case]
            rates = by_case[case]
            best, speed = rates.time_to_target_s, rates.success_rate_speed
            rate_cell = (f"{100 * rates.success_rate:.0f}% of {len(summary.seeds)}"
                         + ("" if speed is None else f" at {speed:g}x"))
            if best is None:
                failed = sorted({name for r in runs if not r.acceptable for name in r.failed_on})
                cells.append("fails" + (f" ({', '.join(failed)})" if failed else ""))
            else:
                at = rates.speed
                cells.append(f"{best:.1f}" + ("" if at is None else f" at {at:g}x")
                             + f" ({best / summary.time_optimal_bound_s[case]:.1f}x the bound)")
            cells.append(rate_cell)
        lines.append(f"| {method} | " + " | ".join(cells) + " |")
    lines.append("| time-optimal bound | " + " | ".join(
        f"{summary.time_optimal_bound_s[case]:.2f} | " for case in cases) + " |")
    return "\n".join(lines)


def control_judgings(summary) -> str:
    """Per method and case the success rate under the one rule (over the hold after
    completion) and under the thesis's own judging, on the training world's held-out trials
    and as mean +/- spread (population std) [min-max] over the drawn worlds."""
    cases = list(summary.time_optimal_bound_s)
    over = summary.success_rate_over_worlds or {}
    n_worlds = len(summary.worlds or [])
    head = ["| method | case | one rule: training world | thesis's judging: training world"]
    if n_worlds:
        head.append(f" | one rule: {n_worlds} drawn worlds | thesis's judging: {n_worlds} drawn worlds")
    lines = ["".join(head) + " |", "|---|---|---|---" + ("|---|---" if n_worlds else "") + "|"]

    def rate(rates):
        return (f"{100 * rates.success_rate:.0f}%"
                + ("" if rates.success_rate_speed is None else f" at {rates.success_rate_speed:g}x"))

    def spread_cell(o):
        speeds = [v for v in o.get("speed_by_world", []) if v is not None]
        return (f"{100 * o['mean']:.0f}% +/- {100 * o['std']:.0f}% "
                f"[{100 * o['min']:.0f}-{100 * o['max']:.0f}%]"
                + (" at " + "/".join(f"{v:g}x" for v in o["speed_by_world"]) if speeds else ""))

    for method, by_case in summary.success.items():
        for case in cases:
            cells = [rate(by_case[case])]
            thesis = (summary.success_thesis_judging or {}).get(method, {}).get(case)
            cells.append("-" if thesis is None else rate(thesis))
            if n_worlds:
                cells += [spread_cell(over[j][method][case]) for j in ("hold", "thesis")]
            lines.append(f"| {method} | {case} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def control_rows(summary, rows=None) -> str:
    """Every run of the control comparison (a ``ControlSummary``; ``rows`` default its
    training world's), one row each: the whole-run peaks, the hold's figures and both
    verdicts."""
    lines = ["| method | case | world | seed | guide offset (mm) | speed | time to target (s) "
             "| max abs F_x (N) | max abs T_y (N m) | hold: max abs F_x (N) / T_y (N m) "
             "| hold: F_z (%) | stopped on safety | one rule | thesis's judging |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in summary.rows if rows is None else rows:
        reached = "-" if r.time_to_target_s is None else f"{r.time_to_target_s:.1f}"
        speed = "-" if r.speed is None else f"{r.speed:g}x"
        hold = ("-" if r.hold_max_abs_shear_N is None else
                f"{r.hold_max_abs_shear_N:.2f} / {r.hold_max_abs_torque_Nm:.3f}")
        band = ("-" if r.hold_normal_force_fraction is None else
                "{:.0f}-{:.0f}".format(*(100 * np.asarray(r.hold_normal_force_fraction))))
        thesis = ("-" if r.acceptable_thesis_judging is None else
                  "yes" if r.acceptable_thesis_judging else
                  "no: " + ", ".join(r.failed_on_thesis_judging or []))
        lines.append(f"| {r.method} | {r.case} | "
                     f"{'training' if r.world_seed is None else r.world_seed} | {r.seed} | "
                     f"{1e3 * r.contact_offset_m:+.2f} | {speed} | {reached} | "
                     f"{r.max_abs_shear_N:.2f} | {r.max_abs_torque_Nm:.3f} | {hold} | {band} | "
                     f"{'yes' if r.stopped_on_safety else 'no'} | "
                     f"{'yes' if r.acceptable else 'no: ' + ', '.join(r.failed_on)} | {thesis} |")
    return "\n".join(lines)


def control_section(summary) -> str:
    """The demo report's control comparison."""
    cases = ", ".join(f"{name} at {1e3 * c.location_m:.1f} mm ({c.map} map; the methods "
                      f"without a map start from the seat at {1e3 * c.nominal_location_m:.1f} mm, "
                      f"1x = {c.duration_1x_s:.1f} s)"
                      for name, c in summary.cases.items())
    return f"""
## Against what practitioners use: admittance control and the time-optimal bound

Cases: {cases}. Every method under the replays' limits (|F_x| <= {summary.shear_limit_N:g} N,
|T_y| <= {summary.torque_limit_Nm:g} N m, final F_z within
{100 * summary.final_force_tolerance:.0f}%); the swept methods at
{', '.join(f'{s:g}x' for s in summary.speeds)} until one fails. The admittance controller is
critically damped at {summary.gains.bandwidth_rad_per_s:g} rad/s on the contact stiffness measured at X_w.
Every method starts from what its own information gives (the map methods from the map's pose, the
others from the inverse-kinematics seat at the nominal location), connected after the tare; none is
given the true seat of a moved guide. Seeds {', '.join(map(str, summary.seeds))}, trial variation
{'on' if summary.variation_enabled else 'off'}; every run stops at the shared safety limits.
Time to target: from the end of the connection until F_z stays within the band; the bound is the
time-optimal traversal of the map path to the band's lower edge, the same force. A time is what
every seed achieved at the fastest speed at which every seed was acceptable; the success rate is
over the seeds there (or, where no speed had every seed acceptable, the best rate, at its speed).

{control_table(summary)}

Both judgings (the one rule: in the band and within the limits over the hold after the method
reports completion; the thesis's: an interaction's limits at its settled points, a replay's over the
run), on the held-out trials of the training world and over the drawn worlds:

{control_judgings(summary)}

{control_rows(summary)}

![learned](control/control_learned.png)

![unmeasured](control/control_unmeasured.png)

![shifted](control/control_shifted.png)
"""


def _sweep_cell(value) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def sweep_table(summary, keys) -> str:
    """A parameter sweep (``experiments.sweep.SweepResult``) as one table: a row per point,
    in grid order, with its swept values (as the command line writes them) and then ``keys``
    of its summary ("-": the run reported no value there; the points are scalar rows)."""
    from drake_clamp.experiments.sweep import format_value

    fields = summary.fields
    header = [*fields, *keys]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for point in summary.points:
        cells = [format_value(point["params"][field]) for field in fields]
        cells += [_sweep_cell(point["summary"].get(key)) for key in keys]
        lines.append("| " + " | ".join(cells) + " |")
    failures = sweep_failures(summary)
    if failures:
        lines += ["", "Why the failed points stopped:", *(f"- {line}" for line in failures)]
    return "\n".join(lines)


def sweep_failures(summary) -> list[str]:
    """One line per failed run of a sweep: the point's swept values and each non-empty
    ``failure_reason`` in its summary (``failure_reason``, or a nested one such as
    ``learning_failure_reason``)."""
    from drake_clamp.experiments.sweep import format_value

    lines = []
    for point in summary.points:
        where = ", ".join(f"{field} = {format_value(value)}"
                          for field, value in point["params"].items())
        for key, value in point["summary"].items():
            if key.endswith("failure_reason") and isinstance(value, str) and value:
                lines.append(f"{where}: {value}")
    return lines


def fidelity_markdown(summary) -> str:
    """The fidelity study (``experiments.fidelity.FidelitySummary``) as one table, one row
    per case: the fastest acceptable replays (415 mm LOESS and 355 mm GP; tracked and pure
    feed-forward; our limits / the thesis's), the heuristic's iterations at about 1 N and
    the threshold procedure's figures; then one line per effect on what it is and where it
    comes from."""
    def size(row):
        if row.size is None:
            return ""
        text = f"{row.size:,.0f}" if row.size >= 100 else f"{row.size:g}"
        return f"{text} {row.unit}" + (" (documented)" if row.documented else "")

    def iterations(row):
        h = row.heuristic_at_1N
        return (f"{h.iterations_mean:.1f}" if h.iterations_mean is not None
                else f"fails {len(h.failure_reasons)}/{len(h.iterations)}")

    slowest_speed = summary.speeds[0]

    def fastest(speeds):
        if not speeds:
            return "none"
        # A sweep runs the whole grid: say so where the slow replays fail and fast ones pass.
        return f"{max(speeds):g}x" + (f" (from {min(speeds):g}x)" if min(speeds) > slowest_speed else "")

    lines = ["| effect | size | 415 mm tracked: ours / thesis's | 415 mm feed-forward: ours / thesis's "
             "| 355 mm tracked: ours / thesis's | 355 mm feed-forward: ours / thesis's "
             "| heuristic N_i at ~1 N | thresholds F_x (N) / T_y (N m) |",
             "|---|---|---|---|---|---|---|---|"]
    for row in summary.rows:
        cells = []
        for sweep in (row.learned_location, row.unmeasured_location):
            for s in (sweep, sweep.feedforward_only):
                cells.append(f"{fastest(s.acceptable_speeds)} / "
                             f"{fastest(s.acceptable_speeds_thesis_limits)}")
        t = row.threshold_procedure
        lines.append(f"| {row.effect} | {size(row)} | {' | '.join(cells)} | {iterations(row)} | "
                     f"{t.shear_threshold_N:.2f} / {t.torque_threshold_Nm:.3f} |")
    thesis = summary.thesis
    lines += ["", f"Thesis (hardware): {thesis.fastest_acceptable_speed_learned}x at the learned "
              f"location, T_y near 0.3 N m at {thesis.fastest_speed_tried_unmeasured}x at 355 mm "
              f"(the fastest it tried); heuristic N_i {thesis.heuristic_iterations_at_1N} at "
              f"1.03 N; thresholds {thesis.shear_threshold_N} N / {thesis.torque_threshold_Nm} N m.",
              ""]
    for e in summary.effect_details:
        lines.append(f"- `{e.name}`: {e.what}. Source: {e.source}.")
    on = ", ".join(f"`{d.effect}` ({d.size:g} {d.unit})" for d in summary.defaults)
    lines += ["", f"On by default: {on or 'none'}."]
    if summary.defaults_by_world:
        from drake_clamp.experiments.fidelity import defaults_over_worlds
        own = next((row for row in summary.rows if row.effect == "defaults"), None)
        over = defaults_over_worlds(own, summary.defaults_by_world)
        n = len(summary.defaults_by_world)
        lines += ["", f"The defaults row over {n} drawn worlds (published tolerances, world "
                  f"seeds {', '.join(str(w['seed']) for w in summary.worlds)}) beside the "
                  "scenario's own world:", "",
                  "| figure | own world | mean +/- std over worlds | min-max | each world | worlds without one |",
                  "|---|---|---|---|---|---|"]

        def number(v):
            return "none" if v is None else f"{v:.4g}"

        for name, o in over.items():
            spread = ("-" if o["mean"] is None else f"{o['mean']:.4g} +/- {o['std']:.2g}")
            range_ = "-" if o["min"] is None else f"{o['min']:.4g}-{o['max']:.4g}"
            lines.append(f"| {name} | {number(o['own_world'])} | {spread} | {range_} | "
                         f"{', '.join(number(v) for v in o['by_world'])} | {o['none']} |")
    return "\n".join(lines)


def drill_table(summary) -> str:
    """``drake-clamp drill``'s table (``summary``: the ``DrillCampaign`` of
    ``experiments.drill_through``): per location and method, whether the run succeeded, the
    clamp force before the feed, its minimum and that over the set-point, whether the foot
    lifted off, the breakthrough's peaks (|F_x|, |F_y|, |T_x|, |T_y|) and its detection's
    delay against the geometric exit."""
    d = summary.drill if summary.locations else None
    figures = ("diameter_mm", "spindle_speed_rpm", "feed_rate_mm_per_s", "feed_mm_per_rev",
               "plate_thickness_mm", "thrust_N", "torque_Nm", "peak_thrust_N",
               "peak_torque_Nm")
    d = d.as_dict() if d is not None else {**dict.fromkeys(figures, 0),
                                           "feed_range_mm_per_rev": [0, 0]}
    low, high = d["feed_range_mm_per_rev"]
    lines = [f"Clamp, then drill: {d['diameter_mm']:g} mm drill at "
             f"{d['spindle_speed_rpm']:g} rpm, {d['feed_rate_mm_per_s']:g} mm/s "
             f"({d['feed_mm_per_rev']:.4f} mm/rev; the catalogue's {low:.4f}-{high:.4f}) "
             f"through {d['plate_thickness_mm']:g} mm; the model's thrust "
             f"{d['thrust_N']:.2f} N and torque {d['torque_Nm']:.5f} N m (peaks in the run: "
             f"{d['peak_thrust_N']:.2f} N, {d['peak_torque_Nm']:.5f} N m).",
             "", "| (x, y) mm | method | succeeded | F_z before (N) | F_z min (N) | "
             "min / set-point | lifted off | peak abs F_x, F_y (N) | "
             "peak abs T_x, T_y (N m) | detected - exit (ms) |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for location in summary.locations:
        x, y = (1e3 * v for v in location.location_m)
        for method, drill_run in location.runs.items():
            run = drill_run.summary
            b = run.breakthrough
            if b is None:
                lines.append(f"| ({x:.0f}, {y:.0f}) | {method} | no: {run.failure_reason} "
                             "| | | | | | | |")
                continue
            shear = ", ".join(f"{v:.2f}" for v in b.peak_abs_shear_N)
            torque = ", ".join(f"{v:.3f}" for v in b.peak_abs_torque_Nm)
            ok = "yes" if run.succeeded else f"no: {run.failure_reason}"
            delay = "-" if b.detection_delay_s is None else f"{1e3 * b.detection_delay_s:+.0f}"
            lines.append(f"| ({x:.0f}, {y:.0f}) | {method} | {ok} | "
                         f"{b.normal_force_before_N:.2f} | {b.normal_force_min_N:.2f} | "
                         f"{b.clamp_force_min_fraction:.2f} | "
                         f"{'yes' if b.lifted_off else 'no'} | {shear} | {torque} | {delay} |")
    if getattr(summary, "clamp_method", "spatial") == "map":
        lines += _drill_map_lines(summary)
    return "\n".join(lines) + "\n"


def _drill_map_lines(summary) -> list[str]:
    """The map clamp's lines under the drill's table: its learning, each run's clamp and
    cycle times, and the comparison with the spatial clamp (if run)."""
    m = summary.map_learning
    learned = (f"{m.learning_runs} learning runs under the foot at "
               + ", ".join(f"({1e3 * x:.0f}, {1e3 * y:.0f})" for x, y in m.locations_m)
               + f" mm, {m.map_learning_time_s:.1f} s simulated ({m.learning_wall_s:.0f} s "
               "wall)") if m.learning_runs else "the nominal model's map alone, no learning run"
    how = ("feed-forward, the shear held at zero by the admittance" if m.shear_hold
           else "tracked on the joint sensor, no force feedback")
    lines = ["", f"Clamped by the map: {learned}; the sigmoid at {m.replay_speed:g}x, "
             f"{m.profile_duration_s:.2f} s, {how}.", "",
             "| (x, y) mm | method | clamp (s) | cycle (s) |", "| --- | --- | --- | --- |"]

    def seconds(v):
        return "-" if v is None else f"{v:.2f}"

    for location in summary.locations:
        x, y = (1e3 * v for v in location.location_m)
        for method, run in location.runs.items():
            lines.append(f"| ({x:.0f}, {y:.0f}) | {method} | {seconds(run.summary.clamp_time_s)}"
                         f" | {seconds(run.summary.cycle_time_s)} |")
    if summary.comparison is not None:
        lines += ["", summary.comparison["summary"] + "."]
    return lines
