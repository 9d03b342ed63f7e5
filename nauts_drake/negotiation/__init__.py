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

from nauts_drake.negotiation.eq4 import (
    ConstrainedLeastSquaresWeights,
    ConstraintResidual,
    EqualNormRealization,
    ExplorationNorm,
    ExplorationNormLowerBound,
    ExplorationNormOfWeights,
    FitTerm,
    NegotiationObjective,
    RegretMoments,
)
from nauts_drake.negotiation.regret import VARIANTS, ComputeRegret, RegretConfig
from nauts_drake.negotiation.solver import (
    CONSTRAINTS,
    SOLVERS,
    NegotiationConfig,
    NegotiationResult,
    NegotiationStatus,
    OsqpWorkspace,
    Solve,
    SolveWindow,
    WarmStartedNegotiation,
)

__all__ = [
    "CONSTRAINTS",
    "SOLVERS",
    "VARIANTS",
    "ComputeRegret",
    "ConstrainedLeastSquaresWeights",
    "ConstraintResidual",
    "EqualNormRealization",
    "ExplorationNorm",
    "ExplorationNormLowerBound",
    "ExplorationNormOfWeights",
    "FitTerm",
    "NegotiationConfig",
    "NegotiationObjective",
    "NegotiationResult",
    "NegotiationStatus",
    "OsqpWorkspace",
    "RegretConfig",
    "RegretMoments",
    "Solve",
    "SolveWindow",
    "WarmStartedNegotiation",
]
