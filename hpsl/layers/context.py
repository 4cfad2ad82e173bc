"""Layer 2: the Bayesian context layer (SPEC section 4, Paper VII eq. 11).

Reads the bottom-up per-context matches ``Ê^C_t(e_t)`` of the observation layer
and turns them into the responsibility ``λ_t`` with
:func:`hpsl.psl.bayes_responsibility`. ``λ_t`` is published on
``<name>/responsibility``; the observation layer reads it one tick late as the
prior of its next prediction (top-down), and a layer above reads it as evidence
(bottom-up).

When a layer above predicts the next context (a responsibility predictor such as
:class:`hpsl.layers.PSLContextLayer`, whose message carries ``predicted_next``),
that context keeps at least the share ``top_down`` of the prior of the Bayesian
update. Between context layers only the prediction goes down, not the upper
layer's copy of the present: the layer above samples the one below at a coarser
period, and mixing its older ``λ`` back in would only slow every switch down.

:class:`ContextLayerBase` holds what every context layer shares (the wiring to the
layers below and above, the context names learned from the demonstrations, the
running ``λ``); :mod:`hpsl.layers.psl_context` builds the PSL context layer on it.
"""

from __future__ import annotations

from typing import Any, Sequence

import attrs
import numpy as np

from hpsl.bus import Input, Topic, WiringError, WiringTypeError, delayed
from hpsl.layers.base import Inputs, LayerBase, LayerState, Outputs, labels_in_order
from hpsl.layers.messages import ContextMatch, Responsibility, dominant_context

__all__ = ["BayesianContextLayer", "ClampedContextLayer", "ClampedParams", "ContextLayerBase", "ContextParams",
           "ContextState"]


def _unit(name: str):
    def check(_inst: Any, _attr: Any, value: float) -> None:
        if not (0.0 <= value <= 1.0):
            raise ValueError(f"{name} must lie in [0, 1], got {value!r}")
    return check


def _positive(_inst: Any, attr: Any, value: float) -> None:
    if not (np.isfinite(value) and value > 0):
        raise ValueError(f"{attr.name} must be finite and > 0, got {value!r}")


@attrs.frozen
class ContextParams:
    """Parameters of the Bayesian context layer.

    Attributes
    ----------
    sigma2
        ``σ²`` of the likelihood ``exp(-(1 - Ê^C(e))² / (2σ²))`` (5 in Paper VII).
    floor
        Smallest share any context keeps, so that it can recover.
    top_down
        Smallest share of the prior kept by the context the layer above predicts next.
    expectation
        How strongly an expectation of the layer above (:attr:`Responsibility.expected`,
        e.g. an :class:`hpsl.layers.OrderLayer`'s present and next context) shapes the
        prior: each context's prior is multiplied by ``1 - expectation + expectation * ρ_c``,
        ``ρ`` the expectation scaled to a largest weight of 1. 0: ignored.
    stay
        ``None`` (Paper VII): the floor keeps every context able to recover. A
        probability in (0, 1): a switching prior instead of the floor (an HMM forward
        step, :func:`hpsl.psl.switching_responsibilities`): before each update a context
        keeps its share with probability ``stay`` and hands ``1 - stay`` to the others,
        so a losing context sits at a level set by the evidence against it.
    """

    sigma2: float = attrs.field(default=5.0, validator=_positive)
    floor: float = attrs.field(default=1e-3, validator=_unit("floor"))
    top_down: float = attrs.field(default=0.1, validator=_unit("top_down"))
    stay: float | None = attrs.field(default=None)
    expectation: float = attrs.field(default=0.99, validator=_unit("expectation"))

    @stay.validator
    def _check_stay(self, _a: Any, value: Any) -> None:
        if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float))
                                  or not 0.0 < value < 1.0):
            raise ValueError(f"stay must be None or a probability in (0, 1), got {value!r}")


class ContextState(LayerState):
    """Context names (learned from the demonstrations' labels) and ``λ`` (running)."""

    def __init__(self, seed: int | None = None):
        super().__init__(seed)
        self.contexts: tuple[str, ...] = ()
        self._clear_running()

    def learned(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        return {"contexts": list(self.contexts)}, {}

    def restore(self, meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
        contexts = meta["contexts"]
        if not isinstance(contexts, list) or not all(isinstance(c, str) and c for c in contexts) \
                or len(set(contexts)) != len(contexts):
            raise ValueError(f"contexts must be a list of distinct non-empty names, got {contexts!r}")
        self.contexts = tuple(contexts)
        super().restore(meta, arrays)

    def _clear_running(self) -> None:
        k = len(self.contexts)
        self.lam = np.full(k, 1.0 / k) if k else np.zeros(0)

    def _snapshot(self) -> dict[str, Any]:
        return {"contexts": self.contexts, "lam": self.lam.copy()}


def _normalised(p: np.ndarray) -> np.ndarray:
    total = float(p.sum())
    return p / total if total > 0 else np.full(len(p), 1.0 / len(p))


def keep_share(p: np.ndarray, k: int, share: float) -> np.ndarray:
    """``p`` normalised, with entry ``k`` lifted to at least ``share`` (the others scaled to make room).

    A floor rather than a fixed shift: moving ``share`` onto ``k`` every tick would
    outweigh the evidence for the present context (0.1 nats a tick at ``σ² = 5``)
    and a predicted switch would come true by itself.
    """
    q = _normalised(np.asarray(p, dtype=float))
    if q[k] >= share:
        return q
    rest = 1.0 - q[k]
    if rest > 0:
        q = q * ((1.0 - share) / rest)
    q[k] = share
    return q


class ContextLayerBase(LayerBase):
    """Wiring and ``λ`` bookkeeping shared by the context layers.

    Parameters
    ----------
    params
        The layer's frozen parameter record.
    name
        Node name; the output topic is ``<name>/responsibility``.
    period
        Ticks between runs; a multiple of the period of the layer below, and 1 directly
        over the observation layer (every match is needed).
    below
        The topic of the layer below: a :class:`ContextMatch` topic (directly over
        the observation layer) or a :class:`Responsibility` topic (over another
        context layer). Set by :class:`hpsl.stack.Stack` when composing.
    above
        The :class:`Responsibility` topic of the layer above (read one tick late), or ``None``.
    """

    default_name = "context"
    accepts_responsibility = False

    def __init__(self, params: Any = None, *, name: str | None = None, period: int = 1,
                 below: Topic | None = None, above: Topic | None = None):
        super().__init__(params, name=name, period=period)
        self.below = below
        self.above = above

    @property
    def up_topic(self) -> Topic:
        return Topic(f"{self.name}/responsibility", Responsibility)

    @property
    def down_topic(self) -> Topic:
        return self.up_topic

    def connect(self, below: Topic | None, above: Topic | None) -> "ContextLayerBase":
        """A copy wired to the layer ``below`` (its up topic) and ``above`` (its down topic).

        Raises
        ------
        WiringTypeError
            ``below`` carries neither :class:`ContextMatch` nor (for a layer that
            accepts it) :class:`Responsibility`.
        WiringError
            The layer sits directly over a match topic with ``period > 1``.
        """
        if below is None:
            raise ValueError(f"{self.name!r}: a context layer needs a layer below it")
        self._expected_below(below)
        clone = self.renamed(self.name)
        clone.below, clone.above = below, above
        return clone

    def _expected_below(self, below: Topic) -> type:
        """The message class this layer reads from ``below``; refuses a topic it cannot read."""
        kind = below.message_type
        if kind is Responsibility and not self.accepts_responsibility:
            raise WiringTypeError(
                f"{self.name!r} ({type(self).__name__}) reads per-context matches and must sit directly "
                f"over the observation layer; put a PSLContextLayer over {below.name!r} instead"
            )
        if kind is not ContextMatch and kind is not Responsibility:
            wanted = "ContextMatch or Responsibility" if self.accepts_responsibility else "ContextMatch"
            raise WiringTypeError(
                f"{self.name!r} ({type(self).__name__}) reads {wanted} from the layer below, but "
                f"{below.name!r} carries {getattr(kind, '__name__', kind)!r}; a context layer goes over "
                f"the observation layer (or, for a PSLContextLayer, over another context layer)"
            )
        if kind is ContextMatch and self.period != 1:
            # The Bayesian update needs every match: with period p the p - 1 matches in between
            # would be dropped without a trace (they are latched, not queued).
            raise WiringError(
                f"{self.name!r} ({type(self).__name__}) sits directly over the match topic {below.name!r} "
                f"and must run every tick (period=1), got period={self.period}; put a coarser "
                f"PSLContextLayer above it instead"
            )
        return kind

    @property
    def inputs(self) -> tuple[Input, ...]:
        if self.below is None:
            raise ValueError(f"{self.name!r} is not connected to a layer below (use Stack or connect())")
        # Declared with the class this layer reads, not the publisher's topic object, so that
        # build_wiring compares the two and a topic of another class is a WiringTypeError.
        ins = [Input(Topic(self.below.name, self._expected_below(self.below)))]
        if self.above is not None:
            ins.append(delayed(self.above))
        return tuple(ins)

    @property
    def outputs(self) -> tuple[Topic, ...]:
        return (self.up_topic,)

    def new_state(self, seed: int | None = None) -> ContextState:
        return ContextState(seed)

    def train(self, state: ContextState, demonstrations: Sequence[Any]) -> None:
        """Take the context names from the demonstrations' labels (first appearance order).

        Raises
        ------
        ValueError
            Over a match topic, ``params.floor`` is not below ``1/K`` for the ``K``
            contexts learned (the Bayesian update could not keep every context at it).
        """
        contexts = labels_in_order(demonstrations)
        floor = self.params.floor
        if (self.below is None or self.below.message_type is ContextMatch) and contexts \
                and not floor < 1.0 / len(contexts):
            raise ValueError(f"{self.name!r}: floor must be below 1/K = {1.0 / len(contexts):g} for the "
                             f"K={len(contexts)} contexts {contexts}, got floor={floor!r}")
        state.contexts = contexts
        state.trained = True
        state.reset()

    # -- helpers for subclasses
    def _aligned(self, state: ContextState, contexts: Sequence[str], values: np.ndarray, what: str) -> np.ndarray:
        out = np.zeros(len(state.contexts))
        index = {c: i for i, c in enumerate(state.contexts)}
        for c, v in zip(contexts, values):
            if c not in index:
                raise KeyError(f"{self.name!r}: {what} names context {c!r}, unknown here (known: {state.contexts})")
            out[index[c]] = v
        return out

    def _with_top_down(self, state: ContextState, base: np.ndarray, inputs: Inputs) -> np.ndarray:
        """``base`` shaped by the layer above: weighted by its expectation (if it sends one,
        see :attr:`ContextParams.expectation`), and the context it predicts next kept at
        ``top_down`` or more."""
        msg = inputs.get(self.above.name) if self.above is not None else None
        if msg is None:
            return base
        expected = msg.expected_dict()
        weight = getattr(self.params, "expectation", 0.0)
        if expected is not None and weight > 0:
            rho = self._aligned(state, list(expected), np.array(list(expected.values())),
                                f"the expectation on {self.above.name!r}")
            base = _normalised(np.asarray(base, dtype=float) * (1.0 - weight + weight * rho / rho.max()))
        if msg.predicted_next is None:
            return base
        if msg.predicted_next not in state.contexts:
            raise KeyError(f"{self.name!r}: the layer above predicts context {msg.predicted_next!r}, "
                           f"unknown here (known: {state.contexts})")
        return keep_share(base, state.contexts.index(msg.predicted_next), self.params.top_down)

    def _publish(self, state: ContextState, tick: int, predicted_next: str | None = None,
                 inputs: Inputs | None = None) -> Outputs:
        dominant = dominant_context(state.contexts, state.lam)
        above = inputs.get(self.above.name) if inputs is not None and self.above is not None else None
        return {self.up_topic.name: Responsibility(
            tick=tick, source=self.name, contexts=state.contexts, lam=state.lam,
            dominant=dominant, predicted_next=predicted_next, begins=bool(getattr(above, "begins", False)))}

    def _bayes(self, state: ContextState, prior: np.ndarray, msg: ContextMatch) -> np.ndarray:
        from hpsl.psl import bayes_responsibility, switching_responsibilities

        match = self._aligned(state, msg.contexts, msg.match, f"the match on {self.below.name!r}")
        stay = getattr(self.params, "stay", None)
        if stay is not None:
            like = np.exp(-(1.0 - np.clip(match, 0.0, 1.0)) ** 2 / (2.0 * self.params.sigma2))
            return switching_responsibilities(like[None, :], stay=stay, prior=prior)[0]
        return bayes_responsibility(prior, match, sigma2=self.params.sigma2, floor=self.params.floor)

    def _check_ready(self, state: ContextState) -> None:
        if not state.trained or not state.contexts:
            raise ValueError(f"{self.name!r} has no contexts; train the stack on labelled demonstrations first")


class BayesianContextLayer(ContextLayerBase):
    """Responsibility ``λ_t`` from the bottom-up matches by Bayes' rule (SPEC section 4)."""

    default_name = "context"
    params_type = ContextParams

    def step(self, state: ContextState, tick: int, inputs: Inputs) -> Outputs:
        self._check_ready(state)
        prior = self._with_top_down(state, state.lam, inputs)
        msg = inputs[self.below.name]
        if msg is not None:
            state.lam = self._bayes(state, prior, msg)
        else:
            state.lam = _normalised(prior)
        return self._publish(state, tick, inputs=inputs)


def _weights(value: Any) -> dict[str, float]:
    if not isinstance(value, dict) or not value:
        raise ValueError(f"responsibilities must be a non-empty mapping context -> weight, got {value!r}")
    out = {}
    for name, w in value.items():
        if not isinstance(name, str) or not name:
            raise ValueError(f"responsibilities: context names are non-empty strings, got {name!r}")
        if isinstance(w, bool) or not isinstance(w, (int, float, np.integer, np.floating)) \
                or not np.isfinite(w) or w < 0:
            raise ValueError(f"responsibilities: the weight of {name!r} must be a finite number >= 0, got {w!r}")
        out[name] = float(w)
    if sum(out.values()) <= 0:
        raise ValueError(f"responsibilities must not all be 0, got {out}")
    return out


@attrs.frozen
class ClampedParams:
    """Parameters of the clamped context layer.

    Attributes
    ----------
    responsibilities
        Context name to weight (normalised over the learned contexts; contexts not
        named get 0), e.g. ``{"ToTV": 1.0}``.
    """

    responsibilities: dict[str, float] = attrs.field(converter=_weights)


class ClampedContextLayer(ContextLayerBase):
    """A context layer whose ``λ`` is set from outside: a top-down command.

    Paper VII: "the responsibility signal controls which behavior is active". Put it
    where the Bayesian context layer goes and the robot performs the behaviors named::

        stack = apartment_stack(context=ClampedContextLayer(responsibilities={"ToTV": 1.0}))

    It reads the bottom-up matches (so it fits the same place) but ignores them.
    ``set_responsibilities(state, {...})`` changes the command during a run, e.g. from a
    module or between runs.

    Raises
    ------
    KeyError
        At training, when a clamped context is not among the demonstrations' labels.
    """

    default_name = "context"
    params_type = ClampedParams

    def __init__(self, params: ClampedParams | None = None, *, responsibilities: dict[str, float] | None = None,
                 name: str | None = None, period: int = 1, below: Topic | None = None,
                 above: Topic | None = None):
        if params is None:
            if responsibilities is None:
                raise ValueError("ClampedContextLayer needs responsibilities={context: weight, ...}")
            params = ClampedParams(responsibilities=responsibilities)
        elif responsibilities is not None:
            raise ValueError("give either params or responsibilities, not both")
        super().__init__(params, name=name, period=period, below=below, above=above)

    def train(self, state: ContextState, demonstrations: Sequence[Any]) -> None:
        state.contexts = labels_in_order(demonstrations)
        self._clamped(state, self.params.responsibilities)  # an unknown context is an error now
        state.trained = True
        state.reset()
        state.lam = self._clamped(state, self.params.responsibilities)

    def _clamped(self, state: ContextState, weights: dict[str, float]) -> np.ndarray:
        lam = self._aligned(state, list(weights), np.array(list(weights.values())), "the clamp")
        if lam.sum() <= 0:
            raise ValueError(f"{self.name!r}: the clamp gives every context weight 0")
        return lam / lam.sum()

    def start(self, state: ContextState, info: Any) -> None:
        state.lam = self._clamped(state, self.params.responsibilities)

    def set_responsibilities(self, state: ContextState, responsibilities: dict[str, float]) -> None:
        """Command other behaviors: ``λ`` from now on (until the next run starts)."""
        state.lam = self._clamped(state, _weights(responsibilities))

    def step(self, state: ContextState, tick: int, inputs: Inputs) -> Outputs:
        self._check_ready(state)
        return self._publish(state, tick)
