"""The arbitration rules of :class:`ArbitratedPSL`, each pinned on a library written by hand.

The module docstring of :mod:`hpsl.psl.arbitrated` states the rules; the accuracy tests
in ``test_arbitrated.py`` only compare learners. Here each rule gets a library small
enough to work out by hand (written through the documented file format, so nothing
private is touched) and the one answer the rule gives:

- the prediction is built from the shortest matching body up; a longer body whose head
  differs from the prediction *so far* takes over while its win record is >= 0;
- a body longer than ``eager`` (a grown one) contends only once its head was seen twice;
- :meth:`ArbitratedPSL.probability` interpolates along the path, shortest first, and
  skips the longer bodies whose record is negative (never the shortest).
"""

from __future__ import annotations

import numpy as np
import pytest

from hpsl.psl._io import save_arrays
from hpsl.psl.arbitrated import ArbitratedPSL


def library(tmp_path, bodies, *, eager=2, max_length=None, prune=2, patience=2, pruned=None):
    """An ArbitratedPSL holding ``bodies``: {body (oldest event first): (counts, record)}.

    A body ``("X", "Y")`` matches a history ending ``..., X, Y``; its parent is
    ``("Y",)``. Written in the saved form and loaded, as a file from disk would be.
    """
    order = sorted(bodies, key=len)
    index = {b: i for i, b in enumerate(order)}
    events: list = []

    def ev(e):
        if e not in events:
            events.append(e)
        return events.index(e)

    cols = {k: [] for k in ("parent", "key", "best", "record", "pruned", "count_node",
                            "count_event", "count")}
    for i, body in enumerate(order):
        counts, record = bodies[body]
        cols["parent"].append(index[body[1:]] if len(body) > 1 else -1)
        cols["key"].append(ev(body[0]))
        cols["best"].append(ev(max(counts, key=counts.get)))
        cols["record"].append(record)
        cols["pruned"].append(0 if pruned is None else pruned.get(body, 0))
        for e, c in counts.items():
            cols["count_node"].append(i)
            cols["count_event"].append(ev(e))
            cols["count"].append(c)
    meta = dict(eager=eager, max_length=max_length, prune=prune, patience=patience,
                pruned_total=0, events=events)
    path = tmp_path / f"lib{len(list(tmp_path.iterdir()))}.npz"
    save_arrays(path, "ArbitratedPSL", 1, meta,
                {k: np.asarray(v, dtype=np.int64) for k, v in cols.items()})
    return ArbitratedPSL.load(path)


SHORT = {("Y",): ({"a": 3}, 0)}


# --------------------------------------------------------------------------- arbitration

def test_a_longer_body_overrules_while_its_record_is_not_negative(tmp_path):
    for record, expected in ((0, "b"), (3, "b"), (-1, "a")):
        lib = library(tmp_path, {**SHORT, ("X", "Y"): ({"b": 1}, record)})
        assert lib.predict(["X", "Y"]) == expected, record
        assert lib.predict(["Y"]) == "a" and lib.predict(["Z", "Y"]) == "a"


def test_an_eager_body_contends_at_once_a_grown_one_after_two_sightings(tmp_path):
    # eager = 2: the body of two events is eager (contends with one sighting of its
    # head), the body of three is grown (needs its head seen twice)
    base = {**SHORT, ("X", "Y"): ({"a": 1}, 0)}
    once = library(tmp_path, {**base, ("W", "X", "Y"): ({"c": 1}, 0)})
    twice = library(tmp_path, {**base, ("W", "X", "Y"): ({"c": 2, "a": 1}, 0)})
    assert once.predict(["W", "X", "Y"]) == "a"
    assert twice.predict(["W", "X", "Y"]) == "c"
    # the same three-event body is eager under eager = 3: one sighting suffices
    eager3 = library(tmp_path, {**base, ("W", "X", "Y"): ({"c": 1}, 0)}, eager=3,
                     max_length=None)
    assert eager3.predict(["W", "X", "Y"]) == "c"
    # and under eager = 1 the two-event body is grown: one sighting is not enough
    grown2 = library(tmp_path, {**SHORT, ("X", "Y"): ({"b": 1}, 0)}, eager=1)
    assert grown2.predict(["X", "Y"]) == "a"
    grown2b = library(tmp_path, {**SHORT, ("X", "Y"): ({"b": 2}, 0)}, eager=1)
    assert grown2b.predict(["X", "Y"]) == "b"


def test_each_body_contends_with_the_prediction_so_far_not_with_the_shortest(tmp_path):
    bodies = {**SHORT, ("X", "Y"): ({"b": 1}, 0), ("W", "X", "Y"): ({"a": 2}, 0)}
    lib = library(tmp_path, bodies, eager=2)
    # depth 2 says b (overrules a); depth 3 says a, which differs from b: it takes over
    assert lib.predict(["W", "X", "Y"]) == "a"
    assert lib.predict(["X", "Y"]) == "b"
    # a longer body that agrees with the shortest but has a negative record leaves b
    bodies[("W", "X", "Y")] = ({"a": 2}, -1)
    assert library(tmp_path, bodies).predict(["W", "X", "Y"]) == "b"
    # a chain of overrules: every level that wins sets the prediction
    bodies = {**SHORT, ("X", "Y"): ({"b": 1}, 0), ("W", "X", "Y"): ({"c": 1}, 0),
              ("V", "W", "X", "Y"): ({"d": 1}, 0)}
    lib = library(tmp_path, bodies, eager=4)
    assert [lib.predict(h) for h in (["Y"], ["X", "Y"], ["W", "X", "Y"],
                                     ["V", "W", "X", "Y"])] == ["a", "b", "c", "d"]
    # a losing level in the middle does not stop a longer winner
    bodies[("W", "X", "Y")] = ({"c": 1}, -2)
    lib = library(tmp_path, bodies, eager=4)
    assert lib.predict(["W", "X", "Y"]) == "b" and lib.predict(["V", "W", "X", "Y"]) == "d"


def test_no_matching_body_is_no_prediction_but_a_none_head_is_a_prediction(tmp_path):
    lib = library(tmp_path, {("Y",): ({None: 2}, 0)})
    assert lib.predict(["Q"]) is None and lib.predict([]) is None
    # the head None is a real event: predicted, covered, and right when None follows
    trace = lib.evaluate(["Y", None, "Y", "Q"])
    assert trace.covered.tolist() == [True, False, True]
    assert trace.errors.tolist() == [False, True, True]
    assert trace.predictions == (None, None, None)


def test_evaluate_uses_the_same_arbitration_as_predict(tmp_path):
    bodies = {**SHORT, ("X", "Y"): ({"b": 1}, 0), ("W", "X", "Y"): ({"c": 1}, 0)}
    lib = library(tmp_path, bodies, eager=2)
    seq = ["W", "X", "Y", "b", "X", "Y", "a"]
    trace = lib.evaluate(seq)
    expected = [lib.predict(seq[:i + 1]) for i in range(len(seq) - 1)]
    assert list(trace.predictions) == expected == [None, None, "b", None, None, "b"]
    assert trace.errors.tolist() == [True, True, False, True, True, True]
    assert trace.covered.tolist() == [False, False, True, False, False, True]
    assert len(lib) == 3 and lib.longest() == 3


# --------------------------------------------------------------------------- probability

PROB = {("Y",): ({"a": 3, "b": 1}, 0), ("X", "Y"): ({"b": 2}, 0),
        ("W", "X", "Y"): ({"c": 1}, -1)}


def test_probability_is_interpolated_shortest_first(tmp_path):
    lib = library(tmp_path, PROB)
    # P0 = 1/4; shortest (a:3, b:1): (1 + 1/4) / (4 + 1) = 1/4; then (b:2): (2 + 1/4) / 3
    assert lib.probability(["Y"], "b", alphabet=4) == pytest.approx(0.25)
    assert lib.probability(["X", "Y"], "b", alphabet=4) == pytest.approx(0.75)
    # strength 2: (1 + 0.5) / 6 = 0.25, (2 + 0.5) / 4 = 0.625
    assert lib.probability(["X", "Y"], "b", alphabet=4, strength=2) == pytest.approx(0.625)
    # base replaces 1 / alphabet: (1 + 0.5) / 5 = 0.3, (2 + 0.3) / 3
    assert lib.probability(["X", "Y"], "b", base=0.5) == pytest.approx(2.3 / 3)
    # an unseen event: (0 + 1/4) / 5 = 0.05, (0 + 0.05) / 3
    assert lib.probability(["X", "Y"], "c", alphabet=4) == pytest.approx(0.05 / 3)
    # no matching body: the base
    assert lib.probability(["Q"], "a", alphabet=8) == pytest.approx(1 / 8)


def test_probability_skips_longer_bodies_with_a_negative_record(tmp_path):
    lib = library(tmp_path, PROB)
    assert lib.probability(["W", "X", "Y"], "b", alphabet=4) == pytest.approx(0.75)
    winning = library(tmp_path, {**PROB, ("W", "X", "Y"): ({"c": 1}, 0)})
    assert winning.probability(["W", "X", "Y"], "b", alphabet=4) == pytest.approx(0.375)
    # the shortest body is never skipped, whatever its record
    losing_root = library(tmp_path, {**PROB, ("Y",): ({"a": 3, "b": 1}, -1)})
    assert losing_root.probability(["X", "Y"], "b", alphabet=4) == pytest.approx(0.75)


@pytest.mark.parametrize("kwargs, message", [
    (dict(strength=-1.0), "strength"), (dict(strength=float("nan")), "strength"),
    (dict(alphabet=0), "alphabet"), (dict(alphabet=True), "alphabet"),
    (dict(alphabet=2.0), "alphabet"), (dict(base=0.0), "base"), (dict(base=1.5), "base"),
])
def test_probability_refuses_bad_parameters(tmp_path, kwargs, message):
    lib = library(tmp_path, PROB)
    with pytest.raises(ValueError, match=message):
        lib.probability(["Y"], "a", **kwargs)
    assert lib.probability(["Y"], "a", base=1.0) == pytest.approx((3 + 1) / 5)
    assert lib.probability(["Y"], "a", alphabet=1) == pytest.approx((3 + 1) / 5)


def test_an_empty_library_saves_and_loads(tmp_path):
    ArbitratedPSL(eager=3, max_length=5, prune=4, patience=3).save(tmp_path / "empty.npz")
    loaded = ArbitratedPSL.load(tmp_path / "empty.npz")
    assert len(loaded) == 0 and loaded.pruned == 0 and loaded.predict(["a"]) is None
    assert (loaded.eager, loaded.max_length) == (3, 5)
    assert repr(loaded) == "ArbitratedPSL(eager=3, max_length=5, prune=4, patience=3, bodies=0)"


# --------------------------------------------------------------------------- learning

@pytest.mark.parametrize("eager", [0, 1])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_with_bodies_of_one_event_it_is_first_order_markov(eager, seed):
    from hpsl.psl.markov import MarkovPredictor
    from test_discrete_learners_contract import stream

    seq = stream(200, seed)
    a, m = ArbitratedPSL(eager=eager, max_length=1), MarkovPredictor()
    ta, tm = a.learn(seq), m.learn(seq)
    assert ta.predictions == tm.predictions  # most frequent successor, ties to the first to reach it
    assert ta.errors.tolist() == tm.errors.tolist() and ta.covered.tolist() == tm.covered.tolist()
    assert len(a) == len(set(seq[:-1])) and a.longest() == 1


def test_growth_on_failure_probation_and_the_two_sightings_rule():
    # eager = 1: only one-event bodies are stored at once. Worked out step by step:
    # t3 (after C C) predicts C, truth A: C's count of A becomes 1, nothing had seen A: no growth.
    # t7 (after C C) fails again: body (C) had seen A exactly once -> it grows (C C) => A, on
    # probation (record -1). t11: (C C) has seen its head once only: it does not contend; it
    # fails and had seen A once -> grows (B C C) => A. t15: (C C) has seen A twice, contends, is
    # right: record 0, but its first contention is only judged (C is still predicted); (B C C)
    # had seen A once and grows (A B C C) => A. From then on (C C) rules.
    a = ArbitratedPSL(eager=1)
    trace = a.learn(list("ABCC" * 4 + "A"))
    assert trace.predictions == (None, None, None, "C", "B", "C", "C", "C", "B", "C", "C", "C", "B", "C", "C",
                                 "C")
    assert trace.library_size.tolist() == [1, 2, 3, 3, 3, 3, 3, 4, 4, 4, 4, 5, 5, 5, 5, 6]
    assert a.longest() == 4
    assert a.predict(list("BCC")) == "A" and a.predict(list("ABC")) == "C"
    assert a.evaluate(list("ABCC" * 2)).errors.sum() == 0


def test_probability_goes_on_past_a_skipped_body(tmp_path):
    lib = library(tmp_path, {("Y",): ({"a": 3, "b": 1}, 0), ("X", "Y"): ({"b": 2}, -1),
                             ("W", "X", "Y"): ({"c": 1}, 0)})
    # (Y): (1 + 1/4) / 5 = 1/4; (X, Y) skipped; (W, X, Y): (0 + 1/4) / (1 + 1) = 1/8
    assert lib.probability(["W", "X", "Y"], "b", alphabet=4) == pytest.approx(0.125)
    with pytest.raises(TypeError, match="position 0 of the history"):
        lib.probability([["W"]], "b")
