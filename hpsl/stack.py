"""Composing layers and modules into a checked graph, training it, saving it; running it
(:meth:`Stack.run`) through a :class:`hpsl.session.Session`.

A :class:`Stack` is built from a list of layers, bottom (observation) first, and a
list of modules::

    from hpsl.layers import ObservationLayer, BayesianContextLayer
    from hpsl.modules import default_modules
    from hpsl.stack import Stack

    stack = Stack([ObservationLayer(), BayesianContextLayer()], default_modules())
    stack.train(demonstrations)                 # each one: .label (context) and .events (T, D)
    result = stack.run(FakeWorld(room()), ticks=200, sinks=[RerunSink("run.rrd")])

Consecutive layers are wired to each other (each layer's bottom-up topic feeds the
one above, each context layer's responsibility goes back down as the delayed prior
of the one below); modules name the topics they read. The whole graph, including
the robot source (which reads the command one tick late), is checked when the
stack is built (:func:`hpsl.bus.build_wiring`). ``stack.replace("context",
PSLContextLayer())`` swaps one part in one line.

The stack owns every layer's state (:meth:`Stack.state`), seeds it, resets it and
snapshots it; the layer objects themselves stay pure descriptions. ``session =
stack.start(...)`` runs it inside someone else's loop, ``command = session.step(event)``
one tick at a time (:mod:`hpsl.session`); :meth:`Stack.run` is that loop over a source.
"""

from __future__ import annotations

from typing import Any, Iterable, Mapping, Sequence

import attrs
import numpy as np

from hpsl.bus import Bus, Input, LayerError, MessageSink, Topic, Wiring, build_wiring, delayed
from hpsl.layers.messages import Command, LaserScan, RobotEvent, RobotPose
# running lives in hpsl.session; its names stay importable from here
from hpsl.session import KEEPS, RunResult, RunSummary, Session, SessionError, Tick

__all__ = ["KEEPS", "Replay", "RunResult", "RunSummary", "Session", "SessionError", "SourceNode", "Stack", "Tick"]

class SourceNode:
    """The robot (or any event source) as a node of the wiring graph.

    It publishes ``<name>/event`` (:class:`RobotEvent`), ``<name>/pose`` and
    ``<name>/scan`` (when the source has them) and reads the command topic one
    tick late: the command decided at tick ``t`` is applied between ``t`` and ``t+1``.
    """

    period = 1

    def __init__(self, name: str = "robot", command_topic: str | None = None):
        self.name = name
        self.command_topic = command_topic
        self.event_topic = Topic(f"{name}/event", RobotEvent)
        self.pose_topic = Topic(f"{name}/pose", RobotPose)
        self.scan_topic = Topic(f"{name}/scan", LaserScan)

    @property
    def inputs(self) -> tuple[Input, ...]:
        return () if self.command_topic is None else (delayed(Topic(self.command_topic, Command)),)

    @property
    def outputs(self) -> tuple[Topic, ...]:
        return (self.event_topic, self.pose_topic, self.scan_topic)


class Replay:
    """An event source that plays back recorded events and ignores commands.

    For recognition on recorded data and for tests without a world.

    Parameters
    ----------
    events
        (T, D) array, one event per tick.
    layout
        Optional :class:`hpsl.robots.EventLayout` of the events.
    dt
        Seconds per tick, for the simulation-time timeline.
    """

    def __init__(self, events: Any, layout: Any = None, dt: float = 1.0):
        arr = np.asarray(events, dtype=float)
        if arr.ndim != 2 or len(arr) == 0:
            raise ValueError(f"Replay needs a non-empty (T, D) array of events, got shape {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ValueError("Replay: events contain NaN or inf")
        if layout is not None and layout.dim != arr.shape[1]:
            raise ValueError(f"Replay: the layout has {layout.dim} dimensions, the events {arr.shape[1]}")
        self.events = arr
        self.layout = layout
        self.dt = float(dt)
        self._t = 0
        self.commands: list[np.ndarray] = []

    def __len__(self) -> int:
        return len(self.events)

    @property
    def time(self) -> float:
        return self._t * self.dt

    def reset(self, seed: int | None = None, start: Any = None) -> np.ndarray:
        self._t = 0
        self.commands = []
        return self.events[0].copy()

    def step(self, command: Any) -> np.ndarray:
        if self._t + 1 >= len(self.events):
            raise IndexError(f"Replay has only {len(self.events)} events")
        self.commands.append(None if command is None else np.asarray(command, dtype=float))
        self._t += 1
        return self.events[self._t].copy()


_STACK_KIND = "Stack"
_STACK_VERSION = 1


def _node_seeds(seed: int | None, n: int) -> list[int | None]:
    if seed is None:
        return [None] * n
    # One independent stream per node, by position in the stack (layers, then modules).
    return [int(s) for s in np.random.SeedSequence(seed).generate_state(n)]


def _json_normal(value: Any) -> Any:
    import json

    return json.loads(json.dumps(value))


def _check_restored(name: str, state: Any, meta: Mapping[str, Any], saved: Mapping[str, np.ndarray]) -> None:
    """A restored state must give back what was saved: the same metadata and array names, dtypes, values."""
    meta2, arrays2 = state.learned()
    if _json_normal(meta2) != _json_normal(dict(meta)):
        raise ValueError(f"node {name!r}: its saved metadata {dict(meta)} does not fit its class "
                         f"(restored: {meta2})")
    if set(arrays2) != set(saved):
        raise ValueError(f"node {name!r}: the file holds arrays {sorted(saved)}, its class keeps "
                         f"{sorted(arrays2)}")
    for key, arr in saved.items():
        again = np.asarray(arrays2[key])
        if arr.dtype == np.uint8 and again.dtype == np.uint8:
            continue  # an embedded learner file, checked by its own loader; its bytes may differ by version
        if again.dtype != arr.dtype or again.shape != arr.shape:
            raise ValueError(f"node {name!r}: array {key!r} is {arr.ndim}-D {arr.dtype} {arr.shape}, its class "
                             f"keeps {again.ndim}-D {again.dtype} {again.shape}")
        if not np.array_equal(again, arr):
            raise ValueError(f"node {name!r}: array {key!r} does not survive restoring")


def _contexts_of(state: Any) -> tuple[str, ...] | None:
    for holder in (state, getattr(state, "backend", None)):
        contexts = getattr(holder, "contexts", None) if holder is not None else None
        if contexts is not None and not callable(contexts):
            return tuple(contexts)
    return None


def _fits(value: Any, annotation: Any) -> bool | None:
    """Whether ``value`` (plain data from a spec) fits a simple type annotation string:
    ``float`` (any real number but a bool), ``int`` (a whole number, not a bool or
    ``2.5``), ``bool``, ``str``, ``None``, ``tuple[float, ...]``, ``dict[str, float]``
    and unions of those. ``None`` when the annotation is something else (not checked)."""
    import numbers

    if not isinstance(annotation, str):
        return None
    checks = []
    for part in (p.strip() for p in annotation.split("|")):
        if part == "None":
            checks.append(lambda v: v is None)
        elif part == "bool":
            checks.append(lambda v: isinstance(v, (bool, np.bool_)))
        elif part == "int":
            checks.append(lambda v: isinstance(v, numbers.Integral) and not isinstance(v, (bool, np.bool_)))
        elif part == "float":
            checks.append(lambda v: isinstance(v, numbers.Real) and not isinstance(v, (bool, np.bool_)))
        elif part == "str":
            checks.append(lambda v: isinstance(v, str))
        elif part in ("tuple[float, ...]", "dict[str, float]"):
            def real(v: Any) -> bool:
                return isinstance(v, numbers.Real) and not isinstance(v, (bool, np.bool_))
            if part.startswith("tuple"):
                checks.append(lambda v: isinstance(v, (list, tuple)) and all(real(x) for x in v))
            else:
                checks.append(lambda v: isinstance(v, Mapping) and all(isinstance(k, str) and real(x)
                                                                        for k, x in v.items()))
        else:
            return None
    return any(check(value) for check in checks)


def _check_types(where: str, values: Mapping[str, Any], annotations: Mapping[str, Any]) -> None:
    """``TypeError`` naming the first value of ``values`` that does not fit its annotation."""
    for key, value in values.items():
        if key == "name" and key in annotations and not (isinstance(value, str) and value):
            raise TypeError(f"{where}: 'name' must be a non-empty string (leave it out for the default), "
                            f"got {value!r}")
        if _fits(value, annotations.get(key)) is False:
            raise TypeError(f"{where}: {key!r} must be {annotations[key]}, got {value!r}")


def _init_annotations(impl: Any) -> dict[str, Any]:
    import inspect

    try:
        params = inspect.signature(impl).parameters
    except (TypeError, ValueError):
        return {}
    return {k: p.annotation for k, p in params.items() if p.annotation is not inspect.Parameter.empty}


def _check_contexts(stack: "Stack") -> None:
    """Each context layer must know every context the layer below reports, by distinct names."""
    for below, above in zip(stack.layers, stack.layers[1:]):
        lower = _contexts_of(stack._states[below.name])
        upper = _contexts_of(stack._states[above.name])
        if getattr(above, "learns_composites", False):  # its contexts are routines of the behaviors below
            upper = getattr(stack._states[above.name], "behaviors", upper)
        if lower is None or upper is None or not stack._states[above.name].trained:
            continue
        if len(set(upper)) != len(upper):
            raise ValueError(f"layer {above.name!r} names a context twice: {list(upper)}")
        missing = [c for c in lower if c not in upper]
        if missing:
            raise ValueError(f"layer {above.name!r} knows contexts {list(upper)}, but {below.name!r} below it "
                             f"reports {missing} too")


class Stack:
    """Layers (bottom first) and modules, wired into one checked graph.

    Parameters
    ----------
    layers
        Observation layer first, then context layers upwards. A layer with a
        ``connect(below, above)`` method is wired into the hierarchy; one without
        is taken as it is (it names its own topics).
    modules
        Forward/inverse modules, fallback, arbiter, or anything with the layer contract.
    command_topic
        The :class:`Command` topic sent to the robot; ``None`` runs without commands
        (a replay). With the default and no module publishing it, there is none.
    source
        Name of the source node (its topics are ``<source>/event`` ...).
    seed
        Seeds every node's state (one independent stream each).

    Raises
    ------
    hpsl.bus.WiringError
        When the graph cannot run (see :func:`hpsl.bus.build_wiring`).
    """

    def __init__(self, layers: Sequence[Any], modules: Sequence[Any] = (), *,
                 command_topic: str | None = "arbiter/command", source: str = "robot", seed: int | None = 0):
        layers, modules = list(layers), list(modules)
        if not layers:
            raise ValueError("a stack needs at least one layer (the observation layer)")
        self._given = (tuple(layers), tuple(modules))
        self._options = {"command_topic": command_topic, "source": source, "seed": seed}
        published = {t.name for node in [*layers, *modules] for t in _outputs_of(node)}
        if command_topic is not None and command_topic not in published and not modules:
            command_topic = None
        self.command_topic = command_topic
        self.source = SourceNode(source, command_topic)
        self.layers: tuple[Any, ...] = tuple(self._connect(layers))
        self.modules: tuple[Any, ...] = tuple(modules)
        self.wiring: Wiring = build_wiring([self.source, *self.layers, *self.modules])
        self.bus = Bus(self.wiring.topics.values())
        self.seed = seed
        seeds = _node_seeds(seed, len(self.layers) + len(self.modules))
        self._states = {node.name: node.new_state(s) for node, s in zip([*self.layers, *self.modules], seeds)}
        self._session: Session | None = None  # the open session (one at a time), see Stack.start

    def _connect(self, layers: list[Any]) -> list[Any]:
        connected = []
        for i, layer in enumerate(layers):
            if not callable(getattr(layer, "connect", None)):
                connected.append(layer)
                continue
            below = self.source.event_topic if i == 0 else getattr(connected[i - 1], "up_topic", None)
            above = getattr(layers[i + 1], "down_topic", None) if i + 1 < len(layers) else None
            connected.append(layer.connect(below, above))
        return connected

    # ------------------------------------------------------------------ inspection
    @property
    def nodes(self) -> tuple[Any, ...]:
        """Layers then modules, as wired."""
        return (*self.layers, *self.modules)

    def __getitem__(self, name: str) -> Any:
        for node in self.nodes:
            if node.name == name:
                return node
        raise KeyError(f"no layer or module named {name!r} (have: {[n.name for n in self.nodes]})")

    def state(self, name: str) -> Any:
        """The state object of the layer or module ``name`` (owned by this stack)."""
        self[name]
        return self._states[name]

    def to_dot(self) -> str:
        """The wiring graph as Graphviz DOT text."""
        return self.wiring.to_dot()

    def snapshot(self) -> dict[str, dict[str, Any]]:
        """Every node's state snapshot, by node name."""
        return {name: state.snapshot() for name, state in self._states.items()}

    def __repr__(self) -> str:
        return f"Stack(order={list(self.wiring.order)})"

    # ------------------------------------------------------------------ composing
    @classmethod
    def from_spec(cls, spec: Mapping[str, Any]) -> "Stack":
        """Build a stack from plain data (a config file, the command line) through :mod:`hpsl.registry`.

        ``spec`` holds ``"layers"`` (required) and optionally ``"modules"`` (a list, or
        ``"default"`` for :func:`hpsl.modules.default_modules`), ``"command_topic"``,
        ``"source"`` and ``"seed"``. Each layer or module is a registered name or a
        mapping ``{"type": name, "params": {...}, **keyword arguments}``; ``params``
        becomes the implementation's parameter record::

            Stack.from_spec({"layers": ["observation", "bayesian-context",
                                        {"type": "psl-context", "period": 10, "params": {"bias": 0.2}}],
                             "modules": "default"})
        """
        from hpsl import registry

        if not isinstance(spec, Mapping) or "layers" not in spec:
            raise ValueError("a stack spec is a mapping with a 'layers' list")
        unknown = set(spec) - {"layers", "modules", "command_topic", "source", "seed"}
        if unknown:
            raise ValueError(f"unknown stack spec keys: {sorted(unknown)}")

        def make(reg: Any, item: Any, where: str) -> Any:
            if isinstance(item, str):
                return reg.create(item)
            if not isinstance(item, Mapping) or "type" not in item:
                raise ValueError(f"{where}: expected a registered name or a mapping with 'type', got {item!r}")
            kwargs = {k: v for k, v in item.items() if k not in ("type", "params")}
            impl = reg.get(item["type"])
            _check_types(f"{where} ({item['type']!r})", kwargs, _init_annotations(impl))
            if "params" in item:
                params_type = getattr(impl, "params_type", None)
                if params_type is None:
                    raise ValueError(f"{where}: {item['type']!r} takes no params record")
                if not isinstance(item["params"], Mapping):
                    raise ValueError(f"{where}: params must be a mapping, got {item['params']!r}")
                if attrs.has(params_type):
                    _check_types(f"{where} ({item['type']!r}) params", item["params"],
                                 {f.name: f.type for f in attrs.fields(params_type)})
                try:
                    kwargs["params"] = params_type(**item["params"])
                except (TypeError, ValueError) as exc:
                    raise type(exc)(f"{where} ({item['type']!r}) params: {exc}") from exc
            return impl(**kwargs)

        if not isinstance(spec["layers"], (list, tuple)):
            raise ValueError(f"a stack spec's 'layers' is a list, got {spec['layers']!r}")
        layers = [make(registry.layers, item, f"layers[{i}]") for i, item in enumerate(spec["layers"])]
        modules_spec = spec.get("modules", ())
        if modules_spec == "default":
            from hpsl.modules import default_modules
            modules = default_modules()
        else:
            modules = [make(registry.modules, item, f"modules[{i}]") for i, item in enumerate(modules_spec)]
        options = {k: spec[k] for k in ("command_topic", "source", "seed") if k in spec}
        _check_types("stack spec", options, _init_annotations(cls))
        return cls(layers, modules, **options)

    def replace(self, name: str, new: Any) -> "Stack":
        """A new, untrained stack with the layer or module ``name`` replaced by ``new``.

        ``new`` must fit the same place (a context layer for a context layer, a
        module publishing the topics the others read); the wiring is checked again.
        """
        layers, modules = self._given
        hits = [i for i, n in enumerate(self.layers) if n.name == name]
        if hits:
            layers = tuple(new if i == hits[0] else n for i, n in enumerate(layers))
        else:
            mods = [i for i, n in enumerate(self.modules) if n.name == name]
            if not mods:
                raise KeyError(f"no layer or module named {name!r} (have: {[n.name for n in self.nodes]})")
            modules = tuple(new if i == mods[0] else n for i, n in enumerate(modules))
        return Stack(layers, modules, **self._options)

    def reconfigured(self, name: str, new: Any) -> "Stack":
        """A copy of this stack, trained as it is, with the layer or module ``name``
        described by ``new`` (of the same class): for settings that change how a trained
        part runs, not what it learned, e.g. ``OrderLayer(OrderParams(clamp="News"))`` to
        perform another routine with the same trained stack.

        Raises
        ------
        TypeError
            ``new`` is of another class than the part it replaces.
        """
        old = self[name]
        if type(new) is not type(old):
            raise TypeError(f"{name!r} is a {type(old).__name__}; reconfigure it with one, not a "
                            f"{type(new).__name__} (use replace() to swap in another kind and retrain)")
        if new.name != name:
            new = new.renamed(name)
        stack = self.replace(name, new)
        for node_name, state in self._states.items():
            if state.trained:
                meta, arrays = state.learned()
                stack._states[node_name].restore(meta, arrays)
        return stack

    # ------------------------------------------------------------------ persistence
    def save(self, path: Any) -> None:
        """Write the stack (its description and everything it learned) to one pickle-free ``.npz``.

        Every layer and module must be registered in :mod:`hpsl.registry` (that is how
        :meth:`load` finds its class) and expose ``spec()`` (as :class:`LayerBase` does).
        The write is atomic.
        """
        from hpsl import registry
        from hpsl.psl._io import save_arrays

        def describe(reg: Any, node: Any) -> dict[str, Any]:
            spec = getattr(node, "spec", None)
            if not callable(spec):
                raise TypeError(f"{node.name!r} ({type(node).__name__}) has no spec(); it cannot be saved")
            return {"type": reg.name_of(type(node)), **spec()}

        layers, modules = self._given
        description = {"layers": [describe(registry.layers, n) for n in layers],
                       "modules": [describe(registry.modules, n) for n in modules], **self._options}
        nodes_meta: dict[str, Any] = {}
        arrays: dict[str, np.ndarray] = {}
        for name, state in self._states.items():
            meta, learned = state.learned()
            nodes_meta[name] = {"trained": state.trained, "meta": meta}
            arrays.update({f"{name}.{key}": np.asarray(value) for key, value in learned.items()})
        save_arrays(path, _STACK_KIND, _STACK_VERSION, {"stack": description, "nodes": nodes_meta}, arrays)

    @classmethod
    def load(cls, path: Any) -> "Stack":
        """Read a stack written by :meth:`save`, trained as it was saved.

        The whole file is checked here, not at the first tick: every array belongs to
        a node, every trained node takes back exactly what was saved (its ``learned()``
        after restoring gives the same arrays, dtypes and metadata), float arrays are
        finite, all nodes are trained or none, and each context layer knows every
        context the layer below it reports (distinct names).

        Raises
        ------
        FileNotFoundError
            No such file.
        hpsl.errors.FileFormatError
            Not a stack file, truncated, or its content does not fit the registered classes.
        """
        from hpsl.errors import FileFormatError
        from hpsl.psl._io import MALFORMED, load_arrays

        def allowed(name: str, meta: Any) -> bool:
            nodes = meta.get("nodes") if isinstance(meta, dict) else None
            return isinstance(nodes, dict) and any(name.startswith(f"{n}.") for n in nodes)

        meta, arrays = load_arrays(path, _STACK_KIND, (_STACK_VERSION,), allowed=allowed)
        try:
            if not isinstance(meta, dict) or not isinstance(meta.get("nodes"), dict):
                raise ValueError("the header has no 'nodes' object")
            stack = cls.from_spec(meta["stack"])
            nodes = meta["nodes"]
            if set(nodes) != set(stack._states):
                raise ValueError(f"saved nodes {sorted(nodes)} differ from the rebuilt {sorted(stack._states)}")
            for name, arr in arrays.items():
                if arr.dtype.kind in "fc" and not np.all(np.isfinite(arr)):
                    raise ValueError(f"array {name!r} holds NaN or inf")
            trained = {}
            for name, state in stack._states.items():
                entry = nodes[name]
                if not isinstance(entry, dict) or not isinstance(entry.get("trained"), bool) \
                        or not isinstance(entry.get("meta"), dict):
                    raise ValueError(f"node {name!r}: the entry needs a true/false 'trained' and a 'meta' object")
                trained[name] = entry["trained"]
                prefix = f"{name}."
                learned = {k[len(prefix):]: v for k, v in arrays.items()
                           if k.startswith(prefix) and not any(k.startswith(f"{o}.") and len(o) > len(name)
                                                               for o in nodes)}
                if not entry["trained"]:
                    # an untrained node saves what a fresh state reports (e.g. which learner), no arrays
                    if learned or _json_normal(dict(entry["meta"])) != _json_normal(state.learned()[0]):
                        raise ValueError(f"node {name!r} is marked untrained but the file holds what it learned")
                    continue
                try:
                    state.restore(entry["meta"], learned)
                except MALFORMED as exc:
                    raise ValueError(f"node {name!r}: {type(exc).__name__}: {exc}") from exc
                _check_restored(name, state, entry["meta"], learned)
            if len(set(trained.values())) > 1:
                raise ValueError(f"nodes {sorted(n for n, t in trained.items() if not t)} are untrained while "
                                 "the others are trained; a stack is trained as a whole")
            _check_contexts(stack)
        except FileFormatError:
            raise
        except MALFORMED as exc:
            raise FileFormatError(f"{path} does not hold a stack these classes can rebuild: {exc}") from exc
        return stack

    # ------------------------------------------------------------------ learning
    def train(self, demonstrations: Iterable[Any]) -> "Stack":
        """Train every layer and module, bottom up, on the same demonstrations.

        Each demonstration carries ``.label`` (its behavior: the context name) and
        ``.events`` (a (T, D) array); ``.step_labels`` is used where present.

        When a layer learns composites (``learns_composites = True``, as
        :class:`hpsl.layers.OrderLayer` does), a *routine* — a demonstration whose step
        labels name two or more behaviors under a label of its own — goes to that layer
        whole and to every other node cut into one demonstration per behavior
        (:func:`hpsl.layers.order.split_composites`).
        """
        demos = list(demonstrations)
        if not demos:
            raise ValueError("train needs at least one demonstration")
        pieces = demos
        if any(getattr(node, "learns_composites", False) for node in self.nodes):
            from hpsl.layers.order import split_composites

            pieces = split_composites(demos)
        for node in self.nodes:
            try:
                node.train(self._states[node.name], demos if getattr(node, "learns_composites", False) else pieces)
            except (ValueError, TypeError, KeyError) as exc:
                # Same exception class, so callers can still catch ValueError etc., with the node named.
                raise type(exc)(f"training {node.name!r} failed: {exc}") from exc
        return self

    def reset(self, seed: int | None = None) -> None:
        """Reset every node's running state (keeping what was learned); reseed when ``seed`` is given."""
        seeds = _node_seeds(seed, len(self._states)) if seed is not None else [None] * len(self._states)
        for state, s in zip(self._states.values(), seeds):
            state.reset(s)

    # ------------------------------------------------------------------ running
    def start(self, *, seed: int | None = None, sinks: Sequence[MessageSink] = (), keep: str = "all",
              layout: Any = None, dt: float | None = None, laser_angles: Any = None, world: Any = None) -> Session:
        """Start a run that the caller steps, one event at a time (:class:`hpsl.session.Session`).

        Every node is reset (reseeded with ``seed`` if given) and started, and the sinks
        are started; then ``command = session.step(event)`` runs one tick. This is what
        :meth:`run` does with a source; use it when the loop is someone else's. A stack
        runs one session at a time: a later ``start`` or ``run`` closes this one.

        Parameters
        ----------
        seed
            Reseeds every node's state (as :meth:`reset`); ``None`` keeps the seeds.
        sinks
            Observers of every message (e.g. :class:`hpsl.viz.RerunSink`), closed with the session.
        keep
            ``"all"``: the session's :meth:`~hpsl.session.Session.result` holds every
            tick; ``"summary"``: only the :class:`RunSummary` (memory does not grow).
        layout
            The events' :class:`hpsl.robots.EventLayout` (checks each event's length; with
            ``laser_angles`` it also names the laser beams for the scan topic).
        dt
            Seconds per tick (the ``sim_time`` timeline when ``step`` is given no time).
        laser_angles
            Beam angles (rad) of the laser, for the scan topic and the viewer.
        world
            The :class:`hpsl.worlds.WorldDescription` the robot is in: the viewer's map and
            the regions of the :class:`RunSummary`.

        Raises
        ------
        hpsl.session.SessionError
            The stack has not been trained.
        """
        return Session(self, seed=seed, sinks=sinks, keep=keep, layout=layout, dt=dt, laser_angles=laser_angles,
                       world=world)

    def run(self, source: Any, ticks: int, *, sinks: Sequence[MessageSink] = (), seed: int | None = None,
            start: Any = None, keep: str = "all") -> RunResult:
        """Close the loop with ``source`` for ``ticks`` ticks.

        ``source`` is an :class:`hpsl.robots.Environment` (``reset``/``step``, with
        ``layout``, ``pose``, ``laser_angles`` and ``time`` where it has them) or a
        :class:`Replay`. This is a loop over :meth:`start`'s session: every node is
        reset (reseeded with ``seed`` if given) and started, the source is reset
        (``seed``, ``start``), then each tick the source's event, pose and scan are
        published, every node whose period divides the tick runs in dispatch order,
        and the command is applied to the source.

        ``keep="all"`` keeps every tick's event, trust, command, ``λ`` and pose in
        the result (about 0.8 KB a tick); ``keep="summary"`` keeps only the
        :class:`RunSummary` (streamed in both modes), whose memory does not grow
        with the run, for long runs; sinks see every message either way.

        Raises
        ------
        hpsl.bus.LayerError
            A node or the source failed (or gave a bad event); the message names it and the tick.
        hpsl.session.SessionError
            The stack has not been trained.
        """
        if not isinstance(ticks, int) or isinstance(ticks, bool) or ticks < 1:
            raise ValueError(f"ticks must be a positive int, got {ticks!r}")
        if keep not in KEEPS:
            raise ValueError(f"keep must be one of {KEEPS}, got {keep!r}")
        if hasattr(source, "__len__") and ticks > len(source):
            raise ValueError(f"the source has {len(source)} events, fewer than ticks={ticks}")
        layout = getattr(source, "layout", None)
        dt = getattr(source, "dt", None)
        n_action = getattr(layout, "n_action", 0)
        with self.start(seed=seed, sinks=sinks, keep=keep, layout=layout, dt=dt,
                        laser_angles=getattr(source, "laser_angles", None),
                        world=getattr(source, "description", None)) as session:
            event = source.reset(seed=seed, start=start) if start is not None else source.reset(seed=seed)
            command = None
            for tick in range(ticks):
                try:
                    if tick > 0:
                        event = source.step(np.zeros(n_action) if command is None else command)
                    event = session.check_event(event)
                except Exception as exc:
                    raise LayerError(f"the source ({type(source).__name__}) failed at tick {tick}: "
                                     f"{type(exc).__name__}: {exc}") from exc
                # the tick itself is Session.step's (the event was checked just above)
                command = session._advance(event, getattr(source, "pose", None), bool(getattr(source, "bumped", False)),
                                           float(getattr(source, "time", tick * (dt or 1.0))))
            return session.result()


def _outputs_of(node: Any) -> tuple[Topic, ...]:
    try:
        return tuple(node.outputs)
    except Exception:  # a node that needs wiring first; build_wiring reports it properly later
        return ()
