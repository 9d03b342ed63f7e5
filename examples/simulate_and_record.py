"""Simulate a shipped diagram and export everything a user shows others.

    python examples/simulate_and_record.py [diagrams/rough_goto.yaml] [out/]

Writes out/<name>.html (self-contained Meshcat recording: open it in a browser, no network
needed), out/<name>.npz (logged signals) and out/<name>.svg (the diagram's graph; needs
Graphviz's `dot`, else only the .dot is written), then prints the trial summary.
"""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

from nauts_drake.run import Simulate
from nauts_drake.spec.diagram import LoadDiagramSpec

REPO = Path(__file__).resolve().parents[1]


def main() -> None:
    diagram = Path(sys.argv[1]) if len(sys.argv) > 1 else REPO / "diagrams" / "rough_goto.yaml"
    out = Path(sys.argv[2]) if len(sys.argv) > 2 else REPO / "out"
    name = diagram.stem
    graph = out / (f"{name}.svg" if shutil.which("dot") else f"{name}.dot")
    result = Simulate(LoadDiagramSpec(diagram), record=out / f"{name}.html",
                      logs=out / f"{name}.npz", graph=graph)
    print(json.dumps(result.Summary(), indent=2))
    print(f"recording: {out / f'{name}.html'} ({result.recording_bytes / 1e6:.1f} MB)")


if __name__ == "__main__":
    main()
