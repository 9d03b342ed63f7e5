"""Datasets: folders of demonstration shards -- summary, merge, a split by episode, loading.

A dataset folder holds `<PolicyTag>/<terrain>_e<episode>.npz` shards (`nauts_drake.data.shards`)
and, once split, `split.json`: for each policy the validation episodes as "terrain/episode"
(held out per policy x terrain, so each terrain is in both parts; never split by sample: the
samples of one episode are strongly correlated).
"""

from __future__ import annotations

import dataclasses as dc
import json
import shutil
from collections.abc import Callable
from pathlib import Path

import numpy as np

from nauts_drake.data.shards import ReadShard, Shard, ShardError, ShardMeta
from nauts_drake.io import AtomicWriteText, UserInputError


class DatasetError(UserInputError):
    """A folder that is not a usable dataset (the message names it and why)."""


def ShardPaths(directory: Path) -> list[Path]:
    """Every shard of a dataset folder, sorted; a missing or shard-less folder is an error."""
    directory = Path(directory)
    if not directory.is_dir():
        raise DatasetError(f"{directory}: no such dataset folder")
    paths = sorted(directory.glob("*/*.npz"))
    if not paths:
        raise DatasetError(f"{directory}: holds no shards (<Policy>/<terrain>_e<k>.npz)")
    return paths


@dc.dataclass
class Summary:
    samples: dict[tuple[str, str], int]
    """(policy, terrain) -> samples."""
    episodes: dict[tuple[str, str], int]
    seconds: dict[tuple[str, str], float]
    """(policy, terrain) -> simulated seconds driven."""
    verdicts: dict[str, dict[str, int]]
    """policy -> verdict -> episodes."""
    bytes: int


def CheckShards(paths: list[Path]) -> list[ShardMeta]:
    """Reads every shard whole (a byte flipped anywhere fails the archive's CRC, naming the
    file) and checks that they all share one horizon T, step dt and observation shape, naming
    two shards that differ; returns their metadata."""
    metas: list[ShardMeta] = []
    first: tuple[Path, tuple] | None = None
    for path in paths:
        shard = ReadShard(path)
        first = _SameKind(first, path, shard)
        metas.append(shard.meta)
    return metas


def _SameKind(first: tuple[Path, tuple] | None, path: Path, shard: Shard
              ) -> tuple[Path, tuple]:
    """The first shard's (path, kind), after checking that `shard` is of the same kind."""
    kind = (shard.meta.horizon, shard.meta.dt, shard.arrays["observation"].shape[1:])
    if first is not None and kind != first[1]:
        raise DatasetError(
            f"{path}: horizon T {kind[0]}, dt {kind[1]} s, observation {kind[2]}, but "
            f"{first[0]} has T {first[1][0]}, dt {first[1][1]} s, observation {first[1][2]}: "
            "one dataset holds one kind of sample")
    return first or (path, kind)


def Summarize(directories: list[Path]) -> Summary:
    summary = Summary({}, {}, {}, {}, 0)
    paths = [path for directory in directories for path in ShardPaths(directory)]
    for path, meta in zip(paths, CheckShards(paths), strict=True):
        key = (meta.policy, meta.terrain)
        summary.samples[key] = summary.samples.get(key, 0) + meta.samples
        summary.episodes[key] = summary.episodes.get(key, 0) + 1
        summary.seconds[key] = summary.seconds.get(key, 0.0) + meta.sim_time
        verdicts = summary.verdicts.setdefault(meta.policy, {})
        verdicts[meta.verdict] = verdicts.get(meta.verdict, 0) + 1
        summary.bytes += path.stat().st_size
    return summary


def FormatSummary(summary: Summary) -> str:
    """A markdown table: samples (episodes) per policy x terrain, totals, hours, disk size."""
    policies = sorted({p for p, _ in summary.samples})
    terrains = sorted({t for _, t in summary.samples})
    lines = ["| policy | " + " | ".join(terrains) + " | samples | episodes | hours | verdicts |",
             "|---|" + "---:|" * (len(terrains) + 3) + "---|"]
    for p in policies:
        cells = [f"{summary.samples.get((p, t), 0)} ({summary.episodes.get((p, t), 0)})"
                 for t in terrains]
        samples = sum(summary.samples.get((p, t), 0) for t in terrains)
        episodes = sum(summary.episodes.get((p, t), 0) for t in terrains)
        hours = sum(summary.seconds.get((p, t), 0.0) for t in terrains) / 3600
        verdicts = ", ".join(f"{k} {v}" for k, v in sorted(summary.verdicts[p].items()))
        lines.append(f"| {p} | " + " | ".join(cells)
                     + f" | {samples} | {episodes} | {hours:.2f} | {verdicts} |")
    total = sum(summary.samples.values())
    lines.append(f"\n{total} samples, {sum(summary.episodes.values())} episodes, "
                 f"{sum(summary.seconds.values()) / 3600:.2f} h of driving, "
                 f"{summary.bytes / 1e6:.1f} MB on disk (cells: samples (episodes))")
    return "\n".join(lines)


def Merge(directories: list[Path], out: Path) -> int:
    """Copies every shard into `out` (same layout); refuses two shards of one name that differ
    (two collections with the same seed give the same shards: those are skipped). Everything
    is checked before the first copy: a refusal leaves `out` as it was."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise DatasetError(f"--out {out}: is a file, not a dataset folder")
    sources = [path for directory in directories for path in ShardPaths(directory)]
    existing = sorted(out.glob("*/*.npz")) if out.is_dir() else []
    CheckShards(sources + existing)
    copies: list[tuple[Path, Path]] = []
    planned: dict[Path, Path] = {}
    for path in sources:
        target = out / path.parent.name / path.name
        twin = planned.get(target) or (target if target.exists() else None)
        if twin is not None:
            if twin.read_bytes() == path.read_bytes():
                continue
            raise DatasetError(f"{path}: {twin} holds a different shard of the same name (a "
                               "collection with another seed? merge into separate folders)")
        planned[target] = path
        copies.append((path, target))
    for path, target in copies:
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(path, target.with_suffix(".npz.part"))
        target.with_suffix(".npz.part").replace(target)
    return len(copies)


def SplitEpisodes(metas: list[ShardMeta], validation: float, seed: int
                  ) -> dict[str, list[str]]:
    """policy -> its validation episodes ("terrain/episode"): a `validation` share of each
    policy x terrain's episodes (at least one when there are two or more), drawn by `seed`."""
    if not 0.0 <= validation < 1.0:
        raise DatasetError(f"--validation {validation}: must lie in [0, 1)")
    groups: dict[tuple[str, str], list[int]] = {}
    for meta in metas:
        groups.setdefault((meta.policy, meta.terrain), []).append(meta.episode)
    held: dict[str, list[str]] = {}
    for (policy, terrain), episodes in sorted(groups.items()):
        rng = np.random.default_rng([seed, len(episodes), sum(map(ord, policy + terrain))])
        count = int(round(validation * len(episodes)))
        if validation > 0 and len(episodes) >= 2:
            count = max(count, 1)
        chosen = rng.choice(sorted(episodes), size=min(count, len(episodes) - 1), replace=False)
        held.setdefault(policy, []).extend(f"{terrain}/{int(e)}" for e in sorted(chosen))
    return held


def WriteSplit(directory: Path, validation: float, seed: int) -> Path:
    metas = CheckShards(ShardPaths(directory))
    held = SplitEpisodes(metas, validation, seed)
    path = Path(directory) / "split.json"
    AtomicWriteText(path, json.dumps({"validation_fraction": validation, "seed": seed,
                                      "validation": held}, indent=2) + "\n")
    return path


def LoadPolicySamples(directory: Path, policy: str, part: str = "all",
                      derived: Callable[[Shard], dict[str, np.ndarray]] | None = None
                      ) -> dict[str, np.ndarray]:
    """Every array of one policy's shards concatenated (plus `episode` and `terrain` per
    sample), for `part` "all", "train" or "validation" (by `split.json`). `derived(shard)`
    adds per-sample arrays computed from each shard (labels the collector did not write)."""
    directory = Path(directory)
    paths = sorted((directory / policy).glob("*.npz"))
    if not paths:
        raise DatasetError(f"{directory}: no shards of policy {policy}")
    held: set[str] = set()
    if part != "all":
        split_path = directory / "split.json"
        if not split_path.exists():
            raise DatasetError(f"{directory}: no split.json (nauts-drake data split "
                               f"{directory})")
        held = set(json.loads(split_path.read_text())["validation"].get(policy, []))
    parts: dict[str, list[np.ndarray]] = {}
    first: tuple[Path, tuple] | None = None
    for path in paths:
        shard = ReadShard(path)
        first = _SameKind(first, path, shard)
        is_validation = f"{shard.meta.terrain}/{shard.meta.episode}" in held
        if (part == "train" and is_validation) or (part == "validation" and not is_validation):
            continue
        arrays = {**shard.arrays, **(derived(shard) if derived else {})}
        for key, array in arrays.items():
            parts.setdefault(key, []).append(array)
        parts.setdefault("episode", []).append(np.full(shard.size, shard.meta.episode))
        parts.setdefault("terrain", []).append(np.full(shard.size, shard.meta.terrain))
    if not parts:
        raise DatasetError(f"{directory}: policy {policy} has no {part} samples")
    return {key: np.concatenate(arrays) for key, arrays in parts.items()}


BEARING_SECTORS = 8
"""`GoalBearings`' histogram: sectors of 45 degrees from -180 (behind, turning left) on."""


def GoalBearings(directories: list[Path]) -> dict[tuple[str, str], list[int]]:
    """(dataset folder, policy) -> the histogram of the goal's bearing seen from the robot at
    every sample (its episode's goal from the shard's spec, the estimated pose), counts per
    `BEARING_SECTORS` sector from -pi: what goal directions a dataset teaches."""
    from pydrake.common.yaml import yaml_load_typed

    from nauts_drake.data.samples import TeacherGoals
    from nauts_drake.spec.diagram import DiagramSpec

    counts: dict[tuple[str, str], np.ndarray] = {}
    for directory in directories:
        for path in ShardPaths(directory):
            shard = ReadShard(path)
            goal = yaml_load_typed(schema=DiagramSpec, data=shard.meta.spec_yaml).scenario.goal
            histogram = BearingCounts(TeacherGoals(shard.arrays["estimated_state"][:, :3], goal))
            key = (str(directory), shard.meta.policy)
            counts[key] = counts.get(key, np.zeros(BEARING_SECTORS, int)) + histogram
    return {key: [int(c) for c in value] for key, value in sorted(counts.items())}


def BearingCounts(relative_goals: np.ndarray) -> np.ndarray:
    """Counts of the bearings of relative goals (N, 2) [dx, dy] (robot frame) in the
    `BEARING_SECTORS` equal sectors from -pi."""
    counts, _ = np.histogram(np.arctan2(relative_goals[:, 1], relative_goals[:, 0]),
                             bins=BEARING_SECTORS, range=(-np.pi, np.pi))
    return counts


def FormatGoalBearings(counts: dict[tuple[str, str], list[int]]) -> str:
    """Markdown: per dataset and policy, the share of samples in each bearing sector (%)."""
    edges = np.linspace(-180, 180, BEARING_SECTORS + 1).astype(int)
    lines = ["| dataset | policy | samples | " + " | ".join(
        f"{a}..{b}" for a, b in zip(edges[:-1], edges[1:], strict=True)) + " |",
        "|---|---|---:|" + "---:|" * BEARING_SECTORS]
    for (directory, policy), row in counts.items():
        total = max(sum(row), 1)
        lines.append(f"| {directory} | {policy} | {sum(row)} | " + " | ".join(
            f"{100 * c / total:.1f}" for c in row) + " |")
    return "\n".join(lines) + "\n\n(columns: the goal's bearing from the robot, degrees, 0 = " \
        "straight ahead, +-180 = behind; cells: % of the samples)"


def PlotGoalBearings(counts: dict[tuple[str, str], list[int]], path: Path) -> None:
    """A polar bar chart per dataset (all its policies' samples), written atomically."""
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from nauts_drake.io import AtomicWriteBytes

    datasets = list(dict.fromkeys(d for d, _ in counts))
    figure, axes = plt.subplots(1, len(datasets), subplot_kw={"projection": "polar"},
                                figsize=(3.2 * len(datasets), 3.4), squeeze=False)
    width = 2 * np.pi / BEARING_SECTORS
    centres = -np.pi + width * (np.arange(BEARING_SECTORS) + 0.5)
    for axis, dataset in zip(axes[0], datasets, strict=True):
        total = np.sum([row for (d, _), row in counts.items() if d == dataset], axis=0)
        # radius: the square root of the share, so that a sector of 1 % still shows
        axis.bar(centres, np.sqrt(total / max(total.sum(), 1)), width=width * 0.95,
                 color="tab:blue")
        axis.set_theta_zero_location("N")  # straight ahead up, left (+y) to the left
        axis.set_title(f"{Path(dataset).name}: {int(total.sum())} samples\n(radius: "
                       "sqrt of the share)", fontsize=8)
        axis.set_yticklabels([])
    figure.tight_layout()
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=110)
    plt.close(figure)
    AtomicWriteBytes(path, buffer.getvalue())


__all__ = ["BearingCounts", "CheckShards", "DatasetError", "FormatGoalBearings", "FormatSummary",
           "GoalBearings", "LoadPolicySamples", "Merge", "PlotGoalBearings", "ShardError",
           "ShardPaths", "SplitEpisodes", "Summarize", "WriteSplit"]
