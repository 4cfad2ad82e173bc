"""Paper IV's discrete PSL in the observation layer's place: alternating action and observation symbols.

:class:`AlternatingObservationLayer` is :class:`~hpsl.layers.ObservationLayer` (its
topics, event timing and start marker) with :class:`AlternatingBackend` as the learner.
The Khepera experiments (:mod:`hpsl.experiments.khepera_tasks`, ``hierarchy``) use it.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from hpsl.layers.observation import ObservationLayer, ObservationState

__all__ = ["AlternatingBackend", "AlternatingObservationLayer"]


class AlternatingBackend:
    """Discrete PSL over Paper IV's alternating run ``(y_0, u_1, y_1, u_2, ...)``, one library
    per context, as the observation layer's learner (:class:`AlternatingObservationLayer`).

    An event ``(u_{t-1}, y_t)`` becomes two symbols: the action, its wheel speeds
    quantised to cells of width ``eps`` (``("u", i, j)``), and the observation, its
    levels (``("y", l_0, ..., l_7)``); the start marker event becomes ``("start",)``.
    The history therefore ends with an observation and a library predicts the action
    ``u_t`` from it (a one-symbol body is the observation alone, not the pair), then the
    observation after it. A context's match of the next event is the share of its two
    symbols it predicted right. Training repeats passes over the demonstrations until one
    predicts :attr:`TARGET` (98 %) of its symbols, at most :attr:`PASSES` times (Paper IV
    trained until PSL predicted about 98 % of the demonstrated data); ``passes`` keeps
    each pass's share.

    A predicted action symbol is replayed as the action the demonstrations gave for it,
    not as its cell's centre (index × ``eps``, which is another command when the
    teacher's command steps are not a multiple of ``eps``): training counts the exact
    action vectors that fell into each action symbol (:attr:`actions`) and the
    prediction replays the most frequent one (ties: the one nearest the symbol's mean,
    then the smallest). A symbol without demonstrated actions (a state saved before
    these counts were kept) is replayed as index × ``eps``.
    """

    PASSES = 10
    TARGET = 0.98

    def __init__(self, params: Any):
        self.params = params
        self.passes: list[float] = []
        self.cell: np.ndarray | None = None
        self.n_action = 2
        self.libraries: dict[str, Any] = {}
        # action symbol -> {demonstrated action vector: how often}; None: not kept (an old file)
        self.actions: dict[tuple, dict[tuple[float, ...], int]] | None = None
        self._replay: dict[tuple, np.ndarray] = {}

    def _is_marker(self, e: np.ndarray) -> bool:
        return bool(np.all(e < -5 * self.cell))  # the start marker (START_MARKER widths below 0)

    def _symbols(self, events: np.ndarray) -> list[tuple]:
        n, cell = self.n_action, self.cell
        out: list[tuple] = []
        for e in np.asarray(events, dtype=float):
            if self._is_marker(e):
                out.append(("start",))
                continue
            q = np.rint(e / cell).astype(int)
            out.append(("u", *(int(v) for v in q[:n])))
            out.append(("y", *(int(v) for v in q[n:])))
        return out

    def _count_actions(self, events: np.ndarray) -> None:
        """Count each event's exact action vector under its action symbol (markers aside)."""
        n = self.n_action
        if self.actions is None:
            self.actions = {}
        for e in np.asarray(events, dtype=float):
            if self._is_marker(e):
                continue
            symbol = ("u", *(int(v) for v in np.rint(e[:n] / self.cell[:n]).astype(int)))
            value = tuple(float(v) for v in e[:n])
            counts = self.actions.setdefault(symbol, {})
            counts[value] = counts.get(value, 0) + 1

    def _update_replay(self) -> None:
        """Each action symbol's replayed action: its most frequent demonstrated vector
        (ties: the one nearest the symbol's count-weighted mean, in cells, then the smallest)."""
        self._replay = {}
        for symbol, counts in (self.actions or {}).items():
            values = np.array(list(counts), dtype=float).reshape(len(counts), self.n_action)
            weights = np.array(list(counts.values()), dtype=float)
            mean = weights @ values / weights.sum()
            distance = np.sum(((values - mean) / self.cell[:self.n_action]) ** 2, axis=1)
            best = min(range(len(values)), key=lambda k: (-weights[k], distance[k], tuple(values[k])))
            self._replay[symbol] = values[best].copy()

    def train(self, demonstrations: Sequence[Any]) -> None:
        from hpsl.layers.observation import _events_of, _resolve_eps
        from hpsl.psl import DiscretePSL

        if self.cell is None:
            first = _events_of(demonstrations[0], 0)
            self.cell = np.broadcast_to(np.asarray(_resolve_eps(self.params, demonstrations), dtype=float),
                                        (first.shape[1],)).copy()
            layout = next((d.layout for d in demonstrations if getattr(d, "layout", None) is not None), None)
            self.n_action = int(layout.n_action) if layout is not None else 2
        runs: list[tuple[str, list[tuple]]] = []
        for i, demo in enumerate(demonstrations):
            events = _events_of(demo, i)
            if events.shape[1] != len(self.cell):
                raise ValueError(f"demonstration #{i} has dimension {events.shape[1]}, expected {len(self.cell)}")
            runs.append((demo.label, self._symbols(events)))
            self._count_actions(events)
        self._update_replay()
        # Paper IV trained "until it could predict about 98% of the demonstrated data": passes
        # over the demonstrations until a pass predicts TARGET of its symbols, at most PASSES
        self.passes = []
        for _ in range(self.PASSES):
            errors = steps = 0
            for label, symbols in runs:
                trace = self.libraries.setdefault(label, DiscretePSL()).learn(symbols)
                errors += int(np.sum(trace.errors))
                steps += len(trace.errors)
            self.passes.append(round(1.0 - errors / max(steps, 1), 4))
            if self.passes[-1] >= self.TARGET:
                break

    @property
    def contexts(self) -> tuple[str, ...]:
        return tuple(self.libraries)

    @property
    def eps(self) -> np.ndarray | None:
        return self.cell

    def needed_history(self) -> int:
        longest = max((len(h.body) for lib in self.libraries.values() for h in lib.hypotheses), default=1)
        return longest // 2 + 2

    def __len__(self) -> int:
        return sum(len(lib) for lib in self.libraries.values())

    def _guess(self, lib: Any, symbols: list[tuple]) -> tuple[tuple | None, tuple | None]:
        u = lib.predict(symbols)
        if not (isinstance(u, tuple) and u and u[0] == "u"):
            return None, None
        y = lib.predict(symbols + [u])
        return u, (y if isinstance(y, tuple) and y and y[0] == "y" else None)

    def predict(self, history: np.ndarray, lam: dict[str, float] | None):
        symbols = self._symbols(history)
        weights: dict[tuple, float] = {}
        first: dict[tuple, tuple | None] = {}
        members: dict[str, Any] = {}
        for c, lib in self.libraries.items():
            u, y = self._guess(lib, symbols)
            if u is None:
                members[c] = None
                continue
            members[c] = (lambda e, u=u, y=y: sum(s == p for s, p in zip(self._symbols(np.asarray(e)[None]), (u, y)))
                          / 2.0)
            weights[u] = weights.get(u, 0.0) + (1.0 if lam is None else float(lam.get(c, 0.0)))
            first.setdefault(u, y)
        total = len(self.libraries) if lam is None else sum(float(lam.get(c, 0.0)) for c in self.libraries)
        if not weights or total <= 0:
            return None, 0.0, None, members
        best = max(weights, key=weights.get)  # dict order breaks ties: the first context wins
        y = first[best]
        last_y = next((s for s in reversed(symbols) if s[0] == "y"), None)
        obs = y[1:] if y is not None else (last_y[1:] if last_y is not None else (0,) * (len(self.cell) - self.n_action))
        event = np.asarray(best[1:] + tuple(obs), dtype=float) * self.cell
        if best in self._replay:  # the demonstrated action, not the cell's centre
            event[:self.n_action] = self._replay[best]
        return event, weights[best] / total, None, members

    def learned(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        from hpsl.layers.base import learner_to_bytes

        if self.cell is None:
            return {}, {}
        arrays = {f"library{i}": learner_to_bytes(lib) for i, lib in enumerate(self.libraries.values())}
        if self.actions is not None:  # one row per (action symbol, demonstrated vector)
            rows = [(symbol[1:], value, count) for symbol, counts in self.actions.items()
                    for value, count in counts.items()]
            n = self.n_action
            arrays["action_cells"] = np.array([r[0] for r in rows], dtype=np.int64).reshape(len(rows), n)
            arrays["action_values"] = np.array([r[1] for r in rows], dtype=np.float64).reshape(len(rows), n)
            arrays["action_counts"] = np.array([r[2] for r in rows], dtype=np.int64).reshape(len(rows))
        return {"contexts": list(self.libraries), "n_action": self.n_action}, {"cell": self.cell, **arrays}

    def restore(self, meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
        from hpsl.layers.base import learner_from_bytes
        from hpsl.psl import DiscretePSL

        if "cell" in arrays:
            cell = np.asarray(arrays["cell"], dtype=float)
            n_action = int(meta["n_action"])
            actions = self._restored_actions(arrays, cell, n_action)
            self.libraries = {c: learner_from_bytes(DiscretePSL, arrays[f"library{i}"])
                              for i, c in enumerate(meta["contexts"])}
            self.cell, self.n_action, self.actions = cell, n_action, actions
            self._update_replay()

    @staticmethod
    def _restored_actions(arrays: dict[str, np.ndarray], cell: np.ndarray,
                          n_action: int) -> dict[tuple, dict[tuple[float, ...], int]] | None:
        """The action counts saved by :meth:`learned`; None for a file saved before they were kept."""
        names = ("action_cells", "action_values", "action_counts")
        present = [k for k in names if k in arrays]
        if not present:
            return None
        if len(present) != len(names):
            raise ValueError(f"the demonstrated actions need all of {list(names)}, the file has {present}")
        cells, values, counts = (np.asarray(arrays[k]) for k in names)
        m = len(counts)
        if counts.ndim != 1 or cells.shape != (m, n_action) or values.shape != (m, n_action) \
                or cells.dtype.kind not in "iu" or counts.dtype.kind not in "iu" or values.dtype.kind != "f":
            raise ValueError(f"the demonstrated actions must be {n_action}-wide integer cells, float values "
                             f"and integer counts, one row each, got {cells.dtype} {cells.shape}, "
                             f"{values.dtype} {values.shape}, {counts.dtype} {counts.shape}")
        if not np.all(np.isfinite(values)) or np.any(counts < 1) \
                or not np.array_equal(np.rint(values / cell[:n_action]).astype(np.int64), cells):
            raise ValueError("the demonstrated actions must be finite, counted at least once and lie in their cells")
        actions: dict[tuple, dict[tuple[float, ...], int]] = {}
        for c, v, k in zip(cells, values, counts):
            symbol, value = ("u", *(int(x) for x in c)), tuple(float(x) for x in v)
            if value in actions.setdefault(symbol, {}):
                raise ValueError(f"the demonstrated action {value} of {symbol} is saved twice")
            actions[symbol][value] = int(k)
        return actions

    def snapshot(self) -> dict[str, Any]:
        return {"hypotheses": {c: tuple((tuple(h.body), h.head, h.hits, h.matches) for h in lib.hypotheses)
                               for c, lib in self.libraries.items()},
                "actions": None if self.actions is None else
                tuple((s, tuple(counts.items())) for s, counts in self.actions.items())}


class AlternatingObservationLayer(ObservationLayer):
    """The observation layer with :class:`AlternatingBackend` as its learner (Paper IV's
    discrete PSL over alternating action and observation symbols); everything else, the
    topics, the event timing and the start marker, is :class:`ObservationLayer`'s.
    ``params.learner`` must be ``"discrete"``."""

    def new_state(self, seed: int | None = None) -> ObservationState:
        if self.params.learner != "discrete":
            raise ValueError(f"{self.name!r}: the alternating layer is discrete PSL; set learner='discrete'")
        state = ObservationState(self.params, seed)
        state.backend = AlternatingBackend(self.params)
        return state
