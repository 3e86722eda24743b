"""Drake LeafSystems, one per module: thin wrappers over the numpy physics kernels.

May import: what :mod:`maglev_drake.dynamics` may.
"""
