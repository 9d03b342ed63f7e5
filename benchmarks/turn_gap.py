"""How much of its teacher's turning a learned policy keeps: the forecast turn rate against the
demonstrator's labels, by the goal's bearing, on the demonstrator's own states and on states
the learner visited (DAgger data).

    python benchmarks/turn_gap.py --models models/policies/dagger_r1 [more sets ...]
        --data data/demos_full:validation data/dagger/round1/data:validation
               data/dagger/stuck1:all [--policy ObstacleAvoidance ...] [--samples 600]

For each dataset part and model set, up to `samples` samples per policy (a seeded draw) are
grouped by the teacher's goal bearing (under 15 degrees, 15-60, 60 and more) and by whether they lie
within 2 s before the episode's first collision. Per group it prints the teacher's mean |omega|
over the first three commands, the model's, the RMSE between them, and the slope of the model's
omega on the teacher's (1: keeps the teacher's turns, 0: does not turn). The model is asked as
the controller asks it: the teacher goal clipped to the model's reach, the lean predictor.
Offline: no simulation; the closed-loop measure stays `nauts-drake bench competence`.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from nauts_drake.data.dataset import LoadPolicySamples  # noqa: E402
from nauts_drake.jobs.bench import POLICIES  # noqa: E402
from nauts_drake.jobs.train import ShardTeacherGoals  # noqa: E402
from nauts_drake.prediction.model_file import ReadModelFile  # noqa: E402
from nauts_drake.prediction.predictor import ClipToReach, PredictorCore  # noqa: E402

BEARINGS = (("goal ahead (< 15 deg)", 0.0, 15.0), ("15-60 deg", 15.0, 60.0),
            ("beside or behind (>= 60 deg)", 60.0, 181.0))
STEPS = 3
"""Commands averaged: the first 0.6 s of the forecast, what the plan follower executes."""
BEFORE_COLLISION = 2.0
"""Seconds before an episode's first collision that count as "near"."""


def Main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--models", nargs="+", required=True, help="model set folders")
    parser.add_argument("--data", nargs="+", required=True,
                        help="DIR:part, part one of all, train, validation")
    parser.add_argument("--policy", nargs="+", default=list(POLICIES))
    parser.add_argument("--samples", type=int, default=600)
    args = parser.parse_args()
    PrintHeader(["policy", "data", "model set"])
    for policy in args.policy:
        for spec in args.data:
            folder, _, part = spec.partition(":")
            samples = Draw(LoadPolicySamples(Path(folder), policy, part or "all",
                                             ShardTeacherGoals), args.samples)
            for models in args.models:
                model = ReadModelFile(Path(models) / f"{policy}.npz")
                PrintRows([policy, f"{Label(folder)}:{part or 'all'}", Path(models).name],
                          Groups(samples), samples["teacher_turn"],
                          Turns(PredictorCore(model), samples))


def Draw(data: dict[str, np.ndarray], count: int) -> dict[str, np.ndarray]:
    near = _NearCollision(data)
    rows = np.sort(np.random.default_rng(0).permutation(len(data["goal"]))[:count])
    goal = data["teacher_goal"][rows]
    return {"observation": data["observation"][rows], "teacher_goal": goal,
            "bearing": np.degrees(np.abs(np.arctan2(goal[:, 1], goal[:, 0]))),
            "near": near[rows], "teacher_turn": TeacherTurns(data["actions"][rows])}


def TeacherTurns(actions: np.ndarray) -> np.ndarray:
    """Per sample, the mean omega of the first STEPS commands (N, T, 2) -> (N,)."""
    return actions[:, :STEPS, 1].mean(1)


def _NearCollision(data: dict[str, np.ndarray]) -> np.ndarray:
    """Per sample: within BEFORE_COLLISION s before its episode's first collision."""
    near = np.zeros(len(data["goal"]), bool)
    episode = np.char.add(data["terrain"].astype(str), data["episode"].astype(str))
    for name in np.unique(episode):
        rows = np.where(episode == name)[0]
        hits = rows[data["collision"][rows].astype(bool)]
        if len(hits):
            t = data["time"][rows]
            near[rows] = (t >= data["time"][hits[0]] - BEFORE_COLLISION) & (
                t <= data["time"][hits[0]])
    return near


def Turns(core: PredictorCore, samples: dict[str, np.ndarray]) -> np.ndarray:
    turns = np.zeros(len(samples["teacher_goal"]))
    for k, (observation, goal) in enumerate(zip(samples["observation"],
                                                samples["teacher_goal"], strict=True)):
        actions, _, _ = core.Predict(observation / 255.0, ClipToReach(goal, core.goal_reach))
        turns[k] = actions[:STEPS, 1].mean()
    return turns


def BearingGroups(bearing: np.ndarray):
    """(name, mask) per bearing group of `BEARINGS`; `bearing` in degrees, 0 to 180."""
    for name, low, high in BEARINGS:
        yield name, (bearing >= low) & (bearing < high)


def Groups(samples: dict[str, np.ndarray]):
    """The bearing groups, then the samples just before a collision."""
    yield from BearingGroups(samples["bearing"])
    yield f"{BEFORE_COLLISION:.0f} s before a collision", samples["near"]


def Compare(teacher: np.ndarray, model: np.ndarray) -> tuple[float, float, float, float]:
    spread = float(np.var(teacher))
    slope = float(np.cov(teacher, model, bias=True)[0, 1] / spread) if spread > 1e-12 else \
        float("nan")
    return (float(np.abs(teacher).mean()), float(np.abs(model).mean()),
            float(np.sqrt(np.mean((model - teacher) ** 2))), slope)


def Label(folder: str) -> str:
    path = Path(folder)
    return f"{path.parent.parent.name}/{path.parent.name}" if path.name == "data" else path.name


def PrintHeader(labels: list[str], predictor: str = "model") -> None:
    """The markdown table's header: `labels` columns, then the comparison's."""
    print(f"| {' | '.join(labels)} | group | n | teacher abs(omega) | {predictor} abs(omega) | "
          "RMSE omega | slope |")
    print("|" + "---|" * (len(labels) + 1) + "---:|" * 5)


def PrintRows(labels: list[str], groups, teacher: np.ndarray, predicted: np.ndarray) -> None:
    """One row per group of at least 5 samples: `Compare` of the teacher's and the predicted
    turns there."""
    for group, chosen in groups:
        if chosen.sum() < 5:
            continue
        row = Compare(teacher[chosen], predicted[chosen])
        print(f"| {' | '.join(labels)} | {group} | {chosen.sum()} | {row[0]:.3f} | "
              f"{row[1]:.3f} | {row[2]:.3f} | {row[3]:.2f} |")


if __name__ == "__main__":
    Main()
