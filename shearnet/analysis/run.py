"""Statistics of one run: time averages, block standard errors, temporal distributions.

>>> st = RunStatistics(discard_strain=2.0).compute(result)
>>> st.mean["Z"], st.sem["Z"], st.degree_distribution, st.distribution("f_k", k=3)
"""
from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import ConfigError, NotComputedError
from .kernels import degree_histogram
from .results import NetworkResult

#: scalar per-frame series averaged over time
SCALARS = ("n", "Z", "Z2", "Z_net", "molloy_reed", "molloy_reed_standard", "lcc_fraction",
           "lcc_fraction_net", "max_coreness", "sigma_xz")


def block_sem(x: np.ndarray, n_blocks: int = 10) -> float:
    """Standard error of the mean of a correlated series from ``n_blocks`` block averages."""
    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    nb = min(n_blocks, len(x))
    if nb < 2:
        return float("nan")
    blocks = np.array([b.mean() for b in np.array_split(x, nb)])
    return float(blocks.std(ddof=1) / np.sqrt(nb))


class RunStatistics:
    """Time averages and temporal distributions of a :class:`NetworkResult`.

    ``discard_strain`` drops the initial transient (frames with strain below it);
    ``n_blocks`` sets the block-average error estimate.
    """

    def __init__(self, discard_strain: float = 0.0, n_blocks: int = 10) -> None:
        if discard_strain < 0:
            raise ConfigError(f"discard_strain must be >= 0, got {discard_strain}")
        self.discard_strain = float(discard_strain)
        self.n_blocks = int(n_blocks)
        self._res: NetworkResult | None = None
        self._sel: np.ndarray | None = None

    def compute(self, result: NetworkResult) -> "RunStatistics":
        sel = result.strain >= self.discard_strain - 1e-12
        if not sel.any():
            raise ConfigError(f"discard_strain {self.discard_strain} removes every frame "
                              f"(last strain {result.strain[-1]:g})")
        self._res, self._sel = result, sel
        return self

    def _need(self) -> tuple[NetworkResult, np.ndarray]:
        if self._res is None:
            raise NotComputedError("RunStatistics: call compute(result) first")
        return self._res, self._sel

    @property
    def n_frames(self) -> int:
        return int(self._need()[1].sum())

    def series(self, name: str, k: int | None = None) -> np.ndarray:
        res, sel = self._need()
        a = res.series(name)[sel] if name != "core_fraction" else res.core_fraction[sel]
        if k is not None:
            a = a[:, k] if k < a.shape[1] else np.full(len(a), 0.0 if name in ("f_k", "core_fraction") else np.nan)
        return a

    @property
    def mean(self) -> dict[str, Any]:
        """Time averages: scalars, and per-k vectors ``f_k``, ``core_fraction``, ``core_stress*``
        (NaN-ignoring: a core stress averages the frames where that shell exists),
        ``lcc_extent`` (3) and ``percolating`` (3, the fraction of time)."""
        res, sel = self._need()
        out: dict[str, Any] = {k: float(np.mean(self.series(k))) for k in SCALARS}
        out["f_k"] = res.f_k[sel].mean(axis=0)
        out["core_fraction"] = res.core_fraction[sel].mean(axis=0)
        with np.errstate(invalid="ignore"):
            import warnings

            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                for name in ("core_stress", "core_stress_hydro", "core_stress_contact"):
                    out[name] = np.nanmean(res.series(name)[sel], axis=0)
                out["lcc_extent"] = np.nanmean(res.lcc_extent[sel], axis=0)
        out["percolating"] = res.percolating[sel].mean(axis=0)
        out["presence"] = (res.shell_size[sel] > 0).mean(axis=0)
        return out

    @property
    def sem(self) -> dict[str, float]:
        """Block-average standard errors of the scalar time averages."""
        return {k: block_sem(self.series(k), self.n_blocks) for k in SCALARS}

    @property
    def degree_distribution(self) -> np.ndarray:
        """P(Z_i), normalised by N·T (paper §III A)."""
        res, sel = self._need()
        counts = degree_histogram(np.ascontiguousarray(res.degree), np.ascontiguousarray(sel))
        return counts / (int(sel.sum()) * res.N)

    def distribution(self, name: str, k: int | None = None, bins: int | np.ndarray = 50,
                     range: tuple[float, float] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Temporal distribution P(x) of a per-frame series (``n``, ``Z``, ``f_k``, ``core_stress``...).

        Returns ``(density, edges)``. For per-k series (pass ``k``) only the frames where the
        shell exists enter, and the density is scaled by the fraction of such frames, so that
        its integral is the fraction of time the k-shell is observed (paper §IV A).
        """
        res, sel = self._need()
        x = self.series(name, k)
        if x.ndim != 1:
            raise ConfigError(f"{name} is per k: pass k=")
        weight = 1.0
        if k is not None:
            present = (res.shell_size[sel][:, k] > 0) if k <= res.kmax else np.zeros(len(x), bool)
            present &= np.isfinite(x)
            weight = present.mean() if len(x) else 0.0
            x = x[present]
        x = x[np.isfinite(x)]
        if len(x) == 0:
            edges = np.linspace(*(range or (0.0, 1.0)), (bins if np.isscalar(bins) else len(bins) - 1) + 1)
            return np.zeros(len(edges) - 1), edges
        dens, edges = np.histogram(x, bins=bins, range=range, density=True)
        return dens * weight, edges

    def write(self, group) -> None:
        """Write ``stats`` into an ``/analysis`` h5py group (time averages as attributes)."""
        if "stats" in group:
            del group["stats"]
        g = group.create_group("stats")
        g.attrs["discard_strain"] = self.discard_strain
        g.attrs["n_frames"] = self.n_frames
        mean, sem = self.mean, self.sem
        for k, v in mean.items():
            if np.ndim(v) == 0:
                g.attrs[f"mean_{k}"] = v
                if k in sem:
                    g.attrs[f"sem_{k}"] = sem[k]
            else:
                g.create_dataset(f"mean_{k}", data=np.asarray(v, float))
        g.create_dataset("degree_distribution", data=self.degree_distribution)
