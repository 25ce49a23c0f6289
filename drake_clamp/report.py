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


def plot_wrench(trace, path: Path, title: str, bands=None) -> Path:
    """F_z, F_x and T_y against time (measured, with the noise-free value), one panel each;
    ``bands`` = optional [F_z target, |F_x| limit, |T_y| limit] drawn as lines."""
    fig, axes = plt.subplots(3, 1, figsize=(8, 7.5), sharex=True)
    t = trace.time_s
    for i, (ax, (label, name)) in enumerate(zip(axes, WRENCH_LABELS)):
        ax.plot(t, trace["wrench_measured"][:, i], lw=0.6, color="0.6", label="measured")
        ax.plot(t, trace["wrench_true"][:, i], lw=1.4, color="C0", label="noise-free")
        if bands is not None and bands[i] is not None:
            levels = [bands[i]] if i == 0 else [bands[i], -bands[i]]
            for level in levels:
                ax.axhline(level, color="C3", lw=1, ls="--")
        ax.set_ylabel(label)
        ax.set_title(name, fontsize=9, loc="left")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="lower right", fontsize=8)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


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
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path

