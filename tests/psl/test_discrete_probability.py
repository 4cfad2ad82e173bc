"""DiscretePSL.probability and explain on a library worked out by hand.

The library learned from ``ABCC`` x 3 (``max_length=3``) is
``(A)=>B 3/3, (B)=>C 3/3, (C)=>C 3/5, (C)=>A 2/4, (B,C)=>C 2/2, (C,C)=>A 1/1``
(hits/matches). ``probability`` interpolates along the matching bodies, shortest
first: ``P_0 = 1/alphabet``, ``P_k = (hits_k(e) + s·P_{k-1}) / (N_k + s)`` with ``N_k``
the steps since the body's first hypothesis was created (its largest ``matches``).
"""

from __future__ import annotations

import pytest

from hpsl.psl.discrete import DiscretePSL


@pytest.fixture(scope="module")
def lib():
    d = DiscretePSL(max_length=3)
    d.learn(list("ABCC" * 3))
    assert [(h.body, h.head, h.hits, h.matches) for h in d.hypotheses] == [
        (("A",), "B", 3, 3), (("B",), "C", 3, 3), (("C",), "C", 3, 5), (("C",), "A", 2, 4),
        (("B", "C"), "C", 2, 2), (("C", "C"), "A", 1, 1)]
    return d


def test_probability_interpolates_shortest_body_first(lib):
    # (C): (3 + 1/4) / (5 + 1); then (B, C): (2 + that) / (2 + 1)
    p1 = 3.25 / 6
    assert lib.probability(["C"], "C", alphabet=4) == pytest.approx(p1)
    assert lib.probability(["B", "C"], "C", alphabet=4) == pytest.approx((2 + p1) / 3)
    assert lib.probability(["A", "B", "C"], "C", alphabet=4) == pytest.approx((2 + p1) / 3)
    # a head the longer body lacks: (2 + 1/4) / 6, then (0 + that) / 3
    assert lib.probability(["B", "C"], "A", alphabet=4) == pytest.approx(2.25 / 6 / 3)
    # strength 2: (3 + 2/4) / 7 = 0.5, then (2 + 2·0.5) / 4
    assert lib.probability(["B", "C"], "C", alphabet=4, strength=2) == pytest.approx(0.75)
    # the defaults: strength 1, alphabet 64
    q = (3 + 1 / 64) / 6
    assert lib.probability(["B", "C"], "C") == pytest.approx((2 + q) / 3)
    # nothing matches: the base 1 / alphabet
    assert lib.probability(["Z"], "A", alphabet=5) == pytest.approx(0.2)
    assert lib.probability([], "A", alphabet=5) == pytest.approx(0.2)
    assert lib.probability(["C"], "C", alphabet=1) == pytest.approx(4 / 6)


@pytest.mark.parametrize("kwargs", [dict(strength=0), dict(strength=-1.0), dict(strength=float("nan")),
                                    dict(alphabet=0), dict(alphabet=True), dict(alphabet=2.0)])
def test_probability_refuses_bad_parameters(lib, kwargs):
    with pytest.raises(ValueError, match=r"strength must be > 0 and alphabet a positive int, got"):
        lib.probability(["C"], "C", **kwargs)


def test_probability_checks_and_names_the_history(lib):
    with pytest.raises(TypeError, match="position 1 of the history"):
        lib.probability(["C", ["x"]], "C")


def test_explain_gives_the_longest_matching_hypothesis_with_that_head(lib):
    assert lib.explain(["B", "C"], "C") == 4   # (B, C) => C, not (C) => C
    assert lib.explain(["A", "B", "C"], "C") == 4
    assert lib.explain(["B", "C"], "A") == 3   # (B, C) has no head A: (C) => A
    assert lib.explain(["C", "C"], "A") == 5
    assert lib.explain(["C"], "C") == 2
    assert lib.explain(["C"], "B") is None     # no matching hypothesis has head B
    assert lib.explain(["Z"], "A") is None and lib.explain([], "A") is None
    with pytest.raises(TypeError, match="position 0 of the history"):
        lib.explain([["x"]], "A")


def test_a_loaded_library_gives_the_same_probabilities(lib, tmp_path):
    # a loaded body counts its steps from 0 again (its hypotheses' bases are negative):
    # N_k must still be the steps since the body's first hypothesis
    lib.save(tmp_path / "lib.npz")
    loaded = DiscretePSL.load(tmp_path / "lib.npz")
    for history, event in ((["C"], "C"), (["B", "C"], "C"), (["B", "C"], "A"), (["C", "C"], "A"), (["A"], "B")):
        assert loaded.probability(history, event, alphabet=4) == pytest.approx(
            lib.probability(history, event, alphabet=4))


def test_a_hypothesis_prints_as_body_head_and_counts(lib):
    assert [str(h) for h in lib.hypotheses[3:5]] == ["('C') => 'A' [2/4]", "('B', 'C') => 'C' [2/2]"]
    assert lib.hypotheses[3].confidence == 0.5
    from hpsl.psl.discrete import _START
    assert repr(_START) == "<start of history>"
