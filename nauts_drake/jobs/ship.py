"""Shipping a model set: its five policy files become the shipped default, and the benchmark's
records follow, so that no default row keeps trials made with the models it no longer reads.

`nauts-drake bench ship SET` (`ShipModelSet`), once a set has passed the swap rule
(docs/prediction.md):

1. The shipped files the set replaces are kept as a set: the folder of the set whose five files
   they are (found by content) receives the shipped V* (`negotiation.npz`) it ran with, or, if
   no set holds them, they are copied into `models/policies/shipped_before_<SET>/`.
2. `models/policies/<Policy>.npz` become the set's files, byte for byte.
3. In every suite folder of the records (`results/bench/<suite>-v<version>/`), each default row
   (a method without `@`) whose records read the replaced files is retired: its records move
   to `<records>/retired/<previous set>/<suite folder>/<row>/` (outside every suite folder, so
   no report or resume reads them as today's), unless `<row>@<previous set>` holds the same
   trials to the last bit, in which case the copies are removed.
4. Each `<row>@<SET>` folder is copied into the default row `<row>`: the same results, with the
   default row's method, overrides and model digests (which are the set's files', checked), and
   the command prefixed `(copied from <row>@<SET>: the same model files)`.

Shipping a set that is already shipped does items 3 and 4 alone, for rows run since (a `test`
run of `<row>@SET` that finished after the swap): a default row is then retired when its
records' model digests are not what the row reads today.

V* is not refitted here (`nauts-drake train-negotiation`: it needs a dataset), nor the model
card written (`python examples/policy_model_card.py models/policies`), nor the rows run that
a suite lost and the set has not run there yet (a `test` suite, typically, until the set's
`test` run); the report's `todo` says each, with its command.
"""

from __future__ import annotations

import shutil
from pathlib import Path

from nauts_drake.io import AtomicWriteBytes, FileDigest, UserInputError
from nauts_drake.spec.controllers import POLICY_NAMES as POLICIES


class ShipError(UserInputError):
    """A set that cannot be shipped (the message names it and why)."""


def ShipModelSet(name: str, records_root: str | Path = "results/bench",
                 models_root: str | Path | None = None, dry_run: bool = False) -> dict:
    """Ships model set `name` (the module docstring); returns what it did (or, with `dry_run`,
    would do): the previous set, the rows retired, removed and copied per suite folder."""
    from nauts_drake.jobs.bench import MODELS, ModelSets

    models = Path(models_root) if models_root is not None else MODELS
    records = Path(records_root)
    if name not in ModelSets(models):
        raise ShipError(f"bench ship {name}: no model set {models / name} with the five policy "
                        f"files ({', '.join(p + '.npz' for p in POLICIES)})")
    shipped = {p: FileDigest(models / f"{p}.npz") for p in POLICIES}
    incoming = {p: FileDigest(models / name / f"{p}.npz") for p in POLICIES}
    swap = shipped != incoming
    previous = next((s for s in ModelSets(models) if s != name and all(
        FileDigest(models / s / f"{p}.npz") == shipped[p] for p in POLICIES)), None)
    report: dict = {"set": name, "already_shipped": not swap,
                    "previous": (previous or f"shipped_before_{name}") if swap
                    else f"before_{name}", "suites": {}, "todo": [
                        "nauts-drake train-negotiation --data <dataset> --out "
                        "models/policies/negotiation.npz (V* for the new models)",
                        "python examples/policy_model_card.py models/policies"]}
    replaced = set(shipped.values()) if swap else None
    for suite in sorted(d for d in records.glob("*-v*") if d.is_dir()):
        report["suites"][suite.name] = plan = _SuitePlan(suite, name, report["previous"],
                                                         replaced)
        report["todo"] += _RowsToRun(suite.name, plan, name)
    if dry_run:
        return report
    if swap:
        _KeepPrevious(models, previous, name)
        for p in POLICIES:
            AtomicWriteBytes(models / f"{p}.npz", (models / name / f"{p}.npz").read_bytes())
    for suite_name, plan in report["suites"].items():
        suite = records / suite_name
        for row in plan["retired"]:
            _Retire(suite / row, records / "retired" / report["previous"] / suite_name / row)
        for row in plan["removed"]:
            shutil.rmtree(suite / row)
        for row in plan["copied"]:
            _CopyRow(suite, row, name)
    return report


def _SuitePlan(suite: Path, name: str, previous: str, replaced: set[str] | None) -> dict:
    """Which default rows of one suite folder are retired, removed (their `@previous` twin
    holds the same trials) or copied from `<row>@<name>`. A row is stale if its records read
    one of the `replaced` files, or (None: the set is already shipped) if their model digests
    are not the ones the row reads today."""
    from nauts_drake.evaluation.records import ReadRecord

    plan: dict = {"retired": [], "removed": [], "copied": []}
    for row in sorted(d.name for d in suite.iterdir() if d.is_dir() and "@" not in d.name):
        paths = sorted((suite / row).glob("c*_s*.json"))
        if not paths or not _Stale(ReadRecord(paths[0])["models"], row, replaced):
            continue
        twin = suite / _SetRow(row, previous)
        same = twin.is_dir() and all(
            (twin / p.name).exists()
            and ReadRecord(twin / p.name)["result"] == ReadRecord(p)["result"] for p in paths)
        plan["removed" if same else "retired"].append(row)
    plan["copied"] = sorted(d.name.replace(f"@{name}", "") for d in suite.iterdir()
                            if d.is_dir() and d.name.split("+")[0].endswith(f"@{name}"))
    return plan


def _RowsToRun(suite_folder: str, plan: dict, name: str) -> list[str]:
    """What to run so that a suite has again every default row the swap took away (those
    retired or removed with no `<row>@<name>` to copy): [] when none is missing. A row that
    has a form on the set (`nauts`, `uniform_blend`, `alone_<policy>`, with any variant) runs
    as `<row>@<name>`, to be copied by shipping again; any other row (a NAUTS variant, the
    learned oracle) runs as itself, on the files shipped now."""
    from nauts_drake.jobs.bench import _ModelSetMethods
    from nauts_drake.world.courses import GENERATOR_VERSION

    missing = sorted(set(plan["retired"] + plan["removed"]) - set(plan["copied"]))
    if not missing:
        return []
    on_set = {method.name for method in _ModelSetMethods(name)}
    runs = [set_row if set_row.partition("+")[0] in on_set else row
            for row, set_row in ((row, _SetRow(row, name)) for row in missing)]
    suite, _, version = suite_folder.rpartition("-v")
    generator = "" if version == str(GENERATOR_VERSION) else f" --generator {version}"
    return [f"{suite_folder} has no default rows {', '.join(missing)} until they run with the "
            f"set: nauts-drake bench run --suite {suite}{generator} --methods "
            f"{' '.join(runs)} --resume, then nauts-drake bench ship {name} again for the "
            f"@{name} rows"]


def _Stale(models: dict, row: str, replaced: set[str] | None) -> bool:
    if replaced is not None:
        return bool(replaced & set(models.values()))
    from nauts_drake.jobs.bench import METHODS, AddVariantMethods, MethodModels

    AddVariantMethods([row])
    return row in METHODS and models != MethodModels(row)


def _Retire(row: Path, target: Path) -> None:
    """Moves a row's records to `target`, beside any retired there before (a record of the
    same trial there must be the same file)."""
    target.mkdir(parents=True, exist_ok=True)
    for path in sorted(row.glob("c*_s*.json")):
        there = target / path.name
        if there.exists() and there.read_bytes() != path.read_bytes():
            raise ShipError(f"{path}: {there} already holds another record of this trial")
        shutil.move(str(path), str(there))
    shutil.rmtree(row)


def _SetRow(row: str, set_name: str) -> str:
    """`nauts+recovery`, `a` -> `nauts@a+recovery`: a variant suffix stays last."""
    base, plus, variant = row.partition("+")
    return f"{base}@{set_name}{plus}{variant}"


def _KeepPrevious(models: Path, previous: str | None, name: str) -> None:
    """The replaced files stay a set, with the V* they shipped with."""
    folder = models / (previous or f"shipped_before_{name}")
    folder.mkdir(parents=True, exist_ok=True)
    if previous is None:
        for p in POLICIES:
            shutil.copyfile(models / f"{p}.npz", folder / f"{p}.npz")
    if (models / "negotiation.npz").exists() and not (folder / "negotiation.npz").exists():
        shutil.copyfile(models / "negotiation.npz", folder / "negotiation.npz")


def _CopyRow(suite: Path, row: str, name: str) -> None:
    """`<row>@<name>`'s records as the default row's (the module docstring, item 4)."""
    from nauts_drake.evaluation.records import ReadRecord, WriteRecord
    from nauts_drake.jobs.bench import METHODS, AddVariantMethods, MethodModels

    AddVariantMethods([row])
    source = suite / _SetRow(row, name)
    (suite / row).mkdir(exist_ok=True)
    models = MethodModels(row)
    for path in sorted(source.glob("c*_s*.json")):
        record = ReadRecord(path)
        if sorted(record["models"].values()) != sorted(models.values()):
            raise ShipError(f"{path}: its model files are not the shipped ones after the copy "
                            f"({record['models']} against {models})")
        WriteRecord(suite / row / path.name, {
            **record, "method": row, "overrides": list(METHODS[row].overrides),
            "models": models,
            "command": f"(copied from {source.name}: the same model files) {record['command']}"})
