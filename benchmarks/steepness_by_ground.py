"""What the steepness channel reads on each kind of ground: the share of steep cells in view.

The shipped models read the camera tensor with one more channel, the steepness of what the
depth channel sees (`nauts_drake.prediction.features`): 0 for ground, 1 for a vertical face. It
was made to show the faces of rocks and trunks, the obstacles of the training terrains. This
drives each diagram with its own controller for `duration` seconds, logs the observation the
controller reads, computes the channel as the models do (the features' default camera) and
prints, in bins of the robot's distance from its start, the median over the frames of the
share of cells with steepness >= 0.5 (a slope steeper than 45 degrees) and of the channel's
mean. Frames before the camera's first image (t < 0.2 s) are left out.

    python benchmarks/steepness_by_ground.py [--diagrams diagrams/tall_grass.yaml ...]
        [--duration 25] [--bin 3]
"""

from __future__ import annotations

import argparse
import dataclasses as dc
import sys
from pathlib import Path

import numpy as np

from nauts_drake.prediction.features import WithFeatures
from nauts_drake.run import Simulate
from nauts_drake.spec.diagram import LoadDiagramSpec
from nauts_drake.spec.sensors import CameraConfig

ROOT = Path(__file__).parents[1]
DIAGRAMS = ["tall_grass", "short_grass", "large_rocks", "forest_train", "forest"]
STEEP = 0.5
"""Steepness at and above which a cell counts as steep (a slope of 45 degrees or more)."""


def SteepnessAlong(diagram: str, duration: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(distance from the start (m), share of steep cells, mean steepness), one per frame."""
    spec = LoadDiagramSpec(diagram)
    spec = dc.replace(spec, logging=dc.replace(spec.logging, observation=True))
    logs = Simulate(spec, duration=duration).logs
    layout = spec.observation
    images = np.asarray(logs["observation"]).reshape(-1, layout.channels, layout.height,
                                                     layout.width)
    keep = np.asarray(logs["t"]) >= 0.2
    steepness = WithFeatures(images[keep], ["steepness"], CameraConfig())[:, -1]
    xy = np.asarray(logs["true_pose"])[keep, :2]
    distance = np.linalg.norm(xy - xy[0], axis=1)
    return (distance, np.mean(steepness >= STEEP, axis=(1, 2)),
            np.mean(steepness, axis=(1, 2)))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--diagrams", nargs="+",
                        default=[str(ROOT / "diagrams" / f"{d}.yaml") for d in DIAGRAMS])
    parser.add_argument("--duration", type=float, default=25.0)
    parser.add_argument("--bin", type=float, default=3.0, help="distance bin, m")
    args = parser.parse_args()
    print(f"share of cells with steepness >= {STEEP} (median over the frames of each bin; "
          f"in brackets the channel's mean), {args.duration:.0f} s per diagram")
    for diagram in args.diagrams:
        distance, steep, mean = SteepnessAlong(diagram, args.duration)
        bins = np.floor(distance / args.bin).astype(int)
        cells = [f"{k * args.bin:.0f}-{(k + 1) * args.bin:.0f} m: "
                 f"{np.median(steep[bins == k]):.3f} ({np.median(mean[bins == k]):.3f})"
                 for k in np.unique(bins)]
        print(f"{Path(diagram).stem} ({len(steep)} frames, all: {np.median(steep):.3f}, "
              f"90th percentile {np.quantile(steep, 0.9):.3f})")
        print("    " + "; ".join(cells))
    return 0


if __name__ == "__main__":
    sys.exit(main())
