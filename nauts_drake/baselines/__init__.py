"""The baselines the paper compares NAUTS with (MPPI, TRAL, BADGR, LaND), one package each.

Each package keeps its model, its training and its controller block apart; what BADGR and LaND
share (the event network, its training and the sampling planner) is in `events`, and the MPPI
sampler the learned planner reuses is in `mppi.sampler`. The configs are in
`nauts_drake.spec.baselines`.
"""
