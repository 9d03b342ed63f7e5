"""Policy-predictor latency: one prediction, one thread, across inducing-set sizes, observation
sizes and float32/float64, against a straightforward per-pair evaluation of the same kernel.

    python benchmarks/predictors.py [--repeats 200]

Models are made here (random hyperparameters of the right scale, inducing inputs drawn from
uniform images, solve vectors random): latency does not depend on what a model learned. Each
cell is the median over `repeats` predictions of fresh observations. The reference row computes
k(x, z_j) pair by pair with the training code's torch kernel (`ConvNetGpKernel.forward` on one
pair at a time) for the same model, in the same run. Goals (issue 10): <= 1 ms per policy and
<= 5 ms for all five at the shipped settings, on one core; the public cnn-gp code takes about
18 ms for one K(x, Z) at m = 256, 4 x 24 x 24, three layers, float32, one thread.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import torch  # noqa: E402

from nauts_drake.prediction.convnet_gp import ConvNetGpConfig, ConvNetGpKernel  # noqa: E402
from nauts_drake.prediction.model_file import ModelFile  # noqa: E402
from nauts_drake.prediction.predictor import PredictorCore

torch.set_num_threads(1)


def MakeModel(m: int, pool: int, horizon: int = 9, seed: int = 0) -> ModelFile:
    rng = np.random.default_rng(seed)
    outputs = 5 * horizon
    a = rng.standard_normal((m, m)) * 1e-3
    header = {"policy": "Bench", "horizon": horizon, "dt": 0.2,
              "kernel": {"layers": 3, "filter_size": 3, "input_pool": pool},
              "params": {"weight_variance": 2.0, "bias_variance": 0.1,
                         "readout_weight_variance": 1.0, "readout_bias_variance": 0.01},
              "goal_length": 1.0, "goal_reach": 1.8, "noise_variance": 0.1}
    arrays = {"inducing_observations": rng.integers(0, 256, (m, 4, 24, 32), dtype=np.uint8),
              "inducing_goals": rng.standard_normal((m, 2)).astype(np.float32),
              "alpha": rng.standard_normal((m, outputs)).astype(np.float32),
              "w": -(a @ a.T), "observation_mean": np.full(4, 0.5, np.float32),
              "observation_std": np.full(4, 0.25, np.float32),
              "output_mean": np.zeros(outputs, np.float32),
              "output_std": np.ones(outputs, np.float32)}
    return ModelFile(header, arrays)


def Median(function, repeats: int) -> float:
    rng = np.random.default_rng(1)
    times = []
    for _ in range(repeats):
        x, g = rng.random(4 * 24 * 32), rng.standard_normal(2)
        start = time.perf_counter()
        function(x, g)
        times.append(time.perf_counter() - start)
    return 1000 * statistics.median(times)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=200)
    args = parser.parse_args()
    print("one prediction (kernel row + mean + variance), median ms, one thread")
    print(f"{'m':>5} | {'observation seen':>16} | {'float64':>8} | {'float32':>8}")
    shipped = None
    for m in (128, 256, 512):
        for pool, size in ((2, "4 x 12 x 16"), (1, "4 x 24 x 32")):
            model = MakeModel(m, pool)
            cells = [Median(PredictorCore(model, dtype).Predict, args.repeats)
                     for dtype in (np.float64, np.float32)]
            if (m, pool) == (128, 2):
                shipped = cells[0]
            print(f"{m:>5} | {size:>16} | {cells[0]:8.3f} | {cells[1]:8.3f}")
    cores = [PredictorCore(MakeModel(128, 2, seed=s)) for s in range(5)]
    five = Median(lambda x, g: [c.Predict(x, g) for c in cores], args.repeats)
    print(f"all five policies at the shipped settings (m = 128, 12 x 16, float64): "
          f"{five:.3f} ms (goal <= 5 ms); one: {shipped:.3f} ms (goal <= 1 ms)")

    # The reference: the same kernel row, pair by pair, with the torch kernel.
    model = MakeModel(256, 1)
    kernel = ConvNetGpKernel(ConvNetGpConfig(layers=3, filter_size=3, input_pool=1))
    z = torch.from_numpy((model.arrays["inducing_observations"] / 255.0 - 0.5) / 0.25)
    core = PredictorCore(model, np.float32)

    def per_pair(x, g):
        xt = torch.from_numpy(((x.reshape(1, 4, 24, 32)) - 0.5) / 0.25)
        with torch.no_grad():
            return [kernel(xt, z[j:j + 1]) for j in range(len(z))]

    pairs = Median(per_pair, max(5, args.repeats // 20))
    ours = Median(core.Predict, args.repeats)
    print(f"K(x, Z) at m = 256, 4 x 24 x 32, 3 layers: per-pair torch {pairs:.2f} ms, ours "
          f"(float32, the whole prediction) {ours:.3f} ms: {pairs / ours:.0f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
