"""Where one trial's wall time goes, sampled natively: Drake's C++ by part, the renderer, and
each Python block, without cProfile's overhead on the Python side.

    python benchmarks/native_profile.py [--diagram tall_grass] [--controller Nauts]
                                        [--set FIELD=VALUE ...] [--rate 50]

Runs the trial (build, simulation to its verdict, outputs) in a child process under
`py-spy record --native` (`pip install -e ".[dev]"` brings py-spy) and sorts every sample by
its stack: the contact step (hydroelastic geometry and Drake's SAP solver), the renderer
(VTK and Mesa's llvmpipe), the rest of Drake's framework inside `AdvanceTo` (events,
caching, witness functions), the diagram build, and each of the project's Python functions by
the innermost one on the stack (numpy and binding calls count to the function that made
them). Shares of all samples; `--rate` samples per second.
"""

from __future__ import annotations

import argparse
import collections
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
CONTACT = ("hydroelastic", "Hydroelastic", "ContactSurface", "contact_solvers", "Sap", "Bvh",
           "Obb", "Polygon", "SurfaceVolumeIntersector", "fcl::", "penetration")
RENDER = ("vtk", "llvmpipe", "lp_", "libGL", "mesa", "gallium", "RenderEngineVtk",
          "RenderColorImage", "RenderDepthImage")
SURFACES = ("ComputeContactSurface", "CalcContactSurfaces", "SurfaceVolumeIntersector")
BUILD = ("BuildDiagram", "AddWorld", "AddSensors", "AddHusky", "RegisterCollisionGeometry")
TRIAL = """
import logging, sys
sys.path.insert(0, {repo!r})
logging.getLogger("drake").setLevel(logging.WARNING)
from nauts_drake.run import Simulate
from nauts_drake.spec.diagram import LoadDiagramSpec
spec = LoadDiagramSpec({diagram!r}, ["controller=!{controller} {{}}", *{overrides!r}])
print(Simulate(spec, diagram={diagram!r}).Summary())
"""


def Bucket(stack: str) -> str:
    frames = stack.split(";")
    if any(key in stack for key in BUILD):
        return "diagram build"
    if any(key in stack for key in RENDER):
        return "camera: rendering (VTK, llvmpipe)"
    if any(key in stack for key in SURFACES):
        return "Drake: contact, hydroelastic surfaces"
    if any(key in stack for key in CONTACT):
        return "Drake: contact, SAP (the problem and its solve)"
    ours = [f for f in frames if "nauts_drake/" in f]
    innermost = ours[-1].split(" (")[0] if ours else ""
    if ours and innermost in ("_Run", "Simulate") and any("AdvanceTo" in f for f in frames):
        return "Drake: the rest of AdvanceTo (events, caches, multibody)"
    if innermost == "<module>":
        return "imports (Drake, numpy, numba, the project)"
    if ours:
        return f"python: {innermost}"
    return "other (interpreter start, imports, exit)"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--diagram", default="tall_grass")
    parser.add_argument("--controller", default="Nauts")
    parser.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE")
    parser.add_argument("--rate", type=int, default=50)
    parser.add_argument("--top", type=int, default=25)
    args = parser.parse_args()
    diagram = (args.diagram if args.diagram.endswith(".yaml")
               else str(REPO / "diagrams" / f"{args.diagram}.yaml"))
    py_spy = shutil.which("py-spy") or shutil.which("py-spy", path=str(Path(sys.executable).parent))
    if py_spy is None:
        parser.error('needs py-spy: pip install -e ".[dev]"')
    with tempfile.TemporaryDirectory() as folder:
        script, raw = Path(folder) / "trial.py", Path(folder) / "samples.txt"
        script.write_text(TRIAL.format(repo=str(REPO), diagram=diagram,
                                       controller=args.controller, overrides=args.set))
        subprocess.run([py_spy, "record", "--native", "-r", str(args.rate),
                        "-f", "raw", "-o", str(raw), "--", sys.executable, str(script)],
                       check=True)
        shares: collections.Counter = collections.Counter()
        for line in raw.read_text().splitlines():
            stack, count = line.rsplit(" ", 1)
            shares[Bucket(stack)] += int(count)
    total = sum(shares.values())
    print(f"\n{Path(diagram).stem}, {args.controller}: {total} samples at {args.rate} Hz\n")
    print("| part | share |\n|---|---:|")
    for name, count in shares.most_common(args.top):
        print(f"| {name} | {count / total:.1%} |")
    rest = total - sum(count for _, count in shares.most_common(args.top))
    if rest:
        print(f"| (the rest, each smaller) | {rest / total:.1%} |")
    python = sum(count for name, count in shares.items() if name.startswith("python: "))
    print(f"| **all of the project's Python at run time** | **{python / total:.1%}** |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
