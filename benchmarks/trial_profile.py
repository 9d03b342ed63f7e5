"""Where one trial's wall time goes, in shares, at the settings before issue 18 and at today's.

    python benchmarks/trial_profile.py [--diagram diagrams/tall_grass.yaml] [--controller Nauts]
                                       [--after-set FIELD=VALUE ...]

Runs the trial to its verdict under cProfile, once with `sensors.camera.pose_updates=per_step`
(and, for NAUTS, the separate float64 forecasts: before) and once with today's defaults plus
`--after-set` (after), in one process, and sorts its wall time into: the diagram build (profiled
apart, on a second build of the same spec); Drake's C++ inside `Simulator.AdvanceTo` (contact,
the SceneGraph pose updates and, before, the renderer's re-posing; C++ systems); the camera (its
frames: rendering, the render scene's poses, the encoding); and the project's Python blocks by
family (grass, forecasts, negotiation, estimation, sensors, the rest), each with the numpy and
binding calls made inside it. cProfile slows the Python parts by some tens of percent; the
shares, not the seconds, are what to read.
"""

from __future__ import annotations

import argparse
import cProfile
import logging
import pstats
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from nauts_drake.diagram import BuildDiagram  # noqa: E402
from nauts_drake.run import Simulate  # noqa: E402
from nauts_drake.spec.diagram import LoadDiagramSpec  # noqa: E402

FAMILIES = (("grass", "world/grass/"), ("forecasts", "prediction/"),
            ("negotiation", "negotiation/"), ("negotiation", "control/negotiator"),
            ("estimation", "estimation/"), ("camera", "sensors/camera"),
            ("camera", "sensors/render_scene"), ("sensors", "sensors/"))


def Family(filename: str) -> str | None:
    if "nauts_drake/" not in filename:
        return None
    for name, part in FAMILIES:
        if part in filename:
            return name
    return "other Python"


def Shares(stats: pstats.Stats) -> dict[str, float]:
    """Seconds per bucket: a function's own time goes to its family; a builtin's (numpy,
    bindings) to the family of the project function that called it."""
    buckets: dict[str, float] = {}
    for (filename, _, name), (_, _, tottime, _, callers) in stats.stats.items():
        if name == "<built-in method pydrake.systems.analysis.AdvanceTo>":
            bucket = "Drake C++ (contact, SceneGraph, C++ systems)"
        elif filename == "~" or "site-packages" in filename:
            families = {}
            for (caller_file, _, _), caller in callers.items():
                family = Family(caller_file) or "other Python"
                families[family] = families.get(family, 0.0) + caller[2]
            bucket = max(families, key=families.get) if families else "other Python"
        else:
            bucket = Family(filename) or "other Python"
        buckets[bucket] = buckets.get(bucket, 0.0) + tottime
    return buckets


def Profiled(function):
    profiler = cProfile.Profile()
    start = time.perf_counter()
    profiler.enable()
    value = function()
    profiler.disable()
    wall = time.perf_counter() - start
    stats = pstats.Stats(profiler)
    return value, Shares(stats), wall


def Profile(diagram: str, controller: str, overrides: list[str]) -> tuple[dict, dict, float]:
    """Seconds per part of one trial (the build's parts taken out of the families: a second,
    separately profiled build of the same spec is subtracted), its summary and wall time."""
    spec = LoadDiagramSpec(diagram, [f"controller=!{controller} {{}}", *overrides])
    _, build_parts, build_wall = Profiled(lambda: BuildDiagram(spec))
    result, parts, wall = Profiled(lambda: Simulate(spec, diagram=diagram))
    for part, seconds in build_parts.items():
        parts[part] = max(parts.get(part, 0.0) - seconds, 0.0)
    return {"diagram build": build_wall, **parts}, result.Summary(), wall


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--diagram", default=str(REPO / "diagrams" / "tall_grass.yaml"))
    parser.add_argument("--controller", default="Nauts")
    parser.add_argument("--after-set", nargs="*", default=[], metavar="FIELD=VALUE")
    args = parser.parse_args()
    logging.getLogger("drake").setLevel(logging.WARNING)
    before = ["sensors.camera.pose_updates=per_step"]
    if args.controller.lower() == "nauts":
        before += ["controller.forecasts=separate", "controller.precision=float64"]
    runs = {"before": before, "after": list(args.after_set)}
    table = {}
    for name, overrides in runs.items():
        buckets, summary, wall = Profile(args.diagram, args.controller, overrides)
        table[name] = (buckets, wall)
        print(f"{name}: {summary['sim_time_s']} s simulated, {wall:.1f} s wall under cProfile, "
              f"verdict {'goal' if summary['reached_goal'] else summary['failure']}", flush=True)
    names = sorted({k for buckets, _ in table.values() for k in buckets},
                   key=lambda k: -table["before"][0].get(k, 0.0))
    print(f"\n{Path(args.diagram).stem}, {args.controller}: share of the trial's wall time\n")
    print("| part | before (s) | share | after (s) | share |\n|---|---:|---:|---:|---:|")
    for k in names:
        cells = []
        for name in runs:
            buckets, wall = table[name]
            seconds = buckets.get(k, 0.0)
            cells += [f"{seconds:.1f}", f"{seconds / wall:.0%}"]
        print(f"| {k} | " + " | ".join(cells) + " |")
    print("| **wall** | " + " | ".join(f"{table[n][1]:.1f} | 100%" for n in runs) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
