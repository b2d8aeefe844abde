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
    [run]        strain, sample_interval, frame_interval, checkpoint_interval, frame_phase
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

from .errors import ConfigError, InputFileError, suggest

DEFAULTS: dict[str, dict[str, Any]] = {
    "system": {"N": 500, "phi": 0.56, "size_ratio": 1.4, "seed": 1, "configuration": ""},
    "flow": {"control": "rate", "rate": 0.1, "stress": 1.0, "unit": "cl"},
    "hydro": {"lubrication": "tangential", "delta": 1e-3, "lub_max_gap": 0.5, "sd_coeff": 1.0,
              "interaction_range": -1.0, "rotational_stresslet": "YM", "einstein_stresslet": False},
    "contact": {"model": "critical_load"},
    "integrator": {"method": "predictor_corrector"},
    "solver": {"name": "cg"},
    "boundary": {"name": "lees_edwards"},
    "run": {"strain": 20.0, "sample_interval": 0.01, "frame_interval": 0.01, "checkpoint_interval": 0.1,
            "sample_phase": 0.0, "frame_phase": 0.0, "max_overlap": 0.1},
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
}


def default_config() -> dict[str, Any]:
    cfg = copy.deepcopy(DEFAULTS)
    cfg["forces"] = []
    return cfg


def load_toml(path: str | Path) -> dict[str, Any]:
    p = Path(path)
    if not p.is_file():
        raise InputFileError(f"configuration file {p} does not exist")
    try:
        with p.open("rb") as fh:
            raw = tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise InputFileError(f"{p}: not valid TOML: {exc}") from None
    cfg = merge(default_config(), raw, source=str(p))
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
    _num(cfg, "system", "N", source, lo=1, integer=True)
    _num(cfg, "system", "phi", source, lo=0.0, hi=0.74)
    _num(cfg, "system", "size_ratio", source, lo=0.0)
    _num(cfg, "system", "seed", source, lo=0, lo_open=False, integer=True)
    _num(cfg, "flow", "rate", source, lo=0.0)
    for key in ("strain", "sample_interval", "frame_interval", "checkpoint_interval", "max_overlap"):
        _num(cfg, "run", key, source, lo=0.0)
    if cfg["flow"]["control"] not in ("rate", "stress"):
        raise ConfigError(f"{source}: [flow] control must be 'rate' or 'stress', got {cfg['flow']['control']!r}")
    _num(cfg, "flow", "stress", source, lo=0.0)
    if cfg["flow"]["unit"] not in ("cl", "r", "h"):
        raise ConfigError(f"{source}: [flow] unit must be 'cl', 'r' or 'h', got {cfg['flow']['unit']!r}")
    for k in ("delta", "lub_max_gap", "sd_coeff"):
        _num(cfg, "hydro", k, source, lo=0.0)


def apply_overrides(cfg: dict[str, Any], *, phi=None, rate=None, strain=None, n=None, seed=None) -> dict[str, Any]:
    raw: dict[str, dict[str, Any]] = {}
    for (sec, key), v in {("system", "phi"): phi, ("flow", "rate"): rate, ("run", "strain"): strain,
                          ("system", "N"): n, ("system", "seed"): seed}.items():
        if v is not None:
            raw.setdefault(sec, {})[key] = v
    return merge(cfg, raw, source="command line") if raw else cfg


def build_simulation(cfg: dict[str, Any], registry=None):
    """A ready-to-run :class:`Simulation` (packing generated or configuration file read)."""
    from .plugins import get_registry
    from .simulation import HydroParams, Simulation
    from .units import Units

    reg = registry or get_registry()
    sysc = cfg["system"]
    le_offset = 0.0
    if sysc["configuration"]:
        from .io.lfdem_config import read_configuration

        conf = read_configuration(sysc["configuration"])
        pos, rad, box, le_offset = conf.positions, conf.radii, conf.box, conf.le_offset
    else:
        from .packing import random_packing

        pk = random_packing(sysc["N"], sysc["phi"], sysc["seed"], size_ratio=sysc["size_ratio"])
        pos, rad, box = pk.positions, pk.radii, pk.box
    fl = cfg["flow"]
    units = Units(fl["unit"], float(fl["rate"]), control=fl["control"], stress=float(fl["stress"]))
    hydro = HydroParams(**cfg["hydro"])

    def make(kind: str, section: dict[str, Any], selector: str):
        params = {k: v for k, v in section.items() if k != selector}
        return reg.create(kind, section[selector], params)

    contact = make("force_model", cfg["contact"], "model")
    forces = [make("force_model", f, "model") for f in cfg["forces"]]
    integrator = make("integrator", cfg["integrator"], "method")
    solver = make("solver", cfg["solver"], "name")
    boundary = make("boundary", cfg["boundary"], "name")
    return Simulation(pos, rad, box, contact=contact, forces=forces, integrator=integrator, solver=solver,
                      boundary=boundary, hydro=hydro, units=units, le_offset=le_offset,
                      max_overlap=float(cfg["run"]["max_overlap"]))
