"""Rules of the observation layer that a mutation run of hpsl/layers left unguarded.

The interval and choice checks of its parameters and their messages, the controller
preset, what a saved layer must give back (the change rule, the discrete libraries)
and what it refuses, the discrete learner's vote, and what the snapshot holds (issue 13).
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from hpsl.bus import Topic
from hpsl.layers import ObservationLayer, ObservationParams, RobotEvent
from hpsl.layers.observation import _DiscreteBackend, _one_of, _share_in
from hpsl.robots import EventLayout
from hpsl.testing import ScriptedDemonstration, rotation_demonstrations, rotation_events

EVENTS = Topic("robot/event", RobotEvent)


def trained(demos=None, **params):
    obs = ObservationLayer(ObservationParams(**params)).connect(EVENTS, None)
    state = obs.new_state()
    obs.train(state, rotation_demonstrations() if demos is None else demos)
    return obs, state


def step(obs, state, tick, e):
    return obs.step(state, tick, {"robot/event": RobotEvent(tick=tick, source="robot", event=np.asarray(e, float),
                                                            time=float(tick))})


def restored(obs, meta, arrays):
    state = obs.new_state()
    state.restore(meta, arrays)
    return state


# ------------------------------------------------------------------------------ parameter checks


def test_an_interval_check_is_closed_unless_told_and_names_the_interval():
    closed = _share_in("x", 0.0, 1.0)
    for ok in (0, 0.0, 1, 1.0, 0.5, np.float32(0.25), np.int64(1)):
        closed(None, None, ok)
    for bad in (-0.01, 1.01, True, "0.5", None, [0.5]):
        with pytest.raises(ValueError, match=re.escape(f"x must be a number in [0, 1], got {bad!r}")):
            closed(None, None, bad)
    low_open = _share_in("y", 0.0, 2.5, low_open=True)
    low_open(None, None, 2.5)
    with pytest.raises(ValueError, match=re.escape("y must be a number in (0, 2.5], got 0.0")):
        low_open(None, None, 0.0)
    high_open = _share_in("z", -1.0, 1.0, high_open=True)
    high_open(None, None, -1.0)
    with pytest.raises(ValueError, match=re.escape("z must be a number in [-1, 1), got 1.0")):
        high_open(None, None, 1.0)
    both = _share_in("w", 0.0, 1.0, low_open=True, high_open=True)
    both(None, None, 0.5)
    for bad in (0.0, 1.0):
        with pytest.raises(ValueError, match=re.escape("w must be a number in (0, 1), got")):
            both(None, None, bad)


def test_a_choice_check_names_the_choices():
    check = _one_of("timing", ("fixed", "change"))
    check(None, None, "change")
    with pytest.raises(ValueError, match=re.escape("unknown timing 'sometimes'; choose one of ('fixed', 'change')")):
        check(None, None, "sometimes")


def test_the_parameters_use_those_checks():
    for kwargs, message in (({"alpha_hat": 1.0}, None), ({"match_floor": 0.0}, None), ({"condense_tolerance": 0.0},
                                                                                          None),
                            ({"head_floor": 0.0}, None), ({"head_floor": 1.0}, "head_floor must be a number in [0, 1)"),
                            ({"condense_tolerance": -1.0}, "condense_tolerance must be a number in [0, inf]"),
                            ({"timing": "often"}, "unknown timing 'often'"),
                            ({"saturation": 0.0}, "saturation must be a number in (0, 1]")):
        if message is None:
            ObservationParams(**kwargs)
        else:
            with pytest.raises(ValueError, match=re.escape(message)):
                ObservationParams(**kwargs)


def test_the_controller_preset():
    p = ObservationParams.controller(eps=(0.3, 0.4))
    assert p == ObservationParams(eps=(0.3, 0.4), alpha_hat=0.9, conjunction="mean", match_floor=0.65,
                                  saturation=0.9, strategy="contexts", start_marker=True)
    q = ObservationParams.controller(0.2, alpha_hat=0.8, match_floor=0.5)
    assert (q.eps, q.alpha_hat, q.saturation, q.match_floor, q.start_marker) == (0.2, 0.8, 0.8, 0.5, True)


def test_change_timing_without_a_layout_names_the_demonstration():
    class NoLayout:
        label = "back"
        events = np.zeros((4, 2))

    demos = [ScriptedDemonstration("there", np.zeros((4, 2)), layout=EventLayout(
        names=("v", "y"), units=("m/s", "m"), n_action=1, eps=(0.5, 0.5))), NoLayout()]
    obs = ObservationLayer(ObservationParams(timing="change")).connect(EVENTS, None)
    with pytest.raises(ValueError, match=re.escape("demonstration #1 ('back') has no layout; timing='change' needs "
                                                   "one to tell actions from observations")):
        obs.train(obs.new_state(), demos)


# ------------------------------------------------------------------------------ saved layers


def stop_and_go():
    layout = EventLayout(names=("v", "y"), units=("m/s", "m"), n_action=1, eps=(0.5, 0.5))
    there = [[0.0, 0.0]] + [[1.0, float(y)] for y in (1, 2, 3)] + [[0.0, 3.0]] * 6
    back = [[0.0, 3.0]] + [[-1.0, float(y)] for y in (2, 1, 0)] + [[0.0, 0.0]] * 6
    return [ScriptedDemonstration("there", np.array(there), layout, 20.0),
            ScriptedDemonstration("back", np.array(back), layout, 20.0)]


def test_the_change_rule_is_saved_and_gives_back_the_same_history():
    obs, state = trained(stop_and_go(), alpha_hat=0.9, timing="change", history=4)
    meta, arrays = state.learned()
    assert meta["change_n_action"] == 1 and isinstance(meta["change_n_action"], int)
    np.testing.assert_array_equal(arrays["change_eps"], [0.5, 0.5])
    again = restored(obs, meta, arrays)
    assert again.change_rule[0] == 1
    np.testing.assert_array_equal(again.change_rule[1], [0.5, 0.5])
    stream = [[1.0, 1.0], [1.0, 1.1], [1.0, 1.2], [1.0, 2.0], [0.0, 2.1]]
    for tick, e in enumerate(stream):
        step(obs, state, tick, e)
        step(obs, again, tick, e)
    assert [list(x) for x in again.history] == [[1.0, 1.2], [1.0, 2.0], [0.0, 2.1]]
    assert [list(x) for x in again.history] == [list(x) for x in state.history]
    # without the change rule nothing is written for it
    _, fixed = trained(stop_and_go(), alpha_hat=0.9)
    assert "change_eps" not in fixed.learned()[1] and "change_n_action" not in fixed.learned()[0]


def test_a_saved_change_rule_is_checked():
    obs, state = trained(stop_and_go(), alpha_hat=0.9, timing="change")
    meta, arrays = state.learned()
    assert restored(obs, {**meta, "change_n_action": 0}, arrays).change_rule[0] == 0
    for n_action, eps in ((True, [0.5, 0.5]), (-1, [0.5, 0.5]), ("1", [0.5, 0.5]), (1.0, [0.5, 0.5]),
                          (1, [[0.5, 0.5]]), (1, [0.5, np.nan])):
        with pytest.raises(ValueError, match=re.escape(f"the change rule needs a whole n_action >= 0 and finite "
                                                       f"widths, got {n_action!r} and")):
            restored(obs, {**meta, "change_n_action": n_action}, {**arrays, "change_eps": np.asarray(eps)})


def test_a_saved_layer_of_the_other_learner_or_without_a_library_is_refused():
    obs, state = trained(eps=0.3)
    meta, arrays = state.learned()
    with pytest.raises(ValueError, match=re.escape("the saved observation layer used the 'discrete' learner, this one "
                                                   "is 'fuzzy'")):
        restored(obs, {**meta, "learner": "discrete"}, arrays)
    with pytest.raises(ValueError, match="^" + re.escape("the saved observation layer holds no library (nothing learned)") + "$"):
        restored(obs, meta, {})
    with pytest.raises(ValueError, match="^" + re.escape("the saved observation layer has eps but no library") + "$"):
        restored(obs, meta, {"eps": arrays["eps"]})
    for eps in (np.array([0.3, 0.0]), np.array([0.3, -0.3]), np.array([0.3, np.inf]), np.array([0.3])):
        with pytest.raises(ValueError, match=re.escape(f"eps must be 2 finite positive widths (the library's "
                                                       f"dimension), got shape {eps.shape}")):
            restored(obs, meta, {**arrays, "eps": eps})


def test_a_saved_discrete_layer_is_checked():
    obs, state = trained(eps=0.3, learner="discrete")
    meta, arrays = state.learned()
    assert meta["contexts"] == ["ccw", "cw"]
    again = restored(obs, meta, arrays)
    np.testing.assert_array_equal(again.backend.cell, [0.3, 0.3])
    for cell in ([0.3, -0.3], [np.inf, 0.3], [[0.3, 0.3]], [0.3, 0.0], []):
        with pytest.raises(ValueError, match=re.escape("cell must be a 1-D array of finite positive widths, got")):
            restored(obs, meta, {**arrays, "cell": np.asarray(cell, float)})
    for contexts in (["ccw", "ccw"], "ab", [1, 2], ("ccw", "cw")):
        with pytest.raises(ValueError, match=re.escape(f"contexts must be a list of distinct names, got {contexts!r}")):
            restored(obs, {**meta, "contexts": contexts}, arrays)
    with pytest.raises(ValueError, match=re.escape("one library per context ['ccw', 'cw'] is needed, the file has "
                                                   "['library0']")):
        restored(obs, meta, {k: v for k, v in arrays.items() if k != "library1"})


# ------------------------------------------------------------------------------ the discrete learner


def backend(demos):
    b = _DiscreteBackend(ObservationParams(eps=1.0, learner="discrete"))
    b.train(demos)
    return b


def test_the_discrete_vote_weighs_each_context_by_its_prior_share():
    line = np.array([[0.0], [1.0], [2.0], [3.0]])
    b = backend([ScriptedDemonstration("up", line), ScriptedDemonstration("same", line.copy()),
                 ScriptedDemonstration("down", line[::-1].copy())])
    hist = np.array([[1.0]])
    # no prior: every context weighs 1; "up" and "same" predict 2, "down" predicts 0
    event, trust, hyp, members = b.predict(hist, None)
    assert (event.tolist(), trust, hyp) == ([2.0], pytest.approx(2 / 3), None)
    assert members["up"](np.array([2.0])) == 1.0 and members["down"](np.array([2.0])) == 0.0
    # a context the prior does not name weighs 0; the shares of one guess add up
    event, trust, _, _ = b.predict(hist, {"up": 0.25, "same": 0.25})
    assert (event.tolist(), trust) == ([2.0], 1.0)
    event, trust, _, _ = b.predict(hist, {"up": 0.1, "same": 0.2, "down": 0.4})
    assert (event.tolist(), trust) == ([0.0], pytest.approx(0.4 / 0.7))
    # no weight on any context that predicts, or no prediction at all: nothing, trusted 0
    assert b.predict(hist, {"up": 0.0, "same": 0.0, "down": 0.0})[:3] == (None, 0.0, None)
    assert b.predict(np.array([[9.0]]), None)[:3] == (None, 0.0, None)


def test_the_discrete_learner_names_the_demonstration_it_cannot_learn():
    ok = ScriptedDemonstration("a", np.zeros((4, 2)))
    one = backend([ok])
    np.testing.assert_array_equal(one.cell, [1.0, 1.0])
    with pytest.raises(ValueError, match=re.escape("demonstration #0 ('a') needs .events as a non-empty (T, D) array")):
        backend([ScriptedDemonstration("a", np.zeros(4)), ok])
    with pytest.raises(ValueError, match=re.escape("demonstration #1 ('b') needs .events as a non-empty (T, D) array")):
        backend([ok, ScriptedDemonstration("b", np.zeros(4))])
    with pytest.raises(ValueError, match=re.escape("demonstration #1 has dimension 3, expected 2")):
        backend([ok, ScriptedDemonstration("b", np.zeros((4, 3)))])


# ------------------------------------------------------------------------------ snapshots


def test_the_snapshot_holds_the_library_and_the_running_state():
    obs, state = trained(eps=0.3)
    untrained = obs.new_state().snapshot()["learner"]
    assert untrained == {"hypotheses": ()}
    snap = state.snapshot()
    hyps = state.backend.psl.hypotheses
    assert len(snap["learner"]["hypotheses"]) == len(hyps) > 0 and snap["learner"]["contexts"] == ("ccw", "cw")
    for (body, head, parent, conf), h in zip(snap["learner"]["hypotheses"], hyps):
        np.testing.assert_array_equal(body, h.body)
        np.testing.assert_array_equal(head, h.head)
        assert parent == h.parent and conf == tuple(float(h.confidence(c)) for c in ("ccw", "cw"))
    assert snap["last_event"] is None and snap["kept"] is None
    events = rotation_events(1, 3)
    for t, e in enumerate(events):
        step(obs, state, t, e)
    snap = state.snapshot()
    np.testing.assert_array_equal(snap["last_event"], state.last_event)
    np.testing.assert_array_equal(snap["kept"], events[-1])
    assert snap["last_contexts"] == ("ccw", "cw")
    np.testing.assert_array_equal(np.array(snap["history"]), np.array(state.history))
