"""Report folders: plots (PNG), a Markdown report, the Meshcat replay and a JSON summary.

A report folder is marked with ``.drake-clamp-report``; an existing folder without that mark
is never written into, so nothing a user had there is overwritten.
"""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

MARKER = ".drake-clamp-report"


class OutputError(ValueError):
    """An output path that cannot be written without losing something the user had."""


def prepare_report_dir(path: str | Path) -> Path:
    """Creates ``path`` or reuses an earlier drake-clamp report there; refuses any other
    non-empty folder (or a file) with OutputError."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise OutputError(f"output '{path}': is a file, not a folder")
    if path.is_dir() and any(path.iterdir()) and not (path / MARKER).exists():
        raise OutputError(f"output '{path}': folder exists and is not a drake-clamp report; "
                          "choose another --out")
    path.mkdir(parents=True, exist_ok=True)
    (path / MARKER).write_text("written by drake-clamp\n")
    return path


def write_json(path: str | Path, summary: dict) -> None:
    Path(path).write_text(json.dumps(summary, indent=2, sort_keys=True) + "\n")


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
    panel each; ``bands`` = optional [F_z target, |F_x| limit, |T_y| limit] drawn as lines.
    With an interaction ``log``, its recorded steps are marked as in thesis Fig. 3.3:
    accepted points (red, about to increment) and the others (blue)."""
    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    t = trace.time_s
    for i, (ax, (label, name)) in enumerate(zip(axes, WRENCH_LABELS)):
        ax.plot(t, trace["wrench_measured"][:, i], lw=0.6, color="0.6", label="measured")
        if log is None:
            ax.plot(t, trace["wrench_true"][:, i], lw=1.4, color="C0", label="noise-free")
        else:
            rec, ok = log.wrench[:, i], log.accepted
            ax.plot(log.time_s[~ok], rec[~ok], "o", ms=3.5, color="C0",
                    label="correction / increment step")
            ax.plot(log.time_s[ok], rec[ok], "o", ms=4.5, color="C3", label="accepted point")
        if bands is not None and bands[i] is not None:
            for level in ([bands[i]] if i == 0 else [bands[i], -bands[i]]):
                ax.axhline(level, color="C2", lw=1, ls="--")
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


def plot_replays(traces, results, path: Path, target_N: float, shear_limit_N: float,
                 torque_limit_Nm: float, title: str, start_s: float) -> Path:
    """Thesis Figs. 3.7-3.9: measured F_z, T_y and F_x of each replay against the time since
    the profile started, as a fraction of that replay's profile duration (so that all speeds
    share one axis), with the acceptance bands."""
    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    order = (0, 2, 1)  # F_z, T_y, F_x as in the thesis
    colors = plt.cm.viridis(np.linspace(0, 0.9, max(len(results), 2)))
    for trace, result, color in zip(traces, results, colors):
        u = (trace.time_s - trace.extra.get("profile_start_s", start_s)) / result["duration_s"]
        style = "-" if result["acceptable"] else ":"
        for ax, i in zip(axes, order):
            ax.plot(u, trace["wrench_measured"][:, i], style, lw=0.9, color=color,
                    label=f"{result['speed']:g}x ({result['duration_s']:.1f} s)"
                          + ("" if result["acceptable"] else ", unacceptable"))
    axes[0].axhline(target_N, color="k", lw=0.8, ls="--")
    for level in (0.9 * target_N, 1.1 * target_N):
        axes[0].axhline(level, color="C7", lw=0.8, ls=":")
    for ax, limit in ((axes[1], torque_limit_Nm), (axes[2], shear_limit_N)):
        ax.axhline(limit, color="b", lw=1)
        ax.axhline(-limit, color="b", lw=1)
    for ax, i in zip(axes, order):
        ax.set_ylabel(WRENCH_LABELS[i][0])
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, ncol=3)
    axes[-1].set_xlabel("time since the profile started / profile duration")
    axes[-1].set_xlim(-0.3, 1.5)
    return _save(fig, path, title)


def plot_campaign(summary: dict, key: str, ylabel: str, path: Path, title: str) -> Path:
    """Thesis Figs. 4.3 (key ``iterations``) and 4.6 (``correction_share_percent``): the cell
    means with one standard deviation, against the measured normal-force increment; also
    ``duration_s``.  Cells with a failed trial are drawn hollow."""
    fig, ax = plt.subplots(figsize=(7, 4))
    for algorithm, variant, color, label in (
            ("heuristic", "as_written", "C3", "without stiffness estimation (Alg. 2)"),
            ("stiffness", "joint_by_joint", "C0", "with stiffness estimation (Alg. 3 as written)"),
            ("stiffness", "synchronized", "C2", "with stiffness estimation, synchronized (ours)")):
        rows = [r for r in summary["rows"] if r["algorithm"] == algorithm
                and r.get("variant", variant) == variant]
        if not rows:
            continue
        x = np.array([r["normal_force_increment_N"] for r in rows])
        y = np.array([r[f"{key}_mean"] for r in rows])
        ax.errorbar(x, y, yerr=[r[f"{key}_std"] for r in rows], fmt="-", color=color, capsize=3,
                    label=label)
        ok = np.array([r["all_succeeded"] for r in rows])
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
    strategies: left, sigma_bar (the model's own claim, Eq. 5.11, the latent std over the
    unexplored candidates; 0 once none is left, so not drawn there); right, on the fixed
    evaluation set, the true max error and twice the largest predicted latent std there (the
    GP's confidence is honest where the first is below the second).  Shared log y axis."""
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), sharey=True)
    for (strategy, run), color in zip(runs.items(), ("C0", "C3")):
        J = np.arange(1, len(run.sigma_bar_rad) + 1)
        sigma = np.asarray(run.sigma_bar_rad, dtype=float)
        drawn = sigma > 0
        axes[0].semilogy(J[drawn], sigma[drawn], "o-", color=color,
                         label=f"{strategy}: sigma_bar")
        if run.true_max_error_rad:
            axes[0].semilogy(J, run.true_max_error_rad, "^:", color=color, ms=4, alpha=0.7,
                             label=f"{strategy}: true max error (evaluation set)")
            axes[1].semilogy(J, run.true_max_error_rad, "o-", color=color,
                             label=f"{strategy}: true max error")
            axes[1].semilogy(J, 2.0 * np.asarray(run.sigma_bar_evaluation_rad), "s--",
                             color=color, ms=4, label=f"{strategy}: 2 x max predicted std")
            missed = [j for j, ok in zip(J, run.within_2sigma) if not ok]
            if missed:
                axes[1].semilogy(missed, [run.true_max_error_rad[j - 1] for j in missed], "x",
                                 color="k", ms=9, mew=2)
        axes[0].set_xticks(J)
        axes[1].set_xticks(J)
    if any(not ok for run in runs.values() for ok in run.within_2sigma):
        axes[1].plot([], [], "x", color="k", ms=9, mew=2, label="error above 2 x std")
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
