"""Periodic cells: the Lees–Edwards sheared cube (spec §2–§3)."""
