"""First-order Markov predictor: the reference baseline of Paper IV's sine comparison.

It counts the transitions ``e_t -> e_{t+1}`` and predicts the successor seen most
often after the current event. It has the learning API of
:class:`~hpsl.psl.discrete.DiscretePSL` (``learn``, ``learn_many``, ``predict``,
``evaluate``, ``len``) and returns the same :class:`~hpsl.psl.discrete.DiscreteTrace`,
so the two can be compared step by step. Its size, ``len(m)``, is the number of
distinct transitions (edges of the Markov graph), which Paper IV plots against the
hypothesis count of PSL.
"""

from __future__ import annotations

from collections.abc import Hashable, Iterable, Sequence
from typing import Any

from hpsl.psl.discrete import DiscreteTrace, as_demonstrations, as_events

__all__ = ["MarkovPredictor"]

_UNSEEN = object()  # "no successor counted yet" (``None`` may be a real event)


class MarkovPredictor:
    """First-order Markov model over hashable events, learned online.

    The prediction after event ``e`` is the successor of ``e`` counted most often so
    far; ties go to the successor that reached the tied count first. Like PSL, each step predicts before it
    learns, and a demonstration's first event has no predecessor in that
    demonstration (transitions never span two demonstrations).
    """

    def __init__(self) -> None:
        # event -> {successor: count}, successors in first-seen order
        self._successors: dict[Any, dict[Any, int]] = {}
        # event -> its current most frequent successor (kept up to date on every count)
        self._best: dict[Any, Any] = {}
        self._edges = 0

    def __len__(self) -> int:
        return self._edges

    def __repr__(self) -> str:
        return f"MarkovPredictor(edges={self._edges})"

    @property
    def transitions(self) -> dict[Any, dict[Any, int]]:
        """A copy of the transition counts: ``{event: {successor: count}}``."""
        return {e: dict(s) for e, s in self._successors.items()}

    def learn(self, seq: Sequence[Hashable]) -> DiscreteTrace:
        """Learn from one demonstration, predicting each next event before counting it."""
        return self._learn_events(as_events(seq))

    def learn_many(self, demonstrations: Iterable[Sequence[Hashable]]) -> list[DiscreteTrace]:
        """Learn several demonstrations in turn; all are checked before any is learned."""
        return [self._learn_events(events) for events in as_demonstrations(demonstrations)]

    def _learn_events(self, events: list) -> DiscreteTrace:
        successors, best = self._successors, self._best
        predictions: list = []
        error_steps: list[int] = []
        uncovered_steps: list[int] = []
        growth_steps: list[int] = []
        size_before = self._edges
        for t in range(len(events) - 1):
            event, nxt = events[t], events[t + 1]
            prediction = best.get(event, _UNSEEN)
            if prediction is _UNSEEN:
                predictions.append(None)
                error_steps.append(t)
                uncovered_steps.append(t)
            else:
                predictions.append(prediction)
                if prediction != nxt:
                    error_steps.append(t)
            counts = successors.setdefault(event, {})
            n = counts.get(nxt, 0) + 1
            if n == 1:
                self._edges += 1
                growth_steps.append(t)
            counts[nxt] = n
            # Strictly more: a tie keeps the successor that reached the count first.
            if prediction is _UNSEEN or n > counts[prediction]:
                best[event] = nxt
        return DiscreteTrace.from_steps(predictions, error_steps, growth_steps, size_before,
                                        uncovered_steps)

    def predict(self, history: Sequence[Hashable]) -> Any:
        """The most frequent successor of the newest event of ``history``, or ``None``."""
        events = as_events(history, what="history", min_len=0)
        return self._best.get(events[-1]) if events else None  # None: nothing follows it yet

    def evaluate(self, seq: Sequence[Hashable]) -> DiscreteTrace:
        """Predict every next event of ``seq`` without learning."""
        events = as_events(seq)
        best = self._best
        predictions = [best.get(e) for e in events[:-1]]
        uncovered_steps = [t for t, e in enumerate(events[:-1]) if e not in best]
        error_steps = [t for t, (e, nxt) in enumerate(zip(events, events[1:]))
                       if e not in best or best[e] != nxt]
        return DiscreteTrace.from_steps(predictions, error_steps, (), self._edges,
                                        uncovered_steps)
