"""A contract test any layer or module implementation can run, and small test helpers.

:func:`check_contract` drives one layer or module on its own, without a stack, and
fails with :class:`ContractError` naming the broken rule:

1. the description is well formed (a name, a positive int period, parameters as
   a frozen attrs record, inputs and outputs declared as topics, no duplicates);
2. every ``step`` reads only declared inputs and returns a mapping from
   *declared* output topics to messages of the declared class, stamped with the
   tick and the node's name, whose numbers are finite, whose ``trust`` (if any)
   lies in [0, 1] and whose arrays keep their shape from tick to tick; each
   declared output is published at least once;
3. the same seed gives the same state: two fresh states with one seed, trained
   and stepped alike, have equal snapshots and publish equal messages;
4. reset works: after a run, ``reset(seed)`` brings the state back to what it
   was after training and start, and a second run publishes the same messages;
5. what was learned saves: ``state.learned()`` is JSON-able metadata and plain
   arrays, and a fresh state given them by ``restore`` equals the trained one
   (checked when ``demonstrations`` are given).

A new implementation's test is then a few lines::

    from hpsl.testing import check_contract
    def test_my_layer_contract():
        check_contract(MyLayer(), feed=lambda tick: {"observation/match": ...}, demonstrations=demos)
"""

from __future__ import annotations

import json
from typing import Any, Callable, Mapping, Sequence

import attrs
import numpy as np

from hpsl.bus import Input, Message, Topic, as_input, messages_equal
from hpsl.errors import HpslError
from hpsl.layers.base import RunInfo

__all__ = ["ContractError", "ContractReport", "ScriptedDemonstration", "check_contract", "fuzzy_library",
           "library_shape", "record_demonstration", "rotation_demonstrations", "rotation_events"]


class ContractError(HpslError, AssertionError):
    """A layer or module breaks the contract of :mod:`hpsl.layers.base`."""


@attrs.frozen
class ContractReport:
    """What :func:`check_contract` saw: steps taken and messages per output topic."""

    steps: int
    published: Mapping[str, int]


def _fail(node: Any, text: str) -> None:
    raise ContractError(f"{getattr(node, 'name', type(node).__name__)!r} ({type(node).__name__}): {text}")


def _check_description(node: Any) -> tuple[list[Input], dict[str, Topic]]:
    name = getattr(node, "name", None)
    if not isinstance(name, str) or not name:
        _fail(node, f"name must be a non-empty str, got {name!r}")
    period = getattr(node, "period", None)
    if not isinstance(period, int) or isinstance(period, bool) or period < 1:
        _fail(node, f"period must be a positive int, got {period!r}")
    params = getattr(node, "params", None)
    if not attrs.has(type(params)):
        _fail(node, f"params must be an attrs record, got {type(params).__name__}")
    fields = attrs.fields(type(params))
    if fields:
        try:
            setattr(params, fields[0].name, getattr(params, fields[0].name))
        except attrs.exceptions.FrozenInstanceError:
            pass
        else:
            _fail(node, f"params ({type(params).__name__}) must be frozen (@attrs.frozen)")
    inputs = []
    for item in node.inputs:
        try:
            inputs.append(as_input(item))
        except TypeError:
            _fail(node, f"inputs must be Topic or Input, got {item!r}")
    names = [i.topic.name for i in inputs]
    if len(set(names)) != len(names):
        _fail(node, f"an input topic is declared twice: {names}")
    outputs: dict[str, Topic] = {}
    for topic in node.outputs:
        if not isinstance(topic, Topic):
            _fail(node, f"outputs must be Topic, got {topic!r}")
        if topic.name in outputs:
            _fail(node, f"output {topic.name!r} is declared twice")
        outputs[topic.name] = topic
    if not outputs:
        _fail(node, "declares no output topic")
    return inputs, outputs


class _DeclaredInputs(Mapping):
    """The inputs given to ``step``: reading a topic the node did not declare is a contract breach.

    A stack only ever hands a node its declared inputs, so such a read would fail there
    as a bare ``KeyError`` at tick 0; here it names the node and the topic.
    """

    def __init__(self, node: Any, values: dict[str, Any]):
        self._node, self._values = node, values

    def __getitem__(self, name: str) -> Any:
        if name not in self._values:
            _fail(self._node, f"step() read undeclared input {name!r} (declared: {sorted(self._values)})")
        return self._values[name]

    def __contains__(self, name: object) -> bool:
        return name in self._values

    def __iter__(self):
        return iter(self._values)

    def __len__(self) -> int:
        return len(self._values)


def _check_payload(node: Any, topic: str, tick: int, message: Message, shapes: dict) -> None:
    """Numbers in a message are finite, a ``trust`` lies in [0, 1], an array keeps its shape."""
    for field in attrs.fields(type(message)):
        if field.name in ("tick", "source"):
            continue
        value = getattr(message, field.name)
        where = f"{topic!r} at tick {tick}: {field.name}"
        if isinstance(value, np.ndarray) and value.dtype.kind in "fiub":
            if not np.all(np.isfinite(value)):
                _fail(node, f"{where} holds a non-finite value: {value!r}")
            first = shapes.setdefault((topic, field.name), value.shape)
            if value.shape != first:
                _fail(node, f"{where} has shape {value.shape}, earlier {first}")
        elif isinstance(value, (float, np.floating)) and not np.isfinite(value):
            _fail(node, f"{where} is {value!r}, not finite")
        if field.name == "trust" and value is not None and not (0.0 <= float(value) <= 1.0):
            _fail(node, f"{where} = {value!r} lies outside [0, 1]")


def _run(node: Any, state: Any, feed: Callable[[int], Mapping[str, Any]], inputs: list[Input],
         outputs: dict[str, Topic], ticks: int) -> list[tuple[int, dict[str, Message]]]:
    log = []
    shapes: dict[tuple[str, str], tuple[int, ...]] = {}
    wanted = [i.topic.name for i in inputs]
    for tick in range(ticks):
        if tick % node.period:
            continue
        given = dict(feed(tick))
        extra = set(given) - set(wanted)
        if extra:
            raise ValueError(f"the feed gives topics the node does not read: {sorted(extra)}")
        out = node.step(state, tick, _DeclaredInputs(node, {name: given.get(name) for name in wanted}))
        if not isinstance(out, Mapping):
            _fail(node, f"step() returned {type(out).__name__}, expected a mapping topic name -> message")
        for topic, message in out.items():
            if topic not in outputs:
                _fail(node, f"published on undeclared topic {topic!r} at tick {tick} (declared: {sorted(outputs)})")
            if type(message) is not outputs[topic].message_type:
                _fail(node, f"published {type(message).__name__} on {topic!r}, declared "
                            f"{outputs[topic].message_type.__name__}")
            if message.tick != tick or message.source != node.name:
                _fail(node, f"message on {topic!r} carries tick={message.tick}, source={message.source!r}; "
                            f"expected tick={tick}, source={node.name!r}")
            _check_payload(node, topic, tick, message, shapes)
        log.append((tick, dict(out)))
    return log


def _same_log(a: list, b: list) -> str | None:
    if len(a) != len(b):
        return f"{len(a)} steps against {len(b)}"
    for (ta, oa), (tb, ob) in zip(a, b):
        if oa.keys() != ob.keys():
            return f"tick {ta}: topics {sorted(oa)} against {sorted(ob)}"
        for topic in oa:
            if not messages_equal(oa[topic], ob[topic]):
                return f"tick {ta}: {topic!r} differs: {oa[topic]!r} against {ob[topic]!r}"
    return None


def _check_learned(node: Any, demonstrations: Sequence[Any], seed: int, info: RunInfo, expected: dict) -> None:
    trained = node.new_state(seed)
    node.train(trained, demonstrations)
    meta, arrays = trained.learned()
    try:
        json.dumps(meta, allow_nan=False)
    except (TypeError, ValueError) as exc:
        _fail(node, f"learned() metadata is not JSON: {exc}")
    for key, value in arrays.items():
        if not isinstance(value, np.ndarray) or value.dtype == object:
            _fail(node, f"learned() array {key!r} is not a plain numpy array")
    fresh = node.new_state(seed)
    try:
        fresh.restore(json.loads(json.dumps(meta)), {k: v.copy() for k, v in arrays.items()})
    except (KeyError, TypeError, ValueError) as exc:
        _fail(node, f"a state restored from learned() is refused: {type(exc).__name__}: {exc}")
    node.start(fresh, info)
    if not messages_equal(fresh.snapshot(), expected):
        _fail(node, "a state restored from learned() differs from the trained one")


def check_contract(node: Any, feed: Callable[[int], Mapping[str, Any]], *,
                   demonstrations: Sequence[Any] | None = None, info: RunInfo | None = None,
                   ticks: int = 20, seed: int = 0) -> ContractReport:
    """Check that ``node`` honours the layer/module contract (see the module docstring).

    Parameters
    ----------
    node
        The layer or module, wired (its inputs and outputs resolvable).
    feed
        ``feed(tick)`` returns the input messages at ``tick`` by topic name (a
        missing topic reads ``None``). It must be deterministic.
    demonstrations
        Passed to ``train`` when given.
    info
        The :class:`RunInfo` given to ``start`` (layout, dt, laser angles).
    ticks
        Ticks to run; the node steps at the multiples of its period.
    seed
        The seed of the states compared.

    Raises
    ------
    ContractError
        With the node's name and the broken rule.
    """
    inputs, outputs = _check_description(node)
    info = info or RunInfo()

    def prepared() -> tuple[Any, dict]:
        state = node.new_state(seed)
        for method in ("reset", "snapshot"):
            if not callable(getattr(state, method, None)):
                _fail(node, f"its state ({type(state).__name__}) has no {method}()")
        if demonstrations is not None:
            node.train(state, demonstrations)
        node.start(state, info)
        return state, state.snapshot()

    state_a, start_a = prepared()
    state_b, start_b = prepared()
    if not messages_equal(start_a, start_b):
        _fail(node, "two states made with the same seed differ after train/start")
    log_a = _run(node, state_a, feed, inputs, outputs, ticks)
    log_b = _run(node, state_b, feed, inputs, outputs, ticks)
    if (why := _same_log(log_a, log_b)) is not None:
        _fail(node, f"the same seed gave different messages: {why}")
    if not messages_equal(state_a.snapshot(), state_b.snapshot()):
        _fail(node, "the same seed and inputs left different states")
    published = {name: sum(name in out for _, out in log_a) for name in outputs}
    silent = [name for name, n in published.items() if n == 0]
    if silent:
        _fail(node, f"never published its declared output(s) {silent} in {ticks} ticks")
    state_a.reset(seed)
    node.start(state_a, info)
    if not messages_equal(state_a.snapshot(), start_a):
        _fail(node, "reset(seed) did not bring the state back to where it was after train/start")
    if (why := _same_log(_run(node, state_a, feed, inputs, outputs, ticks), log_a)) is not None:
        _fail(node, f"after reset the node published other messages: {why}")
    if demonstrations is not None:
        _check_learned(node, demonstrations, seed, info, start_a)
    return ContractReport(steps=len(log_a), published=published)


# ---------------------------------------------------------------------------- demonstrations


@attrs.frozen(eq=False)
class ScriptedDemonstration:
    """A demonstration recorded from a scripted controller (duck-types :class:`hpsl.demos.Demonstration`)."""

    label: str
    events: np.ndarray
    layout: Any = None
    rate: float = 1.0
    step_labels: tuple[str, ...] | None = None


def record_demonstration(env: Any, policy: Callable[[np.ndarray, int], np.ndarray], ticks: int, label: str,
                         *, seed: int | None = None, start: Any = None) -> ScriptedDemonstration:
    """Drive ``env`` with ``policy(event, tick) -> command`` for ``ticks`` events and record them.

    The robot is the teacher's puppet here: the recorded events are what the
    layers learn from, exactly as with a human teacher.
    """
    if ticks < 2:
        raise ValueError(f"a demonstration needs at least 2 events, got ticks={ticks}")
    event = env.reset(seed=seed, start=start)
    events = [np.asarray(event, dtype=float)]
    for t in range(ticks - 1):
        events.append(np.asarray(env.step(policy(events[-1], t)), dtype=float))
    dt = getattr(env, "dt", None)
    return ScriptedDemonstration(label=label, events=np.array(events), layout=getattr(env, "layout", None),
                                 rate=1.0 / dt if dt else 1.0, step_labels=None)


def rotation_events(direction: int, steps: int, *, n_points: int = 8, radius: float = 1.0,
                    phase: int = 0) -> np.ndarray:
    """Events (steps, 2) walking round ``n_points`` points on a circle, one point a step.

    ``direction`` +1 walks counter-clockwise, -1 clockwise. Both directions visit
    the same points, so only the order tells them apart: a context must be
    recognised from the dynamics, not from where the events lie.
    """
    if direction not in (1, -1):
        raise ValueError(f"direction must be +1 or -1, got {direction!r}")
    k = (phase + direction * np.arange(steps)) % n_points
    angle = 2 * np.pi * k / n_points
    return np.column_stack([radius * np.cos(angle), radius * np.sin(angle)])


def rotation_demonstrations(steps: int = 40, n_points: int = 8) -> list[ScriptedDemonstration]:
    """Two labelled demonstrations, ``"ccw"`` then ``"cw"`` (see :func:`rotation_events`).

    With ``eps`` below the spacing of the points (``2 sin(pi / n_points)``) each
    context's library predicts its own direction exactly.
    """
    return [ScriptedDemonstration("ccw", rotation_events(1, steps, n_points=n_points)),
            ScriptedDemonstration("cw", rotation_events(-1, steps, n_points=n_points))]


def fuzzy_library(eps: Any, hypotheses: Sequence[tuple[int | None, Any, Any]], *, context: str = "default",
                  **params: Any) -> Any:
    """A :class:`hpsl.psl.FuzzyPSL` built by hand from ``(parent, condition, head)`` triples
    (``parent`` the index of an earlier triple or ``None`` for a root; ``condition`` the
    hypothesis' own, oldest, condition), each with confidence 1 in ``context``: a library
    whose every hypothesis is known, for tests of the matching and prediction rules.
    ``params`` go to the constructor."""
    from hpsl.psl import FuzzyPSL

    psl = FuzzyPSL(eps, **params)
    psl.add_context(context)
    for parent, cond, head in hypotheses:
        i = psl._add_hypothesis(parent, np.asarray(cond, float), np.asarray(head, float))
        psl._num[i, 0] = psl._den[i, 0] = 1.0
    return psl


def library_shape(psl: Any) -> list[tuple[tuple, tuple, int | None]]:
    """Each hypothesis of a fuzzy library as ``(condition sequence, flattened; head; parent)``,
    in creation order: its structure, to compare in tests."""
    return [(tuple(h.body.ravel().tolist()), tuple(h.head.tolist()), h.parent) for h in psl.hypotheses]
