"""Network analysis during a run: frames are analysed in chunks as the simulation makes them
and dropped; ``/analysis`` (and ``/analysis/stats``) is written once at the end.

:class:`NetworkAnalysisWriter` takes :class:`Frame` objects (independent of the engine);
:class:`OnlineNetworkAnalysis` is the engine-side operation that builds them from samples
(what ``[analysis] network = true`` attaches, docs/analysis.md; ``[analysis] rigidity = true``
adds the rigidity measures, docs/rigidity.md).
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Any

from ..errors import NotComputedError
from ..io.hdf5 import RunWriter
from ..io.output import frame_record
from .analyzers import NetworkAnalysis
from .frames import FRICTIONAL_STATES, Frame, Frames
from .results import NetworkResult
from .rigidity.frame import RigidityOptions
from .rigidity.run import run_lifetimes, write_lifetimes
from .run import RunStatistics

if TYPE_CHECKING:  # pragma: no cover
    from ..engine import Sample, Simulation


class NetworkAnalysisWriter:
    """On-the-fly analysis: feed frames with ``on_frame(frame)``, write ``/analysis``.

    Frames are analysed in chunks of ``chunk`` (one compiled call each) and only their
    *results* kept, so a long sweep need not keep the networks. ``finalize(h5file)`` writes
    the ``/analysis`` group (docs/analysis.md); with ``rigidity`` (options of the rigidity
    measures, docs/rigidity.md) also their series and ``/analysis/lifetimes``.
    """

    def __init__(self, backend: str = "numba", coreness_scope: str = "lcc",
                 frictional_states: tuple[int, ...] = FRICTIONAL_STATES, chunk: int = 64,
                 rigidity: RigidityOptions | None = None) -> None:
        self.analysis = NetworkAnalysis(backend, coreness_scope, frictional_states, rigidity)
        self.chunk = int(chunk)
        self._pending: list[Frame] = []
        self._parts: list[NetworkResult] = []

    def on_frame(self, frame: Frame) -> None:
        self._pending.append(frame)
        if len(self._pending) >= self.chunk:
            self.flush()

    __call__ = on_frame

    def flush(self) -> None:
        if self._pending:
            self._parts.append(self.analysis.compute(Frames.from_frames(self._pending)).result)
            self._pending = []

    @property
    def n_frames(self) -> int:
        return sum(len(p) for p in self._parts) + len(self._pending)

    @property
    def result(self) -> NetworkResult:
        self.flush()
        if not self._parts:
            raise NotComputedError("NetworkAnalysisWriter.result: no frame was given to on_frame()")
        if len(self._parts) > 1:
            self._parts = [NetworkResult.concatenate(self._parts)]
        return self._parts[0]

    def finalize(self, h5file, overwrite: bool = False, extra_attrs: dict[str, Any] | None = None) -> NetworkResult:
        """Write ``/analysis`` (and ``/analysis/stats``) into an open h5py file; returns the result."""
        res = self.result
        res.write(h5file, overwrite=overwrite, extra_attrs=extra_attrs)
        RunStatistics().compute(res).write(h5file["analysis"])
        if self.analysis.rigidity is not None and (lt := run_lifetimes(res)):
            write_lifetimes(h5file, lt)
        return res


class OnlineNetworkAnalysis:
    """The engine operation: each frame's network is analysed and dropped; the results go to
    ``/analysis`` of the run file at the end."""

    def __init__(self, backend: str = "numba", rigidity: RigidityOptions | None = None) -> None:
        self.acc = NetworkAnalysisWriter(backend=backend, rigidity=rigidity)

    def on_frame(self, sim: "Simulation", smp: "Sample") -> None:
        rec = frame_record(sim, smp, particle_stress=True)
        ps = rec.particle_stress
        self.acc.on_frame(Frame(positions=rec.positions, radii=sim.state.radius, box=sim.state.box,
                                pairs=rec.pairs, state=rec.state, le_offset=rec.le_offset, strain=rec.strain,
                                stress=ps.get("total"), stress_hydro=ps.get("hydro"),
                                stress_contact=ps.get("contact"), shear_rate=rec.shear_rate, time=rec.time))

    def replay(self, h5, n_frames: int, radius, box) -> None:
        """Feed the first ``n_frames`` frames stored in the open run file ``h5`` (a resumed
        run), built exactly as :meth:`on_frame` builds them (same arrays, same dtypes: the
        result is bit-identical to an uninterrupted run's)."""
        fr = h5["frames"]
        off = fr["contacts/offsets"][: n_frames + 1]
        pairs, state = fr["contacts/pairs"], fr["contacts/state"]

        def ps(name, t):
            return fr[name][t] if name in fr else None

        for t in range(n_frames):
            lo, hi = int(off[t]), int(off[t + 1])
            self.acc.on_frame(Frame(positions=fr["positions"][t], radii=radius, box=box, pairs=pairs[lo:hi],
                                    state=state[lo:hi], le_offset=float(fr["le_offset"][t]),
                                    strain=float(fr["strain"][t]), stress=ps("particle_stress", t),
                                    stress_hydro=ps("particle_stress_hydro", t),
                                    stress_contact=ps("particle_stress_contact", t),
                                    shear_rate=float(fr["shear_rate"][t]), time=float(fr["time"][t])))

    def finalize(self, writer: RunWriter) -> None:
        if self.acc.n_frames:
            writer.flush()
            self.acc.finalize(writer.file, overwrite=True)
