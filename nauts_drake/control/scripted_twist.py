"""ScriptedTwist: a timed, open-loop sequence of twists (for tests and demos).

Segment k holds [v_k, omega_k] for `duration_k` seconds, one after another from t = 0; after the
last segment the command is zero. Ignores every input (they are still declared: the contract).
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import Context, DiagramBuilder

from nauts_drake.control.contract import ControllerBlock, ControllerSetup
from nauts_drake.spec.controllers import ScriptedTwist


class ScriptedTwistController(ControllerBlock):
    def __init__(self, config: ScriptedTwist, observation_size: int):
        super().__init__(config.period, observation_size)
        if any(s.duration < 0 for s in config.segments):
            raise ValueError("ScriptedTwist segment durations must be non-negative")
        self._ends = np.cumsum([s.duration for s in config.segments])
        self._twists = np.array([[s.v, s.omega] for s in config.segments]).reshape(-1, 2)

    def ComputeTwist(self, context: Context, estimated_state: np.ndarray,
                     observation: np.ndarray | None, goal: np.ndarray) -> np.ndarray:
        k = int(np.searchsorted(self._ends, context.get_time(), side="right"))
        return self._twists[k] if k < len(self._twists) else np.zeros(2)


def AddScriptedTwistController(builder: DiagramBuilder, config: ScriptedTwist,
                               setup: ControllerSetup) -> ScriptedTwistController:
    return builder.AddNamedSystem("controller",
                                  ScriptedTwistController(config, setup.observation_size))
