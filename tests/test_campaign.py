"""Where a campaign runs (``drake_clamp.experiments.campaign``): results in task order on
every backend, so the same seeds give the same tables on joblib and on a Dask cluster."""

import json
import os
import time

import pytest

from drake_clamp.cli import main
from drake_clamp.experiments import campaign as campaign_module
from drake_clamp.experiments.campaign import (LOCAL, Backend, SchedulerError, connect,
                                              run_tasks)
from drake_clamp.experiments.chapter4 import ThresholdProcedure, campaign
from drake_clamp.scenario import load_scenario


def square_after(x: int, delay_s: float) -> tuple[int, int]:
    """x^2 after ``delay_s`` of sleep, and the process that computed it."""
    time.sleep(delay_s)
    return x * x, os.getpid()


# The first tasks sleep longest: on two workers the later ones finish first.
TASKS = [(k, 0.1 * (5 - k)) for k in range(6)]
SQUARES = [k * k for k in range(6)]


@pytest.mark.parametrize("jobs", [1, 2])
def test_run_tasks_returns_results_in_task_order_on_joblib(jobs):
    results = run_tasks(square_after, TASKS, Backend("joblib", jobs), "squares",
                        show_progress=False)
    assert [value for value, _ in results] == SQUARES
    in_process = {pid for _, pid in results} == {os.getpid()}
    assert in_process == (jobs == 1)  # one job runs in this process, two in workers
    assert run_tasks(square_after, [], Backend("joblib", jobs), show_progress=False) == []


def test_backend_is_checked_when_it_is_made_and_says_where_it_runs():
    with pytest.raises(ValueError, match="'joblib' or 'dask'"):
        Backend("ray")
    with pytest.raises(ValueError, match="needs the dask backend"):
        Backend("joblib", scheduler="tcp://127.0.0.1:8786")
    with pytest.raises(ValueError, match=r"jobs must be >= 1 \(got 0\)"):
        Backend("joblib", 0)
    for address in ("foo", "tcp://host", "tcp://host:port", "http://host:8786"):
        with pytest.raises(ValueError, match="is not a Dask scheduler address"):
            Backend("dask", scheduler=address)
    assert LOCAL == Backend("joblib", 1)
    assert Backend("joblib", 2).description == "joblib, 2 local process(es)"
    assert Backend("dask", 3).description == "dask, local cluster of 3 worker(s)"
    assert Backend("dask", scheduler="tcp://10.0.0.5:8786").description == \
        "dask, scheduler tcp://10.0.0.5:8786"


def test_an_unreachable_scheduler_is_one_line_after_the_timeout(monkeypatch):
    start = time.perf_counter()
    with pytest.raises(SchedulerError) as error:
        connect("tcp://127.0.0.1:1", timeout_s=0.5)  # nothing listens on port 1
    assert time.perf_counter() - start < 10
    message = str(error.value)
    assert "\n" not in message and message.startswith(
        "cannot reach a Dask scheduler at tcp://127.0.0.1:1 within 0.5 s")
    monkeypatch.setattr(campaign_module, "SCHEDULER_TIMEOUT_S", 0.5)
    with pytest.raises(SchedulerError, match="within 0.5 s"):  # the default, at call time
        run_tasks(square_after, TASKS, Backend("dask", scheduler="tcp://127.0.0.1:1"),
                  show_progress=False)


@pytest.fixture(scope="module")
def cluster():
    """Two single-threaded worker processes on localhost, as `dask worker --nthreads 1`."""
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as local:
        local.wait_for_workers(2, timeout=60)
        yield local


def test_run_tasks_returns_results_in_task_order_on_a_dask_cluster(cluster):
    results = run_tasks(square_after, TASKS, Backend("dask", scheduler=cluster.scheduler_address),
                        "squares", show_progress=False)
    assert [value for value, _ in results] == SQUARES
    assert os.getpid() not in {pid for _, pid in results}


def test_run_tasks_on_dask_without_a_scheduler_starts_and_closes_a_local_cluster():
    results = run_tasks(square_after, TASKS, Backend("dask", 2), show_progress=False)
    assert [value for value, _ in results] == SQUARES
    assert os.getpid() not in {pid for _, pid in results}  # on the cluster's workers


SHORT = """
heuristic:
  target_normal_force_N: 2.0
  settle_s: 0.8
stiffness:
  target_normal_force_N: 2.0
  settle_s: 0.8
"""


@pytest.mark.slow  # two whole campaigns; the tasks' order and errors on a cluster: the tests above
def test_a_campaign_on_a_dask_cluster_gives_the_same_table_as_on_joblib(cluster, tmp_path,
                                                                        monkeypatch, capsys):
    """Table 4.2's campaign (2 trials, the cell nearest 1 N of each method, both algorithms
    to 2 N: about 6 s of trials on 2 cores; and one drawn world, one trial a cell) on joblib,
    and through the command line on the
    cluster's scheduler: the same rows, number for number.  (To 2 N rather than 4 N and
    with 0.8 s settles, as test_control's end-to-end run: the test is about where the trials
    run, not what they measure, and the shorter trials are half the time.)"""
    config = tmp_path / "short.yaml"
    config.write_text(SHORT)
    scenario = load_scenario(config)
    on_joblib = campaign(scenario, trials=2, backend=Backend("joblib", 2), cells_per_method=1,
                         worlds=1, world_trials=1)  # and one drawn world, one trial a cell
    assert len(on_joblib.rows) == 5  # the heuristic and four setups of Algorithm 3
    assert [(t.method, t.seed) for t in on_joblib.trials] == [
        (method, seed) for method in ("as_written", "joint_by_joint", "synchronized_12_probes",
                                      "synchronized_6_probes", "synchronized_model_start")
        for seed in (0, 1)]

    # The job around the campaign: the threshold procedure and the example trials (Figs. 4.4
    # and 4.5) are not what this test is about.
    import drake_clamp.experiments.chapter4 as chapter4
    monkeypatch.setattr(chapter4, "threshold_procedure", lambda scenario: ThresholdProcedure(
        [7.5] * 3, [0.15] * 3, 7.5, 0.15, 1))
    monkeypatch.setattr(chapter4, "example_trials", lambda scenario, summary: [])
    out, summary_path = tmp_path / "ch4", tmp_path / "ch4.json"
    address = cluster.scheduler_address
    assert main(["compare-stiffness", "--scheduler", address, "--config", str(config),
                 "--trials", "2", "--cells", "1", "--worlds", "1", "--world-trials", "1",
                 "--out", str(out),
                 "--json", str(summary_path)]) == 0
    assert f"Dask scheduler {address}: 2 worker(s), 2 thread(s)" in capsys.readouterr().out
    on_dask = json.loads(summary_path.read_text())
    assert on_dask == json.loads((out / "compare_stiffness.json").read_text())
    assert on_dask["backend"] == f"dask, scheduler {address}"
    assert 0 < on_dask["wall_time_s"] < 600
    # Exactly, not approximately: the same seeds give the same runs on any backend.
    joblib_json = json.loads(json.dumps(on_joblib.as_dict()))
    for key in ("rows", "iteration_ratio_at_1N", "time_ratio_at_1N", "ratios_by_variant",
                "heuristic_force_gain_N_per_mm", "trials_per_cell", "worlds",
                "time_ratio_at_1N_by_world", "nominal_world"):
        assert on_dask[key] == joblib_json[key], key


def refuse(field_name: str) -> None:
    """Raises the scenario's own error, whose ``__init__`` takes two arguments."""
    from drake_clamp.scenario import ScenarioError
    raise ScenarioError(field_name, "must be positive (got -1)")


def test_every_user_error_pickles_with_its_message_and_fields():
    import pickle

    from drake_clamp.errors import OptionError, UserError
    from drake_clamp.scenario import ScenarioError
    from drake_clamp.scenario.fields import ConfigFileError
    for error in (ScenarioError("station.beam.width_m", "must be positive"),
                  ConfigFileError("a.yaml", "not found"), OptionError("--jobs: at least 1"),
                  UserError("bad")):
        again = pickle.loads(pickle.dumps(error))
        assert type(again) is type(error) and str(again) == str(error)
        assert vars(again) == vars(error)
    assert pickle.loads(pickle.dumps(ScenarioError("a.b", "why"))).field_name == "a.b"


@pytest.mark.parametrize("backend", ["joblib", "dask"])
def test_a_user_error_in_a_worker_reaches_the_caller_as_itself(backend, cluster):
    from drake_clamp.scenario import ScenarioError
    where = Backend("joblib", 2) if backend == "joblib" else \
        Backend("dask", scheduler=cluster.scheduler_address)
    with pytest.raises(ScenarioError, match=r"^scenario field 'station.beam.width_m': must be "
                                            r"positive \(got -1\)$"):
        run_tasks(refuse, [("station.beam.width_m",)] * 2, where, show_progress=False)
