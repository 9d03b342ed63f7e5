"""RandomExplorer: fixed speed, random segments of held yaw rate, replayed exactly by seed."""

from __future__ import annotations

import numpy as np

from nauts_drake.control.contract import ControllerSetup
from nauts_drake.control.random_explorer import RandomExplorerController
from nauts_drake.spec.controllers import RandomExplorer


def _Commands(seed: int, steps: int = 200) -> np.ndarray:
    block = RandomExplorerController(RandomExplorer(), ControllerSetup(12, seed=seed))
    context = block.CreateDefaultContext()
    block.GetInputPort("estimated_state").FixValue(context, [0.0, 0.0, 0.0, 0.8, 0.0])
    block.GetInputPort("observation").FixValue(context, np.zeros(12))
    block.GetInputPort("goal").FixValue(context, [20.0, 5.0])
    twists = []
    for k in range(steps):
        context.SetTime(0.1 * k)
        context.SetDiscreteState(block.EvalUniquePeriodicDiscreteUpdate(context))
        twists.append(block.get_output_port(0).Eval(context).copy())
    return np.array(twists)


def test_fixed_speed_random_segments_and_exact_replay():
    twists = _Commands(seed=3)
    np.testing.assert_allclose(twists[:, 0], 0.8)
    changes = np.flatnonzero(np.diff(twists[:, 1]))
    assert 5 <= len(changes) <= 20  # 20 s of 1-3 s segments
    assert np.all(np.diff(changes) >= 9)  # each rate held for at least 1 s
    assert np.ptp(twists[:, 1]) > 0.5 and np.abs(twists[:, 1]).max() <= 1.0
    np.testing.assert_array_equal(twists, _Commands(seed=3))
    assert not np.array_equal(twists, _Commands(seed=4))
