"""The report's plots (PNG, 110 dpi), one function per figure, each named after the thesis
figure it reproduces where there is one.  Wrench channels are [F_z, F_x, T_y] in the
tool-contact frame of thesis Fig. 3.2 (N, N, N m)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from drake_clamp.methods import color as method_color, drill_method  # noqa: E402

WRENCH_LABELS = (("F_z (N)", "normal force"), ("F_x (N)", "shear force"), ("T_y (N m)", "torque"))


def _save(fig, path: Path, title: str | None = None) -> Path:
    """Titles, lays out, writes (PNG, 110 dpi) and closes ``fig``."""
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_wrench(trace, path: Path, title: str, bands=None, log=None) -> Path:
    """F_z, F_x and T_y against time (measured, and noise-free unless ``log`` is given), one
    panel each; ``bands`` = optional [F_z target, |F_x| threshold, |T_y| threshold] drawn
    as dashed lines.  With an interaction ``log``, its recorded steps are marked as in thesis
    Fig. 3.3: accepted points (red, about to increment) and the others (blue); the
    stiffness-based interaction's initialization probes (not counted in N_i) are orange on
    a shaded span."""
    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    t = trace.time_s
    probes = np.zeros(0, dtype=bool) if log is None else np.asarray(log.kinds) == "probe"
    for i, (ax, (label, name)) in enumerate(zip(axes, WRENCH_LABELS)):
        ax.plot(t, trace["wrench_measured"][:, i], lw=0.6, color="0.6", label="measured")
        if log is None:
            ax.plot(t, trace["wrench_true"][:, i], lw=1.4, color="C0", label="noise-free")
        else:
            rec = log.wrench[:, i]
            ok = log.accepted & ~probes
            steps = ~log.accepted & ~probes
            if probes.any():
                ax.axvspan(log.time_s[0], log.time_s[probes][-1], color="C1", alpha=0.12,
                           label="initialization probes")
                ax.plot(log.time_s[probes], rec[probes], "o", ms=3.5, color="C1",
                        label=f"probe ({int(probes.sum())}, not counted in N_i)")
            ax.plot(log.time_s[steps], rec[steps], "o", ms=3.5, color="C0",
                    label="correction / increment step")
            ax.plot(log.time_s[ok], rec[ok], "o", ms=4.5, color="C3", label="accepted point")
        if bands is not None and bands[i] is not None:
            for k, level in enumerate([bands[i]] if i == 0 else [bands[i], -bands[i]]):
                ax.axhline(level, color="C2", lw=1, ls="--",
                           label=("target" if i == 0 else "threshold") if k == 0 else None)
        ax.set_ylabel(label)
        ax.set_title(name, fontsize=9, loc="left")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper left", fontsize=8)
    axes[-1].set_xlabel("time (s)")
    return _save(fig, path, title)


def plot_deflection(trace, path: Path, title: str) -> Path:
    """Guide displacement (mm) along the beam normal and axis against time."""
    fig, ax = plt.subplots(figsize=(8, 3.2))
    d = trace["beam_deflection"]
    ax.plot(trace.time_s, 1e3 * d[:, 0], label="normal (world x)")
    ax.plot(trace.time_s, 1e3 * d[:, 1], label="axial (world z)")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("guide displacement (mm)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)



def plot_loess(pose_map, log, path: Path, title: str) -> Path:
    """Thesis Fig. 3.4: each joint angle against F_z, accepted points and the LOESS fit."""
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.8))
    for j, ax in enumerate(axes):
        ax.plot(log.wrench[~log.accepted, 0], log.theta[~log.accepted, j], ".", color="0.7",
                label="other steps")
        ax.plot(log.wrench[log.accepted, 0], log.theta[log.accepted, j], "o", color="C3", ms=4,
                label="accepted points")
        ax.plot(pose_map.force_grid_N, pose_map.theta_grid_rad[:, j], color="C0", lw=1.8,
                label=f"LOESS (frac {pose_map.frac:.2f})")
        ax.set_xlabel("F_z (N)")
        ax.set_ylabel(f"theta_{j + 1} (rad)")
        ax.set_title(f"joint {j + 1}: residual RMS {1e3 * pose_map.residual_rms_rad[j]:.2f} mrad",
                     fontsize=9)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    return _save(fig, path, title)


def plot_profiles(profiles: dict, path: Path) -> Path:
    """Thesis Fig. 3.5: the sigmoid normal-force profiles, one per speed factor."""
    fig, ax = plt.subplots(figsize=(8, 3.6))
    for speed, profile in profiles.items():
        t = np.linspace(0, profile.duration_s, 300)
        ax.plot(t, profile.force(t), label=f"{speed:g}x ({profile.duration_s:.1f} s)")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("F_d (N)")
    ax.set_title("Prescribed sigmoid normal-force profiles")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    return _save(fig, path)


def plot_joint_velocities(pose_map, profiles: dict, path: Path) -> Path:
    """Thesis Fig. 3.6: joint velocity trajectories dTheta/dF * dF_d/dt, one per speed."""
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for speed, profile in profiles.items():
        t = np.linspace(0, profile.duration_s, 400)
        v = pose_map.dtheta_dforce(profile.force(t)) * profile.rate(t)[:, None]
        for j, ax in enumerate(axes):
            ax.plot(t, v[:, j], label=f"{speed:g}x")
    for j, ax in enumerate(axes):
        ax.set_ylabel(f"dtheta_{j + 1}/dt (rad/s)")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, ncol=4)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle("Joint velocity trajectories through the LOESS map")
    return _save(fig, path)


def plot_replays(replays, path: Path, target_N: float, final_force_tolerance: float,
                 shear_limit_N: float, torque_limit_Nm: float, title: str) -> Path:
    """Thesis Figs. 3.7-3.9: measured F_z, T_y and F_x of each replay (``ReplayResult``s)
    against the time since its profile started, as a fraction of that replay's profile
    duration (so that all speeds share one axis), with the target, the final-force band
    (target +/- ``final_force_tolerance``, a fraction) and the shear and torque limits."""
    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    order = (0, 2, 1)  # F_z, T_y, F_x as in the thesis
    colors = plt.cm.viridis(np.linspace(0, 0.9, max(len(replays), 2)))
    for result, color in zip(replays, colors):
        s = result.summary
        u = (result.trace.time_s - result.profile_start_s) / s.duration_s
        style = "-" if s.acceptable else ":"
        for k, (ax, i) in enumerate(zip(axes, order)):
            ax.plot(u, result.trace["wrench_measured"][:, i], style, lw=0.9, color=color,
                    label=None if k else f"{s.speed:g}x ({s.duration_s:.1f} s)"
                    + ("" if s.acceptable else ", unacceptable"))
    axes[0].axhline(target_N, color="k", lw=0.8, ls="--", label=f"target {target_N:g} N")
    axes[0].axhspan((1 - final_force_tolerance) * target_N, (1 + final_force_tolerance) * target_N,
                    color="C7", alpha=0.15,
                    label=f"final F_z band (+/-{100 * final_force_tolerance:.0f}%)")
    for ax, limit, unit in ((axes[1], torque_limit_Nm, "N m"), (axes[2], shear_limit_N, "N")):
        ax.axhline(limit, color="b", lw=1, label=f"limit +/-{limit:g} {unit}")
        ax.axhline(-limit, color="b", lw=1)
        ax.legend(fontsize=7, loc="upper left")
    for ax, i in zip(axes, order):
        ax.set_ylabel(WRENCH_LABELS[i][0])
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, ncol=3)
    axes[-1].set_xlabel("time since the profile started / profile duration")
    axes[-1].set_xlim(-0.3, 1.5)
    return _save(fig, path, title)


def plot_campaign(summary, key: str, ylabel: str, path: Path, title: str) -> Path:
    """Thesis Figs. 4.3 (key ``iterations``) and 4.6 (``correction_share_percent``): the cell
    means with one standard deviation (a ``CampaignSummary``'s rows' ``<key>_mean`` and
    ``<key>_std``), against the measured normal-force increment; also ``duration_s``.  Cells
    with a failed trial are drawn hollow."""
    fig, ax = plt.subplots(figsize=(7, 4))
    for method, color, label in (
            ("as_written", "C3", "without stiffness estimation (Alg. 2)"),
            ("joint_by_joint", "C0", "with stiffness estimation (Alg. 3 as written)"),
            ("synchronized_12_probes", "C2", "synchronized (ours), 12 probes"),
            ("synchronized_6_probes", "C1", "synchronized (ours), 6 probes (default)"),
            ("synchronized_model_start", "C4", "synchronized (ours), model start, no probes")):
        rows = [r for r in summary.rows if r.method == method]
        if not rows:
            continue
        x = np.array([r.normal_force_increment_N for r in rows])
        y = np.array([getattr(r, f"{key}_mean") for r in rows])
        ax.errorbar(x, y, yerr=[getattr(r, f"{key}_std") for r in rows], fmt="-", color=color,
                    capsize=3, label=label)
        ok = np.array([r.all_succeeded for r in rows])
        ax.plot(x[ok], y[ok], "o", color=color)
        ax.plot(x[~ok], y[~ok], "o", mfc="white", color=color,
                label="  (hollow: some trials failed)" if np.any(~ok) else None)
    ax.set_xlabel("normal-force increment dF_z (N)")
    ax.set_ylabel(ylabel)
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path, title)


def plot_sigma_bar(runs: dict, epsilon_rad: float, path: Path) -> Path:
    """Thesis Fig. 5.4, and beyond it, against the number of measurements J = 1..M for both
    strategies: left, sigma_bar (the model's own claim, Eq. 5.11, of the run's stopping std,
    latent or predictive, over the unexplored candidates; 0 once none is left, so not drawn
    there); right, on the fixed
    evaluation set, the true max error and twice the largest predicted latent std there (the
    GP's confidence is honest where the first is below the second).  Shared log y axis."""
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), sharey=True)
    for (strategy, run), color in zip(runs.items(), ("C0", "C3")):
        J = np.arange(1, len(run.sigma_bar_rad) + 1)
        sigma = np.asarray(run.sigma_bar_rad, dtype=float)
        drawn = sigma > 0
        axes[0].semilogy(J[drawn], sigma[drawn], "o-", color=color,
                         label=f"{strategy}: sigma_bar ({run.stopping_std} std)")
        if run.true_max_error_rad:
            axes[0].semilogy(J, run.true_max_error_rad, "^:", color=color, ms=4, alpha=0.7,
                             label=f"{strategy}: true max error (evaluation set)")
            axes[1].semilogy(J, run.true_max_error_rad, "o-", color=color,
                             label=f"{strategy}: true max error")
            axes[1].semilogy(J, 2.0 * np.asarray(run.sigma_bar_evaluation_rad), "s--",
                             color=color, ms=4, label=f"{strategy}: 2 x max latent std")
            missed = [j for j, ok in zip(J, run.within_2sigma) if not ok]
            if missed:
                axes[1].semilogy(missed, [run.true_max_error_rad[j - 1] for j in missed], "x",
                                 color="k", ms=9, mew=2)
        axes[0].set_xticks(J)
        axes[1].set_xticks(J)
    if any(not ok for run in runs.values() for ok in run.within_2sigma):
        axes[1].plot([], [], "x", color="k", ms=9, mew=2, label="error above 2 x latent std")
    empty = sorted({j + 1 for run in runs.values() for j, v in enumerate(run.sigma_bar_rad)
                    if v <= 0})
    left = "sigma_bar (Eq. 5.11) over the unexplored candidates" + (
        f"\n(none left at J = {', '.join(map(str, empty))}: not drawn)" if empty else "")
    for ax, title in zip(axes, (left,
                                "evaluation set (never measured for training)")):
        ax.axhline(epsilon_rad, color="k", lw=1, ls="--", label="epsilon")
        ax.set_xlabel("number of measurement locations J")
        ax.set_title(title, fontsize=10)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
    axes[0].set_ylabel("joint angle std / error (rad)")
    return _save(fig, path, "Learning the pose map: active against linear positioning")


def plot_control_case(case: str, runs_by_method: dict, path: Path, target_N: float,
                      final_force_tolerance: float, shear_limit_N: float, torque_limit_Nm: float,
                      title: str) -> Path:
    """The control comparison at one case: measured F_z, F_x and T_y against the time since
    each run's motion started, one line per method (``runs_by_method``: method -> the
    ``ControlRun`` shown, its fastest acceptable run or else its first unacceptable one,
    dotted), with the target, the final-force band and the limits."""
    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    longest = 0.0
    for method, run in runs_by_method.items():
        row = run.row
        speed = "" if row.speed is None else f" {row.speed:g}x"
        reached = row.time_to_target_s
        # What failed, each in its first words: an interaction's failure reason is a whole
        # diagnosis (it is in the table), too long for a legend.
        failed = [reason.split(" after ")[0].split(":")[0] for reason in row.failed_on]
        label = (f"{method}{speed}: " + (f"{reached:.1f} s" if row.acceptable else
                                         "unacceptable (" + ", ".join(failed) + ")"))
        for i, ax in enumerate(axes):
            ax.plot(run.time_s, run.wrench[:, i], "-" if row.acceptable else ":", lw=1.0,
                    color=method_color(method), label=label if i == 0 else None)
        longest = max(longest, float(run.time_s[-1]))
    axes[0].axhline(target_N, color="k", lw=0.8, ls="--", label=f"target {target_N:g} N")
    axes[0].axhspan((1 - final_force_tolerance) * target_N, (1 + final_force_tolerance) * target_N,
                    color="C7", alpha=0.15, label=f"+/-{100 * final_force_tolerance:.0f}% band")
    for ax, limit, unit in ((axes[1], shear_limit_N, "N"), (axes[2], torque_limit_Nm, "N m")):
        ax.axhline(limit, color="b", lw=1, label=f"limit +/-{limit:g} {unit}")
        ax.axhline(-limit, color="b", lw=1)
        ax.legend(fontsize=7, loc="upper right")
    for i, ax in enumerate(axes):
        ax.set_ylabel(WRENCH_LABELS[i][0])
        ax.set_title(WRENCH_LABELS[i][1], fontsize=9, loc="left")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, loc="lower right")
    axes[-1].set_xlabel(f"time since the motion started (s), case '{case}'")
    axes[-1].set_xscale("symlog", linthresh=1.0)
    axes[-1].set_xlim(-1.0, longest)
    return _save(fig, path, title)


# The unit a field's or a summary key's name ends in (the project puts units in names): the
# suffix, the unit shown and the factor from SI to it.  Longer suffixes first.
_NAME_UNITS = (("_N_per_mm", "N/mm", 1.0), ("_N_per_m", "N/m", 1.0),
               ("_kg_per_m3", "kg/m^3", 1.0), ("_rad_per_s2", "rad/s^2", 1.0),
               ("_rad_per_s", "rad/s", 1.0), ("_per_s", "1/s", 1.0), ("_Nm", "N m", 1.0),
               ("_N", "N", 1.0), ("_Pa", "GPa", 1e-9), ("_kg", "kg", 1.0), ("_mm", "mm", 1.0),
               ("_m", "mm", 1e3), ("_rad", "rad", 1.0), ("_s", "s", 1.0), ("_percent", "%", 1.0))


def quantity_label(name: str, values=()) -> tuple[str, float]:
    """(axis label with its unit, factor to apply to the values) for a scenario field or a
    summary key, from the unit its name ends in; seconds below 0.5 s are shown in ms, metres
    in mm.  Without a unit: a speed factor, a yes/no flag, a count or dimensionless."""
    values = [v for v in values if v is not None]
    last = name.rsplit(".", 1)[-1]
    for suffix, unit, scale in _NAME_UNITS:
        if last.endswith(suffix):
            numbers = [abs(v) for v in values if isinstance(v, (int, float))]
            if unit == "s" and numbers and max(numbers) < 0.5:
                unit, scale = "ms", 1e3
            return f"{name} ({unit})", scale
    if "speed" in last:
        return f"{name} (factor of 1x)", 1.0
    if values and all(isinstance(v, bool) for v in values):
        return f"{name} (0 = no, 1 = yes)", 1.0
    if values and all(isinstance(v, int) for v in values):
        return f"{name} (count)", 1.0
    return f"{name} (dimensionless)", 1.0


def _failed(summary: dict) -> bool:
    return summary.get("succeeded", summary.get("learning_succeeded", True)) is False


def plot_sweep(summary: dict, key: str, path: Path, title: str | None = None) -> Path:
    """A parameter sweep (``sweep.json``'s dict): ``key`` of each point's summary against the
    first swept field, one line per combination of the other fields.  A number field is a
    numeric axis (in the unit its name gives), any other field (a list, a choice, a flag)
    one tick per value.  Hollow markers: the point's run failed; x on the bottom axis: the
    run reported no value (such as no acceptable speed).  Speeds on a log2 axis."""
    from matplotlib.ticker import FuncFormatter
    from matplotlib.transforms import blended_transform_factory

    from drake_clamp.experiments.sweep import format_value

    fields, points = summary.fields, summary.points
    first, others = fields[0], fields[1:]
    ticks = []
    for p in points:
        if p["params"][first] not in ticks:
            ticks.append(p["params"][first])
    numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in ticks)
    x_label, x_scale = quantity_label(first, ticks) if numeric else (first, 1.0)
    y_all = [p["summary"].get(key) for p in points]
    y_label, y_scale = quantity_label(key, y_all)
    flags = any(isinstance(v, bool) for v in y_all)
    names = [f.rsplit(".", 1)[-1] for f in others]
    names = [n if names.count(n) == 1 else f for n, f in zip(names, others)]

    def position(value):
        return value * x_scale if numeric else ticks.index(value)

    groups: dict[tuple, list] = {}
    for p in points:
        groups.setdefault(tuple(format_value(p["params"][f]) for f in others), []).append(p)
    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    bottom = blended_transform_factory(ax.transData, ax.transAxes)
    any_failed = any_missing = False
    for i, (combination, group) in enumerate(groups.items()):
        color = f"C{i % 10}"
        x = np.array([position(p["params"][first]) for p in group], dtype=float)
        raw = [p["summary"].get(key) for p in group]
        y = np.array([np.nan if v is None else float(v) * y_scale for v in raw])
        failed = np.array([_failed(p["summary"]) for p in group])
        label = (combination[0] if len(names) == 1 else
                 ", ".join(f"{n} = {v}" for n, v in zip(names, combination)) or None)
        ax.plot(x, y, "-", color=color, lw=1.2, label=label)
        ax.plot(x[~failed], y[~failed], "o", color=color)
        ax.plot(x[failed], y[failed], "o", mfc="white", color=color)
        missing = np.isnan(y)
        ax.plot(x[missing], np.full(missing.sum(), 0.03), "x", color=color, ms=9, mew=2,
                transform=bottom, clip_on=False)
        any_failed |= bool(np.any(failed & ~missing))
        any_missing |= bool(np.any(missing))
    if any_failed:
        ax.plot([], [], "o", mfc="white", color="k", label="hollow: the run failed")
    if any_missing:
        ax.plot([], [], "x", color="k", ms=9, mew=2, label="x: no value reported")
    if flags:
        ax.set_yticks([0, 1], ["no", "yes"])
        ax.set_ylim(-0.15, 1.15)
    elif "speed" in key.rsplit(".", 1)[-1] and all(v is None or v > 0 for v in y_all) \
            and any(v is not None for v in y_all):
        ax.set_yscale("log", base=2)
        ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}x"))
    if any_missing:
        ax.margins(y=0.15)  # the lowest point stays clear of the x marks on the bottom axis
    if not numeric:
        ax.set_xticks(range(len(ticks)), [format_value(v) for v in ticks])
        ax.set_xlim(-0.5, len(ticks) - 0.5)
    ax.set_xlabel(x_label)
    ax.set_ylabel(y_label)
    ax.grid(alpha=0.3, which="both")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8, title=names[0] if len(names) == 1 else None, title_fontsize=8)
    if title is None:
        title = f"Sweep (--run {summary.run}): {key} against {first}"
        if len(title) > 70:
            title = title.replace(" against ", "\nagainst ")
    return _save(fig, path, title)


def plot_stiffness_tracking(result, path: Path, title: str) -> Path:
    """The nine elements of K_m over a stiffness-based run (rows F_z, F_x, T_y; columns the
    joints): the estimator's value after each record (line) against the station's true K_m
    at that record's pose (dots), both against the record's normal force F_z."""
    K, K_true = result.stiffness_history, result.stiffness_reference
    F_z = result.log.wrench[:, 0]
    units = ("N/rad", "N/rad", "N m/rad")
    fig, axes = plt.subplots(3, 3, figsize=(11, 7.5), sharex=True)
    for r, channel in enumerate(("F_z", "F_x", "T_y")):
        for i in range(3):
            ax = axes[r, i]
            ax.plot(F_z, K_true[:, r, i], "o", ms=3, color="k", label="true (station)")
            ax.plot(F_z, K[:, r, i], "-", color="C0", label="estimate")
            ax.set_title(f"d{channel}/dtheta_{i + 1} ({units[r]})", fontsize=9)
            ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("F_z at the record (N)")
    axes[0, 0].legend(fontsize=8)
    return _save(fig, path, title)


def plot_drill(runs: dict, path: Path, title: str, target_N: float, shear_N: float,
               torque_Nm: float) -> Path:
    """Clamp, then drill, at one panel location (``experiments.drill_through``): against
    time from the feed's start (s), the clamp force F_z with the drill's thrust, |F_x| and
    |F_y|, and |T_x| and |T_y| (noise-free, tool frame), one line per method (``runs``:
    method -> ``DrillRun``); the target and the thresholds dashed, the breakthrough window
    shaded (the last method's window)."""
    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    thrust_drawn, window = False, None
    for method, run in runs.items():
        record = drill_method(method)
        t, W, color = run.time_s, run.wrench, record.color
        keep = t >= -1.0
        axes[0].plot(t[keep], W[keep, 2], color=color, label=f"{method}: F_z (clamp force)")
        if not thrust_drawn:
            axes[0].plot(t[keep], run.thrust_N[keep], color="tab:orange", lw=1,
                         label="drill thrust")
            thrust_drawn = True
        for k, style in ((0, "-"), (1, ":")):
            axes[1].plot(t[keep], np.abs(W[keep, k]), color=color, ls=style,
                         label=f"{method}: |F_{'xy'[k]}|")
            axes[2].plot(t[keep], np.abs(W[keep, 3 + k]), color=color, ls=style,
                         label=f"{method}: |T_{'xy'[k]}|")
        breakthrough = run.summary.breakthrough
        window = breakthrough.window_s if breakthrough is not None else None
    for ax, level, label in zip(axes, (target_N, shear_N, torque_Nm),
                                ("F_z, thrust (N)", "shear (N)", "torque (N m)")):
        ax.axhline(level, color="k", ls="--", lw=0.8)
        if window:
            ax.axvspan(*window, color="tab:orange", alpha=0.1)
        ax.set_ylabel(label)
        ax.legend(loc="center left", fontsize=8)
        ax.grid(alpha=0.3)
    axes[0].set_ylim(bottom=min(0.0, axes[0].get_ylim()[0]))
    axes[-1].set_xlabel("time from the feed's start (s); shaded: the breakthrough")
    return _save(fig, path, title)


def plot_drill_campaign(campaign, out: Path, target_N: float, clamp) -> list[Path]:
    """``drill_<k>.png`` in ``out`` per location of ``campaign`` (a ``DrillCampaign``):
    ``plot_drill`` of its runs, titled with the drill's size and feed, against ``target_N``
    and the thresholds of ``clamp`` (the scenario's ``spatial_clamp``)."""
    paths = []
    for k, location in enumerate(campaign.locations):
        x, y = location.location_m
        figures = next(iter(location.runs.values())).summary.drill
        paths.append(plot_drill(location.runs, out / f"drill_{k}.png",
                                f"Clamp, then drill at ({1e3 * x:.0f}, {1e3 * y:.0f}) mm: "
                                f"{figures.diameter_mm:g} mm drill, "
                                f"{figures.feed_mm_per_rev:.3f} mm/rev",
                                target_N, clamp.shear_threshold_N, clamp.torque_threshold_Nm))
    return paths


def plot_true_error_against_J(campaign, path: Path, epsilon_rad: float | None = None) -> Path:
    """Chapter 5 over worlds: the true max error on the evaluation set against J for every
    prior mean (colour) and strategy (solid active, dashed linear), the mean over the
    campaign's worlds, from J = 0 (the prior mean alone) on (``PoseMapCampaign``'s
    ``prior_only_max_error_by_prior_rad`` and ``true_max_error_by_prior_rad``)."""
    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    colors = {"zero": "C1", "kinematic": "C2", "loaded": "C0"}
    curves = dict(campaign.true_max_error_by_prior_rad)
    if not curves:  # the other priors not learned (compare_priors off): the scenario's own
        curves = {campaign.by_world[0].prior_mean: {
            name: campaign.strategies[name].true_max_error_rad for name in ("active", "linear")}}
    for kind, by_strategy in curves.items():
        alone = campaign.prior_only_max_error_by_prior_rad.get(kind)
        for strategy, style in (("active", "o-"), ("linear", "s--")):
            errors = ([float(np.mean(alone))] if alone is not None else []) + \
                list(by_strategy[strategy])
            ax.semilogy(np.arange(len(errors)), errors, style, color=colors.get(kind, "k"),
                        ms=4, label=f"{kind} prior, {strategy}")
    if epsilon_rad:
        ax.axhline(epsilon_rad, color="k", lw=0.8, ls=":", label="epsilon")
    ax.set_xlabel("measured locations J (J = 0: the prior mean alone)")
    ax.set_ylabel("true max error on the evaluation set (rad)")
    ax.set_title(f"Mean over {len(campaign.worlds)} worlds (the zero-tolerance one and "
                 f"{len(campaign.worlds) - 1} drawn)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_panel_map(studies: list[dict], epsilon_rad: float, path: Path) -> Path:
    """Chapter 5 over the panel (``drake-clamp panel-map``): per prior mean (a panel each:
    the nominal plate's, the kinematic, the zero), the true max error at the 25 candidates
    against J for each strategy (J = 0: the prior alone), the mean over the studies (worlds
    and noise seeds) with their range shaded, and the map's own sigma_bar (dotted, the
    stopping rule's predictive std over the unexplored candidates).  Log y axis, shared."""
    priors = ["plate"] + [p for p in ("kinematic", "zero") if "by_prior" in studies[0]]
    fig, axes = plt.subplots(1, len(priors), figsize=(4.6 * len(priors), 4.2), sharey=True,
                             squeeze=False)
    for ax, prior in zip(axes[0], priors):
        for strategy, color in (("active", "C0"), ("raster", "C3"), ("random", "C2")):
            runs = [(r if prior == "plate" else r["by_prior"][prior]) for r in studies]
            errors = np.array([[float(np.max(run["prior_only_max_error_rad"]))]
                               + list(run[strategy]["true_max_error_all_rad"]) for run in runs])
            J = np.arange(errors.shape[1])
            ax.semilogy(J, errors.mean(axis=0), "o-", color=color, ms=4,
                        label=f"{strategy}: true max error")
            ax.fill_between(J, errors.min(axis=0), errors.max(axis=0), color=color, alpha=0.15)
            sigma = np.array([run[strategy]["sigma_bar_rad"] for run in runs]).mean(axis=0)
            drawn = sigma > 0
            ax.semilogy(J[1:][drawn], sigma[drawn], ":", color=color, lw=1.2,
                        label=f"{strategy}: sigma_bar (the map's claim)")
        ax.axhline(epsilon_rad, color="k", lw=0.8, ls="--", label="epsilon")
        ax.set_xticks(J)
        ax.set_title(f"{prior} prior mean")
        ax.set_xlabel("measured locations J (J = 0: the prior alone)")
        ax.grid(True, which="both", alpha=0.3)
    axes[0][0].set_ylabel("rad (max over the six joints and 25 candidates)")
    axes[0][0].legend(fontsize=7)
    fig.suptitle(f"Panel map: mean (range shaded) over {len(studies)} studies", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
