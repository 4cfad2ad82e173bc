"""Layer 2, switching form: an HMM forward filter over contexts, on fuzzy or discrete likelihoods.

:class:`SwitchingContextLayer` goes where the Bayesian context layer goes (directly over
the observation layer, every tick) and publishes the same ``<name>/responsibility``.
Each tick ``λ`` is one step of :func:`hpsl.psl.switching_responsibilities`: a context
keeps its share with probability ``stay`` and hands the rest to the others, then the
likelihood of the event that arrived weighs each context. The likelihood is either

- ``likelihood="fuzzy"``: ``exp(-(1 - Ê^C_t(e_t))² / (2σ²))`` from the observation
  layer's per-context matches (what ``ContextParams(stay=...)`` does in the Bayesian
  layer), or
- ``likelihood="discrete"``: each context's predictive probability of the event,
  quantised to cells of width ``cell`` (default: the demonstrations' ``layout.eps``):
  one :class:`hpsl.psl.ArbitratedPSL` per context (bodies of up to ``order`` events)
  over that context's event frequencies, smoothed with ``strength`` — a count-based
  probability instead of a 0/1 hit or miss, so an event a context has seen rarely is
  weak evidence against it, not a veto. The layer reads the events itself from
  ``event_topic`` (the stack's ``robot/event``) and learns its libraries from the
  demonstrations at training, whatever learner the observation layer uses.

``temper`` raises the likelihood to a power below 1 where consecutive events are
far from independent (a 20 Hz stream repeats itself).

``nearest`` adds graded evidence where the matches give none: the observation layer's
matches are floored (the controller preset's ``match_floor`` 0.65 makes a membership
below it 0), and where the stream leaves what was demonstrated — another heading, another
speed, a way no demonstration drove — no hypothesis matches and every context matches
0, which is no evidence at all: the filter only holds what it had. With
``nearest="fallback"`` such a tick is weighed instead by each context's nearest
demonstrated event: its membership ``max(0, 1 - mean_d |e_d - x_d| / w_d)`` (the mean
cone without a floor, ``w`` the widths ``cell``, by default the demonstrations'
``layout.eps``) of the nearest (L1, scaled) event ``x`` of that context's
demonstrations, in the likelihood ``exp(-(1 - m)² / (2 nearest_sigma2))``;
``nearest="always"`` multiplies that likelihood into every tick's;
``nearest_dims="observation"`` seeks the nearest event in the observation alone (not
the action: the speed one drives at). The layer reads the
events itself from ``event_topic`` and keeps the demonstrations' events (scaled) with
its learned state.

``durations=True`` replaces the constant ``stay`` by explicit segment durations
(:func:`hpsl.psl.segment_step`, a hidden semi-Markov model's filter): each context's
durations are a log-normal fitted to its demonstrations' lengths in ticks (log-sd at
least ``spread``), so a context is hard to leave early in its segment and easy to leave
once it has lasted as long as its demonstrations.

:class:`RecognitionLayer` is this layer beside the hierarchy rather than in it: it
reports which behavior is going on and steers nothing.
"""

from __future__ import annotations

from collections import deque
from typing import Any, Sequence

import attrs
import numpy as np

from hpsl.bus import Input, Topic, delayed
from hpsl.layers.base import Inputs, Outputs, labels_in_order, learner_from_bytes, learner_to_bytes
from hpsl.layers.context import ContextLayerBase, ContextState, _normalised, _positive, _unit
from hpsl.layers.messages import ContextMatch, RobotEvent

__all__ = ["RECOGNITION_SIGMA2", "RecognitionLayer", "SwitchingContextLayer", "SwitchingParams", "SwitchingState"]

LIKELIHOODS = ("fuzzy", "discrete")
NEAREST = ("off", "fallback", "always")
NEAREST_DIMS = ("all", "observation")


def _cell_converter(value: Any) -> float | tuple[float, ...] | None:
    if value is None:
        return None
    arr = np.atleast_1d(np.asarray(value, dtype=float))
    if arr.ndim != 1 or arr.size == 0 or not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise ValueError(f"cell must be None or finite widths > 0, got {value!r}")
    return float(arr[0]) if np.ndim(value) == 0 else tuple(float(v) for v in arr)


@attrs.frozen
class SwitchingParams:
    """Parameters of the switching context layer.

    Attributes
    ----------
    likelihood
        ``"fuzzy"`` (from the observation layer's matches) or ``"discrete"`` (each
        context's predictive probability of the quantised event).
    stay
        Probability that the context stays from one tick to the next, in (0, 1).
    sigma2
        ``σ²`` of the fuzzy likelihood.
    order, strength, cell
        The discrete likelihood: longest body, smoothing strength, quantisation widths
        (scalar or per dimension; ``None``: ``layout.eps`` of the demonstrations).
    temper
        Exponent of the likelihood, in (0, 1].
    top_down
        Smallest share of the prior kept by the context the layer above predicts next.
    durations
        Explicit segment durations learned from the demonstrations' lengths (True)
        instead of the constant ``stay`` (False, the default).
    spread
        Smallest log-standard deviation of a duration (``durations=True`` only).
    ceiling
        Largest hazard of a segment ending (``durations=True`` only;
        :func:`hpsl.psl.duration_hazards`): a context that goes on longer than its
        demonstrations is not forced out while the evidence holds it.
    nearest
        Evidence from each context's nearest demonstrated event (fuzzy likelihood
        only): ``"off"`` (default), ``"fallback"`` (on the ticks at which every
        context matches 0) or ``"always"`` (on every tick, times the match likelihood).
    nearest_sigma2
        ``σ²`` of the nearest-event likelihood ``exp(-(1 - m)² / (2σ²))``.
    nearest_dims
        What the nearest event is sought in: ``"all"`` the dimensions of the event,
        ``"observation"`` only its observation (the dimensions after the layout's
        ``n_action``), so that driving slower or faster than the teacher did is no
        evidence against a behavior.
    """

    likelihood: str = attrs.field(default="fuzzy", validator=attrs.validators.in_(LIKELIHOODS))
    stay: float = attrs.field(default=0.999)
    sigma2: float = attrs.field(default=5.0, validator=_positive)
    order: int = attrs.field(default=2)
    strength: float = attrs.field(default=50.0, validator=_positive)
    cell: float | tuple[float, ...] | None = attrs.field(default=None, converter=_cell_converter)
    temper: float = attrs.field(default=1.0, validator=_unit("temper"))
    top_down: float = attrs.field(default=0.1, validator=_unit("top_down"))
    durations: bool = attrs.field(default=False)
    spread: float = attrs.field(default=0.1, validator=_positive)
    ceiling: float = attrs.field(default=0.05)
    nearest: str = attrs.field(default="off", validator=attrs.validators.in_(NEAREST))
    nearest_sigma2: float = attrs.field(default=0.01, validator=_positive)
    nearest_dims: str = attrs.field(default="all", validator=attrs.validators.in_(NEAREST_DIMS))

    @nearest.validator
    def _check_nearest(self, _a: Any, value: Any) -> None:
        if value != "off" and self.likelihood != "fuzzy":
            raise ValueError(f"nearest={value!r} needs likelihood='fuzzy' (the discrete likelihood is graded "
                             f"already), got likelihood={self.likelihood!r}")

    @durations.validator
    def _check_durations(self, _a: Any, value: Any) -> None:
        if not isinstance(value, bool):
            raise ValueError(f"durations must be True or False, got {value!r}")

    @ceiling.validator
    def _check_ceiling(self, _a: Any, value: Any) -> None:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0.0 < value <= 1.0:
            raise ValueError(f"ceiling must be a number in (0, 1], got {value!r}")

    @stay.validator
    def _check_stay(self, _a: Any, value: Any) -> None:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0.0 < value < 1.0:
            raise ValueError(f"stay must be a probability in (0, 1), got {value!r}")

    @order.validator
    def _check_order(self, _a: Any, value: Any) -> None:
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ValueError(f"order must be an int >= 1, got {value!r}")

    @temper.validator
    def _check_temper(self, _a: Any, value: Any) -> None:
        if not value > 0:
            raise ValueError(f"temper must lie in (0, 1], got {value!r}")


class SwitchingState(ContextState):
    """Adds, for discrete likelihoods, the quantisation, the per-context libraries and
    event frequencies (learned), and the recent symbols (running); for explicit
    durations, the hazards (learned) and the filter's state over (context, duration)
    (running); for nearest-event evidence, the widths and each context's demonstrated
    events divided by them (learned)."""

    def __init__(self, seed: int | None = None):
        self.hazards: np.ndarray | None = None
        self.widths: np.ndarray | None = None
        self.skip = 0  # leading dimensions of an event left out of the nearest-event search
        self.demonstrated: dict[str, np.ndarray] = {}
        self._trees: dict[str, Any] = {}
        self.cell: np.ndarray | None = None
        self.libraries: dict[str, Any] = {}
        self.frequencies: dict[str, dict[tuple, int]] = {}
        self.alphabet = 1
        self.order = 1
        super().__init__(seed)

    def learned(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        meta, arrays = super().learned()
        if self.cell is not None:
            meta = {**meta, "alphabet": self.alphabet, "order": self.order,
                    "frequencies": {c: [[list(k), n] for k, n in f.items()] for c, f in self.frequencies.items()}}
            arrays = {**arrays, "cell": self.cell,
                      **{f"library{i}": learner_to_bytes(lib) for i, lib in enumerate(self.libraries.values())}}
        if self.hazards is not None:
            arrays = {**arrays, "hazards": self.hazards}
        if self.widths is not None:
            meta = {**meta, "nearest_skip": self.skip}
            arrays = {**arrays, "nearest_widths": self.widths,
                      **{f"nearest{i}": self.demonstrated[c] for i, c in enumerate(self.contexts)}}
        return meta, arrays

    def restore(self, meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
        from hpsl.psl import ArbitratedPSL

        self.hazards = None
        if "hazards" in arrays:
            haz = np.asarray(arrays["hazards"], dtype=float)
            if haz.ndim != 2 or haz.shape[0] != len(meta["contexts"]) or haz.shape[1] == 0 \
                    or not np.all((haz >= 0) & (haz <= 1)):
                raise ValueError(f"hazards must be (contexts, D) values in [0, 1], got shape {haz.shape}")
            self.hazards = haz
        self.widths, self.skip, self.demonstrated, self._trees = None, 0, {}, {}
        if "nearest_widths" in arrays:
            widths = np.asarray(arrays["nearest_widths"], dtype=float)
            if widths.ndim != 1 or widths.size == 0 or not np.all(np.isfinite(widths)) or np.any(widths <= 0):
                raise ValueError(f"nearest_widths must be finite widths > 0, got {widths!r}")
            skip = meta.get("nearest_skip", 0)
            if isinstance(skip, bool) or not isinstance(skip, int) or skip < 0:
                raise ValueError(f"nearest_skip must be a whole number >= 0, got {skip!r}")
            demonstrated = {}
            for i, c in enumerate(meta["contexts"]):
                ev = np.asarray(arrays.get(f"nearest{i}", np.zeros((0, 0))), dtype=float)
                if ev.ndim != 2 or ev.shape[0] == 0 or ev.shape[1] != widths.size or not np.all(np.isfinite(ev)):
                    raise ValueError(f"nearest{i} (context {c!r}) must be a non-empty finite (N, {widths.size}) "
                                     f"array of events, got shape {ev.shape}")
                demonstrated[c] = ev
            self.widths, self.skip, self.demonstrated = widths, skip, demonstrated
        if "cell" in arrays:
            self.cell = np.asarray(arrays["cell"], dtype=float)
            self.alphabet = int(meta["alphabet"])
            self.order = int(meta["order"])
            self.frequencies = {c: {tuple(int(v) for v in k): int(n) for k, n in rows}
                                for c, rows in meta["frequencies"].items()}
            self.libraries = {c: learner_from_bytes(ArbitratedPSL, arrays[f"library{i}"])
                              for i, c in enumerate(meta["contexts"])}
        super().restore(meta, arrays)

    def nearest_membership(self, events: Any) -> np.ndarray:
        """Per context, ``max(0, 1 - mean_d |e_d - x_d| / w_d)`` for the nearest (L1,
        scaled) of its demonstrated events ``x``, over the dimensions searched (all, or
        those after the first ``skip``): shape ``(K,)`` for one event ``(D,)``, ``(T, K)``
        for events ``(T, D)``."""
        from scipy.spatial import cKDTree

        if self.widths is None:
            raise ValueError("no demonstrated events were learned (nearest='off' at training)")
        e = np.asarray(events, dtype=float)
        dim = self.skip + self.widths.size
        if e.ndim not in (1, 2) or e.shape[-1] != dim or not np.all(np.isfinite(e)):
            raise ValueError(f"events must be finite, of dimension {dim}, got shape {e.shape}")
        scaled = np.atleast_2d(e)[:, self.skip:] / self.widths
        out = np.empty((scaled.shape[0], len(self.contexts)))
        for i, c in enumerate(self.contexts):
            tree = self._trees.get(c)
            if tree is None:
                tree = self._trees[c] = cKDTree(self.demonstrated[c])
            distance, _ = tree.query(scaled, k=1, p=1)
            out[:, i] = np.maximum(0.0, 1.0 - distance / self.widths.size)
        return out[0] if e.ndim == 1 else out

    def _clear_running(self) -> None:
        super()._clear_running()
        self.symbols: deque = deque(maxlen=max(1, self.order))
        self.alpha: np.ndarray | None = None  # the duration filter's state; None before the first event

    def _snapshot(self) -> dict[str, Any]:
        snap = super()._snapshot()
        snap.update(symbols=tuple(self.symbols), alphabet=self.alphabet,
                    alpha=None if self.alpha is None else self.alpha.copy(),
                    frequencies={c: tuple(sorted(f.items())) for c, f in self.frequencies.items()})
        return snap


class SwitchingContextLayer(ContextLayerBase):
    """Responsibility ``λ_t`` by an HMM forward filter over the contexts (see the module).

    Parameters
    ----------
    params
        :class:`SwitchingParams`.
    event_topic
        Where the events come from (read with ``likelihood="discrete"`` only).

    Raises
    ------
    ValueError
        At training with ``likelihood="discrete"``: no ``cell`` and no demonstration
        layout with ``eps``, or demonstrations of different dimensions.
    """

    default_name = "context"
    params_type = SwitchingParams
    spec_fields = ("event_topic",)

    def __init__(self, params: SwitchingParams | None = None, *, name: str | None = None, period: int = 1,
                 below: Topic | None = None, above: Topic | None = None, event_topic: str = "robot/event"):
        super().__init__(params, name=name, period=period, below=below, above=above)
        self.event_topic = event_topic

    @property
    def discrete(self) -> bool:
        return self.params.likelihood == "discrete"

    @property
    def reads_events(self) -> bool:
        """Whether the layer reads ``event_topic`` (discrete likelihoods, nearest-event evidence)."""
        return self.discrete or self.params.nearest != "off"

    @property
    def inputs(self) -> tuple[Input, ...]:
        ins = list(super().inputs)
        if self.reads_events:
            ins.insert(1, Input(Topic(self.event_topic, RobotEvent)))
        return tuple(ins)

    def new_state(self, seed: int | None = None) -> SwitchingState:
        return SwitchingState(seed)

    def _symbol(self, state: SwitchingState, event: Any) -> tuple[int, ...]:
        e = np.asarray(event, dtype=float).reshape(-1)
        if e.shape != state.cell.shape:
            raise ValueError(f"{self.name!r}: an event of dimension {e.size}, expected {state.cell.size}")
        return tuple(int(v) for v in np.rint(e / state.cell))

    @staticmethod
    def _layout(demonstrations: Sequence[Any]) -> Any:
        """The first demonstration's layout that is given (``None`` if none is)."""
        return next((d.layout for d in demonstrations if getattr(d, "layout", None) is not None), None)

    def _widths(self, demonstrations: Sequence[Any], what: str) -> np.ndarray:
        """``cell`` or the demonstrations' ``layout.eps``."""
        if self.params.cell is not None:
            return np.asarray(self.params.cell, dtype=float)
        layout = self._layout(demonstrations)
        if layout is None or getattr(layout, "eps", None) is None:
            raise ValueError(f"{self.name!r}: {what} needs SwitchingParams(cell=...) or "
                             "demonstrations with a layout (its eps are the widths)")
        return np.asarray(layout.eps, dtype=float)

    def train(self, state: SwitchingState, demonstrations: Sequence[Any]) -> None:
        """Learn the context names and, for discrete likelihoods, one library per context;
        for nearest-event evidence, each context's demonstrated events."""
        from hpsl.psl import ArbitratedPSL

        from hpsl.psl import duration_hazards

        contexts = labels_in_order(demonstrations)
        state.contexts = contexts
        state.hazards = None
        if self.params.durations:
            lengths: dict[str, list[int]] = {c: [] for c in contexts}
            for i, d in enumerate(demonstrations):
                n = len(getattr(d, "events", ()))
                if n == 0:
                    raise ValueError(f"{self.name!r}: demonstration #{i} has no events; durations need their lengths")
                lengths[d.label].append(n)
            state.hazards = duration_hazards([lengths[c] for c in contexts], self.params.spread,
                                             ceiling=self.params.ceiling)
        state.widths, state.skip, state.demonstrated, state._trees = None, 0, {}, {}
        if self.params.nearest != "off":
            rows: dict[str, list[np.ndarray]] = {c: [] for c in contexts}
            for i, d in enumerate(demonstrations):
                ev = np.asarray(getattr(d, "events", None), dtype=float)
                if ev.ndim != 2 or len(ev) == 0 or not np.all(np.isfinite(ev)):
                    raise ValueError(f"{self.name!r}: demonstration #{i} needs .events as a non-empty finite "
                                     "(T, D) array for nearest-event evidence")
                rows[d.label].append(ev)
            dims = {ev.shape[1] for evs in rows.values() for ev in evs}
            if len(dims) != 1:
                raise ValueError(f"{self.name!r}: demonstrations of different dimensions {sorted(dims)}")
            dim = dims.pop()
            widths = np.broadcast_to(self._widths(demonstrations, "nearest-event evidence"), (dim,)).astype(float)
            skip = 0
            if self.params.nearest_dims == "observation":
                skip = getattr(self._layout(demonstrations), "n_action", None)
                if isinstance(skip, bool) or not isinstance(skip, int) or not 0 <= skip < dim:
                    raise ValueError(f"{self.name!r}: nearest_dims='observation' needs demonstrations with a layout "
                                     f"whose n_action leaves an observation (got n_action {skip!r}, {dim} dimensions)")
            state.widths, state.skip = widths[skip:].copy(), skip
            state.demonstrated = {c: np.vstack(evs)[:, skip:] / state.widths for c, evs in rows.items()}
        if self.discrete:
            p = self.params
            events = []
            for i, d in enumerate(demonstrations):
                ev = np.asarray(getattr(d, "events", None), dtype=float)
                if ev.ndim != 2 or len(ev) == 0:
                    raise ValueError(f"{self.name!r}: demonstration #{i} needs .events as a non-empty (T, D) array")
                events.append(ev)
            cell = self._widths(demonstrations, "the discrete likelihood")
            dim = events[0].shape[1]
            if any(ev.shape[1] != dim for ev in events):
                raise ValueError(f"{self.name!r}: demonstrations of different dimensions "
                                 f"{sorted({ev.shape[1] for ev in events})}")
            state.cell = np.broadcast_to(cell, (dim,)).astype(float).copy()
            state.order = p.order
            runs: dict[str, list] = {c: [] for c in contexts}
            for d, ev in zip(demonstrations, events):
                runs[d.label].append([self._symbol(state, e) for e in ev])
            state.libraries, state.frequencies = {}, {}
            symbols = set()
            for c, rs in runs.items():
                lib = ArbitratedPSL(eager=p.order, max_length=p.order)
                lib.learn_many(rs)
                state.libraries[c] = lib
                freq: dict[tuple, int] = {}
                for r in rs:
                    for s in r:
                        freq[s] = freq.get(s, 0) + 1
                        symbols.add(s)
                state.frequencies[c] = freq
            state.alphabet = len(symbols) + 1
        state.trained = True
        state.reset()

    def _likelihood(self, state: SwitchingState, inputs: Inputs) -> np.ndarray | None:
        p = self.params
        if not self.discrete:
            msg = inputs[self.below.name]
            if msg is None:
                return None
            match = self._aligned(state, msg.contexts, msg.match, f"the match on {self.below.name!r}")
            like = np.exp(-(1.0 - np.clip(match, 0.0, 1.0)) ** 2 / (2.0 * p.sigma2))
            if p.nearest == "off" or (p.nearest == "fallback" and np.any(match > 0)):
                return like
            event = inputs.get(self.event_topic)
            if event is None:
                return like
            if state.widths is None:
                raise ValueError(f"{self.name!r}: nearest={p.nearest!r} but no demonstrated events were learned; "
                                 "train the stack again")
            near = np.exp(-(1.0 - state.nearest_membership(event.event)) ** 2 / (2.0 * p.nearest_sigma2))
            return near if p.nearest == "fallback" else like * near
        msg = inputs.get(self.event_topic)
        if msg is None:
            return None
        s = self._symbol(state, msg.event)
        history = list(state.symbols)
        like = np.empty(len(state.contexts))
        for i, c in enumerate(state.contexts):
            freq = state.frequencies[c]
            base = (freq.get(s, 0) + p.strength / state.alphabet) / (sum(freq.values()) + p.strength)
            like[i] = state.libraries[c].probability(history, s, strength=p.strength, alphabet=state.alphabet,
                                                     base=base)
        state.symbols.append(s)
        return like

    def step(self, state: SwitchingState, tick: int, inputs: Inputs) -> Outputs:
        from hpsl.psl import segment_step, switching_responsibilities

        self._check_ready(state)
        prior = self._with_top_down(state, state.lam, inputs)
        like = self._likelihood(state, inputs)
        if self.params.durations:
            if state.hazards is None:
                raise ValueError(f"{self.name!r}: durations=True but no hazards were learned; train the stack again")
            if state.alpha is not None and not np.array_equal(prior, state.lam):
                # the layer above moved the prior: rescale each context's durations to it
                marg = state.alpha.sum(axis=1)
                scale = np.divide(_normalised(prior), marg, out=np.zeros_like(marg), where=marg > 0)
                state.alpha = state.alpha * scale[:, None]
            if like is None:
                like = np.ones(len(state.contexts))
            state.alpha, state.lam = segment_step(state.alpha, like ** self.params.temper, state.hazards,
                                                  prior=_normalised(prior) if state.alpha is None else None)
        elif like is None:
            state.lam = _normalised(prior)
        else:
            state.lam = switching_responsibilities((like ** self.params.temper)[None, :], stay=self.params.stay,
                                                   prior=_normalised(prior))[0]
        return self._publish(state, tick)


#: σ² of the recognition layer's fuzzy likelihood, with explicit durations (spread 0.1): the
#: candidate with the lowest error in a 2-fold cross-validation on the apartment's 40 training
#: demonstrations (``benchmarks/cv_recognition_layer.py``, docs/recognition.md).
RECOGNITION_SIGMA2 = 0.2


class RecognitionLayer(SwitchingContextLayer):
    """A switching context layer that reports which behavior is going on and steers nothing.

    Recognition (what is reported) and control (the ``λ`` the observation layer mixes
    its contexts with) need not use the same posterior: a sharp likelihood names the
    behavior sooner and holds it better, but a ``λ`` that follows a few bad matches
    switches the robot's behavior as well. This layer sits beside the hierarchy, not
    in it: it reads the observation layer's per-context matches from ``match_topic``
    (and, with ``likelihood="discrete"``, the events from ``event_topic``) by name,
    publishes ``<name>/responsibility`` (default name ``"recognition"``), and no layer
    reads it, so the control path is the same with or without it. Put it last in the
    stack's layers::

        Stack([ObservationLayer(...), BayesianContextLayer(...), RecognitionLayer()], modules)

    and read ``result.responsibility["recognition"]``. Its default parameters are a
    :class:`SwitchingParams` with ``σ² = RECOGNITION_SIGMA2`` (0.2) and explicit
    durations (``durations=True``, ``spread`` 0.1, hazard ceiling 0.05), the
    apartment's cross-validated choice among the candidates without nearest-event
    evidence. ``SwitchingParams(nearest="fallback")`` adds that evidence where nothing
    matches; it is off by default because the cross-validation's choice with it
    (``nearest="always"``) makes the apartment's manual tour worse and one held-out
    demonstration settle late (docs/recognition.md).
    """

    default_name = "recognition"
    spec_fields = ("event_topic", "match_topic")
    connect = None  # not wired into the hierarchy by Stack: it names its own topics

    def __init__(self, params: SwitchingParams | None = None, *, name: str | None = None, period: int = 1,
                 match_topic: str = "observation/match", event_topic: str = "robot/event"):
        if params is None:
            params = SwitchingParams(sigma2=RECOGNITION_SIGMA2, durations=True, spread=0.1)
        if not isinstance(match_topic, str) or not match_topic:
            raise ValueError(f"match_topic must be a topic name, got {match_topic!r}")
        if period != 1:
            raise ValueError(f"{name or self.default_name!r}: a recognition layer reads every match and must "
                             f"run every tick (period=1), got period={period!r}")
        super().__init__(params, name=name, period=period, below=Topic(match_topic, ContextMatch), above=None,
                         event_topic=event_topic)
        self.match_topic = match_topic

    @property
    def down_topic(self) -> None:
        """Nothing: the layer below does not read this layer (it reports, it does not steer)."""
        return None
