"""Registry: names to implementations, duplicates refused, plugins via entry points."""

from __future__ import annotations

import subprocess
import sys

import pytest

from hpsl import registry
from hpsl.errors import HpslError
from hpsl.layers import (BayesianContextLayer, ClampedContextLayer, ObservationLayer, PSLContextLayer, RecognitionLayer,
                         SwitchingContextLayer)
from hpsl.modules import (ForwardModule, GMRInverse, NearestNeighbourInverse, PSLInverse, ReactiveFallback,
                          TrustArbiter, ViewSeeker)
from hpsl.layers.alternating import AlternatingObservationLayer
from hpsl.layers.order import OrderLayer
from hpsl.modules.hold import HoldLast
from hpsl.registry import DuplicateRegistration, Registry, UnknownName, load_plugins


def test_shipped_names_resolve_to_the_shipped_classes():
    assert registry.layers.names() == ("alternating-observation", "bayesian-context", "clamped-context",
                                       "observation", "order", "psl-context", "recognition", "switching-context")
    assert registry.layers.get("order") is OrderLayer
    assert registry.layers.get("switching-context") is SwitchingContextLayer
    assert registry.layers.get("recognition") is RecognitionLayer
    assert registry.layers.get("clamped-context") is ClampedContextLayer
    assert registry.layers.get("observation") is ObservationLayer
    assert registry.layers.get("bayesian-context") is BayesianContextLayer
    assert registry.layers.get("psl-context") is PSLContextLayer
    assert registry.modules.names() == ("forward", "gmr-inverse", "hold-last", "nearest-neighbour-inverse",
                                        "psl-inverse", "reactive-fallback", "trust-arbiter", "view-seeker")
    assert [registry.modules.get(n) for n in registry.modules.names()] == [
        ForwardModule, GMRInverse, HoldLast, NearestNeighbourInverse, PSLInverse, ReactiveFallback, TrustArbiter,
        ViewSeeker]
    assert registry.layers.get("alternating-observation") is AlternatingObservationLayer
    layer = registry.layers.create("psl-context", period=10)
    assert isinstance(layer, PSLContextLayer) and layer.period == 10


def test_duplicates_are_refused():
    reg = Registry("layer")
    reg.register("mine", BayesianContextLayer)
    with pytest.raises(DuplicateRegistration, match="a layer named 'mine' is already registered"):
        reg.register("mine", PSLContextLayer)
    assert reg.get("mine") is BayesianContextLayer
    with pytest.raises(DuplicateRegistration):
        registry.layers.register("observation", ObservationLayer)


def test_unknown_names_and_bad_targets():
    reg = Registry("module")
    with pytest.raises(UnknownName, match="no module named 'x'; known: none"):
        reg.get("x")
    with pytest.raises(TypeError, match="register a class"):
        reg.register("y", 42)
    with pytest.raises(ValueError, match="non-empty"):
        reg.register(" ", PSLInverse)
    reg.register("lazy", "hpsl.modules.inverse")
    with pytest.raises(ValueError, match="'package.module:attribute'"):
        reg.get("lazy")


def test_decorator_and_unregister():
    reg = Registry("layer")

    @reg.register("decorated")
    class Mine(BayesianContextLayer):
        pass

    assert reg.get("decorated") is Mine and "decorated" in reg and len(reg) == 1
    reg.unregister("decorated")
    assert "decorated" not in reg


class EntryPoint:
    def __init__(self, name, hook):
        self.name, self.value, self._hook = name, f"tests:{name}", hook

    def load(self):
        return self._hook


def test_plugins_register_through_the_entry_point_group():
    seen = {}

    def hook(layers, modules):
        layers.register("third-party-context", PSLContextLayer)
        seen["called"] = seen.get("called", 0) + 1

    def entry_points(group):
        seen["group"] = group
        return [EntryPoint("third", hook)]

    try:
        assert load_plugins(entry_points=entry_points) == ["third"]
        assert seen == {"group": "hpsl.plugins", "called": 1}
        assert registry.layers.get("third-party-context") is PSLContextLayer
        assert load_plugins(entry_points=entry_points) == []  # once per entry point
    finally:
        registry.layers.unregister("third-party-context")


def test_a_broken_plugin_is_named():
    def hook(layers, modules):
        raise RuntimeError("boom")

    with pytest.raises(HpslError, match="hpsl plugin 'bad' .* failed to register: boom"):
        load_plugins(entry_points=lambda group: [EntryPoint("bad", hook)])


def test_listing_names_imports_no_heavy_dependency():
    code = ("import sys, hpsl.registry as r; r.layers.names(); r.modules.names(); "
            "import hpsl.stack, hpsl.layers, hpsl.modules, hpsl.bus, hpsl.testing, hpsl.viz; "
            "print(sorted(m for m in ('rerun', 'dartpy') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_name_of_finds_lazy_and_direct_entries():
    assert registry.layers.name_of(PSLContextLayer) == "psl-context"
    reg = Registry("layer")
    reg.register("direct", BayesianContextLayer)
    assert reg.name_of(BayesianContextLayer) == "direct"
    with pytest.raises(UnknownName, match="is not a registered layer"):
        reg.name_of(PSLContextLayer)
