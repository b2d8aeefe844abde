"""Plugin system: pluggy hook specifications and the model registry.

Models are registered by *kind* (``force_model``, ``integrator``, ``boundary``,
``solver``, ``graph_backend``) and *name*. The built-in models are
registered through exactly the same hook as third-party packages: a module exposing
``@hookimpl def shearnet_register(registry)`` listed in the ``shearnet`` entry-point group.

Usage (pytest style)::

    # my_plugin.py, listed as  [project.entry-points.shearnet] my = "my_plugin"
    from shearnet.plugins import hookimpl

    @hookimpl
    def shearnet_register(registry):
        registry.add("force_model", HertzContact)

Entry points are loaded lazily on the first lookup (``get_registry()``). Like pytest's
``PYTEST_DISABLE_PLUGIN_AUTOLOAD``, setting ``SHEARNET_DISABLE_PLUGIN_AUTOLOAD=1`` makes the
process-wide registry hold the built-ins only. The test suite never loads them implicitly:
``tests/conftest.py`` swaps in a built-ins-only registry around every test (``use_registry``)
unless the test is marked ``@pytest.mark.entry_points``.
"""
from __future__ import annotations

import contextlib
import importlib
import os
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import pluggy

from . import __version__
from .errors import PluginError, suggest

PROJECT = "shearnet"
hookspec = pluggy.HookspecMarker(PROJECT)
hookimpl = pluggy.HookimplMarker(PROJECT)

#: the modules registering shearnet's own models (through the same hook as any plugin)
BUILTIN_PLUGINS = ("shearnet.builtin",)
KINDS = ("force_model", "integrator", "boundary", "solver", "graph_backend")


class HookSpecs:
    @hookspec(historic=True)
    def shearnet_register(self, registry: "Registry") -> None:
        """Add model classes to ``registry`` with ``registry.add(kind, cls)``."""


@dataclass(frozen=True)
class Entry:
    kind: str
    name: str
    obj: Any
    source: str  # distribution (or module) that registered it
    version: str


class Registry:
    """Name → class tables, one per kind, filled by the ``shearnet_register`` hook."""

    def __init__(self, load_entry_points: bool = True, builtins: bool = True) -> None:
        self.pm = pluggy.PluginManager(PROJECT)
        self.pm.add_hookspecs(HookSpecs)
        self._entries: dict[str, dict[str, Entry]] = {k: {} for k in KINDS}
        self._current_source = ("shearnet", _own_version())
        # Historic: every plugin registered later gets the call as it is registered.
        self.pm.hook.shearnet_register.call_historic(kwargs={"registry": self})
        if builtins:
            # loaded by name, as entry points are: the built-in models import the analysis
            # package, which looks up its backends in this module's registry
            for module in BUILTIN_PLUGINS:
                self.register_plugin(importlib.import_module(module), source="shearnet")
        if load_entry_points:
            self._load_entry_points()

    # -- registration ---------------------------------------------------------------
    def register_plugin(self, module: Any, source: str | None = None, version: str = "") -> None:
        """Register a pluggy plugin object (module or instance) and run its hook."""
        if self.pm.is_registered(module):
            return
        src = source or getattr(module, "__name__", repr(module))
        ver = version or (_own_version() if src == "shearnet" else "")
        self._current_source = (src, ver)
        try:
            self.pm.register(module)
        finally:
            self._current_source = ("shearnet", _own_version())

    def _load_entry_points(self) -> None:
        from importlib.metadata import entry_points

        seen: set[tuple[str, str]] = set()
        for ep in entry_points(group=PROJECT):
            if ep.value in BUILTIN_PLUGINS:
                continue
            key = (ep.dist.name if ep.dist is not None else "", ep.value)
            if key in seen:  # one distribution visible twice on sys.path
                continue
            seen.add(key)
            try:
                mod = ep.load()
            except Exception as exc:  # a broken plugin must name itself
                raise PluginError(f"plugin entry point {ep.name!r} ({ep.value}) failed to load: {exc}") from exc
            dist = ep.dist.name if ep.dist is not None else ep.value
            ver = ep.dist.version if ep.dist is not None else ""
            self.register_plugin(mod, source=dist, version=ver)

    def add(self, kind: str, obj: Any, name: str | None = None) -> None:
        """Register ``obj`` (a class, or a factory) as ``kind`` under ``name`` (default ``obj.name``)."""
        if kind not in self._entries:
            raise PluginError(f"unknown plugin kind {kind!r}; kinds are {', '.join(KINDS)}")
        name = name or getattr(obj, "name", "")
        if not name:
            raise PluginError(f"{obj!r} has no 'name'; set the class attribute or pass name=")
        src, ver = self._current_source
        old = self._entries[kind].get(name)
        if old is not None and old.obj is not obj:
            raise PluginError(
                f"two plugins claim the {kind.replace('_', ' ')} name {name!r}: "
                f"{old.source} ({_qualname(old.obj)}) and {src} ({_qualname(obj)})"
            )
        self._entries[kind][name] = Entry(kind, name, obj, src, ver)

    # -- lookup ---------------------------------------------------------------------
    def get(self, kind: str, name: str) -> Any:
        table = self._entries.get(kind)
        if table is None:
            raise PluginError(f"unknown plugin kind {kind!r}; kinds are {', '.join(KINDS)}")
        try:
            return table[name].obj
        except KeyError:
            avail = ", ".join(sorted(table)) or "none"
            raise PluginError(
                f"unknown {kind.replace('_', ' ')} {name!r}{suggest(name, table)}; available: {avail} "
                "(`shearnet plugins` lists every registered model and the package providing it)"
            ) from None

    def names(self, kind: str) -> list[str]:
        if kind not in self._entries:
            raise PluginError(f"unknown plugin kind {kind!r}; kinds are {', '.join(KINDS)}")
        return sorted(self._entries[kind])

    def entry(self, kind: str, name: str) -> Entry:
        """The :class:`Entry` (class, source package, version) registered as ``kind``/``name``."""
        self.get(kind, name)
        return self._entries[kind][name]

    def entries(self, kind: str | None = None) -> list[Entry]:
        kinds = [kind] if kind else list(KINDS)
        return [e for k in kinds for _, e in sorted(self._entries[k].items())]

    def create(self, kind: str, name: str, params: dict[str, Any] | None = None) -> Any:
        cls = self.get(kind, name)
        params = dict(params or {})
        if hasattr(cls, "from_params"):
            return cls.from_params(params)
        return cls(**params)


def _qualname(obj: Any) -> str:
    return f"{getattr(obj, '__module__', '?')}.{getattr(obj, '__qualname__', repr(obj))}"


def _own_version() -> str:
    return __version__


_REGISTRY: Registry | None = None


def autoload_enabled() -> bool:
    """False when ``SHEARNET_DISABLE_PLUGIN_AUTOLOAD`` is set to a non-empty value other than 0."""
    return os.environ.get("SHEARNET_DISABLE_PLUGIN_AUTOLOAD", "").strip() in ("", "0")


def get_registry() -> Registry:
    """The process-wide registry (built-ins + installed entry points), built on first use."""
    global _REGISTRY
    if _REGISTRY is None:
        _REGISTRY = Registry(load_entry_points=autoload_enabled())
    return _REGISTRY


def set_registry(registry: Registry | None) -> Registry | None:
    """Replace the process-wide registry (``None``: rebuild on next use); returns the old one."""
    global _REGISTRY
    old, _REGISTRY = _REGISTRY, registry
    return old


@contextlib.contextmanager
def use_registry(registry: Registry) -> Iterator[Registry]:
    """Make ``registry`` the one :func:`get_registry` returns inside the ``with`` block."""
    old = set_registry(registry)
    try:
        yield registry
    finally:
        set_registry(old)
