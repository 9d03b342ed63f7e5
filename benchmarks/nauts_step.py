"""The NAUTS controller's cost per forecast tick (dt = 0.2 s), block by block, one thread.

    python benchmarks/nauts_step.py [--repeats 200]

With the shipped models and a random camera-sized frame held on the inputs, it times the
discrete updates of the real systems of the sub-diagram (`AddNautsController`): the five
forecasts as five separate `nauts.predictor.<policy>` updates (`forecasts: separate`, float64:
the arrangement before issue 18) and as one `nauts.predictors` update (`forecasts: batched`, in
float64 and in float32, the default), the negotiator's update per objective (regret +
negotiation + the Eq. 5 blend; negotiating every tick, the costliest setting), and the plan
follower's update; medians in milliseconds, with each figure's ratio to one separate predictor
update measured in the same run (the ratio travels between machines, the milliseconds do not).
It also prints the largest gap between the float32 and the float64 forecasts over the frames.
Goals: issue 10, one prediction <= 1 ms; issue 18, all five forecasts <= 1 ms and >= 3x faster
than the five separate updates.

    python benchmarks/nauts_step.py --rtf-seconds 20 --rtf-repeats 2

also simulates `tall_grass` for that many seconds with NAUTS and with GoToGoal, interleaved,
and prints the median real-time factor of each and their ratio (goal, issue 11: NAUTS /
GoToGoal >= 0.8: the method costs at most a fifth of the simulation).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from pydrake.systems.framework import DiagramBuilder  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from nauts_drake.control.contract import ControllerSetup  # noqa: E402
from nauts_drake.control.nauts import AddNautsController  # noqa: E402
from nauts_drake.negotiation.objectives import OBJECTIVES  # noqa: E402
from nauts_drake.spec.controllers import Nauts  # noqa: E402

SIZE = 4 * 24 * 32


def Median(function, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return 1000 * statistics.median(times)


def Build(objective: str, forecasts: str = "separate", precision: str = "float64"):
    builder = DiagramBuilder()
    nauts = AddNautsController(builder, Nauts(objective=objective, regret="progress",
                                              forecasts=forecasts, precision=precision),
                               ControllerSetup(observation_size=SIZE))
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    inner = nauts.GetMyContextFromRoot(context)
    rng = np.random.default_rng(0)
    nauts.GetInputPort("observation").FixValue(inner, rng.random(SIZE))
    nauts.GetInputPort("estimated_state").FixValue(inner, [0.0, 0.0, 0.0, 0.8, 0.0])
    nauts.GetInputPort("goal").FixValue(inner, [20.0, 3.0])
    return diagram, nauts, context


def Update(system, root_context, at: float):
    """Times `system`'s periodic discrete update (its state is then advanced)."""
    context = system.GetMyMutableContextFromRoot(root_context)

    def step():
        root_context.SetTime(at)
        context.SetDiscreteState(system.EvalUniquePeriodicDiscreteUpdate(context))
    return step


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=200)
    parser.add_argument("--rtf-seconds", type=float, default=0.0,
                        help="also compare the simulation RTF of NAUTS and GoToGoal on "
                        "tall_grass over this many simulated seconds (0: skip)")
    parser.add_argument("--rtf-repeats", type=int, default=2)
    args = parser.parse_args()
    diagram, nauts, context = Build("hedge", "separate", "float64")
    predictors = [s for s in nauts.GetSystems() if s.get_name().startswith("nauts.predictor.")]
    for p in predictors:  # one prediction first, so the negotiator has forecasts
        Update(p, context, 0.0)()
    one = {p.get_name(): Median(Update(p, context, 0.0), args.repeats) for p in predictors}
    reference = statistics.median(one.values())
    batched = {}
    for precision in ("float64", "float32"):
        _, inner, batched_context = Build("hedge", "batched", precision)
        system = inner.GetSubsystemByName("nauts.predictors")
        Update(system, batched_context, 0.0)()  # compiles (or loads) the kernel
        batched[precision] = Median(Update(system, batched_context, 0.0), args.repeats)
    separate = sum(one.values())
    print("NAUTS per forecast tick, median ms (one thread); ratio to one predictor update\n")
    print("| block | ms | ratio |\n|---|---:|---:|")
    for name, ms in one.items():
        print(f"| {name} | {ms:.3f} | {ms / reference:.2f} |")
    print(f"| all five, separate (float64) | {separate:.3f} | {separate / reference:.2f} |")
    for precision, ms in batched.items():
        print(f"| all five, batched ({precision}) | {ms:.3f} | {ms / reference:.2f} |")
    print(f"\nbatched float32 against the five separate updates: "
          f"{separate / batched['float32']:.2f}x faster (goal >= 3x; all five <= 1 ms)")
    PrintPrecisionGap()
    print()
    for objective in OBJECTIVES:
        diagram, nauts, context = Build(objective)
        for p in [s for s in nauts.GetSystems() if s.get_name().startswith("nauts.predictor.")]:
            Update(p, context, 0.0)()
        negotiator = nauts.GetSubsystemByName("nauts.negotiator")
        times = iter(0.2 * np.arange(1, 10**6))
        predictors = [s for s in nauts.GetSystems()
                      if s.get_name().startswith("nauts.predictor.")]

        def negotiate(n=negotiator, c=context, times=times, predictors=predictors):
            # A fresh forecast time each call, so that every call negotiates and blends.
            t = next(times)
            for p in predictors:
                p.GetMyMutableContextFromRoot(c).get_mutable_discrete_state(3).SetAtIndex(0, t)
            Update(n, c, t + 0.2)()
        ms = Median(negotiate, args.repeats)
        print(f"| nauts.negotiator ({objective}) | {ms:.3f} | {ms / reference:.2f} |")
    follower = nauts.GetSubsystemByName("nauts.plan_follower")
    ms = Median(Update(follower, context, 0.3), args.repeats)
    print(f"| nauts.plan_follower | {ms:.3f} | {ms / reference:.2f} |")
    if args.rtf_seconds > 0:
        CompareRtf(args.rtf_seconds, args.rtf_repeats)
    return 0


def PrintPrecisionGap(frames: int = 50) -> None:
    """The largest float32 - float64 gap of the batched forecasts over random frames and goals."""
    from nauts_drake.prediction.batched import BatchedPredictorCore
    from nauts_drake.prediction.model_file import ReadModelFile
    from nauts_drake.spec.controllers import SHIPPED_POLICY_MODELS

    models = [ReadModelFile(REPO / path) for path in SHIPPED_POLICY_MODELS]
    cores = {dtype: BatchedPredictorCore(models, dtype) for dtype in (np.float64, np.float32)}
    rng = np.random.default_rng(1)
    gaps = []
    for _ in range(frames):
        frame, goals = rng.random(SIZE), rng.normal(0.0, 3.0, (len(models), 2))
        (a64, s64, v64), (a32, s32, v32) = (cores[d].Predict(frame, goals) for d in cores)
        gaps.append((np.abs(a32 - a64).max(), np.abs(s32 - s64).max(),
                     (np.abs(v32 - v64) / v64).max()))
    actions, states, variance = np.max(gaps, axis=0)
    print(f"float32 against float64 over {frames} frames: max |actions| gap {actions:.1e} "
          f"(m/s, rad/s), max |states| gap {states:.1e} (m, rad), max relative variance gap "
          f"{variance:.1e}")


def CompareRtf(seconds: float, repeats: int) -> None:
    """Median RTF of NAUTS and GoToGoal on tall_grass, runs interleaved in this process."""
    import logging

    from nauts_drake.run import Simulate
    from nauts_drake.spec.diagram import LoadDiagramSpec

    logging.getLogger("drake").setLevel(logging.WARNING)
    rtf: dict[str, list[float]] = {"Nauts": [], "GoToGoal": []}
    for _ in range(repeats):
        for tag in rtf:
            spec = LoadDiagramSpec(REPO / "diagrams" / "tall_grass.yaml",
                                   [f"controller=!{tag} {{}}"])
            rtf[tag].append(Simulate(spec, duration=seconds).real_time_factor)
    nauts, pursuit = (statistics.median(rtf[k]) for k in ("Nauts", "GoToGoal"))
    print(f"\ntall_grass, {seconds:g} s simulated, median of {repeats} (interleaved):")
    print("| controller | RTF |\n|---|---:|")
    print(f"| NAUTS | {nauts:.2f} |\n| GoToGoal | {pursuit:.2f} |")
    print(f"RTF ratio NAUTS / GoToGoal: {nauts / pursuit:.2f} (goals: issue 11 >= 0.8, "
          "issue 18 >= 0.97)")


if __name__ == "__main__":
    raise SystemExit(main())
