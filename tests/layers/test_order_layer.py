"""The order layer: routines learned, recognized by history, performed when clamped; stacks of any depth."""

from __future__ import annotations

import numpy as np
import pytest

from hpsl.bus import Topic
from hpsl.layers import (BayesianContextLayer, ContextMatch, ContextParams, ObservationLayer, ObservationParams,
                         OrderLayer, OrderParams, PSLContextLayer, Responsibility, RobotEvent, RunInfo,
                         split_composites)
from hpsl.layers.order import composite_steps
from hpsl.robots import EventLayout
from hpsl.stack import Replay, Stack
from hpsl.testing import ScriptedDemonstration, check_contract, rotation_events

BELOW = Topic("context/responsibility", Responsibility)
MATCH = Topic("observation/match", ContextMatch)
BEHAVIORS = ("a", "b", "c")
LAYOUT = EventLayout(names=("v", "x"), units=("m/s", "m"), n_action=1, eps=(0.1, 0.1))


def demo(label, steps=None, n=6, moving=1.0):
    events = np.column_stack([np.full(n, moving), np.arange(n, dtype=float)])
    return ScriptedDemonstration(label, events, layout=LAYOUT, rate=10.0,
                                 step_labels=None if steps is None else tuple(steps))


def routines():
    """Singles a, b, c; routine R1 = a -> b -> c (twice), R2 = a -> c: they share their first behavior."""
    singles = [demo(x, [x] * 6) for x in BEHAVIORS]
    r1 = demo("R1", ["a", "a", "b", "b", "c", "c"])
    r2 = demo("R2", ["a", "a", "a", "c", "c", "c"])
    return singles + [r1, r1, r2]


def trained(**params):
    layer = OrderLayer(OrderParams(**params)).connect(BELOW, None)
    state = layer.new_state(0)
    layer.train(state, routines())
    layer.start(state, RunInfo(layout=LAYOUT))
    return layer, state


def lam(dominant):
    values = [0.9 if c == dominant else 0.05 for c in BEHAVIORS]
    return Responsibility(tick=0, source="context", contexts=BEHAVIORS, lam=values)


def step(layer, state, tick, dominant=None, action=1.0):
    inputs = {BELOW.name: None if dominant is None else attrs_tick(lam(dominant), tick),
              "robot/event": RobotEvent(tick=tick, source="robot", event=[action, 0.0], time=tick / 10)}
    return layer.step(state, tick, inputs)[layer.up_topic.name]


def attrs_tick(msg, tick):
    import attrs

    return attrs.evolve(msg, tick=tick)


def test_a_routine_is_a_demonstration_of_several_behaviors_under_its_own_label():
    assert composite_steps(demo("R", ["a", "a", "b"])) == ["a", "b"]
    assert composite_steps(demo("a", ["a", "a", "b"])) is None  # its label is one of its steps: a behavior
    assert composite_steps(demo("a", ["a"] * 6)) is None and composite_steps(demo("a")) is None
    pieces = split_composites(routines())
    assert [d.label for d in pieces] == ["a", "b", "c", "a", "b", "c", "a", "b", "c", "a", "c"]
    assert [len(d.events) for d in pieces[3:6]] == [2, 2, 2] and pieces[3].step_labels == ("a", "a")
    assert np.array_equal(pieces[-1].events, routines()[-1].events[3:])


def test_training_learns_each_routine_and_refuses_what_it_cannot_use():
    layer, state = trained()
    assert state.contexts == ("R1", "R2") and state.behaviors == BEHAVIORS
    assert state.firsts == {"R1": ("a",), "R2": ("a",)}
    assert state.efforts["R1"] == {"a": 2.0, "b": 2.0, "c": 2.0} and state.efforts["R2"]["a"] == 3.0
    fresh = layer.new_state(0)
    with pytest.raises(ValueError, match="learns routines"):
        layer.train(fresh, [demo(x, [x] * 6) for x in BEHAVIORS])
    with pytest.raises(ValueError, match=r"clamp 'R3' is not a routine \(have \['R1', 'R2'\]\)"):
        OrderLayer(OrderParams(clamp="R3")).connect(BELOW, None).train(fresh, routines())
    with pytest.raises(ValueError, match="dominance must lie in"):
        OrderParams(dominance=1.5)
    with pytest.raises(ValueError, match="overdue must be None or a finite number > 0"):
        OrderParams(overdue=0)


def test_history_tells_routines_with_the_same_beginning_apart():
    layer, state = trained()
    out = step(layer, state, 0)
    assert out.expected_dict() == {"a": 1.0}  # before any event: the routines' first behavior
    out = step(layer, state, 1, "a")
    assert np.allclose(out.lam, [0.5, 0.5]) and state.events == 1
    assert out.expected_dict() == pytest.approx({"a": 0.5, "b": 0.25, "c": 0.25})
    out = step(layer, state, 2, "a")  # no change below: no event
    assert state.events == 1
    out = step(layer, state, 3, "c")  # R2 predicted c after a, R1 predicted b
    assert state.events == 2 and out.lam[1] > 0.9 and out.dominant == "R2"
    layer2, state2 = trained()
    for t, b in enumerate(["a", "b"]):
        out = step(layer2, state2, t, b)
    assert out.dominant == "R1" and out.predicted_next == "c"


def test_a_clamped_routine_is_performed_in_order_and_its_behaviors_end_by_standing_still():
    layer, state = trained(clamp="R1", still_ticks=3, overdue=None)
    out = step(layer, state, 0)
    assert np.array_equal(out.lam, [1.0, 0.0]) and out.expected_dict() == {"a": 1.0}
    out = step(layer, state, 1, "a", action=0.0)
    assert out.predicted_next == "b" and out.expected_dict() == {"a": 0.5, "b": 0.5}
    for t in range(2, 5):  # standing still for 3 ticks ...
        out = step(layer, state, t, "a", action=0.0)
    assert out.expected_dict() == {"a": 0.5, "b": 0.5}  # ... before it moved is no end
    out = step(layer, state, 5, "a", action=1.0)
    begun = []
    for t in range(6, 9):
        out = step(layer, state, t, "a", action=0.0)
        begun.append(out.begins)
    assert state.done and out.expected_dict() == {"a": 0.0, "b": 1.0}
    assert begun == [False, False, True]  # the tick it is done: the next behavior begins
    assert not step(layer, state, 9, "a", action=0.0).begins  # once
    out = step(layer, state, 10, "b")
    assert not state.done and out.expected_dict() == {"b": 0.5, "c": 0.5}
    out = step(layer, state, 11, "c")
    assert out.predicted_next is None and out.expected_dict() == {"c": 1.0}  # the routine's end
    layer.clamp(state, "R2")
    assert np.array_equal(state.lam, [0.0, 1.0])
    with pytest.raises(KeyError, match="no routine 'R9'"):
        layer.clamp(state, "R9")


def test_a_behavior_is_overdue_once_its_motion_passes_the_demonstrated():
    layer, state = trained(clamp="R1", overdue=1.5)
    step(layer, state, 0, "a")  # most motion a demonstration of a needed in R1: 2
    step(layer, state, 1, "a")
    assert not state.done
    step(layer, state, 2, "a")
    assert state.done and state.motion == 3.0


def test_the_layer_honours_the_contract():
    layer = OrderLayer().connect(BELOW, None)

    def feed(tick):
        dominant = "a" if tick < 8 else ("b" if tick < 14 else "c")
        return {BELOW.name: attrs_tick(lam(dominant), tick),
                "robot/event": RobotEvent(tick=tick, source="robot", event=[float(tick % 3 != 0), 0.0], time=0.0)}

    report = check_contract(layer, feed, demonstrations=routines(), info=RunInfo(layout=LAYOUT), ticks=20)
    assert report.published == {"order/responsibility": 20}


def test_it_goes_over_a_context_layer_only():
    from hpsl.bus import WiringTypeError

    with pytest.raises(WiringTypeError, match="goes over a context layer"):
        OrderLayer().connect(MATCH, None)


def test_the_bayesian_context_layer_weighs_its_prior_by_the_expectation_from_above():
    above = Topic("order/responsibility", Responsibility)
    layer = BayesianContextLayer(ContextParams(stay=0.999)).connect(MATCH, above)
    state = layer.new_state(0)
    layer.train(state, [demo(x, [x] * 6) for x in BEHAVIORS])
    match = ContextMatch(tick=0, source="observation", contexts=BEHAVIORS, match=[0.5, 0.5, 0.5])
    told = Responsibility(tick=0, source="order", contexts=("R1",), lam=[1.0], expected={"b": 1.0})
    out = layer.step(state, 0, {MATCH.name: match, above.name: told})[layer.up_topic.name]
    assert out.lam[1] > 0.95 and out.dominant == "b"
    free = layer.new_state(0)
    layer.train(free, [demo(x, [x] * 6) for x in BEHAVIORS])
    untold = layer.step(free, 0, {MATCH.name: match, above.name: None})[layer.up_topic.name]
    assert np.allclose(untold.lam, 1 / 3)
    with pytest.raises(ValueError, match="expected must map contexts to finite weights"):
        Responsibility(tick=0, source="order", contexts=("R1",), lam=[1.0], expected={"b": -1.0})


def rotation_routine_demos():
    ccw, cw = rotation_events(1, 24), rotation_events(-1, 24)
    singles = [ScriptedDemonstration("ccw", ccw, step_labels=("ccw",) * 24),
               ScriptedDemonstration("cw", cw, step_labels=("cw",) * 24)]
    both = ScriptedDemonstration("turns", np.vstack([ccw, cw]), step_labels=("ccw",) * 24 + ("cw",) * 24)
    return singles + [both]


@pytest.mark.parametrize("depth", [3, 4])
def test_stacks_of_depth_three_and_four_compose_train_save_load_and_run(tmp_path, depth):
    layers = [ObservationLayer(ObservationParams(eps=0.3)), BayesianContextLayer(ContextParams(sigma2=0.1))]
    if depth == 4:
        layers.append(PSLContextLayer(period=1))
    layers.append(OrderLayer(OrderParams(clamp="turns")))
    stack = Stack(layers).train(rotation_routine_demos())
    assert len(stack.layers) == depth
    # the routine went to the order layer whole: the layers below know the behaviors
    assert stack.state("observation").backend.contexts == ("ccw", "cw")
    assert stack.state("context").contexts == ("ccw", "cw")
    assert stack.state("order").contexts == ("turns",)
    stack.save(tmp_path / "stack.npz")
    again = Stack.load(tmp_path / "stack.npz")
    events = np.vstack([rotation_events(1, 24), rotation_events(-1, 24)])
    a = again.run(Replay(events), ticks=48, seed=1)
    b = stack.run(Replay(events), ticks=48, seed=1)
    assert np.array_equal(a.responsibility["context"], b.responsibility["context"])
    assert set(a.responsibility) == {layer.name for layer in stack.layers[1:]}
    dominant = a.dominant("context")
    assert dominant[10] == "ccw" and dominant[-1] == "cw"
    assert again.state("order").events == 2


def test_reconfigured_keeps_what_was_learned_and_refuses_another_kind():
    stack = Stack([ObservationLayer(ObservationParams(eps=0.3)), BayesianContextLayer(),
                   OrderLayer()]).train(rotation_routine_demos())
    clamped = stack.reconfigured("order", OrderLayer(OrderParams(clamp="turns")))
    assert clamped["order"].params.clamp == "turns" and stack["order"].params.clamp is None
    assert clamped.state("observation").learned()[0] == stack.state("observation").learned()[0]
    events = np.vstack([rotation_events(1, 24), rotation_events(-1, 24)])
    res = clamped.run(Replay(events), ticks=48, seed=0)
    assert np.array_equal(res.responsibility["order"][-1], [1.0])
    with pytest.raises(TypeError, match="reconfigure it with one"):
        stack.reconfigured("order", PSLContextLayer())


def test_a_beginning_behavior_restarts_the_observation_history_with_the_marker():
    from hpsl.layers.observation import START_MARKER

    prior = Topic("context/responsibility", Responsibility)
    layer = ObservationLayer(ObservationParams(eps=0.3, start_marker=True)).connect(
        Topic("robot/event", RobotEvent), prior)
    state = layer.new_state(0)
    layer.train(state, [ScriptedDemonstration("ccw", rotation_events(1, 24)),
                        ScriptedDemonstration("cw", rotation_events(-1, 24))])
    layer.start(state, RunInfo())
    events = rotation_events(1, 6)
    for t, e in enumerate(events[:4]):
        layer.step(state, t, {"robot/event": RobotEvent(tick=t, source="robot", event=e, time=0.0), prior.name: None})
    marker = START_MARKER * state.backend.eps
    assert not any(np.array_equal(h, marker) for h in state.history)  # the marker has left the history
    begins = Responsibility(tick=3, source="context", contexts=("ccw", "cw"), lam=[0.5, 0.5], begins=True)
    layer.step(state, 4, {"robot/event": RobotEvent(tick=4, source="robot", event=events[4], time=0.0),
                          prior.name: begins})
    assert len(state.history) == 2 and np.array_equal(state.history[0], marker)
    assert np.array_equal(state.history[1], events[4])


def test_a_new_behavior_begins_only_when_the_routines_agree_on_it():
    layer, state = trained(still_ticks=2, overdue=None)  # not told: R1 and R2 both begin with a
    step(layer, state, 0, "a", action=1.0)
    assert state.predicted_next in ("b", "c") and state.next_share == pytest.approx(0.5)
    outs = [step(layer, state, t, "a", action=0.0) for t in (1, 2)]
    assert state.done and not any(o.begins for o in outs)  # done, but b or c: nobody says which begins
    told, told_state = trained(clamp="R2", still_ticks=2, overdue=None)
    step(told, told_state, 0, "a", action=2.0)  # R2's a needed 3 of motion: half of it is done
    outs = [step(told, told_state, t, "a", action=0.0) for t in (1, 2)]
    assert told_state.next_share == 1.0 and [o.begins for o in outs] == [False, True]
