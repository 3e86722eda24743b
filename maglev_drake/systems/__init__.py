"""Drake LeafSystems: thin wrappers over the numpy physics kernels."""
