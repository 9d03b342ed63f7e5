"""DAgger's rounds (Ross, Gordon and Bagnell 2011), with the privileged demonstrators as the
teachers: the learned policies drive, their demonstrators label what they visit, the labels
join the earlier data, Eq. 1 retrains, and each round's models are judged closed loop on `dev`.

Round k = 1, 2, ... (`DaggerRounds`):
1. collect `samples` DAgger samples per policy into `OUT/round<k>/data` (`nauts_drake.jobs.
   collect` with a learner: the models of round k - 1, the start models for k = 1; the teacher
   drives a share beta_k = beta * decay^(k-1) of the segments; every goal bearing; the six
   training terrains, or those `terrains` names; collection seed `seed + k`, so each round
   drives new worlds);
2. split it by episode (20 % held out, seed 0), as the demonstrations are;
3. train every policy on the demonstrations and rounds 1..k together (`nauts_drake.jobs.
   train`, the shipped hyperparameters) into the model set `models/policies/<name>_r<k>/`
   (policies not in the run are copied from the learner, so the set is whole);
4. with `competence`, run the learned rows alone on `dev` (`bench run --methods
   competence@<name>_r<k>`, records under `results/bench`: the demonstrators' rows are
   shared, run once) and write the competence table;
5. write the set's model card `card.json`: round, beta, terrains, learner, samples
   (demonstrations, DAgger, per policy), the aggregate's goal-bearing histogram, held-out NLL
   per policy, the competence on `dev`.
The rounds stop after `rounds`, or earlier once the mean competence ratio on `dev` stops
rising. Every stage resumes: a finished collection, split, model file or card is kept.
"""

from __future__ import annotations

import dataclasses as dc
import json
import math
import shutil
from pathlib import Path

import numpy as np

from nauts_drake.io import AtomicWriteText, UserInputError
from nauts_drake.jobs.bench import MODELS, POLICIES, RunBench
from nauts_drake.jobs.collect import CheckTerrains, Collect, DaggerSettings
from nauts_drake.jobs.folders import OutputFolder
from nauts_drake.spec.demonstrators import SIGHTS
from nauts_drake.spec.registry import EntryFromTag
from nauts_drake.world.terrain_types import TRAINING_SCENARIOS


class DaggerError(UserInputError):
    """DAgger settings that cannot run (the message names the argument)."""


@dc.dataclass
class DaggerConfig:
    policies: list[str]
    """Demonstrator tags or names (`max_speed` or `MaxSpeed`)."""
    data: list[str]
    """The demonstration datasets (split), aggregated with every round."""
    start: str
    """Folder of the round-0 learners (`<Policy>.npz`)."""
    out: str
    rounds: int = 3
    samples: int = 2000
    """DAgger samples per policy and round."""
    beta: float = 0.5
    decay: float = 0.5
    label_every: int = 2
    seed: int = 0
    goal_input: str = "teacher"
    steps: int = 100
    inducing: int = 128
    name: str = "dagger"
    """Model sets are `models/policies/<name>_r<k>/`."""
    competence: bool = True
    workers: int = 1
    executor: str = "local"
    address: str | None = None
    records: str | None = "results/bench"
    models_root: str = str(MODELS)
    terrains: list[str] = dc.field(default_factory=lambda: list(TRAINING_SCENARIOS))
    """Training terrains only (the collector refuses others for DAgger)."""
    threads: int | None = None
    """Torch threads of the rounds' training (None: torch's default, one per core)."""
    teacher_sight: str = "all"
    """The labelling teachers' `Avoidance.sight` (`camera`: they plan only on what the
    learner's camera could show)."""

    def Beta(self, k: int) -> float:
        return self.beta * self.decay ** (k - 1)

    def SetName(self, k: int) -> str:
        return f"{self.name}_r{k}"

    def SetFolder(self, k: int) -> Path:
        return Path(self.models_root) / self.SetName(k)


def DaggerRounds(config: DaggerConfig, progress: bool = True, command: str = "") -> list[dict]:
    """Runs the rounds (see the module docstring); returns each round's model card."""

    tags = [EntryFromTag("controller", p).tag for p in config.policies]
    if config.rounds < 1 or config.samples < 1:
        raise DaggerError("--rounds and --samples must be >= 1")
    if not 0.0 <= config.beta <= 1.0 or not 0.0 <= config.decay <= 1.0:
        raise DaggerError(f"--beta {config.beta}, --decay {config.decay}: must lie in [0, 1]")
    CheckTerrains(list(config.terrains), dagger=True)
    if config.teacher_sight not in SIGHTS:
        raise DaggerError(f"--teacher-sight {config.teacher_sight}: one of {', '.join(SIGHTS)}")
    for folder in config.data:
        if not (Path(folder) / "split.json").exists():
            raise DaggerError(f"--data {folder}: no split.json (nauts-drake data split "
                              f"{folder})")
    with OutputFolder(config.out, None, command):
        return _Rounds(config, tags, progress, command)


def _Rounds(config: DaggerConfig, tags: list[str], progress: bool, command: str) -> list[dict]:
    """`DaggerRounds` once its settings are checked and its folder locked."""
    from nauts_drake.data.dataset import WriteSplit
    from nauts_drake.jobs.train import TrainPolicies

    cards: list[dict] = []
    start_ratio = StartRatio(config)  # round 0: the learners the rounds start from
    for k in range(1, config.rounds + 1):
        learner = Path(config.start) if k == 1 else config.SetFolder(k - 1)
        round_dir = Path(config.out) / f"round{k}"
        data = round_dir / "data"
        Collect(tags, list(config.terrains), config.samples, data, seed=config.seed + k,
                workers=config.workers, executor=config.executor, address=config.address,
                resume=data.exists(), progress=progress, command=command, bearing="full",
                dagger=DaggerSettings(str(learner), config.Beta(k), config.label_every),
                teacher_sight=config.teacher_sight)
        if not (data / "split.json").exists():
            WriteSplit(data, 0.2, 0)
        models = config.SetFolder(k)
        aggregate = [Path(d) for d in config.data] + [
            Path(config.out) / f"round{j}" / "data" for j in range(1, k + 1)]
        missing = [t for t in tags if not (models / f"{t}.npz").exists()]
        features = LearnerFeatures(learner, tags)
        if missing:
            TrainPolicies(aggregate, missing, models, "adam", config.steps, config.inducing,
                          config.seed, progress=progress, command=command,
                          goal_input=config.goal_input, threads=config.threads,
                          features=features)
        for policy in POLICIES:  # the set is whole: the others as the learner had them
            if not (models / f"{policy}.npz").exists():
                shutil.copyfile(learner / f"{policy}.npz", models / f"{policy}.npz")
        card = ModelCard(config, k, learner, features, aggregate, tags, round_dir, progress,
                         command)
        AtomicWriteText(models / "card.json", json.dumps(card, indent=2) + "\n")
        cards.append(card)
        if StoppedRising([start_ratio, *(c.get("mean_competence_ratio") for c in cards)]):
            break
    return cards


def LearnerFeatures(learner: Path, tags: list[str]) -> list[str]:
    """The observation features the round's learners compute (each round retrains with its
    learners' own); DaggerError when they differ between the policies."""
    from nauts_drake.prediction.model_file import ReadModelFile

    found = {tag: ReadModelFile(learner / f"{tag}.npz").header.get("observation_features", [])
             for tag in tags}
    if len({tuple(f) for f in found.values()}) > 1:
        raise DaggerError(f"--start {learner}: its learners compute different observation "
                          f"features ({found}); a round retrains them all with one set")
    return list(next(iter(found.values()), []))


def ModelCard(config: DaggerConfig, k: int, learner: Path, features: list[str],
              aggregate: list[Path], tags: list[str], round_dir: Path, progress: bool,
              command: str) -> dict:
    """Round k's card (see the module docstring), with the competence run when asked;
    `features`: the learners' observation features (`LearnerFeatures`)."""
    from nauts_drake.data.dataset import BearingCounts, CheckShards, ShardPaths
    from nauts_drake.jobs.train import PolicyTrainingData
    from nauts_drake.prediction.model_file import ReadModelFile

    card: dict = {"round": k, "set": config.SetName(k), "beta": config.Beta(k),
                  "terrains": list(config.terrains), "teacher_sight": config.teacher_sight,
                  "learner": str(learner), "data": [str(d) for d in aggregate],
                  "goal_input": config.goal_input, "label_every": config.label_every,
                  "observation_features": features,
                  "command": command, "policies": {}}
    for tag in tags:
        train, _ = PolicyTrainingData(aggregate, tag, "teacher")
        dagger_samples = sum(m.samples for m in CheckShards(
            [p for p in ShardPaths(aggregate[-1]) if p.parent.name == tag]))
        header = ReadModelFile(config.SetFolder(k) / f"{tag}.npz").header
        card["policies"][tag] = {
            "train_samples": int(header["data"]["train_samples"]),
            "dagger_samples_this_round": int(dagger_samples),
            "bearing_histogram": [int(c) for c in BearingCounts(train["teacher_goal"])],
            "held_out_nll": header["held_out"].get("nll"),
        }
    if config.competence:
        from nauts_drake.evaluation.benchmark import ReadTrials
        from nauts_drake.evaluation.competence import CompetenceRows, FormatCompetence
        from nauts_drake.evaluation.records import BenchRecordsFolder
        from nauts_drake.jobs.bench import ExpandMethods
        from nauts_drake.world.courses import GENERATOR_VERSION

        bench = round_dir / "bench"
        methods = [m for m in ExpandMethods([f"competence@{config.SetName(k)}"])
                   if not m.startswith("alone_") or m.split("@")[0][6:] in tags]
        RunBench("dev", methods, bench, workers=config.workers, executor=config.executor,
                 address=config.address, resume=bench.exists() or _Recorded(config),
                 progress=progress, command=command, records=config.records)
        if config.records is not None:
            folder = BenchRecordsFolder(config.records, "dev", GENERATOR_VERSION)
            trials, sections = ReadTrials(None, folder)
        else:
            trials, sections = ReadTrials(bench)
        rows = CompetenceRows(trials, sections, config.SetName(k))
        AtomicWriteText(round_dir / "competence.md", FormatCompetence(rows) + "\n")
        for row in rows:
            card["policies"].setdefault(row.policy, {}).update(
                {"competence_ratio": row.ratio, "learned_successes": row.learned_successes,
                 "teacher_successes": row.teacher_successes, "pairs": row.pairs,
                 "off_edge": row.off_edge})
        ratios = [row.ratio for row in rows if math.isfinite(row.ratio)]
        card["mean_competence_ratio"] = float(np.mean(ratios)) if ratios else None
    return card


def StoppedRising(ratios: list[float | None]) -> bool:
    """Whether the mean competence ratio of the newest round (last) is no higher than the one
    before it (None: not measured, then the rounds go on). `ratios[0]` is round 0's."""
    return len(ratios) >= 2 and None not in ratios[-2:] and ratios[-1] <= ratios[-2]


def StartRatio(config: DaggerConfig) -> float | None:
    """Round 0's mean competence ratio on `dev`: the start set's, from the records, when the
    start is a model set (the shipped one or a folder under the models root) whose learned rows
    share pairs with their demonstrators there; else None."""
    if not config.competence or config.records is None:
        return None
    from nauts_drake.evaluation.benchmark import ReadTrials
    from nauts_drake.evaluation.competence import CompetenceRows
    from nauts_drake.evaluation.records import BenchRecordsFolder, HasRecords
    from nauts_drake.world.courses import GENERATOR_VERSION

    start, root = Path(config.start).resolve(), Path(config.models_root).resolve()
    if start == root:
        name = ""  # the shipped models' rows have no @set
    elif start.parent == root:
        name = start.name
    else:
        return None
    folder = BenchRecordsFolder(config.records, "dev", GENERATOR_VERSION)
    if not HasRecords(folder):
        return None
    ratios = [row.ratio for row in CompetenceRows(*ReadTrials(None, folder), name)
              if math.isfinite(row.ratio)]
    return float(np.mean(ratios)) if ratios else None


def _Recorded(config: DaggerConfig) -> bool:
    """Whether the records folder already holds `dev` trials (then the run resumes them)."""
    from nauts_drake.evaluation.records import BenchRecordsFolder, HasRecords
    from nauts_drake.world.courses import GENERATOR_VERSION

    return config.records is not None and HasRecords(
        BenchRecordsFolder(config.records, "dev", GENERATOR_VERSION))
