"""Same world, two controller blocks: swapping is a one-line change of the spec.

    python examples/swap_controller.py

Runs rough_goto with its GoToGoal pursuit and again with a ScriptedTwist block (an open-loop arc),
then prints both summaries. In YAML the swap is `controller: !ScriptedTwist {...}`; on the
command line it is `nauts-drake simulate diagrams/rough_goto.yaml --controller scriptedtwist`.
"""

from __future__ import annotations

import dataclasses as dc
import json
from pathlib import Path

from nauts_drake.run import Simulate
from nauts_drake.spec.controllers import ScriptedTwist, TwistSegment
from nauts_drake.spec.diagram import LoadDiagramSpec

REPO = Path(__file__).resolve().parents[1]


def main() -> None:
    spec = LoadDiagramSpec(REPO / "diagrams" / "rough_goto.yaml")
    arc = ScriptedTwist(segments=[TwistSegment(duration=20.0, v=0.8, omega=0.15)])
    for label, controller in (("GoToGoal", spec.controller), ("ScriptedTwist", arc)):
        result = Simulate(dc.replace(spec, controller=controller))
        print(f"{label:>14}: {json.dumps(result.Summary())}")


if __name__ == "__main__":
    main()
