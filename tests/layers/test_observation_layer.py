"""Observation layer: the contract, predictions and per-context matches, fuzzy and discrete."""

from __future__ import annotations

import numpy as np
import pytest

from hpsl.bus import Topic
from hpsl.layers import (ContextMatch, EventPrediction, ObservationLayer, ObservationParams, Responsibility,
                         RobotEvent)
from hpsl.testing import ContractError, check_contract, rotation_demonstrations, rotation_events

PRIOR = Topic("context/responsibility", Responsibility)


def layer(learner="fuzzy", prior=True):
    obs = ObservationLayer(ObservationParams(eps=0.3, learner=learner))
    return obs.connect(Topic("robot/event", RobotEvent), PRIOR if prior else None)


def feed(events, prior=None):
    def at(tick):
        out = {"robot/event": RobotEvent(tick=tick, source="robot", event=events[tick], time=float(tick))}
        if prior is not None:
            out["context/responsibility"] = Responsibility(tick=tick, source="context", contexts=("ccw", "cw"),
                                                           lam=prior, dominant="ccw")
        return out
    return at


@pytest.mark.parametrize("learner", ["fuzzy", "discrete"])
def test_contract(learner):
    report = check_contract(layer(learner), feed(rotation_events(1, 30), prior=[0.7, 0.3]),
                            demonstrations=rotation_demonstrations(), ticks=30)
    assert report.steps == 30
    assert report.published == {"observation/prediction": 30, "observation/match": 30}


@pytest.mark.parametrize("learner", ["fuzzy", "discrete"])
def test_matches_tell_the_direction_and_the_prior_picks_the_prediction(learner):
    obs = layer(learner)
    state = obs.new_state(0)
    obs.train(state, rotation_demonstrations())
    ccw = rotation_events(1, 12)
    out = None
    for tick in range(12):
        out = obs.step(state, tick, feed(ccw, prior=[0.9, 0.1])(tick))
    match = out["observation/match"]
    assert isinstance(match, ContextMatch) and match.contexts == ("ccw", "cw")
    np.testing.assert_allclose(match.match, [1.0, 0.0])
    pred = out["observation/prediction"]
    assert isinstance(pred, EventPrediction)
    # with the prior on "ccw" the next event is the next point counter-clockwise (the discrete
    # learner predicts the center of the point's quantisation cell, within half a cell)
    tol = 1e-9 if learner == "fuzzy" else 0.15
    np.testing.assert_allclose(pred.event, rotation_events(1, 13)[12], atol=tol)
    assert pred.error == pytest.approx(0.0, abs=tol / 0.3)
    assert pred.trust > 0.5 and pred.library_size > 0
    # the same history under a prior on "cw" predicts the clockwise neighbour
    state.reset()
    for tick in range(12):
        out = obs.step(state, tick, feed(ccw, prior=[0.1, 0.9])(tick))
    np.testing.assert_allclose(out["observation/prediction"].event, ccw[10], atol=tol)
    assert out["observation/prediction"].error > 1.0  # the last cw prediction missed


def test_first_tick_has_no_evidence_and_no_prior_means_equal_weights():
    obs = layer(prior=False)
    assert [i.topic.name for i in obs.inputs] == ["robot/event"]
    state = obs.new_state(0)
    obs.train(state, rotation_demonstrations())
    out = obs.step(state, 0, feed(rotation_events(1, 1))(0))
    np.testing.assert_array_equal(out["observation/match"].match, [0.0, 0.0])
    assert out["observation/prediction"].error is None


def test_eps_comes_from_the_layout_or_must_be_given():
    obs = ObservationLayer()
    with pytest.raises(ValueError, match="give eps explicitly"):
        obs.train(obs.new_state(), rotation_demonstrations())
    with pytest.raises(ValueError, match="eps must be finite and > 0"):
        ObservationParams(eps=[0.3, -1.0])
    with pytest.raises(ValueError, match="learner"):
        ObservationParams(learner="neural")
    with pytest.raises(TypeError, match="parameters must be a ObservationParams"):
        ObservationLayer(params={"eps": 0.3})


def test_wrong_event_dimension_is_reported():
    obs = layer()
    state = obs.new_state(0)
    obs.train(state, rotation_demonstrations())
    with pytest.raises(ValueError):
        obs.step(state, 0, {"robot/event": RobotEvent(tick=0, source="robot", event=[1.0, 0.0, 0.0], time=0.0),
                            "context/responsibility": None})


def test_contract_check_catches_a_layer_that_forgets_its_reset():
    class Forgetful(ObservationLayer):
        def new_state(self, seed=None):
            state = super().new_state(seed)
            state._clear_running = lambda: None  # reset keeps the history
            return state

    bad = Forgetful(ObservationParams(eps=0.3)).connect(Topic("robot/event", RobotEvent), None)
    with pytest.raises(ContractError, match="reset"):
        check_contract(bad, feed(rotation_events(1, 10)), demonstrations=rotation_demonstrations(), ticks=10)


def test_contract_check_catches_a_state_that_does_not_save_what_it_learned():
    class Amnesic(ObservationLayer):
        def new_state(self, seed=None):
            state = super().new_state(seed)
            state.learned = lambda: ({"learner": "fuzzy"}, {})  # forgets the library
            return state

    bad = Amnesic(ObservationParams(eps=0.3)).connect(Topic("robot/event", RobotEvent), None)
    with pytest.raises(ContractError, match="restored from learned"):
        check_contract(bad, feed(rotation_events(1, 10)), demonstrations=rotation_demonstrations(), ticks=10)


@pytest.mark.parametrize("bad, text", [
    (dict(conjunction="bogus"), "unknown conjunction 'bogus'"),
    (dict(selection="first"), "unknown selection 'first'"),
    (dict(strategy="paper9"), "unknown strategy 'paper9'"),
    (dict(alpha_hat=7), r"alpha_hat must be a number in \(0, 1\], got 7"),
    (dict(alpha_hat=0.0), "alpha_hat must be"),
    (dict(saturation=1.5), "saturation must be"),
    (dict(match_floor=1.0), r"match_floor must be a number in \[0, 1\)"),
    (dict(alpha_hat="0.9"), "alpha_hat must be"),
    # the fuzzy options are checked with the discrete learner too: a later swap must not fail at train time
    (dict(learner="discrete", conjunction="bogus"), "unknown conjunction"),
])
def test_bad_parameters_are_refused_when_the_record_is_made(bad, text):
    with pytest.raises(ValueError, match=text):
        ObservationParams(eps=0.3, **bad)
    assert ObservationParams.controller(eps=0.3).conjunction == "mean"  # the preset stays valid


# --------------------------------------------------------------- event timing and the start marker
def stop_and_go():
    """A 'behavior' (v, y) that starts stopped at y = 0, drives to y = 3 and stops there for a while;
    a second one starts at y = 3 (where the first ends) and drives back."""
    from hpsl.robots import EventLayout
    from hpsl.testing import ScriptedDemonstration

    layout = EventLayout(names=("v", "y"), units=("m/s", "m"), n_action=1, eps=(0.5, 0.5))
    there = [[0.0, 0.0]] + [[1.0, float(y)] for y in (1, 2, 3)] + [[0.0, 3.0]] * 6
    back = [[0.0, 3.0]] + [[-1.0, float(y)] for y in (2, 1, 0)] + [[0.0, 0.0]] * 6
    return [ScriptedDemonstration("there", np.array(there), layout, 20.0),
            ScriptedDemonstration("back", np.array(back), layout, 20.0)]


def test_change_timing_learns_and_keeps_history_on_change():
    demos = stop_and_go()
    obs = ObservationLayer(ObservationParams(alpha_hat=0.9, timing="change", history=4)).connect(
        Topic("robot/event", RobotEvent), None)
    state = obs.new_state()
    obs.train(state, demos)
    # the six repeated stops shrank to the first and the last: (0,3) => (0,3) is learned once
    heads = [(tuple(h.body[-1]), tuple(h.head)) for h in state.backend.psl.hypotheses]
    assert heads.count(((0.0, 3.0), (0.0, 3.0))) == 1
    state.reset()
    for tick, e in enumerate([[1.0, 1.0], [1.0, 1.1], [1.0, 1.2], [1.0, 2.0]]):
        obs.step(state, tick, {"robot/event": RobotEvent(tick=tick, source="robot", event=e, time=0.0)})
    # (1, 1.1) and (1, 1.2) lie within the cone of (1, 1) with the same action: each replaced the
    # newest entry; (1, 2) left the cone and is a new one
    assert [list(x) for x in state.history] == [[1.0, 1.2], [1.0, 2.0]]


@pytest.mark.parametrize("marker", [True, False])
def test_start_marker_tells_a_start_from_an_end(marker):
    """'lap' starts stopped at y = 3, drives down to 0 and back, and ends stopped at y = 3 (as Serve
    starts and ends in the kitchen): only the marker before a run's first event tells it to go."""
    from hpsl.testing import ScriptedDemonstration

    layout = stop_and_go()[0].layout
    lap = [[0.0, 3.0]] + [[-1.0, float(y)] for y in (2, 1, 0)] + [[1.0, float(y)] for y in (1, 2, 3)] \
        + [[0.0, 3.0]] * 4
    demos = [ScriptedDemonstration("lap", np.array(lap), layout, 20.0)] * 3
    params = ObservationParams(alpha_hat=0.9, timing="change", strategy="contexts", saturation=0.9,
                               start_marker=marker)
    obs = ObservationLayer(params).connect(Topic("robot/event", RobotEvent), None)
    state = obs.new_state()
    obs.train(state, demos)

    def drive(events):
        state.reset()
        for tick, e in enumerate(events):
            out = obs.step(state, tick, {"robot/event": RobotEvent(tick=tick, source="robot", event=e, time=0.0)})
        return out["observation/prediction"].event[0]

    if marker:
        assert np.all(state.history[0] == -10.0 * 0.5)  # the marker opens every run's history
    start = drive([[0.0, 3.0]])
    end = drive(lap[:8])  # back at y = 3 after the lap, stopped
    assert end == 0.0  # stays stopped at its goal
    assert bool(start == -1.0) is marker  # without the marker the start looks like the end: no go


def test_change_history_can_be_turned_off():
    obs = ObservationLayer(ObservationParams(alpha_hat=0.9, timing="change", history=4, change_history=False)).connect(
        Topic("robot/event", RobotEvent), None)
    state = obs.new_state()
    obs.train(state, stop_and_go())
    state.reset()
    for tick, e in enumerate([[1.0, 1.0], [1.0, 1.1], [1.0, 1.2]]):
        obs.step(state, tick, {"robot/event": RobotEvent(tick=tick, source="robot", event=e, time=0.0)})
    assert [list(x) for x in state.history] == [[1.0, 1.0], [1.0, 1.1], [1.0, 1.2]]  # every tick, as at 20 Hz
