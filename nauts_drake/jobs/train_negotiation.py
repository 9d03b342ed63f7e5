"""`nauts-drake train-negotiation`: V* of Eq. 3 from the demonstration data, with the policy
models fixed (nauts_drake.negotiation.training), written as a versioned negotiation file.

For a seeded, terrain-stratified subset of a dataset's training samples (every policy's shards
that the dataset holds: the observations are views of the training terrains), each policy
model forecasts from the sample's observation and hindsight goal (clipped to the horizon's
reach, as the negotiator clips its goal); Eq. 2 (or its variant) gives the regrets; the fit
gives V* (N x q). The file also records, per training terrain, the mean weights w = V* o on
the held-out samples (the training ones when the split holds none out): what V* says before
any run.

The file's header (`nauts_drake.negotiation.training.WriteNegotiationFile`) also keeps the
regret variant, the data summary, the per-terrain weights and the command.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from nauts_drake.io import UserInputError
from nauts_drake.negotiation.training import WriteNegotiationFile


def TrainNegotiation(data: Path, models: list[Path], out: Path, samples: int = 400,
                     regret: str = "paper", progress_weight: float = 40.0,
                     lambda3: float = 1.0, lambda4: float = 0.1, seed: int = 0,
                     command: str = "") -> dict:
    """Fits V* and writes the negotiation file; returns its header."""
    from nauts_drake.control.nauts import SnakeCase
    from nauts_drake.data.dataset import DatasetError, LoadPolicySamples
    from nauts_drake.negotiation.regret import VARIANTS, ComputeRegret, RegretConfig
    from nauts_drake.negotiation.training import FitTrainingV
    from nauts_drake.prediction.batched import BatchedPredictorCore
    from nauts_drake.prediction.model_file import ReadModelFile
    from nauts_drake.prediction.predictor import ClipToReach

    if regret not in VARIANTS or "uncertainty" in regret:
        raise UserInputError(f"regret must be paper or progress, got {regret!r}")
    if samples < 2:
        raise UserInputError(f"samples must be >= 2, got {samples}")
    files = [ReadModelFile(p) for p in models]
    core = BatchedPredictorCore(files, dtype=np.float64)
    names = [SnakeCase(str(f.header["policy"])) for f in files]
    reach = float(max(f.header["goal_reach"] for f in files))
    config = RegretConfig(variant=regret, progress_weight=progress_weight)
    policies = sorted(p.name for p in Path(data).iterdir() if p.is_dir())
    if not policies:
        raise UserInputError(f"{data}: no policy folders of shards")
    rng = np.random.default_rng(seed)
    parts = {}
    for part in ("train", "validation"):
        try:
            pooled = [LoadPolicySamples(Path(data), policy, part) for policy in policies]
        except DatasetError:
            if part == "train":
                raise
            continue  # a split that holds nothing out
        parts[part] = {key: np.concatenate([p[key] for p in pooled])
                       for key in ("observation", "goal", "terrain")}
    chosen = _Stratified(parts["train"]["terrain"], samples, rng)
    shown = "validation" if "validation" in parts else "train"
    held = _Stratified(parts[shown]["terrain"], min(samples, 200), rng)

    def Regrets(part: dict, index: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        observations = part["observation"][index].reshape(len(index), -1) / 255.0
        regrets = []
        for o, g in zip(observations, part["goal"][index].astype(np.float64), strict=True):
            goal = ClipToReach(g, reach)
            goals = ClipToReach(goal, core.goal_reach)
            actions, states, _ = core.Predict(o, goals)
            regrets.append(ComputeRegret(actions, states, goal, config))
        return observations, np.array(regrets)

    observations, regrets = Regrets(parts["train"], chosen)
    fit = FitTrainingV(observations, regrets, lambda3=lambda3, lambda4=lambda4)
    terrains = parts[shown]["terrain"][held]
    weights = parts[shown]["observation"][held].reshape(len(held), -1) / 255.0 @ fit.V.T
    by_terrain = {str(t): dict(zip(names, np.round(weights[terrains == t].mean(axis=0),
                                                   4).tolist(), strict=True))
                  for t in sorted(set(terrains.tolist()))}
    header = {"policies": names,
              "observation_size": int(observations.shape[1]), "lambda3": lambda3,
              "lambda4": lambda4, "regret": regret, "progress_weight": progress_weight,
              "models": [str(p) for p in models], "data": str(data),
              "data_policies": policies, "samples": int(len(chosen)), "seed": seed,
              "iterations": fit.iterations, "converged": fit.converged,
              "objective_first_last": [fit.objective_trace[0], fit.objective_trace[-1]],
              "weights_by_terrain": by_terrain, "weights_by_terrain_on": shown,
              "command": command}
    WriteNegotiationFile(out, header, fit.V)
    return header


def _Stratified(terrain: np.ndarray, count: int, rng: np.random.Generator) -> np.ndarray:
    """`count` sample indices spread evenly over the terrains (seeded)."""
    kinds = sorted(set(terrain.tolist()))
    per = max(1, count // len(kinds))
    picks = [rng.choice(np.flatnonzero(terrain == kind), min(per, int(np.sum(terrain == kind))),
                        replace=False) for kind in kinds]
    return np.sort(np.concatenate(picks))
