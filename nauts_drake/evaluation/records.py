"""Trial records: the small, tracked evidence of a benchmark trial, one file per trial, that a
report rebuilds from and a run resumes from, in a fresh clone or on another machine
(docs/benchmark.md, "Records").

A record is a JSON object with
- its identity (`IDENTITY`): the suite, the generator version, the method, the method's
  overrides (as the run applied them), the model files its blocks read (by content:
  `ModelDigests`, so that a record made with other models of the same name is not taken for
  this trial's), the course and the scenario seed; a resume refuses a record whose identity
  is not the trial's, naming the field;
- `result`: the trial's `result.json` (the verdict, the metrics, the score, the section
  crossings, NAUTS's leader sequence at 2 Hz, its leaders and sections as runs), less the
  fields kept beside it (`WHERE`); `TrialResult(record)` gives the result as it was;
- where it ran and with what: `machine` (`MachineInfo`: the CPU, its instruction-set level, the
  libraries that pick kernels by CPU) and `code_version` (the commit), and the command;
- `trajectory`: a digest of the trial's logged arrays (`TrajectoryDigest`), so that two records
  of one trial say whether their trajectories are the same to the last bit.

Records live in `<root>/<suite>-v<generator version>/<method>/c<course>_s<seed>.json`
(`BenchRecordsFolder`, `RecordPath`): one file per trial, so that records made on two machines
merge in git without a conflict. A campaign's records (`campaign --records DIR`) are
`DIR/<diagram>/<controller>/seed<seed>.json`, named by `CAMPAIGN_IDENTITY`. Files are written
atomically; docs/benchmark.md ("Records") gives their sizes.
"""

from __future__ import annotations

import hashlib
import json
import platform
from pathlib import Path

from nauts_drake.io import AtomicWriteText, FileDigest, UserInputError
from nauts_drake.shipped import ResolveModelPath

RECORD_VERSION = 3
"""2 -> 3: the identity names the model files by content (`models`)."""
IDENTITY = ("suite", "generator_version", "method", "overrides", "models", "course", "seed")
"""The fields that name the benchmark trial a record is of: all must match for a resume to use
it."""
CAMPAIGN_IDENTITY = ("diagram", "diagram_sha256", "controller", "overrides", "models", "seed")
"""The same for a campaign's trial: the diagram by name and content, the controller's tag, the
campaign's overrides, the model files by content, the scenario seed."""
TRAJECTORY_KEYS = ("t", "true_pose", "estimated_state", "twist_command", "policy_weights")
"""The logged arrays `TrajectoryDigest` covers (those a log has)."""
LIBRARIES = ("numpy", "numba", "scipy", "torch", "drake")


class RecordError(UserInputError):
    """A record that cannot be used: unreadable, of another version, or of another trial."""


def BenchRecordsFolder(root: str | Path, suite: str, generator_version: int) -> Path:
    return Path(root) / f"{suite}-v{generator_version}"


def RecordPath(folder: str | Path, method: str, course: int, seed: int) -> Path:
    return Path(folder) / method / f"c{course}_s{seed}.json"


def CampaignRecordPath(folder: str | Path, diagram: str, controller: str, seed: int) -> Path:
    return Path(folder) / diagram / controller / f"seed{seed}.json"


def MakeRecord(identity: dict, result: dict, command: str = "",
               fields: tuple[str, ...] = IDENTITY) -> dict:
    """A record of a finished trial: `identity` (every one of `fields`) and its result."""
    missing = [key for key in fields if key not in identity]
    if missing:
        raise ValueError(f"a record needs {', '.join(missing)}")
    stored = {k: v for k, v in result.items() if k not in WHERE}
    if isinstance(stored.get("leaders"), dict):
        stored["leaders"] = {k: RunLengths(v) if k in RUN_LENGTH_KEYS else v
                             for k, v in stored["leaders"].items()}
    return {"record_version": RECORD_VERSION,
            **{key: identity[key] for key in fields},
            "code_version": result.get("code_version", "unknown"),
            "machine": result.get("machine"),
            "trajectory": result.get("trajectory"),
            "command": command,
            "result": stored}


WHERE = ("code_version", "machine", "trajectory")
"""The result's fields a record keeps once, beside the identity (and `TrialResult` puts back)."""
RUN_LENGTH_KEYS = ("leader", "section")
"""A leader sequence's lists that a record keeps as [value, count] runs (most of a NAUTS
record otherwise)."""


def TrialResult(record: dict) -> dict:
    """The trial's `result.json` as it was, from its record."""
    result = dict(record["result"])
    if isinstance(result.get("leaders"), dict):
        result["leaders"] = {k: FromRunLengths(v) if k in RUN_LENGTH_KEYS else v
                             for k, v in result["leaders"].items()}
    result.update({key: record.get(key) for key in WHERE})
    return result


def RunLengths(values: list) -> list[list]:
    runs: list[list] = []
    for value in values:
        if runs and runs[-1][0] == value:
            runs[-1][1] += 1
        else:
            runs.append([value, 1])
    return runs


def FromRunLengths(runs: list[list]) -> list:
    return [value for value, count in runs for _ in range(int(count))]


def WriteRecord(path: str | Path, record: dict) -> Path:
    """Writes `record` at `path` (atomically); returns the path. One top-level field per line,
    each value compact: small files whose diffs read by field."""
    path = Path(path)
    lines = [f"{json.dumps(key)}: {json.dumps(value, separators=(',', ':'))}"
             for key, value in record.items()]
    AtomicWriteText(path, "{\n" + ",\n".join(lines) + "\n}\n")
    return path


def ReadRecord(path: str | Path, expected: dict | None = None,
               fields: tuple[str, ...] = IDENTITY) -> dict:
    """The record at `path` (with every one of `fields`); with `expected` (identity fields),
    checked to be that trial's. Raises RecordError naming the file and, for another trial's
    record, the field."""
    path = Path(path)
    try:
        record = json.loads(path.read_text())
    except (OSError, ValueError) as e:
        raise RecordError(f"{path}: corrupt record ({e}); delete it to run the trial again")\
            from e
    if not isinstance(record, dict):
        raise RecordError(f"{path}: corrupt record (not a JSON object); delete it to run the "
                          "trial again")
    if record.get("record_version") != RECORD_VERSION:
        raise RecordError(f"{path}: record_version {record.get('record_version')!r}, this "
                          f"code reads version {RECORD_VERSION} (version 3 names the model "
                          "files by content; delete the record to run the trial again, or "
                          "see docs/benchmark.md, \"Record versions\")")
    missing = [key for key in (*fields, "result") if key not in record]
    result = record.get("result")
    if not missing and not (isinstance(result, dict) and "reached_goal" in result):
        missing = ["result.reached_goal"]
    if missing:
        raise RecordError(f"{path}: corrupt record (no {', '.join(missing)}); delete it to run "
                          "the trial again")
    for key, value in (expected or {}).items():
        recorded = record[key]
        if key == "overrides":
            recorded, value = list(recorded), list(value)
        if recorded != value:
            raise RecordError(f"{path}: {key} is {recorded!r} in the record, {value!r} in this "
                              "run; it is another trial's record (use another --records folder, "
                              "or delete the record to run the trial again)")
    return record


def ReadRecords(folder: str | Path) -> list[dict]:
    """Every record under `folder` (method/c*_s*.json), in path order; a corrupt one raises."""
    return [ReadRecord(path) for path in sorted(Path(folder).glob("*/c*_s*.json"))]


def HasRecords(folder: str | Path) -> bool:
    return any(Path(folder).glob("*/c*_s*.json"))


def ModelDigests(files: list[tuple[str, str]]) -> dict[str, str]:
    """{dotted field: sha256 (first 16 hex digits) of the file's bytes} for `(field, path)`
    pairs (`nauts_drake.spec.checks.ModelFiles`): equal digests, the same models, wherever the
    files lie and whatever their names. A relative path is the file the blocks will read
    (`ResolveModelPath`: the working folder, then the shipped files), since a shipped diagram
    keeps its model paths as written."""
    return {field: FileDigest(ResolveModelPath(path)) for field, path in files}


def TrajectoryDigest(logs: dict) -> str:
    """sha256 (first 16 hex digits) over the names, shapes, dtypes and bytes of the logged
    arrays in `TRAJECTORY_KEYS`: equal digests, equal trajectories to the last bit."""
    import numpy as np

    digest = hashlib.sha256()
    for key in TRAJECTORY_KEYS:
        if key in logs:
            array = np.ascontiguousarray(logs[key])
            digest.update(f"{key}{array.shape}{array.dtype.str}".encode())
            digest.update(array.tobytes())
    return digest.hexdigest()[:16]


def MachineInfo() -> dict:
    """Where a trial ran: the CPU's model, its x86-64 level and the SIMD flags that decide which
    kernels the libraries pick, the platform and the libraries' versions."""
    from importlib import metadata

    model, family_model, flags = _CpuInfo()
    versions = {}
    for name in LIBRARIES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    return {"cpu": model, "cpu_family_model": family_model, "isa": IsaLevel(flags),
            "simd": [f for f in SIMD_FLAGS if f in flags],
            "platform": platform.platform(), "python": platform.python_version(), **versions}


SIMD_FLAGS = ("sse4_2", "avx", "avx2", "fma", "avx512f", "avx512bw", "avx512vl", "avx512dq",
              "avx512_vnni", "avx512_bf16", "avx512_fp16", "amx_tile")
"""The /proc/cpuinfo flags that decide which kernels numpy, OpenBLAS, glibc and llvm pick."""


def IsaLevel(flags: set[str]) -> str:
    """The x86-64 micro-architecture level (psABI) a set of CPU flags reaches."""
    v2 = {"sse4_2", "ssse3", "popcnt", "cx16"}
    v3 = {"avx", "avx2", "fma", "bmi1", "bmi2", "movbe", "f16c"}
    v4 = {"avx512f", "avx512bw", "avx512cd", "avx512dq", "avx512vl"}
    if not flags:
        return platform.machine() or "unknown"
    level = "x86-64"
    for name, needed in (("x86-64-v2", v2), ("x86-64-v3", v3), ("x86-64-v4", v4)):
        if not needed <= flags:
            break
        level = name
    return level


def MachineLabel(machine: dict | None) -> str:
    """A short name for a machine: its CPU model, family/model numbers and x86-64 level."""
    if not machine:
        return "unrecorded"
    numbers = f" {machine['cpu_family_model']}" if machine.get("cpu_family_model") else ""
    return f"{machine.get('cpu', '?')}{numbers} ({machine.get('isa', '?')})"


def _CpuInfo() -> tuple[str, str, set[str]]:
    """(model name, "family/model" numbers, flags) of the first CPU in /proc/cpuinfo (a
    virtual machine may show only the vendor's family name; the numbers tell its generation)."""
    model, numbers, flags = platform.processor() or platform.machine(), {}, set()
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return model, "", flags
    for line in text.splitlines():
        key, _, value = line.partition(":")
        key = key.strip()
        if key == "model name" and value.strip():
            model = value.strip()
        elif key in ("cpu family", "model"):
            numbers[key] = value.strip()
        elif key == "flags":
            flags = set(value.split())
            break
    return model, f"{numbers.get('cpu family', '?')}/{numbers.get('model', '?')}", flags


def DiffRecords(first: str | Path, second: str | Path) -> list[dict]:
    """Per method, the trials two records folders share: how many, how many repeat the same
    trajectory (equal digests), how many reach another verdict, and which machines made each
    side (e.g. a row run again on another machine, or with another kernel)."""
    def Index(folder):
        return {(r["method"], int(r["course"]), int(r["seed"])): r for r in ReadRecords(folder)}

    a, b = Index(first), Index(second)
    rows = []
    for method in dict.fromkeys(m for m, _, _ in sorted(a)):
        shared = sorted(k for k in a if k[0] == method and k in b)
        if not shared:
            continue
        verdicts = [(Verdict(a[k]["result"]), Verdict(b[k]["result"])) for k in shared]
        rows.append({
            "method": method, "shared": len(shared),
            "same_trajectory": sum(a[k].get("trajectory") is not None
                                   and a[k].get("trajectory") == b[k].get("trajectory")
                                   for k in shared),
            "verdict_changes": sum(x != y for x, y in verdicts),
            "changed": [f"c{k[1]} s{k[2]}: {x} -> {y}"
                        for k, (x, y) in zip(shared, verdicts, strict=True) if x != y],
            "successes": (sum(x == "goal" for x, _ in verdicts),
                          sum(y == "goal" for _, y in verdicts)),
            "machines": (sorted({MachineLabel(a[k].get("machine")) for k in shared}),
                         sorted({MachineLabel(b[k].get("machine")) for k in shared}))})
    return rows


def Verdict(result: dict) -> str:
    """"goal", the failure, or how the run stopped."""
    if result.get("reached_goal"):
        return "goal"
    return str(result.get("failure") or result.get("stopped") or "none")


def FormatDiff(rows: list[dict], labels: tuple[str, str]) -> str:
    lines = [f"| method | shared trials | same trajectory | verdict changes | successes "
             f"{labels[0]} / {labels[1]} | machines {labels[0]} | machines {labels[1]} | "
             "changed |", "|---|---:|---:|---:|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['method']} | {r['shared']} | {r['same_trajectory']} | "
                     f"{r['verdict_changes']} | {r['successes'][0]} / {r['successes'][1]} | "
                     f"{'; '.join(r['machines'][0])} | {'; '.join(r['machines'][1])} | "
                     f"{'; '.join(r['changed']) or '—'} |")
    return "\n".join(lines)
