"""Run configuration: TOML schema, validation with "did you mean", and building a
:class:`~shearnet.simulation.Simulation` from it.

Sections (every key optional; defaults reproduce LF_DEM, spec §12)::

    [system]     N, phi, size_ratio, seed, configuration (LF_DEM .dat/.bin file)
    [flow]       control ("rate" | "stress"), rate or stress (in force units), unit ("cl" | "r" | "h")
    [hydro]      lubrication, delta, lub_max_gap, sd_coeff, interaction_range,
                 rotational_stresslet ("YM" LF_DEM | "YH"), einstein_stresslet
    [contact]    model (registry name, default "critical_load") + that model's parameters
    [[forces]]   model (e.g. "repulsion") + parameters; any number of extra force models
    [integrator] method ("predictor_corrector" | "euler" | plugin) + its parameters
    [solver]     name ("cg" | "splu" | "pardiso" | "dense") + its parameters
    [boundary]   name ("lees_edwards" | plugin) + its parameters
    [run]        strain, sample_interval, frame_interval, checkpoint_interval, frame_phase,
                 checkpoint_wall (wall-clock checkpoint cadence, e.g. "10min"; 0 = off)
    [output]     frames, particle_stress, compression, flush_interval
    [analysis]   network (bool), backend — on-the-fly network analysis into /analysis

Dimensional values are numbers in the run's force unit or strings with an LF_DEM suffix
(``kn = "10000h"``, ``kt = "0.5kn"``).
"""
from __future__ import annotations

import copy
import math
import tomllib
from pathlib import Path
from typing import Any

from .errors import ConfigError, InputFileError, PluginError, ShearnetError, suggest

DEFAULTS: dict[str, dict[str, Any]] = {
    "system": {"N": 500, "phi": 0.56, "size_ratio": 1.4, "seed": 1, "configuration": ""},
    "flow": {"control": "rate", "rate": 0.1, "stress": 1.0, "unit": "cl"},
    "hydro": {"lubrication": "tangential", "delta": 1e-3, "lub_max_gap": 0.5, "sd_coeff": 1.0,
              "interaction_range": -1.0, "rotational_stresslet": "YM", "einstein_stresslet": False,
              "traceless_stresslet": False, "dashpot_torque": "lever"},
    "contact": {"model": "critical_load"},
    "integrator": {"method": "predictor_corrector"},
    "solver": {"name": "cg"},
    "boundary": {"name": "lees_edwards"},
    "run": {"strain": 20.0, "sample_interval": 0.01, "frame_interval": 0.01, "checkpoint_interval": 0.1,
            "sample_phase": 0.0, "frame_phase": 0.0, "max_overlap": 0.1, "neighbour_skin": 0.3,
            "checkpoint_wall": "10min"},
    "output": {"frames": True, "particle_stress": True, "compression": "", "flush_interval": 1.0},
    "analysis": {"network": False, "backend": "numba"},
}
#: sections whose extra keys are the parameters of a plugin (validated by the plugin)
OPEN_SECTIONS = {"contact": "model", "integrator": "method", "solver": "name", "boundary": "name"}
TYPES: dict[tuple[str, str], tuple[type, ...]] = {
    ("system", "N"): (int,), ("system", "seed"): (int,), ("system", "phi"): (int, float),
    ("system", "size_ratio"): (int, float), ("system", "configuration"): (str,),
    ("flow", "control"): (str,), ("flow", "rate"): (int, float), ("flow", "stress"): (int, float), ("flow", "unit"): (str,),
    ("hydro", "lubrication"): (str,), ("hydro", "rotational_stresslet"): (str,),
    ("hydro", "einstein_stresslet"): (bool,),
    ("output", "frames"): (bool,), ("output", "particle_stress"): (bool,), ("output", "compression"): (str,),
    ("analysis", "network"): (bool,), ("analysis", "backend"): (str,),
    ("output", "flush_interval"): (int, float, type(None)),
}


def default_config() -> dict[str, Any]:
    cfg = copy.deepcopy(DEFAULTS)
    cfg["forces"] = []
    return cfg


def read_toml(path: str | Path, what: str = "configuration file") -> dict[str, Any]:
    """The parsed TOML file ``path`` (:class:`InputFileError` if missing or not TOML)."""
    p = Path(path)
    if not p.is_file():
        raise InputFileError(f"{what} {p} does not exist")
    try:
        with p.open("rb") as fh:
            return tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise InputFileError(f"{p}: not valid TOML: {exc}") from None


def load_toml(path: str | Path) -> dict[str, Any]:
    p = Path(path)
    cfg = merge(default_config(), read_toml(p), source=str(p))
    sysc = cfg["system"]
    if sysc["configuration"] and not Path(sysc["configuration"]).is_absolute():
        sysc["configuration"] = str((p.parent / sysc["configuration"]).resolve())
    return cfg


def merge(base: dict[str, Any], raw: dict[str, Any], source: str = "config") -> dict[str, Any]:
    """Overlay ``raw`` on ``base``, rejecting unknown sections/keys with a suggestion."""
    out = copy.deepcopy(base)
    for sec, val in raw.items():
        if sec == "forces":
            if not isinstance(val, list) or not all(isinstance(v, dict) and "model" in v for v in val):
                raise ConfigError(f"{source}: [[forces]] entries must be tables with a 'model' key")
            out["forces"] = copy.deepcopy(val)
            continue
        if sec not in DEFAULTS:
            raise ConfigError(f"{source}: unknown section [{sec}]{suggest(sec, list(DEFAULTS) + ['forces'])}")
        if not isinstance(val, dict):
            raise ConfigError(f"{source}: [{sec}] must be a table")
        if sec in OPEN_SECTIONS:
            sel = OPEN_SECTIONS[sec]
            if sel in val and val[sel] != out[sec].get(sel):
                out[sec] = {sel: val[sel]}
            out[sec].update(copy.deepcopy(val))
            continue
        for key, v in val.items():
            if key not in DEFAULTS[sec]:
                raise ConfigError(f"{source}: unknown key '{key}' in [{sec}]{suggest(key, DEFAULTS[sec])}")
            out[sec][key] = v
    validate(out, source)
    return out


def _num(cfg, sec, key, source, lo=None, lo_open=True, hi=None, integer=False):
    v = cfg[sec][key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or (integer and not isinstance(v, int)):
        kind = "an integer" if integer else "a number"
        raise ConfigError(f"{source}: [{sec}] {key} must be {kind}, got {v!r}")
    if not math.isfinite(v):
        raise ConfigError(f"{source}: [{sec}] {key} must be finite, got {v!r}")
    if lo is not None and (v <= lo if lo_open else v < lo):
        raise ConfigError(f"{source}: [{sec}] {key} must be {'>' if lo_open else '>='} {lo:g}, got {v!r}")
    if hi is not None and v >= hi:
        raise ConfigError(f"{source}: [{sec}] {key} must be < {hi:g}, got {v!r}")


def validate(cfg: dict[str, Any], source: str = "config") -> None:
    """Type and range checks of the core sections (plugins check their own parameters)."""
    for (sec, key), types in TYPES.items():
        v = cfg[sec].get(key)
        if v is not None and (not isinstance(v, types) or (bool not in types and isinstance(v, bool))):
            names = " or ".join(t.__name__ for t in types)
            raise ConfigError(f"{source}: [{sec}] {key} must be {names}, got {v!r}")
    _num(cfg, "system", "N", source, lo=2, lo_open=False, integer=True)
    _num(cfg, "system", "phi", source, lo=0.0, hi=0.74)
    _num(cfg, "system", "size_ratio", source, lo=0.0)
    _num(cfg, "system", "seed", source, lo=0, lo_open=False, integer=True)
    _num(cfg, "flow", "rate", source, lo=0.0)
    _num(cfg, "run", "neighbour_skin", source, lo=0.0, lo_open=False)
    for key in ("strain", "sample_interval", "frame_interval", "checkpoint_interval", "max_overlap"):
        _num(cfg, "run", key, source, lo=0.0)
    if cfg["flow"]["control"] not in ("rate", "stress"):
        raise ConfigError(f"{source}: [flow] control must be 'rate' or 'stress', got {cfg['flow']['control']!r}")
    _num(cfg, "flow", "stress", source, lo=0.0)
    if cfg["flow"]["unit"] not in ("cl", "r", "h"):
        raise ConfigError(f"{source}: [flow] unit must be 'cl', 'r' or 'h', got {cfg['flow']['unit']!r}")
    for k in ("delta", "lub_max_gap", "sd_coeff"):
        _num(cfg, "hydro", k, source, lo=0.0)
    _num(cfg, "hydro", "interaction_range", source)
    for key in ("sample_phase", "frame_phase"):
        _num(cfg, "run", key, source, lo=0.0, lo_open=False)
    duration_seconds(cfg["run"]["checkpoint_wall"], f"{source}: [run] checkpoint_wall")
    _choice(cfg, "hydro", "lubrication", ("none", "normal", "tangential"), source)
    _choice(cfg, "hydro", "rotational_stresslet", ("YM", "YH"), source)
    _choice(cfg, "output", "compression", ("", "gzip"), source)
    fi = cfg["output"]["flush_interval"]
    if fi is not None:
        _num(cfg, "output", "flush_interval", source, lo=0.0, lo_open=False)
    for sec, sel in OPEN_SECTIONS.items():
        v = cfg[sec].get(sel)
        if not isinstance(v, str) or not v:
            raise ConfigError(f"{source}: [{sec}] {sel} must be a model name (a string), got {v!r}")
    for k, f in enumerate(cfg["forces"]):
        if not isinstance(f.get("model"), str) or not f["model"]:
            raise ConfigError(f"{source}: [[forces]] entry {k + 1}: model must be a model name (a string), "
                              f"got {f.get('model')!r}")


def _choice(cfg, sec, key, choices, source):
    v = cfg[sec][key]
    if v not in choices:
        shown = ", ".join(repr(c) for c in choices)
        hint = suggest(v, [c for c in choices if c]) if isinstance(v, str) else ""
        raise ConfigError(f"{source}: [{sec}] {key} must be one of {shown}, got {v!r}{hint}")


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
            units = ", ".join(DURATION_UNITS)
            raise ConfigError(f"{what} must be a duration such as '10min' (units: {units}; a bare number is "
                              f"seconds), got {value!r}")
        value = number * DURATION_UNITS[unit]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
        raise ConfigError(f"{what} must be a duration >= 0 (seconds, or a string such as '10min'), got {value!r}")
    return float(value)


def apply_overrides(cfg: dict[str, Any], *, phi=None, rate=None, strain=None, n=None, seed=None) -> dict[str, Any]:
    raw: dict[str, dict[str, Any]] = {}
    for (sec, key), v in {("system", "phi"): phi, ("flow", "rate"): rate, ("run", "strain"): strain,
                          ("system", "N"): n, ("system", "seed"): seed}.items():
        if v is not None:
            raw.setdefault(sec, {})[key] = v
    return merge(cfg, raw, source="command line") if raw else cfg


def build_simulation(cfg: dict[str, Any], registry=None, initial=None):
    """A ready-to-run :class:`Simulation` (packing generated or configuration file read).

    Every model is created (and its parameters checked) before the packing is generated,
    so a bad parameter is reported at once. ``initial = (positions, radii, box, le_offset)``
    replaces the initial configuration (a resume takes it from the checkpoint).
    """
    from .plugins import get_registry
    from .simulation import HydroParams, Simulation
    from .units import Units

    reg = registry or get_registry()
    sysc = cfg["system"]
    fl = cfg["flow"]
    units = Units(fl["unit"], float(fl["rate"]), control=fl["control"], stress=float(fl["stress"]))
    hydro = HydroParams(**cfg["hydro"])

    def make(kind: str, section: dict[str, Any], selector: str, where: str):
        params = {k: v for k, v in section.items() if k != selector}
        name = section[selector]
        cls = reg.get(kind, name)
        check_param_types(cls, params, f"{where} {name!r}")
        try:
            return reg.create(kind, name, params)
        except (ConfigError, PluginError) as exc:
            raise type(exc)(f"{where} {name!r}: {exc}") from None
        except ShearnetError:
            raise
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"{where} {name!r}: invalid parameters ({exc})") from None

    contact = make("force_model", cfg["contact"], "model", "[contact] model")
    forces = [make("force_model", f, "model", f"[[forces]] entry {k + 1}: model")
              for k, f in enumerate(cfg["forces"])]
    integrator = make("integrator", cfg["integrator"], "method", "[integrator] method")
    solver = make("solver", cfg["solver"], "name", "[solver] name")
    boundary = make("boundary", cfg["boundary"], "name", "[boundary] name")
    le_offset = 0.0
    if initial is not None:
        pos, rad, box, le_offset = initial
    elif sysc["configuration"]:
        from .io.lfdem_config import read_configuration

        conf = read_configuration(sysc["configuration"])
        pos, rad, box, le_offset = conf.positions, conf.radii, conf.box, conf.le_offset
    else:
        from .packing import random_packing

        pk = random_packing(sysc["N"], sysc["phi"], sysc["seed"], size_ratio=sysc["size_ratio"])
        pos, rad, box = pk.positions, pk.radii, pk.box
    return Simulation(pos, rad, box, contact=contact, forces=forces, integrator=integrator, solver=solver,
                      boundary=boundary, hydro=hydro, units=units, le_offset=le_offset,
                      max_overlap=float(cfg["run"]["max_overlap"]),
                      neighbour_skin=float(cfg["run"].get("neighbour_skin", 0.3)))


_ANNOTATION_TYPES = {"float": (int, float), "int": (int,), "bool": (bool,), "str": (str,)}
_TYPE_WORDS = {"float": "a number", "int": "an integer", "bool": "true or false",
               "str": "a string (e.g. a number with a unit suffix, '2000cl')"}


def check_param_types(cls, params: dict[str, Any], label: str) -> None:
    """Check plugin parameters against the annotations of the constructor(s) of ``cls``.

    Only plain annotations are checked (``float``, ``int``, ``bool``, ``str`` and unions of
    them, e.g. ``float | str``); others are left to the plugin. Unknown names are left to
    ``from_params`` (which suggests the closest one).
    """
    import inspect

    ann: dict[str, str] = {}
    for klass in getattr(cls, "__mro__", (cls,)):
        init = klass.__dict__.get("__init__")
        if init is None:
            continue
        try:
            sig = inspect.signature(init)
        except (TypeError, ValueError):
            continue
        for pname, par in sig.parameters.items():
            a = par.annotation
            if pname not in ann and a is not inspect.Parameter.empty:
                ann[pname] = a if isinstance(a, str) else getattr(a, "__name__", str(a))
    for key, value in params.items():
        a = ann.get(key)
        if a is None:
            continue
        words = [w.strip() for w in a.split("|")]
        if not all(w in _ANNOTATION_TYPES for w in words):
            continue
        ok = False
        for w in words:
            types = _ANNOTATION_TYPES[w]
            if isinstance(value, types) and (w == "bool" or not isinstance(value, bool)):
                ok = True
        if not ok:
            want = " or ".join(_TYPE_WORDS[w] for w in words)
            raise ConfigError(f"{label}: parameter {key} must be {want}, got {value!r}")
