"""What building a trial's diagram costs for a world seen for the first time, and for one whose
meshes are cached: the world's OBJ text formatted row by row (before) against one `%` over all
rows (after), side by side in one run.

    python benchmarks/build_cost.py [--diagram tall_grass] [--seeds 4] [--controller Nauts]

Every campaign or bench trial on a new seed or course builds a new world: its terrain tiles'
and grass cells' meshes are formatted as OBJ text and written to the mesh cache before Drake
reads them. Each build here gets an empty cache folder (`NAUTS_DRAKE_CACHE`), so it pays that
cost; the two formatters alternate seed by seed, and both write the same files (checked: every
file of the two caches is compared byte for byte). The last row is a second build of the
same world with its cache warm, as a bench trial of another method on the same course pays.
Medians over the seeds, in seconds, with the time spent formatting the text alone (timed
inside the build, so it is steadier than the builds' totals on a busy machine).
"""

from __future__ import annotations

import argparse
import filecmp
import io
import logging
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from nauts_drake.diagram import BuildDiagram  # noqa: E402
from nauts_drake.spec.diagram import LoadDiagramSpec  # noqa: E402
from nauts_drake.world import meshes, patchwork  # noqa: E402

SHIPPED = (meshes._write_rows, patchwork.TypeCollisionObj)


def RowByRowRows(out: io.StringIO, tag: str, rows: np.ndarray, fmt: str,
                 per_column: int = 1) -> None:
    """Before: one `%` per row."""
    line = tag + (" " + fmt) * (rows.shape[1] // per_column) + "\n"
    out.write("".join(line % tuple(r) for r in rows.tolist()))


def RowByRowCollisionObj(tmap, type_index: int) -> str:
    """Before: the ground's collision OBJ formatted row by row."""
    vertices, faces = patchwork.TypeCollisionMesh(tmap, type_index)
    lines = [f"# nauts-drake terrain: {tmap.type_names[type_index]}"]
    lines += [f"v {x:.4f} {y:.4f} {z:.4f}" for x, y, z in vertices]
    lines += [f"f {p} {q} {r}" for p, q, r in faces.tolist()]
    return "\n".join(lines) + "\n"


FORMATTING = [0.0]
"""Seconds spent formatting OBJ text since the last `Formatters` call."""
TO_TEXT = meshes.ObjBuilder.ToText


def Timed(function):
    def Wrapper(*args, **kwargs):
        start = time.perf_counter()
        try:
            return function(*args, **kwargs)
        finally:
            FORMATTING[0] += time.perf_counter() - start
    return Wrapper


def Formatters(before: bool) -> None:
    rows, collision = (RowByRowRows, RowByRowCollisionObj) if before else SHIPPED
    meshes._write_rows = rows
    patchwork.TypeCollisionObj = Timed(collision)
    meshes.ObjBuilder.ToText = Timed(TO_TEXT)
    FORMATTING[0] = 0.0


def Build(diagram: str, controller: str, seed: int, cache: Path) -> float:
    os.environ["NAUTS_DRAKE_CACHE"] = str(cache)
    spec = LoadDiagramSpec(diagram, [f"controller=!{controller} {{}}", f"scenario.seed={seed}"])
    start = time.perf_counter()
    BuildDiagram(spec)
    return time.perf_counter() - start


def SameFiles(a: Path, b: Path) -> bool:
    names = sorted(p.relative_to(a) for p in a.rglob("*") if p.is_file())
    return names == sorted(p.relative_to(b) for p in b.rglob("*") if p.is_file()) and all(
        filecmp.cmp(a / n, b / n, shallow=False) for n in names)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--diagram", default="tall_grass")
    parser.add_argument("--controller", default="Nauts")
    parser.add_argument("--seeds", type=int, default=4)
    parser.add_argument("--first-seed", type=int, default=1000)
    args = parser.parse_args()
    logging.getLogger("drake").setLevel(logging.WARNING)
    diagram = (args.diagram if args.diagram.endswith(".yaml")
               else str(REPO / "diagrams" / f"{args.diagram}.yaml"))
    times: dict[str, list[float]] = {"before": [], "after": [], "after, cache warm": []}
    formatting: dict[str, list[float]] = {"before": [], "after": []}
    same = True
    Build(diagram, args.controller, args.first_seed - 1, Path(tempfile.mkdtemp()))  # imports
    with tempfile.TemporaryDirectory() as folder:
        for k in range(args.seeds):
            seed = args.first_seed + k
            caches = {}
            for setting in (("before", "after") if k % 2 == 0 else ("after", "before")):
                Formatters(before=setting == "before")
                caches[setting] = Path(folder) / f"{setting}_{seed}"
                times[setting].append(Build(diagram, args.controller, seed, caches[setting]))
                formatting[setting].append(FORMATTING[0])
            times["after, cache warm"].append(
                Build(diagram, args.controller, seed, caches["after"]))
            same = same and SameFiles(caches["before"], caches["after"])
            print(f"seed {seed}: " + ", ".join(f"{n} {v[-1]:.2f} s" for n, v in times.items()),
                  flush=True)
    Formatters(before=False)
    median = {name: float(np.median(v)) for name, v in times.items()}
    print(f"\n{Path(diagram).stem}, {args.controller}, {args.seeds} new worlds "
          f"(medians; the two caches' files the same byte for byte: {'yes' if same else 'NO'})\n")
    print("| build | seconds | before / this | of which formatting OBJ text (s) |\n"
          "|---|---:|---:|---:|")
    for name, seconds in median.items():
        text = (f"{np.median(formatting[name]):.2f}" if name in formatting else "none (cached)")
        print(f"| {name} | {seconds:.2f} | {median['before'] / seconds:.2f}x | {text} |")
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())
