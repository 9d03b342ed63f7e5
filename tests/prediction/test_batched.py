"""The batched forecasts (nauts_drake.prediction.batched): the N shipped models in one
evaluation give what the N separate predictors give, in float64 to rounding and in float32
within the stated gap, on camera frames rendered here."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from nauts_drake.io import UserInputError
from nauts_drake.prediction.batched import BatchedGpPredictor, BatchedPredictorCore
from nauts_drake.prediction.model_file import ModelFile, ReadModelFile
from nauts_drake.prediction.predictor import GpPredictor, PredictorCore
from nauts_drake.run import Simulate
from nauts_drake.signals import FORECAST_PORTS
from nauts_drake.spec.diagram import LoadDiagramSpec

REPO = Path(__file__).resolve().parents[2]
MODELS = REPO / "models" / "policies"
POLICIES = ("MaxSpeed", "ObstacleAvoidance", "MinSteering", "AdaptiveManeuvers", "NoBias")
PATHS = [MODELS / f"{p}.npz" for p in POLICIES]
GOALS = np.array([[20.0, 0.0], [1.0, -0.5], [-3.0, 2.0], [0.4, 0.1], [6.0, 6.0]])


@pytest.fixture(scope="module")
def frames() -> np.ndarray:
    """Camera observations of the first 3 s of large_rocks and of tall_grass's band."""
    out = []
    for diagram, extra in (("large_rocks", []), ("tall_grass", ["scenario.start=[15.5, -2, 0]"])):
        spec = LoadDiagramSpec(REPO / "diagrams" / f"{diagram}.yaml",
                               overrides=["logging.observation=true", *extra])
        logs = Simulate(spec, duration=3.0).logs
        out.append(logs["observation"][logs["t"] >= 0.5][::10])
    return np.concatenate(out)


@pytest.fixture(scope="module")
def models() -> list[ModelFile]:
    return [ReadModelFile(p) for p in PATHS]


def test_batched_forecasts_equal_the_separate_ones(frames, models):
    separate = [PredictorCore(m) for m in models]
    batched64 = BatchedPredictorCore(models, np.float64)
    batched32 = BatchedPredictorCore(models, np.float32)
    gaps = []
    for frame in frames:
        a64, s64, v64 = batched64.Predict(frame, GOALS)
        a32, s32, v32 = batched32.Predict(frame, GOALS)
        for n, core in enumerate(separate):
            actions, states, variance = core.Predict(frame, GOALS[n])
            np.testing.assert_allclose(a64[n], actions, rtol=0, atol=1e-11)
            np.testing.assert_allclose(s64[n], states, rtol=0, atol=1e-11)
            assert v64[n] == pytest.approx(variance, rel=1e-11)
            gaps.append((np.abs(a32[n] - actions).max(), np.abs(s32[n] - states).max(),
                         abs(v32[n] - variance) / variance))
    # float32 kernel: the stated gaps (module docstring), with a margin.
    action_gap, state_gap, variance_gap = np.max(gaps, axis=0)
    assert action_gap < 1e-4 and state_gap < 1e-4 and variance_gap < 1e-4, gaps
    assert action_gap > 0  # float32 is not silently float64


def test_the_batched_system_publishes_what_the_separate_systems_publish(frames, models):
    names = [p.lower() for p in POLICIES]
    batched = BatchedGpPredictor(models, names, period=0.2, precision="float64")
    context = batched.CreateDefaultContext()
    for port, value in (("observation", frames[-1]), ("relative_goal", [25.0, -4.0])):
        batched.GetInputPort(port).FixValue(context, value)
    for name in names:
        assert batched.ForecastOutput(name, "prediction_time").Eval(context)[0] == -1.0
    context.SetTime(1.2)
    context.SetDiscreteState(batched.EvalUniquePeriodicDiscreteUpdate(context))
    for path, name in zip(PATHS, names, strict=True):
        separate = GpPredictor(path, period=0.2)
        own = separate.CreateDefaultContext()
        for port, value in (("observation", frames[-1]), ("relative_goal", [25.0, -4.0])):
            separate.GetInputPort(port).FixValue(own, value)
        own.SetTime(1.2)
        own.SetDiscreteState(separate.EvalUniquePeriodicDiscreteUpdate(own))
        for port in FORECAST_PORTS:  # the goal is clipped to each policy's own reach
            np.testing.assert_allclose(batched.ForecastOutput(name, port).Eval(context),
                                       separate.GetOutputPort(port).Eval(own), atol=1e-11)
    # A non-finite input keeps every previous prediction.
    before = batched.ForecastOutput(names[0], "predicted_actions").Eval(context).copy()
    batched.GetInputPort("observation").FixValue(context, np.full(frames.shape[1], np.nan))
    context.SetTime(1.4)
    context.SetDiscreteState(batched.EvalUniquePeriodicDiscreteUpdate(context))
    np.testing.assert_array_equal(
        batched.ForecastOutput(names[0], "predicted_actions").Eval(context), before)
    assert batched.ForecastOutput(names[0], "prediction_time").Eval(context)[0] == 1.2


def test_models_of_different_kernels_are_refused_by_name(models):
    model = models[1]
    other = ModelFile({**model.header, "kernel": {**model.header["kernel"], "layers": 2}},
                      model.arrays)
    with pytest.raises(UserInputError, match="ObstacleAvoidance.*forecasts: separate"):
        BatchedPredictorCore([models[0], other])


_FORECAST_SCRIPT = """
import sys
import numpy as np
from nauts_drake.prediction.batched import BatchedPredictorCore
from nauts_drake.prediction.model_file import ReadModelFile
models = [ReadModelFile(p) for p in sys.argv[2:]]
rng = np.random.default_rng(7)
frames = rng.random((6, int(np.prod(BatchedPredictorCore(models).shape))))
goals = rng.normal(0.0, 3.0, (len(models), 2))
out = []
for dtype in (np.float32, np.float64):
    core = BatchedPredictorCore(models, dtype)
    for frame in frames:
        out += [a.ravel() for a in core.Predict(frame, goals)]
np.save(sys.argv[1], np.concatenate(out))
"""


def _ForecastsCompiledFor(tmp_path: Path, cpu_name: str | None) -> np.ndarray:
    """The shipped models' batched forecasts (float32 and float64) in a fresh process whose
    numba compiles for `cpu_name` (None: the host), with a cache of its own."""
    import subprocess
    import sys

    out = tmp_path / f"{cpu_name or 'host'}.npy"
    subprocess.run([sys.executable, "-c", _FORECAST_SCRIPT, str(out), *map(str, PATHS)],
                   env=_NumbaEnvironment(tmp_path, cpu_name), check=True, cwd=REPO, timeout=300)
    return np.load(out)


def _NumbaEnvironment(tmp_path: Path, cpu_name: str | None) -> dict[str, str]:
    """This process's environment with numba compiling for `cpu_name` (None: the host) into a
    cache folder of its own."""
    import os

    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / f"numba_{cpu_name or 'host'}")}
    env.pop("NUMBA_CPU_NAME", None)
    if cpu_name:
        env["NUMBA_CPU_NAME"] = cpu_name
    return env


def test_the_forecast_kernels_round_the_same_for_a_generic_cpu_and_for_the_host(tmp_path):
    """The kernels are compiled for the CPU they run on; without fastmath, the forecasts are
    the same to the last bit whatever CPU numba targets (docs/benchmark.md, "The same
    trajectory on any CPU"). With fastmath they were not: the policy weights moved at the
    first forecast."""
    host = _ForecastsCompiledFor(tmp_path, None)
    generic = _ForecastsCompiledFor(tmp_path, "generic")
    assert np.isfinite(host).all() and host.size > 1000
    assert host.tobytes() == generic.tobytes()


@pytest.mark.slow
def test_a_nauts_trial_logs_the_same_bits_for_a_generic_cpu_and_for_the_host(tmp_path):
    """The README's tall-grass drive with NAUTS, 3 s (15 forecasts), in two fresh processes
    whose numba targets a generic x86-64 CPU and the host: every logged array is equal."""
    import subprocess
    import sys

    logs = {}
    for name in ("host", "generic"):
        logs[name] = tmp_path / f"{name}.npz"
        subprocess.run([sys.executable, "-m", "nauts_drake.cli", "simulate",
                        str(REPO / "diagrams" / "tall_grass.yaml"), "--controller", "nauts",
                        "--duration", "3", "--logs", str(logs[name]), "--quiet"],
                       env=_NumbaEnvironment(tmp_path, None if name == "host" else name),
                       check=True, cwd=tmp_path, timeout=600, capture_output=True)
    with np.load(logs["host"]) as host, np.load(logs["generic"]) as generic:
        assert host.files == generic.files and "policy_weights" in host.files
        assert np.ptp(host["policy_weights"][host["t"] > 0.3], axis=0).max() > 0  # negotiating
        for key in host.files:
            assert host[key].tobytes() == generic[key].tobytes(), key
