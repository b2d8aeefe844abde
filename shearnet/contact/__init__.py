"""Contact mechanics: springs, Coulomb friction, the critical-load law, repulsion (spec §5–§6)."""
