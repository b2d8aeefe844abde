"""The run configuration's schema: one dataclass per TOML section, the one place for defaults.

Each field carries its default, its type (the annotation), its unit and its allowed range or
choices (``metadata``); :mod:`shearnet.config` derives its defaults, type checks, validation
and the reference ``docs/config.md`` from these classes, and :class:`~shearnet.engine.Simulation`
takes :class:`HydroParams` and :class:`RunParams` directly. Constructing a section checks it
(a :class:`~shearnet.errors.ConfigError` ``[section] key must be …``).

Units of a field (``metadata["unit"]``, spec §1):

* ``""`` dimensionless; ``"a"`` a length in units of the small radius a; ``"strain"`` a strain;
* ``"rate"`` / ``"stress"`` the imposed shear rate γ̇ in units of F_X/(6πη0a²) / shear stress in
  units of F_X/(6πa²), X the run's force unit (a suffix, ``"0.1cl"``, names X);
* ``"force"`` / ``"time"`` a force in F_X / a time in 6πη0a²/F_X; a bare number is in the
  run's force unit X, a suffix (``"50000h"``) names another force scale.
"""
from __future__ import annotations

import math
from dataclasses import MISSING, dataclass, field, fields, make_dataclass
from typing import Any, ClassVar

from .errors import ConfigError, suggest
from .units import FORCE_SCALES, UNIT_SUFFIXES, Units, parse_quantity

#: unit of a field → how docs/config.md states it
UNIT_WORDS = {
    "": "–", "a": "a (small radius)", "strain": "strain", "seconds": "s (wall clock)",
    "rate": "F_X/(6πη0a²) (X = [flow] unit)", "stress": "F_X/(6πa²) (X = [flow] unit)",
    "force": "F_X (X = [flow] unit)", "time": "6πη0a²/F_X (X = [flow] unit)",
}
#: the shear protocols of ``[flow] protocol`` (shearnet/engine/protocols.py, docs/protocols.md)
PROTOCOLS = ("steady", "oscillatory", "reversal", "schedule")
#: units that accept a force-scale suffix
DIMENSIONAL = ("rate", "stress", "force", "time")
#: annotation → accepted Python types (``bool`` is never a number)
TYPES: dict[str, tuple[type, ...]] = {
    "int": (int,), "float": (int, float), "str": (str,), "bool": (bool,),
    "float | None": (int, float, type(None)), "float | str": (int, float, str), "int | None": (int, type(None)),
    "float | str | None": (int, float, str, type(None)), "list": (list, tuple),
}


def key(default: Any, doc: str, *, unit: str = "", lo: float | None = None, lo_open: bool = True,
        hi: float | None = None, choices: tuple | None = None) -> Any:
    """A schema field: default, one-line doc, unit, range ``lo < x`` (``lo <= x`` if not
    ``lo_open``) ``< hi`` or ``choices``."""
    assert unit in UNIT_WORDS, unit
    meta = {"doc": doc, "unit": unit, "lo": lo, "lo_open": lo_open, "hi": hi, "choices": choices}
    if isinstance(default, list):  # a fresh list per instance, as TOML and JSON give lists
        return field(default_factory=lambda: list(default), metadata=meta)
    return field(default=default, metadata=meta)


def check_fields(obj: Any) -> None:
    """Type, range and choice checks of a section dataclass from its field metadata."""
    sec = obj.section
    for f in fields(obj):
        v, m = getattr(obj, f.name), f.metadata
        types = TYPES[f.type]
        if not isinstance(v, types) or (bool not in types and isinstance(v, bool)):
            if f.type in ("float | str", "float | str | None"):
                raise ConfigError(f"[{sec}] {f.name} must be a number or a number with a unit suffix "
                                  f"(e.g. 0.1 or '0.1cl'), got {v!r}")
            raise ConfigError(f"[{sec}] {f.name} must be {' or '.join(t.__name__ for t in types)}, got {v!r}")
        if m["choices"] is not None and v not in m["choices"]:
            shown = ", ".join(repr(c) for c in m["choices"])
            hint = suggest(v, [c for c in m["choices"] if c]) if isinstance(v, str) else ""
            raise ConfigError(f"[{sec}] {f.name} must be one of {shown}, got {v!r}{hint}")
        if v is None or isinstance(v, (str, bool, list, tuple)):
            continue
        lo, hi = m["lo"], m["hi"]
        if not math.isfinite(v):
            raise ConfigError(f"[{sec}] {f.name} must be finite, got {v!r}")
        if lo is not None and (v <= lo if m["lo_open"] else v < lo):
            raise ConfigError(f"[{sec}] {f.name} must be {'>' if m['lo_open'] else '>='} {lo:g}, got {v!r}")
        if hi is not None and v >= hi:
            raise ConfigError(f"[{sec}] {f.name} must be < {hi:g}, got {v!r}")


class Section:
    """Base of the section dataclasses: ``section`` is the TOML table name."""

    section: ClassVar[str] = ""

    def __post_init__(self) -> None:
        check_fields(self)


@dataclass
class SystemParams(Section):
    """The particles: number, volume fraction, bidisperse size ratio, packing seed, or a file."""

    section: ClassVar[str] = "system"
    N: int = key(500, "number of particles", lo=2, lo_open=False)
    phi: float = key(0.56, "volume fraction φ of the generated packing", lo=0.0, hi=0.74)
    size_ratio: float = key(1.4, "radius ratio a_large/a_small of the 50:50 bidisperse mixture", lo=0.0)
    seed: int = key(1, "random seed of the packing", lo=0, lo_open=False)
    configuration: str = key("", "LF_DEM configuration file (.dat or .bin) instead of a generated packing "
                                 "(relative to the TOML file)")


def flow_quantity(v: str, key: str) -> tuple[float, str | None]:
    """``[flow] rate`` or ``stress`` as (number, suffix); the suffix must be a run force scale."""
    return parse_quantity(v, f"[flow] {key} = {v!r}", {u: UNIT_SUFFIXES[u] for u in FORCE_SCALES},
                          "the run's force unit is one of")


@dataclass
class FlowParams(Section):
    """The imposed flow: rate or stress control, and the run's force unit X (spec §1)."""

    section: ClassVar[str] = "flow"
    control: str = key("rate", "impose the shear rate or the shear stress (spec §1.5)", choices=("rate", "stress"))
    rate: float | str = key(0.1, "imposed shear rate γ̇_tilde = F_H/F_X (rate control); a suffix sets unit, "
                                 "e.g. \"0.1cl\"", unit="rate", lo=0.0)
    stress: float | str = key(1.0, "imposed shear stress (stress control); a suffix sets unit, e.g. \"5r\"",
                              unit="stress", lo=0.0)
    unit: str = key("cl", "the run's force unit X: every bare force, time, rate and stress is in it",
                    choices=FORCE_SCALES)
    protocol: str = key("steady", "shear protocol (docs/protocols.md): constant rate or stress, oscillation, "
                                  "reversals, or a schedule of steps", choices=PROTOCOLS)
    amplitude: float | None = key(None, "oscillatory, rate control: strain amplitude γ₀ of γ(t) = γ₀ sin ωt; "
                                        "`rate` is then the rate amplitude γ̇₀ = γ₀ω", unit="strain", lo=0.0)
    frequency: float | str | None = key(None, "oscillatory, stress control: angular frequency ω of σ(t) = σ₀ sin ωt, "
                                        "σ₀ = `stress`", unit="rate", lo=0.0)
    reverse_at: list = key([], "reversal: accumulated strains at which the rate (or stress) changes sign, "
                               "increasing", unit="strain")
    schedule: list = key([], "schedule: steps `{strain = …, rate = …}` (or `stress = …` under stress control), "
                             "each `strain` long in accumulated strain, in order; the last holds to the end; "
                             "rates and stresses in the units of `rate` and `stress`")

    def __post_init__(self) -> None:
        for k in ("rate", "stress", "frequency"):  # the number part is range-checked as a number
            v = getattr(self, k)
            if isinstance(v, str):
                setattr(self, k, self._number(v, k))
        check_fields(self)
        self._check_protocol()
        try:
            self.units()
        except ConfigError as exc:
            raise ConfigError(f"[flow] {self.control} = {getattr(self, self.control)!r} with unit = "
                              f"{self.unit!r}: {exc}") from None

    def _number(self, v: str, what: str) -> float:
        x, sfx = flow_quantity(v, what)
        if sfx is not None and sfx != self.unit:
            raise ConfigError(f"[flow] {what} = {v!r} is in {sfx!r} units but [flow] unit = {self.unit!r}: "
                              "give one unit")
        return x

    def _check_protocol(self) -> None:
        """The keys of the chosen protocol are given and make sense; the others are absent."""
        p, stress = self.protocol, self.control == "stress"
        osc = ("amplitude", "frequency")
        used = {"oscillatory": ("frequency",) if stress else ("amplitude",), "reversal": ("reverse_at",),
                "schedule": ("schedule",), "steady": ()}[p]
        for k in (*osc, "reverse_at", "schedule"):
            given = getattr(self, k) not in (None, [])
            if given and k not in used:
                why = (f"under {self.control} control" if p == "oscillatory" else f"with protocol = {p!r}")
                raise ConfigError(f"[flow] {k} does not apply {why} (it belongs to "
                                  + ("protocol = 'oscillatory' under " + ("stress" if k == "frequency" else "rate")
                                     + " control" if k in osc else f"protocol = {k.split('_')[0]!r}") + ")")
            if not given and k in used:
                need = {"amplitude": "the strain amplitude γ₀ (> 0)",
                        "frequency": "the angular frequency ω (> 0, in F_X/(6πη0a²))",
                        "reverse_at": "the accumulated strains of the reversals, e.g. [5.0]",
                        "schedule": "a list of steps, e.g. [{strain = 2.0, rate = 0.1}, {strain = 2.0, rate = 1.0}]"}[k]
                raise ConfigError(f"[flow] protocol = {p!r} needs {k}: {need}")
        if p == "reversal":
            r = self.reverse_at
            if not all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in r):
                raise ConfigError(f"[flow] reverse_at must be a list of numbers (accumulated strains), got {list(r)!r}")
            if r[0] <= 0 or any(b <= a for a, b in zip(r, r[1:])):
                raise ConfigError(f"[flow] reverse_at must be positive and strictly increasing, got {list(r)!r}")
            self.reverse_at = [float(x) for x in r]
        if p == "schedule":
            self.schedule = [self._step(k + 1, s, stress) for k, s in enumerate(self.schedule)]

    def _step(self, k: int, step: Any, stress: bool) -> dict[str, float]:
        where = f"[flow] schedule step {k}"
        if not isinstance(step, dict):
            raise ConfigError(f"{where} must be a table {{strain = …, rate = …}}, got {step!r}")
        unknown = [n for n in step if n not in ("strain", "rate", "stress")]
        if unknown:
            raise ConfigError(f"{where}: unknown key {unknown[0]!r}{suggest(unknown[0], ['strain', 'rate', 'stress'])}")
        if "rate" in step and "stress" in step:
            raise ConfigError(f"{where} gives both rate and stress; a step imposes one of them")
        want = "stress" if stress else "rate"
        other = "rate" if stress else "stress"
        if other in step:
            raise ConfigError(f"{where} gives {other} but [flow] control = {self.control!r}: steps impose the "
                              f"{want} (set control = {other!r} for {other} steps)")
        if want not in step or "strain" not in step:
            raise ConfigError(f"{where} needs strain (its length in accumulated strain) and {want}, got {step!r}")
        s, v = step["strain"], step[want]
        if isinstance(v, str):
            v = self._number(v, f"schedule step {k} {want}")
        for name, x in (("strain", s), (want, v)):
            if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
                raise ConfigError(f"{where}: {name} must be a finite number, got {x!r}")
        if s <= 0:
            raise ConfigError(f"{where}: strain must be > 0 (the step's length), got {s!r}")
        if v == 0:
            raise ConfigError(f"{where}: {want} must not be 0 (a step at rest never ends on the strain clock)")
        return {"strain": float(s), want: float(v)}

    def units(self) -> Units:
        """The run's :class:`~shearnet.units.Units`."""
        return Units(self.unit, float(self.rate), control=self.control, stress=float(self.stress))


@dataclass
class HydroParams(Section):
    """Hydrodynamic model (spec §4): lubrication, its regularisation and range, Stokes drag."""

    section: ClassVar[str] = "hydro"
    lubrication: str = key("tangential", "lubrication model (spec §4.3)", choices=("none", "normal", "tangential"))
    delta: float = key(1e-3, "δ, regularisation of 1/ξ and ln(1/ξ) at contact (spec §4.4)", unit="a", lo=0.0)
    lub_max_gap: float = key(0.5, "ξ_max, lubrication cut-off gap (must be < 1 with tangential lubrication)",
                             unit="a", lo=0.0)
    sd_coeff: float = key(1.0, "multiplier of the one-body Stokes drag (keeps R positive definite)", lo=0.0)
    interaction_range: float = key(-1.0, "neighbour range of hydrodynamic pairs; -1: (2 + ξ_max) ā (spec §3.2)",
                                   unit="a")
    rotational_stresslet: str = key("YM", "rotational stresslet: \"YM\" as LF_DEM, \"YH\" textbook (spec §13)",
                                    choices=("YM", "YH"))
    einstein_stresslet: bool = key(False, "add the one-body Einstein stresslet (10/9) a³ Ê (off in LF_DEM)")
    traceless_stresslet: bool = key(False, "remove the trace of the lubrication stresslets (LF_DEM keeps it, "
                                           "spec §4.6)")
    dashpot_torque: str = key("lever", "torques of the dashpot's affine forcing: \"lever\" (LF_DEM's "
                                       "contact-point rule) or \"block\" (spec §4.7)", choices=("lever", "block"))

    def __post_init__(self) -> None:
        check_fields(self)
        if self.lubrication == "tangential" and self.lub_max_gap >= 1:
            raise ConfigError("[hydro] lub_max_gap must be < 1 with tangential lubrication (the log terms "
                              f"change sign), got {self.lub_max_gap!r}")


def _open_section(section: str, kind: str, selector: str, default: str, what: str, doc: str) -> type[Section]:
    """A section that names a registered model of ``kind`` by ``selector``; the other keys of
    the table are that model's parameters (checked by the model)."""
    name = f"{section.title()}Section"
    return make_dataclass(name, [(selector, "str", key(default, what))], bases=(Section,),
                          namespace={"section": section, "kind": kind, "__doc__": doc, "__module__": __name__})


ContactSection = _open_section("contact", "force_model", "model", "critical_load", "contact model",
                               "The contact model (registry kind `force_model`); its parameters follow in the table.")
IntegratorSection = _open_section("integrator", "integrator", "method", "predictor_corrector", "integration method",
                                  "The time integrator (spec §7); its parameters follow in the table.")
SolverSection = _open_section("solver", "solver", "name", "cg", "linear solver",
                              "The linear solver of the resistance problem; its parameters follow in the table.")
BoundarySection = _open_section("boundary", "boundary", "name", "lees_edwards", "boundary conditions",
                                "The boundary conditions; their parameters follow in the table.")


@dataclass
class RunParams(Section):
    """Run length, output clocks (all on the strain clock, like LF_DEM) and the safety guards."""

    section: ClassVar[str] = "run"
    strain: float = key(20.0, "end strain of the run (the accumulated strain under reversal and schedule; "
                              "oscillatory: 4γ₀ per cycle when `cycles` is unset)", unit="strain", lo=0.0)
    cycles: float | None = key(None, "oscillatory: the run's length in cycles (the clock of every [run] interval "
                                     "and phase under oscillatory shear, docs/protocols.md)", lo=0.0)
    samples_per_cycle: int = key(100, "oscillatory: rheology samples per cycle, uniform in phase (replaces "
                                      "sample_interval)", lo=8, lo_open=False)
    sample_interval: float = key(0.01, "strain between rheology samples (/rheology)", unit="strain", lo=0.0)
    frame_interval: float = key(0.01, "strain between frames (/frames)", unit="strain", lo=0.0)
    checkpoint_interval: float = key(0.1, "strain between checkpoints", unit="strain", lo=0.0)
    sample_phase: float = key(0.0, "strain of the first sample", unit="strain", lo=0.0, lo_open=False)
    frame_phase: float = key(0.0, "strain of the first frame", unit="strain", lo=0.0, lo_open=False)
    max_overlap: float = key(0.1, "largest overlap −h/min(a_i, a_j) (h < 0 the surface gap) before the run "
                                  "stops as unstable (spec §3.4)", lo=0.0)
    neighbour_skin: float = key(0.3, "Verlet-list skin", unit="a", lo=0.0, lo_open=False)
    sample_step: str = key("lfdem", "'lfdem': each sample instant takes an interaction update of length 0 first, "
                                    "as LF_DEM (HEAD) does (new pairs enter the sample, slip speeds re-evaluated for "
                                    "the next dt); 'none': samples leave the state alone", choices=("lfdem", "none"))
    checkpoint_wall: float | str = key("10min", "wall time between checkpoints besides the strain clock (taken "
                                                "between steps; 0 = off); suffixes ms, s, min, h, d",
                                       unit="seconds")
    threads: int | None = key(None, "threads of the numba kernels (unset: every core the process may use "
                                    "from N = 2000 on, one below, where a second thread costs more than it saves); "
                                    "results do not depend on it", lo=1, lo_open=False)

    def __post_init__(self) -> None:
        super().__post_init__()
        duration_seconds(self.checkpoint_wall, "[run] checkpoint_wall")


#: suffixes of a wall-clock duration (``checkpoint_wall = "10min"``), in seconds
DURATION_UNITS = {"ms": 1e-3, "s": 1.0, "min": 60.0, "h": 3600.0, "d": 86400.0}


def duration_seconds(value: Any, what: str) -> float:
    """A wall-clock duration in seconds: a number (seconds) or a string with a suffix of
    :data:`DURATION_UNITS` (``"90s"``, ``"10min"``, ``"2h"``); ``0`` means off."""
    if isinstance(value, str):
        text = value.strip()
        unit = next((u for u in sorted(DURATION_UNITS, key=len, reverse=True) if text.endswith(u)), None)
        try:
            number = float(text[: -len(unit)] if unit else text)
        except ValueError:
            number = math.nan
        if unit is None or not math.isfinite(number):
            raise ConfigError(f"{what} must be a duration such as '10min' (units: {', '.join(DURATION_UNITS)}; "
                              f"a bare number is seconds), got {value!r}")
        value = number * DURATION_UNITS[unit]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
        raise ConfigError(f"{what} must be a duration >= 0 (seconds, or a string such as '10min'), got {value!r}")
    return float(value)


@dataclass
class OutputParams(Section):
    """What the run file holds (docs/format.md)."""

    section: ClassVar[str] = "output"
    frames: bool = key(True, "write particle frames (/frames)")
    particle_stress: bool = key(True, "write per-particle stresslets in the frames")
    compression: str = key("", "HDF5 compression of the frames", choices=("", "gzip"))
    flush_interval: float | None = key(1.0, "wall time between flushes of the run file to disk", unit="seconds",
                                       lo=0.0, lo_open=False)


@dataclass
class AnalysisParams(Section):
    """On-the-fly network analysis into /analysis (docs/analysis.md)."""

    section: ClassVar[str] = "analysis"
    network: bool = key(False, "analyse the frictional contact network at every frame")
    backend: str = key("numba", "graph backend")
    rigidity: bool = key(False, "also the rigidity measures (floppy modes, rigid clusters, constraint cores; "
                                "docs/rigidity.md), dearer than the network analysis; needs network = true")
    rigidity_contacts: str = key("all", "contacts that constrain in the rigidity measures: every contact or the "
                                        "frictional ones (states 2, 3)", choices=("all", "frictional"))


#: every section, in the order of docs/config.md (``[[forces]]`` is a list of open tables)
SECTIONS: tuple[type[Section], ...] = (SystemParams, FlowParams, HydroParams, ContactSection, IntegratorSection,
                                       SolverSection, BoundarySection, RunParams, OutputParams, AnalysisParams)
BY_NAME: dict[str, type[Section]] = {c.section: c for c in SECTIONS}
#: sections whose other keys are the parameters of a registered model: section → selector key
OPEN_SECTIONS: dict[str, str] = {c.section: fields(c)[0].name for c in SECTIONS if hasattr(c, "kind")}


def defaults(cls: type[Section]) -> dict[str, Any]:
    """``{key: default}`` of a section."""
    return {f.name: field_default(f) for f in fields(cls) if field_default(f) is not MISSING}


def field_default(f: Any) -> Any:
    """The default of a schema field (a fresh one for a list)."""
    return f.default_factory() if f.default_factory is not MISSING else f.default
