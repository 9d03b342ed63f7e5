"""MPPI (Williams et al. 2016): `sampler` (numerics), `controller` (the block).
"""
