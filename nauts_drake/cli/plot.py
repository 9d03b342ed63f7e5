"""`nauts-drake plot weights|path|paths`: figures from a run's logs."""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

from nauts_drake.cli.common import OptionGroups
from nauts_drake.io import CheckOutputPath, UserInputError
from nauts_drake.spec.diagram import LoadDiagramSpec


def AddParser(commands, groups: OptionGroups) -> None:
    plot = commands.add_parser(
        "plot", parents=[groups.common],
        help="figures from a run's logs (weights, path)",
        description="Figures from the logs of `nauts-drake simulate --logs LOGS.npz`: "
        "`weights`, the negotiated policy weights over time with the terrain under the robot "
        "as a band (the paper's Fig. 4c / 5c; NAUTS runs); `path`, the true and estimated "
        "path over a top-down picture of the diagram's map; `paths`, several runs' true "
        "paths over one map (e.g. one seed of each controller of a campaign).",
        epilog="examples:\n  nauts-drake plot weights out/nauts.npz --out out/weights.png\n"
        "  nauts-drake plot path out/nauts.npz --diagram diagrams/nauts_tall_grass.yaml "
        "--out out/path.png\n"
        "  nauts-drake plot paths out/campaign/trials/forest/*/seed21/logs.npz "
        "--diagram diagrams/forest.yaml --set scenario.seed=21 --out out/paths.png",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    plot.add_argument("figure", choices=("weights", "path", "paths"), help="which figure")
    plot.add_argument("logs", nargs="+",
                      help="the run's logs (.npz from simulate --logs); paths: several")
    plot.add_argument("--out", required=True, help="the PNG to write")
    plot.add_argument("--diagram", help="the diagram YAML the run used, or a shipped "
                      "diagram's name (draws its map)")
    plot.add_argument("--set", dest="overrides", action="append", default=[],
                      metavar="FIELD=VALUE", help="path: overrides the run used, as simulate")

    plot.set_defaults(run=Run)


def Run(args: argparse.Namespace) -> int:
    import numpy as np
    from pydrake.math import RigidTransform

    from nauts_drake.evaluation.plots import LoadLogs, PlotPath, PlotPaths, PlotWeights
    from nauts_drake.world.views import WorldViewer

    out = CheckOutputPath(args.out, (".png",), "--out")
    if args.figure != "paths" and len(args.logs) > 1:
        raise UserInputError(f"plot {args.figure}: one LOGS file (plot paths draws several)")
    if args.figure == "weights":
        PlotWeights(LoadLogs(args.logs[0], ("t", "policy_weights")), out,
                    title=f"policy weights: {Path(args.logs[0]).name}")
        print(out)
        return 0
    if not args.diagram:
        raise UserInputError(f"plot {args.figure}: --diagram YAML is needed (the map to draw on)")
    runs = {_RunLabel(Path(path)): LoadLogs(path, ("t", "true_pose", "estimated_state"))
            for path in args.logs}
    spec = LoadDiagramSpec(args.diagram, list(args.overrides))
    if not args.verbose:  # the top camera's far plane exceeds 16-bit depth: not used here
        logging.getLogger("drake").setLevel(logging.ERROR)
    viewer = WorldViewer(spec.scenario, RigidTransform(), 16, 12, top_size=(800, 500))
    start, goal = np.asarray(spec.scenario.start), np.asarray(spec.scenario.goal)
    if args.figure == "path":
        logs = next(iter(runs.values()))
        viewer.PlaceRobot(*logs["true_pose"][-1, [0, 1, 5]])
        PlotPath(logs, viewer.TopImage(), viewer.TopPixel, start, goal, out,
                 title=f"path: {Path(args.logs[0]).name}")
    else:
        viewer.PlaceRobot(*start[:2], start[2])
        PlotPaths({label: logs["true_pose"][:, :2] for label, logs in runs.items()},
                  viewer.TopImage(), viewer.TopPixel, start, goal, out,
                  title=f"paths: {Path(args.diagram).stem}, seed {spec.scenario.seed}")
    print(out)
    return 0




def _RunLabel(path: Path) -> str:
    """A run's label: a campaign trial (OUT/trials/<diagram>/<controller>/seed<k>/logs.npz) by
    its controller, any other logs file by its name."""
    if path.name == "logs.npz" and path.parent.name.startswith("seed"):
        return path.parent.parent.name
    return path.stem
