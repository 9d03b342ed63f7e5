"""LaND (Kahn et al. 2021): the block (`controller`); model and training in
`nauts_drake.baselines.events`.
"""
