"""Reader (and writer) of LF_DEM parameter files, and the LF_DEM unit system (spec §1.2).

File syntax
-----------
An LF_DEM parameter file is a sequence of statements ``key = value;``. Between
statements there may be C comments ``/* ... */`` (over several lines) and, as a shearnet
extension, line comments starting with ``#`` or ``//``. A statement may span lines (LF_DEM
strips all blanks before parsing), but it holds exactly one ``=``. Values are

* numbers with an optional unit suffix naming a force scale: ``1e-2h``, ``2000cl``,
  ``0.5kn``, ``5000r``, ``-1h``, ``1e-3`` (suffixes: :data:`UNIT_SUFFIXES`);
* booleans ``true`` / ``false``;
* quoted strings ``"tlc"`` or bare words ``tangential``.

:func:`read_lfdem_params` returns an ordered ``dict`` mapping the *canonical* key name to a
:class:`LfdemValue` ``(value, unit, line)``. Aliases are folded onto the canonical name
(``repulsiveforce_length`` is the v2.0 spelling of ``repulsive_length``; LF_DEM's newest
sources prefix output keys with ``output.``). Every key LF_DEM knows is in :data:`KEYS`
with its kind, default and whether shearnet supports it:

* ``supported`` – shearnet implements it;
* ``ignored``   – LF_DEM output-format switches without meaning for shearnet's HDF5 output
  (accepted; :func:`ignored_keys` lists them so the CLI may warn);
* ``unsupported`` – physics or modes shearnet does not implement (Brownian motion, cohesion,
  magnetic particles, adhesion, walls, log-time output, ...). :func:`unsupported_keys`
  lists those whose value differs from LF_DEM's inert default (``brownian = 0`` or
  ``monolayer = false`` change nothing and are not reported);
  :func:`check_supported` raises an :class:`~shearnet.errors.InputFileError` naming them.

Any other key is an :class:`~shearnet.errors.InputFileError` naming the key, the file and
the line, with a "did you mean" suggestion. Malformed statements (no ``;``, no ``=``, a bad
number, a suffix on a dimensionless key, a value of the wrong type or out of range, the same
key twice) are errors with ``file:line``.

Units
-----
:class:`UnitSystem` implements spec §1.2. The run's force scale comes from the command line
(``-r X<u>``: rate control, internal unit = hydro ``F_H``, ``F_u = 1/X``; ``-s Y<u>``: stress
control, internal unit = ``F_u``, the ``s`` scale = ``Y``). Further force scales are defined
by the parameter file (``repulsion``, ``critical_load``, ``kn``, ``kt``, ``kr``, ...), each
possibly in terms of another (``kt = 0.5kn``). A force ``f`` in ``u`` units is ``f·F_u``
internal units; a time ``t`` in ``u`` units is ``t/F_u`` internal time units (so ``t·X``
strain for ``-r X u``); a time given in ``h`` is a strain. As in LF_DEM, forces and times in a
file must carry a suffix; the exceptions are the time step ``dt`` (and ``dt_min``,
``dt_max``), which without suffix are in internal units (LF_DEM v2 reads them so: the
regression ``repulsive.txt`` has ``dt = 0.5e-4`` = 5e-5 strain under ``-r 0.2r``). LF_DEM's
defaults are stated in the run's input unit ``u`` (unit ``None`` in :data:`DEFAULTS`).
:func:`convert_units` resolves a whole parameter mapping, defaults filled in, to internal
units.
"""
from __future__ import annotations

import math
import os
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from ._files import read_bytes
from ..errors import ConfigError, InputFileError, suggest

__all__ = [
    "LfdemValue",
    "KeySpec",
    "KEYS",
    "ALIASES",
    "DEFAULTS",
    "UNIT_SUFFIXES",
    "parse_lfdem_params",
    "read_lfdem_params",
    "format_lfdem_params",
    "write_lfdem_params",
    "format_value",
    "parse_quantity",
    "unsupported_keys",
    "ignored_keys",
    "check_supported",
    "UnitSystem",
    "ResolvedParameters",
    "convert_units",
    "force_to_internal",
    "time_to_internal",
]


# ---------------------------------------------------------------------------------------
# Values and key specifications
# ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class LfdemValue:
    """One parsed value: ``value`` (float, int, bool or str), its unit suffix (``None``
    when absent) and the 1-based line of the statement (0 for defaults)."""

    value: Any
    unit: str | None = None
    line: int = 0

    def __str__(self) -> str:
        return format_value(self)


#: unit suffixes and the force scale each names (spec §1.2)
UNIT_SUFFIXES: dict[str, str] = {
    "h": "hydrodynamic force F_H = 6πη0a²γ̇ (on a time: strain)",
    "r": "repulsion amplitude F_R",
    "cl": "critical load F_CL",
    "b": "Brownian force kT/a",
    "c": "cohesion",
    "ft": "maximum tangential force",
    "m": "magnetic force",
    "kn": "normal stiffness kn",
    "kt": "tangential stiffness kt",
    "kr": "rolling stiffness kr",
    "s": "proportional to the imposed stress (stress control only)",
}

#: which key defines the force scale named by a suffix
SCALE_KEYS: dict[str, str] = {
    "r": "repulsion",
    "cl": "critical_load",
    "b": "brownian",
    "c": "cohesion",
    "ft": "ft_max",
    "m": "magnetic",
    "kn": "kn",
    "kt": "kt",
    "kr": "kr",
}
#: the reverse: key → suffix of the scale it defines
KEY_SCALES: dict[str, str] = {v: k for k, v in SCALE_KEYS.items()}

SUPPORTED, IGNORED, UNSUPPORTED = "supported", "ignored", "unsupported"

# kinds: bool, int, float (dimensionless), str; force, time, strain (time or strain): a unit
# suffix is required (as in LF_DEM); itime: a time, without suffix in internal units (dt)
_KINDS = ("bool", "int", "float", "str", "force", "time", "strain", "itime")


@dataclass(frozen=True)
class KeySpec:
    """What LF_DEM (and shearnet) know about one parameter key.

    ``default``/``default_unit`` are LF_DEM HEAD's defaults (spec §12); a ``default_unit``
    of ``None`` on a dimensional key means "the run's input unit". ``check`` returns an
    error text for an out-of-range value, or ``None``.
    """

    name: str
    kind: str
    default: Any
    default_unit: str | None = None
    status: str = SUPPORTED
    doc: str = ""
    choices: tuple | None = None
    check: Callable[[Any], str | None] | None = field(default=None, compare=False, repr=False)

    @property
    def dimensional(self) -> bool:
        return self.kind in ("force", "time", "strain", "itime")


def _pos(v):
    return None if v > 0 else "must be > 0"


def _nonneg(v):
    return None if v >= 0 else "must be >= 0"


def _pos_or_off(v):
    return None if (v > 0 or v == -1) else "must be > 0, or -1 (off / automatic)"


def _mu_dyn(v):
    return None if (v >= 0 or v == -1) else "must be >= 0, or -1 (= mu_static)"


def _lub_gap(v):
    return None if 0 < v else "must be > 0"


def _spec(name, kind, default, unit=None, status=SUPPORTED, doc="", choices=None, check=None):
    assert kind in _KINDS, kind
    return KeySpec(name, kind, default, unit, status, doc, choices, check)


_SPECS: list[KeySpec] = [
    # --- hydrodynamics (spec §4) ---
    _spec("lubrication_model", "str", "tangential", doc="none / normal / tangential (§4.3)",
          choices=("none", "normal", "tangential")),
    _spec("lub_reduce_parameter", "float", 1e-3, doc="δ, regularisation of 1/ξ and ln(1/ξ)", check=_pos),
    _spec("lub_max_gap", "float", 0.5, doc="ξ_max, lubrication / interaction cut-off", check=_lub_gap),
    _spec("interaction_range", "float", -1.0, doc="-1: (2+ξ_max)ā (§3.2)", check=_pos_or_off),
    _spec("sd_coeff", "float", 1.0, doc="Stokes drag multiplier", check=_pos),
    # --- contacts and friction (spec §5) ---
    _spec("friction_model", "int", 1, doc="0 none, 1 Coulomb, 2 critical load, 3 CL + μ=∞",
          choices=(0, 1, 2, 3)),
    _spec("mu_static", "float", 1.0, doc="static friction coefficient", check=_nonneg),
    _spec("mu_dynamic", "float", -1.0, doc="dynamic friction coefficient (-1: = mu_static)", check=_mu_dyn),
    _spec("mu_rolling", "float", 0.0, doc="rolling friction coefficient", check=_nonneg),
    _spec("kn", "force", 2000.0, None, doc="normal stiffness (input units)", check=_pos),
    _spec("kt", "force", 0.5, "kn", doc="tangential stiffness", check=_pos),
    _spec("kr", "force", 0.0, "kn", doc="rolling stiffness", check=_nonneg),
    _spec("contact_relaxation_time", "time", 1e-3, None, doc="t_n of the normal dashpot (≤0: 1/δ) §4.7"),
    _spec("contact_relaxation_time_tan", "time", -1.0, None, doc="t_t of the tangential dashpot (≤0: ln(1/δ))"),
    _spec("auto_determine_knkt", "bool", False, doc="adapt kn, kt during the run (§5.7)"),
    _spec("overlap_target", "float", 0.05, check=_pos, doc="§5.7"),
    _spec("disp_tan_target", "float", 0.05, check=_pos_or_off, doc="§5.7 (-1: kt = kn)"),
    _spec("memory_strain_avg", "float", 0.01, check=_pos, doc="§5.7"),
    _spec("memory_strain_k", "float", 0.02, check=_pos, doc="§5.7"),
    _spec("start_adjust", "float", 0.2, check=_nonneg, doc="§5.7, strain"),
    _spec("min_kn_auto_det", "force", 1e3, None, check=_pos, doc="§5.7 lower bound for kn"),
    _spec("max_kn_auto_det", "force", 1e6, None, check=_pos, doc="§5.7 upper bound for kn"),
    _spec("min_kt_auto_det", "force", 1e3, None, check=_pos, doc="§5.7 lower bound for kt"),
    _spec("max_kt_auto_det", "force", 1e6, None, check=_pos, doc="§5.7 upper bound for kt"),
    _spec("min_dt_auto_det", "float", 1e-7, check=_pos, doc="§5.7 dt bound"),
    _spec("max_dt_auto_det", "float", 1e-3, check=_pos, doc="§5.7 dt bound"),
    # --- force scales defined in the parameter file ---
    _spec("repulsion", "force", 0.0, None, doc="repulsion amplitude F_R (§6)", check=_nonneg),
    _spec("critical_load", "force", 0.0, None, doc="critical load F_CL (§5.4)", check=_nonneg),
    # --- repulsion (spec §6) ---
    _spec("repulsive_length", "float", 0.05, doc="λ, Debye length of the repulsion", check=_pos),
    _spec("repulsive_max_length", "float", -1.0, doc="hard cap of the repulsion range (-1: none)",
          check=_pos_or_off),
    # --- integration (spec §7) ---
    _spec("integration_method", "int", 1, doc="0 Euler, 1 predictor–corrector", choices=(0, 1)),
    _spec("disp_max", "float", 1e-3, doc="max displacement per step (a)", check=_pos),
    _spec("dt", "itime", 1e-4, None, doc="initial (or fixed) time step (no suffix: internal units)",
          check=_pos),
    _spec("fixed_dt", "bool", False, doc="use dt as a fixed time step"),
    _spec("dt_min", "itime", -1.0, None, doc="lower clamp of the adaptive dt (-1: none)", check=_pos_or_off),
    _spec("dt_max", "itime", -1.0, None, doc="upper clamp of the adaptive dt (-1: none)", check=_pos_or_off),
    _spec("time_end", "strain", 10.0, "h", doc="end of the run (h: strain)", check=_pos),
    # --- output (spec §10) ---
    _spec("time_interval_output_data", "strain", 0.01, "h", doc="rheology sampling interval", check=_pos),
    _spec("time_interval_output_config", "strain", 0.1, "h", doc="frame sampling interval", check=_pos),
    _spec("origin_zero_flow", "bool", True, doc="re-centre output positions (§10)"),
    _spec("out_data_particle", "bool", True, doc="write per-particle frames"),
    _spec("out_data_interaction", "bool", True, doc="write interaction frames"),
    _spec("out_particle_stress", "str", "", doc='per-particle stress groups, e.g. "tlc"'),
    _spec("theta_shear", "float", 0.0, status=UNSUPPORTED, doc="shear direction in the x–y plane (only 0)"),
    _spec("simulation_mode", "int", 0, status=UNSUPPORTED, doc="LF_DEM special modes (only 0)"),
    _spec("flow_type", "str", "shear", status=UNSUPPORTED, doc="only simple shear"),
    # --- LF_DEM output switches without meaning for shearnet ---
    _spec("out_binary_conf", "bool", False, status=IGNORED, doc="LF_DEM binary snapshots"),
    _spec("out_data_vel_components", "bool", False, status=IGNORED),
    _spec("out_gsd", "bool", True, status=IGNORED),
    _spec("out_na_vel", "bool", False, status=IGNORED),
    _spec("out_na_disp", "bool", False, status=IGNORED),
    _spec("new_material_functions", "bool", False, status=IGNORED),
    _spec("relative_position_view", "bool", False, status=IGNORED),
    _spec("effective_coordination_number", "bool", False, status=IGNORED),
    _spec("recording_start", "float", 1.0, status=IGNORED),
    _spec("nb_output_data_log_time", "int", 100, status=IGNORED),
    _spec("nb_output_config_log_time", "int", 100, status=IGNORED),
    _spec("initial_log_time", "strain", 1e-4, "h", status=IGNORED),
    # --- LF_DEM physics and modes shearnet does not implement ---
    _spec("log_time_interval", "bool", False, status=UNSUPPORTED, doc="logarithmic output times"),
    _spec("brownian", "force", 0.0, None, status=UNSUPPORTED, doc="Brownian force scale"),
    _spec("Pe_switch", "float", 5.0, status=UNSUPPORTED, doc="Brownian low-Péclet mode"),
    _spec("brownian_relaxation_time", "float", 1.0, status=UNSUPPORTED),
    _spec("cohesion", "force", 0.0, None, status=UNSUPPORTED, doc="cohesive force scale"),
    _spec("magnetic", "force", 0.0, None, status=UNSUPPORTED, doc="magnetic force scale"),
    _spec("magnetic_type", "int", 0, status=UNSUPPORTED),
    _spec("magnetic_field_type", "int", 0, status=UNSUPPORTED),
    _spec("magnetic_interaction_range", "float", 20.0, status=UNSUPPORTED),
    _spec("external_magnetic_field_type", "int", 0, status=UNSUPPORTED),
    _spec("ratio_nonmagnetic", "float", 0.0, status=UNSUPPORTED),
    _spec("ft_max", "force", 1.0, None, status=UNSUPPORTED, doc="friction models 5/6"),
    _spec("adhesion", "force", 0.0, None, status=UNSUPPORTED),
    _spec("TA_adhesion.adhesion_range", "float", 1e-2, status=UNSUPPORTED),
    _spec("TA_adhesion.adhesion_max_force", "force", 0.0, None, status=UNSUPPORTED),
    _spec("TA_adhesion.activation_time", "time", 0.0, None, status=UNSUPPORTED),
    _spec("vdW_coeffient", "float", -1.0, status=UNSUPPORTED),
    _spec("vdW_singularity_cutoff", "float", 0.1, status=UNSUPPORTED),
    _spec("monolayer", "bool", False, status=UNSUPPORTED, doc="2D monolayer"),
    _spec("cross_shear", "bool", False, status=UNSUPPORTED),
    _spec("strain_reversal", "float", 1.0, status=UNSUPPORTED),
    _spec("event_handler", "str", "", status=UNSUPPORTED),
    _spec("rest_threshold", "float", 1e-4, status=UNSUPPORTED),
    _spec("np_fixed", "int", 0, status=UNSUPPORTED, doc="particles with imposed velocity (walls)"),
    _spec("boundary_conditions", "int", 0, status=UNSUPPORTED),
    _spec("solvent_flow", "bool", False, status=UNSUPPORTED),
    _spec("body_force", "bool", False, status=UNSUPPORTED),
    _spec("body_force_angle", "float", 0.0, status=UNSUPPORTED),
    _spec("smooth_lubrication", "bool", False, status=UNSUPPORTED),
    _spec("keep_input_strain", "bool", False, status=UNSUPPORTED),
    _spec("check_static_force_balance", "bool", False, status=UNSUPPORTED),
    _spec("magic_angle", "float", 0.0, status=UNSUPPORTED, doc="extensional flow"),
    _spec("dt_jamming", "time", -1.0, None, status=UNSUPPORTED),
    _spec("unscaled_contactmodel", "bool", False, status=UNSUPPORTED),
    _spec("stress_scaled_contactmodel", "bool", False, status=UNSUPPORTED),
    _spec("rolling_friction", "bool", False, status=UNSUPPORTED, doc="old switch; use mu_rolling"),
    _spec("sj_disp_max_shrink_factor", "float", 1.1, status=UNSUPPORTED),
    _spec("sj_disp_max_goal", "float", 1e-6, status=UNSUPPORTED),
    _spec("sj_shear_rate", "float", 0.0, status=UNSUPPORTED),
    _spec("sj_velocity", "float", 1e-3, status=UNSUPPORTED),
    _spec("sj_check_count", "int", 500, status=UNSUPPORTED),
    _spec("sj_reversal_repetition", "int", 10, status=UNSUPPORTED),
    _spec("sj_program_file", "str", "", status=UNSUPPORTED),
    _spec("mesh_nx", "int", 20, status=UNSUPPORTED),
    _spec("mesh_nz", "int", 20, status=UNSUPPORTED),
]

#: every key LF_DEM knows, by canonical name
KEYS: dict[str, KeySpec] = {s.name: s for s in _SPECS}

#: other spellings → canonical name (older LF_DEM versions)
ALIASES: dict[str, str] = {
    "repulsiveforce_length": "repulsive_length",
    "repulsion_amplitude": "repulsion",
    "repulsive_amplitude": "repulsion",
    "critical_load_amplitude": "critical_load",
    "cohesion_amplitude": "cohesion",
    "brownian_amplitude": "brownian",
    "magnetic_amplitude": "magnetic",
    "min_kn": "min_kn_auto_det",
    "max_kn": "max_kn_auto_det",
    "min_kt": "min_kt_auto_det",
    "max_kt": "max_kt_auto_det",
    "min_dt": "min_dt_auto_det",
    "max_dt": "max_dt_auto_det",
}
for _k in list(KEYS):
    if _k.startswith("out") or _k in ("origin_zero_flow", "relative_position_view", "log_time_interval",
                                      "nb_output_data_log_time", "nb_output_config_log_time",
                                      "initial_log_time", "time_interval_output_data",
                                      "time_interval_output_config", "new_material_functions",
                                      "effective_coordination_number", "recording_start"):
        ALIASES["output." + _k] = _k
del _k

#: LF_DEM HEAD defaults (spec §12): canonical key → (value, unit); unit None = input unit
DEFAULTS: dict[str, tuple[Any, str | None]] = {s.name: (s.default, s.default_unit) for s in _SPECS}


def canonical_key(key: str) -> str | None:
    """Canonical name of an LF_DEM key (aliases folded), or ``None`` if unknown."""
    if key in KEYS:
        return key
    return ALIASES.get(key)


# ---------------------------------------------------------------------------------------
# Lexing
# ---------------------------------------------------------------------------------------

_NUM = r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?"
_NUM_UNIT_RE = re.compile(rf"^({_NUM})([A-Za-z]*)$")
_INT_RE = re.compile(r"^[+-]?\d+$")
_KEY_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_.]*$")
_WORD_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_.\-]*$")


def _where(filename: str, line: int) -> str:
    return f"{filename}:{line}"


def _strip_comments(text: str, filename: str) -> str:
    """Blank out comments (keeping newlines so that offsets keep their line numbers)."""
    out = []
    i, n = 0, len(text)
    line = 1
    in_quote = False
    while i < n:
        c = text[i]
        if in_quote:
            if c == "\n":
                raise InputFileError(f"{_where(filename, line)}: unterminated string (missing '\"')")
            if c == '"':
                in_quote = False
            out.append(c)
            i += 1
            continue
        if c == '"':
            in_quote = True
            out.append(c)
            i += 1
        elif text.startswith("/*", i):
            end = text.find("*/", i + 2)
            if end < 0:
                raise InputFileError(
                    f"{_where(filename, line)}: comment '/*' is never closed with '*/'"
                )
            chunk = text[i:end + 2]
            out.append("".join("\n" if ch == "\n" else " " for ch in chunk))
            line += chunk.count("\n")
            i = end + 2
        elif text.startswith("*/", i):
            raise InputFileError(f"{_where(filename, line)}: '*/' without a matching '/*'")
        elif c == "#" or text.startswith("//", i):
            end = text.find("\n", i)
            end = n if end < 0 else end
            out.append(" " * (end - i))
            i = end
        else:
            if c == "\n":
                line += 1
            out.append(c)
            i += 1
    if in_quote:
        raise InputFileError(f"{_where(filename, line)}: unterminated string (missing '\"')")
    return "".join(out)


def parse_quantity(text: str) -> tuple[float, str | None]:
    """Split ``"2000cl"`` into ``(2000.0, "cl")``; ``"1e-3"`` into ``(0.001, None)``.

    Raises ``ValueError`` (without file context) on anything else.
    """
    m = _NUM_UNIT_RE.match(text.strip())
    if not m:
        raise ValueError(f"not a number: {text!r}")
    value = float(m.group(1))
    unit = m.group(2) or None
    if unit is not None and unit not in UNIT_SUFFIXES:
        raise ValueError(
            f"unknown unit suffix {unit!r} in {text!r}" + suggest(unit, UNIT_SUFFIXES)
            + f"; known suffixes: {', '.join(UNIT_SUFFIXES)}"
        )
    return value, unit


def _parse_value(spec: KeySpec, raw: str, where: str, key: str) -> LfdemValue:
    line = int(where.rsplit(":", 1)[1])
    kind = spec.kind

    def bad(expected: str) -> InputFileError:
        return InputFileError(f"{where}: bad value {raw!r} for {key!r}: expected {expected}")

    if kind == "bool":
        low = raw.lower()
        if low in ("true", "1"):
            return LfdemValue(True, None, line)
        if low in ("false", "0"):
            return LfdemValue(False, None, line)
        raise bad("true or false")
    if kind == "str":
        if len(raw) >= 2 and raw[0] == '"' and raw[-1] == '"':
            s = raw[1:-1]
            if '"' in s:
                raise bad("a single quoted string")
        elif _WORD_RE.match(raw):
            s = raw
        else:
            raise bad('a word or a quoted string like "tlc"')
        if spec.choices is not None and s not in spec.choices:
            raise InputFileError(
                f"{where}: {key} = {s!r} is not one of {', '.join(map(str, spec.choices))}"
                + suggest(s, spec.choices)
            )
        return LfdemValue(s, None, line)
    # numbers
    try:
        value, unit = parse_quantity(raw)
    except ValueError as exc:
        if "unit suffix" in str(exc):
            raise InputFileError(f"{where}: {key}: {exc}") from None
        example = {"int": "an integer", "float": "a number like 1e-3"}.get(
            kind, "a number with an optional unit suffix like 2000cl or 1e-2h"
        )
        raise bad(example) from None
    if not math.isfinite(value):
        raise bad("a finite number")
    if kind == "int":
        if unit is not None or not _INT_RE.match(raw.strip()):
            raise bad("an integer (no unit suffix)")
        ivalue = int(raw)
        if spec.choices is not None and ivalue not in spec.choices:
            raise InputFileError(
                f"{where}: {key} = {ivalue} is not one of {', '.join(map(str, spec.choices))}"
            )
        return LfdemValue(ivalue, None, line)
    if kind == "float":
        if unit is not None:
            raise InputFileError(
                f"{where}: {key} is dimensionless and takes no unit suffix (got {raw!r})"
            )
    elif kind != "itime" and unit is None:
        example = {"force": "2000cl or 10000h", "time": "1e-3h", "strain": "10h"}[kind]
        raise InputFileError(
            f"{where}: {key} = {raw} needs a unit suffix naming its force scale, e.g. {example} "
            f"(suffixes: {', '.join(UNIT_SUFFIXES)})"
        )
    if spec.check is not None:
        msg = spec.check(value)
        if msg is not None:
            raise InputFileError(f"{where}: {key} = {raw}: {msg}")
    return LfdemValue(value, unit, line)


def _split_statements(text: str, filename: str):
    """Yield ``(statement_text, first_line, last_line)``; text has no comments left."""
    line = 1
    start = 0
    start_line = None
    in_quote = False
    for i, c in enumerate(text):
        if c == '"':
            in_quote = not in_quote
        if c == "\n":
            line += 1
            continue
        if in_quote:
            continue
        if c == ";":
            yield text[start:i], (start_line or line), line
            start = i + 1
            start_line = None
        elif start_line is None and not c.isspace():
            start_line = line
    rest = text[start:]
    if rest.strip():
        yield rest, start_line, None  # last_line None: no ';'


def parse_lfdem_params(text: str, filename: str = "<string>") -> dict[str, LfdemValue]:
    """Parse the text of an LF_DEM parameter file (see the module docstring)."""
    if not isinstance(text, str):
        raise InputFileError(f"{filename}: parameter file is not text")
    clean = _strip_comments(text, filename)
    result: dict[str, LfdemValue] = {}
    seen_at: dict[str, int] = {}
    for stmt, first, last in _split_statements(clean, filename):
        body = stmt.strip()
        if not body:
            continue
        # locate the '=' signs outside quotes
        eq = [i for i, ch in enumerate(body) if ch == "=" and body[:i].count('"') % 2 == 0]
        if last is None and len(eq) <= 1:
            raise InputFileError(
                f"{_where(filename, first)}: missing ';' at the end of the statement "
                f"{' '.join(body.split())!r}"
            )
        if not eq:
            raise InputFileError(
                f"{_where(filename, first)}: expected 'key = value;', found "
                f"{' '.join(body.split())!r} (missing '=')"
            )
        if len(eq) > 1:
            # "a = 1 \n b = 2;" : the first statement lacks its ';'
            before = body[: eq[1]]
            nl = before.rstrip().rfind("\n")
            if nl >= 0:
                bad_line = first + body[:nl].count("\n")
                raise InputFileError(
                    f"{_where(filename, bad_line)}: missing ';' at the end of the statement "
                    f"{' '.join(body[:nl].split())!r}"
                )
            raise InputFileError(
                f"{_where(filename, first)}: more than one '=' in {' '.join(body.split())!r} "
                "(missing ';' between statements?)"
            )
        key = body[: eq[0]].strip()
        raw = body[eq[0] + 1:].strip()
        where = _where(filename, first)
        if not key:
            raise InputFileError(f"{where}: missing key before '=' in {' '.join(body.split())!r}")
        if not _KEY_RE.match(key):
            raise InputFileError(f"{where}: {key!r} is not a valid parameter name")
        if not raw:
            raise InputFileError(f"{where}: missing value for {key!r}")
        if any(ch.isspace() for ch in raw) and not (raw.startswith('"') and raw.endswith('"')):
            raise InputFileError(
                f"{where}: bad value {' '.join(raw.split())!r} for {key!r} "
                "(a value is one word; missing ';'?)"
            )
        canon = canonical_key(key)
        if canon is None:
            raise InputFileError(
                f"{where}: unknown LF_DEM parameter {key!r}"
                + suggest(key, list(KEYS) + list(ALIASES))
            )
        if canon in seen_at:
            alias = "" if canon == key else f" (as {key!r}, an alias of {canon!r})"
            raise InputFileError(
                f"{where}: parameter {canon!r} is set twice{alias}; first at line {seen_at[canon]}"
            )
        seen_at[canon] = first
        result[canon] = _parse_value(KEYS[canon], raw, where, key)
    return result


def read_lfdem_params(path: str | os.PathLike) -> dict[str, LfdemValue]:
    """Read an LF_DEM parameter file; see :func:`parse_lfdem_params`."""
    name = os.fspath(path)
    data = read_bytes(name, "parameter file")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise InputFileError(f"{name}:{line}: not a text file (invalid UTF-8)") from None
    if "\x00" in text:
        line = text[: text.index("\x00")].count("\n") + 1
        raise InputFileError(f"{name}:{line}: not a text file (NUL byte)")
    return parse_lfdem_params(text, name)


# ---------------------------------------------------------------------------------------
# Writing
# ---------------------------------------------------------------------------------------


def format_value(v: LfdemValue) -> str:
    """LF_DEM text of a value: ``2000cl``, ``true``, ``"tlc"``, ``0.001``."""
    x = v.value
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, str):
        return f'"{x}"'
    if isinstance(x, int):
        return str(x)
    return repr(float(x)) + (v.unit or "")


def format_lfdem_params(params: Mapping[str, LfdemValue | Any]) -> str:
    """Text of a parameter file for ``params`` (values as :class:`LfdemValue` or plain)."""
    lines = ["/* written by shearnet */"]
    for key, v in params.items():
        if not isinstance(v, LfdemValue):
            v = LfdemValue(v)
        lines.append(f"{key} = {format_value(v)};")
    return "\n".join(lines) + "\n"


def write_lfdem_params(params: Mapping[str, LfdemValue | Any], path: str | os.PathLike) -> None:
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(format_lfdem_params(params))


# ---------------------------------------------------------------------------------------
# Support status
# ---------------------------------------------------------------------------------------


def _is_inert(spec: KeySpec, v: LfdemValue) -> bool:
    if v.value != spec.default:
        return False
    # a zero force/time is zero in every unit
    if spec.dimensional and v.value != 0 and v.unit not in (None, spec.default_unit):
        return False
    return True


def unsupported_keys(params: Mapping[str, LfdemValue], *, strict: bool = False) -> list[str]:
    """Keys of ``params`` that LF_DEM knows but shearnet does not implement.

    Keys set to LF_DEM's inert default (``brownian = 0;``) are left out unless ``strict``.
    """
    out = []
    for key, v in params.items():
        spec = KEYS.get(canonical_key(key) or "")
        if spec is None or spec.status != UNSUPPORTED:
            continue
        if strict or not _is_inert(spec, v):
            out.append(key)
    return out


def ignored_keys(params: Mapping[str, LfdemValue]) -> list[str]:
    """Keys of ``params`` that only steer LF_DEM's own output files (accepted, no effect)."""
    return [k for k in params if (s := KEYS.get(canonical_key(k) or "")) and s.status == IGNORED]


def check_supported(params: Mapping[str, LfdemValue], filename: str = "<string>") -> None:
    """Raise :class:`InputFileError` naming every unsupported key (with its line)."""
    bad = unsupported_keys(params)
    if bad:
        items = ", ".join(f"{k} = {format_value(params[k])} (line {params[k].line})" for k in bad)
        raise InputFileError(
            f"{filename}: LF_DEM parameter{'s' if len(bad) > 1 else ''} not supported by "
            f"shearnet: {items}"
        )


# ---------------------------------------------------------------------------------------
# Units (spec §1.2)
# ---------------------------------------------------------------------------------------


class UnitSystem:
    """Force scales of a run in internal units, and the conversions of spec §1.2.

    ``UnitSystem("rate", 0.1, "cl")`` is LF_DEM's ``-r 0.1cl``: internal unit = hydro,
    ``F_CL = 1/0.1 = 10``. ``UnitSystem("stress", 5, "r")`` is ``-s 5r``: internal unit =
    ``F_R``, the ``s`` scale is 5. More scales are added with :meth:`define`.
    """

    def __init__(self, control: str, value: float, unit: str):
        if control not in ("rate", "stress"):
            raise ConfigError(f"control must be 'rate' or 'stress', not {control!r}")
        if unit not in UNIT_SUFFIXES or unit in ("s",):
            raise ConfigError(
                f"unknown force scale {unit!r} for the imposed {control}" + suggest(unit, UNIT_SUFFIXES)
            )
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise ConfigError(f"the imposed {control} must be a positive finite number, not {value!r}")
        self.control = control
        self.value = float(value)
        self.unit = unit
        self.scales: dict[str, float] = {}
        if control == "rate":
            self.internal_unit = "h"
            self.scales["h"] = 1.0
            if unit == "h":
                if self.value != 1.0:
                    raise ConfigError(
                        f"-r {value:g}h: a rate in hydrodynamic units is always 1 (use another unit)"
                    )
            else:
                self.scales[unit] = 1.0 / self.value
        else:
            if unit == "h":
                raise ConfigError("stress control cannot use hydrodynamic units ('h'); spec §1.5")
            self.internal_unit = unit
            self.scales[unit] = 1.0
            self.scales["s"] = self.value

    @classmethod
    def from_argument(cls, control: str, text: str) -> "UnitSystem":
        """From a command-line value such as ``"0.1cl"`` (``-r``) or ``"5r"`` (``-s``)."""
        try:
            value, unit = parse_quantity(text)
        except ValueError as exc:
            raise ConfigError(f"bad {control} {text!r}: {exc}") from None
        if unit is None:
            raise ConfigError(
                f"the {control} {text!r} needs a unit suffix naming its force scale, e.g. 0.1cl or 1h"
            )
        return cls(control, value, unit)

    @property
    def rate_in_force_units(self) -> float | None:
        """γ̇_tilde = F_H/F_X of a rate-controlled run (``None`` under stress control)."""
        return self.value if self.control == "rate" else None

    def scale(self, unit: str | None) -> float:
        u = self.unit if unit is None else unit
        if u not in self.scales:
            if u == "h":
                raise ConfigError("a force in hydrodynamic units ('h') is undefined under stress control")
            if u == "s":
                raise ConfigError("the unit 's' (imposed stress) exists only under stress control")
            key = SCALE_KEYS.get(u)
            hint = f" (set '{key}' in the parameter file)" if key else ""
            raise ConfigError(f"force scale {u!r} ({UNIT_SUFFIXES.get(u, '?')}) is not defined{hint}")
        return self.scales[u]

    def define(self, unit: str, value: float, value_unit: str | None) -> float:
        """Define the scale ``unit`` as ``value`` in ``value_unit``; returns it internally."""
        x = self.force(value, value_unit)
        if unit in self.scales and not math.isclose(self.scales[unit], x, rel_tol=1e-12):
            raise ConfigError(
                f"force scale {unit!r} is given twice with different values "
                f"({self.scales[unit]:g} and {x:g} internal units)"
            )
        self.scales[unit] = x
        return x

    def force(self, value: float, unit: str | None) -> float:
        """A force ``value`` in ``unit`` (None: the input unit) → internal units."""
        if value == 0:
            return 0.0
        return float(value) * self.scale(unit)

    def time(self, value: float, unit: str | None) -> float:
        """A time ``value`` in the time unit of ``unit`` → internal time (rate control:
        strain). Under stress control ``h`` is refused (use :meth:`time_or_strain`)."""
        if value == 0:
            return 0.0
        if self.control == "stress" and unit == "h":
            raise ConfigError("a time in 'h' units is a strain: not allowed for this parameter under stress control")
        return float(value) / self.scale(unit)

    def time_or_strain(self, value: float, unit: str | None) -> tuple[float, bool]:
        """``(x, is_strain)``: an ``h`` time is the strain ``x``; other units give a time."""
        if unit == "h":
            return float(value), True
        t = self.time(value, unit)
        return t, self.control == "rate"  # in rate control internal time == strain

    def __repr__(self) -> str:
        return f"UnitSystem({self.control!r}, {self.value!r}, {self.unit!r}, scales={self.scales})"


def force_to_internal(value: float, unit: str | None, units: UnitSystem) -> float:
    """Convert a force given in ``unit`` units to internal units (spec §1.2)."""
    return units.force(value, unit)


def time_to_internal(value: float, unit: str | None, units: UnitSystem) -> float:
    """Convert a time given in ``unit`` time units to internal units (= strain under rate
    control); ``h`` times are strains."""
    return units.time_or_strain(value, unit)[0]


@dataclass
class ResolvedParameters:
    """Every supported parameter in internal units (defaults filled in).

    ``values`` maps canonical keys to floats / ints / bools / strs; forces and times are in
    internal units. ``strain_keys`` are the time-or-strain keys whose value is a strain
    (an ``h`` suffix, or any time under rate control); the others are times (stress
    control). ``given`` is the set of keys set by the file; ``notes`` lists implicit
    changes LF_DEM makes (e.g. the critical-load model switched on by a ``cl`` scale).
    """

    units: UnitSystem
    values: dict[str, Any]
    strain_keys: set[str]
    given: set[str]
    notes: list[str]

    def __getitem__(self, key: str) -> Any:
        return self.values[key]


def convert_units(
    params: Mapping[str, LfdemValue],
    control: str | UnitSystem,
    value: float | None = None,
    unit: str | None = None,
    *,
    filename: str = "<parameters>",
) -> ResolvedParameters:
    """Resolve LF_DEM parameters to internal units for a run ``-r/-s value unit``.

    ``convert_units(p, "rate", 0.1, "cl")`` ≡ ``LF_DEM -r 0.1cl``; or pass a prepared
    :class:`UnitSystem`. Force scales defined by the file (``repulsion``, ``critical_load``,
    ``kn``, ``kt``, ``kr``, ...) are resolved in dependency order, so ``kt = 0.5kn`` works.
    Unknown or circular units are :class:`InputFileError` with the line.
    """
    units = control if isinstance(control, UnitSystem) else UnitSystem(control, value, unit)
    given = {canonical_key(k) or k for k in params}
    merged: dict[str, LfdemValue] = {
        k: LfdemValue(v, u, 0) for k, (v, u) in DEFAULTS.items() if KEYS[k].status == SUPPORTED
    }
    for k, v in params.items():
        merged[canonical_key(k) or k] = v
    notes: list[str] = []

    def where(key: str) -> str:
        ln = merged[key].line
        return f"{filename}:{ln}" if ln else f"{filename} (default {key})"

    # force scales in dependency order
    pending = {k: merged[k] for k in KEY_SCALES if k in merged and KEYS[k].kind == "force"}
    # the run's own scale wins over a file value for the same scale (LF_DEM does the same)
    for k in list(pending):
        sfx = KEY_SCALES[k]
        if sfx in units.scales:
            if k in given and pending[k].value != 0:
                notes.append(f"{k} in the parameter file is overridden by the command-line {units.control}")
            del pending[k]
    # zero-valued, undefined scales stay undefined (e.g. repulsion = 0)
    resolved: dict[str, float] = {}
    for k in list(pending):
        if pending[k].value == 0:
            resolved[k] = 0.0
            del pending[k]
    while pending:
        progress = False
        for k in list(pending):
            v = pending[k]
            u = units.unit if v.unit is None else v.unit
            if u in units.scales:
                try:
                    resolved[k] = units.define(KEY_SCALES[k], v.value, v.unit)
                except ConfigError as exc:
                    raise InputFileError(f"{where(k)}: {k}: {exc}") from None
                del pending[k]
                progress = True
        if not progress:
            k = next(iter(pending))
            v = pending[k]
            u = v.unit or units.unit
            if SCALE_KEYS.get(u) in pending:
                chain = " -> ".join(f"{kk} = {format_value(pending[kk])}" for kk in pending)
                raise InputFileError(f"{where(k)}: circular unit definitions: {chain}")
            if u not in SCALE_KEYS:  # h under stress control, s under rate control
                try:
                    units.scale(u)
                except ConfigError as exc:
                    raise InputFileError(f"{where(k)}: {k} = {format_value(v)}: {exc}") from None
            raise InputFileError(
                f"{where(k)}: {k} = {format_value(v)}: force scale {u!r} is not defined"
                + (f" (set '{SCALE_KEYS[u]}' or use it on the command line)" if u in SCALE_KEYS else "")
            )

    out: dict[str, Any] = {}
    strain_keys: set[str] = set()
    for k, v in merged.items():
        spec = KEYS[k]
        if spec.status != SUPPORTED:
            continue
        try:
            if spec.kind == "force":
                out[k] = resolved[k] if k in resolved else units.force(v.value, v.unit)
            elif spec.kind == "time":
                out[k] = v.value if v.value < 0 else units.time(v.value, v.unit)
            elif spec.kind == "itime":
                # no suffix: already internal (LF_DEM's dt); -1 means "off"
                if v.unit is None or v.value < 0:
                    out[k] = float(v.value)
                else:
                    out[k] = units.time(v.value, v.unit)
            elif spec.kind == "strain":
                x, is_strain = units.time_or_strain(v.value, v.unit)
                out[k] = x
                if is_strain:
                    strain_keys.add(k)
            else:
                out[k] = v.value
        except ConfigError as exc:
            raise InputFileError(f"{where(k)}: {k} = {format_value(v)}: {exc}") from None
    # scales fixed by the command line
    for sfx, key in SCALE_KEYS.items():
        if key in out and sfx in units.scales and KEYS[key].status == SUPPORTED:
            out[key] = units.scales[sfx]
    if out.get("critical_load", 0) > 0 and out["friction_model"] not in (2, 3):
        if "friction_model" in given:
            notes.append(
                f"friction_model = {out['friction_model']} replaced by 2 (critical load): "
                "a 'cl' force scale switches the critical-load model on"
            )
        out["friction_model"] = 2
    if out["lubrication_model"] == "tangential" and out["lub_max_gap"] >= 1:
        raise InputFileError(
            f"{where('lub_max_gap')}: lub_max_gap = {out['lub_max_gap']:g} must be < 1 with "
            "tangential lubrication (spec §3.2)"
        )
    return ResolvedParameters(units, out, strain_keys, given, notes)
