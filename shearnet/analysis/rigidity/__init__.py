"""Rigidity of the frictional contact network beyond k-cores (issue 15, docs/rigidity.md).

* :mod:`.matrix`: the 3D / 2D rigidity matrix and its exact sparse rank and null space;
* :mod:`.clusters`: rigid clusters from null-space samples;
* :mod:`.frame`: all measures of one frame (:func:`frame_rigidity`);
* :mod:`.pebble2d`: the (3,3) pebble game for 2D frames;
* :mod:`.cores`: constraint-counting cores;
* :mod:`.lifetimes`: membership lifetimes and autocorrelations over a run.
"""
from __future__ import annotations

from .frame import ALL_CONTACTS, FRICTIONAL_ONLY, FrameRigidity, frame_rigidity

__all__ = ["ALL_CONTACTS", "FRICTIONAL_ONLY", "FrameRigidity", "frame_rigidity"]
