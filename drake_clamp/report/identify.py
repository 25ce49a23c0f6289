"""The identification's report (``drake-clamp identify``): its Markdown, its plots and the
identified scenario file."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import yaml  # noqa: E402

from drake_clamp.report.plots import _save  # noqa: E402  (titles, lays out, writes and closes)
from drake_clamp.scenario import Scenario  # noqa: E402


def _fmt(value, digits: int = 4) -> str:
    if value is None:
        return "none"
    if isinstance(value, bool):
        return "yes" if value else "no"
    return f"{value:.{digits}g}"


def identify_markdown(result: dict, problem) -> str:
    """``identify.md``: the parameters, every target, the sensitivity, what no candidate met."""
    lines = [f"# Identification of {problem.path}", "",
             f"{result['evaluations']} evaluations ({', '.join(f'{k} {v}' for k, v in result['evaluations_by_kind'].items())}), "
             f"{result['wall_time_s']:.0f} s on {result['backend']} (the study's trials "
             f"span {result['study_span_s']:.0f} s over all its runs); study kept in "
             f"`{result['storage']}` (rerun to resume or add trials). Misfit (chi-square of "
             f"the fit entries): {_fmt(result['misfit_default'])} at the defaults, "
             f"{_fmt(result['misfit_identified'])} identified (trial "
             f"{result['identified_trial']}, {result['identified_kind']}).", "",
             "## Parameters", "",
             "| parameter | field | default | identified | uncertainty | range | how |",
             "|---|---|---|---|---|---|---|"]
    for name, p in result["parameters"].items():
        lines.append(f"| {name} | `{p['field']}` | {_fmt(p['default'])} | {_fmt(p['value'])} | "
                     f"{_fmt(p['uncertainty'], 2)} | {_fmt(p['range'][0])} .. {_fmt(p['range'][1])} | "
                     f"{p['uncertainty_method']} |")
    lines += ["", "## Targets", "",
              "| target | role | source | run | measured | tolerance | default | identified | within | closest evaluated |",
              "|---|---|---|---|---|---|---|---|---|---|"]
    for t in result["targets"]:
        lines.append(f"| {t['name']} | {t['role']} | {t['source']} | {t['run']} | "
                     f"{_fmt(t['measured'])} | {_fmt(t['tolerance'])} | "
                     f"{_fmt(t['simulated_default'])} | {_fmt(t['simulated_identified'])} | "
                     f"{_fmt(t['within_tolerance'])} | {_fmt(t['closest_evaluated'])} |")
    frac = result["validation_within_tolerance"]
    lines += ["", f"Validation entries within tolerance: {_fmt(frac, 3)}; fit entries: "
              f"{_fmt(result['fit_within_tolerance'], 3)}.", ""]
    missed = [t for t in result["targets"] if not t["met_by_any_evaluated"]]
    if missed:
        lines += ["## What no evaluated candidate met", ""]
        for t in missed:
            gap = None if t["closest_evaluated"] is None else t["closest_evaluated"] - t["measured"]
            lines.append(f"- **{t['name']}** ({t['role']}): measured {_fmt(t['measured'])} "
                         f"+- {_fmt(t['tolerance'])}; the closest of {result['evaluations']} "
                         f"candidates in the ranges gave {_fmt(t['closest_evaluated'])} "
                         f"({_fmt(gap, 3)} off, {_fmt(None if gap is None else abs(gap) / t['tolerance'], 3)} "
                         "tolerances): the declared parameters cannot reach it; the station "
                         "lacks what moves this figure (see the sensitivity below and docs/identify.md).")
        lines.append("")
    screen = result.get("sensitivity")
    if screen:
        names = list(result["parameters"])
        lines += [f"## Sensitivity (Morris, {screen['trajectories']} trajectories, "
                  f"{screen['evaluations']} candidates): mu* in each target's units", "",
                  "| target | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
        for output, by in screen["by_output"].items():
            cells = ["failed runs" for _ in names] if by is None else \
                [f"{by[n]['mu_star']:.3g}" for n in names]
            lines.append(f"| {output} | " + " | ".join(cells) + " |")
        lines.append("")
    lines.append(f"Identified scenario: `{result['scenario']}` (use it with --config).")
    return "\n".join(lines)


def identify_plots(result: dict, problem, out: Path) -> list[Path]:
    """``identify_parameters.png`` (each identified value and its uncertainty across its
    range), ``identify_targets.png`` (each target's residual in tolerances, at the default and
    identified), ``identify_history.png`` (misfit per trial) and, with a screen,
    ``identify_sensitivity.png``."""
    paths = []
    params = result["parameters"]
    fig, ax = plt.subplots(figsize=(7.5, 1.8 + 0.55 * len(params)))
    for k, (name, p) in enumerate(params.items()):
        low, high = p["range"]
        span = (lambda x: (np.log(x) - np.log(low)) / (np.log(high) - np.log(low))) \
            if next(q for q in problem.parameters if q.name == name).log else \
            (lambda x: (x - low) / (high - low))
        ax.plot([0, 1], [k, k], color="0.8", lw=6, solid_capstyle="butt")
        ax.plot(span(p["default"]), k, "s", color="C7", label="default" if k == 0 else None)
        if p["uncertainty"]:
            lo, hi = max(p["value"] - p["uncertainty"], low), min(p["value"] + p["uncertainty"], high)
            ax.plot([span(lo), span(hi)], [k, k], color="C0", lw=2)
        ax.plot(span(p["value"]), k, "o", color="C0", label="identified" if k == 0 else None)
        u = "" if not p["uncertainty"] else f" +- {p['uncertainty']:.2g}"
        ax.text(1.03, k, f"{p['value']:.4g}{u}", va="center", fontsize=8)
    ax.set_yticks(range(len(params)), [f"{n}\n[{p['range'][0]:.3g}, {p['range'][1]:.3g}]"
                                       for n, p in params.items()], fontsize=7)
    ax.set_xlim(-0.02, 1.35)
    ax.set_ylim(-0.6, len(params) - 0.4)
    ax.set_xlabel("position in the plausible range (log scale where the range is)")
    ax.legend(loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=2, fontsize=8, frameon=False)
    paths.append(_save(fig, out / "identify_parameters.png", None))

    targets = result["targets"]
    fig, ax = plt.subplots(figsize=(7.5, 1.8 + 0.5 * len(targets)))
    for k, t in enumerate(targets):
        tol = t["tolerance"]
        for key, marker, color in (("simulated_default", "s", "C7"), ("simulated_identified", "o", "C0")):
            if t[key] is not None:
                ax.plot((t[key] - t["measured"]) / tol, k, marker, color=color,
                        label=key.replace("simulated_", "") if k == 0 else None)
    ax.axvspan(-1, 1, color="C2", alpha=0.15, label="within tolerance")
    ax.set_yticks(range(len(targets)), [f"{t['name']} ({t['role']})" for t in targets], fontsize=8)
    ax.axvline(0, color="k", lw=0.5)
    ax.set_xlabel("(simulated - measured) / tolerance")
    ax.set_ylim(-0.6, len(targets) - 0.4)
    ax.legend(loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=3, fontsize=8, frameon=False)
    paths.append(_save(fig, out / "identify_targets.png", None))

    fig, ax = plt.subplots(figsize=(7, 3.5))
    history = [h for h in result["history"] if h["misfit"] is not None]
    kinds = sorted({h["kind"] for h in history})
    for j, kind in enumerate(kinds):
        hs = [h for h in history if h["kind"] == kind]
        ax.plot([h["trial"] for h in hs], [h["misfit"] for h in hs], "o", color=f"C{j}", label=kind)
    order = sorted(history, key=lambda h: h["trial"])
    ax.plot([h["trial"] for h in order], np.minimum.accumulate([h["misfit"] for h in order]),
            color="k", lw=1, label="best so far")
    ax.set_yscale("log")
    ax.set_xlabel("trial")
    ax.set_ylabel("misfit (chi-square of the fit entries)")
    ax.legend(fontsize=8)
    paths.append(_save(fig, out / "identify_history.png", "misfit per trial"))

    screen = result.get("sensitivity")
    if screen:
        outputs = [o for o, by in screen["by_output"].items() if by is not None]
        names = list(params)
        fig, ax = plt.subplots(figsize=(7, 0.8 + 0.45 * len(outputs)))
        scale = {t["name"]: t["tolerance"] for t in targets}
        for j, name in enumerate(names):
            values = [screen["by_output"][o][name]["mu_star"] / scale.get(o, 1.0) for o in outputs]
            ax.barh(np.arange(len(outputs)) + (j - len(names) / 2) * 0.8 / len(names), values,
                    height=0.8 / len(names), label=name)
        ax.set_yticks(range(len(outputs)), outputs, fontsize=8)
        ax.set_xlabel("Morris mu* / the target's tolerance")
        ax.legend(fontsize=7)
        paths.append(_save(fig, out / "identify_sensitivity.png", "which parameter moves which target"))
    return paths


def _differences(value, default, prefix: str = "") -> dict:
    """Every field of ``value`` (a dataclass) that differs from ``default``, dotted."""
    out = {}
    for f in dataclasses.fields(value):
        a, b = getattr(value, f.name), getattr(default, f.name)
        if dataclasses.is_dataclass(a):
            out.update(_differences(a, b, f"{prefix}{f.name}."))
        elif a != b:
            out[f"{prefix}{f.name}"] = list(a) if isinstance(a, (list, tuple)) else a
    return out


def scenario_yaml(problem, base: Scenario, result: dict) -> str:
    """The identified scenario as a scenario file: every field of ``base`` that differs
    from the thesis's defaults, then the identified parameters, nested as a file holds
    them; a header says where the values come from."""
    from drake_clamp.experiments.identify import candidate_scenario

    values = {name: p["value"] for name, p in result["parameters"].items()}
    identified = candidate_scenario(base, problem.parameters, values)
    data: dict = {}
    for name, value in _differences(identified, Scenario()).items():
        section = data
        *path, last = name.split(".")
        for part in path:
            section = section.setdefault(part, {})
        section[last] = value.item() if hasattr(value, "item") else value
    header = [f"# The identified station: drake-clamp identify on {problem.path}",
              f"# ({result['evaluations']} evaluations; misfit {_fmt(result['misfit_default'])} "
              f"at the defaults, {_fmt(result['misfit_identified'])} identified).",
              "# Every field that differs from the thesis's defaults; use with --config."]
    for name, p in result["parameters"].items():
        header.append(f"#   {name} ({p['field']}): {p['value']:.6g} +- {_fmt(p['uncertainty'], 2)} "
                      f"in [{p['range'][0]:g}, {p['range'][1]:g}]")
    return "\n".join(header) + "\n" + yaml.safe_dump(data, sort_keys=False)
