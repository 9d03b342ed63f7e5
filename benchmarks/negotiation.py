"""Benchmark of the negotiation library: median solve time of Alg. 1 and OSQP, cold and warm.

Run:  /work/venv/bin/python benchmarks/negotiation.py            (about 1 minute on 2 cores)
      /work/venv/bin/python benchmarks/negotiation.py --calls 50  (quick look)

For N = 5 policies, horizon T = 9 and observation sizes q = 16 ... 4096 it times, on one
deterministic drifting sequence of problems (each call a new (o, r), as when negotiating along
a drive):
  * cold: ``Solve(o, r, None, config)``, a fresh start every call (OSQP: a new workspace, setup
    included);
  * warm: ``WarmStartedNegotiation(config).Solve(o, r)``, warm-started from the previous V and
    (OSQP) the kept, updated workspace;
the windowed Alg. 1 (``NegotiationConfig(window=8)``, warm), and the regret (Eq. 2) for the
same N and T. Reports medians (microseconds) and the median
iteration counts (reweighting iterations; OSQP's ADMM iterations in brackets).
"""

import argparse
import statistics
import time

import numpy as np

from nauts_drake.negotiation import (
    ComputeRegret,
    NegotiationConfig,
    RegretConfig,
    Solve,
    WarmStartedNegotiation,
)

N_POLICIES = 5
HORIZON = 9
SIZES = (16, 64, 256, 1024, 4096)
WINDOW = 8
GOALS_US = {"alg1": 50.0, "osqp": 1000.0}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=400, help="timed calls per cell")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    print(f"negotiation benchmark: N = {N_POLICIES}, T = {HORIZON}, {args.calls} calls per cell,"
          " medians in microseconds")
    header = (f"{'q':>6} | {'alg1 cold':>16} | {'alg1 warm':>16} | {'osqp cold':>22} | "
              f"{'osqp warm':>22}")
    print(header)
    print("-" * len(header))
    rows = []
    for q in SIZES:
        problems = _drifting_problems(q, args.calls + 1, args.seed)
        cells = []
        for solver in ("alg1", "osqp"):
            config = NegotiationConfig(solver=solver)
            cells.append(_time_cold(problems, config))
            cells.append(_time_warm(problems, config))
        rows.append((q, cells))
        print(f"{q:>6} | " + " | ".join(
            _format(cell, solver == "osqp")
            for cell, solver in zip(cells, ("alg1", "alg1", "osqp", "osqp"), strict=True)))
    window_cells = [
        (q, _time_warm(_drifting_problems(q, args.calls + 1, args.seed),
                       NegotiationConfig(window=WINDOW))[0])
        for q in SIZES
    ]
    print(f"\nalg1 with a window of {WINDOW} (o, r) pairs, warm: " + ", ".join(
        f"q = {q}: {us:.1f} us" for q, us in window_cells))
    regret_us = _time_regret(args.calls, args.seed)
    print(f"regret (Eq. 2), N = {N_POLICIES}, T = {HORIZON}: {regret_us:.1f} us median")
    at_1k = dict(rows)[1024]
    print(f"goals at q = 1024: alg1 <= {GOALS_US['alg1']:.0f} us (cold {at_1k[0][0]:.1f}, "
          f"warm {at_1k[1][0]:.1f}); osqp <= {GOALS_US['osqp']:.0f} us (cold {at_1k[2][0]:.1f}, "
          f"warm {at_1k[3][0]:.1f})")


def _drifting_problems(q: int, count: int, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """A slowly drifting sequence of (o, r): regrets from Eq. 2 on random forecasts."""
    rng = np.random.default_rng(seed + q)
    o0, do = rng.normal(size=q), rng.normal(size=q)
    actions0 = rng.uniform(-0.6, 0.6, (N_POLICIES, HORIZON, 2)) + np.array([0.5, 0.0])
    heading = rng.uniform(-0.6, 0.6, N_POLICIES)
    goal = np.array([6.0, 1.0])
    problems = []
    for step in range(count):
        drift = 1e-3 * step
        actions = actions0 * (1.0 + drift)
        k = np.arange(1, HORIZON + 1)[None, :, None] * 0.2
        direction = np.stack([np.cos(heading + drift), np.sin(heading + drift)], axis=-1)
        displacements = k * direction[:, None, :]
        r = ComputeRegret(actions, displacements, goal)
        problems.append((o0 + drift * do, r))
    return problems


def _time_cold(problems: list, config: NegotiationConfig) -> tuple[float, float, float]:
    times, iters, inner = [], [], []
    for o, r in problems[1:]:
        start = time.perf_counter_ns()
        result = Solve(o, r, None, config)
        times.append(time.perf_counter_ns() - start)
        iters.append(result.iterations)
        inner.append(result.inner_iterations)
    return _summary(times, iters, inner)


def _time_warm(problems: list, config: NegotiationConfig) -> tuple[float, float, float]:
    negotiator = WarmStartedNegotiation(config)
    negotiator.Solve(*problems[0])  # the first call of a drive is a cold start; not timed
    times, iters, inner = [], [], []
    for o, r in problems[1:]:
        start = time.perf_counter_ns()
        result = negotiator.Solve(o, r)
        times.append(time.perf_counter_ns() - start)
        iters.append(result.iterations)
        inner.append(result.inner_iterations)
    return _summary(times, iters, inner)


def _time_regret(calls: int, seed: int) -> float:
    rng = np.random.default_rng(seed)
    actions = rng.uniform(-1, 1, (N_POLICIES, HORIZON, 2))
    displacements = rng.normal(size=(N_POLICIES, HORIZON, 3))
    goal = np.array([5.0, -1.0])
    config = RegretConfig()
    times = []
    for _ in range(calls):
        start = time.perf_counter_ns()
        ComputeRegret(actions, displacements, goal, config)
        times.append(time.perf_counter_ns() - start)
    return statistics.median(times) / 1e3


def _summary(times: list[int], iters: list[int], inner: list[int]) -> tuple[float, float, float]:
    return statistics.median(times) / 1e3, statistics.median(iters), statistics.median(inner)


def _format(cell: tuple[float, float, float], with_inner: bool) -> str:
    us, iters, inner = cell
    text = f"{us:8.1f} ({iters:g} it)"
    if with_inner:
        text += f" [{inner:g}]"
    return f"{text:>22}" if with_inner else f"{text:>16}"


if __name__ == "__main__":
    main()
