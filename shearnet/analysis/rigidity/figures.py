"""The rigidity figure set of one run (issue 15 item 5): largest rigid cluster beside the 3-core
against strain, their overlap, floppy modes per particle against Z, membership persistence."""
from __future__ import annotations

import numpy as np

from ..results import NetworkResult
from .run import RigidityAnalysis, core_overlap


def run_figure(ra: RigidityAnalysis, coreness: np.ndarray, Z: np.ndarray, path=None, k: int = 3):
    """Four panels from a computed :class:`RigidityAnalysis`, the network analysis' LCC-scope
    coreness (T × N) and its mean contact number Z (T); saved to ``path`` if given."""
    import matplotlib.pyplot as plt

    res, N = ra.result, ra.N
    g = res.strain
    core = coreness >= k
    fig, ax = plt.subplots(2, 2, figsize=(9, 7))
    a = ax[0, 0]
    a.plot(g, res.largest_rigid_fraction, "o-", label="largest rigid cluster / N")
    a.plot(g, core.mean(1), "s--", label=f"{k}-core / N")
    a.set_xlabel("strain γ")
    a.legend()
    a = ax[0, 1]
    ov = core_overlap(NetworkResult(N, res.volume, {**res.data, "coreness": coreness}, res.meta), k)
    a.plot(g, ov["core_in_rigid"], "o-", label=f"{k}-core inside the rigid cluster")
    a.plot(g, ov["rigid_in_core"], "s--", label=f"rigid cluster inside the {k}-core")
    a.set_ylim(0, 1.05)
    a.set_xlabel("strain γ")
    a.legend()
    a = ax[1, 0]
    a.plot(Z, res.floppy_modes / N, "o")
    a.axvline(4, color="grey", lw=0.8)
    a.set_xlabel("Z (frictional contacts per particle)")
    a.set_ylabel("floppy modes / N")
    a = ax[1, 1]
    lt = ra.lifetimes(coreness, k=k)
    for key, l in lt.items():
        a.plot(l.lag_strain, l.persistence, "o-", label=key)
    a.set_xlabel("strain lag")
    a.set_ylabel("persistence of membership")
    a.legend()
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=110)
    return fig
