"""The `nauts-drake` command, the recording export and the diagram graph."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys

import numpy as np
import pytest
from matplotlib.image import imread
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.framework import DiagramBuilder

import nauts_drake.io as io_module
from nauts_drake.cli import main
from nauts_drake.recording import MeshcatRecorder
from nauts_drake.run import SUMMARY_KEYS
from nauts_drake.spec.run import RecordingConfig
from tests.conftest import DIAGRAMS, REPO, HeadlessChromium


def _last_json(text: str) -> dict:
    return json.loads(text.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def recorded_run(tmp_path_factory):
    """One CLI run of flat_goto with every output file."""
    out = tmp_path_factory.mktemp("cli")
    files = {k: out / f"flat.{k}" for k in ("html", "npz", "svg")}
    proc = subprocess.run(
        [sys.executable, "-m", "nauts_drake.cli", "simulate", str(DIAGRAMS / "flat_goto.yaml"),
         "--duration", "4", "--record", str(files["html"]), "--logs", str(files["npz"]),
         "--graph", str(files["svg"])],
        capture_output=True, text=True, cwd=REPO, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return proc, files


def test_simulate_prints_one_json_summary_last(recorded_run):
    proc, _ = recorded_run
    summary = _last_json(proc.stdout)
    assert list(summary) == list(SUMMARY_KEYS)
    assert summary["sim_time_s"] == pytest.approx(4.0, abs=0.06)
    # Stopped by --duration before the goal: not a failure (FR must not count it).
    assert summary["failure"] is None and summary["stopped"] == "duration"
    assert not summary["reached_goal"]
    assert summary["distance_m"] > 1.5
    assert summary["diagram"].endswith("flat_goto.yaml") and summary["seed"] == 0
    assert (summary["controller"], summary["estimator"]) == ("GoToGoal", "Ekf")
    assert summary["privileged"] is False
    assert "t =" in proc.stderr  # progress goes to stderr
    assert "Meshcat listening" not in proc.stderr  # Drake's INFO lines only with --verbose


def test_logs_hold_the_contract_signals(recorded_run):
    _, files = recorded_run
    logs = np.load(files["npz"])
    assert {"t", "true_pose", "estimated_state", "twist_command"} <= set(logs.files)
    k = len(logs["t"])
    assert logs["true_pose"].shape == (k, 6)
    assert logs["estimated_state"].shape == (k, 5)
    assert logs["twist_command"].shape == (k, 2)
    assert np.all(np.abs(logs["twist_command"][:, 0]) <= 1.0)


def test_recording_is_self_contained(recorded_run):
    _, files = recorded_run
    html = files["html"].read_text()
    assert "<script" in html
    # Nothing fetched from the network: no src/href to a remote URL in any quoting.
    remote = re.findall(r"""<(?:script|link|img|iframe)\b[^>]*\b(?:src|href)\s*=\s*["']?"""
                        r"""(?:https?:)?//""", html, flags=re.IGNORECASE)
    assert remote == []


def test_graph_export_names_the_blocks(recorded_run):
    _, files = recorded_run
    dot = files["svg"].with_suffix(".dot").read_text()
    for block in ("controller", "skid_steer_driver", "ekf", "imu", "gps", "plant"):
        assert block in dot
    if shutil.which("dot"):
        assert files["svg"].read_text().lstrip().startswith(("<?xml", "<svg"))
    else:  # no Graphviz: the run still succeeds; only the .dot is written
        assert not files["svg"].exists()


def test_controller_flag_swaps_the_block(capsys):
    code = main(["simulate", str(DIAGRAMS / "flat_goto.yaml"), "--controller", "scriptedtwist",
                 "--duration", "3", "--quiet"])
    assert code == 0
    scripted = _last_json(capsys.readouterr().out)
    main(["simulate", str(DIAGRAMS / "flat_goto.yaml"), "--duration", "3", "--quiet"])
    pursuit = _last_json(capsys.readouterr().out)
    assert scripted["distance_m"] != pytest.approx(pursuit["distance_m"], abs=0.05)


def test_bad_spec_exits_2_naming_the_field(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("controller: !GoToGoal\n  cruise_speed: fast\n")
    assert main(["simulate", str(bad), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "bad.yaml:2" in err and "controller.cruise_speed" in err


def test_unknown_controller_tag_exits_2(capsys):
    assert main(["simulate", str(DIAGRAMS / "flat_goto.yaml"), "--controller", "nope"]) == 2
    assert "unknown controller block 'nope'" in capsys.readouterr().err


def test_failed_export_leaves_no_partial_file(tmp_path, monkeypatch):
    """If writing the HTML fails midway, neither the target nor a temp file is left behind."""
    builder = DiagramBuilder()
    _, scene_graph = AddMultibodyPlant(MultibodyPlantConfig(time_step=0.01), builder)
    recorder = MeshcatRecorder(builder, scene_graph, RecordingConfig())
    target = tmp_path / "rec.html"

    real_replace = io_module.os.replace

    def failing_replace(src, dst):
        raise OSError("no space left on device")

    monkeypatch.setattr(io_module.os, "replace", failing_replace)
    with pytest.raises(OSError, match="no space left"):
        recorder.ExportHtml(target)
    monkeypatch.setattr(io_module.os, "replace", real_replace)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_recording_renders_in_headless_chromium(recorded_run, tmp_path):
    """A real browser opens the HTML from disk with no network; the screenshot shows a scene."""
    _, files = recorded_run
    shot = tmp_path / "shot.png"
    proc = HeadlessChromium(files["html"], tmp_path, f"--screenshot={shot}")
    assert shot.exists(), proc.stderr[-2000:]
    image = imread(shot)[..., :3]
    assert image.std() > 0.05  # not a uniform page
    # The scene: many distinct colours (terrain shading, robot), not a blank canvas + text.
    colours = np.unique((image * 31).astype(int).reshape(-1, 3), axis=0)
    assert len(colours) > 50


def test_plot_paths_draws_each_run_in_its_own_colour(tmp_path, capsys):
    """`plot paths` overlays campaign trials, labelled by their controller folder."""
    t = np.linspace(0.0, 10.0, 50)
    for k, (controller, offset) in enumerate((("GoToGoal", 0.0), ("Mppi", 3.0))):
        pose = np.zeros((len(t), 6))
        pose[:, 0], pose[:, 1] = t, offset * np.sin(t / 10.0 * np.pi)
        folder = tmp_path / "trials" / "flat_goto" / controller / "seed0"
        folder.mkdir(parents=True)
        np.savez(folder / "logs.npz", t=t, true_pose=pose, estimated_state=pose[:, :3] + k)
    runs = sorted(str(p) for p in tmp_path.glob("trials/*/*/seed0/logs.npz"))
    out = tmp_path / "paths.png"
    assert main(["plot", "paths", *runs, "--diagram", str(DIAGRAMS / "flat_goto.yaml"),
                 "--out", str(out)]) == 0
    image = imread(out)[..., :3]
    blue, orange = np.array([0.12, 0.47, 0.71]), np.array([1.0, 0.5, 0.05])  # tab10's first two
    for colour in (blue, orange):  # each path drawn (more than a legend swatch of it)
        assert np.sum(np.all(np.abs(image - colour) < 0.05, axis=-1)) > 300
    assert main(["plot", "weights", *runs, "--out", str(tmp_path / "w.png")]) == 2
    assert "one LOGS file" in capsys.readouterr().err


def test_video_follows_the_robot_and_changes_nothing_else(tmp_path, capsys):
    from PIL import Image

    diagram = str(DIAGRAMS / "tall_grass.yaml")
    common = ["simulate", diagram, "--duration", "2", "--quiet", "--set",
              "controller=!GoToGoal {}"]
    assert main([*common, "--logs", str(tmp_path / "plain.npz")]) == 0
    assert main([*common, "--logs", str(tmp_path / "filmed.npz"), "--video",
                 str(tmp_path / "run.gif")]) == 0
    # The run is the same with the camera on: the video only watches.
    with np.load(tmp_path / "plain.npz") as a, np.load(tmp_path / "filmed.npz") as b:
        np.testing.assert_array_equal(a["true_pose"], b["true_pose"])
    video = Image.open(tmp_path / "run.gif")
    assert video.n_frames == 21 and video.size == (480, 272)  # 10 fps from t = 0 to 2 s
    first = np.asarray(video.convert("RGB"), int)
    video.seek(20)
    last = np.asarray(video.convert("RGB"), int)
    # The chase camera moves with the robot: the Husky's yellow body stays in the lower middle
    # of the frame, while the scene around it changes; the robot's view is the inset.
    for frame in (first, last):
        middle = frame[150:272, 160:320]
        yellow = (middle[..., 0] > 150) & (middle[..., 1] > 120) & (middle[..., 2] < 80)
        assert yellow.sum() > 200
        assert (frame[3, 330:476] == 255).all()  # the inset's white frame, top right
    assert np.abs(first - last).mean() > 2.0
    # Bad video paths are refused before any work.
    for bad, message in (("run.avi", "must end in"), ("folder/", "must end in")):
        assert main([*common, "--video", str(tmp_path / bad)]) == 2
        assert message in capsys.readouterr().err


def test_video_as_mp4_reads_back_frame_by_frame(tmp_path):
    cv2 = pytest.importorskip("cv2")
    assert main(["simulate", str(DIAGRAMS / "flat_goto.yaml"), "--duration", "1", "--quiet",
                 "--video", str(tmp_path / "run.mp4")]) == 0
    capture = cv2.VideoCapture(str(tmp_path / "run.mp4"))
    frames = 0
    while capture.read()[0]:
        frames += 1
    assert frames == 11


def test_mcap_logs_read_back_with_the_mcap_reader_match_the_npz(tmp_path):
    import base64

    reader_module = pytest.importorskip("mcap.reader")
    common = ["simulate", str(DIAGRAMS / "tall_grass.yaml"), "--controller", "nauts",
              "--duration", "1.5", "--quiet"]
    assert main([*common, "--logs", str(tmp_path / "run.mcap")]) == 0
    assert main([*common, "--logs", str(tmp_path / "run.npz")]) == 0
    with open(tmp_path / "run.mcap", "rb") as f:
        messages: dict[str, list] = {}
        for schema, channel, message in reader_module.make_reader(f).iter_messages():
            messages.setdefault(channel.topic, []).append(
                (schema.name, message.log_time, json.loads(message.data)))
    with np.load(tmp_path / "run.npz") as logs:
        t, pose, weights = logs["t"], logs["true_pose"], logs["policy_weights"]
        names = [str(n) for n in logs["policy_names"]]
    assert {"/tf", "/camera/rgb", "/camera/depth", "/twist_command", "/nauts/weights",
            "/terrain_type"} <= set(messages)
    tf = messages["/tf"]
    assert len(tf) == len(t) and tf[0][0] == "foxglove.FrameTransforms"
    np.testing.assert_array_equal([m[1] for m in tf], np.round(t * 1e9).astype(np.int64))
    last = tf[-1][2]["transforms"][0]
    assert last["child_frame_id"] == "base_link"
    np.testing.assert_allclose([last["translation"][a] for a in "xyz"], pose[-1, :3])
    q = last["rotation"]
    assert 2 * np.arctan2(q["z"], q["w"]) == pytest.approx(pose[-1, 5], abs=0.05)  # ~level
    np.testing.assert_allclose([messages["/nauts/weights"][-1][2]["values"][n] for n in names],
                               weights[-1])
    image = messages["/camera/rgb"][-1][2]
    assert (image["width"], image["height"], image["encoding"]) == (32, 24, "rgb8")
    assert len(base64.b64decode(image["data"])) == 32 * 24 * 3


@pytest.mark.slow
def test_the_notebook_runs_headless_and_shows_its_plot_and_recording(tmp_path, monkeypatch):
    nbclient = pytest.importorskip("nbclient")
    nbformat = pytest.importorskip("nbformat")
    pytest.importorskip("ipykernel")
    monkeypatch.setenv("NAUTS_NOTEBOOK_OUT", str(tmp_path))
    notebook = nbformat.read(REPO / "examples" / "getting_started.ipynb", as_version=4)
    nbclient.NotebookClient(notebook, timeout=600, kernel_name="python3",
                            resources={"metadata": {"path": str(REPO)}}).execute()
    outputs = [o for cell in notebook.cells if cell.cell_type == "code" for o in cell.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    assert any("image/png" in o.get("data", {}) for o in outputs)  # the plot, inline
    assert any("IFrame" in o.get("data", {}).get("text/plain", "") or "iframe" in o.get(
        "data", {}).get("text/html", "") for o in outputs)  # the recording, inline
    assert (tmp_path / "NAUTS.html").stat().st_size > 100_000
