"""Nearest-event evidence of the switching / recognition layer (issue 9, the apartment tour)."""

from __future__ import annotations

import attrs
import numpy as np
import pytest

from hpsl.bus import Topic
from hpsl.layers import (BayesianContextLayer, ContextMatch, ContextParams, ObservationLayer, ObservationParams,
                         RecognitionLayer, RobotEvent, SwitchingContextLayer, SwitchingParams)
from hpsl.stack import Replay, Stack
from hpsl.testing import ScriptedDemonstration, check_contract, rotation_demonstrations, rotation_events

MATCH = Topic("observation/match", ContextMatch)
WIDTHS = np.array([0.5, 2.0])


def two_places() -> list[ScriptedDemonstration]:
    """Context "west" lives near x = 0, "east" near x = 4 (a second dimension of noise)."""
    rng = np.random.default_rng(0)
    return [ScriptedDemonstration("west", np.column_stack([rng.normal(0.0, 0.2, 30), rng.normal(0.0, 1.0, 30)])),
            ScriptedDemonstration("east", np.column_stack([rng.normal(4.0, 0.2, 30), rng.normal(0.0, 1.0, 30)]))]


def inputs(tick, event, match):
    return {"observation/match": ContextMatch(tick=tick, source="observation", contexts=("west", "east"), match=match),
            "robot/event": RobotEvent(tick=tick, source="robot", event=np.asarray(event, float), time=float(tick))}


def trained(params):
    layer = SwitchingContextLayer(attrs.evolve(params, cell=tuple(WIDTHS))).connect(MATCH, None)
    state = layer.new_state()
    layer.train(state, two_places())
    return layer, state


def test_nearest_membership_is_the_unfloored_mean_cone_of_the_nearest_event():
    _, state = trained(SwitchingParams(nearest="fallback"))
    demos = two_places()
    rng = np.random.default_rng(1)
    for event in rng.uniform([-1, -2], [5, 2], (25, 2)):
        want = [max(0.0, 1.0 - np.min(np.mean(np.abs(d.events - event) / WIDTHS, axis=1))) for d in demos]
        np.testing.assert_allclose(state.nearest_membership(event), want, rtol=1e-12, atol=1e-12)
    # a demonstrated event itself is a full member of its own context
    assert state.nearest_membership(demos[1].events[7])[1] == pytest.approx(1.0)


def test_fallback_weighs_only_the_ticks_without_any_match():
    s2, ns2 = 0.5, 0.02
    layer, state = trained(SwitchingParams(sigma2=s2, stay=0.99, nearest="fallback", nearest_sigma2=ns2))
    plain, pstate = trained(SwitchingParams(sigma2=s2, stay=0.99))
    east = np.array([4.0, 0.3])
    # ticks with a match: the nearest events are not consulted, the layer is the plain one
    for t in range(5):
        got = layer.step(state, t, inputs(t, east, [0.7, 0.2]))["context/responsibility"].lam
        want = plain.step(pstate, t, inputs(t, east, [0.7, 0.2]))["context/responsibility"].lam
        np.testing.assert_array_equal(got, want)
    assert np.argmax(got) == 0
    # no context matches: the plain layer holds what it had, the fallback follows the events to "east"
    for t in range(5, 15):
        got = layer.step(state, t, inputs(t, east, [0.0, 0.0]))["context/responsibility"].lam
        held = plain.step(pstate, t, inputs(t, east, [0.0, 0.0]))["context/responsibility"].lam
    assert np.argmax(held) == 0 and np.argmax(got) == 1
    # one tick by hand: the switching step on the nearest-event likelihood
    from hpsl.psl import switching_responsibilities

    before = state.lam.copy()
    m = state.nearest_membership(east)
    want = switching_responsibilities(np.exp(-(1 - m) ** 2 / (2 * ns2))[None, :], stay=0.99, prior=before)[0]
    got = layer.step(state, 15, inputs(15, east, [0.0, 0.0]))["context/responsibility"].lam
    np.testing.assert_allclose(got, want, rtol=1e-12)


def test_always_multiplies_the_nearest_likelihood_into_every_tick():
    from hpsl.psl import switching_responsibilities

    layer, state = trained(SwitchingParams(sigma2=0.5, stay=0.99, nearest="always", nearest_sigma2=0.05))
    rng = np.random.default_rng(2)
    events = rng.uniform([-1, -1], [5, 1], (20, 2))
    matches = rng.uniform(0, 1, (20, 2))
    like = np.array([np.exp(-(1 - m) ** 2 / (2 * 0.5)) * np.exp(-(1 - state.nearest_membership(e)) ** 2 / (2 * 0.05))
                     for e, m in zip(events, matches)])
    got = [layer.step(state, t, inputs(t, e, m))["context/responsibility"].lam
           for t, (e, m) in enumerate(zip(events, matches))]
    np.testing.assert_allclose(got, switching_responsibilities(like, stay=0.99), rtol=1e-12)


@pytest.mark.parametrize("nearest", ["off", "fallback"])
def test_contract_reads_the_events_only_with_nearest_evidence(nearest):
    layer = SwitchingContextLayer(SwitchingParams(nearest=nearest, cell=0.3)).connect(MATCH, None)
    wanted = {i.topic.name for i in layer.inputs}
    assert ("robot/event" in wanted) == (nearest != "off")

    def feed(t):
        ev = rotation_events(1, 1, phase=t % 8)[0]
        m = [1.0, 0.0] if t % 3 else [0.0, 0.0]
        return {k: v for k, v in {
            "observation/match": ContextMatch(tick=t, source="observation", contexts=("ccw", "cw"), match=m),
            "robot/event": RobotEvent(tick=t, source="robot", event=ev, time=float(t))}.items() if k in wanted}

    report = check_contract(layer, feed, demonstrations=rotation_demonstrations(), ticks=20)
    assert report.published == {"context/responsibility": 20}


def test_bad_parameters_and_saved_events_are_refused():
    for kwargs, message in (({"nearest": "knn"}, "nearest"), ({"nearest_sigma2": 0.0}, "nearest_sigma2"),
                            ({"likelihood": "discrete", "nearest": "fallback"}, "likelihood='fuzzy'")):
        with pytest.raises(ValueError, match=message):
            SwitchingParams(**kwargs)
    layer = SwitchingContextLayer(SwitchingParams(nearest="fallback")).connect(MATCH, None)
    with pytest.raises(ValueError, match="cell=..."):
        layer.train(layer.new_state(), two_places())  # no cell, no layout: no widths
    _, state = trained(SwitchingParams(nearest="fallback"))
    meta, arrays = state.learned()
    assert sorted(k for k in arrays if k.startswith("nearest")) == ["nearest0", "nearest1", "nearest_widths"]
    for key, bad in (("nearest1", np.zeros((4, 3))), ("nearest0", np.full((2, 2), np.nan)),
                     ("nearest_widths", np.array([1.0, -1.0]))):
        with pytest.raises(ValueError, match=key):
            state.restore(meta, {**arrays, key: bad})


def test_recognition_layer_with_nearest_evidence_saves_and_steers_nothing(tmp_path):
    # the recognition layer reads the events beside the hierarchy: control is the same without it
    events = np.vstack([rotation_events(1, 40), rotation_events(-1, 60, phase=40 % 8)])
    recognizer = RecognitionLayer(SwitchingParams(sigma2=0.2, durations=True, nearest="fallback", cell=0.3))
    base = [ObservationLayer(ObservationParams(eps=0.3)), BayesianContextLayer(ContextParams(stay=0.999))]
    alone = Stack(base).train(rotation_demonstrations() * 2).run(Replay(events), len(events))
    stack = Stack(base + [recognizer]).train(rotation_demonstrations() * 2)
    res = stack.run(Replay(events), len(events))
    np.testing.assert_array_equal(alone.responsibility["context"], res.responsibility["context"])
    np.testing.assert_array_equal(alone.trust, res.trust)
    path = tmp_path / "stack.npz"
    stack.save(path)
    again = Stack.load(path)
    for c in ("ccw", "cw"):
        np.testing.assert_array_equal(again.state("recognition").demonstrated[c], stack.state("recognition").demonstrated[c])
    np.testing.assert_array_equal(again.run(Replay(events), len(events)).responsibility["recognition"],
                                  res.responsibility["recognition"])


def test_observation_dims_leave_the_action_out():
    from hpsl.robots.base import EventLayout

    layout = EventLayout(names=("v", "x", "y"), units=("m/s", "m", "m"), n_action=1, eps=(0.1, 0.5, 2.0))
    demos = [ScriptedDemonstration(d.label, np.column_stack([np.full(len(d.events), 0.4), d.events]), layout=layout)
             for d in two_places()]
    layer = SwitchingContextLayer(SwitchingParams(nearest="fallback", nearest_dims="observation")).connect(MATCH, None)
    state = layer.new_state()
    layer.train(state, demos)
    every = SwitchingContextLayer(SwitchingParams(nearest="fallback")).connect(MATCH, None)
    all_state = every.new_state()
    every.train(all_state, demos)
    slow, fast = np.array([0.4, 4.0, 0.1]), np.array([0.1, 4.0, 0.1])  # driving at another speed
    np.testing.assert_array_equal(state.nearest_membership(slow), state.nearest_membership(fast))
    assert all_state.nearest_membership(fast)[1] < all_state.nearest_membership(slow)[1] - 0.9
    np.testing.assert_allclose(state.nearest_membership(fast),
                               trained(SwitchingParams(nearest="fallback"))[1].nearest_membership(fast[1:]), rtol=1e-12)
    meta, arrays = state.learned()
    assert meta["nearest_skip"] == 1 and arrays["nearest_widths"].tolist() == [0.5, 2.0]
    with pytest.raises(ValueError, match="dimension 3"):
        state.nearest_membership(fast[1:])
    bare = SwitchingContextLayer(SwitchingParams(nearest="fallback", nearest_dims="observation", cell=1.0))
    with pytest.raises(ValueError, match="n_action"):  # widths given, but no layout to tell the action
        bare.connect(MATCH, None).train(bare.new_state(), [ScriptedDemonstration(d.label, d.events) for d in demos])


# ---------------------------------------------------------------- rules a mutation run found unguarded
def test_a_batch_of_events_gives_one_row_each():
    _, state = trained(SwitchingParams(nearest="fallback"))
    batch = np.random.default_rng(2).uniform([-1, -2], [5, 2], (7, 2))  # 7 events of dimension 2
    got = state.nearest_membership(batch)
    assert got.shape == (7, 2)
    np.testing.assert_array_equal(got, [state.nearest_membership(e) for e in batch])
    with pytest.raises(ValueError, match="dimension 2"):
        state.nearest_membership(batch[None])


def test_nearest_needs_learned_events_and_widths_with_a_clear_message():
    _, off = trained(SwitchingParams())
    with pytest.raises(ValueError, match="no demonstrated events were learned"):
        off.nearest_membership([0.0, 0.0])
    layer = SwitchingContextLayer(SwitchingParams(nearest="fallback")).connect(MATCH, None)

    class Bare:  # a duck-typed demonstration without a layout attribute
        label, events = "west", np.zeros((3, 2))

    no_eps = attrs.make_class("NoEps", {"eps": attrs.field(default=None)})()
    for demos in ([Bare()], [ScriptedDemonstration("west", np.zeros((3, 2)), layout=no_eps)],
                  [ScriptedDemonstration("west", np.zeros((3, 2)), layout=object())]):
        with pytest.raises(ValueError, match=r"cell=\.\.\.\) or demonstrations with a layout \(its eps are the widths\)"):
            layer.train(layer.new_state(), demos)
