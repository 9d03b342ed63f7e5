"""Training the baselines' models from the collector's datasets (one or more folders, each with
its `split.json`, pooled).

`TrainTral`: the training episodes of every demonstrator (the datasets' splits) fit TRAL's
speed and steering-gain maps (`nauts_drake.baselines.tral.training.FitTral`); the held-out
episodes score
them (RMSE of v and of omega = k * heading error, against the demonstrators' commands, beside
the constant mean behaviour on the same samples, per terrain too). The model file's header keeps
the command, the data summary and the scores.

`TrainEvents`: BADGR's or LaND's event predictor on the training episodes of every policy the
datasets hold (demonstrations and random exploration alike; `policies` narrows it).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from nauts_drake.baselines.tral.model import PredictBehaviour, WriteTralModel
from nauts_drake.baselines.tral.training import FitTral
from nauts_drake.data.dataset import LoadPolicySamples
from nauts_drake.io import UserInputError
from nauts_drake.spec.registry import EntryFromTag

BASELINES = ("tral", "badgr", "land")


def DatasetPolicies(data: Path) -> list[str]:
    """The policy tags with shards in a dataset folder (its subfolders holding .npz files)."""
    if not Path(data).is_dir():
        raise UserInputError(f"--data {data}: no such dataset folder")
    return sorted(p.name for p in Path(data).iterdir() if p.is_dir() and any(p.glob("*.npz")))


def _Pooled(datasets: list[Path], part: str,
            keys: tuple[str, ...] = ("observation", "command", "goal", "terrain"),
            policies: list[str] | None = None, derived=None) -> dict[str, np.ndarray]:
    """One part ("train"/"validation") of every chosen policy of every dataset, concatenated.
    `policies`: tags or CLI names; None takes every policy each dataset holds. A named policy
    that no dataset holds is an error. `derived`: see `LoadPolicySamples`."""
    wanted = None if policies is None else {EntryFromTag("controller", p).tag for p in policies}
    loaded, sources, found = [], [], set()
    for index, data in enumerate(datasets):
        for tag in DatasetPolicies(data):
            if wanted is None or tag in wanted:
                loaded.append(LoadPolicySamples(Path(data), tag, part, derived))
                sources.append(f"{index}:{tag}")
                found.add(tag)
    missing = (wanted or set()) - found
    if missing or not loaded:
        raise UserInputError(f"--data {' '.join(map(str, datasets))}: no shards of "
                             f"{', '.join(sorted(missing)) or 'any policy'}")
    pooled = {k: np.concatenate([d[k] for d in loaded]) for k in keys}
    if "episode" in keys:  # episodes are numbered per policy and dataset: keep them apart
        pooled["terrain"] = np.concatenate([np.char.add(f"{source}/", d["terrain"].astype(str))
                                            for source, d in zip(sources, loaded, strict=True)])
    return pooled


def _Chosen(datasets: list[Path], policies: list[str] | None) -> list[str]:
    """The policy tags the datasets hold, of `policies` (None: all)."""
    wanted = None if policies is None else {EntryFromTag("controller", p).tag for p in policies}
    return sorted({tag for d in datasets for tag in DatasetPolicies(d)
                   if wanted is None or tag in wanted})


def _DataSummary(datasets: list[Path], train: int, held: int, **extra) -> dict:
    return {"dir": [str(d) for d in datasets], "train_samples": train,
            "validation_samples": held, **extra}


def TrainTral(datasets: list[Path], out: Path, penalty: float = 0.01, command: str = "",
              policies: list[str] | None = None) -> dict:
    """TRAL learns from demonstrations: by default every demonstrator the datasets hold."""
    from nauts_drake.jobs.collect import DEMONSTRATORS

    wanted = list(DEMONSTRATORS) if policies is None else policies
    policies = _Chosen(datasets, wanted) or wanted  # none held: _Pooled names them
    train = _Pooled(datasets, "train", policies=policies)
    held = _Pooled(datasets, "validation", policies=policies)
    start = time.perf_counter()
    arrays = FitTral(train["observation"], train["command"], train["goal"], penalty)
    seconds = time.perf_counter() - start
    speed, gain = PredictBehaviour(arrays, held["observation"] / 255.0)
    bearing = np.arctan2(held["goal"][:, 1], held["goal"][:, 0])
    v, omega = held["command"][:, 0], held["command"][:, 1]

    def rmse(a, b):
        return float(np.sqrt(np.mean((a - b) ** 2)))

    scores = {"samples": len(v), "rmse_v": rmse(speed, v),
              "rmse_v_mean_behaviour": rmse(np.full_like(v, train["command"][:, 0].mean()), v),
              "rmse_omega": rmse(gain * bearing, omega),
              "rmse_omega_fixed_gain": rmse(float(arrays["b_gain"]) * bearing, omega),
              "per_terrain": {}}
    for terrain in np.unique(held["terrain"]):
        rows = held["terrain"] == terrain
        scores["per_terrain"][str(terrain)] = {
            "mean_v": float(v[rows].mean()), "predicted_v": float(speed[rows].mean()),
            "rmse_v": rmse(speed[rows], v[rows])}
    groups = arrays["groups"]
    kept = [int(g) for g in np.unique(groups)
            if np.linalg.norm(arrays["w_speed"][groups == g]) > 0
            or np.linalg.norm(arrays["w_gain"][groups == g]) > 0]
    header = {"command": command, "penalty": penalty, "training_seconds": seconds,
              "data": _DataSummary(datasets, len(train["command"]), len(v),
                                   terrains=sorted(map(str, np.unique(train["terrain"]))),
                                   policies=_Chosen(datasets, policies)),
              "channel_groups_kept": kept, "held_out": scores}
    size = WriteTralModel(out, arrays, header)
    return {"bytes": size, "seconds": round(seconds, 1), **scores}


EVENT_KEYS = ("observation", "actions", "states", "collision", "stuck", "flipped", "bumpiness",
              "time", "episode", "terrain")
COLLISION_LABELS = ("footprint", "front")
"""The collision event: `footprint`, the collector's label (any contact of the footprint);
`front`, only contacts at the front (`FootprintTouches(front_only=True)`, recomputed from each
shard's spec): what the camera sees coming."""
DEFAULT_COLLISION_LABEL = {"badgr": "front", "land": "footprint"}
"""BADGR's collision head learns from the image what is ahead; LaND's disengagement is whatever
would have needed a human, a trunk brushed by the flank included."""


def TrainEvents(kind: str, datasets: list[Path], out: Path, epochs: int = 8, command: str = "",
                progress: bool = True, policies: list[str] | None = None,
                collision_label: str | None = None) -> dict:
    """BADGR's or LaND's event predictor (`nauts_drake.baselines.events`) on the training episodes
    of every chosen policy (default: all) of the datasets (demonstrations, exploration); scored
    on the held-out ones (AUC and accuracy of the event, RMSE of the final position and, BADGR,
    of the bumpiness). `collision_label`: one of COLLISION_LABELS (default per kind:
    DEFAULT_COLLISION_LABEL)."""
    from nauts_drake.baselines.events.model import WriteEventModel
    from nauts_drake.baselines.events.training import EventTargets, HeldOutScores, TrainEventNet
    from nauts_drake.data.labels import EpisodeCollisions
    from nauts_drake.jobs.progress import ProgressBar

    label = collision_label or DEFAULT_COLLISION_LABEL[kind]
    if label not in COLLISION_LABELS:
        raise UserInputError(f"--collision-label {label}: one of {', '.join(COLLISION_LABELS)}")
    derived = None if label == "footprint" else (
        lambda shard: {"collision": EpisodeCollisions(shard, front_only=True)})
    horizon = 8
    train = EventTargets(_Pooled(datasets, "train", EVENT_KEYS, policies, derived), kind,
                         horizon)
    held = EventTargets(_Pooled(datasets, "validation", EVENT_KEYS, policies, derived), kind,
                        horizon)
    bar = ProgressBar(epochs, "epoch", progress, label=kind)
    start = time.perf_counter()
    net, stats = TrainEventNet(kind, train, epochs=epochs,
                               progress=lambda e, loss: bar.SetTo(e, f"loss {loss:.3f}"))
    seconds = time.perf_counter() - start
    bar.Close()
    scores = HeldOutScores(net, held, stats)
    header = {"command": command, "horizon": horizon, "epochs": epochs, "stats": stats,
              "collision_label": label,
              "training_seconds": seconds,
              "data": _DataSummary(datasets, len(train["commands"]), len(held["commands"]),
                                   policies=_Chosen(datasets, policies),
                                   positive_rate=float(train["events"][:, -1, 0].mean())),
              "held_out": scores}
    size = WriteEventModel(out, net, header)
    return {"bytes": size, "seconds": round(seconds, 1), **scores}
