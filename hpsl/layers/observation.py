"""Layer 1: a PSL library over sensory-motor events (SPEC section 5).

Per tick the layer reads the observed event ``e_t`` and the responsibility prior
``λ_{t-1}`` published by the context layer above (a delayed input: it is what
that layer concluded at the end of the previous tick). It publishes

* ``<name>/match`` (:class:`ContextMatch`, bottom-up): for every context ``C`` the
  membership ``Ê^C_{t-1}(e_t)`` of the observed event in the prediction that
  context alone made one tick earlier;
* ``<name>/prediction`` (:class:`EventPrediction`): ``ê_{t+1}`` under ``λ_{t-1}``,
  its trust, the error of the previous prediction and the library size.

The learner is fuzzy PSL by default (one shared library, one context per
demonstrated behavior, the per-context predictions from one matching pass) or
discrete PSL (``learner="discrete"``: events are quantised to integer cells of
width ``eps`` per dimension and one library is kept per context; a context
matches 1 when it predicted the observed cell, else 0).
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any, Sequence

import attrs
import numpy as np

from hpsl.bus import Input, Topic, delayed
from hpsl.layers.base import (Inputs, LayerBase, LayerState, Outputs, labels_in_order, learner_from_bytes,
                              learner_to_bytes)
from hpsl.layers.messages import ContextMatch, EventPrediction, Responsibility, RobotEvent
from hpsl.psl.fuzzy import CONJUNCTIONS, SELECTIONS, STRATEGIES

__all__ = ["ObservationLayer", "ObservationParams", "ObservationState"]

_LEARNERS = ("fuzzy", "discrete")
TIMINGS = ("fixed", "change")
START_MARKER = -10.0
"""The start marker event is this many cone widths below 0 in every dimension."""


@attrs.frozen
class _Marked:
    """A demonstration with the start marker prepended (what the learner sees)."""

    label: str
    events: np.ndarray
    layout: Any


def _share_in(name: str, low: float, high: float, *, low_open: bool = False, high_open: bool = False):
    """A validator for a number in an interval (checked when the record is made, not at train time)."""
    text = f"{'(' if low_open else '['}{low:g}, {high:g}{')' if high_open else ']'}"

    def check(_inst: Any, _attr: Any, value: Any) -> None:
        ok = isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)
        if ok:
            v = float(value)
            ok = (v > low if low_open else v >= low) and (v < high if high_open else v <= high)
        if not ok:
            raise ValueError(f"{name} must be a number in {text}, got {value!r}")
    return check


def _one_of(name: str, allowed: tuple[str, ...]):
    def check(_inst: Any, _attr: Any, value: Any) -> None:
        if value not in allowed:
            raise ValueError(f"unknown {name} {value!r}; choose one of {allowed}")
    return check


def _eps_converter(value: Any) -> float | tuple[float, ...] | None:
    if value is None:
        return None
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        return float(arr)
    return tuple(float(v) for v in arr.ravel())


@attrs.frozen
class ObservationParams:
    """Parameters of the observation layer.

    Attributes
    ----------
    learner
        ``"fuzzy"`` (FuzzyPSL, default) or ``"discrete"`` (one DiscretePSL per context).
    eps
        Cone widths per dimension (scalar or (D,)); ``None`` takes ``layout.eps`` from
        the first demonstration that carries a layout. For the discrete learner the
        widths are the quantisation cells.
    alpha_hat, conjunction, match_floor, head_floor, saturation, selection, strategy
        Passed to :class:`hpsl.psl.FuzzyPSL` (see SPEC section 3 and docs/fuzzy.md).
    history
        Events kept for matching; ``None`` keeps as many as the longest hypothesis needs.
    timing
        Which events of a demonstration are learned (SPEC section 6, event timing):
        ``"fixed"`` (default) every event as recorded; ``"change"`` only the events where
        the action changes or the observation leaves the last kept event's cone, plus
        the demonstration's final stop (:func:`hpsl.demos.events_on_change` with
        ``keep_last=True``). The stack still runs at the recorded rate either way; the
        demonstrations need a ``layout`` for ``"change"``. The same rule keeps the run's
        history: a tick whose event is no change replaces the newest history entry
        instead of pushing the older ones back, so that hypotheses learned over
        on-change sequences meet on-change sequences when the stack runs
        (``change_history=False``: the run's history takes every tick, as before).
    start_marker
        Put a marker event (``START_MARKER · eps`` in every dimension, far from any real
        event) before every demonstration and at the start of every run, so that
        hypotheses can tell "the run starts here" from "a behavior ended here": a
        behavior that starts where another (or it itself) ends standing still would
        otherwise see the same stopped event before its first move as before its
        final stop (Serve starts in the kitchen, where ToKitchen and Serve stop).
        On in the controller preset.
    condense, condense_tolerance
        ``None`` (default): keep the library as learned. A number in (0, 1]: after
        training, replace the fuzzy library by :meth:`hpsl.psl.FuzzyPSL.condensed` with
        ``fit=condense``, the action dimensions (the layout's first ``n_action``) as
        ``strict`` and ``tolerance=condense_tolerance`` cone widths: the hypotheses that
        the others do not already predict; every hypothesis whose head stands still
        (all actions 0: where a behavior ends) is kept (docs/fuzzy.md, "Condensed
        libraries"). Fuzzy learner with ``strategy="contexts"`` only.
    """

    learner: str = attrs.field(default="fuzzy", validator=attrs.validators.in_(_LEARNERS))
    eps: float | tuple[float, ...] | None = attrs.field(default=None, converter=_eps_converter)
    alpha_hat: float = attrs.field(default=0.95, validator=_share_in("alpha_hat", 0.0, 1.0, low_open=True))
    conjunction: str = attrs.field(default="min", validator=_one_of("conjunction", CONJUNCTIONS))
    match_floor: float = attrs.field(default=0.0, validator=_share_in("match_floor", 0.0, 1.0, high_open=True))
    saturation: float = attrs.field(default=1.0, validator=_share_in("saturation", 0.0, 1.0, low_open=True))
    head_floor: float | None = attrs.field(default=None, validator=attrs.validators.optional(
        _share_in("head_floor", 0.0, 1.0, high_open=True)))
    selection: str = attrs.field(default="longest", validator=_one_of("selection", SELECTIONS))
    strategy: str = attrs.field(default="paper7", validator=_one_of("strategy", STRATEGIES))
    history: int | None = attrs.field(default=None)
    timing: str = attrs.field(default="fixed", validator=_one_of("timing", TIMINGS))
    start_marker: bool = attrs.field(default=False, validator=attrs.validators.instance_of(bool))
    change_history: bool = attrs.field(default=True, validator=attrs.validators.instance_of(bool))
    condense: float | None = attrs.field(default=None, validator=attrs.validators.optional(
        _share_in("condense", 0.0, 1.0, low_open=True)))
    condense_tolerance: float = attrs.field(default=2.0, validator=_share_in("condense_tolerance", 0.0, math.inf))

    def __attrs_post_init__(self) -> None:
        if self.condense is not None and (self.learner != "fuzzy" or self.strategy != "contexts"):
            raise ValueError(f"condense={self.condense!r} needs learner='fuzzy' and strategy='contexts' "
                             f"(got learner={self.learner!r}, strategy={self.strategy!r})")

    @eps.validator
    def _check_eps(self, _a: Any, value: Any) -> None:
        vals = np.atleast_1d(np.asarray(value if value is not None else 1.0, dtype=float))
        if not np.all(np.isfinite(vals)) or np.any(vals <= 0):
            raise ValueError(f"eps must be finite and > 0, got {value!r}")

    @classmethod
    def controller(cls, eps: Any = None, alpha_hat: float = 0.9, **overrides: Any) -> "ObservationParams":
        """The controller preset of SPEC section 3 (mean conjunction, match floor 0.65,
        saturation at ``alpha_hat``) with per-context match sets (``strategy="contexts"``,
        so that the responsibilities decide which hypotheses drive): the settings that
        reproduce behaviors best. ``strategy="paper7"`` gives Paper VII's literal rule."""
        values = dict(eps=eps, alpha_hat=alpha_hat, conjunction="mean", match_floor=0.65, saturation=alpha_hat,
                      strategy="contexts", start_marker=True)
        values.update(overrides)
        return cls(**values)

    @history.validator
    def _check_history(self, _a: Any, value: Any) -> None:
        if value is not None and (not isinstance(value, int) or value < 1):
            raise ValueError(f"history must be None or a positive int, got {value!r}")


def _events_of(demo: Any, i: int) -> np.ndarray:
    events = np.asarray(getattr(demo, "events", None), dtype=float)
    if events.ndim != 2 or len(events) == 0:
        raise ValueError(f"demonstration #{i} ({getattr(demo, 'label', '?')!r}) needs .events as a non-empty (T, D) array")
    return events


def _on_change(demo: Any, i: int) -> Any:
    """The demonstration's events where something changes (``timing="change"``)."""
    from hpsl.demos import events_on_change

    if getattr(demo, "layout", None) is None:
        raise ValueError(f"demonstration #{i} ({getattr(demo, 'label', '?')!r}) has no layout; "
                         "timing='change' needs one to tell actions from observations")
    return events_on_change(demo, keep_last=True)


def _resolve_eps(params: ObservationParams, demonstrations: Sequence[Any]) -> np.ndarray | float:
    if params.eps is not None:
        return np.asarray(params.eps, dtype=float) if isinstance(params.eps, tuple) else params.eps
    for demo in demonstrations:
        layout = getattr(demo, "layout", None)
        if layout is not None and getattr(layout, "eps", None) is not None:
            return np.asarray(layout.eps, dtype=float)
    raise ValueError(
        "ObservationParams.eps is None and no demonstration carries a layout with eps; "
        "give eps explicitly"
    )


class _FuzzyBackend:
    """One shared FuzzyPSL library; per-context predictions from one matching pass."""

    def __init__(self, params: ObservationParams):
        self.params = params
        self.psl = None
        self.eps: np.ndarray | None = None

    def train(self, demonstrations: Sequence[Any]) -> None:
        from hpsl.psl import FuzzyPSL

        p = self.params
        eps = _resolve_eps(p, demonstrations)
        if self.psl is None:
            self.psl = FuzzyPSL(eps, alpha_hat=p.alpha_hat,
                                conjunction=p.conjunction, match_floor=p.match_floor, head_floor=p.head_floor,
                                saturation=p.saturation, selection=p.selection, strategy=p.strategy)
        for i, demo in enumerate(demonstrations):
            self.psl.learn(_events_of(demo, i), context=demo.label)
        if p.condense is not None:
            layouts = [d.layout for d in demonstrations if getattr(d, "layout", None) is not None]
            actions = list(range(int(layouts[0].n_action))) if layouts else []
            # the stops (every action 0) stay: few, and what ends a behavior at its goal
            stops = np.all(self.psl._head.view()[:, actions] == 0.0, axis=1) if actions else None
            self.psl = self.psl.condensed(p.condense, strict=actions, tolerance=p.condense_tolerance, keep=stops)
        # The cone widths per dimension, for the prediction error (dim is fixed by the first learn).
        self.eps = np.broadcast_to(np.asarray(eps, dtype=float), (self.psl.dim,)).copy()

    @property
    def contexts(self) -> tuple[str, ...]:
        return tuple(self.psl.contexts) if self.psl is not None else ()

    def needed_history(self) -> int:
        return max(1, int(self.psl.max_length)) if self.psl is not None else 1

    def __len__(self) -> int:
        return 0 if self.psl is None else len(self.psl)

    def predict(self, history: np.ndarray, lam: dict[str, float] | None):
        """Return (event, trust, hypothesis, {context: membership function})."""
        combined, per_context = self.psl.predict_with_contexts(history, responsibilities=lam)
        members = {c: (p.membership if p.event is not None else None) for c, p in per_context.items()}
        return combined.event, float(combined.trust), combined.hypothesis, members

    def learned(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        if self.psl is None:
            return {}, {}
        return {}, {"library": learner_to_bytes(self.psl), "eps": self.eps}

    def restore(self, meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
        from hpsl.psl import FuzzyPSL

        if "library" in arrays:
            psl = learner_from_bytes(FuzzyPSL, arrays["library"])
            eps = np.asarray(arrays["eps"], dtype=float)
            if psl.dim is None or eps.shape != (psl.dim,) or not np.all(np.isfinite(eps)) or np.any(eps <= 0):
                raise ValueError(f"eps must be {psl.dim} finite positive widths (the library's dimension), "
                                 f"got shape {eps.shape}")
            self.psl, self.eps = psl, eps
        elif "eps" in arrays:
            raise ValueError("the saved observation layer has eps but no library")

    def snapshot(self) -> dict[str, Any]:
        if self.psl is None:
            return {"hypotheses": ()}
        hyps = tuple(
            (np.asarray(h.body).copy(), np.asarray(h.head).copy(), h.parent,
             tuple(float(h.confidence(c)) for c in self.psl.contexts))
            for h in self.psl.hypotheses
        )
        return {"hypotheses": hyps, "contexts": self.contexts}


class _DiscreteBackend:
    """One DiscretePSL per context over events quantised to cells of width ``eps``."""

    def __init__(self, params: ObservationParams):
        self.params = params
        self.cell: np.ndarray | None = None
        self.libraries: dict[str, Any] = {}

    def _symbol(self, event: np.ndarray) -> tuple[int, ...]:
        return tuple(int(v) for v in np.rint(np.asarray(event, dtype=float) / self.cell))

    def train(self, demonstrations: Sequence[Any]) -> None:
        from hpsl.psl import DiscretePSL

        if self.cell is None:
            dim = _events_of(demonstrations[0], 0).shape[1] if demonstrations else 1
            self.cell = np.broadcast_to(np.asarray(_resolve_eps(self.params, demonstrations), dtype=float), (dim,)).copy()
        for i, demo in enumerate(demonstrations):
            events = _events_of(demo, i)
            if events.shape[1] != len(self.cell):
                raise ValueError(f"demonstration #{i} has dimension {events.shape[1]}, expected {len(self.cell)}")
            lib = self.libraries.setdefault(demo.label, DiscretePSL())
            lib.learn([self._symbol(e) for e in events])

    @property
    def contexts(self) -> tuple[str, ...]:
        return tuple(self.libraries)

    @property
    def eps(self) -> np.ndarray | None:
        return self.cell

    def needed_history(self) -> int:
        longest = [len(h.body) for lib in self.libraries.values() for h in lib.hypotheses]
        return max(longest, default=1)

    def __len__(self) -> int:
        return sum(len(lib) for lib in self.libraries.values())

    def predict(self, history: np.ndarray, lam: dict[str, float] | None):
        symbols = [self._symbol(e) for e in history]
        weights: dict[tuple[int, ...], float] = {}
        members = {}
        for c, lib in self.libraries.items():
            guess = lib.predict(symbols)
            members[c] = None if guess is None else (lambda e, g=tuple(guess): 1.0 if self._symbol(e) == g else 0.0)
            if guess is not None:
                w = 1.0 if lam is None else float(lam.get(c, 0.0))
                weights[tuple(guess)] = weights.get(tuple(guess), 0.0) + w
        total = len(self.libraries) if lam is None else sum(float(lam.get(c, 0.0)) for c in self.libraries)
        if not weights or total <= 0:
            return None, 0.0, None, members
        best = max(weights, key=weights.get)  # dict order breaks ties: first context wins
        return np.asarray(best, dtype=float) * self.cell, weights[best] / total, None, members

    def learned(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        if self.cell is None:
            return {}, {}
        arrays = {f"library{i}": learner_to_bytes(lib) for i, lib in enumerate(self.libraries.values())}
        return {"contexts": list(self.libraries)}, {"cell": self.cell, **arrays}

    def restore(self, meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
        from hpsl.psl import DiscretePSL

        if "cell" in arrays:
            cell = np.asarray(arrays["cell"], dtype=float)
            if cell.ndim != 1 or not len(cell) or not np.all(np.isfinite(cell)) or np.any(cell <= 0):
                raise ValueError(f"cell must be a 1-D array of finite positive widths, got {cell!r}")
            contexts = meta["contexts"]
            if not isinstance(contexts, list) or len(set(contexts)) != len(contexts) \
                    or not all(isinstance(c, str) for c in contexts):
                raise ValueError(f"contexts must be a list of distinct names, got {contexts!r}")
            if sorted(k for k in arrays if k.startswith("library")) != sorted(f"library{i}" for i in range(len(contexts))):
                raise ValueError(f"one library per context {contexts} is needed, the file has "
                                 f"{sorted(k for k in arrays if k.startswith('library'))}")
            self.libraries = {c: learner_from_bytes(DiscretePSL, arrays[f"library{i}"])
                              for i, c in enumerate(contexts)}
            self.cell = cell

    def snapshot(self) -> dict[str, Any]:
        return {"hypotheses": {c: tuple((tuple(h.body), h.head, h.hits, h.matches) for h in lib.hypotheses)
                               for c, lib in self.libraries.items()}}


class ObservationState(LayerState):
    """The learner (learned) and the event history and last predictions (running)."""

    def __init__(self, params: ObservationParams, seed: int | None = None):
        super().__init__(seed)
        self.learner = params.learner
        self.backend = _FuzzyBackend(params) if params.learner == "fuzzy" else _DiscreteBackend(params)
        self.history_limit = params.history
        self.start_marker = params.start_marker
        # timing="change": (number of action dimensions, cone half-widths) of the change rule
        self.change_rule: tuple[int, np.ndarray] | None = None
        self._clear_running()

    def learned(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        meta, arrays = self.backend.learned()
        if self.change_rule is not None:
            meta = {**meta, "change_n_action": self.change_rule[0]}
            arrays = {**arrays, "change_eps": self.change_rule[1]}
        return {"learner": self.learner, **meta}, arrays

    def restore(self, meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
        if meta.get("learner") != self.learner:
            raise ValueError(f"the saved observation layer used the {meta.get('learner')!r} learner, "
                             f"this one is {self.learner!r}")
        self.backend.restore(meta, arrays)
        if not self.backend.contexts:
            raise ValueError("the saved observation layer holds no library (nothing learned)")
        if "change_eps" in arrays:
            n_action, change_eps = meta["change_n_action"], np.asarray(arrays["change_eps"], dtype=float)
            if isinstance(n_action, bool) or not isinstance(n_action, int) or n_action < 0 \
                    or change_eps.ndim != 1 or not np.all(np.isfinite(change_eps)):
                raise ValueError(f"the change rule needs a whole n_action >= 0 and finite widths, got "
                                 f"{n_action!r} and {change_eps!r}")
            self.change_rule = (n_action, change_eps)
        super().restore(meta, arrays)

    def push(self, event: np.ndarray) -> None:
        """Add the tick's event to the history (under the change rule: only a change is a new entry)."""
        from hpsl.demos import is_change

        rule, kept = self.change_rule, self.kept
        if rule is not None and kept is not None and self.history and not is_change(event, kept, *rule):
            self.history[-1] = event  # no change: the newest entry is the present event
            return
        self.history.append(event)
        self.kept = event

    def begin(self) -> None:
        """Start the history again with the start marker (a behavior begins here)."""
        self.history.clear()
        self.kept = None
        if self.start_marker and self.trained and self.backend.eps is not None:
            self.history.append(START_MARKER * self.backend.eps)

    def _clear_running(self) -> None:
        self.history: deque[np.ndarray] = deque(maxlen=max(2, self._history_len()) if self.start_marker
                                                else self._history_len())
        self.kept: np.ndarray | None = None  # the last event that was a change
        self.begin()
        self.last_members: dict[str, Any] = {}
        self.last_event: np.ndarray | None = None

    def _history_len(self) -> int:
        if self.history_limit is not None:
            return self.history_limit
        return self.backend.needed_history() if self.trained else 1

    def _snapshot(self) -> dict[str, Any]:
        return {
            "learner": self.backend.snapshot(),
            "history": tuple(e.copy() for e in self.history),
            "last_event": None if self.last_event is None else self.last_event.copy(),
            "kept": None if self.kept is None else self.kept.copy(),
            "last_contexts": tuple(sorted(self.last_members)),
        }


class ObservationLayer(LayerBase):
    """PSL over sensory-motor events: predicts ``ê_{t+1}``, reports per-context matches.

    Parameters
    ----------
    params
        :class:`ObservationParams` (defaults: fuzzy PSL, eps from the demonstrations' layout).
    name
        Node name; the output topics are ``<name>/prediction`` and ``<name>/match``.
    event_topic
        Where the observed events come from (the stack's source publishes ``robot/event``).
    prior_topic
        The :class:`Responsibility` topic of the context layer above, read one tick
        late; ``None`` for a stack without context layer (all contexts weigh equally).
    """

    default_name = "observation"
    params_type = ObservationParams
    spec_fields = ("event_topic",)

    def __init__(self, params: ObservationParams | None = None, *, name: str | None = None,
                 period: int = 1, event_topic: str = "robot/event", prior_topic: str | None = None):
        super().__init__(params, name=name, period=period)
        self.event_topic = event_topic
        self.prior_topic = prior_topic

    # -- hierarchy wiring (used by hpsl.stack.Stack)
    @property
    def up_topic(self) -> Topic:
        return Topic(f"{self.name}/match", ContextMatch)

    @property
    def down_topic(self) -> Topic | None:
        return None

    def connect(self, below: Topic | None, above: Topic | None) -> "ObservationLayer":
        """A copy reading events from ``below`` and its prior from ``above`` (or none)."""
        clone = self.renamed(self.name)
        if below is not None:
            clone.event_topic = below.name
        clone.prior_topic = above.name if above is not None else None
        return clone

    @property
    def prediction_topic(self) -> Topic:
        return Topic(f"{self.name}/prediction", EventPrediction)

    @property
    def inputs(self) -> tuple[Input, ...]:
        ins = [Input(Topic(self.event_topic, RobotEvent))]
        if self.prior_topic is not None:
            ins.append(delayed(Topic(self.prior_topic, Responsibility)))
        return tuple(ins)

    @property
    def outputs(self) -> tuple[Topic, ...]:
        return (self.prediction_topic, self.up_topic)

    def new_state(self, seed: int | None = None) -> ObservationState:
        return ObservationState(self.params, seed)

    def train(self, state: ObservationState, demonstrations: Sequence[Any]) -> None:
        """Learn each demonstration's ``.events`` under the context ``.label``."""
        demonstrations = list(demonstrations)
        labels_in_order(demonstrations)
        if not demonstrations:
            raise ValueError(f"{self.name!r}: train needs at least one demonstration")
        if self.params.timing == "change":
            demonstrations = [_on_change(d, i) for i, d in enumerate(demonstrations)]
            layout = demonstrations[0].layout
            if self.params.change_history:
                state.change_rule = (int(layout.n_action), np.asarray(layout.eps, dtype=float))
        if self.params.start_marker:
            eps = np.asarray(_resolve_eps(self.params, demonstrations), dtype=float)
            demonstrations = [_Marked(d.label, np.vstack([START_MARKER * np.broadcast_to(eps, e.shape[1:]), e]),
                                      getattr(d, "layout", None))
                              for i, d in enumerate(demonstrations) for e in (_events_of(d, i),)]
        state.backend.train(demonstrations)
        state.trained = True
        state.reset()

    def step(self, state: ObservationState, tick: int, inputs: Inputs) -> Outputs:
        msg = inputs[self.event_topic]
        if msg is None:
            raise ValueError(f"{self.name!r}: no event on {self.event_topic!r} at tick {tick}")
        event = np.asarray(msg.event, dtype=float)
        if not state.trained:
            raise ValueError(f"{self.name!r} has not been trained; call Stack.train(demonstrations) first")
        prior = inputs.get(self.prior_topic) if self.prior_topic is not None else None
        contexts = state.backend.contexts
        lam = None
        if prior is not None:
            lam = {c: w for c, w in prior.as_dict().items() if c in contexts}
            if sum(lam.values()) <= 0:
                lam = None
        # Bottom-up evidence: how well each context alone had predicted e_t (SPEC section 4).
        match = np.array([
            float(f(event)) if (f := state.last_members.get(c)) is not None else 0.0 for c in contexts
        ])
        error = None
        if state.last_event is not None:
            error = float(np.max(np.abs(event - state.last_event) / state.backend.eps))
        if prior is not None and prior.begins and state.start_marker:
            state.begin()  # a new behavior begins: its demonstrations began with the marker
        state.push(event)
        predicted, trust, hypothesis, members = state.backend.predict(np.asarray(state.history), lam)
        state.last_members = members
        state.last_event = None if predicted is None else np.asarray(predicted, dtype=float)
        return {
            self.prediction_topic.name: EventPrediction(
                tick=tick, source=self.name, event=predicted, trust=trust, observed=event,
                error=error, hypothesis=hypothesis, library_size=len(state.backend), prior=prior),
            self.up_topic.name: ContextMatch(tick=tick, source=self.name, contexts=contexts, match=match),
        }
