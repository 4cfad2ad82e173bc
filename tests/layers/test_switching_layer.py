"""The switching context layer over fuzzy and over discrete likelihoods (issue 9)."""

from __future__ import annotations

import numpy as np
import pytest

from hpsl.bus import Topic
from hpsl.layers import (BayesianContextLayer, ContextMatch, ContextParams, ObservationLayer, ObservationParams,
                         RobotEvent, SwitchingContextLayer, SwitchingParams)
from hpsl.psl import ArbitratedPSL, switching_responsibilities
from hpsl.stack import Replay, Stack
from hpsl.testing import ScriptedDemonstration, check_contract, rotation_demonstrations, rotation_events

MATCH = Topic("observation/match", ContextMatch)


def feed(tick):
    k = tick if tick < 10 else 18 - tick  # ccw for 10 ticks, then back the other way
    ev = rotation_events(1, 1, phase=k % 8)[0]
    m = [1.0, 0.0] if tick < 10 else [0.0, 1.0]
    return {"observation/match": ContextMatch(tick=tick, source="observation", contexts=("ccw", "cw"), match=m),
            "robot/event": RobotEvent(tick=tick, source="robot", event=ev, time=float(tick))}


@pytest.mark.parametrize("likelihood", ["fuzzy", "discrete"])
def test_contract(likelihood):
    layer = SwitchingContextLayer(SwitchingParams(likelihood=likelihood, cell=0.3)).connect(MATCH, None)
    wanted = {i.topic.name for i in layer.inputs}
    assert ("robot/event" in wanted) == (likelihood == "discrete")
    report = check_contract(layer, lambda t: {k: v for k, v in feed(t).items() if k in wanted},
                            demonstrations=rotation_demonstrations(), ticks=20)
    assert report.published == {"context/responsibility": 20}


def test_fuzzy_form_is_the_bayesian_layer_with_a_switching_prior():
    a = SwitchingContextLayer(SwitchingParams(sigma2=0.5, stay=0.99)).connect(MATCH, None)
    b = BayesianContextLayer(ContextParams(sigma2=0.5, stay=0.99)).connect(MATCH, None)
    sa, sb = a.new_state(), b.new_state()
    a.train(sa, rotation_demonstrations())
    b.train(sb, rotation_demonstrations())
    for t in range(30):
        m = {"observation/match": feed(t)["observation/match"]}
        la = a.step(sa, t, m)["context/responsibility"].lam
        lb = b.step(sb, t, m)["context/responsibility"].lam
        np.testing.assert_allclose(la, lb, rtol=1e-12)


def test_discrete_form_uses_each_contexts_predictive_probability():
    params = SwitchingParams(likelihood="discrete", cell=0.3, stay=0.95, order=1, strength=2.0)
    layer = SwitchingContextLayer(params).connect(MATCH, None)
    state = layer.new_state()
    demos = rotation_demonstrations()
    layer.train(state, demos)
    # the same likelihoods by hand: one ArbitratedPSL per context over the quantised events
    sym = [[tuple(int(v) for v in np.rint(e / 0.3)) for e in d.events] for d in demos]
    libs = []
    for s in sym:
        lib = ArbitratedPSL(eager=1, max_length=1)
        lib.learn_many([s])
        libs.append(lib)
    alphabet = len({x for s in sym for x in s}) + 1
    stream = [tuple(int(v) for v in np.rint(feed(t)["robot/event"].event / 0.3)) for t in range(30)]
    like = np.empty((30, 2))
    for t in range(30):
        for c, (lib, s) in enumerate(zip(libs, sym)):
            base = (s.count(stream[t]) + 2.0 / alphabet) / (len(s) + 2.0)
            like[t, c] = lib.probability(stream[max(0, t - 1):t], stream[t], strength=2.0, alphabet=alphabet, base=base)
    want = switching_responsibilities(like, stay=0.95)
    got = [layer.step(state, t, feed(t))["context/responsibility"].lam for t in range(30)]
    np.testing.assert_allclose(got, want, rtol=1e-12)
    assert np.argmax(got[9]) == 0 and np.argmax(got[-1]) == 1


def switch_ticks(context_layer, learner, before=100, after=120):
    demos = rotation_demonstrations() * 2
    events = np.vstack([rotation_events(1, before), rotation_events(-1, after, phase=before % 8)])
    stack = Stack([ObservationLayer(ObservationParams(eps=0.3, learner=learner)), context_layer]).train(demos)
    dominant = stack.run(Replay(events), len(events)).dominant("context")
    assert dominant[5:before] == ["ccw"] * (before - 5)
    return next(t for t in range(before, len(dominant)) if set(dominant[t:]) == {"cw"}) - before, stack


@pytest.mark.parametrize("learner", ["fuzzy", "discrete"])
def test_in_a_stack_over_either_observation_learner(learner, tmp_path):
    # Measured (both observation learners): the discrete likelihood follows a ccw -> cw switch
    # after 5 ticks; the fuzzy one (sigma2 = 5 as in Paper VII, stay 0.999) and the Bayesian layer
    # with Paper VII's floor after 40.
    fast, stack = switch_ticks(SwitchingContextLayer(SwitchingParams(likelihood="discrete", cell=0.3)), learner)
    slow, _ = switch_ticks(SwitchingContextLayer(SwitchingParams()), learner)
    floor, _ = switch_ticks(BayesianContextLayer(), learner)
    assert fast <= 5 < slow <= floor
    path = tmp_path / "stack.npz"
    stack.save(path)
    again = Stack.load(path)
    events = np.vstack([rotation_events(1, 30), rotation_events(-1, 30, phase=30 % 8)])
    np.testing.assert_array_equal(stack.run(Replay(events), 60).responsibility["context"],
                                  again.run(Replay(events), 60).responsibility["context"])


def test_bad_parameters_and_data_are_refused():
    for kwargs, message in (({"likelihood": "hmm"}, "likelihood"), ({"stay": 1.0}, "stay"), ({"order": 0}, "order"),
                            ({"cell": -1.0}, "cell"), ({"temper": 0.0}, "temper"), ({"sigma2": 0.0}, "sigma2")):
        with pytest.raises(ValueError, match=message):
            SwitchingParams(**kwargs)
    layer = SwitchingContextLayer(SwitchingParams(likelihood="discrete")).connect(MATCH, None)
    with pytest.raises(ValueError, match="cell=..."):
        layer.train(layer.new_state(), rotation_demonstrations())  # no cell, no layout
    mixed = [ScriptedDemonstration("a", np.zeros((5, 2))), ScriptedDemonstration("b", np.zeros((5, 3)))]
    layer = SwitchingContextLayer(SwitchingParams(likelihood="discrete", cell=1.0)).connect(MATCH, None)
    with pytest.raises(ValueError, match="different dimensions"):
        layer.train(layer.new_state(), mixed)


def test_durations_form_is_the_segment_filter_tick_by_tick():
    from hpsl.psl import duration_hazards, segment_responsibilities

    layer = SwitchingContextLayer(SwitchingParams(sigma2=0.5, durations=True, spread=0.2)).connect(MATCH, None)
    state = layer.new_state()
    demos = rotation_demonstrations()
    layer.train(state, demos)
    np.testing.assert_allclose(state.hazards, duration_hazards([[40], [40]], 0.2, ceiling=0.05))
    rng = np.random.default_rng(3)
    matches = np.clip(np.vstack([rng.normal([0.8, 0.2], 0.2, (25, 2)), rng.normal([0.2, 0.8], 0.2, (35, 2))]), 0, 1)
    got = [layer.step(state, t, {"observation/match": ContextMatch(tick=t, source="observation", contexts=("ccw", "cw"),
                                                                   match=m)})["context/responsibility"].lam
           for t, m in enumerate(matches)]
    like = np.exp(-(1.0 - matches) ** 2 / (2 * 0.5))
    np.testing.assert_allclose(got, segment_responsibilities(like, state.hazards), rtol=1e-12)
    assert np.argmax(got[20]) == 0 and np.argmax(got[-1]) == 1
    with pytest.raises(ValueError, match="durations"):
        SwitchingParams(durations=1)


def control_and_recognition(events, recognizer=None):
    from hpsl.layers import RecognitionLayer

    layers = [ObservationLayer(ObservationParams(eps=0.3)), BayesianContextLayer(ContextParams(stay=0.999))]
    if recognizer is not None:
        layers.append(recognizer if isinstance(recognizer, RecognitionLayer) else RecognitionLayer())
    stack = Stack(layers).train(rotation_demonstrations() * 2)
    return stack, stack.run(Replay(events), len(events))


def test_recognition_layer_reports_and_steers_nothing(tmp_path):
    from hpsl.layers import RecognitionLayer

    events = np.vstack([rotation_events(1, 60), rotation_events(-1, 80, phase=60 % 8)])
    _, alone = control_and_recognition(events)
    stack, both = control_and_recognition(events, recognizer=True)
    assert [n.name for n in stack.layers] == ["observation", "context", "recognition"]
    assert stack.layers[1].above is None  # the context layer does not read the recognition layer
    np.testing.assert_array_equal(alone.responsibility["context"], both.responsibility["context"])
    np.testing.assert_array_equal(alone.trust, both.trust)
    # the recognition layer (sigma2 0.2, explicit durations) reads the same matches: it follows sooner
    dom_c, dom_r = both.dominant("context"), both.dominant("recognition")
    lag = {name: next(t for t in range(60, len(d)) if set(d[t:]) == {"cw"}) - 60
           for name, d in (("context", dom_c), ("recognition", dom_r))}
    assert lag["recognition"] < lag["context"]
    path = tmp_path / "stack.npz"
    stack.save(path)
    again = Stack.load(path)
    np.testing.assert_array_equal(again.run(Replay(events), len(events)).responsibility["recognition"],
                                  both.responsibility["recognition"])
    with pytest.raises(ValueError, match="period"):
        RecognitionLayer(period=2)
    with pytest.raises(ValueError, match="match_topic"):
        RecognitionLayer(match_topic="")


def test_recognition_layer_with_durations_saves_its_hazards(tmp_path):
    from hpsl.layers import RecognitionLayer

    events = np.vstack([rotation_events(1, 60), rotation_events(-1, 80, phase=60 % 8)])
    stack, res = control_and_recognition(events, RecognitionLayer(SwitchingParams(sigma2=0.5, durations=True)))
    assert stack.state("recognition").hazards.shape[0] == 2
    path = tmp_path / "stack.npz"
    stack.save(path)
    again = Stack.load(path)
    np.testing.assert_array_equal(again.state("recognition").hazards, stack.state("recognition").hazards)
    np.testing.assert_array_equal(again.run(Replay(events), len(events)).responsibility["recognition"],
                                  res.responsibility["recognition"])
    assert res.dominant("recognition")[-1] == "cw"
