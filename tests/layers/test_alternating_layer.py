"""Paper IV's alternating-symbol backend of the observation layer, on streams worked out by hand.

:class:`AlternatingBackend` turns each event ``(u, y)`` into an action symbol and an
observation symbol (quantised to cells of ``eps``), learns one DiscretePSL per context
and, when asked, lets the contexts vote on the next action (weighted by the prior).
Each test below pins one of those rules with numbers that follow from the rule alone.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from hpsl.layers import ObservationParams
from hpsl.layers.alternating import AlternatingBackend, AlternatingObservationLayer
from hpsl.psl import DiscretePSL

CELL = 0.5


def demo(label, u, ys, repeats=20, layout=None):
    """Events ``[u_0, u_1, y]`` with the action ``u`` held and ``y`` cycling through ``ys``."""
    events = np.array([[*u, y] for _ in range(repeats) for y in ys], dtype=float)
    return SimpleNamespace(label=label, events=events, layout=layout)


# a: action (1, 0) -> cell (2, 0), y rising; b: action (0, 1), y falling; c: a's action, y falling
DEMOS = [demo("a", (1, 0), (0, 1, 2, 3)), demo("b", (0, 1), (3, 2, 1, 0)),
         demo("c", (1, 0), (3, 2, 1, 0))]


def trained(demos=DEMOS, **params):
    backend = AlternatingBackend(ObservationParams(learner="discrete", eps=CELL, **params))
    backend.train(demos)
    return backend


def test_events_become_an_action_then_an_observation_symbol():
    backend = trained()
    assert backend.eps.tolist() == [CELL] * 3 and backend.n_action == 2
    got = backend._symbols(np.array([[1.0, 0.0, 1.5], [0.24, -0.26, 0.0], [-5.0, -5.0, -5.0],
                                     [-2.5, -2.5, -2.5], [-10.0, 0.0, 0.0]]))
    assert got == [("u", 2, 0), ("y", 3), ("u", 0, -1), ("y", 0),
                   ("start",),                       # every dimension below -5 cells
                   ("u", -5, -5), ("y", -5),         # exactly -5 cells is not the marker
                   ("u", -20, 0), ("y", 0)]          # one dimension low is not the marker


def test_the_layout_sets_the_action_width_and_the_cells():
    layout = SimpleNamespace(n_action=1, eps=(0.5, 1.0, 2.0))
    backend = AlternatingBackend(ObservationParams(learner="discrete"))
    backend.train([demo("a", (1, 0), (0, 2, 4), layout=layout)])
    assert backend.n_action == 1 and backend.eps.tolist() == [0.5, 1.0, 2.0]
    assert backend._symbols(np.array([[1.0, 1.0, 4.0]])) == [("u", 2), ("y", 1, 2)]
    with pytest.raises(ValueError, match="dimension 2, expected 3"):
        backend.train([SimpleNamespace(label="a", events=np.zeros((3, 2)), layout=None)])


def test_training_repeats_passes_until_the_target_share_and_sums_over_the_contexts():
    backend = trained()
    assert backend.contexts == ("a", "b", "c")
    # the first pass is one fresh DiscretePSL per context over that context's symbols
    errors = steps = 0
    for d in DEMOS:
        trace = DiscretePSL().learn(backend._symbols(d.events))
        errors, steps = errors + int(trace.errors.sum()), steps + len(trace.errors)
    assert backend.passes[0] == round(1 - errors / steps, 4) < AlternatingBackend.TARGET
    # passes go on until one reaches the target, then stop
    assert backend.passes[-1] >= AlternatingBackend.TARGET
    assert all(p < AlternatingBackend.TARGET for p in backend.passes[:-1])
    assert 1 < len(backend.passes) <= AlternatingBackend.PASSES
    assert len(backend) == sum(len(lib) for lib in backend.libraries.values()) > 3
    longest = max(len(h.body) for lib in backend.libraries.values() for h in lib.hypotheses)
    assert backend.needed_history() == longest // 2 + 2


def test_training_stops_after_the_most_passes_when_the_target_is_never_reached():
    rng = np.random.default_rng(0)
    noisy = SimpleNamespace(label="n", layout=None,
                            events=np.column_stack([np.ones(60), np.zeros(60), rng.integers(0, 4, 60)]))
    backend = trained([noisy])
    assert len(backend.passes) == AlternatingBackend.PASSES
    assert max(backend.passes) < AlternatingBackend.TARGET


def history(*ys, u=(1.0, 0.0)):
    return np.array([[*u, y] for y in ys], dtype=float)


def test_the_contexts_vote_on_the_action_and_the_first_voter_gives_the_observation():
    backend = trained()
    h = history(0, 1)  # ... u(2,0) y(2): a predicts u(2,0) y(4); b u(0,2) y(0); c u(2,0) y(0)
    # no prior: one vote per context, u(2,0) has two of three
    event, trust, error, members = backend.predict(h, None)
    assert event.tolist() == [1.0, 0.0, 2.0] and trust == pytest.approx(2 / 3) and error is None
    # the prior weighs the votes: a and c together outweigh b (0.6 against 0.4) ...
    event, trust, _, _ = backend.predict(h, {"a": 0.3, "b": 0.4, "c": 0.3})
    assert event.tolist() == [1.0, 0.0, 2.0] and trust == pytest.approx(0.6)
    # ... the observation is the first voter's (a's), even when c weighs more
    event, trust, _, _ = backend.predict(h, {"a": 0.1, "b": 0.3, "c": 0.6})
    assert event.tolist() == [1.0, 0.0, 2.0] and trust == pytest.approx(0.7)
    # b wins when it outweighs a and c together; trust is its share of the whole prior
    event, trust, _, _ = backend.predict(h, {"a": 0.1, "b": 0.6, "c": 0.1})
    assert event.tolist() == [0.0, 1.0, 0.0] and trust == pytest.approx(0.75)
    # a context missing from the prior votes with weight 0
    event, trust, _, _ = backend.predict(h, {"b": 0.3, "c": 0.2})
    assert event.tolist() == [0.0, 1.0, 0.0] and trust == pytest.approx(0.6)


def test_a_tie_goes_to_the_first_context_and_no_prior_mass_is_no_prediction():
    backend = trained(DEMOS[:2])
    h = history(0, 1)
    event, trust, _, _ = backend.predict(h, {"a": 0.5, "b": 0.5})
    assert event.tolist() == [1.0, 0.0, 2.0] and trust == pytest.approx(0.5)
    event, trust, _, _ = backend.predict(h, None)
    assert event.tolist() == [1.0, 0.0, 2.0] and trust == pytest.approx(0.5)
    event, trust, error, members = backend.predict(h, {"a": 0.0, "b": 0.0})
    assert event is None and trust == 0.0 and error is None and set(members) == {"a", "b"}


def test_a_contexts_match_is_the_share_of_its_two_symbols_it_predicted():
    backend = trained()
    _, _, _, members = backend.predict(history(0, 1), None)
    a, b = members["a"], members["b"]
    assert a(np.array([1.0, 0.0, 2.0])) == 1.0      # u(2,0) and y(4) both right
    assert a(np.array([1.0, 0.0, 3.0])) == 0.5      # the action right only
    assert a(np.array([0.0, 1.0, 2.0])) == 0.5      # the observation right only
    assert a(np.array([0.0, 1.0, 0.0])) == 0.0
    assert b(np.array([0.0, 1.0, 0.0])) == 1.0


class _Fixed:
    """A stand-in library whose answers are fixed: an action, then whatever ``then`` is."""

    def __init__(self, action, then):
        self.action, self.then = action, then

    def predict(self, symbols):
        return self.then if symbols and symbols[-1] == self.action else self.action


def test_without_a_predicted_observation_the_last_observed_one_is_kept():
    backend = trained(DEMOS[:1])
    backend.libraries = {"a": _Fixed(("u", 4, 2), None)}
    event, trust, _, members = backend.predict(history(0, 3), None)
    assert event.tolist() == [2.0, 1.0, 3.0] and trust == 1.0  # the action's cells, y = the last (6 cells)
    backend.libraries = {"a": _Fixed(("u", 4, 2), ("u", 1, 1))}  # not an observation symbol: ignored
    assert backend.predict(history(0, 3), None)[0].tolist() == [2.0, 1.0, 3.0]
    # no observation in the history at all (only the start marker): zeros
    event = backend.predict(np.full((1, 3), -10 * CELL), None)[0]
    assert event.tolist() == [2.0, 1.0, 0.0]
    # a library whose first answer is not an action does not vote (and has no match)
    backend.libraries = {"a": _Fixed(("y", 1), None), "b": _Fixed(("u", 0, 2), ("y", 2))}
    event, trust, _, members = backend.predict(history(0), {"a": 0.5, "b": 0.5})
    assert members["a"] is None and event.tolist() == [0.0, 1.0, 1.0] and trust == 0.5
    backend.libraries = {"a": _Fixed(None, None)}
    assert backend.predict(history(0), None)[0] is None


def test_learned_state_round_trips_and_an_untrained_backend_has_none():
    backend = trained()
    meta, arrays = backend.learned()
    assert meta == {"contexts": ["a", "b", "c"], "n_action": 2}
    assert arrays["cell"].tolist() == [CELL] * 3 and set(arrays) == {
        "cell", "library0", "library1", "library2", "action_cells", "action_values", "action_counts"}
    fresh = AlternatingBackend(ObservationParams(learner="discrete", eps=CELL))
    assert fresh.learned() == ({}, {})
    fresh.restore({}, {})  # nothing saved: stays untrained
    assert fresh.cell is None and fresh.libraries == {}
    fresh.restore(meta, arrays)
    assert fresh.contexts == backend.contexts and fresh.n_action == 2
    assert fresh.snapshot() == backend.snapshot()
    h = history(0, 1)
    for lam in (None, {"a": 0.1, "b": 0.6, "c": 0.3}):
        assert fresh.predict(h, lam)[:2][0].tolist() == backend.predict(h, lam)[0].tolist()
    snap = backend.snapshot()["hypotheses"]
    assert set(snap) == {"a", "b", "c"}
    body, head, hits, matches = snap["a"][0]
    h0 = backend.libraries["a"].hypotheses[0]
    assert (body, head, hits, matches) == (tuple(h0.body), h0.head, h0.hits, h0.matches)


def test_the_alternating_layer_is_discrete_only():
    layer = AlternatingObservationLayer(ObservationParams(learner="fuzzy", eps=CELL), name="obs")
    with pytest.raises(ValueError, match="learner='discrete'"):
        layer.new_state(0)
    state = AlternatingObservationLayer(ObservationParams(learner="discrete", eps=CELL)).new_state(0)
    assert isinstance(state.backend, AlternatingBackend)


def test_the_marker_threshold_the_history_need_and_the_demonstration_named_in_errors():
    backend = trained()
    # -5.5 cells in every dimension is below -5 cells: the marker; -4.9 cells is not
    assert backend._symbols(np.full((1, 3), -5.5 * CELL)) == [("start",)]
    assert backend._symbols(np.full((1, 3), -4.9 * CELL)) == [("u", -5, -5), ("y", -5)]
    fresh = AlternatingBackend(ObservationParams(learner="discrete", eps=CELL))
    assert fresh.needed_history() == 2 and type(backend.needed_history()) is int
    with pytest.raises(ValueError, match=r"demonstration #1 \('b'\) needs \.events"):
        fresh.train([DEMOS[0], SimpleNamespace(label="b", events=np.zeros((0, 3)), layout=None)])
    with pytest.raises(ValueError, match=r"demonstration #0 \('a'\) needs \.events"):
        AlternatingBackend(ObservationParams(learner="discrete", eps=CELL)).train(
            [SimpleNamespace(label="a", events=np.zeros(3), layout=None)])


def test_the_layer_state_keeps_its_seed():
    state = AlternatingObservationLayer(ObservationParams(learner="discrete", eps=CELL)).new_state(7)
    assert state.seed == 7
    assert state.rng.random() == np.random.default_rng(7).random()


def test_a_predicted_action_is_the_demonstrated_one_not_its_cells_centre():
    # Paper IV's teacher commands in steps of 0.02 m/s; cells of 0.016 put 0.04 in cell 2 (centre 0.032)
    # and 0.06 in cell 4 (centre 0.064): replaying the centre would drive another command.
    cell = 0.016
    d = SimpleNamespace(label="turn", layout=None,
                        events=np.array([[0.02, 0.06, y] for _ in range(20) for y in (0.0, 0.016)]))
    backend = AlternatingBackend(ObservationParams(learner="discrete", eps=cell))
    backend.train([d])
    assert backend.actions == {("u", 1, 4): {(0.02, 0.06): 40}}
    event = backend.predict(np.array([[0.02, 0.06, 0.0]]), None)[0]
    assert event[:2].tolist() == [0.02, 0.06] and event[2] == pytest.approx(cell)
    # the most frequent demonstrated value of a cell wins; a tie goes to the one nearest the cell's mean
    backend.actions = {("u", 1, 4): {(0.02, 0.06): 3, (0.018, 0.058): 3, (0.022, 0.07): 1}}
    backend._update_replay()
    assert backend._replay[("u", 1, 4)].tolist() == [0.02, 0.06]
    # a stack saved before the demonstrated actions were kept replays the cell's centre
    meta, arrays = backend.learned()
    old = {k: v for k, v in arrays.items() if not k.startswith("action_")}
    fresh = AlternatingBackend(ObservationParams(learner="discrete", eps=cell))
    fresh.restore(meta, old)
    assert fresh.actions is None
    assert fresh.predict(np.array([[0.02, 0.06, 0.0]]), None)[0][:2] == pytest.approx([0.016, 0.064])
    with pytest.raises(ValueError, match="the demonstrated actions need all of"):
        fresh.restore(meta, {**old, "action_cells": arrays["action_cells"]})
    bad = {**arrays, "action_values": arrays["action_values"] + 0.5}
    with pytest.raises(ValueError, match="lie in their cells"):
        fresh.restore(meta, bad)
