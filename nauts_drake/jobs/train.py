"""Training the policy models of a dataset: one model file and training log per policy.

For each policy: its training episodes (by the dataset's `split.json`) train the model with
Eq. 1 (`nauts_drake.prediction.train`), its held-out episodes evaluate it
(`nauts_drake.prediction.evaluate`), and `OUT/<Policy>.npz` (the model file, with the command,
the data summary and the held-out metrics in its header) and `OUT/<Policy>.log.json` (loss,
NLL and RMSE per step) are written atomically. `goal_input` (`GOAL_INPUTS`) picks what the
model's goal input is; the header's `goal_input` says which (a file without it: hindsight).
`features` (`nauts_drake.prediction.features`) are channels the model computes from the
observation before its kernel; the header's `observation_features` names them.
"""

from __future__ import annotations

import dataclasses as dc
import json
import time
from pathlib import Path

import numpy as np

from nauts_drake.data.dataset import DatasetError, LoadPolicySamples
from nauts_drake.data.samples import TeacherGoals
from nauts_drake.data.shards import Shard
from nauts_drake.io import AtomicWriteText, UserInputError
from nauts_drake.jobs.folders import OutputFolder
from nauts_drake.jobs.progress import ProgressBar
from nauts_drake.prediction.evaluate import HeldOutMetrics, OutputNoise
from nauts_drake.prediction.features import (
    CheckFeatures,
    FeatureCamera,
    FeatureError,
    WithFeaturesUint8,
)
from nauts_drake.prediction.model_file import ModelFile, ReadModelFile, WriteModelFile
from nauts_drake.prediction.predictor import PredictorCore
from nauts_drake.prediction.train import (
    GOAL_INPUTS,
    GoalReach,
    TeacherGoalInput,
    ToModelFile,
    Train,
    TrainConfig,
)
from nauts_drake.spec.registry import EntryFromTag
from nauts_drake.spec.sensors import CameraConfig

MAX_INDUCING = 4096
"""Most inducing inputs m: the kernel matrix K(Z, Z) is m x m per output and K(x, Z) a map per
inducing input (at m = 256 a forecast already takes about 1 ms per policy)."""


class TrainError(UserInputError):
    """Training settings that cannot run (the message names the argument)."""


def TrainPolicies(data: Path | list[Path], policies: list[str], out: Path, optimizer: str,
                  steps: int,
                  inducing: int, seed: int, progress: bool = True, command: str = "",
                  goal_input: str = "hindsight", threads: int | None = None,
                  features: list[str] | tuple[str, ...] = ()) -> dict:
    """Trains each policy's model (Eq. 1) on `data` into `out`; `threads`: torch's threads
    (None: its default, one per core; 1 beside other jobs, docs/performance.md); `features`:
    the observation features the models compute (none: the observation as recorded)."""
    if goal_input not in GOAL_INPUTS:
        raise TrainError(f"--goal-input {goal_input}: one of {', '.join(GOAL_INPUTS)}")
    if steps < 1:
        raise TrainError(f"--steps {steps}: must be >= 1")
    if threads is not None:
        if threads < 1:
            raise TrainError(f"--threads {threads}: must be >= 1")
        import torch

        torch.set_num_threads(threads)
    if not 1 <= inducing <= MAX_INDUCING:
        raise TrainError(f"--inducing {inducing}: must be in [1, {MAX_INDUCING}]")
    if Path(out).exists() and not Path(out).is_dir():
        raise TrainError(f"--out {out}: is a file, not a folder for the model files")
    samples = {}
    for name in policies:  # every policy's data read and checked before any training
        tag = EntryFromTag("controller", name).tag
        samples[tag] = PolicyTrainingData(data, tag, goal_input)
        if inducing > len(samples[tag][0]["goal"]):
            raise TrainError(f"--inducing {inducing}: more than the {len(samples[tag][0]['goal'])}"
                             f" training samples of {tag} in {data}")
        try:
            CheckFeatures(tuple(features), samples[tag][0]["observation"].shape[1])
        except FeatureError as error:
            raise TrainError(f"--features: {error}") from None
    with OutputFolder(out, None, command):
        return _TrainEach(samples, data, Path(out), optimizer, steps, inducing, seed, progress,
                          command, goal_input, tuple(features))


def _TrainEach(samples: dict, data: Path | list[Path], out: Path, optimizer: str, steps: int,
               inducing: int, seed: int, progress: bool, command: str, goal_input: str,
               features: tuple[str, ...]) -> dict:
    """`TrainPolicies` once its data is read and its folder locked: each policy in turn. The
    kernel trains on the featured observations; the calibration and the held-out metrics ask
    the model file as a controller does, with the observations as recorded."""
    report = {}
    camera = CameraConfig()  # the features' geometry: the default mount the data was taken with
    for tag, (train, held) in samples.items():
        config = TrainConfig(optimizer=optimizer, steps=steps, inducing=inducing, seed=seed)
        bar = ProgressBar(steps, "step", progress, label=f"{tag} ({optimizer})")
        start = time.perf_counter()

        def show_step(step: int, loss: float, nll: float, bar: ProgressBar = bar) -> None:
            bar.SetTo(step, f"loss {loss:.3f} nll {nll:.2f}")

        featured = {**train, "observation": WithFeaturesUint8(train["observation"], features,
                                                              camera)}
        model, posterior, log = Train(featured, config, show_step)
        del featured
        seconds = time.perf_counter() - start
        bar.Close()
        dt = float(np.median(np.diff(np.unique(train["time"])))) if len(train["time"]) > 1 \
            else 0.2
        dt = round(dt, 3)
        model_file = ToModelFile(model, posterior, tag, dt, {
            "command": command, "optimizer": optimizer, "train_config": dc.asdict(config),
            "goal_input": goal_input,
            **({"observation_features": list(features), "feature_camera": FeatureCamera(camera)}
               if features else {}),
            "training_seconds": seconds,
            "data": {"dir": ", ".join(map(str, Folders(data))),
                     "train_samples": len(train["goal"]),
                     "validation_samples": len(held["goal"]),
                     "train_episodes": int(len(np.unique(train["episode"]))),
                     "validation_episodes": int(len(np.unique(held["episode"]))),
                     "terrains": sorted(map(str, np.unique(train["terrain"])))}})
        model_file = Calibrated(model_file, train, held)
        size = WriteModelFile(out / f"{tag}.npz", model_file)
        AtomicWriteText(out / f"{tag}.log.json", json.dumps(dc.asdict(log)) + "\n")
        report[tag] = {"bytes": size, "seconds": round(seconds, 1),
                       **model_file.header["held_out"]}
    return report


def Folders(data: Path | list[Path]) -> list[Path]:
    return [Path(d) for d in data] if isinstance(data, list | tuple) else [Path(data)]


def PolicyTrainingData(data: Path | list[Path], tag: str, goal_input: str = "hindsight"
                       ) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """One policy's (training, held-out) arrays from one dataset or several (each split by its
    own `split.json`, concatenated: DAgger's rounds aggregate with the demonstrations), with
    the goal input `goal_input` asks for (the teacher's goal clipped to the reach of the
    training part's hindsight goals, for both)."""
    derived = ShardTeacherGoals if goal_input == "teacher" else None
    train = _Concatenate([LoadPolicySamples(d, tag, "train", derived) for d in Folders(data)])
    held_parts = []
    for folder in Folders(data):
        try:
            held_parts.append(LoadPolicySamples(folder, tag, "validation", derived))
        except DatasetError:
            if len(Folders(data)) == 1:
                raise
    if not held_parts:  # several datasets, none with a held-out episode of this policy
        raise DatasetError(f"{', '.join(map(str, Folders(data)))}: policy {tag} has no "
                           "validation samples")
    held = _Concatenate(held_parts)
    if goal_input == "hindsight":
        return train, held
    reach = GoalReach(train)
    return TeacherGoalInput(train, reach), TeacherGoalInput(held, reach)


def _Concatenate(parts: list[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """The arrays of several datasets end to end; episode numbers kept apart per dataset (the
    k-th dataset's episode e becomes k * 10^6 + e: each numbers its episodes from 0)."""
    if len(parts) == 1:
        return parts[0]
    keys = set.intersection(*(set(p) for p in parts))
    joined = {key: np.concatenate([p[key] for p in parts]) for key in keys}
    joined["episode"] = np.concatenate([p["episode"] + k * 1_000_000
                                        for k, p in enumerate(parts)])
    return joined


def ShardTeacherGoals(shard: Shard) -> dict[str, np.ndarray]:
    """`teacher_goal` (S, 2): the episode's goal (from the shard's spec) seen from each sample's
    estimated pose, robot frame, metres (`TeacherGoals`)."""
    from pydrake.common.yaml import yaml_load_typed

    from nauts_drake.spec.diagram import DiagramSpec

    goal = yaml_load_typed(schema=DiagramSpec, data=shard.meta.spec_yaml).scenario.goal
    return {"teacher_goal": TeacherGoals(shard.arrays["estimated_state"][:, :3], goal)}


def Calibrated(model_file: ModelFile, train: dict[str, np.ndarray],
               held: dict[str, np.ndarray]) -> ModelFile:
    """The model file with its per-output noise (`OutputNoise`, from training residuals) and
    its held-out metrics under it (`held_out`), and under the shared noise of Eq. 1
    (`held_out_shared_noise`: the model as Eq. 1 left it)."""
    dt = float(model_file.header["dt"])
    mean = model_file.arrays["output_mean"].astype(np.float64)
    arrays = {k: v for k, v in model_file.arrays.items() if k != "output_noise"}
    shared = PredictorCore(ModelFile(model_file.header, arrays))
    noise = OutputNoise(shared, train)
    header = {**model_file.header,
              "held_out_shared_noise": HeldOutMetrics(
                  shared, float(model_file.header["noise_variance"]), held, dt, mean),
              "held_out": HeldOutMetrics(shared, noise, held, dt, mean)}
    return ModelFile(header, {**arrays, "output_noise": noise.astype(np.float64)})


def RecalibratePolicies(data: Path | list[Path], policies: list[str], out: Path) -> dict:
    """Adds the per-output noise and fresh held-out metrics to existing model files in `out`
    (the GP itself unchanged; `nauts-drake train --recalibrate`)."""
    report = {}
    for name in policies:
        tag = EntryFromTag("controller", name).tag
        path = out / f"{tag}.npz"
        old = ReadModelFile(path)
        model_file = Calibrated(old, *PolicyTrainingData(
            data, tag, old.header.get("goal_input", "hindsight")))
        WriteModelFile(path, ModelFile({k: v for k, v in model_file.header.items()
                                        if k not in ("format", "version")}, model_file.arrays))
        report[tag] = model_file.header["held_out"]
    return report
