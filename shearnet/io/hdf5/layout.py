"""What a run file holds: the format tag and version, the datasets of ``/rheology``,
``/frames`` and ``/checkpoint``, their chunking, and the version check (docs/format.md)."""
from __future__ import annotations

from pathlib import Path

import h5py

from ... import __version__
from ...errors import InputFileError

FORMAT = "shearnet-run"
FORMAT_VERSION = 1

#: per-row scalar datasets of /rheology (name, dtype); the vector ones are below
RHEOLOGY_SCALARS: tuple[tuple[str, str], ...] = (
    ("strain", "f8"),
    ("time", "f8"),
    ("shear_rate", "f8"),
    ("shear_strain", "f8"),
    ("viscosity", "f8"),
    ("N1", "f8"),
    ("N2", "f8"),
    ("pressure", "f8"),
    ("pressure_contact", "f8"),
    ("min_gap", "f8"),
    ("max_tangential_stretch", "f8"),
    ("contacts_per_particle", "f8"),
    ("frictional_contacts_per_particle", "f8"),
    ("n_interactions", "i8"),
    ("dt_mean", "f8"),
    ("step_error", "f8"),
    ("kn", "f8"),
    ("kt", "f8"),
)
FRAME_SCALARS: tuple[str, ...] = ("strain", "time", "shear_rate", "le_offset")
CONTACT_FIELDS: tuple[tuple[str, str, tuple[int, ...]], ...] = (
    ("pairs", "i4", (2,)),
    ("state", "i1", ()),
    ("normal_force", "f8", ()),
)

RHEOLOGY_CHUNK = 1024
CONTACT_CHUNK = 4096
COMMITTED = "n_committed"
CHECKPOINT_SLOTS = ("a", "b")
CHECKPOINT_ATTRS = ("seq", "complete", "strain", "n_rheology", "n_frames", "n_contacts")
MANIFEST = "_manifest"
#: root attributes of the current run segment (the run or its latest resume)
SEGMENT_ATTRS = ("segment_started", "segment_start_strain", "target_strain")


#: ``units`` and ``description`` attributes of every dataset outside /checkpoint and /analysis
#: (docs/format.md). ``{F}`` is the run's force scale (``F_cl``, ``F_r``, ``F_h``), ``{g}`` a
#: stress group. Geometry: flow x, gradient z, vorticity y; six-component stresses in LF_DEM's
#: order xx, xy, xz, yz, yy, zz, so the shear stress is column 2 (xz).
STRESS_ORDER = "xx, xy, xz, yz, yy, zz (flow x, gradient z, vorticity y; shear stress = column 2, xz)"
TIME_UNIT = "6 pi eta0 a^2 / {F}"
RATE_UNIT = "{F} / (6 pi eta0 a^2)"
STRESS_UNIT = "{F} / (6 pi a^2)"
STRESSLET_UNIT = "{F} a / (6 pi)"
DATASET_DOCS: dict[str, tuple[str, str]] = {
    "particles/radius": ("a", "particle radius, in units of the small radius a"),
    "rheology/strain": ("1", "the run clock at the sample: the shear strain gamma (steady shear), the accumulated "
                             "strain, integral of |gamma-dot| dt (reversal, schedule), the cycles omega t / 2 pi "
                             "(oscillatory); docs/protocols.md"),
    "rheology/shear_strain": ("1", "signed Lees-Edwards shear strain gamma, integral of gamma-dot dt (strain under "
                                   "steady shear; goes back after a reversal; gamma0 sin(omega t) under rate-controlled "
                                   "oscillation)"),
    "rheology/time": (TIME_UNIT, "time since the start of the run"),
    "rheology/shear_rate": (RATE_UNIT, "shear rate gamma-dot (the imposed one under rate control)"),
    "rheology/viscosity": ("eta0", "relative viscosity eta_r = sigma_xz / (eta0 gamma-dot), solvent included"),
    "rheology/stress": (STRESS_UNIT, "total bulk stress, components " + STRESS_ORDER),
    "rheology/stress_{g}": (STRESS_UNIT, "bulk stress of the {g} group, components " + STRESS_ORDER),
    "rheology/N1": ("eta0 gamma-dot", "first normal stress difference sigma_xx - sigma_zz, over eta0 gamma-dot"),
    "rheology/N2": ("eta0 gamma-dot", "second normal stress difference sigma_zz - sigma_yy, over eta0 gamma-dot"),
    "rheology/pressure": (STRESS_UNIT, "particle pressure -(sigma_xx + sigma_yy + sigma_zz) / 3"),
    "rheology/pressure_contact": (STRESS_UNIT, "contact part of the particle pressure"),
    "rheology/min_gap": ("1", "smallest reduced gap xi = 2 r / (a_i + a_j) - 2 over interacting pairs "
                              "(negative: overlap)"),
    "rheology/max_tangential_stretch": ("a", "largest tangential spring stretch |xi_t|"),
    "rheology/contacts_per_particle": ("1", "contacts per particle (2 x contacts / N)"),
    "rheology/frictional_contacts_per_particle": ("1", "frictional (sticking or sliding) contacts per particle"),
    "rheology/n_interactions": ("1", "number of interacting pairs (contacts and lubrication)"),
    "rheology/dt_mean": ("internal time (= strain at unit rate)", "mean time step of the run so far (of this "
                                                                 "segment and those before it)"),
    "rheology/step_error": ("disp_max", "largest step error estimate since the previous sample: the "
                                        "predictor-corrector discrepancy (dt/2) max_i(|du_i| + a_i |dw_i|) / disp_max; "
                                        "above ~1 sliding contacts chatter and the step is not converged "
                                        "([integrator] error_tol); NaN for integrators without an estimate"),
    "rheology/kn": ("{F} / a", "normal spring stiffness k_n at the sample (f_n = k_n x overlap); it rises "
                              "during the run with [contact] kn = \"auto\""),
    "rheology/kt": ("{F} / a", "tangential spring stiffness k_t at the sample; it rises during the run with "
                              "[contact] kt = \"auto\" (or follows kn = \"auto\" when given relative to kn)"),
    "frames/strain": ("1", "the run clock at the frame (as rheology/strain)"),
    "frames/time": (TIME_UNIT, "time since the start of the run"),
    "frames/shear_rate": (RATE_UNIT, "shear rate gamma-dot"),
    "frames/le_offset": ("a", "Lees-Edwards offset of the images above the box, along x"),
    "frames/positions": ("a", "particle positions in the primary cell [0, L), columns x (flow), y (vorticity), "
                              "z (gradient)"),
    "frames/particle_stress": (STRESSLET_UNIT, "per-particle stresslet, sum of all groups, components "
                               + STRESS_ORDER),
    "frames/particle_stress_{g}": (STRESSLET_UNIT, "per-particle stresslet of the {g} group, components "
                                   + STRESS_ORDER),
    "frames/contacts/pairs": ("1", "particle indices i < j of each contact; frame t owns rows offsets[t]:offsets[t+1]"),
    "frames/contacts/state": ("1", "contact state: 1 frictionless, 2 frictional sticking, 3 frictional sliding"),
    "frames/contacts/normal_force": ("{F}", "spring normal force of each contact"),
    "frames/contacts/offsets": ("1", "first contact row of each frame (T + 1 entries)"),
    "oscillatory/cycle": ("1", "index j of each complete cycle (clock in [j, j + 1)), written at the end of the run"),
    "oscillatory/storage_modulus": (STRESS_UNIT, "first-harmonic storage modulus G' of the cycle (in phase with the "
                                                 "strain)"),
    "oscillatory/loss_modulus": (STRESS_UNIT, "first-harmonic loss modulus G'' of the cycle (in phase with the rate); "
                                              "G''/omega is the dynamic viscosity"),
    "oscillatory/harmonics": ("1", "intensities I_n / I_1 of the odd harmonics n = 1, 3, 5, ... of the shear stress "
                                   "(rate control) or of the strain (stress control), one row per cycle"),
}


def dataset_doc(name: str, force_unit: str) -> tuple[str, str] | None:
    """``(units, description)`` of the dataset at path ``name`` in a run with the given force
    unit, or None for a dataset the table does not describe."""
    doc = DATASET_DOCS.get(name)
    group = None
    if doc is None:
        head, _, tail = name.rpartition("_")
        doc = DATASET_DOCS.get(f"{head}_{{g}}")
        group = tail
    if doc is None:
        return None
    units, text = doc
    return units.replace("{F}", f"F_{force_unit}"), text.replace("{g}", group or "")


def file_version(f: h5py.File, path: Path) -> int:
    """The format version of the open file ``f``; :class:`InputFileError` if it is not a run
    file or was written by a newer shearnet."""
    if f.attrs.get("format") != FORMAT:
        raise InputFileError(
            f"{path} is an HDF5 file but not a shearnet run file (no format={FORMAT!r} attribute)"
        )
    version = int(f.attrs.get("format_version", -1))
    if version > FORMAT_VERSION:
        raise InputFileError(
            f"{path} was written in run-file format version {version} by shearnet "
            f"{f.attrs.get('shearnet_version', '?')}; this shearnet ({__version__}) reads up to "
            f"version {FORMAT_VERSION}. Upgrade shearnet to read it."
        )
    if version < 1:
        raise InputFileError(f"{path} has an invalid format_version {version}")
    return version
