"""Rules of the switching context layer that a mutation run of hpsl/layers left unguarded.

What a restored state must reproduce and what it refuses, what a tick computes (the
duration filter under a top-down prior, tempered and clipped likelihoods, the fallback
on a sharp likelihood, unseen symbols), what training refuses, and what the
constructors pass on (issue 13).
"""

from __future__ import annotations

import re

import attrs
import numpy as np
import pytest

from hpsl.bus import Topic
from hpsl.layers import (ContextMatch, RecognitionLayer, Responsibility, RobotEvent, SwitchingContextLayer,
                         SwitchingParams)
from hpsl.layers.context import keep_share
from hpsl.layers.switching import RECOGNITION_SIGMA2
from hpsl.psl import ArbitratedPSL, duration_hazards, segment_step, switching_responsibilities
from hpsl.testing import ScriptedDemonstration, rotation_demonstrations

MATCH = Topic("observation/match", ContextMatch)
ABOVE = Topic("upper/responsibility", Responsibility)
CONTEXTS = ("ccw", "cw")


def match(tick, m, contexts=CONTEXTS):
    return ContextMatch(tick=tick, source="observation", contexts=contexts, match=np.asarray(m, float))


def event(tick, e):
    return RobotEvent(tick=tick, source="robot", event=np.asarray(e, float), time=float(tick))


def above(tick, predicted):
    return Responsibility(tick=tick, source="upper", contexts=CONTEXTS, lam=np.array([0.5, 0.5]),
                          dominant=None, predicted_next=predicted)


def trained(params, demos=None, *, up=None):
    layer = SwitchingContextLayer(params).connect(MATCH, up)
    state = layer.new_state()
    layer.train(state, rotation_demonstrations() if demos is None else demos)
    return layer, state


class Layout:
    def __init__(self, eps, n_action):
        self.eps, self.n_action = np.asarray(eps, float), n_action


def places(layout=None, n=20):
    """"west" near x = 0, "east" near x = 4, a second dimension of noise."""
    rng = np.random.default_rng(5)
    return [ScriptedDemonstration("west", np.column_stack([rng.normal(0.0, 0.2, n), rng.normal(0.0, 1.0, n)]),
                                  layout=layout),
            ScriptedDemonstration("east", np.column_stack([rng.normal(4.0, 0.2, n), rng.normal(0.0, 1.0, n)]),
                                  layout=layout)]


# ------------------------------------------------------------------------------ parameters


def test_cell_keeps_its_form_and_refuses_empty_infinite_zero_and_nested_widths():
    assert SwitchingParams(cell=0.3).cell == 0.3 and isinstance(SwitchingParams(cell=0.3).cell, float)
    assert SwitchingParams(cell=[0.5, 2]).cell == (0.5, 2.0)
    assert SwitchingParams(cell=(0.5,)).cell == (0.5,)
    assert SwitchingParams().cell is None
    for bad in ((), np.inf, 0.0, [0.5, 0.0], [[0.5, 0.5]], [np.nan]):
        with pytest.raises(ValueError, match="cell must be None or finite widths > 0"):
            SwitchingParams(cell=bad)


# ------------------------------------------------------------------------------ saved state


def nearest_state(**kw):
    params = SwitchingParams(nearest="fallback", cell=(0.5, 2.0), **kw)
    layer = SwitchingContextLayer(params).connect(MATCH, None)
    state = layer.new_state()
    layer.train(state, places(Layout([0.5, 2.0], 1)))
    return layer, state


def restored(layer, meta, arrays):
    state = layer.new_state()
    state.restore(meta, arrays)
    return state


def test_restored_hazards_are_checked_and_the_bounds_0_and_1_are_hazards():
    layer, state = trained(SwitchingParams(durations=True))
    meta, arrays = state.learned()
    haz = arrays["hazards"]
    assert haz.shape[0] == 2 and haz.shape[1] > 1
    again = restored(layer, meta, arrays)
    np.testing.assert_array_equal(again.hazards, haz)
    bad = {"1-D": haz[:, 0], "a row too many": np.vstack([haz, haz[:1]]), "no duration": haz[:, :0],
           "above 1": np.where(np.arange(haz.shape[1]) == 1, 1.5, haz), "below 0": -haz}
    for why, h in bad.items():
        with pytest.raises(ValueError, match=re.escape(f"hazards must be (contexts, D) values in [0, 1], "
                                                       f"got shape {h.shape}")):
            restored(layer, meta, {**arrays, "hazards": h})
    # 0 (a segment never ends at that duration) and 1 (it always ends) are hazards; so is D = 1
    edge = np.zeros_like(haz)
    edge[:, -1] = 1.0
    np.testing.assert_array_equal(restored(layer, meta, {**arrays, "hazards": edge}).hazards, edge)
    np.testing.assert_array_equal(restored(layer, meta, {**arrays, "hazards": haz[:, :1]}).hazards, haz[:, :1])


def test_restored_nearest_events_reproduce_the_membership_with_the_skipped_action():
    layer, state = nearest_state(nearest_dims="observation")
    assert state.skip == 1
    meta, arrays = state.learned()
    again = restored(layer, meta, arrays)
    assert again.skip == 1
    events = np.column_stack([np.full(30, 9.0), np.random.default_rng(2).uniform(-2, 2, 30)])
    # the first dimension (the action) is left out: far from every demonstration, yet members
    assert np.all(state.nearest_membership(events).max(axis=1) > 0.5)
    np.testing.assert_array_equal(again.nearest_membership(events), state.nearest_membership(events))
    # a file written before nearest_dims existed (no nearest_skip) searches every dimension
    layer2, state2 = nearest_state()
    meta2, arrays2 = state2.learned()
    old = {k: v for k, v in meta2.items() if k != "nearest_skip"}
    assert restored(layer2, old, arrays2).skip == 0


def test_restored_nearest_widths_skip_and_events_are_checked():
    layer, state = nearest_state()
    meta, arrays = state.learned()
    for widths in (np.array([np.inf, 2.0]), np.zeros(0), np.array([[0.5, 2.0]]), np.array([0.5, 0.0])):
        with pytest.raises(ValueError, match=re.escape("nearest_widths must be finite widths > 0")):
            restored(layer, meta, {**arrays, "nearest_widths": widths})
    for skip in (True, -1, "1", 1.0):
        with pytest.raises(ValueError, match=re.escape(f"nearest_skip must be a whole number >= 0, got {skip!r}")):
            restored(layer, {**meta, "nearest_skip": skip}, arrays)
    ev = arrays["nearest1"]
    for bad in (ev[0], ev[:0], ev[:, :1], np.where(ev == ev[0, 0], np.nan, ev)):
        with pytest.raises(ValueError, match=re.escape(f"nearest1 (context 'east') must be a non-empty finite "
                                                       f"(N, 2) array of events, got shape {bad.shape}")):
            restored(layer, meta, {**arrays, "nearest1": bad})
    with pytest.raises(ValueError, match=re.escape("nearest0 (context 'west') must be")):
        restored(layer, meta, {k: v for k, v in arrays.items() if k != "nearest0"})


def test_a_context_with_one_demonstrated_event_trains_saves_and_loads():
    demos = [ScriptedDemonstration("west", np.array([[0.0, 0.0]])),
             ScriptedDemonstration("east", np.array([[4.0, 0.0], [4.2, 0.5]]))]
    layer = SwitchingContextLayer(SwitchingParams(nearest="fallback", cell=1.0)).connect(MATCH, None)
    state = layer.new_state()
    layer.train(state, demos)
    again = restored(layer, *state.learned())
    assert again.contexts == ("west", "east")
    np.testing.assert_array_equal(again.demonstrated["west"], [[0.0, 0.0]])
    assert again.nearest_membership([0.0, 0.0])[0] == 1.0


def test_nearest_without_learned_events_says_so():
    _, state = trained(SwitchingParams())
    with pytest.raises(ValueError, match="^" + re.escape("no demonstrated events were learned (nearest='off' at training)") + "$"):
        state.nearest_membership([0.0, 0.0])


# ------------------------------------------------------------------------------ running state


def discrete_run(order, ticks=12):
    layer, state = trained(SwitchingParams(likelihood="discrete", cell=0.3, order=order))
    demo = rotation_demonstrations()[0].events
    for t in range(ticks):
        layer.step(state, t, {"observation/match": None, "robot/event": event(t, demo[t])})
    return layer, state


@pytest.mark.parametrize("order", [1, 3])
def test_the_recent_symbols_are_the_last_order_and_the_snapshot_holds_them(order):
    layer, state = discrete_run(order)
    demo = rotation_demonstrations()[0].events
    want = tuple(tuple(int(v) for v in np.rint(e / 0.3)) for e in demo[12 - order:12])
    assert tuple(state.symbols) == want
    snap = state.snapshot()
    assert snap["symbols"] == want
    assert snap["alphabet"] == state.alphabet == len({s for f in state.frequencies.values() for s in f}) + 1
    assert snap["frequencies"] == {c: tuple(sorted(f.items())) for c, f in state.frequencies.items()}
    assert snap["alpha"] is None
    state.reset()
    assert state.snapshot()["symbols"] == ()


def test_the_snapshot_holds_the_duration_filter_as_a_copy():
    layer, state = trained(SwitchingParams(durations=True))
    assert state.snapshot()["alpha"] is None
    layer.step(state, 0, {"observation/match": match(0, [0.9, 0.1])})
    snap = state.snapshot()
    np.testing.assert_array_equal(snap["alpha"], state.alpha)
    before = snap["alpha"].copy()
    state.alpha *= 0.0
    np.testing.assert_array_equal(snap["alpha"], before)


# ------------------------------------------------------------------------------ one tick


def test_durations_follow_a_top_down_prior_by_rescaling_each_contexts_durations():
    p = SwitchingParams(sigma2=0.5, durations=True, temper=0.5, top_down=0.9)
    layer, state = trained(p, up=ABOVE)
    haz = state.hazards
    rng = np.random.default_rng(4)
    matches = np.clip(rng.normal([0.7, 0.3], 0.2, (12, 2)), 0, 1)
    predicted = [None, "cw", None, None, "cw", "cw", None, "ccw", None, None, "cw", None]
    predicted[0] = "cw"  # the first tick's prior is the top-down one already
    alpha, lam = None, np.array([0.5, 0.5])
    for t, (m, nxt) in enumerate(zip(matches, predicted)):
        prior = lam if nxt is None else keep_share(lam, CONTEXTS.index(nxt), 0.9)
        like = np.exp(-(1.0 - m) ** 2 / (2 * 0.5)) ** 0.5
        if alpha is not None and not np.array_equal(prior, lam):
            alpha = alpha * (prior / prior.sum() / alpha.sum(axis=1))[:, None]
        alpha, lam = segment_step(alpha, like, haz, prior=prior / prior.sum() if alpha is None else None)
        got = layer.step(state, t, {"observation/match": match(t, m), ABOVE.name: above(t, nxt)})
        np.testing.assert_allclose(got["context/responsibility"].lam, lam, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(state.alpha, alpha, rtol=1e-12, atol=1e-15)
    assert lam[1] > 0.5 > np.clip(matches[:, 1], 0, 1).mean()  # the predictions from above moved it to cw


def test_durations_without_a_match_keep_the_filter_running_and_a_dead_context_stays_dead():
    # sigma2 so small that a match of 0 has likelihood 0: "cw" gets no share at all,
    # and a top-down prediction of "cw" cannot put a share on durations it does not have
    layer, state = trained(SwitchingParams(sigma2=1e-4, durations=True, top_down=0.5), up=ABOVE)
    out = layer.step(state, 0, {"observation/match": match(0, [1.0, 0.0]), ABOVE.name: above(0, None)})
    np.testing.assert_array_equal(out["context/responsibility"].lam, [1.0, 0.0])
    out = layer.step(state, 1, {"observation/match": match(1, [1.0, 0.0]), ABOVE.name: above(1, "cw")})
    lam = out["context/responsibility"].lam
    assert np.all(np.isfinite(lam)) and lam[1] < 0.05
    alpha = state.alpha.copy()
    out = layer.step(state, 2, {"observation/match": None, ABOVE.name: None})  # no match: likelihood 1
    want_alpha, want = segment_step(alpha, np.ones(2), state.hazards)
    np.testing.assert_allclose(out["context/responsibility"].lam, want, rtol=1e-12)
    np.testing.assert_allclose(state.alpha, want_alpha, rtol=1e-12)


def test_without_a_match_the_prior_is_kept_and_normalised():
    layer, state = trained(SwitchingParams(top_down=0.8), up=ABOVE)
    out = layer.step(state, 0, {"observation/match": None, ABOVE.name: above(0, "cw")})
    np.testing.assert_allclose(out["context/responsibility"].lam, [0.2, 0.8])
    out = layer.step(state, 1, {"observation/match": None, ABOVE.name: None})
    np.testing.assert_allclose(out["context/responsibility"].lam, [0.2, 0.8])


def test_the_fuzzy_likelihood_is_clipped_and_tempered():
    p = SwitchingParams(sigma2=0.5, stay=0.9, temper=0.25)
    layer, state = trained(p)
    rows = np.array([[1.5, -0.5], [0.3, 1.2], [-1.0, 0.6]])
    like = np.exp(-(1.0 - np.clip(rows, 0, 1)) ** 2 / (2 * 0.5)) ** 0.25
    want = switching_responsibilities(like, stay=0.9)
    got = [layer.step(state, t, {"observation/match": match(t, m)})["context/responsibility"].lam
           for t, m in enumerate(rows)]
    np.testing.assert_allclose(got, want, rtol=1e-12)


def test_a_match_naming_an_unknown_context_names_the_topic():
    layer, state = trained(SwitchingParams())
    with pytest.raises(KeyError, match=re.escape("the match on 'observation/match' names context 'up'")):
        layer.step(state, 0, {"observation/match": match(0, [1.0, 0.0], contexts=("ccw", "up"))})


def test_the_fallback_survives_a_match_likelihood_that_underflows():
    # sigma2 1e-4: a match of 0 has likelihood exp(-5000) = 0 for every context; the
    # fallback must weigh that tick by the nearest events alone, not by 0 times them
    layer, state = nearest_state(sigma2=1e-4, stay=0.99, nearest_sigma2=0.05)
    for t in range(5):
        lam = layer.step(state, t, {"observation/match": match(t, [0.0, 0.0], ("west", "east")),
                                    "robot/event": event(t, [4.0, 0.0])})["context/responsibility"].lam
    assert lam[1] > 0.99


def test_nearest_evidence_with_a_state_trained_without_it_says_what_to_do():
    layer, _ = nearest_state()
    plain = SwitchingContextLayer(SwitchingParams(cell=(0.5, 2.0))).connect(MATCH, None)
    state = plain.new_state()
    plain.train(state, places())
    with pytest.raises(ValueError, match=re.escape("'context': nearest='fallback' but no demonstrated events were "
                                                   "learned; train the stack again")):
        layer.step(state, 0, {"observation/match": match(0, [0.0, 0.0], ("west", "east")),
                              "robot/event": event(0, [4.0, 0.0])})


def test_durations_with_a_state_trained_without_them_says_what_to_do():
    layer = SwitchingContextLayer(SwitchingParams(durations=True)).connect(MATCH, None)
    _, state = trained(SwitchingParams())
    with pytest.raises(ValueError, match=re.escape("'context': durations=True but no hazards were learned; "
                                                   "train the stack again")):
        layer.step(state, 0, {"observation/match": match(0, [1.0, 0.0])})


def test_the_discrete_likelihood_of_an_unseen_event_is_its_smoothed_share():
    params = SwitchingParams(likelihood="discrete", cell=0.3, stay=0.9, order=1, strength=3.0)
    layer, state = trained(params)
    demos = rotation_demonstrations()
    sym = [[tuple(int(v) for v in np.rint(e / 0.3)) for e in d.events] for d in demos]
    alphabet = len({x for s in sym for x in s}) + 1
    assert state.alphabet == alphabet
    libs = []
    for s in sym:
        lib = ArbitratedPSL(eager=1, max_length=1)
        lib.learn_many([s])
        libs.append(lib)
    stream = [demos[0].events[0], [9.0, 9.0], [9.0, 9.0], demos[1].events[3]]
    symbols = [tuple(int(v) for v in np.rint(np.asarray(e) / 0.3)) for e in stream]
    assert symbols[1] not in sym[0] + sym[1]
    like = np.empty((len(stream), 2))
    for t, s in enumerate(symbols):
        for c, (lib, seen) in enumerate(zip(libs, sym)):
            base = (seen.count(s) + 3.0 / alphabet) / (len(seen) + 3.0)
            like[t, c] = lib.probability(symbols[max(0, t - 1):t], s, strength=3.0, alphabet=alphabet, base=base)
    want = switching_responsibilities(like, stay=0.9)
    got = [layer.step(state, t, {"observation/match": None, "robot/event": event(t, e)})["context/responsibility"].lam
           for t, e in enumerate(stream)]
    np.testing.assert_allclose(got, want, rtol=1e-12)


def test_the_discrete_likelihood_of_an_event_only_one_context_has_seen():
    # each context's own count of the event (0 for the context that never saw it) smooths its probability
    params = SwitchingParams(likelihood="discrete", cell=1.0, stay=0.9, order=1, strength=4.0)
    demos = places(n=12)
    layer, state = trained(params, demos)
    sym = [[tuple(int(v) for v in np.rint(e)) for e in d.events] for d in demos]
    alphabet = len({x for s in sym for x in s}) + 1
    stream = [demos[1].events[0], demos[0].events[0], demos[1].events[5]]
    symbols = [tuple(int(v) for v in np.rint(e)) for e in stream]
    assert symbols[0] not in sym[0] and symbols[1] not in sym[1]
    like = np.empty((3, 2))
    for t, s in enumerate(symbols):
        for c, seen in enumerate(sym):
            lib = ArbitratedPSL(eager=1, max_length=1)
            lib.learn_many([seen])
            base = (seen.count(s) + 4.0 / alphabet) / (len(seen) + 4.0)
            like[t, c] = lib.probability(symbols[max(0, t - 1):t], s, strength=4.0, alphabet=alphabet, base=base)
    got = [layer.step(state, t, {"observation/match": None, "robot/event": event(t, e)})["context/responsibility"].lam
           for t, e in enumerate(stream)]
    np.testing.assert_allclose(got, switching_responsibilities(like, stay=0.9), rtol=1e-12)


def test_an_event_of_the_wrong_dimension_is_named():
    layer, state = trained(SwitchingParams(likelihood="discrete", cell=0.3))
    with pytest.raises(ValueError, match=re.escape("'context': an event of dimension 3, expected 2")):
        layer.step(state, 0, {"observation/match": None, "robot/event": event(0, [0.0, 0.0, 0.0])})


# ------------------------------------------------------------------------------ training


class Bare:
    """A demonstration with a label and nothing else (no events, no layout)."""

    def __init__(self, label, events=None):
        self.label = label
        if events is not None:
            self.events = events


def test_the_discrete_libraries_keep_bodies_of_up_to_order_events():
    # after "b" comes "c" or "e" depending on what came before: a longer body would tell them apart
    a, b, c, d, e = ([float(i), 0.0] for i in range(5))
    events = np.array([a, b, c, d, b, e] * 4)
    demos = [ScriptedDemonstration("x", events), ScriptedDemonstration("y", events[::-1].copy())]
    for order in (1, 2):
        _, state = trained(SwitchingParams(likelihood="discrete", cell=1.0, order=order), demos)
        assert [lib.max_length for lib in state.libraries.values()] == [order, order]
        assert max(lib.longest() for lib in state.libraries.values()) == order


def test_one_demonstration_trains_the_discrete_likelihood():
    _, state = trained(SwitchingParams(likelihood="discrete", cell=0.3), rotation_demonstrations()[:1])
    assert state.contexts == ("ccw",) and set(state.libraries) == {"ccw"}


def test_training_refuses_bad_demonstrations_with_what_is_wrong():
    ok = ScriptedDemonstration("a", np.zeros((4, 2)))
    cases = [
        (SwitchingParams(durations=True), [ok, ScriptedDemonstration("b", np.zeros((0, 2)))],
         "'context': demonstration #1 has no events; durations need their lengths"),
        (SwitchingParams(nearest="fallback", cell=1.0), [ok, Bare("b")],
         "'context': demonstration #1 needs .events as a non-empty finite (T, D) array for nearest-event evidence"),
        (SwitchingParams(nearest="fallback", cell=1.0), [ok, Bare("b", np.zeros(4))],
         "demonstration #1 needs .events as a non-empty finite (T, D) array"),
        (SwitchingParams(nearest="fallback", cell=1.0), [ok, Bare("b", np.full((3, 2), np.nan))],
         "demonstration #1 needs .events as a non-empty finite (T, D) array"),
        (SwitchingParams(nearest="fallback", cell=1.0), [ok, Bare("b", np.zeros((3, 3)))],
         "'context': demonstrations of different dimensions [2, 3]"),
        (SwitchingParams(nearest="fallback"), [ok, ok],
         "'context': nearest-event evidence needs SwitchingParams(cell=...) or demonstrations with a layout"),
        (SwitchingParams(likelihood="discrete"), [ok],
         "'context': the discrete likelihood needs SwitchingParams(cell=...) or demonstrations with a layout"),
        (SwitchingParams(likelihood="discrete", cell=1.0), [ok, Bare("b")],
         "'context': demonstration #1 needs .events as a non-empty (T, D) array"),
        (SwitchingParams(likelihood="discrete", cell=1.0), [ok, Bare("b", np.zeros((0, 2)))],
         "'context': demonstration #1 needs .events as a non-empty (T, D) array"),
        (SwitchingParams(likelihood="discrete", cell=1.0), [ok, Bare("b", np.zeros(4))],
         "'context': demonstration #1 needs .events as a non-empty (T, D) array"),
        (SwitchingParams(nearest="fallback", cell=1.0, nearest_dims="observation"), [ok, Bare("b", np.ones((3, 2)))],
         "nearest_dims='observation' needs demonstrations with a layout whose n_action leaves an observation "
         "(got n_action None, 2 dimensions)"),
    ]
    for params, demos, message in cases:
        layer = SwitchingContextLayer(params).connect(MATCH, None)
        with pytest.raises(ValueError, match=re.escape(message)):
            layer.train(layer.new_state(), demos)


def test_durations_count_a_one_event_demonstration():
    demos = [ScriptedDemonstration("a", np.zeros((1, 2))), ScriptedDemonstration("b", np.zeros((5, 2)))]
    _, state = trained(SwitchingParams(durations=True, spread=0.3), demos)
    np.testing.assert_allclose(state.hazards, duration_hazards([[1], [5]], 0.3, ceiling=0.05))


def test_observation_dims_take_n_action_from_0_to_below_the_dimension():
    for n_action in (0, 1):
        _, state = nearest_state_with(Layout([0.5, 2.0], n_action))
        assert state.skip == n_action and state.widths.size == 2 - n_action
    for n_action in (2, -1, True, 1.0):
        with pytest.raises(ValueError, match=re.escape(f"(got n_action {n_action!r}, 2 dimensions)")):
            nearest_state_with(Layout([0.5, 2.0], n_action))


def nearest_state_with(layout):
    layer = SwitchingContextLayer(SwitchingParams(nearest="fallback", nearest_dims="observation")).connect(MATCH, None)
    state = layer.new_state()
    layer.train(state, places(layout))
    return layer, state


# ------------------------------------------------------------------------------ constructors


def test_the_switching_layer_keeps_what_it_is_given():
    layer = SwitchingContextLayer(SwitchingParams(), name="upper", period=3, below=MATCH, above=ABOVE,
                                  event_topic="me/event")
    assert (layer.name, layer.period, layer.below, layer.above, layer.event_topic) == (
        "upper", 3, MATCH, ABOVE, "me/event")


def test_the_recognition_layer_defaults_and_what_it_is_given():
    rec = RecognitionLayer()
    assert rec.params == SwitchingParams(sigma2=RECOGNITION_SIGMA2, durations=True, spread=0.1)
    assert rec.params.sigma2 == 0.2 and rec.params.durations is True and rec.params.spread == 0.1
    assert rec.name == "recognition" and rec.above is None and rec.period == 1
    named = RecognitionLayer(SwitchingParams(likelihood="discrete", cell=0.3), name="rec", match_topic="obs/match",
                             event_topic="me/event")
    assert named.name == "rec" and named.below.name == "obs/match" and named.event_topic == "me/event"
    assert {i.topic.name for i in named.inputs} == {"obs/match", "me/event"}
    with pytest.raises(ValueError, match=re.escape("'rec': a recognition layer reads every match and must run every "
                                                   "tick (period=1), got period=2")):
        RecognitionLayer(name="rec", period=2)


def test_the_recognition_layer_with_nearest_evidence_reads_its_event_topic():
    rec = RecognitionLayer(attrs.evolve(RecognitionLayer().params, nearest="fallback"), event_topic="me/event")
    assert [i.topic.name for i in rec.inputs] == ["observation/match", "me/event"]
