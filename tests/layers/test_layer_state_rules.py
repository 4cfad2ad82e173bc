"""Rules of the layer base, the context layers and the alternating learner that a mutation
run of hpsl/layers left unguarded: what a snapshot holds, the parameter checks and
their messages, the normalisation and the kept share, the clamped command, the PSL
context layer's training and tick, and what a saved state gives back (issue 13).
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from hpsl.bus import Topic
from hpsl.layers import (ClampedContextLayer, ContextMatch, ObservationParams, PSLContextLayer, PSLContextParams,
                         Responsibility, SwitchingContextLayer, SwitchingParams)
from hpsl.layers.alternating import AlternatingBackend, AlternatingObservationLayer
from hpsl.layers.base import LayerBase, LayerState, learner_from_bytes, learner_to_bytes
from hpsl.layers.context import ContextState, _normalised, _unit, _weights, keep_share
from hpsl.layers.psl_context import PSLContextState, context_sequences
from hpsl.psl import DiscretePSL
from hpsl.testing import ScriptedDemonstration, rotation_demonstrations

MATCH = Topic("observation/match", ContextMatch)
LOWER = Topic("context/responsibility", Responsibility)
ABOVE = Topic("upper/responsibility", Responsibility)


def resp(tick, lam, contexts=("a", "b"), predicted=None, source="context"):
    return Responsibility(tick=tick, source=source, contexts=contexts, lam=np.asarray(lam, float), dominant=None,
                          predicted_next=predicted)


class Bare:
    """A demonstration with a label and events, nothing else (no layout, no step labels)."""

    def __init__(self, label, events):
        self.label, self.events = label, np.asarray(events, float)


# ------------------------------------------------------------------------------ base


class Nested(LayerState):
    def _clear_running(self):
        self.memory = {"seen": [1, 2]}

    def _snapshot(self):
        return {"memory": self.memory}


def test_a_snapshot_is_a_deep_copy_with_the_generator_and_the_trained_flag():
    state = Nested(seed=3)
    state.reset()
    snap = state.snapshot()
    state.memory["seen"].append(3)
    assert snap["memory"] == {"seen": [1, 2]}
    assert snap["rng"] == np.random.default_rng(3).bit_generator.state and snap["trained"] is False
    state.rng.random()
    state.trained = True
    later = state.snapshot()
    assert later["rng"] != snap["rng"] and later["trained"] is True


def test_a_new_state_keeps_its_seed_and_the_spec_is_json():
    class Node(LayerBase):
        spec_fields = ("topics", "tag")

        def __init__(self, topics=("a", "b"), tag="x", **kw):
            super().__init__(**kw)
            self.topics, self.tag = topics, tag

    state = Node().new_state(11)
    assert state.seed == 11 and state.rng.random() == np.random.default_rng(11).random()
    assert Node(name="n", period=2).spec() == {"name": "n", "period": 2, "topics": ["a", "b"], "tag": "x"}


def test_a_layer_description_prints_its_class_name_period_and_params():
    layer = SwitchingContextLayer(SwitchingParams(stay=0.9), name="sw", period=1)
    assert repr(layer) == f"SwitchingContextLayer(name='sw', period=1, params={SwitchingParams(stay=0.9)!r})"


def test_an_embedded_library_that_is_corrupt_is_named_in_the_error():
    lib = DiscretePSL()
    lib.learn([1, 2, 3])
    blob = learner_to_bytes(lib)
    assert learner_from_bytes(DiscretePSL, blob).predict([1]) == 2
    with pytest.raises(Exception, match="embedded DiscretePSL library"):
        learner_from_bytes(DiscretePSL, blob[: len(blob) // 2])


# ------------------------------------------------------------------------------ context helpers


def test_a_unit_check_takes_both_ends_and_names_the_parameter():
    check = _unit("floor")
    for ok in (0.0, 1.0, 0.5):
        check(None, None, ok)
    for bad in (-0.01, 1.01, 2.0):
        with pytest.raises(ValueError, match=re.escape(f"floor must lie in [0, 1], got {bad!r}")):
            check(None, None, bad)


def test_normalised_divides_by_the_total_and_all_zero_is_uniform():
    np.testing.assert_array_equal(_normalised(np.array([1.0, 3.0])), [0.25, 0.75])
    np.testing.assert_array_equal(_normalised(np.zeros(4)), [0.25] * 4)
    np.testing.assert_array_equal(_normalised(np.array([0.0, 0.0, 0.0])), [1 / 3] * 3)
    # through the kept share: nothing known, then one context lifted to its share
    np.testing.assert_allclose(keep_share(np.zeros(3), 0, 0.5), [0.5, 0.25, 0.25])
    np.testing.assert_allclose(keep_share([2, 6], 0, 0.5), [0.5, 0.5])
    np.testing.assert_allclose(keep_share([3, 1], 0, 0.5), [0.75, 0.25])


def test_the_clamp_weights_are_checked_with_what_is_wrong():
    assert _weights({"a": 1, "b": 0}) == {"a": 1.0, "b": 0.0}
    assert _weights({"a": 0.5}) == {"a": 0.5}
    for bad, message in (({}, "responsibilities must be a non-empty mapping context -> weight, got {}"),
                         ([("a", 1.0)], "responsibilities must be a non-empty mapping"),
                         ({"a": -1.0}, "the weight of 'a' must be a finite number >= 0, got -1.0"),
                         ({"a": 0, "b": 0.0}, "responsibilities must not all be 0")):
        with pytest.raises(ValueError, match=re.escape(message)):
            _weights(bad)


def test_the_clamped_layer_keeps_what_it_is_given_and_says_what_it_needs():
    layer = ClampedContextLayer(responsibilities={"a": 1.0}, name="cmd", period=2, below=MATCH, above=ABOVE)
    assert (layer.name, layer.period, layer.below, layer.above) == ("cmd", 2, MATCH, ABOVE)
    with pytest.raises(ValueError, match="^" + re.escape("ClampedContextLayer needs responsibilities={context: weight, ...}") + "$"):
        ClampedContextLayer()
    with pytest.raises(ValueError, match="^" + re.escape("give either params or responsibilities, not both") + "$"):
        ClampedContextLayer(layer.params, responsibilities={"a": 1.0})


def test_restored_context_names_are_checked():
    state = ContextState()
    state.restore({"contexts": ["a", "b"]}, {})
    assert state.contexts == ("a", "b") and state.trained
    np.testing.assert_array_equal(state.lam, [0.5, 0.5])
    for bad in ("ab", [1, 2], [""], ["a", "a"], ("a", "b")):
        with pytest.raises(ValueError, match=re.escape(f"contexts must be a list of distinct non-empty names, "
                                                       f"got {bad!r}")):
            ContextState().restore({"contexts": bad}, {})


# ------------------------------------------------------------------------------ PSL context layer


def test_context_sequences_take_step_labels_of_two_contexts_and_demonstrations_without_them():
    a = ScriptedDemonstration("a", np.zeros((3, 1)), step_labels=("a", "a", "b"))
    b = ScriptedDemonstration("b", np.zeros((3, 1)), step_labels=("b", "b", "b"))
    assert context_sequences([a, b]) == [["a", "b"], ["a", "b"]]
    assert context_sequences([Bare("a", [[0.0]]), Bare("b", [[0.0]]), Bare("a", [[0.0]])]) == [["a", "b", "a"]]


def psl_layer(params=None, below=LOWER, above=None, demos=None):
    layer = PSLContextLayer(params).connect(below, above)
    state = layer.new_state()
    layer.train(state, demos if demos is not None else [Bare(c, [[0.0]]) for c in "abcab"])
    return layer, state


def test_the_psl_context_library_keeps_its_max_length_and_the_snapshot_holds_it():
    ambiguous = [Bare(c, [[0.0]]) for c in "abacab"]  # after "a" comes "b" or "c"
    _, short = psl_layer(PSLContextParams(max_length=1), demos=ambiguous)
    assert short.library.max_length == 1
    assert max(len(h.body) for h in short.library.hypotheses) == 1
    _, unbounded = psl_layer(demos=ambiguous)
    assert max(len(h.body) for h in unbounded.library.hypotheses) > 1
    layer, state = psl_layer()
    snap = state.snapshot()
    assert snap["hypotheses"] == tuple((tuple(h.body), h.head, h.hits, h.matches) for h in state.library.hypotheses)
    assert snap["hypotheses"] and snap["symbols"] == () and snap["predicted_next"] is None
    layer.step(state, 0, {LOWER.name: resp(0, [0.9, 0.05, 0.05], ("a", "b", "c"))})
    snap = state.snapshot()
    assert snap["symbols"] == ("a",) and snap["predicted_next"] == "b" == state.predicted_next
    assert PSLContextState().snapshot()["hypotheses"] == ()


def test_an_untrained_psl_context_state_restores_without_a_library():
    meta, arrays = PSLContextState().learned()
    assert arrays == {}
    state = PSLContextState()
    state.restore(meta, arrays)
    assert state.library is None and state.contexts == ()


def test_one_context_without_any_sequence_trains_and_runs():
    layer, state = psl_layer(demos=[Bare("a", [[0.0]]), Bare("a", [[1.0]])])
    assert len(state.library) == 0
    for t in range(3):
        out = layer.step(state, t, {LOWER.name: resp(t, [1.0], ("a",))})
    assert out[layer.up_topic.name].predicted_next is None and tuple(state.symbols) == ("a",)


def test_a_share_equal_to_the_dominance_is_dominant():
    layer, state = psl_layer(PSLContextParams(dominance=0.625))
    layer.step(state, 0, {LOWER.name: resp(0, [0.625, 0.25, 0.125], ("a", "b", "c"))})
    assert tuple(state.symbols) == ("a",) and state.predicted_next == "b"


def test_the_psl_context_layer_names_the_topic_of_an_unknown_context():
    layer, state = psl_layer()
    with pytest.raises(KeyError, match=re.escape("the responsibility on 'context/responsibility' names context 'z'")):
        layer.step(state, 0, {LOWER.name: resp(0, [0.5, 0.5], ("a", "z"))})


def test_with_nothing_from_below_the_prediction_from_above_still_counts():
    layer, state = psl_layer(PSLContextParams(top_down=0.7, bias=0.0), above=ABOVE)
    out = layer.step(state, 0, {LOWER.name: None, ABOVE.name: resp(0, [1 / 3] * 3, ("a", "b", "c"), "c", "upper")})
    np.testing.assert_allclose(out[layer.up_topic.name].lam, [0.15, 0.15, 0.7])
    out = layer.step(state, 1, {LOWER.name: resp(1, [0.2, 0.2, 0.6], ("a", "b", "c")),
                                ABOVE.name: resp(1, [1 / 3] * 3, ("a", "b", "c"), "a", "upper")})
    np.testing.assert_allclose(out[layer.up_topic.name].lam, [0.7, 0.075, 0.225])


# ------------------------------------------------------------------------------ alternating learner


def test_the_alternating_layer_learns_with_its_own_parameters_from_demonstrations_without_a_layout():
    obs = AlternatingObservationLayer(ObservationParams(eps=0.5, learner="discrete"))
    state = obs.new_state()
    demos = [Bare("a", [[1.0, 0.0, 1.0], [1.0, 0.0, 2.0], [0.0, 0.0, 2.0]] * 3)]
    obs.train(state, demos)
    np.testing.assert_array_equal(state.backend.cell, [0.5, 0.5, 0.5])
    assert state.backend.n_action == 2 and state.backend.contexts == ("a",)


def test_alternating_training_stops_at_the_first_pass_that_reaches_the_target():
    demos = [ScriptedDemonstration(label, np.array(rows * 3, float)) for label, rows in (
        ("a", [[1, 0, 1], [1, 0, 2], [0, 1, 2], [1, 0, 1]]), ("b", [[0, 1, 1], [1, 1, 2], [1, 0, 3]]))]
    params = ObservationParams(eps=1.0, learner="discrete")
    free = AlternatingBackend(params)
    free.TARGET = 1.01  # never reached: every pass runs
    free.train(demos)
    assert len(free.passes) == AlternatingBackend.PASSES
    reached = next(i for i, p in enumerate(free.passes) if p > free.passes[0])
    stopped = AlternatingBackend(params)
    stopped.TARGET = free.passes[reached]  # reached exactly at that pass
    stopped.train(demos)
    assert stopped.passes == free.passes[:reached + 1]


def test_a_pass_over_one_event_counts_its_one_prediction():
    backend = AlternatingBackend(ObservationParams(eps=1.0, learner="discrete"))
    backend.train([ScriptedDemonstration("a", np.array([[1.0, 0.0, 2.0]]))])
    assert backend.passes[0] == 0.0  # the action, then the observation: one prediction, missed
