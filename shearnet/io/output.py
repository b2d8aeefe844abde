"""The HDF5 output operation: hands the output-unit view of engine samples
(:attr:`Sample.output <shearnet.engine.sampling.Sample.output>`) to
:class:`~shearnet.io.hdf5.RunWriter` (layout: docs/format.md).

Unit conversions follow LF_DEM (spec §1.4): stresses and stresslets × 6π γ̇_tilde,
viscosities × 6π (already relative), rate × γ̇_tilde, time ÷ γ̇_tilde, forces × γ̇_tilde.
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from .hdf5 import RunWriter
from .sample import FrameSample, RheologySample

if TYPE_CHECKING:  # pragma: no cover
    from ..engine import Sample, Simulation

def rheology_record(sim: "Simulation", smp: "Sample") -> RheologySample:
    o = smp.output
    diag = sim.diagnostics()
    return RheologySample(
        strain=o.strain, time=o.time, shear_rate=o.shear_rate, viscosity=o.viscosity, shear_strain=sim.state.shear_strain,
        stress=o.stress["total"], group_stress={g: o.stress[g] for g in sim.stress_groups},
        N1=o.N1, N2=o.N2, pressure=o.pressure, pressure_contact=o.pressure_contact,
        min_gap=diag["min_gap"], max_tangential_stretch=diag["max_tangential_stretch"],
        contacts_per_particle=diag["contacts_per_particle"],
        frictional_contacts_per_particle=diag["frictional_contacts_per_particle"],
        n_interactions=int(diag["n_interactions"]), dt_mean=diag["dt_mean"], step_error=diag["step_error"],
        kn=sim.contact.kn_i * sim.units.force_factor, kt=sim.contact.kt_i * sim.units.force_factor,
    )


def frame_record(sim: "Simulation", smp: "Sample", particle_stress: bool = True) -> FrameSample:
    o = smp.output
    pl = sim.pairs
    c = pl.state > 0
    ps: dict[str, np.ndarray] = {}
    if particle_stress and o.particle_stress is not None:
        ps = {g: o.particle_stress[g] for g in ("total", *sim.stress_groups)}
    return FrameSample(
        strain=o.strain, time=o.time, shear_rate=o.shear_rate,
        le_offset=sim.state.offset, positions=sim.state.pos.copy(), particle_stress=ps,
        pairs=np.stack([pl.i[c], pl.j[c]], axis=1).astype(np.int32),
        state=pl.state[c].astype(np.int8), normal_force=pl.fn[c] * sim.units.force_factor,
    )


class HDF5Output:
    """Writes samples (``/rheology``), frames (``/frames``) and checkpoints of one run.

    Attach with :meth:`attach`; it registers one operation per clock on the simulation.
    """

    def __init__(self, path: str, sim: "Simulation", config: dict[str, Any], *, overwrite: bool = False,
                 resume: bool = False, frames: bool = True, particle_stress: bool = True,
                 compression: str | None = None, flush_interval: float | None = 1.0,
                 must_match: list[str] | None = None, may_change: list[str] = ()) -> None:
        self.sim = sim
        self.frames = frames
        self.particle_stress = particle_stress
        # a new file holds the starting state as its first checkpoint: resumable from the start
        initial = None if resume else (sim.state.strain, *sim.checkpoint_state())
        self.writer = RunWriter(
            path, config=config, radius=sim.state.radius, box=sim.state.box, phi=sim.state.phi,
            force_unit=sim.units.scale, rate_in_force_units=sim.units.rate, overwrite=overwrite,
            resume=resume, stress_groups=sim.stress_groups, compression=compression or None,
            flush_interval=flush_interval, must_match=must_match, may_change=may_change,
            initial_checkpoint=initial,
        )

    def attach(self, sample_interval: float, frame_interval: float, sample_phase: float = 0.0,
               frame_phase: float = 0.0) -> None:
        self.sim.add_writer(_Rheology(self), sample_interval, sample_phase)
        if self.frames:
            self.sim.add_writer(_Frames(self), frame_interval, frame_phase)

    def checkpoint(self, sim: "Simulation") -> None:
        arrays, scalars = sim.checkpoint_state()
        self.writer.write_checkpoint(sim.state.strain, arrays, scalars)

    def close(self) -> None:
        self.writer.close()


class _Rheology:
    def __init__(self, out: HDF5Output) -> None:
        self.out = out

    def write(self, sim, smp) -> None:
        self.out.writer.append_rheology(rheology_record(sim, smp))


class _Frames:
    def __init__(self, out: HDF5Output) -> None:
        self.out = out

    def write(self, sim, smp) -> None:
        self.out.writer.append_frame(frame_record(sim, smp, self.out.particle_stress))
