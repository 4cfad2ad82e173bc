"""Peer predictors that PSL is measured against (issue 9): variable-order back-off Markov.

:class:`BackoffMarkov` counts the successors of every context of 1 to ``order``
events (all of them, from the first time each is seen) and predicts the most
frequent successor of the longest context seen before. It has the learning API of
:class:`~hpsl.psl.discrete.DiscretePSL` and returns the same
:class:`~hpsl.psl.discrete.DiscreteTrace`; ``len`` is the number of stored contexts.
It is the plain textbook model: no smoothing, no escape probabilities (for a
prediction, only the argmax of the longest context matters).
"""

from __future__ import annotations

from collections.abc import Hashable, Iterable, Sequence
from typing import Any

from hpsl.psl.discrete import DiscreteTrace, _Sentinel, as_demonstrations, as_events

__all__ = ["BackoffMarkov"]


_START = _Sentinel("<start of history>")  # never a key: the walk stops at the oldest event
_NONE = _Sentinel("<no successor yet>")   # ``None`` may be a real event


class BackoffMarkov:
    """Back-off Markov predictor of orders 1..``order``, learned online.

    Contexts sit in a trie keyed newest event first; each node is
    ``[children, successor counts, most frequent successor, its count]``. Ties go to
    the successor that reached the tied count first.

    Parameters
    ----------
    order
        Longest context (a positive int; 8 in issue 9's comparison).
    """

    def __init__(self, order: int = 8) -> None:
        if isinstance(order, bool) or not isinstance(order, int) or order < 1:
            raise ValueError(f"order must be a positive int, got {order!r}")
        self._order = order
        self._root: dict = {}
        self._size = 0

    @property
    def order(self) -> int:
        return self._order

    def __len__(self) -> int:
        return self._size

    def __repr__(self) -> str:
        return f"BackoffMarkov(order={self._order}, contexts={self._size})"

    def learn(self, seq: Sequence[Hashable]) -> DiscreteTrace:
        """Learn from one demonstration, predicting each next event before counting it."""
        return self._learn_events(as_events(seq))

    def learn_many(self, demonstrations: Iterable[Sequence[Hashable]]) -> list[DiscreteTrace]:
        """Learn several demonstrations in turn; all are checked before any is learned."""
        return [self._learn_events(e) for e in as_demonstrations(demonstrations)]

    def _learn_events(self, events: list) -> DiscreteTrace:
        hist = [_START]
        hist += events
        root, order = self._root, self._order
        predictions: list = []
        record = predictions.append
        error_steps: list[int] = []
        uncovered: list[int] = []
        growth: list[int] = []
        size_before = self._size
        for i in range(1, len(hist) - 1):
            nxt = hist[i + 1]
            children = root
            prediction = _NONE
            j = i
            while j > 0 and i - j < order:
                key = hist[j]
                node = children.get(key)
                if node is None:
                    node = [{}, {}, _NONE, 0]
                    children[key] = node
                    self._size += 1
                    growth.append(i - 1)
                else:
                    prediction = node[2]
                counts = node[1]
                c = counts.get(nxt, 0) + 1
                counts[nxt] = c
                if c > node[3]:
                    node[2] = nxt
                    node[3] = c
                children = node[0]
                j -= 1
            if prediction is _NONE:
                record(None)
                error_steps.append(i - 1)
                uncovered.append(i - 1)
            else:
                record(prediction)
                if prediction != nxt:
                    error_steps.append(i - 1)
        return DiscreteTrace.from_steps(predictions, error_steps, growth, size_before, uncovered)

    def _deepest(self, hist: list, i: int):
        children, found, j = self._root, None, i
        while j > 0 and i - j < self._order:
            node = children.get(hist[j])
            if node is None:
                break
            found = node
            children = node[0]
            j -= 1
        return found

    def predict(self, history: Sequence[Hashable]) -> Any:
        """Most frequent successor of the longest seen context ending ``history``, or ``None``."""
        hist = [_START]
        hist += as_events(history, what="history", min_len=0)
        node = self._deepest(hist, len(hist) - 1)
        return None if node is None else node[2]

    def evaluate(self, seq: Sequence[Hashable]) -> DiscreteTrace:
        """Predict every next event of ``seq`` without learning."""
        hist = [_START]
        hist += as_events(seq)
        predictions, error_steps, uncovered = [], [], []
        for i in range(1, len(hist) - 1):
            node = self._deepest(hist, i)
            if node is None:
                predictions.append(None)
                error_steps.append(i - 1)
                uncovered.append(i - 1)
            else:
                predictions.append(node[2])
                if node[2] != hist[i + 1]:
                    error_steps.append(i - 1)
        return DiscreteTrace.from_steps(predictions, error_steps, (), self._size, uncovered)

