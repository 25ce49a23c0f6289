"""The preflight every command shares: everything a command was given, checked before it
simulates anything; what it refuses is a ``drake_clamp.errors.UserError`` (one line, exit
status 2).  What a command adds is said in its own module (``drake_clamp.commands``:
``STATION_KINDS``, ``CHECKS_REACH``, ``REPORT_FOLDER``, ``plan``)."""

from __future__ import annotations

from pathlib import Path

from drake_clamp.commands import module
from drake_clamp.errors import OptionError
from drake_clamp.experiments.campaign import Backend
from drake_clamp.report.output import prepare_report_dir, say
from drake_clamp.scenario import Scenario, ScenarioError


def _at_least(option: str, value: int | None, least: int, why: str = "") -> None:
    if value is not None and value < least:
        raise OptionError(f"{option}: must be at least {least}{why} (got {value})")


def preflight(command: str, scenario: Scenario, *, out: str | Path | None = None,
              json_path: str | Path | None = None, html_path: str | Path | None = None,
              trials: int | None = None, heuristic_trials: int | None = None,
              repeats: int | None = None, backend: Backend | None = None, sweep=None):
    """Everything ``command`` was given, checked before it simulates anything, in this order:
    the station's kind (one of the command's ``STATION_KINDS``, default the planar station
    alone), the counts (``--trials``, ``--heuristic-trials``, ``--repeats``), the paths it will write
    (``json_path``, ``html_path``), the scenario's chapter-5 locations (the command's
    ``CHECKS_REACH``), a sweep's grid (``sweep``: ``commands.sweep.plan``'s arguments as a
    dict; every point's scenario built and validated), the Dask scheduler of ``backend``
    (reached) and last the report folder ``out`` (made, so that a folder that cannot be made
    stops here; only checked, or not at all, as the command's ``REPORT_FOLDER`` says).  The
    hardware commands check their own files and options (``drake_clamp.hardware``) before
    they read anything.  Raises a ``UserError`` naming what it refuses; returns the sweep's
    plan (None for the other commands)."""
    from drake_clamp.report.output import check_output_dir, check_output_file
    from drake_clamp.station.station import check_reach

    job = module(command)
    kinds = getattr(job, "STATION_KINDS", ("planar",))
    if scenario.station.kind not in kinds:
        raise ScenarioError("station.kind", f"drake-clamp {command} runs on the "
                            f"{' or the '.join(kinds)} station, not {scenario.station.kind!r}")
    _at_least("--trials", trials, 2, ", for a standard deviation")
    _at_least("--heuristic-trials", heuristic_trials, 1)
    _at_least("--repeats", repeats, 1)
    if json_path:
        check_output_file(json_path, "--json")
    if html_path:
        check_output_file(html_path, "--html")
    if getattr(job, "CHECKS_REACH", False):
        check_reach(scenario)
    plan = job.plan(scenario, **sweep) if hasattr(job, "plan") else None
    if backend is not None and backend.scheduler:
        reach_scheduler(backend.scheduler)
    report_folder = getattr(job, "REPORT_FOLDER", "made")
    if report_folder == "checked":
        check_output_dir(out)
    elif out is not None and report_folder == "made":
        prepare_report_dir(out)
    return plan


def reach_scheduler(address: str) -> None:
    """Connects to the Dask scheduler at ``address`` (``campaign.SCHEDULER_TIMEOUT_S``) and
    says how many workers it has; an ``OptionError`` if nothing answers there."""
    from drake_clamp.experiments.campaign import SchedulerError, connect

    try:
        client = connect(address)
    except SchedulerError as error:
        raise OptionError(f"--scheduler: {error}") from None
    try:
        threads = client.nthreads()
    finally:
        client.close()
    say(f"Dask scheduler {address}: {len(threads)} worker(s), {sum(threads.values())} "
        "thread(s)" + ("" if threads else "; the campaign waits until a worker connects "
                       f"(dask worker {address} --nthreads 1)"))
