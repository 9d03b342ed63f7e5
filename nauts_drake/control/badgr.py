"""BADGR and LaND (Kahn et al. 2021): learned, action-conditioned event predictors with a
sampling planner at a fixed speed.

**The predictor** (`EventNet`, torch): a small CNN encodes the observation (two 3 x 3 conv +
ReLU + 2 x 2 max-pool layers, 16 and 32 channels, a 64-unit projection) into the initial state
of a GRU (64 units) that reads a candidate sequence of H commands [v, omega]; per step, heads
give
- BADGR: the probability of a collision by that step (logit), the bumpiness at that step (the
  std of the IMU's vertical specific force, standardized), and the position [dx, dy] (robot
  frame at the start, m);
- LaND: the probability of a disengagement by that step (an event that would have needed a
  human: a collision, getting stuck or flipping), and the position (for the goal term).

**Self-supervised labels** (`EventTargets`) come from the collector's episodes: for a sample at
t, the commands are the next H its driver issued (the shipped models: `RandomExplorer`, as
BADGR collects its data), the position the displacement it then
made (`states`), and an event "by step k" is one flagged in the samples t+1 .. t+k of the same
episode (the shards' `collision`, `stuck`, `flipped`, `bumpiness`). BADGR's shipped model
counts only the footprint's front contacts as collisions (`train-baseline --collision-label
front`, recomputed from each shard's spec: `nauts_drake.jobs.collect.EpisodeCollisions`).

**The planner** (`LearnedPlannerController`): every `period`, K command sequences around the
nominal one with the speed fixed (v = `speed`, BADGR's and LaND's fixed-speed setting) and
omega sampled, from MPPI's sampler (`MppiCore.SampleCommands` / `UpdateNominal`); each costed by
the predictor: event_weight x sum_k P(event by k) (the probability with the positive class
weight of training taken back out of the logit, so that it is calibrated), + bump_weight x
sum_k predicted bumpiness (BADGR), + goal_weight x the angle between the final position and
the goal direction (/ pi); the nominal updated by the path-integral rule, its first command
executed. The final position is by default the unicycle rollout's (`goal_from: kinematics`):
the learned position head came out nearly blind to the steering on the demonstration data
(final dy +0.09 to -0.14 m for omega from -0.8 to +0.8 rad/s: the wrong sign;
docs/baselines.md), and with it (`goal_from: model`, BADGR's own choice) the planner did not
steer toward the goal.

Model files (`WriteEventModel` / `ReadEventModel`): .npz with a JSON header (kind, architecture,
horizon, training command and held-out scores) and every parameter tensor as an array; no
pickle; a missing, truncated, foreign or wrong-kind file names itself and the problem.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import torch
from pydrake.systems.framework import Context, DiagramBuilder, DiscreteValues

from nauts_drake.control.contract import ControllerBlock, ControllerSetup
from nauts_drake.control.mppi import MppiCore
from nauts_drake.io import (
    NpzBytes,
    ReadModelNpz,
    ResolveModelPath,
    UserInputError,
    atomic_write_bytes,
)
from nauts_drake.spec.baselines import Badgr, Land, LearnedPlanner, Mppi

FORMAT, VERSION = "nauts-drake-event-model", 1
KINDS = {"badgr": ("collision", "bumpiness"), "land": ("disengagement",)}


class EventNet(torch.nn.Module):
    def __init__(self, kind: str, channels: int = 4, height: int = 24, width: int = 32,
                 hidden: int = 64):
        super().__init__()
        self.kind = kind
        self.encoder = torch.nn.Sequential(
            torch.nn.Conv2d(channels, 16, 3, padding=1), torch.nn.ReLU(), torch.nn.MaxPool2d(2),
            torch.nn.Conv2d(16, 32, 3, padding=1), torch.nn.ReLU(), torch.nn.MaxPool2d(2),
            torch.nn.Flatten(), torch.nn.Linear(32 * (height // 4) * (width // 4), hidden),
            torch.nn.Tanh())
        self.gru = torch.nn.GRU(2, hidden, batch_first=True)
        outputs = {"badgr": 4, "land": 3}[kind]  # events (+ bumpiness), then dx, dy
        self.head = torch.nn.Linear(hidden, outputs)

    def Encode(self, observations: torch.Tensor) -> torch.Tensor:
        return self.encoder(observations)

    def Roll(self, code: torch.Tensor, commands: torch.Tensor) -> torch.Tensor:
        """Per-step outputs (K, H, outputs) for codes (1 or K, hidden), commands (K, H, 2)."""
        h0 = code.expand(len(commands), -1).unsqueeze(0).contiguous()
        out, _ = self.gru(commands, h0)
        return self.head(out)

    def forward(self, observations: torch.Tensor, commands: torch.Tensor) -> torch.Tensor:
        return self.Roll(self.Encode(observations), commands)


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


def Predict(net: EventNet, data: dict[str, np.ndarray]) -> np.ndarray:
    with torch.no_grad():
        outs = [net(torch.from_numpy(data["observation"][i:i + 512].astype(np.float32) / 255.0),
                    torch.from_numpy(data["commands"][i:i + 512]))
                for i in range(0, len(data["commands"]), 512)]
    return torch.cat(outs).numpy()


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


def WriteEventModel(path: str | Path, net: EventNet, header: dict) -> int:
    arrays = {f"param/{k}": v.detach().numpy() for k, v in net.state_dict().items()}
    data = NpzBytes({"header": np.array(json.dumps({**header, "kind": net.kind,
                                                    "format": FORMAT, "version": VERSION})),
                     **arrays})
    atomic_write_bytes(path, data)
    return len(data)


def ReadEventModel(path: str | Path, kind: str) -> tuple[dict, EventNet]:
    name = str(path)
    header, stored = ReadModelNpz(path, FORMAT, VERSION)
    params = {k[len("param/"):]: torch.from_numpy(v)
              for k, v in stored.items() if k.startswith("param/")}
    if header.get("kind") != kind:
        raise UserInputError(f"{name}: a {header.get('kind')} model, not a {kind} one")
    net = EventNet(kind)
    try:
        net.load_state_dict(params)
    except RuntimeError as e:
        raise UserInputError(f"{name}: parameters do not fit the {kind} network ({e})") from e
    net.eval()
    return header, net


class LearnedPlannerController(ControllerBlock):
    """BADGR's or LaND's planner behind the port contract (see the module docstring)."""

    def __init__(self, config: LearnedPlanner, setup: ControllerSetup, net: EventNet,
                 stats: dict):
        super().__init__(config.period, setup.observation_size)
        self._config, self._net, self._stats = config, net, stats
        layout = setup.observation
        self._shape = (layout.channels, layout.height, layout.width) if layout else None
        self._seed = setup.seed
        self.sampler = MppiCore(Mppi(samples=config.samples, horizon_steps=config.horizon,
                                     step=config.step, temperature=config.temperature,
                                     noise=[0.0, config.steering_noise],
                                     min_speed=config.speed, max_speed=config.speed,
                                     max_yaw_rate=config.max_yaw_rate))
        self._nominal = self.DeclareDiscreteState(
            np.tile([config.speed, 0.0], config.horizon))
        self._count = self.DeclareDiscreteState([0.0])

    def Costs(self, observation: np.ndarray | None, commands: np.ndarray, goal_bearing: float
              ) -> np.ndarray:
        c = self._config
        with torch.no_grad():
            if observation is None or not np.all(np.isfinite(observation)):
                observation = np.zeros(int(np.prod(self._shape)))
            o = torch.from_numpy(np.asarray(observation, np.float32).reshape((1,) + self._shape))
            out = self._net.Roll(self._net.Encode(o), torch.from_numpy(
                commands.astype(np.float32))).numpy()
        # Training weighted the rare positives by w (pos_weight): that shifts the logit by
        # log w; undo it so that the costs see calibrated probabilities.
        event = 1 / (1 + np.exp(-(out[..., 0] - math.log(self._stats["positive_weight"]))))
        cost = c.event_weight * event.sum(axis=1)
        if self._net.kind == "badgr":
            cost += c.bump_weight * np.maximum(out[..., 1], 0.0).sum(axis=1)
        final = out[:, -1, -2:] if c.goal_from == "model" else \
            self.sampler.Rollout(commands, np.zeros(3))[:, -1]
        angle = np.abs(np.angle(np.exp(1j * (np.arctan2(final[:, 1], final[:, 0])
                                              - goal_bearing))))
        return cost + c.goal_weight * angle / math.pi

    def ComputeTwistAndState(self, context: Context, discrete_state: DiscreteValues,
                             estimated_state: np.ndarray, observation: np.ndarray | None,
                             goal: np.ndarray) -> np.ndarray:
        c = self._config
        x, y, yaw = estimated_state[:3]
        bearing = math.atan2(goal[1] - y, goal[0] - x) - yaw
        nominal = context.get_discrete_state(self._nominal).value().reshape(-1, 2)
        count = int(context.get_discrete_state(self._count).value()[0])
        rng = np.random.default_rng([self._seed, count])
        commands, eps = self.sampler.SampleCommands(nominal, rng)
        updated = self.sampler.UpdateNominal(nominal, eps, self.Costs(observation, commands,
                                                                      bearing))
        discrete_state.set_value(self._nominal, np.vstack([updated[1:], updated[-1:]]).ravel())
        discrete_state.set_value(self._count, [count + 1])
        if math.hypot(goal[0] - x, goal[1] - y) < c.stop_radius:
            return np.zeros(2)
        return updated[0].copy()


def AddBadgrController(builder: DiagramBuilder, config: Badgr, setup: ControllerSetup
                       ) -> LearnedPlannerController:
    header, net = ReadEventModel(ResolveModelPath(config.model), "badgr")
    return builder.AddNamedSystem("badgr", LearnedPlannerController(config, setup, net,
                                                                    header["stats"]))


def AddLandController(builder: DiagramBuilder, config: Land, setup: ControllerSetup
                      ) -> LearnedPlannerController:
    header, net = ReadEventModel(ResolveModelPath(config.model), "land")
    return builder.AddNamedSystem("land", LearnedPlannerController(config, setup, net,
                                                                   header["stats"]))
