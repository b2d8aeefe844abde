"""Frictional contact network analysis (paper §III–IV): degrees, clusters, percolation,
Molloy–Reed susceptibility, k-cores, stress by core; backends numba / networkx (/ igraph)."""
