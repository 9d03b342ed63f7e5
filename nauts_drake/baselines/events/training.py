"""Training the event predictor (BADGR, LaND) on the collector's episodes; held-out scores.

**Self-supervised labels** (`EventTargets`) come from the collector's episodes: for a sample at
t, the commands are the next H its driver issued (the shipped models: `RandomExplorer`, as
BADGR collects its data), the position the displacement it then
made (`states`), and an event "by step k" is one flagged in the samples t+1 .. t+k of the same
episode (the shards' `collision`, `stuck`, `flipped`, `bumpiness`). BADGR's shipped model
counts only the footprint's front contacts as collisions (`train-baseline --collision-label
front`, recomputed from each shard's spec: `nauts_drake.data.labels.EpisodeCollisions`).
"""

from __future__ import annotations

import numpy as np
import torch

from nauts_drake.baselines.events.model import KINDS, EventNet, Predict


def EventTargets(samples: dict[str, np.ndarray], kind: str, horizon: int
                 ) -> dict[str, np.ndarray]:
    """Training rows of one dataset part: observation, commands (N, H, 2), events (N, H, E)
    (1 if the event happened by step k), bumpiness (N, H), position (N, H, 2). Samples whose
    next H are not all in their episode are left out."""
    keys = np.char.add(samples["terrain"].astype(str), samples["episode"].astype(str))
    order = np.lexsort((samples["time"], keys))
    rows = []
    for start in range(len(order) - horizon):
        window = order[start:start + horizon + 1]
        if keys[window[0]] == keys[window[-1]]:
            rows.append(window)
    rows = np.asarray(rows)
    now, future = rows[:, 0], rows[:, 1:]
    if kind == "badgr":
        flags = samples["collision"][future][..., None]
    else:
        flags = (samples["collision"] | samples["stuck"] | samples["flipped"])[future][..., None]
    return {"observation": samples["observation"][now],
            "commands": samples["actions"][now, :horizon].astype(np.float32),
            "events": np.maximum.accumulate(flags, axis=1).astype(np.float32),
            "bumpiness": samples["bumpiness"][future].astype(np.float32),
            "position": samples["states"][now, :horizon, :2].astype(np.float32)}

def _Loss(net: EventNet, out: torch.Tensor, batch: dict[str, torch.Tensor],
          positive_weight: torch.Tensor, bump_scale: tuple[float, float]) -> torch.Tensor:
    events = len(KINDS[net.kind][:1])
    loss = torch.nn.functional.binary_cross_entropy_with_logits(
        out[..., :events], batch["events"], pos_weight=positive_weight)
    if net.kind == "badgr":
        bump = (batch["bumpiness"] - bump_scale[0]) / bump_scale[1]
        loss = loss + torch.nn.functional.mse_loss(out[..., 1], bump)
    loss = loss + torch.nn.functional.mse_loss(out[..., -2:], batch["position"])
    return loss

def TrainEventNet(kind: str, train: dict[str, np.ndarray], epochs: int = 8, batch: int = 256,
                  seed: int = 0, progress=None) -> tuple[EventNet, dict]:
    torch.manual_seed(seed)
    net = EventNet(kind)
    o = torch.from_numpy(train["observation"].astype(np.float32) / 255.0)
    tensors = {k: torch.from_numpy(train[k]) for k in ("commands", "events", "bumpiness",
                                                       "position")}
    rate = float(train["events"].mean())
    positive_weight = torch.tensor([min((1 - rate) / max(rate, 1e-4), 50.0)])
    bump = (float(train["bumpiness"].mean()), float(train["bumpiness"].std() or 1.0))
    optimizer = torch.optim.Adam(net.parameters(), lr=1e-3)
    rng = np.random.default_rng(seed)
    for epoch in range(epochs):
        order = torch.from_numpy(rng.permutation(len(o)))
        total = 0.0
        for i in range(0, len(o), batch):
            rows = order[i:i + batch]
            optimizer.zero_grad()
            loss = _Loss(net, net(o[rows], tensors["commands"][rows]),
                         {k: v[rows] for k, v in tensors.items()}, positive_weight, bump)
            loss.backward()
            optimizer.step()
            total += float(loss.detach()) * len(rows)
        if progress is not None:
            progress(epoch + 1, total / len(o))
    return net, {"event_rate": rate, "positive_weight": float(positive_weight),
                 "bumpiness_mean": bump[0], "bumpiness_std": bump[1]}

def Auc(scores: np.ndarray, labels: np.ndarray) -> float | None:
    """Area under the ROC curve (rank statistic); None without both classes."""
    labels = labels.astype(bool)
    if labels.all() or not labels.any():
        return None
    ranks = np.empty(len(scores))
    ranks[np.argsort(scores)] = np.arange(1, len(scores) + 1)
    positives = labels.sum()
    return float((ranks[labels].sum() - positives * (positives + 1) / 2)
                 / (positives * (~labels).sum()))

def HeldOutScores(net: EventNet, held: dict[str, np.ndarray], stats: dict) -> dict:
    out = Predict(net, held)
    probability = 1 / (1 + np.exp(-out[..., 0]))
    labels = held["events"][..., 0] > 0.5
    scores = {"samples": len(labels), "event_rate": float(labels.mean()),
              "auc": Auc(probability.ravel(), labels.ravel()),
              "auc_at_horizon": Auc(probability[:, -1], labels[:, -1]),
              "accuracy": float(((probability > 0.5) == labels).mean()),
              "accuracy_all_negative": float((~labels).mean()),
              "rmse_position_T": float(np.sqrt(np.mean(
                  np.sum((out[:, -1, -2:] - held["position"][:, -1]) ** 2, axis=1))))}
    if net.kind == "badgr":
        bump = out[..., 1] * stats["bumpiness_std"] + stats["bumpiness_mean"]
        scores["rmse_bumpiness"] = float(np.sqrt(np.mean((bump - held["bumpiness"]) ** 2)))
        scores["rmse_bumpiness_mean"] = float(np.std(held["bumpiness"]))
        scores["bumpiness_correlation"] = float(np.corrcoef(bump.ravel(),
                                                            held["bumpiness"].ravel())[0, 1])
    return scores
