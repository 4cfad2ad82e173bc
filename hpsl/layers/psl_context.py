"""The PSL context layer: a responsibility predictor over the sequence of contexts.

A discrete PSL learns the order in which contexts follow each other. Its events
are dominant contexts at this layer's time scale: every ``period`` ticks the layer
looks at its responsibility, and when the dominant context (share at least
``dominance``) differs from the last symbol it becomes a new event — what did not
change carries no news and does not go up.

The prediction ``c*`` of the next context biases ``λ``: ``c*`` keeps at least a
share ``bias`` of the distribution (the others are scaled down to make room). Over the observation layer's matches (layer 2)
the biased distribution is the prior of the same Bayesian update the Bayesian
context layer makes, so the predicted context never sinks to the floor and wins
quickly once its evidence arrives. Over another context layer (layer 3 and up) the
evidence is that layer's ``λ``; the layer below reads the prediction ``c*`` from
the published message (``predicted_next``) and keeps it alive the same way. Both positions use the same topics as :class:`BayesianContextLayer`, so
the two swap in one line.

Directly over the observation layer it must run every tick (``period=1``, checked
when wired): the Bayesian update needs every match. Coarser PSL context layers go above it.

Training sequences: a demonstration whose ``step_labels`` switch between known
contexts gives the run-length compressed sequence of them, and the order of the
demonstrations' labels (compressed the same way) is one more sequence: the order in
which the teacher showed the behaviors.
"""

from __future__ import annotations

from collections import deque
from typing import Any, Sequence

import attrs
import numpy as np

from hpsl.layers.base import Inputs, Outputs, labels_in_order, learner_from_bytes, learner_to_bytes
from hpsl.layers.context import ContextLayerBase, ContextState, _normalised, _positive, _unit, keep_share
from hpsl.layers.messages import ContextMatch, Responsibility

__all__ = ["PSLContextLayer", "PSLContextParams", "PSLContextState", "context_sequences"]


@attrs.frozen
class PSLContextParams:
    """Parameters of the PSL context layer.

    Attributes
    ----------
    sigma2, floor, top_down
        As in :class:`hpsl.layers.ContextParams` (``sigma2`` and ``floor`` are used over a match topic).
    bias
        Smallest share of ``λ`` the predicted next context keeps.
    dominance
        A context becomes a new event only with at least this share.
    max_length
        Longest hypothesis of the discrete PSL (``None``: unbounded).
    """

    sigma2: float = attrs.field(default=5.0, validator=_positive)
    floor: float = attrs.field(default=1e-3, validator=_unit("floor"))
    top_down: float = attrs.field(default=0.1, validator=_unit("top_down"))
    bias: float = attrs.field(default=0.1, validator=_unit("bias"))
    dominance: float = attrs.field(default=0.6, validator=_unit("dominance"))
    max_length: int | None = attrs.field(default=None)

    @max_length.validator
    def _check_max_length(self, _a: Any, value: Any) -> None:
        if value is not None and (isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1):
            raise ValueError(f"max_length must be a positive int or None, got {value!r}")


def _compressed(labels: Sequence[str]) -> list[str]:
    out: list[str] = []
    for label in labels:
        if not out or out[-1] != label:
            out.append(label)
    return out


def context_sequences(demonstrations: Sequence[Any]) -> list[list[str]]:
    """The context sequences a PSL context layer trains on (see the module docstring).

    Each demonstration whose ``step_labels`` name two or more contexts (all of them
    demonstration labels, i.e. contexts the layers below know) gives its compressed
    step-label sequence; the order of the demonstrations' labels, compressed, is one
    more sequence when it holds two or more contexts.
    """
    known = set(labels_in_order(demonstrations))
    sequences = []
    for demo in demonstrations:
        steps = _compressed(getattr(demo, "step_labels", None) or ())
        if len(steps) >= 2 and set(steps) <= known:
            sequences.append(steps)
    order = _compressed([d.label for d in demonstrations])
    if len(order) >= 2:
        sequences.append(order)
    return sequences


class PSLContextState(ContextState):
    """Adds the discrete PSL (learned) and the context history and prediction (running)."""

    def __init__(self, seed: int | None = None):
        self.library = None
        super().__init__(seed)

    def learned(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        meta, arrays = super().learned()
        if self.library is not None:
            arrays = {**arrays, "library": learner_to_bytes(self.library)}
        return meta, arrays

    def restore(self, meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
        from hpsl.psl import DiscretePSL

        self.library = learner_from_bytes(DiscretePSL, arrays["library"]) if "library" in arrays else None
        super().restore(meta, arrays)

    def _clear_running(self) -> None:
        super()._clear_running()
        self.symbols: deque[str] = deque(maxlen=self._needed())
        self.predicted_next: str | None = None

    def _needed(self) -> int:
        if self.library is None:
            return 1
        return max((len(h.body) for h in self.library.hypotheses), default=1)

    def _snapshot(self) -> dict[str, Any]:
        snap = super()._snapshot()
        hyps = () if self.library is None else tuple(
            (tuple(h.body), h.head, h.hits, h.matches) for h in self.library.hypotheses)
        snap.update(hypotheses=hyps, symbols=tuple(self.symbols), predicted_next=self.predicted_next)
        return snap


class PSLContextLayer(ContextLayerBase):
    """Discrete PSL over dominant contexts; its next-context prediction biases ``λ``."""

    default_name = "psl-context"
    params_type = PSLContextParams
    accepts_responsibility = True

    def new_state(self, seed: int | None = None) -> PSLContextState:
        return PSLContextState(seed)

    def train(self, state: PSLContextState, demonstrations: Sequence[Any]) -> None:
        """Learn the context names, then the context sequences with a discrete PSL."""
        from hpsl.psl import DiscretePSL

        demonstrations = list(demonstrations)
        state.library = DiscretePSL(max_length=self.params.max_length)
        sequences = context_sequences(demonstrations)
        if sequences:
            state.library.learn_many(sequences)
        super().train(state, demonstrations)

    def _biased(self, state: PSLContextState, p: np.ndarray) -> np.ndarray:
        """Keep at least a share ``bias`` on the context this layer predicts next."""
        if state.predicted_next is None:
            return p
        return keep_share(p, state.contexts.index(state.predicted_next), self.params.bias)

    def step(self, state: PSLContextState, tick: int, inputs: Inputs) -> Outputs:
        self._check_ready(state)
        msg = inputs[self.below.name]
        if isinstance(msg, ContextMatch):
            prior = self._biased(state, self._with_top_down(state, state.lam, inputs))
            state.lam = self._bayes(state, prior, msg)
        elif isinstance(msg, Responsibility):
            below = _normalised(self._aligned(state, msg.contexts, msg.lam, f"the responsibility on {self.below.name!r}"))
            state.lam = _normalised(self._biased(state, self._with_top_down(state, below, inputs)))
        elif msg is None:  # nothing from below yet: the biased prior carries on
            state.lam = _normalised(self._biased(state, self._with_top_down(state, state.lam, inputs)))
        else:
            raise TypeError(f"{self.name!r} reads ContextMatch or Responsibility on {self.below.name!r}, "
                            f"got {type(msg).__name__}")
        best = int(np.argmax(state.lam))
        if state.lam[best] >= self.params.dominance:
            dominant = state.contexts[best]
            if not state.symbols or state.symbols[-1] != dominant:
                state.symbols.append(dominant)
                guess = state.library.predict(list(state.symbols)) if state.library is not None else None
                state.predicted_next = guess if guess in state.contexts else None
        return self._publish(state, tick, state.predicted_next, inputs)
