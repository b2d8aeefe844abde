"""The configuration as the run file stores it (JSON in the root attribute ``config``) and
the comparison a resume makes against it."""
from __future__ import annotations

import json
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from ...errors import OutputError


def jsonable(value: Any) -> Any:
    """``value`` with NumPy scalars turned into Python ones (arrays are refused)."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        raise OutputError("checkpoint scalars must be plain values; put arrays in `arrays`")
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    return value


def config_json(config: Mapping[str, Any]) -> str:
    """The configuration as stored in the file (sorted keys)."""
    try:
        return json.dumps(jsonable(dict(config)), sort_keys=True)
    except TypeError as exc:
        raise OutputError(f"the configuration cannot be stored as JSON: {exc}") from None


#: marks a key that one side of a comparison lacks
MISSING = object()


def lookup(cfg: Mapping[str, Any], dotted: str) -> Any:
    """The value at the dotted key ``a.b.c`` of a nested mapping, or :data:`MISSING`."""
    cur: Any = cfg
    for part in dotted.split("."):
        if not isinstance(cur, Mapping) or part not in cur:
            return MISSING
        cur = cur[part]
    return cur


def _first_difference(a: Any, b: Any, prefix: str = "") -> str | None:
    if isinstance(a, Mapping) and isinstance(b, Mapping):
        for k in sorted(set(a) | set(b)):
            key = f"{prefix}.{k}" if prefix else str(k)
            if k not in a or k not in b:
                return key
            d = _first_difference(a[k], b[k], key)
            if d is not None:
                return d
        return None
    return None if a == b else (prefix or "<root>")


def config_difference(stored: Mapping[str, Any], new: Mapping[str, Any], keys: Iterable[str] | None = None,
                      absent: Any = MISSING) -> tuple[str, Any, Any] | None:
    """The first dotted key where two configurations (in their stored JSON form) differ, with
    both values (``absent`` where a side lacks the key): over the whole configuration, or over
    ``keys`` only, each narrowed to its first differing sub-key. ``None`` if they agree."""
    if keys is None:
        key = _first_difference(stored, new)
    else:
        key = next((_first_difference(lookup(stored, k), lookup(new, k), k) or k for k in keys
                    if lookup(stored, k) != lookup(new, k)), None)
    if key is None:
        return None
    old_v, new_v = lookup(stored, key), lookup(new, key)
    return key, absent if old_v is MISSING else old_v, absent if new_v is MISSING else new_v


def _without(cfg: Mapping[str, Any], keys: Iterable[str]) -> dict[str, Any]:
    out = json.loads(json.dumps(cfg))  # a deep copy in the stored form
    for dotted in keys:
        *parents, last = dotted.split(".")
        cur = out
        for p in parents:
            cur = cur.get(p) if isinstance(cur, dict) else None
        if isinstance(cur, dict):
            cur.pop(last, None)
    return out


def resume_difference(stored: Mapping[str, Any], new: Mapping[str, Any], must_match: Iterable[str] | None,
                      may_change: Iterable[str] = (), absent: Any = MISSING
                      ) -> tuple[tuple[str, Any, Any] | None, dict[str, list[Any]]]:
    """``(refused, changed)`` for a resume from ``stored`` with ``new``: the first difference
    in ``must_match`` outside the ``may_change`` keys (as :func:`config_difference`, or None),
    and the ``may_change`` keys that differ, as ``{key: [old, new]}``."""
    may_change = list(may_change)
    refused = config_difference(_without(stored, may_change), _without(new, may_change), must_match, absent)
    changed = {}
    for key in may_change:
        old_v, new_v = lookup(stored, key), lookup(new, key)
        if old_v != new_v:
            changed[key] = [None if old_v is MISSING else old_v, None if new_v is MISSING else new_v]
    return refused, changed
