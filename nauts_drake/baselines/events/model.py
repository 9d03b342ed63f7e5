"""The event predictor BADGR and LaND share (Kahn et al. 2021), and its model files.

**The predictor** (`EventNet`, torch): a small CNN encodes the observation (two 3 x 3 conv +
ReLU + 2 x 2 max-pool layers, 16 and 32 channels, a 64-unit projection) into the initial state
of a GRU (64 units) that reads a candidate sequence of H commands [v, omega]; per step, heads
give
- BADGR: the probability of a collision by that step (logit), the bumpiness at that step (the
  std of the IMU's vertical specific force, standardized), and the position [dx, dy] (robot
  frame at the start, m);
- LaND: the probability of a disengagement by that step (an event that would have needed a
  human: a collision, getting stuck or flipping), and the position (for the goal term).

Model files (`WriteEventModel` / `ReadEventModel`): .npz with a JSON header (kind, architecture,
horizon, training command and held-out scores) and every parameter tensor as an array; no
pickle; a missing, truncated, foreign or wrong-kind file names itself and the problem.

"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch

from nauts_drake.io import (
    AtomicWriteBytes,
    NpzBytes,
    ReadModelNpz,
    UserInputError,
)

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

def Predict(net: EventNet, data: dict[str, np.ndarray]) -> np.ndarray:
    with torch.no_grad():
        outs = [net(torch.from_numpy(data["observation"][i:i + 512].astype(np.float32) / 255.0),
                    torch.from_numpy(data["commands"][i:i + 512]))
                for i in range(0, len(data["commands"]), 512)]
    return torch.cat(outs).numpy()

def WriteEventModel(path: str | Path, net: EventNet, header: dict) -> int:
    arrays = {f"param/{k}": v.detach().numpy() for k, v in net.state_dict().items()}
    data = NpzBytes({"header": np.array(json.dumps({**header, "kind": net.kind,
                                                    "format": FORMAT, "version": VERSION})),
                     **arrays})
    AtomicWriteBytes(path, data)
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
