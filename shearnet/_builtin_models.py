"""Table of built-in models (kept next to builtin.py so subsystems can add lines)."""
from __future__ import annotations


def register(registry) -> None:
    try:
        from .analysis import register as register_analysis
    except ImportError:
        register_analysis = None
    if register_analysis is not None:
        register_analysis(registry)
