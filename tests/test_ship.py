"""Shipping a model set: the files are swapped byte for byte, the replaced ones stay a set with
their V*, no default row keeps records of the replaced files, and the set's rows become the
default rows with their own digests."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from nauts_drake.evaluation.records import MakeRecord, ReadRecord, ReadRecords, WriteRecord
from nauts_drake.jobs.ship import POLICIES, ShipError, ShipModelSet

REPO_SETS = Path(__file__).resolve().parents[1] / "models" / "policies"


def _Set(folder: Path, source: str) -> None:
    """A copy of the repository's model set `source` (real files: the methods' specs check
    them)."""
    folder.mkdir(parents=True, exist_ok=True)
    for p in POLICIES:
        shutil.copyfile(REPO_SETS / source / f"{p}.npz", folder / f"{p}.npz")


def _Record(suite, method: str, models: dict, reached: bool, course: int = 1000) -> None:
    identity = {"suite": "dev", "generator_version": 4, "method": method,
                "overrides": [f"controller=!Nauts {{}} ({method})"], "models": models,
                "course": course, "seed": course}
    WriteRecord(suite / method / f"c{course}_s{course}.json",
                MakeRecord(identity, {"reached_goal": reached, "score": 0.5}, "the run"))


def test_shipping_a_set_moves_the_files_and_the_records(tmp_path, monkeypatch):
    from nauts_drake.io import FileDigest

    monkeypatch.chdir(tmp_path)  # the methods' relative model paths resolve here
    models = tmp_path / "models" / "policies"
    _Set(models / "old", "bc")
    _Set(models / "new", "dagger_r1")
    _Set(models, "bc")
    (models / "negotiation.npz").write_bytes(b"V* of the old models")
    old = {"controller.policies[0]": FileDigest(models / "MaxSpeed.npz")}
    new = {"controller.policies[0]": FileDigest(models / "new" / "MaxSpeed.npz")}
    suite = tmp_path / "records" / "dev-v4"
    _Record(suite, "alone_MaxSpeed", old, True)  # a copy of its @old twin: removed
    _Record(suite, "alone_MaxSpeed@old", old, True)
    _Record(suite, "nauts_outcome", old, False)  # a variant with no twin: retired
    _Record(suite, "uniform_blend", old, True)  # a row the set has not run: retired
    _Record(suite, "alone_MaxSpeed@new", new, False)
    _Record(suite, "gotogoal", {}, True)  # reads no model: untouched

    plan = ShipModelSet("new", tmp_path / "records", models, dry_run=True)
    assert plan["previous"] == "old"
    assert plan["suites"]["dev-v4"] == {"retired": ["nauts_outcome", "uniform_blend"],
                                        "removed": ["alone_MaxSpeed"],
                                        "copied": ["alone_MaxSpeed"]}
    assert FileDigest(models / "MaxSpeed.npz") == old["controller.policies[0]"]  # unchanged
    # The default rows the set has not run yet are named, with the command that brings them
    # back: a row with a form on the set runs as `<row>@new`, a NAUTS variant as itself.
    assert [t for t in plan["todo"] if t.startswith("dev-v4")] == [
        "dev-v4 has no default rows nauts_outcome, uniform_blend until they run with the set: "
        "nauts-drake bench run --suite dev --methods nauts_outcome uniform_blend@new --resume, "
        "then nauts-drake bench ship new again for the @new rows"]

    ShipModelSet("new", tmp_path / "records", models)
    for p in POLICIES:
        assert (models / f"{p}.npz").read_bytes() == (models / "new" / f"{p}.npz").read_bytes()
    assert (models / "old" / "negotiation.npz").read_bytes() == b"V* of the old models"
    retired = tmp_path / "records" / "retired" / "old" / "dev-v4" / "nauts_outcome"
    assert sorted(r["method"] for r in ReadRecords(retired.parent)) == ["nauts_outcome",
                                                                         "uniform_blend"]
    rows = {r["method"]: r for r in ReadRecords(suite)}
    assert sorted(rows) == ["alone_MaxSpeed", "alone_MaxSpeed@new", "alone_MaxSpeed@old",
                            "gotogoal"]
    copied = ReadRecord(suite / "alone_MaxSpeed" / "c1000_s1000.json")
    assert copied["models"] == new and copied["result"] == rows["alone_MaxSpeed@new"]["result"]
    assert copied["overrides"] == ["controller=!Nauts {policies: [models/policies/MaxSpeed.npz]}"]
    assert copied["command"] == "(copied from alone_MaxSpeed@new: the same model files) the run"

    # Once shipped, a row run later with the set joins the default rows; nothing else moves.
    _Record(suite, "alone_MaxSpeed@new", new, True, course=1001)
    _Record(suite, "nauts_outcome", old, False)  # made with the old files, after the swap
    again = ShipModelSet("new", tmp_path / "records", models)
    assert again["already_shipped"] and again["suites"]["dev-v4"] == {
        "retired": ["nauts_outcome"], "removed": [], "copied": ["alone_MaxSpeed"]}
    assert sorted(p.name for p in (suite / "alone_MaxSpeed").iterdir()) == [
        "c1000_s1000.json", "c1001_s1001.json"]
    for p in POLICIES:
        assert (models / f"{p}.npz").read_bytes() == (models / "new" / f"{p}.npz").read_bytes()
    with pytest.raises(ShipError, match="no model set .*missing"):
        ShipModelSet("missing", tmp_path / "records", models)
