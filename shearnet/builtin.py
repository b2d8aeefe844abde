"""Registers shearnet's built-in models through the public plugin hook."""
from __future__ import annotations

from .plugins import hookimpl


@hookimpl
def shearnet_register(registry) -> None:
    # Each subsystem registers its own classes; imports are local so that a missing
    # optional dependency only disables what needs it.
    from . import _builtin_models

    _builtin_models.register(registry)
