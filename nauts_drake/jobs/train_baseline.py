"""Training the baselines' models from the same demonstration dataset as the NAUTS predictors.

`TrainTral`: the training episodes of every demonstrator (the dataset's `split.json`) fit TRAL's
speed and steering-gain maps (`nauts_drake.control.tral.FitTral`); the held-out episodes score
them (RMSE of v and of omega = k * heading error, against the demonstrators' commands, beside
the constant mean behaviour on the same samples, per terrain too). The model file's header keeps
the command, the data summary and the scores.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from nauts_drake.blocks import EntryFromTag
from nauts_drake.control.tral import FitTral, PredictBehaviour, WriteTralModel
from nauts_drake.data.dataset import LoadPolicySamples

BASELINES = ("tral", "badgr", "land")


def _Pooled(data: Path, part: str,
            keys: tuple[str, ...] = ("observation", "command", "goal", "terrain")
            ) -> dict[str, np.ndarray]:
    from nauts_drake.jobs.collect import DEMONSTRATORS

    policies = [EntryFromTag("controller", name).tag for name in DEMONSTRATORS]
    loaded = [LoadPolicySamples(data, tag, part) for tag in policies]
    pooled = {k: np.concatenate([d[k] for d in loaded]) for k in keys}
    if "episode" in keys:  # episodes are numbered per policy: keep them apart
        pooled["terrain"] = np.concatenate([np.char.add(f"{tag}/", d["terrain"].astype(str))
                                            for tag, d in zip(policies, loaded, strict=True)])
    return pooled


def TrainTral(data: Path, out: Path, penalty: float = 0.01, command: str = "") -> dict:
    train, held = _Pooled(data, "train"), _Pooled(data, "validation")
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
              "data": {"dir": str(data), "train_samples": len(train["command"]),
                       "validation_samples": len(v),
                       "terrains": sorted(map(str, np.unique(train["terrain"])))},
              "channel_groups_kept": kept, "held_out": scores}
    size = WriteTralModel(out, arrays, header)
    return {"bytes": size, "seconds": round(seconds, 1), **scores}


EVENT_KEYS = ("observation", "actions", "states", "collision", "stuck", "flipped", "bumpiness",
              "time", "episode", "terrain")


def TrainEvents(kind: str, data: Path, out: Path, epochs: int = 8, command: str = "",
                progress: bool = True) -> dict:
    """BADGR's or LaND's event predictor (`nauts_drake.control.badgr`) on every demonstrator's
    training episodes; scored on the held-out ones (AUC and accuracy of the event, RMSE of the
    final position and, BADGR, of the bumpiness)."""
    from nauts_drake.control.badgr import (
        EventTargets,
        HeldOutScores,
        TrainEventNet,
        WriteEventModel,
    )
    from nauts_drake.jobs.progress import ProgressBar

    horizon = 8
    train = EventTargets(_Pooled(data, "train", EVENT_KEYS), kind, horizon)
    held = EventTargets(_Pooled(data, "validation", EVENT_KEYS), kind, horizon)
    bar = ProgressBar(epochs, "epoch", progress, label=kind)
    start = time.perf_counter()
    net, stats = TrainEventNet(kind, train, epochs=epochs,
                               progress=lambda e, loss: bar.SetTo(e, f"loss {loss:.3f}"))
    seconds = time.perf_counter() - start
    bar.Close()
    scores = HeldOutScores(net, held, stats)
    header = {"command": command, "horizon": horizon, "epochs": epochs, "stats": stats,
              "training_seconds": seconds,
              "data": {"dir": str(data), "train_samples": len(train["commands"]),
                       "validation_samples": len(held["commands"])},
              "held_out": scores}
    size = WriteEventModel(out, net, header)
    return {"bytes": size, "seconds": round(seconds, 1), **scores}
