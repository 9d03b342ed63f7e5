"""The jobs layer: executors (local processes, Ray), the campaign runner, the AT metric."""

from __future__ import annotations

import csv
import importlib.util
import json
import os

import numpy as np
import pytest

from nauts_drake.evaluation.metrics import AdaptationTime
from nauts_drake.jobs.executors import THREAD_VARIABLES, Executor
from tests.conftest import DIAGRAMS


def square_or_fail(task: dict) -> dict:
    """A task for the executors (module level: worker processes import it)."""
    if task["x"] < 0:
        raise ValueError("negative input")
    return {"y": task["x"] ** 2, "pid": os.getpid()}


def test_local_executor_runs_tasks_in_processes_and_returns_errors():
    tasks = [{"x": k} for k in range(6)] + [{"x": -1}]
    results = dict(Executor("local", workers=2).Map(square_or_fail, tasks))
    assert sorted(results) == list(range(7))
    assert [results[k]["y"] for k in range(6)] == [k * k for k in range(6)]
    assert results[6]["error"] == "ValueError: negative input"
    assert "Traceback" in results[6]["traceback"]
    assert os.getpid() not in {r["pid"] for r in results.values() if "pid" in r}


def square_or_die(task: dict) -> dict:
    if task["x"] < 0:
        os._exit(3)  # the worker process dies (as one killed for memory does)
    return {"y": task["x"] ** 2, "pid": os.getpid()}


def test_local_workers_are_replaced_and_a_dying_task_is_an_error():
    tasks = [{"x": k} for k in range(7)] + [{"x": -1}]
    results = dict(Executor("local", workers=2, tasks_per_worker=2).Map(square_or_die, tasks))
    assert [results[k]["y"] for k in range(7)] == [k * k for k in range(7)]
    assert "worker process died" in results[7]["error"]
    assert len({r["pid"] for r in results.values() if "pid" in r}) >= 3  # workers replaced


def test_a_long_single_worker_job_runs_in_retired_workers_and_a_short_one_in_the_caller():
    # A process that builds diagram after diagram never frees them (Drake 1.51), so a
    # one-worker job longer than a worker's quota must not run in the calling process.
    short = dict(Executor("local", workers=1, tasks_per_worker=3).Map(
        square_or_fail, [{"x": k} for k in range(3)]))
    assert {r["pid"] for r in short.values()} == {os.getpid()}
    tasks = [{"x": k} for k in range(7)] + [{"x": -1}]
    long = dict(Executor("local", workers=1, tasks_per_worker=3).Map(square_or_fail, tasks))
    assert [long[k]["y"] for k in range(7)] == [k * k for k in range(7)]
    assert long[7]["error"] == "ValueError: negative input"
    pids = [long[k]["pid"] for k in range(7)] + [os.getpid()]
    assert os.getpid() not in pids[:-1]
    assert max(pids.count(pid) for pid in set(pids[:-1])) <= 3  # each worker retired after 3


def worker_threads(task: dict) -> dict:
    import numpy  # noqa: F401  (the worker's BLAS starts as the environment says)

    return {name: os.environ.get(name) for name in THREAD_VARIABLES}


def test_local_workers_get_one_thread_each_unless_told_otherwise():
    before = dict(os.environ)
    one = dict(Executor("local", workers=2).Map(worker_threads, [{}, {}]))
    assert all(result == {name: "1" for name in THREAD_VARIABLES} for result in one.values())
    three = dict(Executor("local", workers=2, worker_threads=3).Map(worker_threads, [{}]))
    assert three[0] == {name: "3" for name in THREAD_VARIABLES}
    assert dict(os.environ) == before  # the parent's environment is restored
    inherited = dict(Executor("local", workers=2, worker_threads=None).Map(worker_threads, [{}]))
    assert inherited[0] == {name: os.environ.get(name) for name in THREAD_VARIABLES}


@pytest.mark.slow
def test_ray_executor_runs_the_same_tasks():
    if importlib.util.find_spec("ray") is None:
        if os.environ.get("CI"):
            pytest.fail("ray is not installed; .ci/run must install the [ray] extra")
        pytest.skip("ray not installed (pip install -e .[ray])")
    import ray

    tasks = [{"x": k} for k in range(6)] + [{"x": -2}]
    try:
        results = dict(Executor("ray", workers=2, tasks_per_worker=2).Map(square_or_fail, tasks))
    finally:
        ray.shutdown()
    assert [results[k]["y"] for k in range(6)] == [0, 1, 4, 9, 16, 25]
    assert results[6]["error"] == "ValueError: negative input"
    # Workers are retired as the local pools' are (a Drake diagram is never freed in-process).
    pids = [results[k]["pid"] for k in range(6)]
    assert max(pids.count(pid) for pid in pids) <= 2


def test_adaptation_time_of_a_slowdown_in_unseen_terrain():
    t = np.arange(0, 20, 0.05)
    speed = np.where(t < 5, 1.0, np.where(t < 8, 0.2, 0.9))  # enters at 5 s, slow for 3 s
    x = np.concatenate([[0.0], np.cumsum(speed[1:] * 0.05)])
    pose = np.zeros((len(t), 6))
    pose[:, 0] = x
    unseen = t >= 5.0
    at = AdaptationTime(t, pose, np.full(len(t), 0.8), unseen)
    assert at == pytest.approx(3.0 + 0.35, abs=0.3)  # back above 0.5 m/s, smoothing lag
    steady = AdaptationTime(t, pose, np.full(len(t), 0.8), t >= 20)
    assert steady is None  # never entered unseen ground
    no_slowdown = pose.copy()
    no_slowdown[:, 0] = t
    assert AdaptationTime(t, no_slowdown, np.ones(len(t)), unseen) == 0.0


def test_fixed_speed_comes_from_the_registry():
    from nauts_drake.evaluation.report import SummarizeTrials

    result = {"reached_goal": True, "failure": None, "time_s": 20.0, "distance_m": 15.0,
              "adaptation_time_s": 1.0, "fixed_speed": False}
    rows = SummarizeTrials([{"diagram": "d", "controller": c, "result": result}
                            for c in ("MinSteering", "GoToGoal")])
    assert [row.fixed_speed for row in rows] == [True, False]


def test_paper_table_puts_ours_beside_the_papers_figures():
    from nauts_drake.evaluation.report import FormatPaperTable, SummarizeTrials

    def trial(controller, goal, time_s=50.0, at=None):
        return {"diagram": "forest", "controller": controller,
                "result": {"reached_goal": goal, "failure": None if goal else "stuck",
                           "time_s": time_s, "distance_m": 30.0, "adaptation_time_s": at}}

    rows = SummarizeTrials([trial("Nauts", True, 20.0, 2.0), trial("Nauts", False),
                            trial("Badgr", True, 30.0, 1.0), trial("GoToGoal", True, 25.0)])
    lines = FormatPaperTable(rows, "forest").splitlines()
    assert lines[0] == "| Metrics | MPPI | TRAL | BADGR | LaND | NAUTS | GoToGoal |"
    assert lines[2] == ("| FR (/10) | not run (5) | not run (5) | 0 (4) | not run (7) | 5 (2) "
                        "| 0 |")
    assert lines[3].endswith("| 30.00 (26.17) | not run (33.98) | 20.00 (24.21) | 25.00 |")
    # AT: "—" for the fixed-speed BADGR (as the paper prints), the mean for NAUTS
    assert lines[5] == ("| AT (s) | not run (10.04) | not run (11.93) | — (—) | not run (—) "
                        "| 2.00 (7.32) | — |")


def test_campaign_tabulates_resumes_and_records_errors(tmp_path, monkeypatch):
    import nauts_drake.run as run
    from nauts_drake.jobs.campaign import Campaign

    real = run.Simulate

    def fails_on_seed_1(spec, **kwargs):
        if spec.scenario.seed == 1 and type(spec.controller).__name__ == "ScriptedTwist":
            raise RuntimeError("solver exploded")
        return real(spec, **kwargs)

    monkeypatch.setattr(run, "Simulate", fails_on_seed_1)
    out = tmp_path / "campaign"
    rows = Campaign([str(DIAGRAMS / "flat_goto.yaml")], ["gotogoal", "scriptedtwist"], 2, out,
                    progress=False)
    by_controller = {row.controller: row for row in rows}
    pursuit, scripted = by_controller["GoToGoal"], by_controller["ScriptedTwist"]
    assert (pursuit.trials, pursuit.successes, pursuit.failure_rate) == (2, 2, 0.0)
    tt = pursuit.values["time_s"]
    assert len(tt) == 2 and all(10 < t < 25 for t in tt)
    # ScriptedTwist drives 4 m straight, then stops: stuck, far from the goal.
    assert (scripted.errors, scripted.failures["stuck"], scripted.failure_rate) == (1, 1, 10.0)
    error = out / "trials" / "flat_goto" / "ScriptedTwist" / "seed1" / "error.txt"
    assert "solver exploded" in error.read_text()
    with open(out / "results.csv") as f:
        table = list(csv.DictReader(f))
    assert len(table) == 4 and {r["controller"] for r in table} == {"GoToGoal", "ScriptedTwist"}
    report = (out / "results.md").read_text()
    assert "| flat_goto | GoToGoal | 2 | 0.0 |" in report
    assert "paper's layout" not in report  # flat_goto is not a scenario of the paper's tables

    # Resume: finished trials are kept as they are; the failed one runs again.
    result = out / "trials" / "flat_goto" / "GoToGoal" / "seed0" / "result.json"
    before = result.stat().st_mtime_ns
    monkeypatch.setattr(run, "Simulate", real)
    rows = Campaign([str(DIAGRAMS / "flat_goto.yaml")], ["gotogoal", "scriptedtwist"], 2, out,
                    resume=True, progress=False)
    assert result.stat().st_mtime_ns == before
    assert {row.controller: row.errors for row in rows} == {"GoToGoal": 0, "ScriptedTwist": 0}
    assert not error.exists()


@pytest.mark.slow
def test_ray_collects_the_same_shards_as_local_processes(tmp_path):
    if importlib.util.find_spec("ray") is None:
        if os.environ.get("CI"):
            pytest.fail("ray is not installed; .ci/run must install the [ray] extra")
        pytest.skip("ray not installed (pip install -e .[ray])")
    import ray

    from nauts_drake.data.shards import ARRAYS, ReadShard
    from nauts_drake.jobs.collect import Collect

    kwargs = dict(policies=["max_speed"], terrains=["concrete"], samples=40, seed=2,
                  progress=False)
    Collect(out=tmp_path / "local", **kwargs)
    try:
        Collect(out=tmp_path / "ray", executor="ray", **kwargs)
    finally:
        ray.shutdown()
    local = sorted((tmp_path / "local").glob("*/*.npz"))
    remote = sorted((tmp_path / "ray").glob("*/*.npz"))
    assert [p.name for p in local] == [p.name for p in remote] and local
    for a, b in zip(local, remote, strict=True):
        for key in ARRAYS:
            np.testing.assert_array_equal(ReadShard(a).arrays[key], ReadShard(b).arrays[key])


def test_job_commands_refuse_bad_input_with_one_line(tmp_path, capsys):
    from nauts_drake.cli import main

    (tmp_path / "full" / "MaxSpeed").mkdir(parents=True)
    (tmp_path / "full" / "MaxSpeed" / "concrete_e00000.npz").write_bytes(b"x")
    cases = [
        (["collect", "--policy", "gotogoal", "--samples", "10", "--out", str(tmp_path / "a")],
         "GoToGoal is not a demonstrator"),
        (["collect", "--policy", "nope", "--samples", "10", "--out", str(tmp_path / "a")],
         "unknown controller block 'nope'"),
        (["collect", "--policy", "max_speed", "--terrain", "moon", "--samples", "10",
          "--out", str(tmp_path / "a")], "--terrain moon"),
        (["collect", "--policy", "max_speed", "--samples", "10", "--workers", "0",
          "--out", str(tmp_path / "a")], "--workers 0"),
        (["collect", "--policy", "max_speed", "--samples", "10", "--out",
          str(tmp_path / "full")], "pass --resume"),
        (["data", "summary", str(tmp_path / "nothing")], "no such dataset folder"),
        (["data", "summary", str(tmp_path / "full")], "concrete_e00000.npz: not a shard"),
        (["campaign", "--diagram", str(DIAGRAMS / "flat_goto.yaml"), "--trials", "0",
          "--out", str(tmp_path / "c")], "--trials 0"),
        (["campaign", "--diagram", str(DIAGRAMS / "flat_goto.yaml"), "--set",
          "scenario.seed=-4", "--out", str(tmp_path / "c")], "scenario.seed"),
    ]
    for argv, words in cases:
        assert main(argv) == 2, argv
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and words in err[0], (argv, err)
    assert not (tmp_path / "a").exists() and not (tmp_path / "c").exists()


def test_blocks_lists_the_demonstrators_as_privileged(capsys):
    from nauts_drake.cli import main

    assert main(["blocks", "--kind", "controller"]) == 0
    out = capsys.readouterr().out
    for tag in ("GoToGoal", "MaxSpeed", "ObstacleAvoidance", "MinSteering",
                "AdaptiveManeuvers", "NoBias"):
        assert tag in out
    lines = {line.split()[0]: line for line in out.splitlines()[1:]}
    assert "privileged" in lines["MaxSpeed"] and "privileged" not in lines["GoToGoal"]


def test_campaign_refuses_clashing_names_other_settings_and_reruns_a_corrupt_result(
        tmp_path, capsys):
    from nauts_drake.cli import main

    flat = str(DIAGRAMS / "flat_goto.yaml")
    other = tmp_path / "other" / "flat_goto.yaml"
    other.parent.mkdir()
    other.write_text((DIAGRAMS / "flat_goto.yaml").read_text().replace("seed: 0", "seed: 5"))
    (tmp_path / "file").write_text("x")
    out = tmp_path / "c"
    cases = [
        (["--diagram", flat, str(other)], "same name 'flat_goto'"),
        (["--diagram", flat, flat], "named twice"),
        (["--diagram", flat, "--controller", "gotogoal", "GoToGoal"],
         "names the block GoToGoal already named by gotogoal"),
        (["--diagram", flat, "--out", str(tmp_path / "file")], "is a file"),
        (["--diagram", flat, "--workers", "512"], "--workers 512"),
    ]
    for extra, words in cases:
        argv = ["campaign", "--trials", "1", "--quiet", *extra]
        if "--out" not in extra:
            argv += ["--out", str(out)]
        assert main(argv) == 2, argv
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and words in err[0], (extra, err)
    assert not out.exists()
    # A finished campaign of one trial (ScriptedTwist: a few seconds), then a resume with
    # another trial count or override is refused, naming the difference.
    base = ["campaign", "--diagram", flat, "--controller", "scriptedtwist", "--quiet",
            "--out", str(out), "--set", "scenario.time_limit=6"]
    assert main([*base, "--trials", "1"]) == 0
    capsys.readouterr()
    for extra, words in ((["--trials", "2", "--resume"], "trials: 1 there, 2 here"),
                         (["--trials", "1", "--resume", "--set", "scenario.time_limit=7"],
                          "overrides")):
        assert main([*base, *extra]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and words in err[0], (extra, err)
    # A corrupt result.json is run again on resume, not a traceback; the temp file a killed
    # run left beside it is removed.
    result = out / "trials" / "flat_goto" / "ScriptedTwist" / "seed0" / "result.json"
    good = json.loads(result.read_text())
    result.write_text('{"reached_goal": tr')
    stale = result.parent / ".logs.npz.k2j4xq.tmp"
    stale.write_bytes(b"half a file")
    assert main([*base, "--trials", "1", "--resume"]) == 0
    assert json.loads(result.read_text())["time_s"] == good["time_s"]
    assert not stale.exists()


@pytest.mark.slow
def test_sigterm_to_a_campaign_stops_its_queue_and_keeps_what_finished(tmp_path):
    """SIGTERM to a campaign's main process: exit 143 with one line; no trial finishes after
    the signal (the workers are stopped, the queue cancelled); the finished trials stay and a
    resume completes the campaign."""
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "c"
    argv = [sys.executable, "-m", "nauts_drake.cli", "campaign", "--diagram",
            str(DIAGRAMS / "flat_goto.yaml"), "--trials", "8", "--workers", "2", "--quiet",
            "--out", str(out)]
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 300
    while (not list(out.glob("trials/*/*/*/result.json")) and proc.poll() is None
           and time.monotonic() < deadline):
        time.sleep(0.2)
    assert proc.poll() is None, "the campaign ended before it could be stopped"
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    kept = sorted(out.glob("trials/*/*/*/result.json"))
    assert proc.returncode == 143, err
    assert err.decode().strip().splitlines()[-1].startswith("nauts-drake: terminated"), err
    assert 1 <= len(kept) < 8
    time.sleep(3.0)  # nothing still running writes later
    assert sorted(out.glob("trials/*/*/*/result.json")) == kept
    subprocess.run([*argv, "--resume"], check=True, capture_output=True, timeout=600)
    assert len(list(out.glob("trials/*/*/*/result.json"))) == 8


@pytest.mark.slow
def test_the_soak_runs_faulted_trials_and_reports_memory_per_round(tmp_path):
    """benchmarks/soak.py, small: every trial gets a verdict, and the report names the errors
    (none) and the workers' peak RSS per round."""
    import subprocess
    import sys

    from tests.conftest import REPO

    out = tmp_path / "soak"
    proc = subprocess.run([sys.executable, str(REPO / "benchmarks" / "soak.py"), "--out",
                           str(out), "--trials", "3", "--workers", "2", "--time-limit", "3"],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    rows = list(csv.DictReader((out / "soak.csv").read_text().splitlines()))
    assert len(rows) == 3 and all(r["verdict"] not in ("error", "missing") for r in rows)
    assert all(float(r["peak_rss_mb"]) > 100 for r in rows)
    report = (out / "soak.md").read_text()
    assert "**0 errors**" in report and "| 0 | 3 | 2 |" in report
    within = report.split("after a worker's k-th trial")[1]
    assert "| 1 | 2 |" in within  # both workers' first trials, then the one with a second
    assert "by its controller" in within
