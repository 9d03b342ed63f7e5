"""Policy-model files: versioned, self-describing .npz archives (no pickle).

Contents: `header` (JSON: format `nauts-drake-policy-model`, version, policy, horizon, dt,
kernel config and hyperparameters, goal length scale, goal reach (the relative-goal length the
policy covers over the horizon), noise variance, the training command,
optimizer and data summary, held-out metrics) and the arrays

- `inducing_observations` (m, C, H, W) uint8 and `inducing_goals` (m, 2): the inducing inputs;
- `alpha` (m, 5 T) and `w` (m, m): the SGPR solve vectors (`nauts_drake.prediction.sparse_gp`);
- `observation_mean`, `observation_std` (C,): the observation standardizer;
- `output_mean`, `output_std` (5 T,): the output standardizer;
- optional `output_noise` (5 T,): the noise variance of each standardized output (absent: the
  shared `noise_variance` for all), see `nauts_drake.prediction.evaluate.OutputNoise`.

`ReadModelFile` names the file and what is wrong when it is missing, truncated, foreign, of
another version, or inconsistent (array shapes that do not fit the header).
"""

from __future__ import annotations

import dataclasses as dc
import json
from pathlib import Path

import numpy as np

from nauts_drake.io import AtomicWriteBytes, NpzBytes, ReadModelNpz, UserInputError

FORMAT = "nauts-drake-policy-model"
VERSION = 1
ARRAYS = ("inducing_observations", "inducing_goals", "alpha", "w", "observation_mean",
          "observation_std", "output_mean", "output_std")
OPTIONAL_ARRAYS = ("output_noise",)


class ModelFileError(UserInputError):
    """A model file that cannot be used (the message names the file and why)."""


@dc.dataclass
class ModelFile:
    header: dict
    arrays: dict[str, np.ndarray]

    @property
    def horizon(self) -> int:
        return int(self.header["horizon"])


def WriteModelFile(path: str | Path, model: ModelFile) -> int:
    _Check(model, str(path))
    header = {**model.header, "format": FORMAT, "version": VERSION}
    data = NpzBytes({"header": np.array(json.dumps(header)), **model.arrays})
    AtomicWriteBytes(path, data)
    return len(data)


def ReadModelFile(path: str | Path) -> ModelFile:
    name = str(path)
    header, stored = ReadModelNpz(path, FORMAT, VERSION, ARRAYS, ModelFileError)
    arrays = {key: stored[key] for key in ARRAYS + OPTIONAL_ARRAYS if key in stored}
    model = ModelFile(header, arrays)
    _Check(model, name)
    return model


def _Check(model: ModelFile, name: str) -> None:
    for key in ("policy", "horizon", "dt", "kernel", "params", "goal_length", "goal_reach",
                "noise_variance"):
        if key not in model.header:
            raise ModelFileError(f"{name}: header field '{key}' missing")
    a = model.arrays
    m, outputs = len(a["inducing_goals"]), 5 * model.horizon
    expected = {"inducing_observations": (m,) + a["inducing_observations"].shape[1:],
                "inducing_goals": (m, 2), "alpha": (m, outputs), "w": (m, m),
                "observation_mean": (a["inducing_observations"].shape[1],),
                "observation_std": (a["inducing_observations"].shape[1],),
                "output_mean": (outputs,), "output_std": (outputs,), "output_noise": (outputs,)}
    for key, shape in expected.items():
        if key not in a:
            continue
        if a[key].shape != shape:
            raise ModelFileError(f"{name}: array '{key}' has shape {a[key].shape}, expected "
                                 f"{shape} (m = {m} inducing inputs, T = {model.horizon})")
        if not np.all(np.isfinite(a[key])):
            raise ModelFileError(f"{name}: array '{key}' holds non-finite values")
