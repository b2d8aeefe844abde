"""Plain records the engine fills at sample times and :class:`~shearnet.io.hdf5.RunWriter`
consumes. No behaviour beyond light validation; units are those of ``docs/format.md``.

Stress components are in LF_DEM order ``xx, xy, xz, yz, yy, zz``.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: LF_DEM's stress groups of the bulk stress and of the per-particle stresslets (spec §8.1);
#: a run file has these and one per further force-model group (``Simulation.stress_groups``).
DEFAULT_STRESS_GROUPS: tuple[str, ...] = ("hydro", "contact", "dashpot", "repulsion")

#: LF_DEM's contact state codes, as stored in ``/frames/contacts/state``.
CONTACT_FRICTIONLESS = 1
CONTACT_STICKING = 2
CONTACT_SLIDING = 3


@dataclass
class RheologySample:
    """One row of ``/rheology``."""

    strain: float
    time: float
    shear_rate: float
    viscosity: float
    #: total bulk stress (6,)
    stress: np.ndarray
    #: group name -> (6,) bulk stress of that group; stored as ``stress_<name>``
    group_stress: dict[str, np.ndarray] = field(default_factory=dict)
    N1: float = 0.0
    N2: float = 0.0
    pressure: float = 0.0
    pressure_contact: float = 0.0
    min_gap: float = float("nan")
    max_tangential_stretch: float = 0.0
    contacts_per_particle: float = 0.0
    frictional_contacts_per_particle: float = 0.0
    n_interactions: int = 0
    dt_mean: float = float("nan")
    #: largest step error estimate since the previous sample (Integrator.step_error; NaN: none)
    step_error: float = float("nan")
    #: contact stiffnesses k_n, k_t at the sample (run force units; they change with kn = "auto")
    kn: float = float("nan")
    kt: float = float("nan")
    #: the signed Lees–Edwards strain (``strain`` is the run clock); not given: ``strain``
    #: (steady shear, where the two are one)
    shear_strain: float | None = None

    def __post_init__(self) -> None:
        if self.shear_strain is None:
            self.shear_strain = self.strain


@dataclass
class FrameSample:
    """One row of ``/frames`` with the contact network of that instant."""

    strain: float
    time: float
    shear_rate: float
    le_offset: float
    #: (N, 3) positions in the primary cell
    positions: np.ndarray
    #: group -> (N, 6) per-particle stresslets; the total under ``"total"`` is stored as
    #: ``particle_stress``, the others as ``particle_stress_<group>``
    particle_stress: dict[str, np.ndarray] = field(default_factory=dict)
    #: (M, 2) int32 contact pairs, ``i < j``
    pairs: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), np.int32))
    #: (M,) int8: 1 frictionless, 2 frictional sticking, 3 frictional sliding
    state: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int8))
    #: (M,) spring normal force (force units)
    normal_force: np.ndarray = field(default_factory=lambda: np.zeros(0, np.float64))

    @property
    def n_contacts(self) -> int:
        return int(np.shape(self.pairs)[0])


@dataclass
class Checkpoint:
    """The complete dynamical state stored in ``/checkpoint``.

    ``arrays`` and ``scalars`` are opaque to the io layer: the engine decides their names
    (positions, spring history, RNG state, ...). ``n_rheology``, ``n_frames`` and
    ``n_contacts`` are the output lengths at the moment of the checkpoint (filled in by
    the writer); a resume truncates the output to them.
    """

    strain: float
    arrays: dict[str, np.ndarray]
    scalars: dict[str, object]
    n_rheology: int = 0
    n_frames: int = 0
    n_contacts: int = 0
