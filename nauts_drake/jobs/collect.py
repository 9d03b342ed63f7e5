"""The demonstration collector: demonstrators drive seeded episodes on the training terrains;
each episode becomes one shard of training samples (`nauts_drake.data.shards`).

Episodes. Episode e of a collection with seed S is on training terrain `terrains[e % n]`; its
world seed, start yaw and goal are drawn from (S, terrain, e) -- not from the policy, so every
demonstrator drives the same worlds. The start is the terrain's own (its obstacles keep clear
of it), the goal 10-17 m away within +-0.45 rad of the terrain's x axis (kept 2 m inside the
terrain). The start yaw (`BEARINGS`): `full` draws the goal's bearing seen from the robot
uniformly over the whole circle (the benchmark's courses put the goal anywhere around the start,
so the data must hold goals to the side and behind); `narrow`, the draw of the collections
before issue 35, the yaw uniform in +-0.5 rad (the goal nearly ahead). An episode runs to its
verdict (goal, stuck, flipped, timeout); all its samples count, failures included (the stuck
and flipped labels need them). Exploration episodes judge "stuck" over a shorter window
(`EXPLORER_STUCK_WINDOW`).

Stopping rule (deterministic). For each policy the dataset is the shortest prefix of episodes
0, 1, 2, ... holding at least `samples` samples. Episodes run in parallel batches sized from the
samples per episode seen so far; episodes past the prefix are deleted at the end. So a killed
run keeps its finished shards, `resume` reuses them, and the result is the same dataset as an
uninterrupted run with the same seed (the simulation is deterministic).

DAgger (`learner`: a folder of policy model files; issue 35). The episode's driver is
`!Dagger` (nauts_drake.policies.dagger): the learned policy alone, its demonstrator driving a
seeded share `beta` of 2 s segments, and in the shadow all the time. Every `label_every`-th
sample time t the run pauses and forks (`context.Clone()`); in the fork the demonstrator takes
the wheel and drives T steps, and the fork's logs give the sample's targets exactly as a
demonstration's logs do (`MakeSamples`: the next T commands, the states they lead to, the
hindsight goal), from the state the learner reached. The observation is the run's own at t.
With `beta = 1` the labels are the demonstrator's own samples (tests check it). DAgger samples
carry no stuck or flipped labels (all false: the event models learn from demonstrations).

Teacher sight (`teacher_sight`, issue 35): `camera` sets `avoid.sight: camera` in every plan of
the driving demonstrator (NoBias's styles too) or of DAgger's teacher, so that the teacher plans
only on what the robot's camera could show (nauts_drake.policies.privileged_map).

Layout: `OUT/<PolicyTag>/<terrain>_e<episode>.npz`, and `OUT/collection.json` (the settings
and per-policy counts), written when the collection completes.
"""

from __future__ import annotations

import copy
import dataclasses as dc
import gc
import json
import math
import time
import zlib
from pathlib import Path

import numpy as np

from nauts_drake.data.labels import FootprintTouches
from nauts_drake.data.samples import MakeSamples, PlanarTruth, SampleRows
from nauts_drake.data.shards import ReadShardMeta, Shard, ShardError, ShardMeta, WriteShard
from nauts_drake.io import AtomicWriteText, RemoveStaleTemps, UserInputError
from nauts_drake.jobs.executors import Executor
from nauts_drake.jobs.folders import OutputFolder
from nauts_drake.jobs.progress import ProgressBar
from nauts_drake.shipped import ShippedPath
from nauts_drake.signals import WrapAngle
from nauts_drake.spec.demonstrators import DAGGER_TEACHERS, SIGHTS
from nauts_drake.spec.registry import EntryFromTag
from nauts_drake.world.terrain_types import TRAINING_SCENARIOS

DIAGRAMS = ShippedPath("diagrams")
DEMONSTRATORS = ("max_speed", "obstacle_avoidance", "min_steering", "adaptive_maneuvers",
                 "no_bias")
EXPLORERS = ("RandomExplorer",)
"""Non-privileged blocks the collector also drives: exploration for BADGR's and LaND's labels."""
EXPLORER_STUCK_WINDOW = 4.0
"""The stuck window (s) of exploration episodes. Random steering closes loops: over the judge's
10 s window a loop can end within 0.3 m of where it began, which is no disengagement. The
explorer's yaw rate is at most 1 rad/s at about 0.6 m/s (a circle of at least 0.6 m radius),
so in 4 s its chord is at least 2 * 0.6 * sin(2) = 1.1 m: only a robot held in place is stuck."""
LOG_PERIOD = 0.05
"""Logging period of collection runs (s); dt must be a multiple of it."""
BEARINGS = ("full", "narrow")
"""How the start yaw is drawn against the goal (see the module docstring)."""


@dc.dataclass(frozen=True)
class DaggerSettings:
    """A DAgger collection's driver (see the module docstring)."""

    learner: str
    """Folder holding each policy's learned model, `<PolicyTag>.npz`."""
    beta: float = 0.0
    """Share of 2 s segments the demonstrator drives."""
    label_every: int = 1
    """Label every k-th sample time (each label costs a fork of T dt simulated seconds)."""

    def LearnerFile(self, policy: str) -> Path:
        return (Path(self.learner) / f"{policy}.npz").resolve()


@dc.dataclass(frozen=True)
class EpisodePlan:
    policy: str
    """The demonstrator's tag (e.g. MaxSpeed)."""
    terrain: str
    episode: int
    seed: int
    world_seed: int
    start: tuple[float, float, float]
    goal: tuple[float, float]

    @property
    def file_name(self) -> str:
        return f"{self.terrain}_e{self.episode:05d}.npz"


def PlanEpisode(policy: str, terrains: tuple[str, ...], episode: int, seed: int,
                bearing: str = "full") -> EpisodePlan:
    """The episode's terrain, world seed, start and goal (see the module docstring). The two
    `bearing` draws take the same random numbers, so they share worlds and goals."""
    from nauts_drake.spec.diagram import LoadDiagramSpec

    if bearing not in BEARINGS:
        raise CollectionError(f"--bearing {bearing}: one of {', '.join(BEARINGS)}")
    terrain = terrains[episode % len(terrains)]
    rng = np.random.default_rng([seed, zlib.crc32(terrain.encode()), episode])
    scenario = LoadDiagramSpec(DIAGRAMS / f"{terrain}.yaml").scenario
    t = scenario.terrain
    sx, sy = scenario.start[:2]
    turn = float(rng.uniform(-0.5, 0.5) if bearing == "narrow" else rng.uniform(-math.pi,
                                                                                   math.pi))
    distance, bearing_angle = rng.uniform(10.0, 17.0), rng.uniform(-0.45, 0.45)
    margin = 2.0
    gx = float(np.clip(sx + distance * math.cos(bearing_angle),
                       t.center[0] - t.size_x / 2 + margin, t.center[0] + t.size_x / 2 - margin))
    gy = float(np.clip(sy + distance * math.sin(bearing_angle),
                       t.center[1] - t.size_y / 2 + margin, t.center[1] + t.size_y / 2 - margin))
    # narrow: `turn` is the yaw; full: it is the goal's bearing seen from the start pose.
    yaw = turn if bearing == "narrow" else float(WrapAngle(math.atan2(gy - sy, gx - sx) - turn))
    world_seed = int(rng.integers(0, 2**31 - 1))
    return EpisodePlan(policy, terrain, episode, seed, world_seed, (sx, sy, yaw),
                       (round(gx, 3), round(gy, 3)))


def EpisodeSpecYaml(plan: EpisodePlan, dt: float, overrides: tuple[str, ...] = (),
                    dagger: DaggerSettings | None = None, teacher_sight: str = "all") -> str:
    """The episode's whole diagram spec, as YAML (what a worker receives). `overrides` (dotted
    FIELD=VALUE, as `--set` takes them) come last, on top of the episode's own fields.
    `teacher_sight`: the demonstrator's `Avoidance.sight` (every style's, for NoBias)."""
    from pydrake.common.yaml import yaml_dump_typed

    from nauts_drake.spec.demonstrators import WithSight
    from nauts_drake.spec.diagram import DiagramSpec, LoadDiagramSpec

    controller = (f"controller=!{plan.policy} {{}}" if dagger is None else
                  f"controller=!Dagger {{learner: '{dagger.LearnerFile(plan.policy)}', "
                  f"teacher: {plan.policy}, beta: {dagger.beta}, "
                  f"teacher_sight: {teacher_sight}}}")
    spec = LoadDiagramSpec(DIAGRAMS / f"{plan.terrain}.yaml", [
        controller, f"scenario.seed={plan.world_seed}",
        f"scenario.start=[{plan.start[0]}, {plan.start[1]}, {plan.start[2]}]",
        f"scenario.goal=[{plan.goal[0]}, {plan.goal[1]}]", f"logging.period={LOG_PERIOD}",
        "logging.observation=true", f"sensors.camera.period={dt}",
        *([f"failure.stuck_window={EXPLORER_STUCK_WINDOW}"] if plan.policy in EXPLORERS else []),
        *overrides])
    if dagger is None and teacher_sight != "all":
        spec.controller = WithSight(spec.controller, teacher_sight)
    return yaml_dump_typed(spec, schema=DiagramSpec)


def RunEpisode(task: dict) -> dict:
    """Worker: simulates one episode and writes its shard (atomically) to task["path"]."""
    from pydrake.common.yaml import yaml_load_typed

    from nauts_drake.run import Simulate
    from nauts_drake.spec.diagram import DiagramSpec

    spec = yaml_load_typed(schema=DiagramSpec, data=task["spec_yaml"])
    start = time.perf_counter()
    if task.get("label_every"):
        labeler = DaggerLabeler(task["dt"], task["horizon"], task["label_every"],
                                spec.scenario.time_limit)
        result = Simulate(spec, pauses=labeler.Pauses())
        shard = DaggerShard(result, spec, task, labeler.labels)
    else:
        result = Simulate(spec)
        shard = EpisodeShard(result, spec, task)
    WriteShard(task["path"], shard)
    summary = {"samples": shard.size, "verdict": shard.meta.verdict,
               "sim_time": result.sim_time_s, "wall": time.perf_counter() - start}
    del result, shard
    gc.collect()  # the diagram holds cycles through pydrake's keep-alive references
    return summary


def EpisodeShard(result, spec, task: dict) -> Shard:
    """The shard of a finished episode: samples every dt from its logs, with their labels."""
    logs = result.logs
    dt, horizon = task["dt"], task["horizon"]
    stride = int(round(dt / spec.logging.period))
    arrays = MakeSamples(logs["estimated_state"][:, :3], PlanarTruth(logs["true_pose"]),
                         logs["twist_command"], logs["imu"][:, 5], stride, horizon)
    rows = SampleRows(len(logs["t"]), stride, horizon)
    arrays.update(_RowArrays(logs, rows, spec, result.world))
    verdict = _Verdict(result)
    t_end, times = result.time_s, arrays["time"]
    arrays["stuck"] = np.full(len(rows), verdict == "stuck") & (
        times >= t_end - spec.failure.stuck_window - horizon * dt)
    arrays["flipped"] = np.full(len(rows), verdict == "flipped") & (
        times >= t_end - horizon * dt - 1.0)
    return Shard(_EpisodeMeta(result, spec, task, verdict, len(rows)), arrays)


def _RowArrays(logs: dict[str, np.ndarray], rows: np.ndarray, spec, world
               ) -> dict[str, np.ndarray]:
    """A shard's arrays read at the sample rows of the run's own logs: the observation (uint8),
    the estimate, the command, the true pose, the time, the ground under the robot and the
    collision label."""
    o = spec.observation
    observation = logs["observation"][rows].reshape(len(rows), o.channels, o.height, o.width)
    truth = PlanarTruth(logs["true_pose"][rows])
    return {"observation": np.clip(np.round(observation * 255.0), 0, 255).astype(np.uint8),
            "estimated_state": logs["estimated_state"][rows],
            "command": logs["twist_command"][rows], "true_pose": logs["true_pose"][rows],
            "time": logs["t"][rows],
            "terrain_type": np.asarray(world.terrain_map.type_index_at(
                truth[:, 0], truth[:, 1]), np.uint8).reshape(len(rows)),
            "collision": FootprintTouches(world.obstacles, truth)}


def _Verdict(result) -> str:
    return "goal" if result.reached_goal else (result.failure or "stopped")


def _EpisodeMeta(result, spec, task: dict, verdict: str, samples: int) -> ShardMeta:
    from nauts_drake import __version__

    return ShardMeta(policy=task["policy"], terrain=task["terrain"], episode=task["episode"],
                     seed=task["seed"], world_seed=spec.scenario.seed, dt=task["dt"],
                     horizon=task["horizon"],
                     terrain_types=list(result.world.terrain_map.type_names), verdict=verdict,
                     samples=samples, sim_time=result.sim_time_s, project_version=__version__,
                     overrides=task["overrides"], spec_yaml=task["spec_yaml"])


# --- DAgger's labels --------------------------------------------------------------------------


class DaggerLabeler:
    """The pause hook of a DAgger episode: at each labelled sample time t it forks the run, lets
    the demonstrator drive the fork T steps, and keeps the fork's sample at t (`labels`: t ->
    the `MakeSamples` arrays of that one sample)."""

    def __init__(self, dt: float, horizon: int, label_every: int, time_limit: float):
        self.dt, self.horizon = dt, horizon
        self.stride = int(round(dt / LOG_PERIOD))
        count = int(math.floor(time_limit / dt + 1e-9))
        # Not t = 0: a fork made before the run's first step differed from the run there
        # (measured: 0.03 m on the hindsight goal); the forks at t > 0 repeat the run bit for
        # bit, which a test checks.
        self.times = [k * dt for k in range(1, count, label_every)]
        self.labels: dict[float, dict[str, np.ndarray]] = {}

    def Pauses(self):
        from nauts_drake.run import Pauses

        return Pauses(self.times, self)

    def __call__(self, built, spec, context) -> None:
        from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

        from nauts_drake.policies.dagger import TeachFrom

        t = context.get_time()
        fork = context.Clone()
        TeachFrom(built.controller, fork)
        if built.sensors is not None and built.sensors.camera is not None:
            # The teacher reads no image, and the labels hold none (a sample's observation is
            # the run's own at t): the fork's frames would be rendered for nothing.
            camera = built.sensors.camera
            camera.HoldFrames(camera.GetMyMutableContextFromRoot(fork))
        simulator = Simulator(built.diagram, fork)
        config = copy.copy(spec.simulator)
        config.start_time = t  # ApplySimulatorConfig sets the context's time to it
        ApplySimulatorConfig(config, simulator)
        simulator.AdvanceTo(t + self.horizon * self.dt + 1e-6)
        logs = _UniqueTimes(_ForkLogs(built, fork, t - self.dt - 1e-6))
        rows = np.flatnonzero(np.abs(logs["t"] - t) < 1e-6)
        if len(rows) == 0:
            return
        first = max(int(rows[0]) - self.stride, 0)  # one step before t: the bumpiness window
        end = int(rows[0]) + self.horizon * self.stride + 1
        if end > len(logs["t"]):
            return
        window = slice(first, end)
        arrays = MakeSamples(logs["estimated_state"][window, :3],
                             PlanarTruth(logs["true_pose"][window]),
                             logs["twist_command"][window], logs["imu"][window, 5],
                             self.stride, self.horizon)
        k = (int(rows[0]) - first) // self.stride
        self.labels[round(t, 9)] = {key: value[k] for key, value in arrays.items()}


FORK_SIGNALS = ("estimated_state", "true_pose", "twist_command", "imu")
"""The logged signals a fork's targets are made of (`MakeSamples`' inputs)."""


def _ForkLogs(built, fork, since: float) -> dict[str, np.ndarray]:
    """`built.Logs(fork)` for `FORK_SIGNALS` only, from time `since` on: a fork's log holds the
    whole run before it, and copying all of it (the camera frames above all) at every label
    would cost in proportion to the episode's length."""
    logs: dict[str, np.ndarray] = {}
    for name in FORK_SIGNALS:
        log = built.loggers[name].FindLog(fork)
        times = log.sample_times()
        start = int(np.searchsorted(times, since))
        logs.setdefault("t", times[start:].copy())
        logs[name] = log.data()[:, start:].T.copy()
    size = min(len(v) for v in logs.values())
    return {key: value[:size] for key, value in logs.items()}


def _UniqueTimes(logs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The logs with one row per sample time (the first: a fork's simulator publishes the
    pause's row again when it starts)."""
    _, first = np.unique(np.round(logs["t"], 9), return_index=True)
    return {key: value[first] if len(value) == len(logs["t"]) else value
            for key, value in logs.items()}


def DaggerShard(result, spec, task: dict, labels: dict[float, dict[str, np.ndarray]]
                ) -> Shard:
    """The shard of a DAgger episode: one sample per label whose time has a full horizon inside
    the episode (as a demonstration's samples do), its observation, estimate, command, pose and
    ground the run's own at that time, its targets the fork's."""
    logs = _UniqueTimes(result.logs)
    dt, horizon = task["dt"], task["horizon"]
    last = logs["t"][-1] - horizon * dt + 1e-6
    times = sorted(t for t in labels if t <= last)
    rows = np.asarray([int(np.flatnonzero(np.abs(logs["t"] - t) < 1e-6)[0]) for t in times],
                      dtype=int)
    # No labels: MakeSamples of no rows gives the targets' empty arrays in their shapes.
    arrays = ({key: np.stack([labels[t][key] for t in times]) for key in labels[times[0]]}
              if times else MakeSamples(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 2)),
                                        np.zeros(0), 1, horizon))
    arrays.update(_RowArrays(logs, rows, spec, result.world))
    arrays["stuck"] = np.zeros(len(rows), bool)
    arrays["flipped"] = np.zeros(len(rows), bool)
    return Shard(_EpisodeMeta(result, spec, task, _Verdict(result), len(rows)), arrays)


# --- The collection --------------------------------------------------------------------------


class CollectionError(UserInputError):
    """Settings or an output folder that a collection cannot use (the message says why)."""


@dc.dataclass
class CollectReport:
    samples: dict[str, int]
    episodes: dict[str, int]
    wall_s: float
    sim_s: float
    failed: list[str]


def Collect(policies: list[str], terrains: list[str], samples: int, out: str | Path,
            seed: int = 0, workers: int = 1, executor: str = "local", address: str | None = None,
            resume: bool = False, dt: float = 0.2, horizon: int = 9, progress: bool = True,
            command: str = "", overrides: tuple[str, ...] = (), bearing: str = "full",
            dagger: DaggerSettings | None = None, teacher_sight: str = "all") -> CollectReport:
    """Collects at least `samples` samples per policy (see the module docstring). `overrides`
    change every episode's spec (e.g. `plant.time_step=0.01`); a resumed collection must
    use the same ones, and the same `bearing` draw, `dagger` settings and `teacher_sight`
    (the demonstrators' `Avoidance.sight`)."""
    with OutputFolder(out, "collection", command):
        return _Collect(policies, terrains, samples, out, seed, workers, executor, address, resume,
                        dt, horizon, progress, command, overrides, bearing, dagger,
                        teacher_sight)


def _Collect(policies: list[str], terrains: list[str], samples: int, out: str | Path,
             seed: int = 0, workers: int = 1, executor: str = "local", address: str | None = None,
             resume: bool = False, dt: float = 0.2, horizon: int = 9, progress: bool = True,
             command: str = "", overrides: tuple[str, ...] = (), bearing: str = "full",
             dagger: DaggerSettings | None = None, teacher_sight: str = "all") -> CollectReport:
    """`Collect` inside its folder's lock."""
    import nauts_drake.spec.diagram  # noqa: F401  (registers the blocks: tags resolve)

    tags = [EntryFromTag("controller", p).tag for p in policies]
    for tag, name in zip(tags, policies, strict=True):
        if not (EntryFromTag("controller", tag).privileged or tag in EXPLORERS):
            raise CollectionError(f"--policy {name}: {tag} is not a demonstrator (nor an "
                                  f"explorer: {', '.join(EXPLORERS)})")
    CheckTerrains(terrains, dagger is not None)
    for argument, ok, rule in ((f"--samples {samples}", samples >= 1, ">= 1"),
                               (f"--horizon {horizon}", horizon >= 1, ">= 1"),
                               (f"--dt {dt}", dt > 0, "positive")):
        if not ok:
            raise CollectionError(f"{argument}: must be {rule}")
    if abs(dt / LOG_PERIOD - round(dt / LOG_PERIOD)) > 1e-9:
        raise CollectionError(f"--dt {dt}: must be a multiple of {LOG_PERIOD} s")
    if teacher_sight not in SIGHTS:
        raise CollectionError(f"--teacher-sight {teacher_sight}: one of {', '.join(SIGHTS)}")
    overrides = tuple(overrides)
    if dagger is not None:
        CheckLearners(dagger, tags, dt, horizon, terrains[0])
    # Bad overrides fail here, before any work (SpecError names the field).
    EpisodeSpecYaml(PlanEpisode(tags[0], tuple(terrains), 0, seed, bearing), dt, overrides,
                    dagger, teacher_sight)
    out = Path(out)
    existing = sorted(out.glob("*/*.npz")) if out.exists() else []
    if existing and not resume:
        raise CollectionError(f"--out {out}: already holds {len(existing)} shards; pass "
                              "--resume to continue that collection, or another folder")
    settings = {"policies": tags, "terrains": list(terrains), "samples_per_policy": samples,
                "seed": seed, "dt": dt, "horizon": horizon, "overrides": list(overrides),
                "bearing": bearing,
                "teacher_sight": teacher_sight,
                **({"dagger": {"learner": str(Path(dagger.learner).resolve()),
                               "beta": dagger.beta, "label_every": dagger.label_every}}
                   if dagger is not None else {})}
    if resume:
        _CheckResumedSettings(out / "collection.json", settings)
        RemoveStaleTemps(out)
    terrain_tuple = tuple(terrains)
    done: dict[str, dict[int, int]] = {tag: {} for tag in tags}  # policy -> episode -> samples
    for tag in tags:
        for path in sorted((out / tag).glob("*_e*.npz")):
            try:
                meta = ReadShardMeta(path)
            except ShardError:
                path.unlink()  # a corrupt shard (cannot happen with atomic writes; be safe)
                continue
            if (meta.seed, meta.dt, meta.horizon) != (seed, dt, horizon):
                raise CollectionError(f"{path}: collected with seed {meta.seed}, dt {meta.dt}, "
                                      f"T {meta.horizon}; this run asks for {seed}, {dt}, "
                                      f"{horizon}")
            if meta.overrides != settings["overrides"]:
                raise CollectionError(f"{path}: collected with --set {meta.overrides or '(none)'}"
                                      f"; this run asks for {settings['overrides'] or '(none)'}")
            done[tag][meta.episode] = meta.samples

    def prefix(tag: str) -> tuple[int, int]:
        """(episodes in the shortest prefix reaching `samples`, its samples) -- or, while the
        prefix has a gap or is short, (-1, samples of the contiguous prefix)."""
        total, k = 0, 0
        while k in done[tag]:
            total += done[tag][k]
            k += 1
            if total >= samples:
                return k, total
        return -1, total

    runner = Executor(executor, workers, address)  # checks the worker count
    # The settings go down before any work, so that a resume knows what it continues.
    out.mkdir(parents=True, exist_ok=True)
    AtomicWriteText(out / "collection.json", json.dumps(
        {**settings, "command": command, "complete": False}, indent=2) + "\n")
    bar = ProgressBar(samples * len(tags), "sample", progress,
                      initial=sum(prefix(t)[1] for t in tags))
    start, sim_total, failed = time.perf_counter(), 0.0, []
    try:
        while True:
            tasks = [EpisodeTask(tag, terrain_tuple, k, seed, dt, horizon, out, overrides, bearing,
                                 dagger, teacher_sight)
                     for tag in tags for k in _NextEpisodes(done[tag], samples, workers,
                                                            len(tags), prefix(tag)[0] >= 0)]
            if not tasks:
                break
            for k, result in runner.Map(RunEpisode, tasks):
                task = tasks[k]
                if "error" in result:
                    failed.append(f"{task['policy']} episode {task['episode']}: "
                                  f"{result['error']}")
                    if len(failed) > 3 * len(tags) + 10:
                        raise CollectionError("too many failed episodes: " + failed[-1])
                    done[task["policy"]][task["episode"]] = 0
                    continue
                done[task["policy"]][task["episode"]] = result["samples"]
                sim_total += result["sim_time"]
                bar.SetTo(sum(min(prefix(t)[1], samples) if prefix(t)[0] < 0 else samples
                            for t in tags), f"{task['policy']} e{task['episode']} "
                            f"{task['terrain']}: {result['verdict']}")
    finally:
        bar.Close()
    episodes = {}
    for tag in tags:  # episodes past each prefix are not part of the dataset
        count, _ = prefix(tag)
        episodes[tag] = count
        for path in (out / tag).glob("*_e*.npz"):
            if int(path.stem.rsplit("_e", 1)[1]) >= count:
                path.unlink()
    report = CollectReport(samples={t: prefix(t)[1] for t in tags}, episodes=episodes,
                           wall_s=time.perf_counter() - start, sim_s=sim_total, failed=failed)
    AtomicWriteText(out / "collection.json", json.dumps({
        **settings, "command": command, "complete": True,
        "samples": report.samples, "episodes": report.episodes}, indent=2) + "\n")
    return report


def CheckTerrains(terrains: list[str], dagger: bool) -> None:
    """Each terrain a scenario in diagrams/; for DAgger, a training one (the others stay unseen,
    as in the paper). CollectionError naming the terrain otherwise."""
    for terrain in terrains:
        if not (DIAGRAMS / f"{terrain}.yaml").exists():
            raise CollectionError(f"--terrain {terrain}: no diagrams/{terrain}.yaml (training "
                                  f"terrains: {', '.join(TRAINING_SCENARIOS)})")
    unseen = [t for t in terrains if t not in TRAINING_SCENARIOS] if dagger else []
    if unseen:
        raise CollectionError(f"--terrain {' '.join(unseen)}: DAgger drives only on the "
                              f"training terrains ({', '.join(TRAINING_SCENARIOS)}); the "
                              "others stay unseen, as in the paper")


def CheckLearners(dagger: DaggerSettings, tags: list[str], dt: float, horizon: int,
                  terrain: str) -> None:
    """Refuses, before any episode, a DAgger collection whose learner files are missing,
    unreadable, of another policy, or of another horizon, step or observation size than the
    collection's (naming the file)."""
    from nauts_drake.prediction.features import ObservationShape
    from nauts_drake.prediction.model_file import ReadModelFile
    from nauts_drake.spec.diagram import LoadDiagramSpec

    if not (0.0 <= dagger.beta <= 1.0):
        raise CollectionError(f"--beta {dagger.beta}: must lie in [0, 1]")
    if dagger.label_every < 1:
        raise CollectionError(f"--label-every {dagger.label_every}: must be >= 1")
    o = LoadDiagramSpec(DIAGRAMS / f"{terrain}.yaml").observation
    for tag in tags:
        if tag not in DAGGER_TEACHERS:
            raise CollectionError(f"--policy {tag}: DAgger needs a demonstrator as the teacher "
                                  f"({', '.join(DAGGER_TEACHERS)})")
        path = dagger.LearnerFile(tag)
        if not path.exists():
            raise CollectionError(f"--learner {dagger.learner}: no {path.name} ({tag}'s model)")
        model = ReadModelFile(path)  # a corrupt file raises ModelFileError naming it
        shape = ObservationShape(model.header, model.arrays["inducing_observations"].shape[1:])
        problems = [f"{what} {theirs} (the collection's: {ours})" for what, theirs, ours in (
            ("policy", model.header["policy"], tag), ("horizon T", model.horizon, horizon),
            ("dt", float(model.header["dt"]), dt),
            ("observation", shape, (o.channels, o.height, o.width))) if (
                not math.isclose(theirs, ours) if what == "dt" else theirs != ours)]
        if problems:
            raise CollectionError(f"{path}: a learner of " + ", ".join(problems))


def _CheckResumedSettings(path: Path, settings: dict) -> None:
    """Refuses a resume whose settings differ from those the folder's collection recorded
    (its `collection.json`), naming each difference, and one that asks for fewer samples
    than were collected (the prefix rule would delete episodes of that dataset). A folder
    without the record (written before it existed) is checked shard by shard only."""
    if not path.exists():
        return
    try:
        recorded = json.loads(path.read_text())
    except (OSError, ValueError) as error:
        raise CollectionError(f"{path}: unreadable ({error}); cannot tell what this folder "
                              "collected, so it is not resumed") from None
    recorded.setdefault("overrides", [])
    recorded.setdefault("bearing", "narrow")  # the only draw before the setting existed
    recorded.setdefault("teacher_sight", "all")
    settings = {"teacher_sight": "all", **settings}
    names = {"policies": "--policy", "terrains": "--terrain", "seed": "--seed", "dt": "--dt",
             "horizon": "--horizon", "overrides": "--set", "bearing": "--bearing",
             "dagger": "--learner/--beta/--label-every", "teacher_sight": "--teacher-sight"}
    differences = [f"{flag} {recorded.get(key)} there, {settings.get(key)} here"
                   for key, flag in names.items() if recorded.get(key) != settings.get(key)]
    if differences:
        raise CollectionError(f"--resume: {path.parent} was collected with other settings ("
                              + "; ".join(differences) + "); pass the same, or another --out")
    if settings["samples_per_policy"] < recorded.get("samples_per_policy", 0):
        raise CollectionError(
            f"--samples {settings['samples_per_policy']}: {path.parent} was collected with "
            f"--samples {recorded['samples_per_policy']}; resuming with fewer would delete "
            "episodes of that dataset (pass at least as many, or copy the shards you want "
            "with `nauts-drake data merge`)")


def _NextEpisodes(done: dict[int, int], samples: int, workers: int, policies: int,
                  complete: bool) -> list[int]:
    """The next batch of episode indices of one policy: the lowest ones not yet done, enough
    to fill the samples still wanted at the mean samples per episode so far (and to keep the
    workers busy)."""
    if complete:
        return []
    per_episode = float(np.mean(list(done.values()))) if done else 120.0
    need = samples - sum(done.values())
    wanted = max(1, math.ceil(need / max(per_episode, 1.0)), math.ceil(workers / policies))
    batch, k = [], 0
    while len(batch) < wanted:
        if k not in done:
            batch.append(k)
        k += 1
    return batch


def EpisodeTask(tag: str, terrains: tuple[str, ...], episode: int, seed: int, dt: float,
                horizon: int, out: Path, overrides: tuple[str, ...] = (),
                bearing: str = "full", dagger: DaggerSettings | None = None,
                teacher_sight: str = "all") -> dict:
    """The worker's task for one episode (`RunEpisode`): the spec as YAML, where to write."""
    plan = PlanEpisode(tag, terrains, episode, seed, bearing)
    return {"policy": tag, "terrain": plan.terrain, "episode": episode, "seed": seed,
            "dt": dt, "horizon": horizon, "overrides": list(overrides),
            "label_every": dagger.label_every if dagger is not None else 0,
            "spec_yaml": EpisodeSpecYaml(plan, dt, overrides, dagger, teacher_sight),
            "path": str(out / tag / plan.file_name)}
