"""Negotiation between navigation policies (NAUTS, Siva et al., IROS 2022, Eq. 2, Eq. 4, Alg. 1).

Pure numerics (numpy, scipy, osqp); no Drake here (the Drake system that runs a negotiation in a
diagram is `nauts_drake.control.negotiator.Negotiator`). See docs/negotiation.md.

* `regret`: ``ComputeRegret`` / ``RegretConfig``, the regret of each policy's forecast (Eq. 2),
  its variants registered by name (``VARIANTS``).
* `eq4`: ``NegotiationObjective`` and its parts, the exact Eq. 4 objective's value.
* `solver`: ``Solve`` (Alg. 1 in closed form, and the OSQP variant), ``WarmStartedNegotiation``
  (the same across time steps), ``SolveWindow`` (Alg. 1 over recent (o, r) pairs).
* `objectives`: the named rules from regrets to weights (``OBJECTIVES``; ``NegotiationStep``).
"""

import importlib

_HOMES = {
    "eq4": ("ConstrainedLeastSquaresWeights", "ConstraintResidual", "EqualNormRealization",
            "ExplorationNorm", "ExplorationNormLowerBound", "ExplorationNormOfWeights", "FitTerm",
            "NegotiationObjective", "RegretMoments"),
    "regret": ("VARIANTS", "ComputeRegret", "RegretConfig"),
    "solver": ("CONSTRAINTS", "SOLVERS", "NegotiationConfig", "NegotiationResult",
               "NegotiationStatus", "OsqpWorkspace", "Solve", "SolveWindow",
               "WarmStartedNegotiation"),
}
_HOME = {name: module for module, names in _HOMES.items() for name in names}
__all__ = sorted(_HOME)


def __getattr__(name: str):
    """The package's names, imported from their modules on first use: loading a diagram spec
    (which reads the objective and regret names) then needs neither scipy nor osqp."""
    if name not in _HOME:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{_HOME[name]}"), name)
    globals()[name] = value
    return value
