"""Is the teacher's turn in the learner's inputs at all? A k-nearest-neighbour regressor on the
same inputs the policy models get (the observation pooled as the kernel pools it, and the
teacher goal), scored like benchmarks/turn_gap.py.

    python benchmarks/turn_neighbours.py --policy ObstacleAvoidance
        --data data/demos_full data/dagger/round1/data data/dagger_rocks/round1/data [--k 10]

Training part of every dataset as the neighbours, the held-out part (each dataset's split) as
the queries, grouped by the goal's bearing. Distance: the mean squared difference of the
standardized pooled observation (all channels, the depth channel alone, the colour alone) plus
|g - g'|^2 / 0.5 m^2. A model-free reference: if the neighbours cannot predict the turn either,
the turn is not (as a similarity) in what the learner sees.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "benchmarks"))

import turn_gap  # noqa: E402

from nauts_drake.jobs.train import PolicyTrainingData  # noqa: E402

CHANNELS = {"RGB-D": [0, 1, 2, 3], "depth": [3], "RGB": [0, 1, 2]}
GOAL_SCALE = 0.5
"""m^2: the goal's weight in the distance (about the models' goal length scale, squared)."""
POOL = 2
"""The kernel's input pooling."""


def Main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policy", default="ObstacleAvoidance")
    parser.add_argument("--data", nargs="+", required=True)
    parser.add_argument("--k", type=int, default=10)
    args = parser.parse_args()
    train, held = PolicyTrainingData([Path(d) for d in args.data], args.policy, "teacher")
    teacher = turn_gap.TeacherTurns(held["actions"])
    neighbour_turns = turn_gap.TeacherTurns(train["actions"])
    bearing = np.degrees(np.abs(np.arctan2(held["goal"][:, 1], held["goal"][:, 0])))
    turn_gap.PrintHeader(["policy", "inputs"], predictor="neighbours")
    for name, channels in CHANNELS.items():
        points, queries = _Pooled(train, channels), _Pooled(held, channels)
        scale_mean, scale_std = points.mean(0), points.std(0) + 1e-6
        points, queries = (points - scale_mean) / scale_std, (queries - scale_mean) / scale_std
        predicted = np.array([
            neighbour_turns[_Nearest(points, train["goal"], q, g, args.k)].mean()
            for q, g in zip(queries, held["goal"], strict=True)])
        turn_gap.PrintRows([args.policy, name], turn_gap.BearingGroups(bearing), teacher,
                           predicted)


def _Pooled(data: dict[str, np.ndarray], channels: list[int]) -> np.ndarray:
    images = data["observation"][:, channels].astype(np.float32) / 255.0
    n, c, h, w = images.shape
    p = POOL
    return images[:, :, :h // p * p, :w // p * p].reshape(n, c, h // p, p, w // p, p).mean(
        axis=(3, 5)).reshape(n, -1)


def _Nearest(points: np.ndarray, goals: np.ndarray, query: np.ndarray, goal: np.ndarray,
             k: int) -> np.ndarray:
    distance = ((points - query) ** 2).mean(1) + ((goals - goal) ** 2).sum(1) / GOAL_SCALE
    return np.argpartition(distance, k)[:k]


if __name__ == "__main__":
    Main()
