"""Running one diagram: simulate a spec to its verdict, write logs, recording and graph.

`Simulate` advances the simulator until the trial is decided (goal reached, flipped, stuck,
timeout; see `nauts_drake.evaluation.metrics`) or `duration` runs out. The monitor that stops it
reads the privileged `TruePose` output -- for judging only; no block sees it. `pauses` stops
the run at given times to call a hook on the live simulation (the DAgger collection forks it
there, nauts_drake.jobs.collect); the hook must leave the run's own context as it was.
"""

from __future__ import annotations

import contextlib
import dataclasses as dc
import signal
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorStatus
from pydrake.systems.framework import Diagram, EventStatus

from nauts_drake.diagram import BuildDiagram, BuiltDiagram
from nauts_drake.evaluation.metrics import TrialJudge
from nauts_drake.io import NpzBytes, OutputBatch
from nauts_drake.mcap_logs import CheckMcapPath, McapBytes
from nauts_drake.recording import MakeDiagramGraph
from nauts_drake.signals import POLICY_WEIGHTS
from nauts_drake.spec.diagram import DiagramSpec
from nauts_drake.spec.registry import EntryFor
from nauts_drake.video import CheckVideoPath
from nauts_drake.world.world import World

JUDGE_PERIOD = 0.05
"""How often (sim seconds) the monitor checks the trial's verdict."""


SUMMARY_KEYS = ("diagram", "seed", "controller", "estimator", "privileged", "reached_goal",
                "failure", "stopped", "time_s", "distance_m", "sim_time_s", "wall_s",
                "real_time_factor")
"""The keys of `RunResult.Summary()`, in order."""


@dc.dataclass
class Pauses:
    """Times (s, increasing) at which `Simulate` stops to call `hook(built, spec, context)`
    (`context` the run's root context at that time, its events at that time not yet handled;
    the hook must not change it: fork it with `context.Clone()`)."""

    times: list[float]
    hook: Callable


@dc.dataclass
class RunResult:
    reached_goal: bool
    failure: str | None
    """None on success or when stopped early; else one of `metrics.FAILURES`."""
    stopped: str | None
    """"duration" when `duration` ended the run before any verdict, else None."""
    time_s: float
    distance_m: float
    sim_time_s: float
    wall_s: float
    real_time_factor: float
    diagram: str | None
    """The spec's file, as given (None for a spec built in Python)."""
    seed: int
    controller: str
    """The controller block's YAML tag."""
    estimator: str
    privileged: bool
    """True when a block of the diagram reads the plant's state or privileged world knowledge
    (the debug `GroundTruthState`, the demonstrators): such a result is not a controller result."""
    logs: dict[str, np.ndarray] = dc.field(repr=False)
    recording_bytes: int | None = None
    video_bytes: int | None = None
    graph_files: list[Path] = dc.field(default_factory=list)
    graph_note: str | None = None
    """Why a graph rendering was skipped (Graphviz missing) and how to make it."""
    world: World | None = dc.field(default=None, repr=False)
    """The scenario's world (privileged: for labels and metrics, e.g. the data collector's)."""

    def Summary(self) -> dict:
        """The JSON-able summary the CLI prints (SUMMARY_KEYS; floats rounded)."""
        return {k: (round(v, 4) if isinstance(v, float) else v)
                for k, v in ((k, getattr(self, k)) for k in SUMMARY_KEYS)}


def Simulate(spec: DiagramSpec, duration: float | None = None, record: str | Path | None = None,
             logs: str | Path | None = None, graph: str | Path | None = None,
             progress: bool = False, diagram: str | Path | None = None,
             video: str | Path | None = None, pauses: Pauses | None = None) -> RunResult:
    """Builds and runs `spec`. Stops at the trial's verdict, at `duration` (sim seconds), or at
    the scenario's time limit, whichever comes first. Writes the requested files atomically,
    all at the end, so that one run's files always belong together. `diagram` names the spec's
    file in the summary. `video` (.gif or .mp4): the chase-camera video (nauts_drake.video)."""
    if duration is not None and not duration > 0:
        raise ValueError(f"duration must be a positive number of seconds, got {duration}")
    if video:
        CheckVideoPath(video)
    if logs and Path(logs).suffix.lower() == ".mcap":
        CheckMcapPath(logs)  # and the camera frames go in too
        spec = dc.replace(spec, logging=dc.replace(spec.logging, observation=True))
    built = BuildDiagram(spec, recording=spec.recording if record else None,
                         video=Path(video).suffix.lower() if video else None)
    try:
        return _Run(built, spec, duration, record, logs, graph, progress, diagram, video,
                    pauses)
    finally:
        if built.video is not None:
            built.video.Discard()


def _Run(built: BuiltDiagram, spec: DiagramSpec, duration, record, logs, graph, progress,
         diagram, video, pauses: Pauses | None = None) -> RunResult:
    simulator = Simulator(built.diagram)
    ApplySimulatorConfig(spec.simulator, simulator)
    context = simulator.get_mutable_context()
    built.SetInitialState(context)
    scenario = spec.scenario
    end_time = scenario.time_limit if duration is None else min(duration, scenario.time_limit)
    judge = TrialJudge(np.asarray(scenario.goal), scenario.goal_radius, scenario.time_limit,
                       spec.failure, scenario.terrain)
    monitor = _Monitor(built, judge, end_time, progress)
    simulator.set_monitor(monitor)
    if built.recorder:
        gx, gy = scenario.goal
        gz = built.heightfield.height(gx, gy)
        built.recorder.AddGoalMarker(gx, gy, gz, scenario.goal_radius)
        built.recorder.SetView(np.asarray(scenario.start), np.array([gx, gy, gz]))
        built.recorder.StartRecording()

    with _InterruptsBetweenSteps() as pending:
        monitor.pending = pending
        simulator.Initialize()
        wall_start = time.perf_counter()
        decided = False
        for pause in pauses.times if pauses is not None else []:
            if pause >= end_time:
                break
            status = simulator.AdvanceTo(pause)
            if status.reason() == SimulatorStatus.ReturnReason.kReachedTerminationCondition:
                decided = True
                break
            pauses.hook(built, spec, context)
        if not decided:
            simulator.AdvanceTo(end_time)
        wall = time.perf_counter() - wall_start
    if progress:
        print(file=sys.stderr)

    sim_time = context.get_time()
    built.LogFinalSample(context)
    log_data = built.Logs(context)
    _AddTerrainAndPolicyLabels(log_data, built)
    # The verdict is the one that stopped the run (the monitor's judge saw every pose it
    # judged on; the logs hold the same poses, but their sample times need not fall on the
    # monitor's, so a replay of a borderline "stuck" window could differ).
    summary = judge.Finish(sim_time)
    controller, estimator = EntryFor(spec.controller), EntryFor(spec.estimator)
    result = RunResult(reached_goal=summary.reached_goal, failure=summary.failure,
                       stopped=summary.stopped, time_s=summary.time_s,
                       distance_m=summary.distance_m, sim_time_s=sim_time, wall_s=wall,
                       real_time_factor=sim_time / wall if wall > 0 else float("inf"),
                       diagram=None if diagram is None else str(diagram),
                       seed=scenario.seed, controller=controller.tag, estimator=estimator.tag,
                       privileged=controller.privileged or estimator.privileged, logs=log_data,
                       world=built.world)
    with OutputBatch() as outputs:  # all of them or none (an error, Ctrl-C, SIGTERM)
        if logs and Path(logs).suffix.lower() == ".mcap":
            observation = spec.observation
            outputs.Stage(logs, McapBytes(log_data, (observation.channels, observation.height,
                                                     observation.width)))
        elif logs:
            outputs.Stage(logs, NpzBytes(log_data))
        if record and built.recorder:
            html = built.recorder.Html()
            result.recording_bytes = len(html)
            outputs.Stage(record, html)
        if video and built.video is not None:
            movie = built.video.Bytes()
            result.video_bytes = len(movie)
            outputs.Stage(video, movie)
        if graph:
            drawn = MakeDiagramGraph(built.diagram, graph)
            for path, data in drawn.files.items():
                outputs.Stage(path, data)
            result.graph_files, result.graph_note = list(drawn.files), drawn.note
    return result


class _Monitor:
    """Simulator monitor: judges the trial every JUDGE_PERIOD and stops it once decided."""

    def __init__(self, built: BuiltDiagram, judge: TrialJudge, end_time: float, progress: bool):
        self._built = built
        self._judge = judge
        self._end_time = end_time
        self._progress = progress
        self._next_check = 0.0
        self._last_report = -np.inf
        self.pending: list = []
        """Signals caught while the simulator advances (`_InterruptsBetweenSteps`)."""

    def __call__(self, root_context) -> EventStatus:
        if self.pending:  # a Ctrl-C or SIGTERM: its handler raises here, between two steps
            _HandlePending(self.pending)
        t = root_context.get_time()
        if t + 1e-9 < self._next_check:
            return EventStatus.DidNothing()
        self._next_check = t + JUDGE_PERIOD
        pose_port = self._built.true_pose.get_output_port()
        pose = pose_port.Eval(self._built.true_pose.GetMyContextFromRoot(root_context))
        verdict = self._judge.Observe(t, pose)
        if self._progress and time.perf_counter() - self._last_report > 1.0:
            self._last_report = time.perf_counter()
            print(f"\r  t = {t:6.1f} / {self._end_time:.0f} s  at ({pose[0]:6.2f}, "
                  f"{pose[1]:6.2f})  travelled {self._judge.distance:6.2f} m",
                  end="", file=sys.stderr, flush=True)
        if verdict is not None:
            return EventStatus.ReachedTermination(None, f"trial ended: {verdict}")
        return EventStatus.DidNothing()


@contextlib.contextmanager
def _InterruptsBetweenSteps():
    """While the simulator advances, SIGINT and SIGTERM only queue (handler, signum, frame);
    the monitor calls the handler at its next step. Raised by a handler at an arbitrary point
    of a step, the exception could land inside pybind11's argument conversion, which swallows
    it and reports a TypeError instead (a Ctrl-C then ended in a traceback, exit 1). Signals
    whose handler is not a Python callable, and runs outside the main thread, are left as
    they are. A signal still queued when the block ends is handled then."""
    pending: list = []
    previous = {}
    for signum in (signal.SIGINT, signal.SIGTERM):
        handler = signal.getsignal(signum)
        if callable(handler):
            try:
                previous[signum] = signal.signal(
                    signum, lambda s, f, h=handler: pending.append((h, s, f)))
            except ValueError:  # not the main thread
                break
    try:
        yield pending
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
    _HandlePending(pending)


def _HandlePending(pending: list) -> None:
    """Calls the queued signals' handlers, in order (SIGINT's and SIGTERM's raise)."""
    while pending:
        handler, signum, frame = pending.pop(0)
        handler(signum, frame)


def _AddTerrainAndPolicyLabels(logs: dict[str, np.ndarray], built: BuiltDiagram) -> None:
    """`terrain_type` (K,): the index, into `terrain_type_names`, of the ground type under the
    robot's true position at each logged sample (privileged, for plots and metrics only); and
    for a NAUTS controller `policy_names` (N), the policies in `policy_weights`' order."""
    pose = logs["true_pose"]
    names = np.asarray(built.terrain_type_at(pose[:, 0], pose[:, 1]), dtype=str).reshape(-1)
    unique = sorted(set(names.tolist()))
    logs["terrain_type_names"] = np.array(unique, dtype=str)
    logs["terrain_type"] = np.array([unique.index(n) for n in names], dtype=np.int32)
    if POLICY_WEIGHTS in logs and isinstance(built.controller, Diagram):
        # The system whose weights the controller exports: NAUTS's negotiator, or the learned
        # oracle's switch; each names its policies in the weights' order.
        weighing = next(system for system in built.controller.GetSystems()
                        if hasattr(system, "policies") and system.HasOutputPort(POLICY_WEIGHTS))
        logs["policy_names"] = np.array(weighing.policies, dtype=str)
