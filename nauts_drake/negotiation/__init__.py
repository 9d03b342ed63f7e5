"""Negotiation between navigation policies (NAUTS, Siva et al., IROS 2022, Eq. 2, Eq. 4, Alg. 1).

Pure numerics (numpy, scipy, osqp); no Drake here. See docs/negotiation.md.

* ``compute_regret`` / ``RegretConfig``: the regret of each policy's forecast (Eq. 2).
* ``negotiation_objective`` and friends: the exact Eq. 4 objective and its parts.
* ``solve`` / ``Negotiator`` / ``NegotiationConfig``: Alg. 1 (closed form) and the OSQP variant;
  ``solve_window``: Alg. 1 over a window of recent (o, r) pairs.
"""

from nauts_drake.negotiation.objective import (
    constrained_least_squares_weights,
    constraint_residual,
    equal_norm_realization,
    exploration_norm,
    exploration_norm_lower_bound,
    exploration_norm_of_weights,
    fit_term,
    negotiation_objective,
    regret_moments,
)
from nauts_drake.negotiation.regret import VARIANTS, RegretConfig, compute_regret
from nauts_drake.negotiation.solver import (
    CONSTRAINTS,
    SOLVERS,
    NegotiationConfig,
    NegotiationResult,
    NegotiationStatus,
    Negotiator,
    OsqpWorkspace,
    solve,
    solve_window,
)

__all__ = [
    "CONSTRAINTS",
    "SOLVERS",
    "VARIANTS",
    "NegotiationConfig",
    "NegotiationResult",
    "NegotiationStatus",
    "Negotiator",
    "OsqpWorkspace",
    "RegretConfig",
    "compute_regret",
    "constrained_least_squares_weights",
    "constraint_residual",
    "equal_norm_realization",
    "exploration_norm",
    "exploration_norm_lower_bound",
    "exploration_norm_of_weights",
    "fit_term",
    "negotiation_objective",
    "regret_moments",
    "solve",
    "solve_window",
]
