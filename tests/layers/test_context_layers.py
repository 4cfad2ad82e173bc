"""Context layers: contract, Bayes' rule, the responsibility predictor, switching speed."""

from __future__ import annotations

import numpy as np
import pytest

from hpsl.bus import Topic
from hpsl.layers import (BayesianContextLayer, ContextMatch, ContextParams, ObservationLayer, ObservationParams,
                         PSLContextLayer, PSLContextParams, Responsibility, context_sequences)
from hpsl.psl import bayes_responsibility
from hpsl.stack import Replay, Stack
from hpsl.testing import ScriptedDemonstration, check_contract, rotation_demonstrations, rotation_events

MATCH = Topic("observation/match", ContextMatch)
BELOW = Topic("context/responsibility", Responsibility)
ABOVE = Topic("top/responsibility", Responsibility)


def match_feed(tick):
    # ccw explains the events for 10 ticks, then cw does
    m = [1.0, 0.0] if tick < 10 else [0.0, 1.0]
    return {"observation/match": ContextMatch(tick=tick, source="observation", contexts=("ccw", "cw"), match=m),
            "top/responsibility": Responsibility(tick=tick, source="top", contexts=("cw", "ccw"), lam=[0.2, 0.8],
                                                 dominant="ccw", predicted_next="cw")}


def lam_feed(tick):
    lam = [0.9, 0.1] if tick < 30 else [0.1, 0.9]
    return {"context/responsibility": Responsibility(tick=tick, source="context", contexts=("ccw", "cw"), lam=lam)}


def test_bayesian_contract():
    layer = BayesianContextLayer().connect(MATCH, ABOVE)
    report = check_contract(layer, match_feed, demonstrations=rotation_demonstrations(), ticks=20)
    assert report.published == {"context/responsibility": 20}


@pytest.mark.parametrize("below, feed, period", [(MATCH, match_feed, 1), (BELOW, lam_feed, 5)])
def test_psl_context_contract(below, feed, period):
    layer = PSLContextLayer(period=period).connect(below, ABOVE if below is MATCH else None)
    demos = rotation_demonstrations() * 2  # ccw, cw, ccw, cw: the layer learns the alternation
    report = check_contract(layer, feed, demonstrations=demos, ticks=60)
    assert report.steps == 60 // period


def test_bayesian_step_is_bayes_rule_with_the_predicted_context_kept_alive():
    layer = BayesianContextLayer(ContextParams(sigma2=0.5, floor=0.01, top_down=0.25)).connect(MATCH, ABOVE)
    state = layer.new_state()
    layer.train(state, rotation_demonstrations())
    np.testing.assert_allclose(state.lam, [0.5, 0.5])
    out = layer.step(state, 0, match_feed(0))["context/responsibility"]
    # cw, predicted next from above, already has more than 0.25: plain Bayes
    np.testing.assert_allclose(out.lam, bayes_responsibility([0.5, 0.5], [1.0, 0.0], sigma2=0.5, floor=0.01))
    assert out.dominant == "ccw" and out.contexts == ("ccw", "cw") and out.predicted_next is None
    state.lam = np.array([0.95, 0.05])
    out = layer.step(state, 1, match_feed(1))["context/responsibility"]
    np.testing.assert_allclose(out.lam, bayes_responsibility([0.75, 0.25], [1.0, 0.0], sigma2=0.5, floor=0.01))
    # without a layer above, the same step is plain Bayes from (0.95, 0.05)
    alone = BayesianContextLayer(ContextParams(sigma2=0.5, floor=0.01)).connect(MATCH, None)
    s2 = alone.new_state()
    alone.train(s2, rotation_demonstrations())
    s2.lam = np.array([0.95, 0.05])
    out = alone.step(s2, 1, {"observation/match": match_feed(1)["observation/match"]})["context/responsibility"]
    np.testing.assert_allclose(out.lam, bayes_responsibility([0.95, 0.05], [1.0, 0.0], sigma2=0.5, floor=0.01))


def test_unknown_context_and_untrained_are_errors():
    layer = BayesianContextLayer().connect(MATCH, None)
    state = layer.new_state()
    with pytest.raises(ValueError, match="has no contexts"):
        layer.step(state, 0, {"observation/match": None})
    layer.train(state, rotation_demonstrations())
    bad = ContextMatch(tick=0, source="observation", contexts=("ccw", "up"), match=[1.0, 0.0])
    with pytest.raises(KeyError, match="names context 'up', unknown here"):
        layer.step(state, 0, {"observation/match": bad})
    with pytest.raises(ValueError, match="2 contexts but match has shape"):
        ContextMatch(tick=0, source="o", contexts=("a", "b"), match=[1.0])
    with pytest.raises(ValueError, match="bias must lie in"):
        PSLContextParams(bias=1.5)


def test_context_sequences_from_labels_and_step_labels():
    demos = rotation_demonstrations() * 2
    assert context_sequences(demos) == [["ccw", "cw", "ccw", "cw"]]
    events = np.zeros((6, 2))
    a, b, c = (ScriptedDemonstration(x, events, step_labels=(x,) * 6) for x in "abc")
    stepped = ScriptedDemonstration("a", events, step_labels=("a", "a", "b", "b", "c", "a"))
    # one-behavior demonstrations add nothing of their own; the label order is a sequence
    assert context_sequences([a, b, c]) == [["a", "b", "c"]]
    assert context_sequences([a, b, c, stepped]) == [["a", "b", "c", "a"], ["a", "b", "c", "a"]]
    # step labels naming no demonstrated context (a task's sub-skills) are not used
    task = ScriptedDemonstration("task", events, step_labels=("load", "load", "unload", "unload", "x", "x"))
    assert context_sequences([a, task]) == [["a", "task"]]


def test_psl_context_predicts_the_next_context_and_keeps_it_alive():
    layer = PSLContextLayer(PSLContextParams(bias=0.2)).connect(MATCH, None)
    state = layer.new_state()
    layer.train(state, rotation_demonstrations() * 2)
    assert state.contexts == ("ccw", "cw")
    outs = [layer.step(state, t, {"observation/match": match_feed(t)["observation/match"]})["psl-context/responsibility"]
            for t in range(40)]
    # after "ccw" was seen the layer expects "cw", and cw never drops below the bias share
    first = next(t for t, o in enumerate(outs) if o.predicted_next is not None)
    assert outs[first].dominant == "ccw" and outs[first].predicted_next == "cw"
    assert all(o.lam[1] >= 0.2 * np.exp(-1 / (2 * 5.0)) - 1e-12 for o in outs[first + 1:10])
    # after the switch: cw dominant, and the layer now expects ccw back
    assert outs[-1].dominant == "cw" and outs[-1].predicted_next == "ccw"
    assert tuple(state.symbols) == ("cw",)  # the history holds what the longest hypothesis needs


def switch_ticks(context_layer, learner="fuzzy", before=100, after=120):
    """Ticks after a ccw -> cw switch until the layer's dominant context is cw for good."""
    demos = rotation_demonstrations() * 2
    events = np.vstack([rotation_events(1, before), rotation_events(-1, after, phase=before % 8)])
    stack = Stack([ObservationLayer(ObservationParams(eps=0.3, learner=learner)), context_layer]).train(demos)
    dominant = stack.run(Replay(events), len(events)).dominant(stack.layers[1].name)
    assert dominant[5:before] == ["ccw"] * (before - 5)  # the right context before the switch
    return next(t for t in range(before, len(dominant)) if set(dominant[t:]) == {"cw"}) - before


@pytest.mark.parametrize("learner", ["fuzzy", "discrete"])
def test_the_right_context_wins_after_a_switch(learner):
    # Measured (2-core box, both learners): Bayesian 40 ticks, PSL context layer 22 ticks after
    # 100 ticks of ccw, with sigma2 = 5 and floor 1e-3 (Paper VII's settings).
    bayes = switch_ticks(BayesianContextLayer(), learner)
    psl = switch_ticks(PSLContextLayer(), learner)
    assert bayes == 40
    assert psl == 22
    # a sharper likelihood switches faster
    assert switch_ticks(BayesianContextLayer(ContextParams(sigma2=0.5)), learner) == 7


def test_third_layer_over_the_second_biases_it():
    demos = rotation_demonstrations() * 2
    events = np.vstack([rotation_events(1, 100), rotation_events(-1, 120, phase=100 % 8)])
    stack = Stack([ObservationLayer(ObservationParams(eps=0.3)), BayesianContextLayer(),
                   PSLContextLayer(period=10)]).train(demos)
    result = stack.run(Replay(events), len(events))
    top = result.responsibility["psl-context"]
    assert top.shape == (220, 2)
    # the top layer samples every 10 ticks: its output changes only at multiples of 10
    changes = np.nonzero(np.any(np.diff(top, axis=0) != 0, axis=1))[0] + 1
    assert len(changes) > 0 and np.all(changes % 10 == 0)
    # with the predictor above, layer 2 switches in 22 ticks instead of 40 alone (measured)
    dominant = result.dominant("context")
    assert next(t for t in range(100, 220) if set(dominant[t:]) == {"cw"}) - 100 == 22


def test_bad_parameters_are_refused_before_running():
    with pytest.raises(ValueError, match="max_length must be a positive int or None, got -1"):
        PSLContextParams(max_length=-1)
    with pytest.raises(ValueError, match="max_length"):
        PSLContextParams(max_length=True)
    assert PSLContextParams(max_length=3).max_length == 3
    # floor >= 1/K is known once training has named the K contexts: refused there, not at tick 0
    for top in (BayesianContextLayer(ContextParams(floor=0.6)), PSLContextLayer(PSLContextParams(floor=0.5))):
        stack = Stack([ObservationLayer(ObservationParams(eps=0.5)), top])
        with pytest.raises(ValueError, match=r"floor must be below 1/K = 0.5 for the K=2 contexts"):
            stack.train(rotation_demonstrations())
    # over another context layer the floor is not used, so it is not checked there
    Stack([ObservationLayer(ObservationParams(eps=0.5)), BayesianContextLayer(),
           PSLContextLayer(PSLContextParams(floor=0.5), period=5)]).train(rotation_demonstrations())


# --------------------------------------------------------------- the clamped context layer
def test_clamped_layer_publishes_the_commanded_responsibilities():
    from hpsl.layers import ClampedContextLayer

    layer = ClampedContextLayer(responsibilities={"cw": 3.0, "ccw": 1.0}).connect(MATCH, ABOVE)
    report = check_contract(layer, match_feed, demonstrations=rotation_demonstrations(), ticks=12)
    assert report.published == {"context/responsibility": 12}
    state = layer.new_state()
    layer.train(state, rotation_demonstrations())
    out = layer.step(state, 0, match_feed(0))["context/responsibility"]
    # the evidence (ccw explains the events) is ignored: λ is what was commanded
    np.testing.assert_allclose(out.lam, [0.25, 0.75])
    assert out.dominant == "cw"
    layer.set_responsibilities(state, {"ccw": 1.0})
    assert layer.step(state, 1, match_feed(1))["context/responsibility"].dominant == "ccw"


def test_clamped_layer_refuses_bad_commands():
    from hpsl.layers import ClampedContextLayer, ClampedParams

    with pytest.raises(ValueError, match="needs responsibilities"):
        ClampedContextLayer()
    for bad in ({}, {"cw": -1.0}, {"cw": float("nan")}, {"cw": 0.0}, {"": 1.0}, {"cw": True}):
        with pytest.raises(ValueError, match="responsibilities"):
            ClampedParams(responsibilities=bad)
    layer = ClampedContextLayer(responsibilities={"up": 1.0}).connect(MATCH, None)
    with pytest.raises(KeyError, match="the clamp names context 'up', unknown here"):
        layer.train(layer.new_state(), rotation_demonstrations())


@pytest.mark.parametrize("strategy", ["contexts", "paper7"])
def test_clamped_stack_predicts_the_commanded_direction(strategy, tmp_path):
    """The same library, the same events: what is predicted follows the clamp."""
    from hpsl.layers import ClampedContextLayer

    demos = rotation_demonstrations()
    params = ObservationParams(eps=0.5, alpha_hat=0.9, strategy=strategy)
    events = rotation_events(1, 12)  # the robot is walking counter-clockwise
    predicted = {}
    for c in ("ccw", "cw"):
        stack = Stack([ObservationLayer(params), ClampedContextLayer(responsibilities={c: 1.0})]).train(demos)
        stack.save(tmp_path / f"{c}.npz")
        stack = Stack.load(tmp_path / f"{c}.npz")  # registered: saved and loaded like any stack
        from hpsl.bus import MessageRecorder
        rec = MessageRecorder()
        stack.run(Replay(events), 12, sinks=[rec])
        predicted[c] = np.array([m.event for m in rec["observation/prediction"]])
    # from tick 1 on (at tick 0 no λ has been published yet, every context weighs the same):
    np.testing.assert_allclose(predicted["ccw"][1:-1], events[2:], atol=1e-12)  # ccw: the next point ahead
    back = rotation_events(1, 12, phase=-1)  # cw: the point behind the present one
    np.testing.assert_allclose(predicted["cw"][1:], back[1:], atol=1e-12)


def test_a_tie_is_undecided():
    from hpsl.layers import UNDECIDED, dominant_context

    assert dominant_context(("a", "b"), [0.5, 0.5]) == UNDECIDED
    assert dominant_context(("a", "b", "c"), [0.4, 0.4, 0.2]) == UNDECIDED
    assert dominant_context(("a", "b"), [0.4, 0.6]) == "b"
    assert dominant_context(("a",), [1.0]) == "a"


def test_switching_prior_instead_of_the_floor():
    from hpsl.psl import switching_responsibilities

    params = ContextParams(sigma2=0.5, stay=0.99)
    layer = BayesianContextLayer(params).connect(MATCH, None)
    state = layer.new_state()
    layer.train(state, rotation_demonstrations())
    lams = []
    for tick in range(30):
        m = match_feed(tick)["observation/match"]
        lams.append(layer.step(state, tick, {"observation/match": m})["context/responsibility"].lam)
    like = np.exp(-(1.0 - np.array([[1.0, 0.0]] * 10 + [[0.0, 1.0]] * 20)) ** 2 / (2 * 0.5))
    np.testing.assert_allclose(lams, switching_responsibilities(like, stay=0.99), rtol=1e-12)
    # the losing context sits where the evidence puts it, far below the floor's ~10x floor level
    assert lams[9][1] < 0.02 and lams[-1][0] < 0.02
    for bad in (0.0, 1.0, 1.5, True):
        with pytest.raises(ValueError, match="stay must be"):
            ContextParams(stay=bad)
