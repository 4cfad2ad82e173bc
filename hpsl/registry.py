"""Names for layer and module implementations, for configs and the command line.

Two registries ship: :data:`layers` and :data:`modules`. An entry maps a name to a
class or factory, or to a lazy ``"package.module:attribute"`` string that is only
imported when the name is used (so listing names never imports rerun or dartpy).
A name can be registered once: a second registration under the same name is a
:class:`DuplicateRegistration` error, never a silent overwrite.

Third parties register in their own code::

    from hpsl import registry
    registry.layers.register("my-context", MyContextLayer)

or through the entry-point group ``hpsl.plugins`` in their package metadata::

    [project.entry-points."hpsl.plugins"]
    mypackage = "mypackage.hpsl_plugin:register"     # register(layers, modules) -> None

which :func:`load_plugins` calls (once per entry point). The two shipped registries
call it themselves the first time a name is asked for that is not registered (so
:meth:`hpsl.Stack.from_spec`, :meth:`hpsl.Stack.load` and the command line see installed
plugins without any call); until then no plugin code is imported.
"""

from __future__ import annotations

import importlib
from importlib import metadata
from typing import Any, Callable, Iterator

from hpsl.errors import HpslError

__all__ = ["DuplicateRegistration", "PLUGIN_GROUP", "Registry", "UnknownName", "layers", "load_plugins", "modules"]

PLUGIN_GROUP = "hpsl.plugins"


class DuplicateRegistration(HpslError, ValueError):
    """A name is already registered."""


class UnknownName(HpslError, KeyError):
    """No implementation is registered under a name."""

    def __str__(self) -> str:  # KeyError would quote the whole message
        return str(self.args[0]) if self.args else ""


def _resolve(target: str) -> Any:
    module, _, attr = target.partition(":")
    if not module or not attr:
        raise ValueError(f"a lazy registry target must read 'package.module:attribute', got {target!r}")
    obj = importlib.import_module(module)
    for part in attr.split("."):
        obj = getattr(obj, part)
    return obj


class Registry:
    """Name to implementation, refusing duplicates.

    Parameters
    ----------
    kind
        What the entries are ("layer", "module"), for messages.
    autoload
        Load the installed ``hpsl.plugins`` entry points (:func:`load_plugins`) the first
        time a name or implementation is asked for that is not registered. The shipped
        :data:`layers` and :data:`modules` do; a registry made by hand does not.
    """

    def __init__(self, kind: str, *, autoload: bool = False):
        self.kind = kind
        self.autoload = autoload
        self._entries: dict[str, Any] = {}

    def _load_plugins_once(self) -> bool:
        """On a miss: load the installed plugins (once per process); True when that was done now."""
        global _autoloaded
        if not self.autoload or _autoloaded:
            return False
        _autoloaded = True  # before loading: a plugin asking the registry does not recurse
        try:
            load_plugins()
        except BaseException:
            _autoloaded = False  # a broken plugin is reported again on the next miss, not hidden
            raise
        return True

    def register(self, name: str, target: Any = None) -> Any:
        """Register ``target`` (a class, a factory, or a lazy ``"module:attr"`` string) as ``name``.

        Without ``target`` it returns a decorator. Returns ``target``.

        Raises
        ------
        DuplicateRegistration
            ``name`` is taken.
        """
        if target is None:
            return lambda obj: self.register(name, obj)
        if not isinstance(name, str) or not name.strip():
            raise ValueError(f"a {self.kind} name must be a non-empty str, got {name!r}")
        if name in self._entries:
            raise DuplicateRegistration(
                f"a {self.kind} named {name!r} is already registered ({self._describe(self._entries[name])}); "
                f"choose another name")
        if not (isinstance(target, str) or callable(target)):
            raise TypeError(f"{self.kind} {name!r}: register a class, a factory or a 'module:attr' string, got {target!r}")
        self._entries[name] = target
        return target

    def unregister(self, name: str) -> None:
        """Remove ``name`` (e.g. a test's temporary entry)."""
        self._lookup(name)
        del self._entries[name]

    @staticmethod
    def _describe(target: Any) -> str:
        return target if isinstance(target, str) else f"{getattr(target, '__module__', '?')}:{getattr(target, '__qualname__', target)}"

    def _lookup(self, name: str) -> Any:
        if name not in self._entries:
            self._load_plugins_once()
        try:
            return self._entries[name]
        except KeyError:
            raise UnknownName(f"no {self.kind} named {name!r}; known: {', '.join(self.names()) or 'none'}") from None

    def get(self, name: str) -> Any:
        """The implementation registered as ``name`` (importing a lazy entry now)."""
        target = self._lookup(name)
        if isinstance(target, str):
            target = _resolve(target)
            self._entries[name] = target
        return target

    def create(self, name: str, *args: Any, **kwargs: Any) -> Any:
        """Instantiate the implementation registered as ``name``."""
        return self.get(name)(*args, **kwargs)

    def name_of(self, implementation: Any) -> str:
        """The name ``implementation`` (a class or factory) is registered under.

        Raises
        ------
        UnknownName
            It is not registered.
        """
        dotted = f"{getattr(implementation, '__module__', '')}:{getattr(implementation, '__qualname__', '')}"
        for attempt in range(2):
            for name, target in self._entries.items():
                if target is implementation or target == dotted:
                    return name
            if attempt or not self._load_plugins_once():
                break
        raise UnknownName(f"{dotted} is not a registered {self.kind}; register it "
                          f"(hpsl.registry.{self.kind}s.register(name, cls)) to refer to it by name")

    def names(self) -> tuple[str, ...]:
        """Registered names, sorted."""
        return tuple(sorted(self._entries))

    def __contains__(self, name: object) -> bool:
        if name not in self._entries and isinstance(name, str):
            self._load_plugins_once()
        return name in self._entries

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())

    def __len__(self) -> int:
        return len(self._entries)

    def __repr__(self) -> str:
        return f"Registry({self.kind!r}, names={list(self.names())})"


layers = Registry("layer", autoload=True)
layers.register("observation", "hpsl.layers.observation:ObservationLayer")
layers.register("bayesian-context", "hpsl.layers.context:BayesianContextLayer")
layers.register("psl-context", "hpsl.layers.psl_context:PSLContextLayer")
layers.register("clamped-context", "hpsl.layers.context:ClampedContextLayer")
layers.register("order", "hpsl.layers.order:OrderLayer")
layers.register("switching-context", "hpsl.layers.switching:SwitchingContextLayer")
layers.register("recognition", "hpsl.layers.switching:RecognitionLayer")
layers.register("alternating-observation", "hpsl.layers.alternating:AlternatingObservationLayer")

modules = Registry("module", autoload=True)
modules.register("psl-inverse", "hpsl.modules.inverse:PSLInverse")
modules.register("forward", "hpsl.modules.forward:ForwardModule")
modules.register("reactive-fallback", "hpsl.modules.fallback:ReactiveFallback")
modules.register("view-seeker", "hpsl.modules.seek:ViewSeeker")
modules.register("trust-arbiter", "hpsl.modules.arbiter:TrustArbiter")
modules.register("nearest-neighbour-inverse", "hpsl.modules.cloning:NearestNeighbourInverse")
modules.register("gmr-inverse", "hpsl.modules.gmr:GMRInverse")
modules.register("hold-last", "hpsl.modules.hold:HoldLast")

_loaded_plugins: set[str] = set()
_autoloaded = False  # the shipped registries have loaded the installed plugins


def load_plugins(group: str = PLUGIN_GROUP,
                 entry_points: Callable[..., Any] | None = None) -> list[str]:
    """Call every ``group`` entry point's ``register(layers, modules)`` once; return their names.

    ``entry_points`` replaces :func:`importlib.metadata.entry_points` (for tests).
    A plugin that fails to load raises :class:`HpslError` naming it.
    """
    found = (entry_points or metadata.entry_points)(group=group)
    loaded = []
    for ep in sorted(found, key=lambda e: e.name):
        key = f"{group}:{ep.name}:{ep.value}"
        if key in _loaded_plugins:
            continue
        try:
            hook = ep.load()
            hook(layers, modules)
        except DuplicateRegistration:
            raise
        except Exception as exc:
            raise HpslError(f"hpsl plugin {ep.name!r} ({ep.value}) failed to register: {exc}") from exc
        _loaded_plugins.add(key)
        loaded.append(ep.name)
    return loaded
