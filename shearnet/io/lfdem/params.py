"""Reader (and writer) of LF_DEM parameter files, and their conversion to internal units.

File syntax
-----------
An LF_DEM parameter file is a sequence of statements ``key = value;``. Between
statements there may be C comments ``/* ... */`` (over several lines) and, as a shearnet
extension, line comments starting with ``#`` or ``//``. A statement may span lines (LF_DEM
strips all blanks before parsing), but it holds exactly one ``=``. Values are

* numbers with an optional unit suffix naming a force scale: ``1e-2h``, ``2000cl``,
  ``0.5kn``, ``5000r``, ``-1h``, ``1e-3`` (suffixes: :data:`shearnet.units.UNIT_SUFFIXES`);
* booleans ``true`` / ``false``;
* quoted strings ``"tlc"`` or bare words ``tangential``.

:func:`read_lfdem_params` returns an ordered ``dict`` mapping the *canonical* key name to a
:class:`LfdemValue` ``(value, unit, line)``; the keys, their kinds, defaults, aliases and
support status are in :mod:`shearnet.io.lfdem.schema`. :func:`unsupported_keys` lists the
keys shearnet does not implement whose value differs from LF_DEM's inert default
(``brownian = 0`` or ``monolayer = false`` change nothing and are not reported);
:func:`check_supported` raises an :class:`~shearnet.errors.InputFileError` naming them.

Any other key is an :class:`~shearnet.errors.InputFileError` naming the key, the file and
the line, with a "did you mean" suggestion. Malformed statements (no ``;``, no ``=``, a bad
number, a suffix on a dimensionless key, a value of the wrong type or out of range, the same
key twice) are errors with ``file:line``.

Units
-----
The unit system is :class:`shearnet.units.Units` (spec §1.2). The run's force scale comes
from the command line (``-r X<u>``: rate control, internal unit = hydro ``F_H``,
``F_u = 1/X``; ``-s Y<u>``: stress control, internal unit = ``F_u``, the ``s`` scale = ``Y``).
Further force scales are defined by the parameter file (``repulsion``, ``critical_load``,
``kn``, ``kt``, ``kr``, ...), each possibly in terms of another (``kt = 0.5kn``). As in
LF_DEM, forces and times in a file must carry a suffix; the exceptions are the time step
``dt`` (and ``dt_min``, ``dt_max``), which without suffix are in internal units (LF_DEM v2
reads them so: the regression ``repulsive.txt`` has ``dt = 0.5e-4`` = 5e-5 strain under
``-r 0.2r``). LF_DEM's defaults are stated in the run's input unit ``u`` (unit ``None`` in
:data:`~shearnet.io.lfdem.schema.DEFAULTS`). :func:`convert_units` resolves a whole parameter
mapping, defaults filled in, to internal units.
"""
from __future__ import annotations

import math
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from .._files import read_bytes
from ...errors import ConfigError, InputFileError, suggest
from ...units import UNIT_SUFFIXES, Units, parse_quantity
from .schema import ALIASES, DEFAULTS, IGNORED, KEY_SCALES, KEYS, SCALE_KEYS, SUPPORTED, UNSUPPORTED, KeySpec, canonical_key

__all__ = [
    "LfdemValue",
    "parse_lfdem_params",
    "read_lfdem_params",
    "format_lfdem_params",
    "write_lfdem_params",
    "format_value",
    "unsupported_keys",
    "ignored_keys",
    "check_supported",
    "ResolvedParameters",
    "convert_units",
]


# ---------------------------------------------------------------------------------------
# Values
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



# ---------------------------------------------------------------------------------------
# Lexing
# ---------------------------------------------------------------------------------------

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
        value, unit = parse_quantity(raw, key)
    except ConfigError as exc:
        if "unknown unit suffix" in str(exc):
            raise InputFileError(f"{where}: {exc}") from None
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
# Conversion to internal units (spec §1.2)
# ---------------------------------------------------------------------------------------


@dataclass
class ResolvedParameters:
    """Every supported parameter in internal units (defaults filled in).

    ``values`` maps canonical keys to floats / ints / bools / strs; forces and times are in
    internal units. ``strain_keys`` are the time-or-strain keys whose value is a strain
    (an ``h`` suffix, or any time under rate control); the others are times (stress
    control). ``given`` is the set of keys set by the file; ``notes`` lists implicit
    changes LF_DEM makes (e.g. the critical-load model switched on by a ``cl`` scale).
    """

    units: Units
    values: dict[str, Any]
    strain_keys: set[str]
    given: set[str]
    notes: list[str]

    def __getitem__(self, key: str) -> Any:
        return self.values[key]


def convert_units(
    params: Mapping[str, LfdemValue],
    control: str | Units,
    value: float | None = None,
    unit: str | None = None,
    *,
    filename: str = "<parameters>",
) -> ResolvedParameters:
    """Resolve LF_DEM parameters to internal units for a run ``-r/-s value unit``.

    ``convert_units(p, "rate", 0.1, "cl")`` ≡ ``LF_DEM -r 0.1cl``; or pass a prepared
    :class:`~shearnet.units.Units`. Force scales defined by the file (``repulsion``, ``critical_load``,
    ``kn``, ``kt``, ``kr``, ...) are resolved in dependency order, so ``kt = 0.5kn`` works.
    Unknown or circular units are :class:`InputFileError` with the line.
    """
    if isinstance(control, Units):
        units = control
    elif control == "stress":
        units = Units(unit, control="stress", stress=value)
    else:
        units = Units(unit, value, control=control)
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
            u = units.scale if v.unit is None else v.unit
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
            u = v.unit or units.scale
            if SCALE_KEYS.get(u) in pending:
                chain = " -> ".join(f"{kk} = {format_value(pending[kk])}" for kk in pending)
                raise InputFileError(f"{where(k)}: circular unit definitions: {chain}")
            if u not in SCALE_KEYS:  # h under stress control, s under rate control
                try:
                    units.scale_value(u)
                except ConfigError as exc:
                    raise InputFileError(f"{where(k)}: {k} = {format_value(v)}: {exc}") from None
            raise InputFileError(
                f"{where(k)}: {k} = {format_value(v)}: force scale {u!r} is not defined"
                + (f" (set '{SCALE_KEYS[u]}' or use it on the command line)" if u in SCALE_KEYS else "")
                + f"; the units defined are {units.describe()}"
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
            hint = f" (set '{SCALE_KEYS[v.unit]}' in the parameter file)" if v.unit in SCALE_KEYS else ""
            raise InputFileError(f"{where(k)}: {k} = {format_value(v)}: {exc}{hint}") from None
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
