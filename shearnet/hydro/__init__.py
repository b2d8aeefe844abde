"""Hydrodynamics: lubrication functions, resistance assembly and the linear solve (spec §4)."""
