"""Does an obstacle channel make the learned policies turn? A probe: one policy trained with Eq. 1
on the same data with the observation as it is and with a fifth channel, the steepness of the
ground the depth channel sees, then the turn gap (benchmarks/turn_gap.py) of both.

    python benchmarks/steepness_probe.py --policy ObstacleAvoidance
        --data data/demos_full data/dagger/round1/data --against data/dagger/stuck1:all
        --out out/steepness_probe [--raw models/policies/dagger_r1]

Steepness: the observation's depth cells back-projected into base_link (`DepthPoints`, the
default camera), and for each cell the upward slope angle to the cell two rows below it in the
image (nearer the robot), 0 (flat, or no depth) to 255 (vertical: a rock's or a trunk's face).
Ground and its bumps stay near 0 whatever the robot's pitch; obstacles stand out. The channel is
computed from the stored (8-bit) observations, so the probe needs no new collection. With
`--raw` an existing model of the same data stands in for the first training. Prints each
model's held-out NLL, its training time and the turn-gap table. A probe, not a shipped option:
the run-time predictors do not compute the channel.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "benchmarks"))

import turn_gap  # noqa: E402

from nauts_drake.data.dataset import LoadPolicySamples  # noqa: E402
from nauts_drake.jobs.train import Calibrated, PolicyTrainingData, ShardTeacherGoals  # noqa: E402
from nauts_drake.prediction.features import WithFeaturesUint8  # noqa: E402
from nauts_drake.prediction.model_file import ModelFile, ReadModelFile, WriteModelFile  # noqa: E402
from nauts_drake.prediction.predictor import PredictorCore  # noqa: E402
from nauts_drake.prediction.train import ToModelFile, Train, TrainConfig  # noqa: E402
from nauts_drake.spec.sensors import CameraConfig  # noqa: E402


def Main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policy", default="ObstacleAvoidance")
    parser.add_argument("--data", nargs="+", required=True, help="training datasets (split)")
    parser.add_argument("--against", nargs="+", required=True, help="DIR:part to score on")
    parser.add_argument("--out", required=True)
    parser.add_argument("--raw", help="a model set already trained on --data without the channel")
    args = parser.parse_args()
    out = Path(args.out)
    train, held = PolicyTrainingData([Path(d) for d in args.data], args.policy, "teacher")
    models = {"as recorded": _Model(args, train, held, out / "raw", steep=False),
              "with steepness": _Model(args, train, held, out / "steepness", steep=True)}
    turn_gap.PrintHeader(["policy", "data", "model"])
    for spec in args.against:
        folder, _, part = spec.partition(":")
        samples = turn_gap.Draw(LoadPolicySamples(Path(folder), args.policy, part or "all",
                                                  ShardTeacherGoals), 600)
        steep = {**samples, "observation": WithSteepness(samples["observation"])}
        for name, model in models.items():
            chosen_samples = steep if name == "with steepness" else samples
            turn_gap.PrintRows([args.policy, f"{turn_gap.Label(folder)}:{part or 'all'}", name],
                               turn_gap.Groups(samples), samples["teacher_turn"],
                               turn_gap.Turns(PredictorCore(model), chosen_samples))


def _Model(args, train: dict, held: dict, folder: Path, steep: bool) -> ModelFile:
    if not steep and args.raw:
        model = ReadModelFile(Path(args.raw) / f"{args.policy}.npz")
        print(f"as recorded ({args.raw}): held-out NLL {model.header['held_out']['nll']:.2f}")
        return model
    if steep:
        train = {**train, "observation": WithSteepness(train["observation"])}
        held = {**held, "observation": WithSteepness(held["observation"])}
    start = time.perf_counter()
    model, posterior, _ = Train(train, TrainConfig(seed=0))
    seconds = time.perf_counter() - start
    model_file = Calibrated(ToModelFile(model, posterior, args.policy, 0.2, {
        "goal_input": "teacher", "probe": "steepness" if steep else "as recorded"}), train, held)
    folder.mkdir(parents=True, exist_ok=True)
    WriteModelFile(folder / f"{args.policy}.npz", model_file)
    print(f"{'with steepness' if steep else 'as recorded'}: held-out NLL "
          f"{model_file.header['held_out']['nll']:.2f}, trained in {seconds:.0f} s")
    return model_file


def WithSteepness(observations: np.ndarray) -> np.ndarray:
    """(N, 4, H, W) uint8 RGB-D -> (N, 5, H, W) uint8, the steepness channel last (the model
    option's own arithmetic, `nauts_drake.prediction.features`)."""
    return WithFeaturesUint8(observations, ["steepness"], CameraConfig())


if __name__ == "__main__":
    Main()
