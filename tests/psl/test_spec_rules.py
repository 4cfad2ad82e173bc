"""Rules of SPEC section 3 that the worked example alone does not pin down.

Each test here was checked by breaking its rule in ``hpsl/psl/fuzzy.py`` (one line at a
time) and watching the test fail; docs/testing.md lists which change each test catches.
"""

import numpy as np
import pytest

from hpsl.psl import FuzzyPSL
from hpsl.testing import fuzzy_library as build, library_shape as shape


# --------------------------------------------------------------- history too short
def test_no_condition_is_taken_from_before_the_demonstration():
    # (c)=>c at confidence 0.5 fits the next c but loses the prediction to (c)=>a: h̄ is
    # (c)=>c and would grow one older condition, but the demonstration starts here.
    # Taking "the event before" anyway would read index -1: the demonstration's last event.
    psl = FuzzyPSL(0.5)
    psl.learn([[0.0], [1.0], [2.0], [2.0]])     # a b c c: (a)=>b, (b)=>c, (c)=>c
    psl.learn([[2.0], [0.0]])                   # c a: (c)=>a; C((c)=>c) drops to 0.5
    before = shape(psl)
    trace = psl.learn([[2.0], [2.0]])           # c c: h̄ = (c)=>c, no older event to add
    assert trace.created == 0
    assert shape(psl) == before and psl.max_length == 1
    # the same situation one event later does grow the child, from the event before
    trace = psl.learn([[1.0], [2.0], [2.0]])    # b c c
    assert trace.created == 1
    assert shape(psl)[-1] == ((1.0, 2.0), (2.0,), 2)


def test_a_child_is_never_longer_than_the_history_at_its_creation():
    rng = np.random.default_rng(7)
    psl = FuzzyPSL(1.0, 0.9)
    for _ in range(30):
        n = int(rng.integers(2, 6))
        before = len(psl)
        psl.learn(rng.integers(0, 3, size=(n, 1)).astype(float))
        # in a demonstration of n events the last creation step has n - 1 events of history
        assert all(h.length <= n - 1 for h in psl.hypotheses[before:])


# --------------------------------------------------------------- saturation
def test_full_confidence_creates_nothing_paper6():
    # Paper VI weighs by α·C: r0 = (0)=>10 with C = 1 matched at α = 0.8 predicts 10 with
    # weight 0.8 < α̂, its head fits the next 10, so h̄ = r0; C(h̄) = 1 -> create nothing
    psl = FuzzyPSL(1.0, 0.9, strategy="paper6")
    psl.learn([[0.0], [10.0]])
    trace = psl.learn([[7.0], [0.2], [10.0]])
    assert trace.created == 1                   # only the root (7)=>0.2 of the first step
    assert [h.length for h in psl.hypotheses] == [1, 1]
    # below saturation the same step grows r0 by the older event 7
    psl = FuzzyPSL(1.0, 0.9, strategy="paper6")
    psl.learn([[0.0], [10.0]])
    psl.learn([[0.0], [30.0]])                  # C(r0) = 0.5 now
    psl.learn([[7.0], [0.2], [10.0]])
    assert shape(psl)[-1] == ((7.0, 0.0), (10.0,), 0)


@pytest.mark.parametrize("saturation, size", [(0.5, 4), (0.5 + 1e-9, 6), (0.4, 4)])
def test_saturation_is_reached_at_equality(saturation, size):
    # in the worked example h̄ = (c)=>c and (c)=>a have C = 0.5 exactly when they would grow
    psl = FuzzyPSL(0.5, saturation=saturation)
    psl.learn(np.array([[0.0], [1.0], [2.0], [2.0]] * 3))
    assert len(psl) == size


# --------------------------------------------------------------- Paper VI order
def test_paper6_keeps_the_best_matching_then_the_longest_per_head():
    # head 10: root r0 matched at α = 1 and a longer one (child of r2) at α = 0.5;
    # Paper VI keeps the best-matching r0, not the longest
    hyps = [(None, [0.0], [10.0]), (None, [0.2], [20.0]), (None, [0.0], [40.0]), (2, [3.0], [10.0])]
    p = build([1.0], hyps, strategy="paper6").predict([[3.5], [0.0]])
    assert p.hypotheses.tolist() == [0, 1, 2]
    np.testing.assert_allclose(p.weights, [1.0, 0.8, 1.0])
    # squared center of sum over the head centers: (10·1 + 20·0.64 + 40·1) / 2.64
    assert p.event[0] == pytest.approx((10 + 20 * 0.64 + 40) / 2.64)


def test_paper6_longest_breaks_a_tie_in_match():
    # equal α: the longer of the two with head 10 is kept
    hyps = [(None, [0.0], [10.0]), (None, [0.0], [40.0]), (1, [3.0], [10.0])]
    p = build([1.0], hyps, strategy="paper6").predict([[3.0], [0.0]])
    assert p.hypotheses.tolist() == [1, 2]


@pytest.mark.parametrize("selection", ["longest", "best-match"])
def test_selection_does_not_apply_under_paper6(selection):
    # documented in docs/fuzzy.md: the Paper VI order is fixed
    hyps = [(None, [0.0], [10.0]), (None, [0.2], [20.0]), (None, [0.0], [40.0]), (2, [3.0], [10.0])]
    p = build([1.0], hyps, strategy="paper6", selection=selection).predict([[3.5], [0.0]])
    assert p.hypotheses.tolist() == [0, 1, 2]


# --------------------------------------------------------------- creation step
def test_creation_step_counts_with_the_parents_match():
    # the new hypothesis matched at its creation step with α(h̄) = 0.8 (its own older
    # condition is centered on the event, membership 1), so it starts with 0.8 / 0.8;
    # one later miss at α = 1 makes it 0.8 / 1.8 (with a weight of 1 it would be 1 / 2)
    psl = FuzzyPSL(1.0, 0.9)
    psl.learn([[0.0], [10.0]], "a")             # r0 (0)=>10
    psl.learn([[0.0], [20.0]], "a")             # r1 (0)=>20; C(r0) = 1/2
    psl.learn([[5.0], [0.2], [10.0]], "a")      # r2 (5)=>0.2; child (5, 0)=>10 of r0 at α 0.8
    child = psl.hypotheses[3]
    assert shape(psl)[3] == ((5.0, 0.0), (10.0,), 0)
    assert child.confidence("a") == 1.0
    # the matches of that step were updated with α = 0.8 too
    assert psl.hypotheses[0].confidence("a") == pytest.approx(1.8 / 2.8)
    assert psl.hypotheses[1].confidence("a") == pytest.approx(1.0 / 1.8)
    psl.learn([[5.0], [0.0], [30.0]], "a")      # the child matches at α = 1, head misses
    assert child.confidence("a") == pytest.approx(0.8 / 1.8)


def test_new_root_starts_at_full_confidence_in_its_context_only():
    psl = FuzzyPSL(1.0, 0.9)
    psl.learn([[0.0], [10.0]], "a")
    psl.learn([[20.0], [30.0]], "b")
    assert [h.confidence("a") for h in psl.hypotheses] == [1.0, 0.0]
    assert [h.confidence("b") for h in psl.hypotheses] == [0.0, 1.0]


# --------------------------------------------------------------- match and confidence
def test_match_is_the_min_over_all_conditions_newest_first():
    # (fix) in SPEC: α runs over all |h| conditions; condition 1 is the newest event
    hyps = [(None, [0.0], [10.0]), (0, [2.0], [20.0]), (1, [4.0], [30.0])]
    psl = build([1.0], hyps)
    alphas = psl._match(np.array([[4.3], [2.2], [0.1]]), 2)
    np.testing.assert_allclose([a[0] for a in alphas], [0.9, 0.8, 0.7])
    # the same events in the other order match the root only
    alphas = psl._match(np.array([[0.1], [2.2], [4.3]]), 2)
    assert alphas[0][0] == 0.0


def test_confidence_is_alpha_weighted_head_membership():
    # C(h) = Σ α·Ē(e_next) / Σ α from the creation step
    psl = FuzzyPSL(1.0, 0.9)
    psl.learn([[0.0], [10.0]], "a")             # creation: 1 / 1
    psl.learn([[0.4], [10.3]], "a")             # α 0.6, head membership 0.7 (and a new root)
    psl.learn([[0.0], [10.0]], "a")             # α 1, membership 1
    h = psl.hypotheses[0]
    assert len(psl) == 2
    assert h.confidence("a") == pytest.approx((1 + 0.6 * 0.7 + 1) / (1 + 0.6 + 1))


def test_combined_confidence_weighs_contexts_by_lambda():
    # C̃(h) = Σ C(h)·λ(C) / Σ λ(C): the trust of a single-hypothesis prediction is C̃^C̃
    psl = FuzzyPSL(1.0, 0.9)
    psl.learn([[0.0], [10.0]], "a")             # C_a = 1
    psl.learn([[0.0], [10.5]], "b")             # C_b = 0.5 (and a new root (0)=>10.5 in b)
    h = psl.hypotheses[0]
    c_a, c_b = h.confidence("a"), h.confidence("b")
    p = psl.predict([[0.0]], {"a": 1.0, "b": 3.0})
    w = p.weights[p.hypotheses.tolist().index(0)]
    assert w == pytest.approx((c_a * 1 + c_b * 3) / 4)


# --------------------------------------------------------------- persistence of the forest
def test_save_load_keeps_the_forest(tmp_path):
    # a library with children (of hypotheses 0 and 1 and 2): a load that made every
    # hypothesis a root, or took parent 0 for "no parent", changes what matches
    psl = FuzzyPSL(1.0, 0.9)
    psl.learn([[0.0], [10.0]], "a")
    psl.learn([[0.0], [20.0]], "a")
    psl.learn([[5.0], [0.2], [10.0]], "a")      # child (5, 0)=>10 of hypothesis 0
    psl.learn(np.array([[20.0], [21.0], [22.0], [22.0]] * 3), "b")
    assert any(h.parent == 0 for h in psl.hypotheses) and psl.max_length >= 2
    psl.save(tmp_path / "lib.npz")
    back = FuzzyPSL.load(tmp_path / "lib.npz")
    assert shape(back) == shape(psl)
    for h, g in zip(psl.hypotheses, back.hypotheses):
        assert (h.confidence("a"), h.confidence("b")) == (g.confidence("a"), g.confidence("b"))
    for history in ([[5.0], [0.0]], [[21.0], [22.0], [22.0]], [[0.0]]):
        a, b = psl.predict(history), back.predict(history)
        assert (a.hypothesis, a.trust) == (b.hypothesis, b.trust)
