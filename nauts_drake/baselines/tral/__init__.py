"""TRAL (Siva et al. 2019): `model`, `training`, `controller`.
"""
