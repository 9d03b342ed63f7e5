"""Bad input: one clear line naming the file and line (or the argument) and the field, exit 2,
no traceback, and nothing written -- before any work is done.

Each row: the spec's text (None: the shipped flat_goto.yaml, copied), the extra arguments, and
the fragments the error line must hold. `{spec}` in an argument or fragment is the spec's path,
`{tmp}` the test's folder.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import subprocess
import sys

import pytest

from nauts_drake.cli import main
from tests.conftest import DIAGRAMS, REPO

FLAT = (DIAGRAMS / "flat_goto.yaml").read_text()

CASES = {
    # Malformed files.
    "empty file": ("", [], ["spec.yaml", "empty diagram spec"]),
    "comments only": ("# nothing here\n\n   # still nothing\n", [], ["empty diagram spec"]),
    "binary file": (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", [], ["spec.yaml",
                                                                   "not a YAML text file"]),
    "not YAML": ("scenario: [1, 2\n", [], ["spec.yaml", "not valid YAML"]),
    "duplicate key, nested": ("scenario:\n  seed: 1\n  goal: [3, 0]\n  seed: 2\n", [],
                              ["spec.yaml:4", "scenario.seed", "duplicate key",
                               "first at {spec}:2"]),
    "duplicate block swaps in ground truth": (
        "estimator: !Ekf {}\ncontroller: !GoToGoal {}\nestimator: !GroundTruthState {}\n", [],
        ["spec.yaml:3", "field 'estimator'", "first at {spec}:1"]),
    "tag on a scalar": ("scenario:\n  goal_radius: !Meters 0.5\n", [],
                        ["spec.yaml:2", "scenario.goal_radius", "takes no tag (!Meters)"]),
    "unknown block": ("controller: !MPPI {}\n", [], ["spec.yaml:1", "unknown block tag !MPPI"]),
    # Values out of range, in the file.
    "negative seed": ("scenario:\n  seed: -3\n", [], ["spec.yaml:2", "scenario.seed", "-3"]),
    "zero time limit": ("scenario:\n  time_limit: 0\n", [],
                        ["spec.yaml:2", "scenario.time_limit", "must be positive"]),
    "NaN time limit": ("scenario:\n  time_limit: .nan\n", [],
                       ["spec.yaml:2", "scenario.time_limit", "finite"]),
    "zero plant step": ("plant:\n  time_step: 0.0\n", [],
                        ["spec.yaml:2", "plant.time_step", "must be positive"]),
    "zero resolution": ("scenario:\n  terrain: !RoughTerrain {resolution: 0}\n", [],
                        ["spec.yaml:2", "scenario.terrain.resolution", "must be positive"]),
    "mesh too fine": ("scenario:\n  terrain: !RoughTerrain {resolution: 0.001}\n", [],
                      ["scenario.terrain.resolution", "triangles", "GB", "limit is 1,000,000"]),
    "start not a pose": ("scenario:\n  start: [0, 0]\n", [],
                         ["spec.yaml:2", "scenario.start", "3 values"]),
    "goal of three": ("scenario:\n  goal: [5, 0, 1]\n", [],
                      ["spec.yaml:2", "scenario.goal", "2 values"]),
    "goal off the terrain": ("scenario:\n  terrain: !FlatTerrain {size_x: 10, size_y: 10}\n"
                             "  goal: [40, 0]\n", [],
                             ["spec.yaml:3", "scenario.goal", "outside the terrain"]),
    "YAML alias bomb": ("a: &a [1, 1]\nb: &b [*a, *a]\nc: &c [*b, *b]\nd: [*c, *c]\n", [],
                        ["spec.yaml:2", "alias", "not supported"]),
    "anchor reused in a block": ("scenario: &s\n  seed: 1\nestimator: !Ekf {}\nx: *s\n", [],
                                 ["spec.yaml:4", "alias"]),
    "unknown terrain type": ("scenario:\n  terrain: !PatchworkTerrain\n    base: leaf_liter\n",
                             [], ["spec.yaml:3", "scenario.terrain.base", "leaf_litter",
                                  "'leaf_liter'"]),
    "patch type typo": ("scenario:\n  terrain: !PatchworkTerrain\n    patches:\n"
                        "      - {type: woodchips}\n", [],
                        ["scenario.terrain.patches[0].type", "wood_chips", "'woodchips'"]),
    "patch shape": ("scenario:\n  terrain: !PatchworkTerrain\n    patches:\n"
                    "      - {shape: circle}\n", [],
                    ["scenario.terrain.patches[0].shape", "rectangle, ellipse"]),
    "tree look": ("scenario:\n  terrain: !PatchworkTerrain\n    trees:\n"
                  "      - {look: bark_x}\n", [],
                  ["scenario.terrain.trees[0].look", "bark_brown, bark_birch"]),
    "rock density": ("scenario:\n  terrain: !PatchworkTerrain\n    rocks:\n"
                     "      - {density: 1000000}\n", [],
                     ["scenario.terrain.rocks[0].density", "[0, 5.0] per square metre"]),
    "grass too many tufts": ("scenario:\n  terrain: !PatchworkTerrain\n    size_x: 100\n"
                             "    size_y: 100\n    center: [0, 0]\n    grass:\n"
                             "      - {density: 9}\n", [],
                             ["scenario.terrain.grass[0].density", "90,000 objects",
                              "limit is 20,000"]),
    "negative keep_clear": ("scenario:\n  terrain: !PatchworkTerrain\n    keep_clear: -1\n",
                            [], ["spec.yaml:3", "scenario.terrain.keep_clear", ">= 0"]),
    "goal at the start": ("scenario:\n  goal: [0.5, 0]\n", [],
                          ["spec.yaml:2", "scenario.goal", "within goal_radius"]),
    "negative ride limit": (None, ["--set", "failure.max_vertical_acceleration=-1"],
                            ["failure.max_vertical_acceleration", "positive"]),
    "negative cruise speed": (None, ["--set", "controller.cruise_speed=-0.5"],
                              ["controller.cruise_speed", "must be positive"]),
    "oracle style": (None, ["--controller", "oracle_switch", "--set",
                            "controller.default=fastest"],
                     ["controller.default", "max_speed, obstacle_avoidance"]),
    "camera size": ("sensors:\n  camera: {width: 50}\n", [],
                    ["spec.yaml:2", "sensors.camera.width", "multiple of observation.width"]),
    "camera period": ("sensors:\n  camera: {period: 0}\n", [],
                      ["spec.yaml:2", "sensors.camera.period", "must be positive"]),
    "contact model": ("plant:\n  contact_model: bogus\n", [],
                      ["spec.yaml:2", "plant.contact_model", "bogus"]),
    "contact solver": ("plant:\n  discrete_contact_approximation: tamsi\n", [],
                       ["spec.yaml:2", "plant.discrete_contact_approximation", "sap, lagged"]),
    "integration scheme": ("simulator:\n  integration_scheme: bogus\n", [],
                           ["spec.yaml:2", "simulator.integration_scheme", "runge_kutta3"]),
    # Arguments.
    "zero duration": (None, ["--duration", "0"], ["--duration", "positive"]),
    "NaN duration": (None, ["--duration", "nan"], ["--duration nan", "positive"]),
    "negative seed argument": (None, ["--seed", "-1"], ["--seed -1", "scenario.seed"]),
    "override, unknown field": (None, ["--set", "controller.cruise_sped=0.5"],
                                ["--set controller.cruise_sped=0.5", "unknown field"]),
    "override, bad value": (None, ["--set", "scenario.goal=[30]"],
                            ["--set scenario.goal=[30]", "scenario.goal", "2 values"]),
    "override, no value": (None, ["--set", "scenario.goal"], ["--set scenario.goal",
                                                               "FIELD=VALUE"]),
    "unknown controller": (None, ["--controller", "nope"],
                           ["--controller", "unknown controller block 'nope'", "GoToGoal"]),
    "unknown negotiation objective": (None, ["--controller", "nauts", "--set",
                                             "controller.objective=best"],
                                      ["controller.objective", "hedge, uniform, simplex_qp"]),
    "missing policy model": (None, ["--controller", "nauts", "--set",
                                    "controller.policies=[models/policies/Nope.npz]"],
                             ["Nope.npz", "no such model file"]),
    "MPPI noise": (None, ["--controller", "mppi", "--set", "controller.noise=[0.3]"],
                   ["controller.noise", "[std v, std omega]"]),
    # Output paths, checked before the run.
    "logs into an existing directory": (None, ["--logs", "{tmp}/folder.npz"],
                                        ["--logs", "folder.npz", "existing directory"]),
    "parent is a file": (None, ["--logs", "{spec}/logs.npz"], ["--logs", "is a file"]),
    "unwritable folder": (None, ["--record", "/proc/nauts-drake/run.html"],
                          ["--record", "cannot create files in /proc"]),
    "graph of the wrong kind": (None, ["--graph", "{tmp}/g.pdf"], ["--graph", ".svg or .png"]),
    "logs over the spec": (None, ["--logs", "{spec}"], ["--logs", ".npz"]),
    "graph over the spec": ("@flat", ["--graph", "{tmp}/spec.svg"],
                            ["--graph (its .dot)", "would overwrite the diagram spec"]),
}


@pytest.mark.parametrize("case", list(CASES), ids=list(CASES))
def test_bad_input_exits_2_naming_the_field_and_writes_nothing(case, tmp_path, capsys):
    text, extra, fragments = CASES[case]
    name = "spec.dot" if text == "@flat" else "spec.yaml"
    spec = tmp_path / name
    content = FLAT if text in (None, "@flat") else text
    spec.write_bytes(content if isinstance(content, bytes) else content.encode())
    (tmp_path / "folder.npz").mkdir()
    before = {p: p.stat().st_mtime_ns for p in tmp_path.rglob("*")}
    spec_bytes = spec.read_bytes()

    def fill(s: str) -> str:
        return s.replace("{spec}", str(spec)).replace("{tmp}", str(tmp_path))

    code = main(["simulate", str(spec), "--quiet", *map(fill, extra)])
    err = capsys.readouterr().err
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("nauts-drake: error: "), err
    for fragment in map(fill, fragments):
        assert fragment in lines[0], (fragment, lines[0])
    assert "Traceback" not in err
    assert spec.read_bytes() == spec_bytes
    assert {p: p.stat().st_mtime_ns for p in tmp_path.rglob("*")} == before  # nothing written


def test_unwritable_folder_as_a_user(tmp_path, capsys):
    """Permissions (root ignores them, hence the /proc row above for CI)."""
    if os.geteuid() == 0:
        pytest.skip("root can write into a read-only folder")
    locked = tmp_path / "locked"
    locked.mkdir(mode=0o500)
    assert main(["simulate", str(DIAGRAMS / "flat_goto.yaml"), "--logs",
                 str(locked / "x.npz")]) == 2
    assert "cannot create files in" in capsys.readouterr().err
    assert list(locked.iterdir()) == []


def test_endless_and_huge_inputs_are_refused_fast(tmp_path, capsys):
    import time

    big = tmp_path / "big.yaml"
    big.write_text("scenario:\n  goal: [" + "1, " * 600_000 + "1]\n")
    for path in ("/dev/zero", str(big)):
        started = time.perf_counter()
        assert main(["simulate", path, "--quiet"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "larger than 1,000,000 bytes" in err[0], err
        assert time.perf_counter() - started < 5.0


def test_diagram_subcommand_checks_the_spec_too(tmp_path, capsys):
    spec = tmp_path / "spec.yaml"
    spec.write_text("simulator:\n  integration_scheme: bogus\n")
    assert main(["diagram", str(spec), "--graph", str(tmp_path / "g.svg")]) == 2
    assert "simulator.integration_scheme" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["spec.yaml"]


def test_logs_over_the_shipped_spec_leave_it_unchanged():
    """The issue's case, as a user types it, in a real process."""
    target = DIAGRAMS / "rough_goto.yaml"
    before = target.read_bytes()
    proc = subprocess.run([sys.executable, "-m", "nauts_drake.cli", "simulate", str(target),
                           "--logs", str(target)], capture_output=True, text=True, cwd=REPO,
                          timeout=120)
    assert proc.returncode == 2
    assert "--logs" in proc.stderr and "Traceback" not in proc.stderr
    assert target.read_bytes() == before


@pytest.mark.slow
def test_ctrl_c_mid_step_is_a_keyboard_interrupt_whenever_it_lands():
    """A Ctrl-C at any moment of a run ends it with KeyboardInterrupt, never with another
    error: once it came out of pybind11's argument conversion as a TypeError (exit 1)."""
    import signal
    import threading

    from nauts_drake.run import Simulate
    from tests.conftest import load

    spec = load("flat_goto")
    # A suite started in the background inherits SIGINT ignored: give it Python's own handler.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        for delay in (0.3, 0.47, 0.61, 0.83, 1.09):
            timer = threading.Timer(delay, os.kill, (os.getpid(), signal.SIGINT))
            with pytest.raises(KeyboardInterrupt):
                timer.start()
                Simulate(spec, duration=20.0)
            timer.join()
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # restored
    finally:
        signal.signal(signal.SIGINT, previous)


@pytest.mark.slow
@pytest.mark.parametrize("signal_name, code", [("SIGTERM", 143), ("SIGINT", 130)])
def test_interrupt_ends_with_one_line_and_leaves_no_file(signal_name, code, tmp_path):
    """Ctrl-C or SIGTERM mid-run: one line, exit 130/143, no output and no temp file."""
    import signal
    import time

    proc = subprocess.Popen(
        [sys.executable, "-m", "nauts_drake.cli", "simulate", str(DIAGRAMS / "tall_grass.yaml"),
         "--duration", "20", "--record", "r.html", "--logs", "r.npz", "--graph", "r.dot"],
        cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        # A suite started in the background (`cmd &`, nohup) inherits SIGINT ignored, and
        # Python then keeps ignoring it; a terminal's Ctrl-C arrives with the default action.
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    # Wait until the simulation runs (its progress line is on stderr), then a second more.
    os.set_blocking(proc.stderr.fileno(), False)
    seen = b""
    deadline = time.monotonic() + 120
    while b"t =" not in seen and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.2)
        with contextlib.suppress(BlockingIOError):
            seen += os.read(proc.stderr.fileno(), 65536)
    time.sleep(1.0)
    assert proc.poll() is None, "the run ended before it could be interrupted"
    proc.send_signal(getattr(signal, signal_name))
    os.set_blocking(proc.stderr.fileno(), True)
    _, rest = proc.communicate(timeout=60)
    err = (seen + rest).decode()
    assert proc.returncode == code, err
    assert err.strip().splitlines()[-1].startswith("nauts-drake: "), err
    assert list(tmp_path.iterdir()) == []


def test_interrupt_during_the_export_leaves_no_file(tmp_path, monkeypatch, capsys):
    """SIGTERM while the outputs are being written (here: during the second file's fsync): no
    output appears, not even the ones already staged, and no hidden temp file stays."""
    import signal

    import nauts_drake.io as io_module

    calls = []
    real_fsync = io_module.os.fsync

    def fsync_then_terminate(fd):
        real_fsync(fd)
        calls.append(fd)
        if len(calls) == 2:
            os.kill(os.getpid(), signal.SIGTERM)

    monkeypatch.setattr(io_module.os, "fsync", fsync_then_terminate)
    code = main(["simulate", str(DIAGRAMS / "flat_goto.yaml"), "--duration", "1", "--quiet",
                 "--record", str(tmp_path / "r.html"), "--logs", str(tmp_path / "r.npz"),
                 "--graph", str(tmp_path / "r.dot")])
    assert code == 143
    assert "terminated (SIGTERM)" in capsys.readouterr().err
    assert len(calls) >= 2
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_main_job_without_graphviz_exits_0_and_writes_everything(tmp_path):
    """The README's main job, with nothing on PATH but the Python environment (no `dot`)."""
    bin_dir = os.path.dirname(sys.executable)
    env = {**os.environ, "PATH": bin_dir}
    assert shutil.which("dot", path=bin_dir) is None
    proc = subprocess.run(
        [sys.executable, "-m", "nauts_drake.cli", "simulate", str(DIAGRAMS / "rough_goto.yaml"),
         "--record", "out/rough_goto.html", "--logs", "out/rough_goto.npz",
         "--graph", "out/rough_goto.svg"],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = tmp_path / "out"
    assert sorted(p.name for p in out.iterdir()) == ["rough_goto.dot", "rough_goto.html",
                                                      "rough_goto.npz"]
    notes = [line for line in proc.stderr.splitlines() if "Graphviz" in line]
    assert len(notes) == 1 and "dot -Tsvg" in notes[0]
    assert '"reached_goal": true' in proc.stdout.strip().splitlines()[-1]
