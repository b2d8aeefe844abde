"""Run configuration: the TOML file, checked against the schema with "did you mean", and
building a :class:`~shearnet.engine.Simulation` from it.

The sections, their keys, defaults, types, units and ranges are the dataclasses of
:mod:`shearnet.schema` (the one place for defaults); ``docs/config.md`` is generated from
them (:func:`reference`, ``shearnet config --defaults``). Every key is optional; the defaults
reproduce LF_DEM (spec §12). The open sections ``[contact]``, ``[integrator]``, ``[solver]``,
``[boundary]`` and the ``[[forces]]`` tables name a registered model and give its parameters.

Dimensional values (forces, times, the rate and the stress) are bare numbers in the run's
force unit X (``[flow] unit``) or strings with a unit suffix naming a force scale
(``kn = "10000h"``, ``kt = "0.5kn"``, ``rate = "0.1cl"``), spec §1.
"""
from __future__ import annotations

import copy
import inspect
import json
import re
import tomllib
from dataclasses import asdict, fields
from pathlib import Path
from typing import Any

from .engine import Simulation
from .engine.protocols import make_protocol
from .errors import ConfigError, InputFileError, PluginError, ShearnetError, suggest
from .io.lfdem.config import read_configuration
from .models.contact import ContactModel
from .packing import random_packing
from .plugins import Registry, get_registry
from .schema import (BY_NAME, OPEN_SECTIONS, SECTIONS, UNIT_WORDS, FlowParams, HydroParams, RunParams, defaults,
                     field_default, flow_quantity)
from .threads import auto_threads, set_threads
from .units import FORCE_SCALES, UNIT_SUFFIXES, parse_quantity

#: ``{section: {key: default}}``, from the schema
DEFAULTS: dict[str, dict[str, Any]] = {c.section: defaults(c) for c in SECTIONS}
#: a string value of a model parameter that starts like a number is a quantity with a unit
_QUANTITY_LIKE = re.compile(r"^\s*[-+]?(\d|\.\d)")
#: suffixes a [contact] parameter may use besides the run's force scales
CONTACT_SCALES = {"kn": "the contact's normal stiffness [contact] kn, for kt and kr"}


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
    """Overlay ``raw`` on ``base``, rejecting unknown sections/keys with a suggestion.

    A unit suffix on ``[flow] rate`` (or ``stress`` under stress control) sets ``[flow] unit``
    unless ``raw`` gives the unit itself; the merged ``[flow]`` holds plain numbers.
    """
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
        if sec == "flow" and "unit" not in val:
            active = "stress" if out["flow"].get("control") == "stress" else "rate"
            if isinstance(val.get(active), str):
                try:
                    _, sfx = flow_quantity(val[active], active)
                except ConfigError as exc:
                    raise ConfigError(f"{source}: {exc}") from None
                if sfx is not None:
                    out["flow"]["unit"] = sfx
    validate(out, source)
    return out


def validate(cfg: dict[str, Any], source: str = "config") -> None:
    """Check every section against the schema (plugins check their own parameters) and the
    units of the model parameters; ``[flow]`` is normalised to numbers in place."""
    for sec, sel in OPEN_SECTIONS.items():
        v = cfg[sec].get(sel)
        if not isinstance(v, str) or not v:
            raise ConfigError(f"{source}: [{sec}] {sel} must be a model name (a string), got {v!r}")
    for k, f in enumerate(cfg["forces"]):
        if not isinstance(f.get("model"), str) or not f["model"]:
            raise ConfigError(f"{source}: [[forces]] entry {k + 1}: model must be a model name (a string), "
                              f"got {f.get('model')!r}")
    checked = {}
    for sec, cls in BY_NAME.items():
        if sec not in OPEN_SECTIONS:
            try:
                checked[sec] = cls(**cfg[sec])
            except ConfigError as exc:
                raise ConfigError(f"{source}: {exc}") from None
    cfg["flow"] = asdict(checked["flow"])
    flow, run = checked["flow"], checked["run"]
    if flow.protocol != "oscillatory" and run.cycles is not None:
        raise ConfigError(f"{source}: [run] cycles is the length of an oscillatory run; with protocol = "
                          f"{flow.protocol!r} give [run] strain")
    if flow.protocol == "oscillatory" and flow.control == "stress" and run.cycles is None:
        raise ConfigError(f"{source}: stress-controlled oscillatory shear needs [run] cycles (the strain "
                          "amplitude is not known before the run)")
    if flow.protocol == "oscillatory":
        default_interval = RunParams.__dataclass_fields__["sample_interval"].default
        if run.sample_interval != default_interval:
            raise ConfigError(f"{source}: [run] sample_interval = {run.sample_interval!r} does not apply under "
                              f"oscillatory shear: samples are set per cycle by [run] samples_per_cycle "
                              f"(now {run.samples_per_cycle})")
        per = run.sample_phase * run.samples_per_cycle
        if abs(per - round(per)) > 1e-9:
            raise ConfigError(f"{source}: [run] sample_phase = {run.sample_phase!r} cycles is not a multiple of "
                              f"1/samples_per_cycle = 1/{run.samples_per_cycle}: the per-cycle moduli need "
                              "samples uniform in phase from the cycle start")
    units = checked["flow"].units()
    tables = [(f"[{sec}]", cfg[sec], CONTACT_SCALES if sec == "contact" else {}) for sec in OPEN_SECTIONS]
    tables += [(f"[[forces]] entry {k + 1}:", f, {}) for k, f in enumerate(cfg["forces"])]
    for where, table, extra in tables:
        check_units(table, f"{source}: {where}", units, extra)


def check_units(params: dict[str, Any], where: str, units, extra: dict[str, str], note: str = "") -> None:
    """Every string parameter that starts like a number is a quantity whose suffix the run
    defines (``units`` and ``extra``): else a :class:`ConfigError` naming ``where``, the key and
    the units defined."""
    for key, v in params.items():
        if isinstance(v, str) and _QUANTITY_LIKE.match(v):
            parse_quantity(v, f"{where} {key} = {v!r}{note}", {**units.defined(), **extra})


def apply_overrides(cfg: dict[str, Any], *, phi=None, rate=None, strain=None, n=None, seed=None) -> dict[str, Any]:
    """The command line's options over ``cfg``; ``strain`` is the end on the run clock, so the
    cycles of an oscillatory run (docs/protocols.md), as ``--resume --strain``."""
    raw: dict[str, dict[str, Any]] = {}
    length = "cycles" if cfg["flow"].get("protocol") == "oscillatory" else "strain"
    for (sec, key), v in {("system", "phi"): phi, ("flow", "rate"): rate, ("run", length): strain,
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
    reg = registry or get_registry()
    sysc = cfg["system"]
    flow = FlowParams(**cfg["flow"])
    units = flow.units()
    hydro = HydroParams(**cfg["hydro"])
    run = RunParams(**cfg["run"])

    def make(kind: str, section: dict[str, Any], selector: str, where: str):
        params = {k: v for k, v in section.items() if k != selector}
        name = section[selector]
        cls = reg.get(kind, name)
        check_param_types(cls, params, f"{where} {name!r}")
        # the model's own defaults must be in units this run defines, too (e.g. "1r")
        defaults_used = {k: d for k, (d, _) in model_parameters(cls).items() if k not in params}
        check_units(defaults_used, f"{where} {name!r}:", units, CONTACT_SCALES if where == "[contact] model" else {},
                    " (its default)")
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
        conf = read_configuration(sysc["configuration"])
        pos, rad, box, le_offset = conf.positions, conf.radii, conf.box, conf.le_offset
    else:
        pk = random_packing(sysc["N"], sysc["phi"], sysc["seed"], size_ratio=sysc["size_ratio"])
        pos, rad, box = pk.positions, pk.radii, pk.box
    set_threads(run.threads if run.threads is not None else auto_threads(len(rad)))
    return Simulation(pos, rad, box, contact=contact, forces=forces, integrator=integrator, solver=solver,
                      boundary=boundary, hydro=hydro, units=units, run=run, le_offset=le_offset,
                      protocol=make_protocol(flow))


_ANNOTATION_TYPES = {"float": (int, float), "int": (int,), "bool": (bool,), "str": (str,)}
_TYPE_WORDS = {"float": "a number", "int": "an integer", "bool": "true or false",
               "str": "a string (e.g. a number with a unit suffix, '2000cl')"}


#: (section, registry kind, selector key) of the configuration's model sections
MODEL_SECTIONS = (("contact", "force_model", "model"), ("integrator", "integrator", "method"),
                  ("solver", "solver", "name"), ("boundary", "boundary", "name"))


def _stored_form(value: Any) -> Any:
    """``value`` as a run file stores it (through JSON: tuples become lists, others strings)."""
    return json.loads(json.dumps(value, default=str))


def with_model_defaults(cfg: dict[str, Any], registry=None) -> dict[str, Any]:
    """A copy of ``cfg`` in the form a run file stores it (JSON), whose model sections
    ([contact], each [[forces]] entry, [integrator], [solver], [boundary]) also hold every
    constructor default of their model, so that two configurations that differ only in spelling
    out a default compare equal — e.g. a run file written before a parameter existed against a
    sweep file that names its default. A model not in the registry is left as it is. What the
    resume check and the sweep's committed-copy check compare."""
    reg = registry or get_registry()
    out = _stored_form(cfg)

    def fill(section, kind: str, selector: str) -> None:
        if not isinstance(section, dict) or selector not in section:
            return
        try:
            cls = reg.get(kind, section[selector])
        except (ConfigError, PluginError, KeyError):
            return
        for k, (default, _) in model_parameters(cls).items():
            if k not in section and default is not inspect.Parameter.empty:
                section[k] = _stored_form(default)

    for name, kind, selector in MODEL_SECTIONS:
        fill(out.get(name), kind, selector)
    for f in out.get("forces", []) or []:
        fill(f, "force_model", "model")
    return out


def model_parameters(cls) -> dict[str, tuple[Any, str | None]]:
    """``{name: (default, annotation)}`` of the constructor(s) of ``cls`` along its MRO
    (``inspect.Parameter.empty`` for a parameter without default or annotation)."""
    out: dict[str, tuple[Any, str | None]] = {}
    for klass in getattr(cls, "__mro__", (cls,)):
        init = klass.__dict__.get("__init__")
        if init is None:
            continue
        try:
            sig = inspect.signature(init)
        except (TypeError, ValueError):
            continue
        for pname, par in sig.parameters.items():
            if pname == "self" or par.kind in (par.VAR_KEYWORD, par.VAR_POSITIONAL) or pname in out:
                continue
            a = par.annotation
            ann = None if a is inspect.Parameter.empty else a if isinstance(a, str) else getattr(a, "__name__", str(a))
            out[pname] = (par.default, ann)
    return out


def check_param_types(cls, params: dict[str, Any], label: str) -> None:
    """Check plugin parameters against the annotations of the constructor(s) of ``cls``.

    Only plain annotations are checked (``float``, ``int``, ``bool``, ``str`` and unions of
    them, e.g. ``float | str``); others are left to the plugin. Unknown names are left to
    ``from_params`` (which suggests the closest one).
    """
    ann = {k: a for k, (_, a) in model_parameters(cls).items() if a is not None}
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


# ----------------------------------------------------------------- docs/config.md ---
_UNITS_TEXT = """\
## Units (spec §1)

Lengths are in units of **a**, the radius of the small particles. Forces are measured in one of
three *force scales*:

* **F_H = 6πη0a²γ̇**, the hydrodynamic force: the Stokes drag on a sphere of radius a moving
  at the speed aγ̇ of the imposed shear across one radius. It grows with the rate.
* **F_CL**, the critical load of the contacts (spec §5.4): a contact pressed with a normal force
  below F_CL is frictionless, above it Coulomb friction acts. It models the short-range
  repulsion that must be overcome before the surfaces touch and rub.
* **F_R**, the amplitude of the screened electrostatic repulsion at contact (spec §6),
  f_R = F_R a* exp(−h/λ).

A run is stated in the units of one of them, **X = `[flow] unit`**: `"cl"` (F_CL, the paper's
choice), `"r"` (F_R) or `"h"` (F_H). **A bare number is in the run's unit**: a force in F_X, a
time in 6πη0a²/F_X, the rate γ̇ in F_X/(6πη0a²) and a stress in F_X/(6πa²). The rate in those
units is the dimensionless γ̇_tilde = F_H/F_X = 6πη0a²γ̇/F_X: hydrodynamic over critical-load
(or repulsive) forces, small at low rates (frictionless, lubricated flow) and large at high
rates (frictional contacts, shear thickening). `rate = 0.1` with `unit = "cl"` is LF_DEM's
`-r 0.1cl`: internally F_H = 1 and F_CL = 10. A rate in `h` units is always 1. Under stress
control (`control = "stress"`, spec §1.5) the internal unit is F_X itself and hydrodynamic
units do not exist (the rate is what the run finds).

A dimensional value may instead carry a **unit suffix** naming the force scale it is given in
(`kn = "50000h"`, `kt = "0.5kn"`, `rate = "0.1cl"`). The suffixes a run defines are `h`
(under rate control), its own unit X, `s` (the imposed stress, under stress control) and, in
`[contact]`, `kn` (the contact's normal stiffness, for `kt` and `kr`). A suffix on
`[flow] rate` (or `stress`) sets `[flow] unit`. Every suffix LF_DEM knows:

| suffix | force scale |
|---|---|
{suffixes}

Strains (run length, output clocks, the integrator's `dt`) are dimensionless, lengths are in a.
The run file's outputs follow LF_DEM (spec §1.4): stresses in F_X/(6πa²), viscosities in η0,
the rate as γ̇_tilde (docs/format.md).
"""


def _cell(v: Any) -> str:
    if isinstance(v, bool):
        return f"`{str(v).lower()}`"
    if isinstance(v, str):
        return f'`"{v}"`'
    if v is None or v is inspect.Parameter.empty:
        return "–"
    return f"`{v!r}`"


_TYPE_CELLS = {"int": "integer", "float": "number", "str": "string", "bool": "boolean", "float | None": "number",
               "float | str": "number or string with a unit suffix",
               "float | str | None": "number or string with a unit suffix", "list": "array"}


def _type_cell(ann: str | None) -> str:
    return _TYPE_CELLS.get(ann or "", (ann or "–").replace("|", "or"))


def _suffixes(unit: str, section: str, name: str = "") -> str:
    if name == "frequency":
        return "X"
    if unit in ("rate", "stress"):
        return ", ".join(f"`{u}`" for u in FORCE_SCALES) + " (sets `unit`)"
    if unit in ("force", "time"):
        return "`h`, X" + (", `kn`" if section == "contact" else "")
    return "–"


def reference(registry=None) -> str:
    """The text of ``docs/config.md``: every section and key of :mod:`shearnet.schema` and
    every parameter of the built-in models, with default, type, unit and accepted suffixes."""
    reg = registry or Registry(load_entry_points=False)
    kinds = {c.section: c.kind for c in SECTIONS if hasattr(c, "kind")}
    out = ["# Configuration reference", "",
           "<!-- generated from shearnet/schema.py and the built-in models by `shearnet config --defaults`;",
           "     do not edit (tests/config/test_config.py checks that this file is the generator's output) -->", "",
           "A run is one TOML file (`shearnet run FILE.toml`); every key is optional and the defaults",
           "reproduce LF_DEM (spec §12). Unknown sections and keys are errors with a \"did you mean\".", "",
           _UNITS_TEXT.format(suffixes="\n".join(f"| `{u}` | {d} |" for u, d in UNIT_SUFFIXES.items())), ""]
    head = ["| key | default | type | unit | suffixes | meaning |", "|---|---|---|---|---|---|"]
    for cls in SECTIONS:
        sec = cls.section
        out += [f"## [{sec}]", "", " ".join(inspect.getdoc(cls).split()), "", *head]
        for f in fields(cls):
            m = f.metadata
            doc = m["doc"] + (f"; one of {', '.join(_cell(c) for c in m['choices'])}" if m["choices"] else "")
            out.append(f"| `{f.name}` | {_cell(field_default(f))} | {_type_cell(f.type)} | {UNIT_WORDS[m['unit']]} | "
                       f"{_suffixes(m['unit'], sec, f.name)} | {doc} |")
        out.append("")
        if sec in kinds:
            out += _model_tables(reg, kinds[sec], sec, f"[{sec}] {OPEN_SECTIONS[sec]}")
    out += ["## [[forces]]", "",
            "Extra force models, any number of tables `[[forces]]` with `model = NAME` and that model's "
            "parameters:", ""]
    out += _model_tables(reg, "force_model", "forces", "model", only=lambda c: not issubclass(c, ContactModel))
    return "\n".join(out).rstrip() + "\n"


def _model_tables(reg, kind: str, sec: str, selector: str, only=None) -> list[str]:
    out = []
    for name in reg.names(kind):
        cls = reg.get(kind, name)
        if only is not None and not only(cls):
            continue
        if sec == "contact" and not issubclass(cls, ContactModel):
            continue
        units = getattr(cls, "param_units", {})
        docs = getattr(cls, "param_docs", {})
        doc = " ".join((inspect.getdoc(cls) or "").split("\n\n")[0].split())
        out += [f"### {selector} = \"{name}\"", "", doc, ""]
        order = list(getattr(cls, "param_names", ()))
        params = sorted(model_parameters(cls).items(), key=lambda kv: order.index(kv[0]) if kv[0] in order else len(order))
        if not params:
            out += ["No parameters.", ""]
            continue
        out += ["| key | default | type | unit | suffixes | meaning |", "|---|---|---|---|---|---|"]
        for p, (default, ann) in params:
            u = units.get(p, "")
            out.append(f"| `{p}` | {_cell(default)} | {_type_cell(ann)} | {UNIT_WORDS[u]} | {_suffixes(u, sec)} | "
                       f"{docs.get(p, '–').replace('|', chr(92) + '|')} |")  # a literal | would end the cell
        out.append("")
    return out
