"""Our MPPI (numpy) against pytorch-mppi on the same dynamics, cost, samples and horizon, one core.

    (pytorch-mppi, the anchor, comes with the dev extra: pip install -e ".[dev]")
    python benchmarks/mppi.py [--iterations 40] [--seeds 5]

Problem: the Husky at the origin facing +x, the goal 5 m ahead, a 1.5 m wall of occupied cells
1.2 m ahead; K = 1000 samples, H = 25 steps of 0.1 s (the shipped `!Mppi` settings), the
unicycle model of `MppiCore.Rollout`, the Euclidean goal cost (pytorch-mppi's costs are per
state, so the cost-to-go table is left out of both), noise std [0.3, 0.8], temperature 0.3,
commands clipped to [-0.2, 1] m/s and +-1.5 rad/s. Both optimize the nominal sequence from zero
for `iterations` iterations at the fixed start (no shift). Reported, median over seeds:
throughput (sample-steps per second) and the task cost (`MppiCore.Cost`) of the final nominal
sequence, the same function for both. pytorch-mppi also adds its path-integral control-cost
term (lambda u^T Sigma^-1 eps) to what it minimizes; ours does not. Also: the control-step
latency of the `!Mppi` block (map update, one iteration, the shift) on a camera frame.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import torch  # noqa: E402

from nauts_drake.baselines.mppi.sampler import MppiCore
from nauts_drake.spec.baselines import Mppi

torch.set_num_threads(1)


def Problem(config: Mppi):
    core = MppiCore(config)
    grid = np.zeros((core.cells, core.cells))
    origin = np.zeros(2)
    wall = np.array([[1.2, y] for y in np.arange(-0.75, 0.76, 0.25)])
    cells = core.Cells(wall, origin)
    grid[cells[:, 1], cells[:, 0]] = 1.0
    return core, grid, origin, np.array([5.0, 0.0]), np.zeros(3)


def Ours(config: Mppi, iterations: int, seed: int) -> tuple[float, float]:
    core, grid, origin, goal, pose = Problem(config)
    rng = np.random.default_rng(seed)
    nominal = np.zeros((config.horizon_steps, 2))
    start = time.perf_counter()
    for _ in range(iterations):
        nominal, _ = core.Iterate(nominal, pose, goal, grid, origin, rng)
    seconds = time.perf_counter() - start
    cost = core.Cost(nominal[None], core.Rollout(nominal[None], pose), goal, grid, origin)[0]
    return config.samples * config.horizon_steps * iterations / seconds, float(cost)


def Theirs(config: Mppi, iterations: int, seed: int) -> tuple[float, float]:
    from pytorch_mppi import MPPI

    core, grid, origin, goal, pose = Problem(config)
    c, dt = config, config.step
    grid_t = torch.from_numpy(grid)
    goal_t = torch.from_numpy(goal)
    n = core.cells

    def dynamics(state, action):
        v, omega = action[:, 0], action[:, 1]
        heading = state[:, 2] + omega * dt / 2
        return torch.stack([state[:, 0] + v * torch.cos(heading) * dt,
                            state[:, 1] + v * torch.sin(heading) * dt,
                            state[:, 2] + omega * dt], dim=1)

    def occupied(xy):
        cells = torch.floor(xy / c.grid_resolution + n / 2).long()
        inside = ((cells >= 0) & (cells < n)).all(dim=-1)
        cells = cells.clamp(0, n - 1)
        return grid_t[cells[..., 1], cells[..., 0]] * inside

    def running_cost(state, action):
        distance = torch.linalg.norm(state[:, :2] - goal_t, dim=1)
        return (c.goal_weight * distance / c.horizon_steps
                + c.obstacle_weight * occupied(state[:, :2])
                + c.control_weight * (action**2).sum(dim=1) * dt
                + c.reverse_weight * torch.clamp(-action[:, 0], min=0.0) * dt)

    def terminal_cost(states, actions):
        return c.terminal_weight * torch.linalg.norm(states[..., -1, :2] - goal_t, dim=-1)

    torch.manual_seed(seed)
    mppi = MPPI(dynamics, running_cost, 3, torch.diag(torch.tensor(c.noise) ** 2).double(),
                num_samples=c.samples, horizon=c.horizon_steps, lambda_=c.temperature,
                u_min=torch.tensor([c.min_speed, -c.max_yaw_rate]).double(),
                u_max=torch.tensor([c.max_speed, c.max_yaw_rate]).double(),
                terminal_state_cost=terminal_cost, device="cpu")
    state = torch.from_numpy(pose)
    start = time.perf_counter()
    for _ in range(iterations):
        mppi.command(state, shift_nominal_trajectory=False)
    seconds = time.perf_counter() - start
    nominal = mppi.U.detach().numpy()
    cost = core.Cost(nominal[None], core.Rollout(nominal[None], pose), goal, grid, origin)[0]
    return c.samples * c.horizon_steps * iterations / seconds, float(cost)


def BlockLatency(repeats: int) -> float:
    from nauts_drake.baselines.mppi.controller import MppiController
    from nauts_drake.control.contract import ControllerSetup
    from nauts_drake.spec.sensors import CameraConfig, ObservationConfig

    layout = ObservationConfig()
    block = MppiController(Mppi(), ControllerSetup(layout.size, camera=CameraConfig(),
                                                   observation=layout))
    context = block.CreateDefaultContext()
    rng = np.random.default_rng(0)
    block.GetInputPort("observation").FixValue(context, rng.random(layout.size))
    block.GetInputPort("estimated_state").FixValue(context, [0.0, 0.0, 0.0, 0.5, 0.0])
    block.GetInputPort("goal").FixValue(context, [20.0, 2.0])
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        context.SetDiscreteState(block.EvalUniquePeriodicDiscreteUpdate(context))
        times.append(time.perf_counter() - start)
    return 1000 * statistics.median(times)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--iterations", type=int, default=40)
    parser.add_argument("--seeds", type=int, default=5)
    args = parser.parse_args()
    config = Mppi(goal_cost="euclidean")
    rows = {}
    for name, function in (("ours (numpy)", Ours), ("pytorch-mppi 0.9.1", Theirs)):
        runs = [function(config, args.iterations, seed) for seed in range(args.seeds)]
        rows[name] = (statistics.median(r[0] for r in runs), statistics.median(r[1] for r in runs))
    reference = rows["pytorch-mppi 0.9.1"][0]
    print(f"K = {config.samples}, H = {config.horizon_steps}, {args.iterations} iterations, "
          f"median of {args.seeds} seeds, one thread\n")
    print("| implementation | sample-steps / s | ratio | task cost of the final plan |")
    print("|---|---:|---:|---:|")
    for name, (rate, cost) in rows.items():
        print(f"| {name} | {rate:,.0f} | {rate / reference:.2f} | {cost:.2f} |")
    print(f"\n`!Mppi` control step (map update from a frame + one iteration + shift): "
          f"{BlockLatency(50):.1f} ms median")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
