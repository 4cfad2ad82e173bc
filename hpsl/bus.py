"""Typed topics, immutable messages and the checked wiring graph of a stack.

A :class:`Topic` names its message class; a :class:`Message` is a frozen attrs
record carrying the ``tick`` it was published at, the ``source`` (the publishing
node's name) and its payload. Every stack has its own :class:`Bus`: there is no
global one, so two stacks (or two tests) never see each other's messages.

The wiring is checked when a stack is built (:func:`build_wiring`), not on the
first step: a topic nobody publishes, two publishers of one topic, a subscriber
expecting another message class than the publisher declares, or a cycle of
same-tick reads are :class:`WiringError` s. A cycle is legal only when one of its
edges is an explicit one-tick delay (:func:`delayed`): the subscriber reads the
message as it was at the end of the previous tick.

Dispatch is synchronous and deterministic: once per tick every node whose period
divides the tick runs, in the topological order of the same-tick edges; ties are
broken by the order in which the nodes were given.
"""

from __future__ import annotations

import logging
import warnings
from typing import Any, Iterable, Mapping, Protocol, Sequence, runtime_checkable

import attrs
import networkx as nx
import numpy as np

from hpsl.errors import HpslError

__all__ = [
    "Bus",
    "Input",
    "LayerError",
    "Message",
    "MessageSink",
    "MessageRecorder",
    "Node",
    "Topic",
    "Wiring",
    "WiringError",
    "WiringTypeError",
    "as_input",
    "build_wiring",
    "delayed",
    "frozen_array",
    "messages_equal",
    "to_dot",
]

log = logging.getLogger(__name__)


class WiringError(HpslError, ValueError):
    """The graph of publishers and subscribers cannot run as built."""


class WiringTypeError(WiringError, TypeError):
    """A subscriber expects another message class than the topic's publisher declares."""


class LayerError(HpslError, RuntimeError):
    """A layer or module failed while running; the message names it and the tick."""


# --------------------------------------------------------------------------- messages


def frozen_array(value: Any) -> np.ndarray:
    """Return a read-only float copy of ``value`` (messages must not change after publishing)."""
    arr = np.array(value, dtype=float, copy=True)
    arr.setflags(write=False)
    return arr


def optional_frozen_array(value: Any) -> np.ndarray | None:
    """Like :func:`frozen_array`, passing ``None`` through (e.g. "no prediction")."""
    return None if value is None else frozen_array(value)


@attrs.frozen(kw_only=True, eq=False)
class Message:
    """Base class of everything on the bus.

    Subclasses add payload fields and must themselves be ``@attrs.frozen``.
    ``eq=False`` because payloads hold numpy arrays; compare with
    :func:`messages_equal`.
    """

    tick: int = attrs.field(validator=attrs.validators.instance_of(int))
    source: str = attrs.field(validator=attrs.validators.instance_of(str))


def _values_equal(a: Any, b: Any) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        if a is None or b is None:
            return False
        a, b = np.asarray(a), np.asarray(b)
        return a.shape == b.shape and bool(np.array_equal(a, b, equal_nan=a.dtype.kind == "f"))
    if isinstance(a, (tuple, list)) and isinstance(b, (tuple, list)):
        return len(a) == len(b) and all(_values_equal(x, y) for x, y in zip(a, b))
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_values_equal(a[k], b[k]) for k in a)
    if attrs.has(type(a)) and type(a) is type(b):
        return all(_values_equal(getattr(a, f.name), getattr(b, f.name)) for f in attrs.fields(type(a)))
    return bool(a == b)


def messages_equal(a: Any, b: Any) -> bool:
    """Field-by-field equality of two messages (or snapshots), arrays compared exactly."""
    return type(a) is type(b) and _values_equal(a, b)


@attrs.frozen
class Topic:
    """A named channel carrying messages of exactly one class.

    Parameters
    ----------
    name
        Unique within a stack, e.g. ``"observation/prediction"``.
    message_type
        The :class:`Message` subclass every message on this topic must be.
    """

    name: str = attrs.field(validator=attrs.validators.instance_of(str))
    message_type: type = attrs.field()

    @message_type.validator
    def _check_type(self, _attr: Any, value: Any) -> None:
        if not (isinstance(value, type) and issubclass(value, Message)):
            raise TypeError(f"topic {self.name!r}: message_type must be a Message subclass, got {value!r}")

    def __attrs_post_init__(self) -> None:
        if not self.name:
            raise ValueError("a topic needs a non-empty name")


@attrs.frozen
class Input:
    """A subscription of a node to a topic.

    ``delayed=True`` is the explicit one-tick delay: the node reads the message as
    it stood at the end of the previous tick, which is what breaks a feedback cycle
    (e.g. a context layer's prior read by the observation layer below it).
    """

    topic: Topic
    delayed: bool = False


def delayed(topic: Topic) -> Input:
    """Subscribe to ``topic`` with a one-tick delay (read last tick's message)."""
    return Input(topic, delayed=True)


def as_input(item: Input | Topic) -> Input:
    """An :class:`Input` for ``item`` (a bare :class:`Topic` is a same-tick subscription)."""
    if isinstance(item, Input):
        return item
    if isinstance(item, Topic):
        return Input(item)
    raise TypeError(f"an input must be a Topic or an Input, got {item!r}")


@runtime_checkable
class Node(Protocol):
    """What the wiring needs to know about a layer, a module or the robot source."""

    name: str
    period: int

    @property
    def inputs(self) -> tuple[Input | Topic, ...]: ...

    @property
    def outputs(self) -> tuple[Topic, ...]: ...


# --------------------------------------------------------------------------- wiring


@attrs.frozen
class Wiring:
    """The checked graph of a stack: who publishes what, who reads it, in which order.

    Attributes
    ----------
    graph
        ``networkx.MultiDiGraph`` with one node per layer/module/source and one edge
        per (publisher, subscriber, topic); edge attributes ``topic`` and ``delayed``.
    order
        Node names in dispatch order (topological over the same-tick edges).
    topics
        Topic name to :class:`Topic`.
    publishers
        Topic name to the name of the node that publishes it.
    """

    graph: Any
    order: tuple[str, ...]
    topics: Mapping[str, Topic]
    publishers: Mapping[str, str]

    def to_dot(self) -> str:
        """The graph in Graphviz DOT (delayed edges dashed)."""
        return to_dot(self.graph)


def build_wiring(nodes: Sequence[Node]) -> Wiring:
    """Check the publish/subscribe graph of ``nodes`` and compute the dispatch order.

    Raises
    ------
    WiringError
        Duplicate node names, a topic without publisher, a topic with two
        publishers, a bad period (a node reading a topic every tick of its own must
        run at a multiple of its publisher's period), or a same-tick cycle.
    WiringTypeError
        A subscriber's topic declares another message class than the publisher's.
    """
    graph = nx.MultiDiGraph()
    publishers: dict[str, str] = {}
    topics: dict[str, Topic] = {}
    index: dict[str, int] = {}
    for i, node in enumerate(nodes):
        name = getattr(node, "name", None)
        if not isinstance(name, str) or not name:
            raise WiringError(f"node #{i} ({type(node).__name__}) has no name")
        if name in index:
            raise WiringError(f"two nodes are named {name!r}; names must be unique in a stack")
        period = getattr(node, "period", None)
        if not isinstance(period, int) or isinstance(period, bool) or period < 1:
            raise WiringError(f"{name!r}: period must be a positive int (ticks), got {period!r}")
        index[name] = i
        graph.add_node(name, period=period, kind=type(node).__name__)
        for topic in node.outputs:
            if not isinstance(topic, Topic):
                raise WiringError(f"{name!r} declares an output that is not a Topic: {topic!r}")
            if topic.name in publishers:
                raise WiringError(
                    f"topic {topic.name!r} has two publishers: {publishers[topic.name]!r} and {name!r}"
                )
            publishers[topic.name] = name
            topics[topic.name] = topic
    for node in nodes:
        seen: set[str] = set()
        for item in node.inputs:
            sub = as_input(item)
            tname = sub.topic.name
            if tname in seen:
                raise WiringError(f"{node.name!r} subscribes to {tname!r} twice")
            seen.add(tname)
            if tname not in publishers:
                raise WiringError(
                    f"{node.name!r} reads topic {tname!r} but no node publishes it "
                    f"(published topics: {sorted(publishers)})"
                )
            declared = topics[tname].message_type
            if sub.topic.message_type is not declared:
                raise WiringTypeError(
                    f"{node.name!r} expects {sub.topic.message_type.__name__} on {tname!r} but "
                    f"{publishers[tname]!r} publishes {declared.__name__}"
                )
            producer = publishers[tname]
            if not sub.delayed:
                p_period, c_period = graph.nodes[producer]["period"], node.period
                if c_period % p_period:
                    raise WiringError(
                        f"{node.name!r} runs every {c_period} ticks but reads {tname!r} from "
                        f"{producer!r}, which runs every {p_period}: a layer's period must be a "
                        f"multiple of the period of the layer below it"
                    )
            graph.add_edge(producer, node.name, key=tname, topic=tname, delayed=sub.delayed)
    same_tick = nx.DiGraph()
    same_tick.add_nodes_from(graph.nodes)
    same_tick.add_edges_from((u, v) for u, v, d in graph.edges(data=True) if not d["delayed"])
    try:
        order = tuple(nx.lexicographical_topological_sort(same_tick, key=lambda n: index[n]))
    except nx.NetworkXUnfeasible:
        cycle = nx.find_cycle(same_tick)
        hops = []
        for u, v in cycle:
            names = [d["topic"] for _, w, d in graph.out_edges(u, data=True) if w == v and not d["delayed"]]
            hops.append(f"{u} -[{', '.join(names)}]-> {v}")
        raise WiringError(
            "the wiring has a cycle not broken by a one-tick delay: " + "; ".join(hops)
            + " (declare one of these inputs as delayed(topic))"
        ) from None
    return Wiring(graph=graph, order=order, topics=topics, publishers=publishers)


def _dot_id(text: str) -> str:
    return '"' + str(text).replace("\\", "\\\\").replace('"', '\\"') + '"'


def to_dot(graph: Any) -> str:
    """Render a wiring graph as Graphviz DOT text.

    Written by hand so that no pydot/pygraphviz dependency is needed; delayed
    (previous-tick) edges are dashed, node labels show the period.
    """
    lines = ["digraph hpsl {", "  rankdir=BT;", "  node [shape=box, fontname=Helvetica];"]
    for name, data in graph.nodes(data=True):
        label = f"{name}\\n{data.get('kind', '')} / period {data.get('period', '?')}"
        lines.append(f"  {_dot_id(name)} [label=\"{label}\"];")
    for u, v, data in graph.edges(data=True):
        style = ", style=dashed" if data.get("delayed") else ""
        tag = " (t-1)" if data.get("delayed") else ""
        lines.append(f"  {_dot_id(u)} -> {_dot_id(v)} [label={_dot_id(data['topic'] + tag)}{style}];")
    lines.append("}")
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------- the bus


@runtime_checkable
class MessageSink(Protocol):
    """Observes every message published on a bus (rerun, recorders, loggers).

    A sink may also have ``start(info)``, which :meth:`hpsl.stack.Stack.run` calls
    with the run's :class:`hpsl.layers.RunInfo` before the first tick.
    """

    def on_message(self, topic: Topic, message: Message) -> None: ...

    def close(self) -> None: ...


class Bus:
    """The message store of one stack.

    Holds the latest message of each topic (latched: a slow layer's last output
    stays readable until it publishes again) and the snapshot taken at the end of
    the previous tick for delayed reads. Sinks see each message as it is published.
    """

    def __init__(self, topics: Iterable[Topic]):
        self._topics: dict[str, Topic] = {}
        for t in topics:
            if t.name in self._topics and self._topics[t.name] != t:
                raise WiringError(f"topic {t.name!r} declared twice with different types")
            self._topics[t.name] = t
        self._latest: dict[str, Message] = {}
        self._previous: dict[str, Message] = {}
        self._sinks: list[MessageSink] = []
        self.disabled_sinks: list[tuple[MessageSink, BaseException]] = []

    @property
    def topics(self) -> Mapping[str, Topic]:
        """Topic name to :class:`Topic`."""
        return dict(self._topics)

    def add_sink(self, sink: MessageSink) -> None:
        """Let ``sink`` observe every later message."""
        if not callable(getattr(sink, "on_message", None)):
            raise TypeError(f"{sink!r} is not a sink (it has no on_message(topic, message))")
        self._sinks.append(sink)

    @property
    def sinks(self) -> tuple[MessageSink, ...]:
        """The sinks still enabled."""
        return tuple(self._sinks)

    def publish(self, topic: str | Topic, message: Message) -> None:
        """Store ``message`` as the latest on ``topic`` and show it to the sinks.

        Raises
        ------
        KeyError
            The topic is not part of this bus.
        TypeError
            ``message`` is not exactly the topic's message class.
        """
        name = topic.name if isinstance(topic, Topic) else topic
        try:
            declared = self._topics[name]
        except KeyError:
            raise KeyError(f"no topic {name!r} on this bus (topics: {sorted(self._topics)})") from None
        if type(message) is not declared.message_type:
            raise TypeError(
                f"topic {name!r} carries {declared.message_type.__name__}, got {type(message).__name__}"
            )
        self._latest[name] = message
        for sink in list(self._sinks):
            try:
                sink.on_message(declared, message)
            except Exception as exc:  # a broken viewer must not end a robot run
                self.disable_sink(sink, exc)

    def disable_sink(self, sink: MessageSink, exc: BaseException, *, close: bool = True) -> None:
        """Stop showing messages to ``sink`` because of ``exc``; warn and log it.

        With ``close`` (the default) the sink's ``close()`` is tried once, so that a
        sink that buffers (a file writer) keeps what it got before the failure; an
        error from that ``close()`` is logged, never raised. ``close=False`` is for a
        sink whose ``close()`` itself was what failed.
        """
        if sink not in self._sinks:
            return
        self._sinks.remove(sink)
        self.disabled_sinks.append((sink, exc))
        text = f"sink {type(sink).__name__} failed ({type(exc).__name__}: {exc}) and was disabled"
        log.warning(text)
        warnings.warn(text, RuntimeWarning, stacklevel=3)
        closer = getattr(sink, "close", None) if close else None
        if closer is not None:
            try:
                closer()
            except Exception as close_exc:  # best effort: the run goes on either way
                log.warning("closing the disabled sink %s failed too (%s: %s)",
                            type(sink).__name__, type(close_exc).__name__, close_exc)

    def read(self, topic: str, delayed: bool = False) -> Message | None:
        """The latest message on ``topic`` (``None`` before the first), or last tick's if ``delayed``."""
        if topic not in self._topics:
            raise KeyError(f"no topic {topic!r} on this bus")
        return (self._previous if delayed else self._latest).get(topic)

    def end_tick(self) -> None:
        """Freeze this tick's messages as what delayed readers see during the next tick."""
        self._previous = dict(self._latest)

    def clear(self) -> None:
        """Forget all messages and sinks (a new run)."""
        self._latest.clear()
        self._previous.clear()
        self._sinks.clear()
        self.disabled_sinks.clear()

    def close_sinks(self) -> None:
        """Close every enabled sink; a sink failing to close is reported and dropped."""
        for sink in list(self._sinks):
            close = getattr(sink, "close", None)
            if close is None:
                continue
            try:
                close()
            except Exception as exc:
                self.disable_sink(sink, exc, close=False)


class MessageRecorder:
    """An in-memory sink: keeps every message per topic, for tests and analysis."""

    def __init__(self) -> None:
        self.messages: dict[str, list[Message]] = {}

    def on_message(self, topic: Topic, message: Message) -> None:
        self.messages.setdefault(topic.name, []).append(message)

    def close(self) -> None:
        """Nothing to release."""

    def __getitem__(self, topic: str) -> list[Message]:
        return self.messages.get(topic, [])
