"""Plugin management: lookup errors, name clashes, entry-point loading and its isolation
in the test suite, the autoload switch."""
from __future__ import annotations

import importlib.metadata as md
import textwrap

import pytest

from shearnet import plugins
from shearnet.config import build_simulation, default_config, merge
from shearnet.errors import PluginError
from shearnet.interfaces import ForceModel
from shearnet.plugins import Registry, get_registry, hookimpl


class Glue(ForceModel):
    name = "glue"

    def forces(self, state, pairs):
        from shearnet.interfaces import PairForces

        z = pairs.n * 0.0
        return PairForces(z, z, z, None)


class OtherGlue(Glue):
    pass


class GluePlugin:
    @hookimpl
    def shearnet_register(self, registry):
        registry.add("force_model", Glue)


class OtherGluePlugin:
    @hookimpl
    def shearnet_register(self, registry):
        registry.add("force_model", OtherGlue)


def test_unknown_name_lists_what_is_available():
    reg = Registry(load_entry_points=False)
    with pytest.raises(PluginError) as exc:
        reg.get("force_model", "critical_lod")
    msg = str(exc.value)
    assert "unknown force model 'critical_lod'" in msg and "did you mean 'critical_load'" in msg
    assert "available: coulomb, critical_load, frictionless, repulsion" in msg and "shearnet plugins" in msg
    with pytest.raises(PluginError, match="unknown plugin kind 'force'.*kinds are force_model"):
        reg.get("force", "coulomb")
    with pytest.raises(PluginError, match="unknown plugin kind"):
        reg.names("forces")


def test_unknown_name_in_a_toml_config_is_a_clear_error():
    cfg = merge(default_config(), {"system": {"N": 10}, "forces": [{"model": "cohesion"}]})
    with pytest.raises(PluginError, match="unknown force model 'cohesion'.*available: coulomb"):
        build_simulation(cfg)


def test_two_plugins_claiming_one_name_is_an_error_naming_both():
    reg = Registry(load_entry_points=False)
    reg.register_plugin(GluePlugin(), source="shearnet-glue", version="1.0")
    with pytest.raises(PluginError) as exc:
        reg.register_plugin(OtherGluePlugin(), source="shearnet-superglue", version="2.0")
    msg = str(exc.value)
    assert "two plugins claim the force model name 'glue'" in msg
    assert "shearnet-glue" in msg and "shearnet-superglue" in msg and "OtherGlue" in msg
    # a plugin may not shadow a built-in either
    reg2 = Registry(load_entry_points=False)
    with pytest.raises(PluginError, match="'coulomb': shearnet .* and mine"):
        reg2.register_plugin(type("P", (), {"shearnet_register": hookimpl(
            lambda self, registry: registry.add("force_model", Glue, name="coulomb"))})(), source="mine")
    # registering the same class twice is not a clash
    reg.add("force_model", Glue)


def test_entry_and_sources():
    reg = Registry(load_entry_points=False)
    e = reg.entry("force_model", "critical_load")
    assert e.source == "shearnet" and e.version and e.obj.__name__ == "CriticalLoadContact"
    reg.register_plugin(GluePlugin(), source="shearnet-glue", version="1.0")
    assert reg.entry("force_model", "glue").source == "shearnet-glue"
    assert reg.entry("force_model", "glue").version == "1.0"
    assert reg.create("force_model", "glue") == Glue()


def _fake_entry_points(monkeypatch, tmp_path, modules: dict[str, str], eps: list[tuple[str, str]]):
    for mod, src in modules.items():
        (tmp_path / f"{mod}.py").write_text(textwrap.dedent(src))
    monkeypatch.syspath_prepend(str(tmp_path))
    fake = md.EntryPoints(md.EntryPoint(name, value, "shearnet") for name, value in eps)
    real = md.entry_points

    def entry_points(**kw):
        return fake if kw.get("group") == "shearnet" else real(**kw)

    monkeypatch.setattr(md, "entry_points", entry_points)


PLUGIN_SRC = """
from shearnet.interfaces import ForceModel
from shearnet.plugins import hookimpl

class {cls}(ForceModel):
    name = "tar"
    def forces(self, state, pairs):
        raise NotImplementedError

@hookimpl
def shearnet_register(registry):
    registry.add("force_model", {cls})
"""


def test_entry_points_are_loaded_and_clashes_name_both(monkeypatch, tmp_path):
    _fake_entry_points(monkeypatch, tmp_path, {"sn_tar_a": PLUGIN_SRC.format(cls="TarA")}, [("tar", "sn_tar_a")])
    reg = Registry()
    assert reg.entry("force_model", "tar").obj.__name__ == "TarA"
    assert "tar" not in Registry(load_entry_points=False).names("force_model")
    _fake_entry_points(monkeypatch, tmp_path, {"sn_tar_b": PLUGIN_SRC.format(cls="TarB")},
                       [("tar", "sn_tar_a"), ("tar2", "sn_tar_b")])
    with pytest.raises(PluginError, match=r"two plugins claim the force model name 'tar': sn_tar_a .*TarA.* "
                                          r"and sn_tar_b .*TarB"):
        Registry()


def test_broken_plugin_names_itself(monkeypatch, tmp_path):
    _fake_entry_points(monkeypatch, tmp_path, {}, [("broken", "sn_no_such_module_xyz")])
    with pytest.raises(PluginError, match="plugin entry point 'broken' \\(sn_no_such_module_xyz\\) failed to load"):
        Registry()


def test_suite_registry_does_not_load_entry_points(monkeypatch, tmp_path, shearnet_registry):
    """tests/conftest.py: get_registry() inside a test is built-ins only (no implicit loading)."""
    _fake_entry_points(monkeypatch, tmp_path, {"sn_tar_c": PLUGIN_SRC.format(cls="TarC")}, [("tar", "sn_tar_c")])
    assert get_registry() is shearnet_registry
    assert "tar" not in get_registry().names("force_model")
    assert {e.source for e in get_registry().entries()} == {"shearnet"}


@pytest.mark.entry_points
def test_opt_in_marker_loads_entry_points():
    # the marked test's registry holds exactly what an explicit Registry() (entry points) holds
    mine = {(e.kind, e.name, e.source) for e in get_registry().entries()}
    assert mine == {(e.kind, e.name, e.source) for e in Registry().entries()}


def test_autoload_switch(monkeypatch, tmp_path):
    _fake_entry_points(monkeypatch, tmp_path, {"sn_tar_d": PLUGIN_SRC.format(cls="TarD")}, [("tar", "sn_tar_d")])
    old = plugins.set_registry(None)
    try:
        monkeypatch.setenv("SHEARNET_DISABLE_PLUGIN_AUTOLOAD", "1")
        assert not plugins.autoload_enabled()
        assert "tar" not in get_registry().names("force_model")
        plugins.set_registry(None)
        monkeypatch.setenv("SHEARNET_DISABLE_PLUGIN_AUTOLOAD", "0")
        assert "tar" in get_registry().names("force_model")
    finally:
        plugins.set_registry(old)


def test_use_registry_restores_the_previous_one():
    outer = get_registry()
    inner = Registry(load_entry_points=False)
    inner.register_plugin(GluePlugin(), source="shearnet-glue")
    with plugins.use_registry(inner):
        assert get_registry() is inner
        cfg = merge(default_config(), {"system": {"N": 30}, "forces": [{"model": "glue"}]})
        assert cfg["forces"][0]["model"] == "glue"
        assert isinstance(build_simulation(cfg).forces[0], Glue)
    assert get_registry() is outer
