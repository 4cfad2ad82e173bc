"""Rules of :class:`hpsl.psl.FuzzyPSL` that the rest of the suite left unguarded.

Written for the mutants of ``hpsl/psl/fuzzy.py`` that survived (docs/testing.md, mutation
testing): each test fails when the rule it names is broken. The libraries are tiny and
worked out by hand in the comments (``eps = 1``, so a membership is ``1 - distance``
under ``min``).
"""

from __future__ import annotations

import re
import warnings

import numpy as np
import pytest

from hpsl.psl import FuzzyPSL
from hpsl.testing import fuzzy_library as build, library_shape as shape


def conf(psl, i, context="default"):
    return psl.hypotheses[i].confidence(context)


# ------------------------------------------------------------------ learning
def test_learning_names_the_demonstration_in_its_errors():
    psl = FuzzyPSL(1.0)
    with pytest.raises(ValueError, match=re.escape("demonstration is empty: it needs at least 2 event(s), got 1")):
        psl.learn([[1.0]])
    with pytest.raises(ValueError, match=re.escape("demonstration contains NaN or inf (first at row 1, column 0)")):
        psl.learn([[1.0], [np.nan]])


@pytest.mark.parametrize("strategy, grows", [("paper6", True), ("paper7", False)])
def test_paper6_learning_weighs_the_prediction_by_alpha_times_confidence(strategy, grows):
    # r0 = (0)=>10; after the head misses 9.92 by 0.08 once, C(r0) = (1 + 0.92) / 2 = 0.96.
    # Then 0.2 matches r0 with α = 0.8 and the next event is 10 (head fits exactly):
    # Paper VII predicts with weight C = 0.96 >= α̂ = 0.9: right, nothing to learn;
    # Paper VI with α·C = 0.768 < α̂: wrong, h̄ = r0 grows by the older event 7.
    psl = FuzzyPSL(1.0, 0.9, strategy=strategy)
    psl.learn([[0.0], [10.0]])
    psl.learn([[0.0], [9.92]])
    assert len(psl) == 1 and conf(psl, 0) == pytest.approx(0.96)
    trace = psl.learn([[7.0], [0.2], [10.0]])
    expected = [((0.0,), (10.0,), None), ((7.0,), (0.2,), None)]
    if grows:
        expected.append(((7.0, 0.0), (10.0,), 0))
    assert shape(psl) == expected and trace.created == len(expected) - 1


@pytest.mark.parametrize("strategy", ["paper7", "paper6", "contexts"])
def test_a_match_without_confidence_in_the_active_context_does_not_predict_there(strategy):
    # (0)=>1 is learned in A; in B it matches but has no confidence there (0/0): B's
    # prediction is nothing, so B learns its own root (0)=>5 - and no 0/0 is computed.
    psl = FuzzyPSL(1.0, 0.9, strategy=strategy)
    psl.learn([[0.0], [1.0]], context="A")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        trace = psl.learn([[0.0], [5.0]], context="B")
    assert trace.predictions == [None] and trace.created == 1
    assert shape(psl) == [((0.0,), (1.0,), None), ((0.0,), (5.0,), None)]
    assert [conf(psl, i, "B") for i in range(2)] == [0.0, 1.0]
    assert [conf(psl, i, "A") for i in range(2)] == [1.0, 0.0]


# ------------------------------------------------------------------ match sets
def test_paper6_keeps_one_hypothesis_per_head_for_every_head():
    # after 0: (0)=>10 α 1, (0.1)=>10 α 0.9, (0)=>20 α 1, (0.2)=>20 α 0.8; per head the best
    psl = build([1.0], [(None, [0.0], [10.0]), (None, [0.1], [10.0]), (None, [0.0], [20.0]),
                        (None, [0.2], [20.0])], strategy="paper6")
    pred = psl.predict([[0.0]])
    assert pred.hypotheses.tolist() == [0, 2]
    assert pred.weights.tolist() == [1.0, 1.0]


@pytest.mark.parametrize("strategy", ["paper7", "paper6", "contexts"])
def test_a_hypothesis_is_never_added_twice_across_contexts(strategy):
    # the same demonstrations in A, then in B: B finds A's hypotheses (children of
    # hypothesis 0 among them) among its matches and gives them confidence, never a copy
    rng = np.random.default_rng(3)
    demos = [rng.integers(0, 3, size=(int(rng.integers(3, 8)), 1)).astype(float) for _ in range(6)]
    psl = FuzzyPSL(0.5, 0.9, strategy=strategy)
    for d in demos:
        psl.learn(d, context="A")
    in_a = shape(psl)
    assert psl.max_length == 2 and sum(1 for h in in_a if h[2] == 0) == 2
    for d in demos:
        psl.learn(d, context="B")
    both = shape(psl)
    assert len(set(both)) == len(both)
    assert both[:len(in_a)] == in_a


# ------------------------------------------------------------------ prediction
def test_a_context_that_chose_nothing_predicts_nothing_and_divides_by_nothing():
    # contexts strategy: after 0, A's choice is (0)=>1; B never saw 0 (C = 0 there): no choice
    psl = FuzzyPSL(1.0, 0.9, strategy="contexts")
    psl.learn([[0.0], [1.0]], context="A")
    psl.learn([[5.0], [6.0]], context="B")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        combined, per = psl.predict_with_contexts([[0.0]])
        only_b = psl.predict([[0.0]], {"B": 1.0})
    assert combined.event.tolist() == [1.0] and combined.hypothesis == 0 and combined.weights.tolist() == [1.0]
    assert per["A"].event.tolist() == [1.0]
    assert per["B"].event is None and per["B"].hypothesis is None and per["B"].trust == 0.0
    assert only_b.event is None


def test_paper6_squared_center_of_sum_takes_each_head_s_cover_by_every_weight():
    # two heads 0.5 apart (eps 1): weights M = 1 and 0.3. At head 10.5 the aggregated set is
    # max(0.3 * 1, 1 * E_10(10.5) = 0.5) = 0.5, at head 10 it is 1:
    # event = (1² * 10 + 0.5² * 10.5) / (1² + 0.5²) = 10.1
    psl = FuzzyPSL([1.0], 0.9, strategy="paper6")
    psl.add_context("default")
    for head, c in ((10.0, 1.0), (10.5, 0.3)):
        i = psl._add_hypothesis(None, np.array([0.0]), np.array([head]))
        psl._num[i, 0], psl._den[i, 0] = c, 1.0
    pred = psl.predict([[0.0]])
    assert pred.weights.tolist() == pytest.approx([1.0, 0.3])
    assert pred.event.tolist() == pytest.approx([10.1])


def test_center_of_max_is_the_midpoint_of_the_extremes_in_each_dimension():
    # two equally weighted hypotheses with heads (0, 10) and (4, 2): per dimension the
    # extremes are 0..4 and 2..10, so the event is (2, 6)
    psl = build([1.0, 1.0], [(None, [0.0, 0.0], [0.0, 10.0]), (None, [0.0, 0.0], [4.0, 2.0])])
    pred = psl.predict([[0.0, 0.0]])
    assert pred.hypotheses.tolist() == [0, 1] and pred.weights.tolist() == [1.0, 1.0]
    assert pred.event.tolist() == [2.0, 6.0]


def test_an_empty_prediction_has_no_hypotheses_and_checks_the_event():
    psl = FuzzyPSL(1.0, dim=2)
    pred = psl.predict([[0.0, 0.0]])
    assert pred.event is None and pred.hypothesis is None and pred.trust == 0.0
    assert pred.hypotheses.dtype == np.int64 and pred.hypotheses.shape == (0,) and pred.weights.shape == (0,)
    assert pred.membership([1.0, 2.0]) == 0.0
    for bad in ([[1.0, 2.0]], [np.nan, 0.0], 1.0):
        with pytest.raises(ValueError, match=re.escape(f"event must be a finite 1-D vector, got {bad!r}")):
            pred.membership(bad)


def test_a_prediction_s_membership_checks_the_event_s_shape():
    psl = FuzzyPSL(1.0)
    psl.learn([[0.0, 0.0], [1.0, 0.0]])
    pred = psl.predict([[0.0, 0.0]])
    assert pred.membership([1.0, 0.0]) == 1.0 and pred.membership([1.5, 0.0]) == 0.5
    with pytest.raises(ValueError, match=re.escape("event must have shape (2,), got (3,)")):
        pred.membership([1.0, 0.0, 0.0])
    with pytest.raises(ValueError, match=re.escape("event must have shape (2,), got (1,)")):
        psl.explain([[0.0, 0.0]], [1.0])


def test_the_controller_preset_s_parameters():
    psl = FuzzyPSL.controller_preset(0.3, dim=2)
    assert psl.eps.tolist() == [0.3, 0.3]
    assert (psl.alpha_hat, psl.saturation, psl.match_floor) == (0.9, 0.9, 0.65)
    assert (psl.conjunction, psl.strategy, psl.selection) == ("mean", "contexts", "longest")
    psl = FuzzyPSL.controller_preset([0.2, 0.4], 0.8, match_floor=0.5)
    assert psl.eps.tolist() == [0.2, 0.4]
    assert (psl.alpha_hat, psl.saturation, psl.match_floor) == (0.8, 0.8, 0.5)


def test_hypotheses_are_indexed_like_a_sequence():
    psl = FuzzyPSL(0.5)
    psl.learn(np.array([[0.0], [1.0], [2.0], [2.0]] * 3))
    n = len(psl)
    assert psl.hypotheses[-n].index == 0 and psl.hypotheses[-1].index == n - 1
    assert psl.hypotheses[0].parent is None and psl.hypotheses[n - 1].parent is not None
    for i in (n, -n - 1):
        with pytest.raises(IndexError, match=re.escape(f"hypothesis index {i} out of range for a library of {n}")):
            psl.hypotheses[i]


def test_predict_with_contexts_without_a_match_gives_empty_predictions():
    empty = FuzzyPSL(1.0, dim=1)
    combined, per = empty.predict_with_contexts([[0.0]])
    assert combined.event is None and combined.weights.shape == (0,) and per == {}
    psl = FuzzyPSL(1.0)
    psl.learn([[0.0], [1.0]], context="A")
    combined, per = psl.predict_with_contexts([[5.0]])   # nothing matches 5
    assert combined.event is None and combined.hypotheses.shape == (0,)
    assert list(per) == ["A"] and per["A"].event is None and per["A"].weights.shape == (0,)


# ------------------------------------------------------------------ explain (PSLH)
def explainer(**kw):
    # h0 (0)=>10, h1 (5)=>20, h2 (1, 0)=>30 extends h0, h3 (2, 1, 0)=>40 extends h2
    return build([1.0], [(None, [0.0], [10.0]), (None, [5.0], [20.0]), (0, [1.0], [30.0]), (2, [2.0], [40.0])], **kw)


def test_explain_takes_the_longest_match_whose_head_fits():
    psl = explainer()
    assert psl.explain([[2.0], [1.0], [0.0]], [40.0]) == 3
    assert psl.explain([[2.0], [1.0], [0.0]], [30.0]) == 2     # h3 matches but its head does not fit
    assert psl.explain([[2.0], [1.0], [0.0]], [10.0]) == 0     # two levels down
    assert psl.explain([[9.0], [1.0], [0.0]], [30.0]) == 2     # no match of length 3: length 2 next
    assert psl.explain([[2.0], [1.0], [0.0]], [20.0]) is None  # h1 fits but does not match


def test_explain_accepts_a_head_exactly_at_alpha_hat():
    psl = explainer(alpha_hat=0.75)
    assert psl.explain([[0.0]], [10.25]) == 0    # membership 1 - 0.25 = 0.75
    assert psl.explain([[0.0]], [10.2500001]) is None


def test_explain_in_a_library_of_one_hypothesis():
    psl = build([1.0], [(None, [0.0], [10.0])])
    assert psl.explain([[0.0]], [10.0]) == 0


# ------------------------------------------------------------------ contexts and input checks
def test_context_names_are_non_empty_strings_and_need_the_dimension():
    psl = FuzzyPSL(1.0)
    with pytest.raises(ValueError, match=re.escape("the event dimension is not known yet; learn a demonstration "
                                                   "first or pass dim= / a vector eps")):
        psl.add_context("A")
    psl = FuzzyPSL(1.0, dim=1)
    for bad in ("", 3, None):
        with pytest.raises(TypeError, match=re.escape(f"context names are non-empty strings, got {bad!r}")):
            psl.add_context(bad)
    assert psl.contexts == ()


def test_many_contexts_each_keep_their_own_confidence():
    psl = FuzzyPSL(1.0)
    names = [f"c{j}" for j in range(9)]
    for j, name in enumerate(names):
        psl.learn([[0.0], [float(j)]], context=name)
    assert psl.contexts == tuple(names) and psl.add_context("c3") == 3
    assert len(psl) == 9
    for j, name in enumerate(names):
        assert [h.confidence(name) for h in psl.hypotheses][j] == 1.0
    assert psl._num.shape[1] == 16   # the columns double when full: 4, 8, 16


def test_the_demonstration_checks_name_the_problem():
    psl = FuzzyPSL(1.0)
    with pytest.raises(ValueError, match=re.escape("demonstration is empty: it needs at least 2 event(s), got 1")):
        psl.learn([[1.0, 2.0, 3.0]])
    with pytest.raises(ValueError, match=re.escape("demonstration must be a 2-D array (T, D): ")):
        psl.learn([[1.0], [1.0, 2.0]])
    with pytest.raises(ValueError, match=re.escape("demonstration contains NaN or inf (first at row 2, column 1)")):
        psl.learn([[1.0, 1.0], [2.0, 2.0], [3.0, np.inf]])


@pytest.mark.parametrize("kwargs, error, message", [
    ({"eps": "0.3"}, TypeError, "eps must be a number or a vector of numbers, got '0.3'"),
    ({"eps": [[0.3]]}, ValueError, "eps must be a positive scalar or a 1-D vector, got shape (1, 1)"),
    ({"eps": []}, ValueError, "eps must be a positive scalar or a 1-D vector, got shape (0,)"),
    ({"eps": [0.3, 0.0]}, ValueError, "eps must be finite and >= 1e-12 in every dimension (a narrower cone "
                                      "never matches), got [0.3, 0.0]"),
    ({"alpha_hat": 0.0}, ValueError, "alpha_hat must be in (0, 1], got 0.0"),
    ({"alpha_hat": 1.5}, ValueError, "alpha_hat must be in (0, 1], got 1.5"),
    ({"match_floor": 1.0}, ValueError, "match_floor must be in [0, 1), got 1.0"),
    ({"match_floor": -0.1}, ValueError, "match_floor must be in [0, 1), got -0.1"),
    ({"head_floor": 1.0}, ValueError, "head_floor must be None or in [0, 1), got 1.0"),
    ({"head_floor": "0"}, TypeError, "head_floor must be a number, got '0'"),
    ({"saturation": 0.0}, ValueError, "saturation must be in (0, 1], got 0.0"),
    ({"saturation": True}, TypeError, "saturation must be a number, got True"),
    ({"saturation": 1.5}, ValueError, "saturation must be in (0, 1], got 1.5"),
    ({"alpha_hat": "0.9"}, TypeError, "alpha_hat must be a number, got '0.9'"),
    ({"match_floor": None}, TypeError, "match_floor must be a number, got None"),
    ({"dim": True}, TypeError, "dim must be a whole number or None, got True"),
    ({"dim": 2.0}, TypeError, "dim must be a whole number or None, got 2.0"),
    ({"conjunction": "max"}, ValueError, "unknown conjunction 'max'; choose one of ('min', 'product', 'mean', 'rms')"),
    ({"selection": "first"}, ValueError, "unknown selection 'first'; choose one of ('longest', 'best-match')"),
    ({"strategy": "paper8"}, ValueError, "unknown strategy 'paper8'; choose one of ('paper7', 'paper6', 'contexts')"),
    ({"eps": [0.3, 0.3], "dim": 3}, ValueError, "dim=3 does not match eps of length 2"),
    ({"dim": 0}, ValueError, "event dimension must be >= 1, got 0"),
])
def test_every_parameter_check_names_the_parameter(kwargs, error, message):
    kwargs = {"eps": 0.3, **kwargs}
    with pytest.raises(error, match=re.escape(message)):
        FuzzyPSL(**kwargs)


def test_the_bounds_of_the_parameters_are_accepted():
    psl = FuzzyPSL(1e-12, alpha_hat=1.0, match_floor=0.0, saturation=1.0, head_floor=0.0, dim=1)
    assert (psl.alpha_hat, psl.match_floor, psl.saturation, psl.head_floor) == (1.0, 0.0, 1.0, 0.0)
    assert FuzzyPSL([0.1, 0.2], dim=2).dim == 2 and FuzzyPSL(0.3, dim=1).eps.tolist() == [0.3]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        FuzzyPSL(0.3, conjunction="mean", match_floor=0.65)
    with pytest.warns(UserWarning) as caught:
        FuzzyPSL(0.3, conjunction="rms")
    assert str(caught[0].message) == (
        "conjunction='rms' with match_floor=0: almost every hypothesis matches a little, so 'longest "
        "first' always selects the single longest hypothesis; set match_floor (e.g. 0.65 as in "
        "FuzzyPSL.controller_preset)")
    # the warning points at the caller's line, not into the library (stacklevel)
    assert not caught[0].filename.endswith("fuzzy.py")


@pytest.mark.parametrize("bad", [[-0.5, 1.5], [np.nan, 1.0], [np.inf, 1.0], [0.0, 0.0], {"A": -1.0, "B": 2.0}])
def test_responsibilities_are_finite_non_negative_and_not_all_zero(bad):
    psl = FuzzyPSL(1.0)
    psl.learn([[0.0], [1.0]], context="A")
    psl.learn([[0.0], [2.0]], context="B")
    shown = list(bad.values()) if isinstance(bad, dict) else bad
    with pytest.raises(ValueError, match=re.escape(f"responsibilities must be finite, >= 0 and not all 0, "
                                                   f"got {[float(x) for x in shown]}")):
        psl.predict([[0.0]], bad)
    with pytest.raises(ValueError, match=re.escape("responsibilities must be a mapping or a vector of length 2 "
                                                   "(contexts ('A', 'B')), got shape (3,)")):
        psl.predict([[0.0]], [1.0, 0.0, 0.0])
    assert psl.predict([[0.0]], [3, 1]).event.tolist() == [1.0]   # normalised: A weighs 0.75


@pytest.mark.parametrize("confs, predicted, trust", [
    ((1.0, 0.5), 1.0, 1.0),   # the first match has the best α·C: it alone predicts, trust exp(1·log2 1) = 1
    ((0.5, 1.0), 2.0, 1.0),   # the second has: it predicts, though the first comes first
    ((0.8, 0.5), 1.0, np.exp(0.8 * np.log2(0.8))),   # trust = exp(Σ M log2 M) over the one that predicts
])
def test_contexts_learning_records_the_prediction_of_the_best_match(confs, predicted, trust):
    # strategy="contexts": h0 (0)=>1 and h1 (0)=>2, both matching 0 with α = 1, confidences
    # `confs`; the trace of learning 0 -> 1 holds what the best α·C hypothesis predicted
    psl = FuzzyPSL([1.0], 0.9, strategy="contexts")
    psl.add_context("default")
    for head, c in zip((1.0, 2.0), confs):
        i = psl._add_hypothesis(None, np.array([0.0]), np.array([head]))
        psl._num[i, 0], psl._den[i, 0] = c, 1.0
    trace = psl.learn([[0.0], [1.0]])
    assert trace.predictions[0].tolist() == [predicted]
    assert trace.trust[0] == pytest.approx(trust)


def test_no_root_is_added_twice_when_the_library_fills_its_buffer_exactly():
    # the hypothesis buffers hold 64 rows before they grow: with exactly 64 hypotheses,
    # the last one a child, the next context's first step must still find the root it
    # would otherwise add (the root's level is 0, not the length stored in the last slot)
    psl = FuzzyPSL(1.0, 0.9)
    psl.learn([[0.0], [1.0]], context="A")                  # (0) => 1
    root = 0
    while len(psl) < 63:
        x = 10.0 * len(psl)
        root = psl._add_hypothesis(None, np.array([x]), np.array([x + 1.0]))
    psl._add_hypothesis(root, np.array([-3.0]), np.array([-4.0]))   # the 64th: a child
    assert len(psl) == psl._length.data.shape[0] == 64
    psl.learn([[0.0], [1.0]], context="B")
    triples = shape(psl)
    assert len(triples) == 64 and len(set(triples)) == 64
    assert psl.hypotheses[0].confidence("B") > 0.0


def _two_roots_at_zero(alpha_hat, heads=(1.0, 5.0), confidences=(0.5, 1.0)):
    # (9) => 0, then two roots (0) => heads[0] and (0) => heads[1] with the given confidences
    psl = build([1.0], [(None, [9.0], [0.0]), (None, [0.0], [heads[0]]), (None, [0.0], [heads[1]])],
                alpha_hat=alpha_hat)
    psl._num[1, 0], psl._num[2, 0] = confidences
    return psl


def test_learning_at_a_fit_of_exactly_alpha_hat_creates_nothing():
    # after 9, 0 the roots at 0 predict 1 (C 0.5, fit 0.75) and 5 (C 1, fit 0): the best
    # C·fit is 0.375 = α̂, which is not below α̂: nothing is learned
    psl = _two_roots_at_zero(0.375)
    trace = psl.learn([[9.0], [0.0], [1.25]])
    assert trace.created == 0 and len(psl) == 3


def test_a_head_that_fits_exactly_alpha_hat_is_grown():
    # the same step with α̂ = 0.75: C·fit 0.375 is below it and the head of (0) => 1 fits
    # 1.25 exactly at α̂, so that hypothesis grows a child instead of a new root
    psl = _two_roots_at_zero(0.75)
    trace = psl.learn([[9.0], [0.0], [1.25]])
    assert trace.created == 1
    assert shape(psl)[3] == ((9.0, 0.0), (1.25,), 1)


def test_the_most_trusted_fitting_hypothesis_grows():
    # both roots at 0 fit 1.05 (1.0 exactly, 0.95) and neither C·fit reaches α̂ = 0.8;
    # the one with the higher confidence (0.75, the second) grows, not the better head
    psl = _two_roots_at_zero(0.8, heads=(1.05, 1.1), confidences=(0.5, 0.75))
    trace = psl.learn([[9.0], [0.0], [1.05]])
    assert trace.created == 1
    assert shape(psl)[3] == ((9.0, 0.0), (1.05,), 2)


def test_a_learning_trace_names_its_context():
    psl = FuzzyPSL(1.0)
    assert psl.learn([[0.0], [1.0]], context="ToTV").context == "ToTV"
    assert psl.learn([[0.0], [1.0]]).context == "default"


def _growing_root_zero(extra):
    # contexts strategy, α̂ 0.9: (0.1) => 1 is trusted at C 0.5, so after 9, 0 -> 1 it fits
    # (head 1) without reaching α̂ and grows (9, 0.1) => 1 unless that child exists already;
    # ``extra`` are further (parent, cond, head) triples without confidence
    psl = build([1.0], [(None, [0.1], [1.0])] + extra, strategy="contexts", alpha_hat=0.9)
    psl._num[0, 0] = 0.5
    psl._num[1:len(psl), 0] = psl._den[1:len(psl), 0] = 0.0
    return psl


def test_the_child_of_hypothesis_0_is_found_though_it_matches_below_one():
    # the child exists (learned elsewhere, no confidence here) and matches 9, 0 at α 0.9:
    # it gets confidence, no copy is made (the α = 1 filter is for roots only)
    psl = _growing_root_zero([(0, [9.0], [1.0])])
    psl.learn([[9.0], [0.0], [1.0]])
    triples = shape(psl)
    assert triples.count(((9.0, 0.1), (1.0,), 0)) == 1
    assert psl.hypotheses[1].confidence("default") > 0.0


def test_a_child_of_another_parent_is_not_the_child_sought():
    # (9, 0.2) => 1 has the same condition and head but its parent is (0.2) => 1: the child
    # of hypothesis 0 is still created
    psl = _growing_root_zero([(None, [0.2], [1.0]), (1, [9.0], [1.0])])
    psl.learn([[9.0], [0.0], [1.0]])
    assert ((9.0, 0.1), (1.0,), 0) in shape(psl)


def test_the_child_is_found_among_several_children_of_its_parent():
    # two children of hypothesis 0 match 9, 0; the second is the one sought
    psl = _growing_root_zero([(0, [9.05], [1.0]), (0, [9.0], [1.0])])
    psl.learn([[9.0], [0.0], [1.0]])
    triples = shape(psl)
    assert triples.count(((9.0, 0.1), (1.0,), 0)) == 1


def test_explain_scales_the_event_by_eps():
    # eps 0.5: after 0 the head 1 fits 1.2 at 1 - 0.2 / 0.5 = 0.6 (not 1 - 0.2 * 0.5 = 0.9)
    psl = build(0.5, [(None, [0.0], [1.0])], dim=1, alpha_hat=0.7)
    assert psl.explain([[0.0]], [1.2]) is None
    assert psl.explain([[0.0]], [1.1]) == 0          # 1 - 0.1 / 0.5 = 0.8
    with pytest.raises(ValueError, match=re.escape("event contains NaN or inf")):
        psl.explain([[0.0]], [np.nan])
    with pytest.raises(ValueError, match=re.escape("event must have shape (1,), got (2,)")):
        psl.explain([[0.0]], [1.0, 2.0])
