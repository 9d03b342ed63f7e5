"""Training data: samples with hindsight goals, the shard format, datasets, the collector."""

from __future__ import annotations

import dataclasses as dc
import json
import zipfile
from pathlib import Path

import numpy as np
import pytest

from nauts_drake.data.dataset import LoadPolicySamples, SplitEpisodes, Summarize, WriteSplit
from nauts_drake.data.samples import MakeSamples, RelativePoses, SampleRows
from nauts_drake.data.shards import ARRAYS, ReadShard, Shard, ShardError, ShardMeta, WriteShard


def _Arc(rows: int, dt: float = 0.05) -> np.ndarray:
    """[x, y, yaw] of a robot on a circle of radius 5 m at 1 m/s, starting at yaw 0.3."""
    t = np.arange(rows) * dt
    heading = 0.3 + t / 5.0
    x = 2.0 + 5.0 * (np.sin(heading) - np.sin(0.3))
    y = -1.0 - 5.0 * (np.cos(heading) - np.cos(0.3))
    return np.stack([x, y, heading], axis=1)


def test_hindsight_goal_is_the_displacement_reached_at_t_plus_T():
    poses = _Arc(200)
    command = np.stack([np.full(200, 1.0), np.arange(200) * 0.01], axis=1)
    stride, horizon = 4, 9
    samples = MakeSamples(poses, poses, command, np.zeros(200), stride, horizon)
    rows = SampleRows(200, stride, horizon)
    assert len(samples["goal"]) == len(rows) == (199 // stride) - horizon + 1
    for k in (0, 7, len(rows) - 1):
        r = rows[k]
        later = poses[r + stride * horizon]
        c, s = np.cos(poses[r, 2]), np.sin(poses[r, 2])
        d = later[:2] - poses[r, :2]
        expected = [c * d[0] + s * d[1], -s * d[0] + c * d[1]]  # in the robot frame at t
        np.testing.assert_allclose(samples["goal"][k], expected, atol=1e-12)
        np.testing.assert_allclose(samples["states"][k, -1, :2], expected, atol=1e-12)
        # On a circle the chord of arc length L makes dyaw = L / R.
        assert samples["states"][k, -1, 2] == pytest.approx(stride * horizon * 0.05 / 5.0)
        np.testing.assert_array_equal(samples["actions"][k], command[r + stride * np.arange(
            1, horizon + 1)])
    # Turning left on the circle: the reached point lies ahead and to the left.
    assert np.all(samples["goal"][:, 0] > 0) and np.all(samples["goal"][:, 1] > 0)


def test_relative_poses_wrap_the_heading():
    out = RelativePoses(np.array([0.0, 0.0, 3.0]), np.array([[1.0, 0.0, -3.0]]))
    assert out[0, 2] == pytest.approx(2 * np.pi - 6.0)


def _Shard(size: int = 12, episode: int = 0, terrain: str = "concrete",
           policy: str = "MaxSpeed") -> Shard:
    rng = np.random.default_rng(episode)
    dims = {"S": size, "T": 9, "C": 4, "H": 24, "W": 32}
    arrays = {}
    for key, (shape, dtype) in ARRAYS.items():
        real = tuple(dims[d] if isinstance(d, str) else d for d in shape)
        arrays[key] = (rng.integers(0, 255, real) if dtype == "uint8" else
                       rng.random(real) > 0.5 if dtype == "bool" else
                       rng.standard_normal(real)).astype(dtype)
    arrays["terrain_type"][:] = 0
    meta = ShardMeta(policy=policy, terrain=terrain, episode=episode, seed=0, world_seed=5,
                     dt=0.2, horizon=9, terrain_types=["concrete"], verdict="goal",
                     samples=size, sim_time=size * 0.2 + 1.8, project_version="test",
                     spec_yaml="{}")
    return Shard(meta, arrays)


def test_shard_round_trips(tmp_path):
    shard = _Shard()
    WriteShard(tmp_path / "a.npz", shard)
    back = ReadShard(tmp_path / "a.npz")
    assert back.meta == shard.meta
    for key in ARRAYS:
        np.testing.assert_array_equal(back.arrays[key], shard.arrays[key])
        assert back.arrays[key].dtype == np.dtype(ARRAYS[key][1])


def test_truncated_corrupt_and_foreign_shards_name_the_file(tmp_path):
    good = tmp_path / "good.npz"
    WriteShard(good, _Shard())
    data = good.read_bytes()
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(data[: len(data) // 2])
    with pytest.raises(ShardError, match=r"truncated\.npz: not a shard"):
        ReadShard(truncated)
    foreign = tmp_path / "foreign.npz"
    np.savez(foreign, x=np.zeros(3))
    with pytest.raises(ShardError, match=r"foreign\.npz: not a nauts-drake-shard file"):
        ReadShard(foreign)
    newer = tmp_path / "newer.npz"
    meta = dc.asdict(_Shard().meta) | {"version": 99}
    np.savez(newer, meta=np.array(json.dumps(meta)), **_Shard().arrays)
    with pytest.raises(ShardError, match=r"newer\.npz: shard format version 99"):
        ReadShard(newer)
    missing = tmp_path / "missing.npz"
    arrays = dict(_Shard().arrays)
    del arrays["goal"]
    np.savez(missing, meta=np.array(json.dumps(dc.asdict(_Shard().meta))), **arrays)
    with pytest.raises(ShardError, match=r"missing\.npz: not a complete shard"):
        ReadShard(missing)
    with pytest.raises(ShardError, match=r"nope\.npz: no such shard"):
        ReadShard(tmp_path / "nope.npz")
    assert zipfile.is_zipfile(good)


def test_split_is_by_episode_and_loads(tmp_path):
    for episode in range(10):
        terrain = "concrete" if episode % 2 else "gravel"
        WriteShard(tmp_path / "MaxSpeed" / f"{terrain}_e{episode:05d}.npz",
                   _Shard(size=5 + episode, episode=episode, terrain=terrain))
    metas = [ReadShard(p).meta for p in sorted(tmp_path.glob("*/*.npz"))]
    held = SplitEpisodes(metas, 0.2, seed=3)["MaxSpeed"]
    assert {h.split("/")[0] for h in held} == {"concrete", "gravel"}  # every terrain held out
    WriteSplit(tmp_path, 0.2, seed=3)
    train = LoadPolicySamples(tmp_path, "MaxSpeed", "train")
    validation = LoadPolicySamples(tmp_path, "MaxSpeed", "validation")
    assert not set(train["episode"]) & set(validation["episode"])
    assert len(train["goal"]) + len(validation["goal"]) == sum(5 + e for e in range(10))
    summary = Summarize([tmp_path])
    assert summary.episodes[("MaxSpeed", "concrete")] == 5


def test_collector_overrides_are_checked_before_work_and_on_resume(tmp_path):
    """`collect --set`: a bad field fails before any episode runs, naming the field; a resume
    with other overrides than the shards' is refused (the dataset would mix two physics)."""
    from nauts_drake.jobs.collect import Collect, CollectionError, EpisodeTask
    from nauts_drake.spec.yaml_document import SpecError

    kwargs = dict(policies=["max_speed"], terrains=["concrete"], samples=10, seed=0,
                  progress=False)
    with pytest.raises(SpecError, match="plant.time_stepp"):
        Collect(out=tmp_path / "bad", overrides=("plant.time_stepp=0.01",), **kwargs)
    assert not (tmp_path / "bad").exists()

    task = EpisodeTask("MaxSpeed", ("concrete",), 0, 0, 0.2, 9, tmp_path / "d",
                       ("plant.time_step=0.01",))
    assert "time_step: 0.01" in task["spec_yaml"]
    shard = _Shard(episode=0)
    shard = Shard(dc.replace(shard.meta, overrides=["plant.time_step=0.01"]), shard.arrays)
    WriteShard(tmp_path / "d" / "MaxSpeed" / "concrete_e00000.npz", shard)
    with pytest.raises(CollectionError, match="plant.time_step=0.01"):
        Collect(out=tmp_path / "d", resume=True, **kwargs)
    # Shards written before the field existed read as "no overrides".
    assert ShardMeta(**{k: v for k, v in dc.asdict(_Shard().meta).items()
                        if k != "overrides"}).overrides == []


def test_collector_resume_refuses_other_settings_and_never_shrinks_a_dataset(tmp_path):
    """`collect --resume` continues only the collection its folder recorded: other terrains,
    seed or --set are refused with the difference named, fewer --samples than recorded is
    refused (the prefix rule would delete episodes), and nothing in the folder changes."""
    from nauts_drake.jobs.collect import Collect, CollectionError
    from nauts_drake.jobs.folders import FolderError

    out = tmp_path / "d"
    WriteShard(out / "MaxSpeed" / "concrete_e00000.npz", _Shard(episode=0))
    record = {"policies": ["MaxSpeed"], "terrains": ["concrete"], "samples_per_policy": 200,
              "seed": 0, "dt": 0.2, "horizon": 9, "bearing": "full", "command": "x",
              "complete": False}
    (out / "collection.json").write_text(json.dumps(record))
    before = {p: p.read_bytes() for p in sorted(out.rglob("*")) if p.is_file()}
    kwargs = dict(policies=["max_speed"], seed=0, progress=False, resume=True, out=out)
    with pytest.raises(CollectionError, match=r"--terrain \['concrete'\] there, \['gravel'\]"):
        Collect(terrains=["gravel"], samples=200, **kwargs)
    with pytest.raises(CollectionError, match="--set"):
        Collect(terrains=["concrete"], samples=200, overrides=("plant.time_step=0.01",),
                **kwargs)
    with pytest.raises(CollectionError, match="--samples 30: .* --samples 200; resuming with "
                       "fewer would delete"):
        Collect(terrains=["concrete"], samples=30, **kwargs)
    assert {p: p.read_bytes() for p in sorted(out.rglob("*")) if p.is_file()} == before
    (tmp_path / "file").write_text("")
    with pytest.raises(FolderError, match="is a file"):  # the jobs' shared folder check
        Collect(terrains=["concrete"], samples=10, policies=["max_speed"], progress=False,
                out=tmp_path / "file")


@pytest.mark.slow
def test_collector_resumes_to_the_same_dataset(tmp_path, monkeypatch):
    """A collection killed after its first episode, then resumed, equals an uninterrupted one
    with the same seed; its shards hold real driving."""
    import nauts_drake.jobs.collect as collect

    # narrow: the goal ahead from the start, so that every command is a fast one (below)
    kwargs = dict(policies=["max_speed"], terrains=["concrete"], samples=100, seed=4,
                  progress=False, bearing="narrow")
    collect.Collect(out=tmp_path / "whole", **kwargs)

    real_run = collect.RunEpisode
    calls = []

    def dies_on_the_second_episode(task):
        calls.append(task["episode"])
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real_run(task)

    monkeypatch.setattr(collect, "RunEpisode", dies_on_the_second_episode)
    with pytest.raises(KeyboardInterrupt):
        collect.Collect(out=tmp_path / "resumed", **kwargs)
    assert len(list((tmp_path / "resumed").glob("*/*.npz"))) == 1
    monkeypatch.setattr(collect, "RunEpisode", real_run)
    with pytest.raises(collect.CollectionError, match="--resume"):
        collect.Collect(out=tmp_path / "resumed", **kwargs)
    collect.Collect(out=tmp_path / "resumed", resume=True, **kwargs)

    whole = sorted((tmp_path / "whole").glob("*/*.npz"))
    resumed = sorted((tmp_path / "resumed").glob("*/*.npz"))
    assert [p.name for p in whole] == [p.name for p in resumed] and len(whole) >= 2
    for a, b in zip(whole, resumed, strict=True):
        sa, sb = ReadShard(a), ReadShard(b)
        assert sa.meta == sb.meta
        for key in ARRAYS:
            np.testing.assert_array_equal(sa.arrays[key], sb.arrays[key])
    shard = ReadShard(whole[0])
    assert shard.meta.verdict == "goal" and shard.meta.policy == "MaxSpeed"
    assert np.all(shard.arrays["actions"][:, :, 0] > 0.5)  # max speed drives fast
    assert shard.arrays["observation"].std() > 5  # a real camera image, not zeros
    np.testing.assert_allclose(shard.arrays["goal"], shard.arrays["states"][:, -1, :2])
    # The EKF's displacement agrees with the truth to within its error.
    error = np.abs(shard.arrays["states"][:, -1, :2] - shard.arrays["true_states"][:, -1, :2])
    assert np.median(error) < 0.3
    assert sum(ReadShard(p).meta.samples for p in whole) >= 100
    manifest = json.loads((tmp_path / "whole" / "collection.json").read_text())
    assert manifest["samples"]["MaxSpeed"] >= 100


def _FlipOneByte(path: Path) -> None:
    """Flips a byte inside the observation array's stored data (a bit rot the CRC catches)."""
    data = bytearray(path.read_bytes())
    at = data.find(b"observation.npy") + 400
    data[at] ^= 0xFF
    path.write_bytes(bytes(data))


def test_datasets_name_a_corrupt_shard_and_refuse_mixed_horizons(tmp_path):
    """`data summary` / `split` / `train` read every shard whole and refuse one kind of sample
    mixed with another (horizon T, step dt, observation shape), naming both files; `merge`
    checks everything before the first copy and refuses --out a file."""
    from nauts_drake.data.dataset import DatasetError, Merge
    from nauts_drake.jobs.train import TrainError, TrainPolicies

    rotten = tmp_path / "rotten"
    for episode in range(3):
        WriteShard(rotten / "MaxSpeed" / f"concrete_e{episode:05d}.npz", _Shard(episode=episode))
    _FlipOneByte(rotten / "MaxSpeed" / "concrete_e00001.npz")
    for check in (lambda: Summarize([rotten]), lambda: WriteSplit(rotten, 0.2, 0)):
        with pytest.raises(ShardError, match=r"concrete_e00001\.npz: corrupted shard"):
            check()
    mixed = tmp_path / "mixed"
    WriteShard(mixed / "MaxSpeed" / "concrete_e00000.npz", _Shard(episode=0))
    other = _Shard(episode=1)
    other = Shard(dc.replace(other.meta, horizon=5), {
        k: (v[:, :5] if k in ("actions", "states", "true_states") else v)
        for k, v in other.arrays.items()})
    WriteShard(mixed / "MaxSpeed" / "concrete_e00001.npz", other)
    for check in (lambda: Summarize([mixed]), lambda: WriteSplit(mixed, 0.2, 0),
                  lambda: LoadPolicySamples(mixed, "MaxSpeed")):
        with pytest.raises(DatasetError, match=r"e00001\.npz: horizon T 5.*e00000\.npz has T 9"):
            check()
    # Merge: a clash found after some shards would have been copied leaves --out untouched.
    a, b, out = tmp_path / "a", tmp_path / "b", tmp_path / "out"
    WriteShard(a / "MaxSpeed" / "concrete_e00000.npz", _Shard(episode=0))
    WriteShard(b / "MaxSpeed" / "concrete_e00001.npz", _Shard(episode=1))
    WriteShard(b / "MaxSpeed" / "concrete_e00000.npz", _Shard(episode=7))  # same name, other
    with pytest.raises(DatasetError, match="holds a different shard of the same name"):
        Merge([a, b], out)
    assert not list(out.rglob("*.npz"))
    (tmp_path / "file").write_text("")
    with pytest.raises(DatasetError, match="is a file"):
        Merge([a], tmp_path / "file")
    assert Merge([a], out) == 1 and Merge([a], out) == 0
    # Training bounds are checked before any data is read or any step is taken.
    for steps, inducing, words in ((0, 8, "--steps 0"), (5, 0, "--inducing 0"),
                                   (5, 100000, "--inducing 100000")):
        with pytest.raises(TrainError, match=words):
            TrainPolicies(a, ["max_speed"], tmp_path / "models", "adam", steps, inducing, 0,
                          progress=False)
    two = tmp_path / "two"
    for episode in range(2):
        WriteShard(two / "MaxSpeed" / f"concrete_e{episode:05d}.npz", _Shard(episode=episode))
    WriteSplit(two, 0.5, 0)
    with pytest.raises(TrainError, match="more than the 12 training samples"):
        TrainPolicies(two, ["max_speed"], tmp_path / "models", "adam", 5, 64, 0,
                      progress=False)
    with pytest.raises(TrainError, match="--features: observation feature 'edges': one of"):
        TrainPolicies(two, ["max_speed"], tmp_path / "models", "adam", 5, 8, 0,
                      progress=False, features=["edges"])
    assert not (tmp_path / "models").exists()


def test_export_in_lerobot_layout_reads_back_as_the_shards(tmp_path):
    import io as bytes_io
    import json

    from PIL import Image

    from nauts_drake.data.lerobot_export import DATA_PATH, ExportLeRobot

    pq = pytest.importorskip("pyarrow.parquet")
    source = tmp_path / "demos"
    shards = {("MaxSpeed", 0): _Shard(12, 0, policy="MaxSpeed"),
              ("MinSteering", 1): _Shard(7, 1, terrain="gravel", policy="MinSteering")}
    for (policy, episode), shard in shards.items():
        shard.arrays["time"] = (0.2 * np.arange(len(shard.arrays["time"])) + 3.0).astype(
            np.float32)
        WriteShard(source / policy / f"{shard.meta.terrain}_e{episode:05d}.npz", shard)
    info = ExportLeRobot(source, tmp_path / "lerobot")
    out = tmp_path / "lerobot"
    # The layout's own rules: the totals, the path template, a feature for every column.
    assert (info["codebase_version"], info["fps"], info["total_episodes"],
            info["total_frames"], info["total_tasks"]) == ("v2.1", 5.0, 2, 19, 2)
    assert json.loads((out / "meta" / "info.json").read_text()) == info
    tasks = [json.loads(line) for line in (out / "meta/tasks.jsonl").read_text().splitlines()]
    episodes = [json.loads(line) for line in
                (out / "meta/episodes.jsonl").read_text().splitlines()]
    assert [t["task"] for t in tasks] == ["drive to the goal, MaxSpeed style",
                                          "drive to the goal, MinSteering style"]
    assert [e["length"] for e in episodes] == [12, 7]
    index = 0
    for episode, ((policy, _), shard) in enumerate(shards.items()):
        table = pq.read_table(out / DATA_PATH.format(episode_chunk=0, episode_index=episode))
        assert set(table.column_names) == set(info["features"])
        rows = table.to_pydict()
        a = shard.arrays
        np.testing.assert_allclose(rows["observation.state"], a["estimated_state"], rtol=1e-6)
        np.testing.assert_allclose(rows["action"], a["actions"][:, 0], rtol=1e-6)
        np.testing.assert_allclose(rows["timestamp"], 0.2 * np.arange(len(a["time"])),
                                   atol=1e-5)
        assert rows["index"] == list(range(index, index + len(a["time"])))
        assert set(rows["task_index"]) == {[t["task"] for t in tasks].index(
            f"drive to the goal, {policy} style")}
        assert rows["next.done"][-1] and not any(rows["next.done"][:-1])
        image = np.asarray(Image.open(bytes_io.BytesIO(
            rows["observation.images.camera"][3]["bytes"])))
        np.testing.assert_array_equal(image, np.moveaxis(a["observation"][3, :3], 0, -1))
        depth = np.asarray(Image.open(bytes_io.BytesIO(
            rows["observation.images.depth"][3]["bytes"])))
        np.testing.assert_array_equal(depth, a["observation"][3, 3])
        index += len(a["time"])
    with pytest.raises(ValueError, match="already holds"):
        ExportLeRobot(source, out)
