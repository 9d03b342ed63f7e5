"""Output folders and the jobs' inputs: a folder of another kind is refused, one job at a time
writes a folder (a real second process is refused, a dead owner's lock is taken over), workers
die with their job (a real `kill -9`), every count is bounded, and a Ray address where nothing
listens is refused at once."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from nauts_drake.cli import main
from nauts_drake.evaluation.report import ReadTrialResult
from nauts_drake.jobs.folders import LOCK_NAME, FolderError, OutputFolder
from tests.conftest import DIAGRAMS, REPO

FLAT = str(DIAGRAMS / "flat_goto.yaml")


def OneLineError(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


def Snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file()}


def FakeCampaignFolder(folder: Path) -> None:
    """A campaign's folder as `campaign` leaves it: its settings, a trial result, its tables."""
    trial = folder / "trials" / "flat_goto" / "GoToGoal" / "seed0"
    trial.mkdir(parents=True)
    (folder / "campaign.json").write_text(json.dumps({"trials": 1}) + "\n")
    (trial / "result.json").write_text(json.dumps({"seed": 0, "reached_goal": True}) + "\n")
    (folder / "results.csv").write_text("scenario,controller\nflat_goto,GoToGoal\n")
    (folder / "results.md").write_text("| the campaign's table |\n")


def test_a_folder_of_another_kind_is_refused_and_left_as_it_was(tmp_path, capsys):
    campaign = tmp_path / "campaign"
    FakeCampaignFolder(campaign)
    before = Snapshot(campaign)
    for argv in (["bench", "report", str(campaign)],
                 ["bench", "run", "--suite", "dev", "--methods", "gotogoal", "--courses", "1",
                  "--out", str(campaign), "--resume"],
                 ["collect", "--policy", "max_speed", "--samples", "10", "--out",
                  str(campaign), "--resume"]):
        assert main(argv) == 2, argv
        assert "a campaign folder (it holds campaign.json)" in OneLineError(capsys), argv
    bench = tmp_path / "bench"
    bench.mkdir()
    (bench / "bench.json").write_text("{}\n")
    assert main(["campaign", "--diagram", FLAT, "--trials", "1", "--out", str(bench),
                 "--resume"]) == 2
    assert "a bench folder (it holds bench.json)" in OneLineError(capsys)
    assert Snapshot(campaign) == before and Snapshot(bench) == {"bench.json": b"{}\n"}


def test_bench_report_never_writes_over_a_report_it_cannot_rebuild(tmp_path, capsys):
    run = tmp_path / "run"
    trial = run / "trials" / "gotogoal" / "c1" / "seed1"
    trial.mkdir(parents=True)
    (run / "bench.json").write_text(json.dumps({"suite": "dev", "methods": ["gotogoal"]}))
    (trial / "result.json").write_text('{"seed": 1, "reached_go')  # truncated
    (run / "results.md").write_text("the good report\n")
    assert main(["bench", "report", str(run)]) == 2
    line = OneLineError(capsys)
    assert "1 trial results cannot be read" in line and "result.json" in line
    assert (run / "results.md").read_text() == "the good report\n"
    (trial / "result.json").write_text(json.dumps({"seed": 1, "reached_goal": True}))
    assert main(["bench", "report", str(run), "--reference", "nauts_hedge"]) == 2
    assert "--reference nauts_hedge" in OneLineError(capsys)
    assert (run / "results.md").read_text() == "the good report\n"


def test_every_count_is_bounded_and_named(tmp_path, capsys):
    cases = [
        (["bench", "run", "--suite", "dev", "--methods", "gotogoal", "--courses", "0",
          "--out", str(tmp_path / "b")], "--courses 0"),
        (["bench", "run", "--suite", "dev", "--methods", "gotogoal", "--courses", "-1",
          "--out", str(tmp_path / "b")], "--courses -1"),
        (["bench", "run", "--suite", "dev", "--methods", "gotogoal", "--courses", "100000",
          "--out", str(tmp_path / "b")], "the dev suite has 30 courses"),
        (["bench", "generate", "--suite", "dev", "--courses", "-1", "--out",
          str(tmp_path / "g")], "--courses -1"),
        (["collect", "--policy", "max_speed", "--samples", "0", "--out", str(tmp_path / "c")],
         "--samples 0: must be >= 1"),
        (["campaign", "--diagram", FLAT, "--trials", "1", "--out",
          str(tmp_path / "file" / "sub")], "is a file"),
        (["bench", "run", "--suite", "dev", "--methods", "gotogoal", "--courses", "1",
          "--out", "/proc/nauts-drake/b"], "cannot create the folder"),
        (["collect", "--policy", "max_speed", "--samples", "10", "--out",
          str(tmp_path / "file" / "sub")], "is a file"),
    ]
    (tmp_path / "file").write_text("a file, not a folder\n")
    for argv, words in cases:
        assert main(argv) == 2, argv
        assert words in OneLineError(capsys), argv
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]  # nothing written


def test_an_alias_bomb_through_set_is_refused_at_once(tmp_path, capsys):
    levels = ["a: &a [x, x, x, x, x, x, x, x, x, x]"] + [
        f"{chr(98 + k)}: &{chr(98 + k)} [{', '.join([f'*{chr(97 + k)}'] * 10)}]"
        for k in range(7)]
    for value in ("{" + ", ".join(levels) + "}", "&r [*r]"):
        started = time.perf_counter()
        assert main(["simulate", FLAT, "--set", f"scenario.goal={value}"]) == 2
        assert "a YAML alias (*name) repeats a node" in OneLineError(capsys)
        assert time.perf_counter() - started < 5.0


def test_a_resumed_result_of_another_seed_is_not_taken(tmp_path):
    path = tmp_path / "result.json"
    path.write_text(json.dumps({"seed": 7, "reached_goal": True}))
    assert ReadTrialResult(path, 7) is not None
    assert ReadTrialResult(path, 8) is None  # run again: it is another trial's result


def test_the_lock_refuses_a_second_owner_and_is_released_on_every_exit(tmp_path):
    folder = tmp_path / "out"
    with OutputFolder(folder, "campaign", "first"):
        assert json.loads((folder / LOCK_NAME).read_text())["pid"] == os.getpid()
        with pytest.raises(FolderError, match=r"in use by another job \(pid \d+"), \
                OutputFolder(folder, "campaign", "second"):
            pass
        (folder / "campaign.json").write_text("{}")
    assert not (folder / LOCK_NAME).exists()
    with pytest.raises(RuntimeError), OutputFolder(folder, "campaign"):
        raise RuntimeError("the job failed")
    assert not (folder / LOCK_NAME).exists()
    with OutputFolder(tmp_path / "unused", None):
        pass
    assert not (tmp_path / "unused").exists()  # created and left empty: removed


def _Campaign(out: Path, *extra: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "nauts_drake.cli", "campaign", "--diagram", FLAT, "--trials",
         "4", "--out", str(out), "--quiet", *extra], cwd=REPO, stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True, start_new_session=True)


def _WaitFor(condition, timeout: float = 120.0) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.2)


def _Children(pid: int) -> set[int]:
    found = set()
    for task in Path(f"/proc/{pid}/task").glob("*"):
        children = (task / "children").read_text().split() if (task / "children").exists() else []
        found |= {int(c) for c in children}
    return found


def _Alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, IndexError):
        return False
    return state not in ("Z", "X")


@pytest.mark.slow
def test_a_second_job_is_refused_and_a_kill_9_leaves_no_worker_and_a_lock_taken_over(tmp_path):
    out = tmp_path / "campaign"
    first = _Campaign(out, "--workers", "2")
    try:
        # campaign.json is written after the build probe: until then the folder holds no
        # campaign a later resume could be checked against (slow machines kill before it).
        _WaitFor(lambda: (out / LOCK_NAME).exists() and (out / "campaign.json").exists()
                 and len(_Children(first.pid)) >= 2)
        started = time.perf_counter()
        second = subprocess.run(
            [sys.executable, "-m", "nauts_drake.cli", "campaign", "--diagram", FLAT,
             "--trials", "4", "--out", str(out), "--resume", "--quiet"],
            cwd=REPO, capture_output=True, text=True, timeout=120)
        assert second.returncode == 2 and "in use by another job" in second.stderr
        assert len(second.stderr.strip().splitlines()) == 1
        assert time.perf_counter() - started < 30
        workers = _Children(first.pid)
        os.kill(first.pid, signal.SIGKILL)
        first.wait(timeout=30)
        _WaitFor(lambda: not any(_Alive(w) for w in workers), timeout=20)
        time.sleep(3)  # a queued trial would have started by now
        results = set(out.rglob("result.json"))
        time.sleep(3)
        assert set(out.rglob("result.json")) == results  # nothing ran after the kill
        assert (out / LOCK_NAME).exists()  # kill -9 cannot clean up ...
    finally:
        if first.poll() is None:
            for pid in _Children(first.pid) | {first.pid}:
                with contextlib.suppress(ProcessLookupError):
                    os.kill(pid, signal.SIGKILL)
    # ... so the next job on this host takes the dead owner's lock (and, asking for another
    # trial count than the folder's campaign, is then refused by the resume check).
    third = subprocess.run(
        [sys.executable, "-m", "nauts_drake.cli", "campaign", "--diagram", FLAT, "--trials",
         "1", "--out", str(out), "--resume", "--quiet"], cwd=REPO, capture_output=True,
        text=True, timeout=300)
    assert third.returncode == 2 and "ran other settings" in third.stderr
    assert "taking over the lock of pid" in third.stderr
    assert "which is no longer running" in third.stderr
    assert not (out / LOCK_NAME).exists()


def test_a_ray_address_where_nothing_listens_is_refused_at_once(tmp_path, capsys):
    pytest.importorskip("ray")
    with socket.socket() as probe:  # a free loopback port: nothing listens there
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    started = time.perf_counter()
    assert main(["campaign", "--diagram", FLAT, "--trials", "1", "--executor", "ray",
                 "--address", f"127.0.0.1:{port}", "--out", str(tmp_path / "c")]) == 2
    assert f"--address 127.0.0.1:{port}: nothing answers there" in OneLineError(capsys)
    assert time.perf_counter() - started < 30
    assert not (tmp_path / "c").exists()


def test_models_and_grids_that_cannot_run_are_refused_before_the_run(tmp_path, capsys):
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes((REPO / "models/policies/MaxSpeed.npz").read_bytes()[:100_000])
    text = tmp_path / "text.npz"
    text.write_text("not a model\n")
    cases = [
        (["tall_grass", "--controller", "nauts", "--set", f"controller.policies=[{truncated}]"],
         ["controller.policies[0]", "truncated or not an .npz archive"]),
        (["tall_grass", "--controller", "nauts", "--set", f"controller.policies=[{text}]"],
         ["controller.policies[0]", "no zip signature"]),
        (["tall_grass", "--set", "scenario.terrain.resolution=100"],
         ["scenario.terrain.resolution", "at least 2 x 2"]),
        (["rough_goto", "--controller", "badgr", "--set", "controller.horizon=5"],
         ["badgr.npz: a badgr model of horizon 8", "plans 5 steps"]),
        (["rough_goto", "--controller", "tral", "--set", "observation.channels=3"],
         ["tral.npz: a TRAL model of 60 terrain features", "3-channel observation gives 45"]),
    ]
    for argv, fragments in cases:
        assert main(["simulate", *argv, "--duration", "1", "--quiet"]) == 2, argv
        line = OneLineError(capsys)
        assert all(f in line for f in fragments), (argv, line)


def test_a_campaign_whose_diagram_cannot_build_is_refused_before_its_trials(tmp_path, capsys):
    out = tmp_path / "campaign"
    assert main(["campaign", "--diagram", "rough_goto", "--controller", "nauts", "--trials", "3",
                 "--set", "controller.policies=[models/baselines/tral.npz]", "--out", str(out),
                 "--quiet"]) == 2
    line = OneLineError(capsys)
    assert "rough_goto.yaml with Nauts (seed" in line and "cannot be built" in line
    assert "not a nauts-drake-policy-model file" in line
    assert not out.exists()  # no trial queued, nothing written
