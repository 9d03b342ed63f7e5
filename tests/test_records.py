"""Trial records (nauts_drake.evaluation.records): a bench run resumes from the tracked records
alone, refuses another trial's record naming the field and a corrupt one naming the file, and
the report from records equals the report from the run folder."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import nauts_drake.jobs.bench as bench
from nauts_drake.evaluation.benchmark import Report, ReportRecords, Score
from nauts_drake.evaluation.records import (
    BenchRecordsFolder,
    IsaLevel,
    MachineInfo,
    MachineLabel,
    MakeRecord,
    ReadRecord,
    RecordPath,
    TrajectoryDigest,
    WriteRecord,
)
from nauts_drake.jobs.bench import BenchError, RunBench, SuiteTrials
from nauts_drake.world.courses import GENERATOR_VERSION

METHOD = "gotogoal"


def _FakeTrial(ran: list):
    """A stand-in for the simulation worker: a result made from the trial's keys (a success
    for even courses), written where the worker writes it; `ran` collects the keys."""

    def Run(task: dict) -> dict:
        ran.append((task["method"], task["course"], task["seed"]))
        reached = task["course"] % 2 == 0
        time_s = 30.0 + task["course"] % 7
        result = {"reached_goal": reached, "failure": None if reached else "stuck",
                  "stopped": None, "time_s": time_s, "distance_m": 0.9 * time_s,
                  "sim_time_s": time_s, "wall_s": time_s / 2, "privileged": False,
                  "method": task["method"], "course": task["course"], "seed": task["seed"],
                  "optimal_time_s": 20.0, "score": Score(reached, time_s, 20.0),
                  "sections": [{"index": 0, "type": "mud", "length_m": 10.0, "entered": True,
                                "crossed": reached, "failed": not reached, "time_s": 12.0}],
                  "code_version": task["code_version"], "machine": MachineInfo(),
                  "trajectory": f"{task['course']:016x}"}
        folder = Path(task["folder"])
        folder.mkdir(parents=True, exist_ok=True)
        (folder / "result.json").write_text(json.dumps(result))
        return result

    return Run


@pytest.fixture
def fake(monkeypatch) -> list:
    ran: list = []
    monkeypatch.setattr(bench, "RunBenchTrial", _FakeTrial(ran))
    return ran


def _Table(results_md: Path) -> str:
    """results.md from its first table on (the header names the source and the commands)."""
    text = results_md.read_text()
    return text[text.index("| method |"):]


def test_a_resume_from_records_alone_runs_exactly_the_trials_without_one(tmp_path, fake):
    records = tmp_path / "results"
    trials = SuiteTrials("dev", courses=4)
    RunBench("dev", [METHOD], tmp_path / "first", courses=2, progress=False,
             command="first", records=records)
    assert fake == [(METHOD, c, s) for c, s in trials[:2]]
    folder = BenchRecordsFolder(records, "dev", GENERATOR_VERSION)
    assert folder.name == f"dev-v{GENERATOR_VERSION}"
    written = sorted(folder.glob(f"{METHOD}/c*_s*.json"))
    assert len(written) == 2 and all(p.stat().st_size < 4000 for p in written)
    record = ReadRecord(written[0])
    assert record["overrides"] == list(bench.METHODS[METHOD].overrides)
    assert record["machine"]["cpu"] and record["command"] == "first"

    # A fresh clone: no run folder, only the records. Four courses: two are recorded.
    fake.clear()
    fresh = tmp_path / "fresh"
    RunBench("dev", [METHOD], fresh, courses=4, progress=False, resume=True, records=records)
    assert fake == [(METHOD, c, s) for c, s in trials[2:]]
    assert len(list(folder.glob(f"{METHOD}/c*_s*.json"))) == 4
    text = (fresh / "results.md").read_text()
    assert "4 trials on 4 (course, seed) pairs" in text
    assert f"trials from the records in `{folder}`" in text
    # The recorded trials' logs are elsewhere: the page links what exists here, and no more.
    page = (fresh / "report.html").read_text()
    first = trials[0]
    assert f"trials/{METHOD}/c{first[0]}/seed{first[1]}/result.json" not in page
    assert f"trials/{METHOD}/c{trials[3][0]}/seed{trials[3][1]}/result.json" in page
    # Nothing left: a second resume runs nothing.
    fake.clear()
    RunBench("dev", [METHOD], fresh, courses=4, progress=False, resume=True, records=records)
    assert fake == []


def test_records_of_another_trial_are_refused_naming_the_field(tmp_path, fake):
    records = tmp_path / "results"
    RunBench("dev", [METHOD], tmp_path / "run", courses=1, progress=False, records=records)
    folder = BenchRecordsFolder(records, "dev", GENERATOR_VERSION)
    course, seed = SuiteTrials("dev")[0]
    path = RecordPath(folder, METHOD, course, seed)
    good = path.read_text()
    for field, value in (("generator_version", GENERATOR_VERSION - 1), ("suite", "test"),
                         ("overrides", ["controller=!GoToGoal {cruise_speed: 0.5}"])):
        record = json.loads(good)
        record[field] = value
        path.write_text(json.dumps(record))
        with pytest.raises(BenchError, match=f"{path}: {field} is"):
            RunBench("dev", [METHOD], tmp_path / f"again_{field}", courses=1, progress=False,
                     resume=True, records=records)
    # A corrupt record is named, not skipped and not run again silently.
    path.write_text(good[: len(good) // 2])
    with pytest.raises(BenchError, match=f"{path}: corrupt record"):
        RunBench("dev", [METHOD], tmp_path / "again_corrupt", courses=1, progress=False,
                 resume=True, records=records)
    path.write_text(json.dumps({**json.loads(good), "result": {"score": 1.0}}))
    with pytest.raises(BenchError, match="corrupt record .no result.reached_goal"):
        RunBench("dev", [METHOD], tmp_path / "again_no_verdict", courses=1, progress=False,
                 resume=True, records=records)
    # Without --resume, a run whose trials are recorded would run them again: refused.
    path.write_text(good)
    with pytest.raises(BenchError, match="holds the records of 1 of this run's trials"):
        RunBench("dev", [METHOD], tmp_path / "again_plain", courses=1, progress=False,
                 records=records)
    assert fake == [(METHOD, course, seed)]


def test_a_record_made_with_other_models_of_the_same_name_is_refused(tmp_path, fake,
                                                                     monkeypatch):
    """The identity names the model files by content: after a model file is replaced (a model
    set retrained into the same folder, new shipped models), its old records are another
    trial's, not this one's."""
    from nauts_drake.shipped import ShippedPath

    model = tmp_path / "models" / "MaxSpeed.npz"
    model.parent.mkdir()
    model.write_bytes(ShippedPath("models/policies/MaxSpeed.npz").read_bytes())
    method = bench.Method("alone_here", (f"controller=!Nauts {{policies: [{model}]}}",),
                          "a learned policy from a folder of the test's")
    monkeypatch.setitem(bench.METHODS, method.name, method)
    records = tmp_path / "results"
    RunBench("dev", [method.name], tmp_path / "run", courses=1, progress=False,
             records=records)
    course, seed = SuiteTrials("dev")[0]
    path = RecordPath(BenchRecordsFolder(records, "dev", GENERATOR_VERSION), method.name, course,
                      seed)
    assert list(ReadRecord(path)["models"]) == ["controller.policies[0]"]
    RunBench("dev", [method.name], tmp_path / "same", courses=1, progress=False, resume=True,
             records=records)
    assert len(fake) == 1  # the same bytes: the record stands
    model.write_bytes(ShippedPath("models/policies/NoBias.npz").read_bytes())
    with pytest.raises(BenchError, match=f"{path}: models is"):
        RunBench("dev", [method.name], tmp_path / "other", courses=1, progress=False,
                 resume=True, records=records)
    assert len(fake) == 1


def test_the_report_from_records_equals_the_report_from_the_run_folder(tmp_path, fake):
    records = tmp_path / "results"
    kept = tmp_path / "kept"
    RunBench("dev", [METHOD, "nauts"], kept, courses=3, progress=False, records=records)
    plain = tmp_path / "plain"  # the same trials, no records: the report reads the folders
    RunBench("dev", [METHOD, "nauts"], plain, courses=3, progress=False, records=None)
    assert not (plain / "bench.json").read_text().count('"records"')
    alone = ReportRecords(BenchRecordsFolder(records, "dev", GENERATOR_VERSION),
                          tmp_path / "from_records", figures=False)
    tables = {_Table(path) for path in (Report(kept, figures=False),
                                        Report(plain, figures=False), alone)}
    assert len(tables) == 1
    table = tables.pop()
    assert "| nauts | 3 |" in table and "## Where the trials ran" in table
    assert f"| nauts | {MachineLabel(MachineInfo())} (3) |" in table
    assert (tmp_path / "from_records" / "results.csv").read_text() == (
        plain / "results.csv").read_text()
    # The records report links each trial's record, relative to the page.
    page = (tmp_path / "from_records" / "report.html").read_text()
    assert f'href="../results/dev-v{GENERATOR_VERSION}/nauts/c' in page
    # The command: a records folder's report goes to --out; a folder that is neither is named.
    from nauts_drake.cli import main

    folder = BenchRecordsFolder(records, "dev", GENERATOR_VERSION)
    assert main(["bench", "report", str(folder), "--out", str(tmp_path / "cli")]) == 0
    assert _Table(tmp_path / "cli" / "results.md").startswith(table.rstrip())  # + figures
    assert main(["bench", "report", str(tmp_path / "from_records" / "nothing")]) == 2


def test_a_record_is_small_and_says_where_it_ran():
    result = {"reached_goal": True, "time_s": 10.0, "sections": [], "code_version": "abc1234",
              "machine": MachineInfo(), "trajectory": "0" * 16}
    identity = {"suite": "test", "generator_version": 4, "method": "nauts",
                "overrides": ["controller=!Nauts {}"],
                "models": {"controller.policies[0]": "0" * 16}, "course": 2000, "seed": 2000}
    record = MakeRecord(identity, result, "nauts-drake bench run ...")
    assert record["code_version"] == "abc1234" and record["machine"]["isa"].startswith("x86")
    with pytest.raises(ValueError, match="course"):
        MakeRecord({k: v for k, v in identity.items() if k != "course"}, result)
    assert IsaLevel({"sse4_2", "ssse3", "popcnt", "cx16"}) == "x86-64-v2"
    assert IsaLevel({"sse4_2", "ssse3", "popcnt", "cx16", "avx", "avx2", "fma", "bmi1", "bmi2",
                     "movbe", "f16c"}) == "x86-64-v3"


def test_the_trajectory_digest_sees_the_last_bit():
    import numpy as np

    logs = {"t": np.arange(5) * 0.05, "true_pose": np.ones((5, 6))}
    moved = {**logs, "true_pose": logs["true_pose"].copy()}
    moved["true_pose"][3, 1] = np.nextafter(1.0, 2.0)
    assert TrajectoryDigest(logs) == TrajectoryDigest({k: v.copy() for k, v in logs.items()})
    assert TrajectoryDigest(logs) != TrajectoryDigest(moved)


def test_a_record_file_is_one_field_per_line(tmp_path):
    identity = {"suite": "dev", "generator_version": 4, "method": "m", "overrides": [],
                "models": {}, "course": 1, "seed": 1}
    path = WriteRecord(RecordPath(tmp_path, "m", 1, 1),
                       MakeRecord(identity, {"reached_goal": False}))
    assert path == tmp_path / "m" / "c1_s1.json"
    lines = path.read_text().splitlines()
    assert lines[0] == "{" and lines[-1] == "}" and lines[1].startswith('"record_version": ')
    assert ReadRecord(path, identity)["result"] == {"reached_goal": False}


def test_a_campaign_keeps_records_and_resumes_from_them_alone(tmp_path):
    """A real campaign (two GoToGoal drives on flat ground): its records let a fresh folder
    resume with nothing to run and the same table; other overrides are another trial's."""
    from nauts_drake.evaluation.records import CampaignRecordPath
    from nauts_drake.jobs.campaign import Campaign, CampaignError
    from tests.conftest import DIAGRAMS

    diagram, records = str(DIAGRAMS / "flat_goto.yaml"), tmp_path / "records"
    first = Campaign([diagram], ["gotogoal"], 2, tmp_path / "first", progress=False,
                     records=records)
    paths = sorted(records.glob("flat_goto/GoToGoal/seed*.json"))
    assert len(paths) == 2
    kept = ReadRecord(paths[0], fields=("diagram", "diagram_sha256", "controller", "seed"))
    assert kept["result"]["reached_goal"] and len(kept["trajectory"]) == 16
    assert paths[0] == CampaignRecordPath(records, "flat_goto", "GoToGoal", kept["seed"])
    again = Campaign([diagram], ["gotogoal"], 2, tmp_path / "fresh", progress=False,
                     resume=True, records=records)
    assert not (tmp_path / "fresh" / "trials").exists()  # nothing ran
    assert [r.values for r in again] == [r.values for r in first]
    assert (tmp_path / "fresh" / "results.md").read_text().split("\n", 2)[2] == (
        tmp_path / "first" / "results.md").read_text().split("\n", 2)[2]
    with pytest.raises(CampaignError, match="overrides is"):
        Campaign([diagram], ["gotogoal"], 2, tmp_path / "other", progress=False, resume=True,
                 records=records, overrides=["controller.cruise_speed=0.5"])
    with pytest.raises(CampaignError, match="holds the records of 2"):
        Campaign([diagram], ["gotogoal"], 2, tmp_path / "plain", progress=False,
                 records=records)


def test_diff_records_counts_repeated_trajectories_and_changed_verdicts(tmp_path, fake):
    from nauts_drake.evaluation.records import DiffRecords, ReadRecords

    for name in ("a", "b"):
        RunBench("dev", [METHOD], tmp_path / f"run_{name}", courses=3, progress=False,
                 records=tmp_path / name)
    folder_b = BenchRecordsFolder(tmp_path / "b", "dev", GENERATOR_VERSION)
    changed = ReadRecords(folder_b)[1]
    changed["trajectory"] = "f" * 16
    changed["result"] = {**changed["result"], "reached_goal": False, "failure": "shock"}
    WriteRecord(RecordPath(folder_b, METHOD, changed["course"], changed["seed"]), changed)
    [row] = DiffRecords(BenchRecordsFolder(tmp_path / "a", "dev", GENERATOR_VERSION), folder_b)
    assert (row["shared"], row["same_trajectory"]) == (3, 2)
    expected = 0 if changed["course"] % 2 else 1  # the fake succeeds on even courses
    assert row["verdict_changes"] == 1
    assert row["changed"][0].endswith("-> shock")
    assert row["successes"][0] - row["successes"][1] == expected


def test_a_record_gives_back_the_result_it_was_made_of():
    from nauts_drake.evaluation.records import TrialResult

    result = {"reached_goal": True, "time_s": 12.5, "sections": [{"type": "mud"}],
              "leaders": {"leader": ["a", "a", "tie", "b", "b", "b"],
                          "margin": [0.2, 0.1, 0.0, 0.3, 0.3, 0.2],
                          "section": ["mud"] * 4 + ["gravel"] * 2},
              "code_version": "abc", "machine": {"cpu": "x"}, "trajectory": "1" * 16}
    identity = {"suite": "dev", "generator_version": 4, "method": "nauts", "overrides": [],
                "models": {}, "course": 1, "seed": 1}
    record = MakeRecord(identity, result)
    assert record["result"]["leaders"]["leader"] == [["a", 2], ["tie", 1], ["b", 3]]
    assert "machine" not in record["result"] and record["machine"] == {"cpu": "x"}
    assert TrialResult(json.loads(json.dumps(record))) == result


def test_a_shipped_models_digest_is_taken_from_any_working_folder(tmp_path, monkeypatch):
    """A shipped diagram keeps its model paths as written; the record's digest is of the file
    the blocks read, found in the shipped files when the working folder has none (a DAgger
    round run from another checkout wrote its models there)."""
    from nauts_drake.evaluation.records import ModelDigests
    from nauts_drake.io import FileDigest
    from nauts_drake.shipped import ShippedPath

    monkeypatch.chdir(tmp_path)
    assert ModelDigests([("controller.policies[0]", "models/policies/MaxSpeed.npz")]) == {
        "controller.policies[0]": FileDigest(ShippedPath("models/policies/MaxSpeed.npz"))}
