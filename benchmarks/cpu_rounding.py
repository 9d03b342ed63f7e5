"""Which kernel makes a trial round differently on another CPU: one trial run again with each
CPU-dispatched library told to act as another CPU, its logs compared bit for bit.

    python benchmarks/cpu_rounding.py [--diagram diagrams/tall_grass.yaml] [--controller nauts]
                                      [--duration 10] [--variants host generic_numba ...]

Each variant is one `nauts-drake simulate` in a fresh process with the environment below (one
thread per library, as the bench's workers run); the first is the host run, run twice, so that a
difference is a CPU's and not the run's. Every library here picks its kernels at run time from
the CPU it finds, so one machine can stand in for another:
- numba (the batched forecasts' kernels): `NUMBA_CPU_NAME=generic` compiles for a generic
  x86-64 CPU (the host's feature flags, another CPU's instruction tuning), and
  `NUMBA_CPU_FEATURES` strips features (no AVX2, no FMA: an older CPU);
- numpy's own SIMD loops (ufuncs: exp, log, sin, sqrt, sums): `NPY_DISABLE_CPU_FEATURES`;
- OpenBLAS (matrix products, solves): `OPENBLAS_CORETYPE` picks another CPU's kernels;
- glibc's libm (exp, log, sin, pow, atan in C and C++ code, Drake's included): its FMA/AVX2
  variants turned off with `GLIBC_TUNABLES`;
- Mesa's llvmpipe (the camera's renderer, JIT-compiled for the host): `LP_NATIVE_VECTOR_WIDTH`;
- torch (BADGR's and LaND's models): `ATEN_CPU_CAPABILITY`.

Prints, per variant, whether every logged array equals the host run's, the first logged time
at which one differs, and how far apart the two poses are at the end.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ONE_THREAD = {name: "1" for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS",
                                     "MKL_NUM_THREADS", "LP_NUM_THREADS")}
VARIANTS: dict[str, dict[str, str]] = {
    "host": {},
    "host_again": {},
    "generic_numba": {"NUMBA_CPU_NAME": "generic"},
    "numba_no_fma_avx2": {"NUMBA_CPU_NAME": "generic",
                          "NUMBA_CPU_FEATURES": "+sse2,+sse3,+ssse3,+sse4.1,+sse4.2,+popcnt"},
    "numpy_no_avx2": {"NPY_DISABLE_CPU_FEATURES": "X86_V3"},
    "openblas_sandybridge": {"OPENBLAS_CORETYPE": "Sandybridge"},
    "openblas_prescott": {"OPENBLAS_CORETYPE": "Prescott"},
    "libm_no_fma": {"GLIBC_TUNABLES": "glibc.cpu.hwcaps=-AVX2,-FMA,-AVX2_Usable,-FMA_Usable"},
    "mesa_128bit": {"LP_NATIVE_VECTOR_WIDTH": "128"},
    "torch_default": {"ATEN_CPU_CAPABILITY": "default"},
}


def Run(diagram: str, controller: str, duration: float, environment: dict[str, str],
        logs: Path) -> None:
    command = ["nauts-drake", "simulate", diagram, "--controller", controller, "--duration",
               str(duration), "--logs", str(logs), "--quiet"]
    env = {**os.environ, **ONE_THREAD, **environment}
    done = subprocess.run(command, env=env, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(command)} failed:\n{done.stderr[-2000:]}")


def Compare(reference: Path, other: Path) -> tuple[list[str], float]:
    """(each logged array that differs, with the first logged time it does, earliest first;
    the gap between the two true positions at the end, m)."""
    with np.load(reference) as a, np.load(other) as b:
        t = a["t"]
        found = []
        for key in a.files:
            x, y = a[key], b[key]
            if x.dtype.kind not in "fiub":
                continue
            if x.shape != y.shape:
                found.append((-1.0, f"{key} (shape {x.shape} vs {y.shape})"))
                continue
            same = (x == y) | (np.isnan(x) & np.isnan(y)) if x.dtype.kind == "f" else x == y
            if x.shape[:1] == t.shape:
                differs = ~np.all(same.reshape(len(t), -1), axis=1)
                if differs.any():
                    k = int(np.argmax(differs))
                    found.append((float(t[k]), f"{key} at {t[k]:.2f} s"))
            elif not same.all():
                found.append((0.0, key))
        gap = float(np.hypot(*(a["true_pose"][-1, :2] - b["true_pose"][-1, :2])))
    return [text for _, text in sorted(found)], gap


def KernelCost(repeats: int) -> None:
    """The batched forecast (five shipped models, float32, one thread) with the shipped kernels
    and with `controller.fastmath` (the kernels before issue 33), interleaved: medians and
    their ratio."""
    import statistics
    import time

    import numba

    from nauts_drake.prediction import batched
    from nauts_drake.prediction.model_file import ReadModelFile
    from nauts_drake.shipped import ResolveModelPath

    numba.set_num_threads(1)
    names = ("MaxSpeed", "ObstacleAvoidance", "MinSteering", "AdaptiveManeuvers", "NoBias")
    models = [ReadModelFile(ResolveModelPath(f"models/policies/{n}.npz")) for n in names]
    shape = batched.BatchedPredictorCore(models, np.float32).shape
    rng = np.random.default_rng(0)
    frames = [rng.random(int(np.prod(shape))) for _ in range(8)]
    goals = np.tile([4.0, 1.0], (len(names), 1))
    cores = {"shipped (fastmath off)": batched.BatchedPredictorCore(models, np.float32),
             "fastmath on": batched.BatchedPredictorCore(models, np.float32, fastmath=True)}
    times: dict[str, list[float]] = {name: [] for name in cores}
    for _ in range(repeats):
        for name, core in cores.items():
            started = time.perf_counter()
            for frame in frames:
                core.Predict(frame, goals)
            times[name].append((time.perf_counter() - started) / len(frames) * 1e3)
    base = statistics.median(times["fastmath on"])
    print("| kernels | five forecasts, median (ms) | ratio to fastmath on |")
    print("|---|---:|---:|")
    for name, values in times.items():
        print(f"| {name} | {statistics.median(values):.3f} | "
              f"{statistics.median(values) / base:.2f} |")


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--diagram", default="diagrams/tall_grass.yaml")
    parser.add_argument("--controller", default="nauts")
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    parser.add_argument("--kernel-cost", action="store_true",
                        help="only time the forecast kernels with fastmath off and on")
    parser.add_argument("--repeats", type=int, default=30)
    args = parser.parse_args()
    if args.kernel_cost:
        KernelCost(args.repeats)
        return 0
    variants = ["host", *[v for v in args.variants if v != "host"]]
    with tempfile.TemporaryDirectory() as folder:
        logs = {}
        for name in variants:
            logs[name] = Path(folder) / f"{name}.npz"
            Run(args.diagram, args.controller, args.duration, VARIANTS[name], logs[name])
            print(f"ran {name}", file=sys.stderr, flush=True)
        print(f"{args.diagram}, {args.controller}, {args.duration:g} s; against the host run:")
        print("| variant | environment | logs equal | arrays that differ (first time) | pose "
              "gap at end (m) |")
        print("|---|---|---|---|---:|")
        for name in variants[1:]:
            differing, gap = Compare(logs["host"], logs[name])
            env = " ".join(f"{k}={v}" for k, v in VARIANTS[name].items()) or "(none)"
            print(f"| {name} | `{env}` | {'no' if differing else 'yes'} | "
                  f"{'; '.join(differing) or '—'} | {gap:.4f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
